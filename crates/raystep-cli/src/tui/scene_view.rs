//! The scene view: the diagram pane's views of the whole scene (top, side, front, the camera's
//! perspective) with the traced tree's rays in it, drawn with ratatui's `Canvas`. The geometry
//! (outlines, ray segments, fitting) is [`raystep::sketch`]'s; this module only scales and paints.
//!
//! Glyphs: half blocks by default, braille with `b`. Braille draws the finest lines a terminal
//! can (eight dots a cell), but many fonts lack the braille block (the Linux console's, and the
//! font of the screenshots this view was checked with, which drew empty boxes), and a class
//! must not see boxes: half blocks are in every font that has box drawing. Meaning is never carried by colour alone: lights, the camera,
//! the occluder of a shadow ray and the selected ray carry letters.

use std::cell::RefCell;

use glam::{DVec2, DVec3};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::widgets::Widget;
use ratatui::widgets::canvas::{Canvas, Context, Line};
use raystep::scene::Light;
use raystep::sketch::{self, Projection, Projector, RayEnd};
use raystep::trace::RayKind;
use raystep::tree::PixelTree;
use raystep::world::World;

use super::theme::{Theme, kind_color};

/// How the scene view is framed: `zoom` 1 fits the tree; `pan` moves the centre by fractions of
/// the fitted extent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    pub zoom: f64,
    pub pan: DVec2,
}

impl Default for Framing {
    fn default() -> Self {
        Framing {
            zoom: 1.0,
            pan: DVec2::ZERO,
        }
    }
}

/// The colour of a ray that is not the selected one: its kind's, darker.
fn dim(k: RayKind) -> Color {
    match k {
        RayKind::Primary => Color::Gray,
        RayKind::Shadow => Color::Yellow,
        RayKind::Reflected => Color::Cyan,
        RayKind::Refracted => Color::Magenta,
    }
}

/// The bounds `(lo, hi)` a pane of `cols x rows` cells shows: the fitted bounds, framed, widened
/// in one direction so that a unit is as long across as up (a cell is about twice as tall as
/// wide), so circles stay round.
pub fn bounds(fitted: (DVec2, DVec2), framing: Framing, cols: u16, rows: u16) -> (DVec2, DVec2) {
    let (lo, hi) = fitted;
    let size = hi - lo;
    let centre = (lo + hi) / 2.0 + framing.pan * size;
    let mut half = size / 2.0 / framing.zoom.max(1e-6);
    let want = cols.max(1) as f64 / (2.0 * rows.max(1) as f64);
    if half.x / half.y > want {
        half.y = half.x / want;
    } else {
        half.x = half.y * want;
    }
    (centre - half, centre + half)
}

/// The scene view widget.
pub struct SceneView<'a> {
    pub world: &'a World,
    pub tree: Option<&'a PixelTree>,
    pub selected: usize,
    pub projection: Projection,
    pub framing: Framing,
    pub braille: bool,
    pub theme: Theme,
}

impl SceneView<'_> {
    fn color(&self, c: Color) -> Color {
        self.theme.diagram_color(c).unwrap_or(Color::Reset)
    }
}

fn polygon(ctx: &mut Context, pts: &[DVec2], color: Color) {
    if pts.len() < 2 {
        return;
    }
    for k in 0..pts.len() {
        let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
        if pts.len() == 2 && k == 1 {
            break;
        }
        ctx.draw(&Line::new(a.x, a.y, b.x, b.y, color));
    }
}

