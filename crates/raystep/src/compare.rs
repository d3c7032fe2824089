//! Where two images differ: the numbers graders use (RMS on 8-bit values, % identical, % within
//! one level, largest difference), the worst pixels, the bounding box of the differing pixels and a
//! heat map.
//!
//! Conventions:
//!
//! * `a` is the reference (the first image given to `raystep diff`, the reference in
//!   `raystep grade`), `b` the image being judged. Coordinates are PNG coordinates: x to the right,
//!   y down from the top-left pixel, the same as `raystep step --pixel X,Y` takes.
//! * A pixel's difference is its largest channel difference, in 8-bit levels.
//! * RMS is the root of the mean over every channel value (three a pixel) of the squared
//!   difference: `sqrt(mean_square)` of [`crate::imageio::DiffStats`], the measure UT Austin's
//!   raycheck passes at 10.
//! * With [`Options::neighbourhood`], each pixel of `b` is compared with the closest pixel of
//!   `a`'s 3x3 neighbourhood around it (least sum of squared channel differences; itself first on
//!   ties), which forgives edges one pixel off, as the graphics101 autograders do. Every number
//!   then describes these forgiving differences.

use crate::imageio::{ImageError, Rgb8Image};

/// How many worst pixels [`compare`] keeps by default.
pub const WORST_PIXELS: usize = 5;

/// What [`compare`] looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Compare each pixel of `b` with the best match in `a`'s 3x3 neighbourhood.
    pub neighbourhood: bool,
    /// How many worst pixels to keep.
    pub worst: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            neighbourhood: false,
            worst: WORST_PIXELS,
        }
    }
}

/// One pixel that differs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelDiff {
    /// PNG column.
    pub x: u32,
    /// PNG row (0 at the top).
    pub y: u32,
    /// The largest channel difference.
    pub diff: u8,
    /// The pixel of `a` it was compared with (with [`Options::neighbourhood`], the best match).
    pub a: [u8; 3],
    /// The pixel of `b`.
    pub b: [u8; 3],
    /// Sum of squared channel differences (orders pixels of equal `diff`).
    sum_sq: u32,
}

/// The smallest rectangle holding every differing pixel, corners included.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundingBox {
    /// Leftmost column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Rightmost column.
    pub x1: u32,
    /// Bottom row.
    pub y1: u32,
}

/// The comparison of two equally sized images.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Width of both images.
    pub width: u32,
    /// Height of both images.
    pub height: u32,
    /// `width * height`.
    pub pixels: u64,
    /// Pixels whose three channels are equal.
    pub identical: u64,
    /// Pixels whose difference is at most one level (the identical ones included).
    pub within_one: u64,
    /// The largest difference of any pixel.
    pub max_diff: u8,
    /// Mean over all channel values of the squared difference (0 for an empty image).
    pub mean_square: f64,
    /// The pixels with the largest differences, worst first (ties: larger sum of squares, then
    /// top to bottom, left to right).
    pub worst: Vec<PixelDiff>,
    /// Where the differing pixels are; `None` when every pixel is identical.
    pub bbox: Option<BoundingBox>,
    /// Every pixel's difference, row by row from the top (for the heat map).
    pub diff_map: Vec<u8>,
}

impl Comparison {
    /// Root mean square difference on 8-bit values.
    pub fn rms(&self) -> f64 {
        self.mean_square.sqrt()
    }

    /// Percentage of identical pixels, with two decimals, truncated so that `100.00` means
    /// every pixel (as `raystep diff` prints it).
    pub fn identical_pct(&self) -> String {
        percent(self.identical, self.pixels)
    }

    /// Percentage of pixels within one level, as [`Comparison::identical_pct`].
    pub fn within_one_pct(&self) -> String {
        percent(self.within_one, self.pixels)
    }

    /// Pixels that are not identical.
    pub fn differing(&self) -> u64 {
        self.pixels - self.identical
    }
}

