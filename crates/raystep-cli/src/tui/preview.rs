//! The half-block preview: one terminal cell shows two pixels, `▀` with the upper pixel as
//! foreground and the lower one as background; in mono, the block or shade glyph nearest to the
//! cell's four quadrants of a picture rendered twice as fine each way.
//!
//! The preview is rendered at the pane's resolution (never above the chosen width), and the
//! cursor lives in the coordinates of the chosen width, so this module owns the two mappings
//! between them.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::Widget;
use raystep::camera::Camera;
use raystep::imageio::Rgb8Image;
use raystep::render::RenderSettings;
use raystep::trace::RayCounts;

use raystep::palette::{self, Plan};

use super::theme::{ColorMode, Theme, luma};

/// A finished preview render.
#[derive(Debug, Clone)]
pub struct PreviewImage {
    pub settings: RenderSettings,
    pub image: Rgb8Image,
    pub counts: RayCounts,
    pub elapsed: Duration,
    /// Which object each pixel shows, when asked for (mono outlines objects with it); cast on
    /// the worker with the render, so that no frame waits for it.
    pub objects: Option<Arc<ObjectIds>>,
}

impl PreviewImage {
    /// A finished render of `world`, with which object each pixel shows when `objects`; `None`
    /// once `cancel` is set (a newer request made it stale while the objects were cast).
    pub fn new(
        world: &raystep::world::World,
        settings: RenderSettings,
        r: raystep::render::Render,
        objects: bool,
        cancel: Option<&AtomicBool>,
    ) -> Option<PreviewImage> {
        let objects = match objects {
            true => Some(Arc::new(ObjectIds::new(
                world,
                settings.width,
                settings.height,
                cancel,
            )?)),
            false => None,
        };
        Some(PreviewImage {
            settings,
            image: r.image,
            counts: r.counts,
            elapsed: r.elapsed,
            objects,
        })
    }
}

/// The preview resolution `(width, height)` in pixels that fits `cols x rows` cells (two pixels a
/// cell vertically) with the camera's aspect ratio, never wider than `max_width`.
pub fn fit(camera: &Camera, cols: u16, rows: u16, max_width: u32) -> (u32, u32) {
    let max_h = 2 * rows as u32;
    let mut w = (cols as u32).min(max_width).max(1);
    if camera.height_for_width(w) > max_h {
        w = ((max_h as f64 * camera.aspect) as u32).clamp(1, w);
        while w > 1 && camera.height_for_width(w) > max_h {
            w -= 1;
        }
    }
    (w, camera.height_for_width(w).min(max_h.max(1)))
}

/// The cells the preview occupies inside `inner`: `(w, ceil(h / 2))`, centred.
pub fn image_rect(inner: Rect, pw: u32, ph: u32) -> Rect {
    let w = (pw as u16).min(inner.width);
    let h = (ph.div_ceil(2) as u16).min(inner.height);
    Rect::new(
        inner.x + (inner.width - w) / 2,
        inner.y + (inner.height - h) / 2,
        w,
        h,
    )
}

/// The preview pixel showing image pixel `(x, y)` of a `width x height` image.
pub fn to_preview(x: u32, y: u32, width: u32, height: u32, pw: u32, ph: u32) -> (u32, u32) {
    let px = (x as u64 * pw as u64 / width as u64) as u32;
    let py = (y as u64 * ph as u64 / height as u64) as u32;
    (px.min(pw - 1), py.min(ph - 1))
}

/// The image pixel nearest to the centre of preview cell `(col, row)` (relative to the image
/// rect): a cell covers preview pixels `2 row` and `2 row + 1`, so its centre is their border.
pub fn cell_to_image(col: u16, row: u16, width: u32, height: u32, pw: u32, ph: u32) -> (u32, u32) {
    let cx = (col as f64 + 0.5) * width as f64 / pw as f64;
    let cy = (2.0 * row as f64 + 1.0) * height as f64 / ph as f64;
    ((cx as u32).min(width - 1), (cy as u32).min(height - 1))
}

