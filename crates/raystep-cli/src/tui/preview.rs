//! The half-block preview: one terminal cell shows two pixels, `▀` with the upper pixel as
//! foreground and the lower one as background; in mono, one character of a brightness ramp.
//!
//! The preview is rendered at the pane's resolution (never above the chosen width), and the
//! cursor lives in the coordinates of the chosen width, so this module owns the two mappings
//! between them.

use std::time::Duration;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::Widget;
use raystep::camera::Camera;
use raystep::imageio::Rgb8Image;
use raystep::render::RenderSettings;
use raystep::trace::RayCounts;

use raystep::palette;

use super::theme::{ColorMode, Theme, luma};

/// A finished preview render.
#[derive(Debug, Clone)]
pub struct PreviewImage {
    pub settings: RenderSettings,
    pub image: Rgb8Image,
    pub counts: RayCounts,
    pub elapsed: Duration,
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
}

/// The palette colours of a whole preview at one display size: quantizing (four palette
/// searches a pixel with dithering) is done once per image and size, not once per frame, so a
/// cursor move costs only the cells that change.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantized {
    pub key: QuantKey,
    /// Per preview pixel, row by row: as a foreground, as a background.
    pub colors: Vec<(Color, Color)>,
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
    pub fn new(key: QuantKey, image: &Rgb8Image, theme: Theme) -> Quantized {
        let view = PreviewView {
            image,
            pw: key.pw,
            ph: key.ph,
            theme,
            marks: &[],
            colors: None,
        };
        let mut colors = Vec::with_capacity((key.pw * key.ph) as usize);
        // The result depends only on the colour and the place in the 2x2 pattern: a preview
        // shown larger than rendered repeats each pixel, and flat areas repeat colours.
        let mut seen: std::collections::HashMap<([u8; 3], u32), (Color, Color)> =
            std::collections::HashMap::new();
        for py in 0..key.ph {
            for px in 0..key.pw {
                let rgb = view.pixel(px, py).unwrap_or([0; 3]);
                let c = *seen
                    .entry((rgb, (px % 2) + 2 * (py % 2)))
                    .or_insert_with(|| {
                        let fg = theme
                            .preview_color(rgb, px, py, false)
                            .unwrap_or(Color::Reset);
                        let bg = if theme.linux {
                            theme
                                .preview_color(rgb, px, py, true)
                                .unwrap_or(Color::Reset)
                        } else {
                            fg
                        };
                        (fg, bg)
                    });
                colors.push(c);
            }
        }
        Quantized { key, colors }
    }

    fn get(&self, px: u32, py: u32, bg: bool) -> Option<Color> {
        let c = self.colors.get((py * self.key.pw + px) as usize)?;
        Some(if bg { c.1 } else { c.0 })
    }
}

impl PreviewView<'_> {
    fn pixel(&self, px: u32, py: u32) -> Option<[u8; 3]> {
        let img = self.image;
        if py >= self.ph || img.width == 0 || img.height == 0 {
            return None;
        }
        let sx = (px as u64 * img.width as u64 / self.pw as u64) as u32;
        let sy = (py as u64 * img.height as u64 / self.ph as u64) as u32;
        Some(img.get(sx.min(img.width - 1), sy.min(img.height - 1)))
    }
}

fn average(a: [u8; 3], b: Option<[u8; 3]>) -> [u8; 3] {
    match b {
        None => a,
        Some(b) => [0, 1, 2].map(|i| ((a[i] as u16 + b[i] as u16) / 2) as u8),
    }
}

impl Widget for PreviewView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        // Mono: the darkest and brightest cell of the picture span the whole ramp.
        let (lo, hi) = if self.theme.mode == ColorMode::Mono {
            let mut r = (255u8, 0u8);
            for row in 0..area.height {
                for col in 0..area.width {
                    if let Some(u) = self.pixel(col as u32, 2 * row as u32) {
                        let l = luma(average(u, self.pixel(col as u32, 2 * row as u32 + 1)));
                        r = (r.0.min(l), r.1.max(l));
                    }
                }
            }
            r
        } else {
            (0, 255)
        };
        let stretch = |l: u8| -> u8 {
            if hi <= lo {
                l
            } else {
                ((l.saturating_sub(lo) as u32 * 255) / (hi - lo) as u32).min(255) as u8
            }
        };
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
                    ColorMode::Mono => {
                        // Five shades a cell (the block elements' densities), the image's
                        // brightness stretched to the full ramp, not dithered: flat regions with
                        // clear edges (a checkered floor reads as one). Dithering, one bit a
                        // pixel or between shades, turned every mid-tone into the same texture
                        // at 80x24.
                        let l = stretch(luma(average(upper, lower)));
                        cell.set_char(palette::shade(l, col as u32, row as u32, false));
                    }
                    _ => {
                        let colour = |rgb: [u8; 3], y: u32, bg: bool| {
                            self.colors
                                .and_then(|q| q.get(px, y, bg))
                                .or_else(|| th.preview_color(rgb, px, y, bg))
                                .unwrap_or(Color::Reset)
                        };
                        cell.set_char('▀');
                        cell.set_fg(colour(upper, py, false));
                        cell.set_bg(lower.map_or(Color::Reset, |l| colour(l, py + 1, true)));
                    }
                }
            }
        }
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
