//! The 2D diagram of one node about its normal: the plane of incidence spanned by the incoming
//! direction `d` and the normal `N` (facing the ray), with `N` up and the surface horizontal.
//! Reflected and refracted rays lie in that plane; a light direction is projected into it.
//!
//! Drawn on a small raster of half-block "pixels" (`▀ ▄ █`: square on common fonts, present in
//! every font that has box drawing), each line labelled in text so mono terminals lose nothing.

use glam::DVec3;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::widgets::Widget;
use raystep::trace::RayKind;
use raystep::tree::{PixelTree, num};

use super::strings;
use super::theme::{Theme, kind_color};

/// One line of the diagram: a unit direction in the plane (x along the surface, y along `N`).
#[derive(Clone, Debug, PartialEq)]
pub struct DRay {
    pub label: String,
    pub dir: (f64, f64),
    /// Drawn arriving at the hit point rather than leaving it.
    pub incoming: bool,
    pub color: Color,
}

/// What to draw for one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagram {
    pub rays: Vec<DRay>,
    pub notes: Vec<String>,
}

fn deg(rad: f64) -> String {
    format!("{:.1}°", rad.to_degrees())
}

/// The diagram of node `i`: its own hit, or for a shadow ray the hit it leaves from.
pub fn for_node(tree: &PixelTree, i: usize) -> Result<Diagram, &'static str> {
    let node = &tree.nodes[i];
    let frame_index = if node.start.kind == RayKind::Shadow {
        node.parent.unwrap_or(i)
    } else {
        i
    };
    let frame = &tree.nodes[frame_index];
    let Some(h) = &frame.hit else {
        return Err(strings::DIAGRAM_MISS);
    };
    let d = frame.start.dir;
    let n = h.normal;
    let tangent = (d - d.dot(n) * n)
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector());
    let project = |v: DVec3| {
        let (x, y) = (v.dot(tangent), v.dot(n));
        let len = (x * x + y * y).sqrt();
        (len > 1e-9).then(|| (x / len, y / len))
    };
    let mut rays = vec![DRay {
        label: "N".into(),
        dir: (0.0, 1.0),
        incoming: false,
        color: Color::White,
    }];
    let mut notes = Vec::new();
    if let Some(p) = project(d) {
        rays.push(DRay {
            label: "d".into(),
            dir: p,
            incoming: true,
            color: kind_color(frame.start.kind),
        });
    }
    let cos_i = (-d.dot(n)).clamp(-1.0, 1.0);
    let mut angles = format!("θi {}", deg(cos_i.acos()));
    if let Some(p) = frame.reflect.and_then(|r| project(r.r)) {
        rays.push(DRay {
            label: "R".into(),
            dir: p,
            incoming: false,
            color: kind_color(RayKind::Reflected),
        });
    }
    if let Some(rf) = &frame.refract {
        if rf.n_i > rf.n_t {
            let c = (rf.n_t / rf.n_i).asin();
            rays.push(DRay {
                label: "θc".into(),
                dir: (-c.sin(), c.cos()),
                incoming: false,
                color: Color::DarkGray,
            });
        }
        if let Some(t) = rf.t {
            if let Some(p) = project(t) {
                rays.push(DRay {
                    label: "T".into(),
                    dir: p,
                    incoming: false,
                    color: kind_color(RayKind::Refracted),
                });
            }
            angles.push_str(&format!(
                "  θt {}",
                deg((-t.dot(n)).clamp(-1.0, 1.0).acos())
            ));
        }
        notes.push(angles);
        notes.push(format!(
            "n_i {} → n_t {}  sin²θt {}",
            short(rf.n_i),
            short(rf.n_t),
            short(rf.sin2_t)
        ));
        if rf.t.is_none() {
            let c = (rf.n_t / rf.n_i).asin();
            notes.push(format!("TIR: sin²θt > 1, θi > θc {}", deg(c)));
        } else if rf.n_i > rf.n_t {
            notes.push(format!("TIR beyond θc {}", deg((rf.n_t / rf.n_i).asin())));
        }
    } else {
        notes.push(angles);
    }
    if node.start.kind == RayKind::Shadow {
        let l = node.start.dir;
        let j = node.start.light.map_or(0, |j| j + 1);
        if let Some(p) = project(l) {
            rays.push(DRay {
                label: format!("L{j}"),
                dir: p,
                incoming: false,
                color: kind_color(RayKind::Shadow),
            });
        }
        let out_of_plane = l.dot(n.cross(tangent)).clamp(-1.0, 1.0).asin().abs();
        let what = node.end.map_or("", |e| e.name());
        notes.push(format!(
            "L{j} N.L {} ({} out of plane) {what}",
            short(l.dot(n)),
            deg(out_of_plane)
        ));
    }
    let side = if h.leaving {
        "leaving the object: N flipped"
    } else {
        "entering the object"
    };
    if frame_index == i {
        notes.push(format!("hit of {}: {side}", frame.id));
    } else {
        notes.push(format!("from the hit of {}: {side}", frame.id));
    }
    Ok(Diagram { rays, notes })
}

fn short(x: f64) -> String {
    let s = num(x);
    // Four decimals are plenty in a diagram caption.
    match s.find('.') {
        Some(dot) if s.len() > dot + 5 => s[..dot + 5].to_string(),
        _ => s,
    }
}

/// A grid of half-block pixels, each empty or coloured.
pub struct Raster {
    pub w: usize,
    pub h: usize,
    px: Vec<Option<Option<Color>>>,
}

impl Raster {
    pub fn new(w: usize, h: usize) -> Raster {
        Raster {
            w,
            h,
            px: vec![None; w * h],
        }
    }