/// A mark on the preview: a glyph on the cell of a preview pixel.
#[derive(Clone, Copy, Debug)]
pub struct Mark {
    pub px: u32,
    pub py: u32,
    pub glyph: char,
}

/// Draws an image into exactly `area` (nearest-neighbour when sizes differ).
pub struct PreviewView<'a> {
    pub image: &'a Rgb8Image,
    /// The preview resolution `area` stands for.
    pub pw: u32,
    pub ph: u32,
    pub theme: Theme,
    pub marks: &'a [Mark],
    /// The terminal colours of the preview pixels, computed before ([`Quantized`]); without
    /// them each frame quantizes again.
    pub colors: Option<&'a Quantized>,
    /// Which object each pixel of the image shows (mono outlines them; see [`ObjectIds`]).
    pub objects: Option<&'a ObjectIds>,
}

/// Which object the eye's ray of each pixel of the mono picture hits first. In mono a mirror or
/// glass sphere shows what it reflects or refracts at about its brightness, so by brightness
/// alone it vanishes into its surroundings: its outline, where the object under neighbouring
/// pixels changes, is what shows it is there.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectIds {
    pub pw: u32,
    pub ph: u32,
    /// Per pixel, row by row: the object's index, or `u32::MAX` for none.
    pub ids: Vec<u32>,
    /// Per object: whether its outline is drawn. Not a flat square's (a floor of squares would
    /// draw its whole grid) nor a backdrop's, an object around the camera such as a sky sphere
    /// (its outline is the horizon and every other object's silhouette a second time).
    pub outlined: Vec<bool>,
}

impl ObjectIds {
    /// Casts the eye's ray of every pixel of a `pw x ph` picture (the pixel's corner, as the
    /// course's image pixels are cast) into `world`; `None` once `cancel` is set (read each row).
    pub fn new(
        world: &raystep::world::World,
        pw: u32,
        ph: u32,
        cancel: Option<&AtomicBool>,
    ) -> Option<ObjectIds> {
        let cam = &world.scene.camera;
        let mut ids = Vec::with_capacity((pw * ph) as usize);
        for py in 0..ph {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            for px in 0..pw {
                let ray =
                    raystep::geometry::Ray::new(cam.eye, cam.primary_direction(pw, ph, px, py));
                ids.push(
                    world
                        .intersect(&ray, 0.0, f64::INFINITY)
                        .map_or(u32::MAX, |h| h.object),
                );
            }
        }
        let outlined = world
            .scene
            .objects
            .iter()
            .map(|o| {
                use raystep::scene::Shape;
                let eye = o.transform.point_to_object(cam.eye);
                match o.shape {
                    Shape::Square => false,
                    Shape::Sphere => eye.length() >= 1.0,
                    Shape::Box => eye.abs().max_element() >= 0.5,
                    _ => true,
                }
            })
            .collect();
        Some(ObjectIds {
            pw,
            ph,
            ids,
            outlined,
        })
    }

    /// The objects of the quadrants of a `qw x qh` quadrant grid (two a cell each way) over a
    /// preview of `pw x ph` pixels, sampled from these ids as the mono picture samples its
    /// image: quadrant `(qx, qy)` covers pixels `(qx, 2 qy)` and `(qx, 2 qy + 1)` of the picture
    /// twice as fine each way. A quadrant below the picture (the lower half of an odd last row)
    /// has none.
    pub fn quadrants(&self, pw: u32, ph: u32, qw: u32, qh: u32) -> Quadrants<'_> {
        let mut ids = Vec::with_capacity((qw * qh) as usize);
        for qy in 0..qh {
            for qx in 0..qw {
                let (x, y) = (nearest(qx, 2 * pw, self.pw), nearest(qy, ph, self.ph));
                let inside = qx < 2 * pw && qy < ph && x < self.pw && y < self.ph;
                ids.push(inside.then(|| self.ids[(y * self.pw + x) as usize]));
            }
        }
        Quadrants {
            qw,
            qh,
            ids,
            outlined: &self.outlined,
        }
    }
}