fn percent(part: u64, whole: u64) -> String {
    if whole == 0 {
        return "100.00".into();
    }
    let hundredths = u128::from(part) * 10_000 / u128::from(whole);
    format!("{}.{:02}", hundredths / 100, hundredths % 100)
}

/// Compares `b` with the reference `a`. The sizes must match ([`ImageError::SizeMismatch`]) and
/// each buffer must have the length its size needs ([`ImageError::InvalidImage`]).
pub fn compare(a: &Rgb8Image, b: &Rgb8Image, opts: Options) -> Result<Comparison, ImageError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(ImageError::SizeMismatch {
            left: (a.width, a.height),
            right: (b.width, b.height),
        });
    }
    for img in [a, b] {
        let want = (img.width as usize)
            .checked_mul(img.height as usize)
            .and_then(|n| n.checked_mul(3));
        if want != Some(img.data.len()) {
            return Err(ImageError::InvalidImage {
                reason: format!(
                    "pixel buffer holds {} bytes for a {}x{} RGB image",
                    img.data.len(),
                    img.width,
                    img.height
                ),
            });
        }
    }
    let (w, h) = (a.width, a.height);
    let mut c = Comparison {
        width: w,
        height: h,
        pixels: u64::from(w) * u64::from(h),
        identical: 0,
        within_one: 0,
        max_diff: 0,
        mean_square: 0.0,
        worst: Vec::new(),
        bbox: None,
        diff_map: Vec::with_capacity(w as usize * h as usize),
    };
    let mut sum_sq = 0u64;
    for y in 0..h {
        for x in 0..w {
            let pb = b.get(x, y);
            let pa = if opts.neighbourhood {
                best_neighbour(a, x, y, pb)
            } else {
                a.get(x, y)
            };
            let mut d = 0u8;
            let mut sq = 0u32;
            for ch in 0..3 {
                let e = pa[ch].abs_diff(pb[ch]);
                d = d.max(e);
                sq += u32::from(e) * u32::from(e);
            }
            sum_sq += u64::from(sq);
            c.diff_map.push(d);
            c.identical += u64::from(d == 0);
            c.within_one += u64::from(d <= 1);
            c.max_diff = c.max_diff.max(d);
            if d > 0 {
                c.bbox = Some(match c.bbox {
                    None => BoundingBox {
                        x0: x,
                        y0: y,
                        x1: x,
                        y1: y,
                    },
                    Some(bb) => BoundingBox {
                        x0: bb.x0.min(x),
                        y0: bb.y0.min(y),
                        x1: bb.x1.max(x),
                        y1: bb.y1.max(y),
                    },
                });
                keep_worst(
                    &mut c.worst,
                    opts.worst,
                    PixelDiff {
                        x,
                        y,
                        diff: d,
                        a: pa,
                        b: pb,
                        sum_sq: sq,
                    },
                );
            }
        }
    }
    if c.pixels > 0 {
        c.mean_square = sum_sq as f64 / (3 * c.pixels) as f64;
    }
    Ok(c)
}

/// The pixel of `a` around `(x, y)` (3x3, inside the image) closest to `pb`; `(x, y)` itself
/// wins ties, then the first in reading order.
fn best_neighbour(a: &Rgb8Image, x: u32, y: u32, pb: [u8; 3]) -> [u8; 3] {
    let dist = |p: [u8; 3]| -> u32 {
        (0..3)
            .map(|ch| {
                let e = u32::from(p[ch].abs_diff(pb[ch]));
                e * e
            })
            .sum()
    };
    let mut best = a.get(x, y);
    let mut best_d = dist(best);
    for ny in y.saturating_sub(1)..=(y + 1).min(a.height - 1) {
        for nx in x.saturating_sub(1)..=(x + 1).min(a.width - 1) {
            let p = a.get(nx, ny);
            let d = dist(p);
            if d < best_d {
                best = p;
                best_d = d;
            }
        }
    }
    best
}