impl Widget for SceneView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < 4 || area.height < 2 {
            return;
        }
        let world = self.world;
        let cam = world.scene.camera;
        let view = Projector::new(self.projection, cam);
        let segments = self
            .tree
            .map(|t| sketch::ray_segments(world, t))
            .unwrap_or_default();
        let anchors = sketch::anchors(world);
        let fitted = if segments.is_empty() {
            // No tree: the anchors and the objects' centres.
            let mut pts = anchors;
            pts.extend(
                world
                    .scene
                    .objects
                    .iter()
                    .map(|o| o.transform.world_from_object.transform_point3(DVec3::ZERO)),
            );
            sketch::fit(&pts, &view)
        } else {
            sketch::fit(&sketch::framed_points(&anchors, &segments, cam.eye), &view)
        };
        let (lo, hi) = bounds(fitted, self.framing, area.width, area.height);
        let reach = 1e4 * (hi - lo).length().max(1.0);
        let marker = if self.braille {
            Marker::Braille
        } else {
            Marker::HalfBlock
        };
        let outline_color = self.color(Color::DarkGray);
        // Labels are placed after the lines, each on cells no other label took (see `place`).
        let labels: RefCell<Vec<(DVec2, String, Color)>> = RefCell::new(Vec::new());
        let label = |p: DVec2, s: String, c: Color| labels.borrow_mut().push((p, s, c));
        let canvas = Canvas::default()
            .marker(marker)
            .x_bounds([lo.x, hi.x])
            .y_bounds([lo.y, hi.y])
            .paint(|ctx| {
                // Objects' outlines, then the camera, its image plane, the lights; the rays over
                // them, the selected one last.
                for outline in sketch::outlines(&world.scene.objects, &view) {
                    polygon(ctx, &outline, outline_color);
                }
                let frame_color = self.color(Color::Gray);
                if let Some((a, b)) = view.frame() {
                    polygon(
                        ctx,
                        &[a, DVec2::new(b.x, a.y), b, DVec2::new(a.x, b.y)],
                        frame_color,
                    );
                } else {
                    let corners: Vec<DVec2> = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
                        .iter()
                        .filter_map(|&(x, y)| {
                            view.point(cam.eye + cam.look + x * cam.u + y * cam.v)
                        })
                        .collect();
                    polygon(ctx, &sketch::convex_hull(corners), frame_color);
                    if let Some(e) = view.point(cam.eye) {
                        label(e, "C".into(), frame_color);
                    }
                }
                ctx.layer();
                for (j, l) in world.scene.lights.iter().enumerate() {
                    let c = self.color(kind_color(RayKind::Shadow));
                    match l {
                        Light::Point { position, .. } => {
                            if let Some(p) = view.point(*position) {
                                label(p, format!("L{}", j + 1), c);
                            }
                        }
                        Light::Directional { direction, .. } => {
                            // An arrow along the light's direction, from the view's upper-left.
                            let centre = (lo + hi) / 2.0;
                            let (Some(a), Some(b)) =
                                (view.point(DVec3::ZERO), view.point(*direction))
                            else {
                                continue;
                            };
                            let d = (b - a).try_normalize().unwrap_or(DVec2::NEG_Y);
                            let size = (hi - lo).min_element() * 0.15;
                            let start = DVec2::new(
                                lo.x + (hi.x - lo.x) * (0.08 + 0.12 * j as f64),
                                hi.y - (hi.y - lo.y) * 0.12,
                            );
                            let end = start + d * size;
                            let _ = centre;
                            ctx.draw(&Line::new(start.x, start.y, end.x, end.y, c));
                            label(start, format!("L{}", j + 1), c);
                        }
                    }
                }
                ctx.layer();
                let mut selected = None;
                for s in &segments {
                    let Some((a, b)) = sketch::ray_2d(s, &view, reach) else {
                        continue;
                    };
                    if s.node == self.selected {
                        selected = Some((s, a, b));
                        continue;
                    }
                    ctx.draw(&Line::new(a.x, a.y, b.x, b.y, self.color(dim(s.kind))));
                    if s.end == RayEnd::Blocked {
                        label(b, "x".into(), self.color(dim(s.kind)));
                    }
                }
                ctx.layer();
                if let Some((s, a, b)) = selected {
                    let c = self.color(kind_color(s.kind));
                    ctx.draw(&Line::new(a.x, a.y, b.x, b.y, c));
                    if s.end == RayEnd::Blocked {
                        label(b, "x".into(), c);
                    }
                    // The selected ray's id at its middle (within the view).
                    if let Some((ca, cb)) = sketch::clip(a, b, lo, hi) {
                        let m = (ca + cb) / 2.0;
                        let id = self
                            .tree
                            .map_or(String::new(), |t| t.nodes[s.node].id.clone());
                        label(m, format!("▶{id}"), c);
                    }
                }
            });
        canvas.render(area, buf);
        // The selected ray's id first (it matters most), then the lights, the camera, the
        // occluders.
        let mut labels = labels.into_inner();
        labels.sort_by_key(|(_, t, _)| match t.chars().next() {
            Some('▶') => 0,
            Some('L') => 1,
            Some('C') => 2,
            _ => 3,
        });
        let mut taken: Vec<Rect> = Vec::new();
        for (p, text, c) in labels {
            let Some(r) = place(p, &text, (lo, hi), area, &taken) else {
                continue;
            };
            buf.set_stringn(
                r.x,
                r.y,
                &text,
                r.width as usize,
                // On the terminal's background: a label over a drawn line of its own colour
                // would vanish into the line's half block.
                Style::new()
                    .fg(c)
                    .bg(Color::Reset)
                    .add_modifier(Modifier::BOLD),
            );
            taken.push(r);
        }
    }
}