    pub fn set(&mut self, x: i64, y: i64, c: Option<Color>) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = Some(c);
        }
    }

    pub fn get(&self, x: usize, y: usize) -> Option<Option<Color>> {
        if x < self.w && y < self.h {
            self.px[y * self.w + x]
        } else {
            None
        }
    }

    /// A straight line between two points in pixel coordinates (DDA).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Option<Color>) {
        let steps = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as i64;
        for s in 0..=steps {
            let f = s as f64 / steps as f64;
            self.set(
                (x0 + (x1 - x0) * f).round() as i64,
                (y0 + (y1 - y0) * f).round() as i64,
                c,
            );
        }
    }

    /// Draws into `area`: two raster rows per cell.
    pub fn render(&self, area: Rect, buf: &mut Buffer) {
        for row in 0..area.height {
            for col in 0..area.width {
                let (x, y) = (col as usize, 2 * row as usize);
                let (top, bot) = (self.get(x, y), self.get(x, y + 1));
                let Some(cell) = buf.cell_mut((area.x + col, area.y + row)) else {
                    continue;
                };
                match (top, bot) {
                    (None, None) => {}
                    (Some(t), None) => {
                        cell.set_char('▀').set_style(opt_fg(t));
                    }
                    (None, Some(b)) => {
                        cell.set_char('▄').set_style(opt_fg(b));
                    }
                    (Some(t), Some(b)) if t == b => {
                        cell.set_char('█').set_style(opt_fg(t));
                    }
                    (Some(t), Some(b)) => {
                        let mut s = opt_fg(t);
                        if let Some(b) = b {
                            s = s.bg(b);
                        }
                        cell.set_char('▀').set_style(s);
                    }
                }
            }
        }
    }
}

fn opt_fg(c: Option<Color>) -> Style {
    c.map_or(Style::new(), |c| Style::new().fg(c))
}

/// The diagram widget: the raster above, the notes below.
pub struct DiagramView<'a> {
    pub diagram: &'a Diagram,
    pub theme: Theme,
}

impl Widget for DiagramView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        // A note too long for the width wraps rather than lose its end.
        let width = area.width as usize;
        let wrapped: Vec<String> = self
            .diagram
            .notes
            .iter()
            .flat_map(|n| {
                if n.chars().count() <= width {
                    vec![n.clone()]
                } else {
                    super::ui::wrap(n, width)
                }
            })
            .collect();
        let notes = (wrapped.len() as u16).min(area.height.saturating_sub(3));
        let pic = Rect::new(area.x, area.y, area.width, area.height - notes);
        for (k, note) in wrapped.iter().take(notes as usize).enumerate() {
            buf.set_stringn(
                area.x,
                pic.bottom() + k as u16,
                note,
                area.width as usize,
                Style::new(),
            );
        }
        let (w, h) = (pic.width as usize, 2 * pic.height as usize);
        if w < 8 || h < 4 {
            return;
        }
        let mut r = Raster::new(w, h);
        let (ox, oy) = ((w / 2) as f64, (h / 2) as f64);
        let radius = ((w as f64 / 2.0) - 5.0).min(h as f64 / 2.0 - 1.0).max(2.0);
        // The surface: a horizontal line through the hit point.
        r.line(
            (0.0, oy),
            ((w - 1) as f64, oy),
            self.theme.diagram_color(Color::DarkGray),
        );
        let end = |dir: (f64, f64), k: f64| (ox + dir.0 * radius * k, oy - dir.1 * radius * k);
        for ray in &self.diagram.rays {
            let (a, b) = if ray.incoming {
                (end(ray.dir, -1.0), (ox, oy))
            } else {
                ((ox, oy), end(ray.dir, 1.0))
            };
            r.line(a, b, self.theme.diagram_color(ray.color));
        }
        r.render(pic, buf);
        buf.set_stringn(
            pic.x,
            pic.y + pic.height / 2,
            "surface",
            7.min(pic.width as usize),
            Style::new(),
        );
        // Labels at the far end of each line, pushed outward so they do not cover it; when two
        // lines end close together, the later label moves aside rather than overwrite.
        let mut taken: Vec<(i64, i64, i64)> = vec![(pic.height as i64 / 2, 0, 7)];
        for ray in &self.diagram.rays {
            let (lx, ly) = end(ray.dir, if ray.incoming { -1.0 } else { 1.0 });
            let dx = if ray.incoming { -ray.dir.0 } else { ray.dir.0 };
            let len = ray.label.chars().count() as i64;
            let (cx, cy) = (lx.round() as i64, ly.round() as i64 / 2);
            let right = cx + 1;
            let left = cx - len;
            let (first, second) = if dx >= -0.2 {
                (right, left)
            } else {
                (left, right)
            };
            let candidates = [
                (cy, first),
                (cy, second),
                (cy - 1, first),
                (cy + 1, first),
                (cy - 1, second),
                (cy + 1, second),
            ];
            // `gap`: a blank column to the labels beside, so that they do not read as one word.
            let fits = |row: i64, col: i64, gap: i64| {
                row >= 0
                    && row < pic.height as i64
                    && col >= 0
                    && col + len <= pic.width as i64
                    && !taken
                        .iter()
                        .any(|&(r, a, b)| r == row && col < b + gap && a < col + len + gap)
            };
            let Some(&(row, col)) = [1, 0]
                .iter()
                .find_map(|&gap| candidates.iter().find(|&&(r, c)| fits(r, c, gap)))
            else {
                continue;
            };
            taken.push((row, col, col + len));
            let style = self
                .theme
                .diagram_color(ray.color)
                .map_or(Style::new(), |c| Style::new().fg(c));
            buf.set_stringn(
                pic.x + col as u16,
                pic.y + row as u16,
                &ray.label,
                len as usize,
                style,
            );
        }
    }
}
