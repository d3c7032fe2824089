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
use raystep::imageio::Rgb8Image;
use raystep::render::RenderSettings;
use raystep::scene::Camera;
use raystep::trace::RayCounts;

use super::theme::{ColorMode, luma, ramp_char};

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
    pub mode: ColorMode,
    pub marks: &'a [Mark],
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
                match self.mode {
                    ColorMode::Mono => {
                        cell.set_char(ramp_char(luma(average(upper, lower))));
                    }
                    mode => {
                        cell.set_char('▀');
                        cell.set_fg(mode.color(upper).unwrap_or(Color::Reset));
                        cell.set_bg(lower.and_then(|l| mode.color(l)).unwrap_or(Color::Reset));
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
            match self.mode {
                ColorMode::Mono => {
                    cell.set_style(Style::new().add_modifier(Modifier::BOLD));
                }
                mode => {
                    let contrast = if luma(avg) > 110 {
                        [0, 0, 0]
                    } else {
                        [255, 255, 255]
                    };
                    let fg = mode.color(contrast).unwrap_or(Color::Reset);
                    let bg = mode.color(avg).unwrap_or(Color::Reset);
                    cell.set_style(Style::new().fg(fg).bg(bg).add_modifier(Modifier::BOLD));
                }
            }
        }
    }
}