/// The cells for label `text` at canvas point `p` (bounds `lo`-`hi` drawn on `area`): the cell
/// of `p` onward, or the nearest place beside it that overlaps no label in `taken` and stays in
/// the area; `None` when there is none within a few cells (a label is left out rather than
/// drawn over another: "▶0" and "L2" on the same cells read as "▶02").
pub fn place(
    p: DVec2,
    text: &str,
    (lo, hi): (DVec2, DVec2),
    area: Rect,
    taken: &[Rect],
) -> Option<Rect> {
    let w = text.chars().count() as u16;
    if w == 0 || w > area.width || area.height == 0 {
        return None;
    }
    let span = hi - lo;
    // As ratatui's canvas maps a point to a cell.
    let fx = (p.x - lo.x) / span.x * (area.width - 1) as f64;
    let fy = (hi.y - p.y) / span.y * (area.height - 1) as f64;
    if !(fx.is_finite() && fy.is_finite()) || fx < 0.0 || fy < 0.0 {
        return None;
    }
    let (col, row) = (fx as i32, fy as i32);
    if col >= area.width as i32 || row >= area.height as i32 {
        return None;
    }
    // Beside the point first, then above and below, then farther.
    const TRIES: [(i32, i32); 13] = [
        (0, 0),
        (1, 0),
        (-1, 0),
        (0, -1),
        (0, 1),
        (-2, 0),
        (2, 0),
        (1, -1),
        (1, 1),
        (-1, -1),
        (-1, 1),
        (0, -2),
        (0, 2),
    ];
    for (dx, dy) in TRIES {
        // A label that does not fit at its point's right ends there instead.
        let x0 = (col + dx).min(area.width as i32 - w as i32);
        let y = row + dy;
        if x0 < 0 || y < 0 || y >= area.height as i32 {
            continue;
        }
        let r = Rect::new(area.x + x0 as u16, area.y + y as u16, w, 1);
        // Touching labels read as one word too: keep a column between them.
        let wide = Rect::new(r.x.saturating_sub(1), r.y, r.width + 2, 1);
        if taken.iter().all(|t| !t.intersects(wide)) {
            return Some(r);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_keep_units_square_on_cells_twice_as_tall() {
        let fitted = (DVec2::new(0.0, 0.0), DVec2::new(2.0, 2.0));
        // 40x10 cells: 40 wide, 20 "square" rows: x spans twice y.
        let (lo, hi) = bounds(fitted, Framing::default(), 40, 10);
        let size = hi - lo;
        assert!((size.x / size.y - 2.0).abs() < 1e-12, "{size}");
        assert!(size.y >= 2.0 && size.x >= 2.0);
        // Zoom 2 halves the extent about the same centre; a pan of 0.5 moves it by half the
        // fitted size.
        let z = Framing {
            zoom: 2.0,
            pan: DVec2::new(0.5, 0.0),
        };
        let (lo2, hi2) = bounds(fitted, z, 40, 10);
        assert!(((hi2 - lo2) - size / 2.0).length() < 1e-12);
        assert!((((lo2 + hi2) / 2.0) - DVec2::new(2.0, 1.0)).length() < 1e-12);
    }
}