/// Which object each quadrant of the mono preview's cells shows ([`ObjectIds::quadrants`]).
#[derive(Debug)]
pub struct Quadrants<'a> {
    pub qw: u32,
    pub qh: u32,
    /// Per quadrant, row by row: the object's index (`u32::MAX` where the ray hit nothing), or
    /// `None` below the picture.
    pub ids: Vec<Option<u32>>,
    outlined: &'a [bool],
}

impl Quadrants<'_> {
    /// The object of quadrant `(qx, qy)`; `None` off the grid or below the picture.
    pub fn id(&self, qx: u32, qy: u32) -> Option<u32> {
        if qx < self.qw && qy < self.qh {
            self.ids[(qy * self.qw + qx) as usize]
        } else {
            None
        }
    }

    /// Whether quadrant `(qx, qy)` lies on the inner edge of an outlined object: a neighbouring
    /// quadrant of the picture (left, right, up, down) shows another object or nothing. The
    /// picture's own edges are no outline.
    pub fn on_outline(&self, qx: u32, qy: u32) -> bool {
        let Some(a) = self.id(qx, qy) else {
            return false;
        };
        self.outlined.get(a as usize).copied().unwrap_or(false) && self.edge(qx, qy)
    }

    /// Whether a neighbouring quadrant of the picture shows something other than `(qx, qy)`.
    fn edge(&self, qx: u32, qy: u32) -> bool {
        let a = self.id(qx, qy);
        neighbours(qx, qy, self.qw, self.qh)
            .filter_map(|(x, y)| self.id(x, y))
            .any(|b| Some(b) != a)
    }
}

/// Index `i` of `n` evenly spaced samples mapped to the nearest-below index of `size`: how a
/// preview shown larger or smaller than rendered picks its pixels.
fn nearest(i: u32, n: u32, size: u32) -> u32 {
    (i as u64 * size as u64 / n.max(1) as u64) as u32
}

/// The quadrants left, right, above and below `(qx, qy)` on a `qw x qh` grid.
fn neighbours(qx: u32, qy: u32, qw: u32, qh: u32) -> impl Iterator<Item = (u32, u32)> {
    [
        (qx.wrapping_sub(1), qy),
        (qx + 1, qy),
        (qx, qy.wrapping_sub(1)),
        (qx, qy + 1),
    ]
    .into_iter()
    .filter(move |&(x, y)| x < qw && y < qh)
}

/// The palette colours of a whole preview at one display size, or in mono its glyphs:
/// quantizing (four palette searches a pixel with dithering) or fitting glyphs is done once per
/// image and size, not once per frame, so a cursor move costs only the cells that change.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantized {
    pub key: QuantKey,
    /// Per preview pixel, row by row: its plan as a foreground, as a background.
    pub plans: Vec<(Plan, Plan)>,
    /// Mono: per cell of the preview's `pw x ceil(ph / 2)`, row by row, its glyph.
    pub glyphs: Vec<Option<char>>,
}

/// What a [`Quantized`] was computed for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantKey {
    pub image: u64,
    pub pw: u32,
    pub ph: u32,
    pub mode: ColorMode,
    pub dither: bool,
    pub linux: bool,
}

impl Quantized {
    /// The colours (or mono glyphs, with `objects` outlined) of `image` shown at `key`'s size.
    pub fn new(
        key: QuantKey,
        image: &Rgb8Image,
        theme: Theme,
        objects: Option<&ObjectIds>,
    ) -> Quantized {
        let view = PreviewView {
            image,
            pw: key.pw,
            ph: key.ph,
            theme,
            marks: &[],
            colors: None,
            objects,
        };
        if theme.mode == ColorMode::Mono {
            let glyphs = view.mono_glyphs(key.pw, key.ph.div_ceil(2));
            return Quantized {
                key,
                plans: Vec::new(),
                glyphs,
            };
        }
        let (Some(fg_pal), Some(bg_pal)) = (theme.palette(false), theme.palette(true)) else {
            return Quantized {
                key,
                plans: Vec::new(),
                glyphs: Vec::new(),
            };
        };
        let mut plans = Vec::with_capacity((key.pw * key.ph) as usize);
        // The palettes cache each colour's plan: a preview shown larger than rendered repeats
        // each pixel, flat areas repeat colours, and the next frame or session repeats them all.
        for py in 0..key.ph {
            for px in 0..key.pw {
                let rgb = view.pixel(px, py).unwrap_or([0; 3]);
                plans.push((
                    fg_pal.plan_for(rgb, theme.dither),
                    bg_pal.plan_for(rgb, theme.dither),
                ));
            }
        }
        Quantized {
            key,
            plans,
            glyphs: Vec::new(),
        }
    }