/// Keeps the `n` worst pixels in `worst`, worst first. Pixels arrive in reading order, so a new
/// pixel only displaces one that is strictly better.
fn keep_worst(worst: &mut Vec<PixelDiff>, n: usize, p: PixelDiff) {
    if n == 0 {
        return;
    }
    let key = |q: &PixelDiff| (q.diff, q.sum_sq);
    if worst.len() == n && key(&p) <= key(&worst[n - 1]) {
        return;
    }
    let at = worst.partition_point(|q| key(q) >= key(&p));
    worst.insert(at, p);
    worst.truncate(n);
}

/// The heat map's colour for a difference `d`: none (0) shows the reference dimmed to grey, one
/// level shows blue (rounding), more runs from dark red (2) through orange (8) and yellow (32) to
/// white (128 and more), on a log scale. [`heat_legend`] lists the same stops for a page.
pub fn heat_colour(d: u8, reference: [u8; 3]) -> [u8; 3] {
    match d {
        0 => {
            let luma = (299 * u32::from(reference[0])
                + 587 * u32::from(reference[1])
                + 114 * u32::from(reference[2]))
                / 1000;
            let g = (luma / 3) as u8;
            [g, g, g]
        }
        1 => [40, 110, 255],
        _ => {
            const STOPS: [(f64, [f64; 3]); 4] = [
                (1.0, [170.0, 0.0, 0.0]),
                (3.0, [255.0, 110.0, 0.0]),
                (5.0, [255.0, 220.0, 0.0]),
                (7.0, [255.0, 255.0, 255.0]),
            ];
            let l = f64::from(d).log2().min(7.0);
            let i = STOPS
                .windows(2)
                .position(|s| l <= s[1].0)
                .unwrap_or(STOPS.len() - 2);
            let (l0, c0) = STOPS[i];
            let (l1, c1) = STOPS[i + 1];
            let t = ((l - l0) / (l1 - l0)).clamp(0.0, 1.0);
            let mix = |k: usize| (c0[k] + (c1[k] - c0[k]) * t).round() as u8;
            [mix(0), mix(1), mix(2)]
        }
    }
}

/// The legend of [`heat_colour`]: (label, colour) pairs from no difference to the largest.
pub fn heat_legend() -> Vec<(&'static str, [u8; 3])> {
    vec![
        (
            "identical (reference, dimmed)",
            heat_colour(0, [150, 150, 150]),
        ),
        ("1 level", heat_colour(1, [0; 3])),
        ("2", heat_colour(2, [0; 3])),
        ("8", heat_colour(8, [0; 3])),
        ("32", heat_colour(32, [0; 3])),
        ("128 or more", heat_colour(128, [0; 3])),
    ]
}

/// The heat map of a comparison of an image with `reference`: every pixel coloured by
/// [`heat_colour`]. `reference` must be the comparison's `a`.
///
/// # Panics
/// If `reference` is not the size of the comparison.
pub fn heat_map(reference: &Rgb8Image, c: &Comparison) -> Rgb8Image {
    assert_eq!((reference.width, reference.height), (c.width, c.height));
    let mut out = Rgb8Image::new(c.width, c.height);
    for (i, (&d, px)) in c
        .diff_map
        .iter()
        .zip(out.data.chunks_exact_mut(3))
        .enumerate()
    {
        let r = &reference.data[3 * i..3 * i + 3];
        px.copy_from_slice(&heat_colour(d, [r[0], r[1], r[2]]));
    }
    out
}

/// `raystep diff`'s lines about where: the RMS, the differing pixels' bounding box and the worst
/// pixels, each line ending in `\n`; nothing about where when the images are identical.
///
/// ```text
/// rms difference: 2.2361
/// differing pixels: 3 in x 1..4, y 0..2 (PNG coordinates, 0,0 top left)
/// worst pixels (x,y: difference, A, B):
///   4,2: 200 A (0 0 0) B (200 0 0)
/// ```
pub fn format_where(c: &Comparison) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "rms difference: {:.4}", c.rms());
    if let Some(bb) = c.bbox {
        let _ = writeln!(
            s,
            "differing pixels: {} in x {}..{}, y {}..{} (PNG coordinates, 0,0 top left)",
            c.differing(),
            bb.x0,
            bb.x1,
            bb.y0,
            bb.y1
        );
        let _ = writeln!(s, "worst pixels (x,y: difference, A, B):");
        for p in &c.worst {
            let _ = writeln!(
                s,
                "  {},{}: {} A ({} {} {}) B ({} {} {})",
                p.x, p.y, p.diff, p.a[0], p.a[1], p.a[2], p.b[0], p.b[1], p.b[2]
            );
        }
    }
    s
}