    fn get(&self, px: u32, py: u32, bg: bool) -> Option<Plan> {
        let c = self.plans.get((py * self.key.pw + px) as usize)?;
        Some(if bg { c.1 } else { c.0 })
    }
}

impl PreviewView<'_> {
    /// Preview pixel `(px, py)` of `pw x ph`; `None` below the picture.
    fn pixel(&self, px: u32, py: u32) -> Option<[u8; 3]> {
        self.sample(px, py, self.pw, self.ph)
    }

    /// Pixel `(sx, sy)` of the mono picture, twice as fine each way as the preview's pixels.
    fn fine(&self, sx: u32, sy: u32) -> Option<u8> {
        self.sample(sx, sy, 2 * self.pw, 2 * self.ph).map(luma)
    }

    /// Pixel `(x, y)` of the image shown at `w x h` pixels; `None` below the picture.
    fn sample(&self, x: u32, y: u32, w: u32, h: u32) -> Option<[u8; 3]> {
        let img = self.image;
        if y >= h || img.width == 0 || img.height == 0 {
            return None;
        }
        let (sx, sy) = (nearest(x, w, img.width), nearest(y, h, img.height));
        Some(img.get(sx.min(img.width - 1), sy.min(img.height - 1)))
    }

    /// Mono: each cell the glyph nearest to its four quadrants' tones, a quadrant being two of
    /// the fine picture's pixels (one across, two down: a cell is about twice as tall as
    /// wide). Tones come from the picture's own histogram; an outlined object's inner edge is
    /// drawn full and the quadrants just outside it black.
    fn render_mono(&self, area: Rect, buf: &mut Buffer) {
        let (cols, rows) = (area.width as u32, area.height as u32);
        let computed;
        let glyphs = match self
            .colors
            .filter(|q| q.glyphs.len() == (cols * rows) as usize)
        {
            Some(q) => &q.glyphs,
            None => {
                computed = self.mono_glyphs(cols, rows);
                &computed
            }
        };
        for row in 0..area.height {
            for col in 0..area.width {
                let glyph = glyphs[(row as u32 * cols + col as u32) as usize];
                if let (Some(g), Some(cell)) = (glyph, buf.cell_mut((area.x + col, area.y + row))) {
                    cell.set_char(g);
                }
            }
        }
    }

    /// The mono glyphs of `cols x rows` cells ([`Self::render_mono`]), row by row; `None` for
    /// a cell below the picture.
    fn mono_glyphs(&self, cols: u32, rows: u32) -> Vec<Option<char>> {
        let (qw, qh) = (2 * cols, 2 * rows);
        // Per quadrant its brightness, `None` below the picture (an odd last row's lower half).
        let mut lumas = Vec::with_capacity((qw * qh) as usize);
        let mut hist = [0u32; 256];
        for qy in 0..qh {
            for qx in 0..qw {
                let l = match (self.fine(qx, 2 * qy), self.fine(qx, 2 * qy + 1)) {
                    (Some(a), Some(b)) => Some(((a as u16 + b as u16) / 2) as u8),
                    (a, b) => a.or(b),
                };
                if let Some(l) = l {
                    hist[l as usize] += 1;
                }
                lumas.push(l);
            }
        }
        let tones = mono_tones(&hist);
        let mut tone: Vec<f32> = lumas
            .iter()
            .map(|l| l.map_or(0.0, |l| tones[l as usize]))
            .collect();
        // The quadrants an outline sets, which the glyph must show.
        let mut drawn = vec![false; tone.len()];
        let ids = self.objects.map(|o| o.quadrants(self.pw, self.ph, qw, qh));
        if let Some(o) = &ids {
            // A full line inside the edge, a black one outside it: one of the two stands out
            // on any background, and the ring reads as one closed curve.
            let mut ring = Vec::new();
            for qy in 0..qh {
                for qx in 0..qw {
                    if !o.on_outline(qx, qy) {
                        continue;
                    }
                    ring.push((qy * qw + qx) as usize);
                    let me = o.id(qx, qy);
                    for (x, y) in neighbours(qx, qy, qw, qh) {
                        if o.id(x, y).is_some_and(|b| Some(b) != me) {
                            tone[(y * qw + x) as usize] = 0.0;
                            drawn[(y * qw + x) as usize] = true;
                        }
                    }
                }
            }
            for i in ring {
                tone[i] = 1.0;
                drawn[i] = true;
            }
        }
        let mut glyphs = Vec::with_capacity((cols * rows) as usize);
        for row in 0..rows {
            for col in 0..cols {
                let (qx, qy) = (2 * col, 2 * row);
                let at = |dx: u32, dy: u32| ((qy + dy) * qw + qx + dx) as usize;
                let quads = [at(0, 0), at(1, 0), at(0, 1), at(1, 1)];
                if lumas[quads[0]].is_none() {
                    glyphs.push(None);
                    continue;
                }
                let mut q = quads.map(|i| tone[i]);
                // Off the outlines, block glyphs only for an edge between two objects that
                // crosses the cell (a half or a corner) or the picture's end in an odd last
                // row; elsewhere the cell's mean tone as a shade. Detail within one object (a
                // reflection, a texture) and objects smaller than a cell (a far floor's tiles)
                // are noise at half a cell.
                if let Some(o) = &ids {
                    let whole = quads.iter().all(|&i| lumas[i].is_some() && !drawn[i]);
                    if whole && !crosses(quads.map(|i| o.ids[i])) {
                        q = [q.iter().sum::<f32>() / 4.0; 4];
                    }
                }
                let w = quads.map(|i| if drawn[i] { OUTLINE_WEIGHT } else { 1.0 });
                glyphs.push(Some(palette::mono_glyph_weighted(q, w, self.theme.linux)));
            }
        }
        glyphs
    }
}

/// How much more an outline's quadrant counts than the rest of its cell when its glyph is
/// chosen: a cell half middle grey and half outline draws the outline, not a shade.
const OUTLINE_WEIGHT: f32 = 4.0;

/// Whether a cell's four quadrants' objects (upper left, upper right, lower left, lower right)
/// are two, parted by a straight edge through the cell: a half or a corner against the rest,
/// not a diagonal checker.
fn crosses(id: [Option<u32>; 4]) -> bool {
    let a = id[0];
    let Some(b) = id.iter().copied().find(|&x| x != a) else {
        return false;
    };
    let diagonal = id[0] == id[3] && id[1] == id[2];
    !diagonal && id.iter().all(|&x| x == a || x == b)
}

/// The tone (0 black to 1 full ink) of each brightness 0..=255 in a mono picture whose
/// quadrants have each brightness `hist` times: histogram equalisation, each brightness at its
/// middle rank. A linear ramp from the darkest to the brightest quadrant put the sky, the mirror
/// sphere's reflection of it and the glass sphere in about one tone (a dark blob); by rank,
/// brightnesses that cover much of the picture spread apart and the spheres' darker reflections
/// separate from what they reflect.
pub fn mono_tones(hist: &[u32; 256]) -> [f32; 256] {
    let total: u64 = hist.iter().map(|&n| n as u64).sum();
    let mut out = [0f32; 256];
    if total == 0 {
        return out;
    }
    let (lo, hi) = (
        hist.iter().position(|&n| n > 0).unwrap_or(0),
        hist.iter().rposition(|&n| n > 0).unwrap_or(255),
    );
    let mut below = 0u64;
    for (l, &n) in hist.iter().enumerate() {
        // The darkest brightness is black and the brightest full, whatever their share.
        out[l] = if l <= lo {
            0.0
        } else if l >= hi {
            1.0
        } else {
            ((below as f64 + n as f64 / 2.0) / total as f64) as f32
        };
        below += n as u64;
    }
    out
}