/// `word` quoted for a POSIX shell when it needs it (`'it'\''s'`), as is otherwise, so that a
/// printed command can be pasted.
pub fn shell_word(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"@%+=:,./_-".contains(&b));
    if plain {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// The command that opens the stepper on `scene` at pixel `(x, y)`: `raystep step SCENE --pixel
/// X,Y`, with `-w` and `-r` when they are not the stepper's defaults (300 and 3).
pub fn step_command(scene: &str, x: u32, y: u32, width: u32, depth: u32) -> String {
    let mut s = format!("raystep step {} --pixel {x},{y}", shell_word(scene));
    if width != 300 {
        s.push_str(&format!(" -w {width}"));
    }
    if depth != 3 {
        s.push_str(&format!(" -r {depth}"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, px: &[[u8; 3]]) -> Rgb8Image {
        Rgb8Image {
            width: w,
            height: h,
            data: px.iter().flatten().copied().collect(),
        }
    }

    #[test]
    fn numbers_where_and_worst_pixels_by_hand() {
        // 4x3; differences at (1,0) of 3 in one channel, (3,2) of 200, (2,1) of 1 (rounding).
        let a = Rgb8Image::new(4, 3);
        let mut b = a.clone();
        b.set(1, 0, [0, 3, 0]);
        b.set(3, 2, [200, 0, 0]);
        b.set(2, 1, [1, 1, 0]);
        let c = compare(&a, &b, Options::default()).unwrap();
        assert_eq!(c.pixels, 12);
        assert_eq!(c.identical, 9);
        assert_eq!(
            (c.identical_pct(), c.within_one_pct()),
            ("75.00".into(), "83.33".into())
        );
        assert_eq!(c.within_one, 10);
        assert_eq!(c.max_diff, 200);
        // (9 + 40000 + 1 + 1) / 36 channel values.
        assert!((c.mean_square - 40011.0 / 36.0).abs() < 1e-12);
        assert!((c.rms() - (40011.0f64 / 36.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            c.bbox,
            Some(BoundingBox {
                x0: 1,
                y0: 0,
                x1: 3,
                y1: 2
            })
        );
        let worst: Vec<(u32, u32, u8)> = c.worst.iter().map(|p| (p.x, p.y, p.diff)).collect();
        assert_eq!(worst, vec![(3, 2, 200), (1, 0, 3), (2, 1, 1)]);
        assert_eq!(c.worst[0].b, [200, 0, 0]);
        assert_eq!(c.diff_map[3 * 4 - 1], 200);
    }

    #[test]
    fn worst_keeps_the_largest_and_breaks_ties_in_reading_order() {
        let a = Rgb8Image::new(5, 1);
        let mut b = a.clone();
        for x in 0..5 {
            b.set(x, 0, [10, 0, 0]);
        }
        b.set(4, 0, [10, 10, 0]); // same max, larger sum of squares: first
        let c = compare(
            &a,
            &b,
            Options {
                worst: 3,
                ..Options::default()
            },
        )
        .unwrap();
        let xs: Vec<u32> = c.worst.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![4, 0, 1]);
    }

    #[test]
    fn identical_images_have_no_box_and_no_worst_pixels() {
        let a = img(2, 1, &[[1, 2, 3], [4, 5, 6]]);
        let c = compare(&a, &a, Options::default()).unwrap();
        assert_eq!((c.identical, c.max_diff, c.bbox), (2, 0, None));
        assert_eq!(c.identical_pct(), "100.00");
        assert!(c.worst.is_empty());
        assert_eq!(c.rms(), 0.0);
        assert_eq!(format_where(&c), "rms difference: 0.0000\n");
    }

    #[test]
    fn the_neighbourhood_forgives_an_edge_one_pixel_off_but_not_two() {
        // A vertical edge at x = 3 in the reference, at x = 4 (one off) and x = 5 (two off).
        let edge = |at: u32| {
            let mut i = Rgb8Image::new(8, 3);
            for y in 0..3 {
                for x in at..8 {
                    i.set(x, y, [255, 255, 255]);
                }
            }
            i
        };
        let (r, one, two) = (edge(3), edge(4), edge(5));
        let strict = compare(&r, &one, Options::default()).unwrap();
        assert_eq!(strict.differing(), 3);
        let n = Options {
            neighbourhood: true,
            ..Options::default()
        };
        let forgiving = compare(&r, &one, n).unwrap();
        assert_eq!(forgiving.differing(), 0, "{forgiving:?}");
        // Two off: b is black at x = 3 and 4. At x = 3 the reference's neighbour x = 2 is black
        // (forgiven); at x = 4 its neighbours x = 3..5 are all white (not forgiven).
        let two = compare(&r, &two, n).unwrap();
        let cols: Vec<u32> = two.worst.iter().map(|p| p.x).collect();
        assert_eq!(two.differing(), 3, "{two:?}");
        assert!(cols.iter().all(|&x| x == 4), "{cols:?}");
    }

    #[test]
    fn sizes_must_match() {
        let e = compare(
            &Rgb8Image::new(2, 2),
            &Rgb8Image::new(2, 3),
            Options::default(),
        );
        assert!(matches!(e, Err(ImageError::SizeMismatch { .. })));
        let bad = Rgb8Image {
            width: 2,
            height: 2,
            data: vec![0; 5],
        };
        let e = compare(&bad, &Rgb8Image::new(2, 2), Options::default());
        assert!(matches!(e, Err(ImageError::InvalidImage { .. })));
    }

    #[test]
    fn heat_colours_follow_the_legend() {
        assert_eq!(heat_colour(0, [255, 255, 255]), [85, 85, 85]);
        assert_eq!(heat_colour(1, [0; 3]), [40, 110, 255]);
        assert_eq!(heat_colour(2, [0; 3]), [170, 0, 0]);
        assert_eq!(heat_colour(8, [0; 3]), [255, 110, 0]);
        assert_eq!(heat_colour(32, [0; 3]), [255, 220, 0]);
        assert_eq!(heat_colour(128, [0; 3]), [255, 255, 255]);
        assert_eq!(heat_colour(255, [0; 3]), [255, 255, 255]);
        // Between stops: 4 is halfway (log2) from 2 to 8.
        assert_eq!(heat_colour(4, [0; 3]), [213, 55, 0]);
        let a = img(2, 1, &[[30, 60, 90], [0, 0, 0]]);
        let b = img(2, 1, &[[30, 60, 90], [0, 0, 9]]);
        let c = compare(&a, &b, Options::default()).unwrap();
        let h = heat_map(&a, &c);
        assert_eq!(h.get(0, 0), heat_colour(0, [30, 60, 90]));
        assert_eq!(h.get(1, 0), heat_colour(9, [0; 3]));
    }

    #[test]
    fn printed_commands_can_be_pasted() {
        assert_eq!(shell_word("scenes/a.ray"), "scenes/a.ray");
        assert_eq!(shell_word("my scene.ray"), "'my scene.ray'");
        assert_eq!(shell_word("it's.ray"), r"'it'\''s.ray'");
        assert_eq!(shell_word(""), "''");
        assert_eq!(
            step_command("a b.ray", 3, 4, 300, 3),
            "raystep step 'a b.ray' --pixel 3,4"
        );
        assert_eq!(
            step_command("a.ray", 3, 4, 40, 5),
            "raystep step a.ray --pixel 3,4 -w 40 -r 5"
        );
    }
}