fn average(a: [u8; 3], b: Option<[u8; 3]>) -> [u8; 3] {
    match b {
        None => a,
        Some(b) => [0, 1, 2].map(|i| ((a[i] as u16 + b[i] as u16) / 2) as u8),
    }
}

impl Widget for PreviewView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if self.theme.mode == ColorMode::Mono {
            self.render_mono(area, buf);
        } else {
            self.render_color(area, buf);
        }
        self.render_marks(area, buf);
    }
}

impl PreviewView<'_> {
    fn render_color(&self, area: Rect, buf: &mut Buffer) {
        for row in 0..area.height {
            for col in 0..area.width {
                let (px, py) = (col as u32, 2 * row as u32);
                let Some(upper) = self.pixel(px, py) else {
                    continue;
                };
                let lower = self.pixel(px, py + 1);
                let Some(cell) = buf.cell_mut((area.x + col, area.y + row)) else {
                    continue;
                };
                let th = self.theme;
                match th.mode {
                    ColorMode::Truecolor => {
                        cell.set_char('▀');
                        cell.set_fg(Color::Rgb(upper[0], upper[1], upper[2]));
                        cell.set_bg(lower.map_or(Color::Reset, |l| Color::Rgb(l[0], l[1], l[2])));
                    }
                    _ => {
                        let plan = |rgb: [u8; 3], y: u32, bg: bool| {
                            self.colors
                                .and_then(|q| q.get(px, y, bg))
                                .or_else(|| th.palette(bg).map(|p| p.plan_for(rgb, th.dither)))
                        };
                        let index = |p: Option<Plan>, y: u32| {
                            p.map_or(Color::Reset, |p| Color::Indexed(p.at(px, y)))
                        };
                        let up = plan(upper, py, false);
                        let down = lower.map(|l| plan(l, py + 1, true));
                        match (lower == Some(upper), down.flatten()) {
                            // Both pixels one colour, shown as a mix: the mix at the font's
                            // own grain, a shade glyph of the two entries (░ ▒ ▓: a quarter,
                            // half, three quarters foreground), rather than a checker of cells
                            // the eye reads as a pattern. The block means stay the plan's.
                            (true, Some(p)) if p.k > 0 => {
                                cell.set_char(['░', '▒', '▓'][p.k as usize - 1]);
                                cell.set_fg(Color::Indexed(p.b));
                                cell.set_bg(Color::Indexed(p.a));
                            }
                            (_, d) => {
                                cell.set_char('▀');
                                cell.set_fg(index(up, py));
                                cell.set_bg(if lower.is_some() {
                                    index(d, py + 1)
                                } else {
                                    Color::Reset
                                });
                            }
                        }
                    }
                }
            }
        }
    }

    fn render_marks(&self, area: Rect, buf: &mut Buffer) {
        for m in self.marks {
            let (col, row) = (m.px as u16, (m.py / 2) as u16);
            if col >= area.width || row >= area.height {
                continue;
            }
            let avg = self
                .pixel(m.px, m.py & !1)
                .map(|u| average(u, self.pixel(m.px, m.py | 1)))
                .unwrap_or([0; 3]);
            let Some(cell) = buf.cell_mut((area.x + col, area.y + row)) else {
                continue;
            };
            cell.set_char(m.glyph);
            match self.theme.mode {
                ColorMode::Mono => {
                    cell.set_style(Style::new().add_modifier(Modifier::BOLD | Modifier::REVERSED));
                }
                mode => {
                    let contrast = if luma(avg) > 110 {
                        [0, 0, 0]
                    } else {
                        [255, 255, 255]
                    };
                    let fg = mode.color(contrast).unwrap_or(Color::Reset);
                    let bg = self.theme.mark_bg(avg).unwrap_or(Color::Reset);
                    cell.set_style(Style::new().fg(fg).bg(bg).add_modifier(Modifier::BOLD));
                }
            }
        }
    }
}
