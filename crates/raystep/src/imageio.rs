//! Image files and image comparison.
//!
//! Conventions used throughout this module:
//!
//! * [`Rgb8Image`] holds 8-bit RGB, 3 bytes per pixel, rows stored top to bottom (row 0 is the
//!   TOP row, as in PNG files), pixels left to right within a row.
//! * Colours become bytes with [`to_byte`], the course's conversion: clamp to `[0, 1]`, multiply
//!   by 255 and truncate. There is no gamma correction and no rounding.
//! * [`write_png_atomic`] writes with [`crate::files::write_atomic`]: never a half-written
//!   target, never through a link; [`png_bytes`] encodes for standard output.
//! * [`read_png`] decodes any format the `image` crate is built with here (PNG, JPEG, BMP),
//!   chosen by the file's contents, and converts it to 8-bit RGB; the file must be a regular
//!   file, and the image no larger than a render may be.
//! * [`diff`] and [`format_diff_report`] mirror the course's compare tool: share of identical
//!   pixels, share within one level, largest channel difference and the mean square deviation.
//! * Every [`ImageError`] message is one lowercase line naming the file, e.g.
//!   `cannot read 'a.png': invalid PNG signature`.

use std::io::Write;
use std::path::{Path, PathBuf};

use image::ImageEncoder;

use crate::files::FileError;
use crate::settings::MAX_PIXELS;
use crate::text::{printable_path, tidy};

/// An 8-bit RGB image: `data` holds `width * height * 3` bytes, row 0 is the top row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rgb8Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB bytes, top row first, 3 per pixel.
    pub data: Vec<u8>,
}

impl Rgb8Image {
    /// A black image of the given size.
    ///
    /// # Panics
    /// If `width * height * 3` does not fit in `usize`.
    pub fn new(width: u32, height: u32) -> Self {
        let len = buffer_len(width, height).expect("image size overflows usize");
        Rgb8Image {
            width,
            height,
            data: vec![0; len],
        }
    }

    /// The pixel in column `x`, row `y` (row 0 is the top).
    ///
    /// # Panics
    /// If `x >= width` or `y >= height`.
    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        let i = self.index(x, y);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Sets the pixel in column `x`, row `y` (row 0 is the top).
    ///
    /// # Panics
    /// If `x >= width` or `y >= height`.
    pub fn set(&mut self, x: u32, y: u32, rgb: [u8; 3]) {
        let i = self.index(x, y);
        self.data[i..i + 3].copy_from_slice(&rgb);
    }

    fn index(&self, x: u32, y: u32) -> usize {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside a {}x{} image",
            self.width,
            self.height
        );
        (y as usize * self.width as usize + x as usize) * 3
    }

    /// `None` when `data` has the right length for the size, otherwise a description.
    fn buffer_problem(&self) -> Option<String> {
        match buffer_len(self.width, self.height) {
            Some(n) if n == self.data.len() => None,
            Some(n) => Some(format!(
                "pixel buffer holds {} bytes, a {}x{} RGB image needs {n}",
                self.data.len(),
                self.width,
                self.height
            )),
            None => Some(format!(
                "a {}x{} RGB image is too large for memory",
                self.width, self.height
            )),
        }
    }
}

fn buffer_len(width: u32, height: u32) -> Option<usize> {
    (width as usize)
        .checked_mul(height as usize)?
        .checked_mul(3)
}

/// The course's 8-bit conversion of one colour channel: clamp to `[0, 1]`, then
/// `(255.0 * c) as u8`, i.e. truncation (0.999 gives 254, 0.5 gives 127). No gamma, no rounding.
/// NaN gives 0 (black), so a broken shading computation shows up as a dark pixel rather than
/// as an arbitrary colour.
pub fn to_byte(c: f64) -> u8 {
    if c.is_nan() {
        return 0;
    }
    (255.0 * c.clamp(0.0, 1.0)) as u8
}

/// The 8-bit colour of a linear colour, as written to the PNG.
pub fn to_rgb8(c: glam::DVec3) -> [u8; 3] {
    [to_byte(c.x), to_byte(c.y), to_byte(c.z)]
}

/// Failure to read, write or compare images. Messages are one lowercase line.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// A file could not be opened or decoded.
    #[error("cannot read '{}': {reason}", printable_path(path))]
    Read {
        /// The file.
        path: PathBuf,
        /// Why it could not be read.
        reason: String,
    },
    /// A file could not be encoded or put in place.
    #[error("cannot write '{}': {reason}", printable_path(path))]
    Write {
        /// The file.
        path: PathBuf,
        /// Why it could not be written.
        reason: String,
    },
    /// [`diff`] was given images of different sizes.
    #[error(
        "cannot compare images of different sizes: {}x{} and {}x{}",
        left.0, left.1, right.0, right.1
    )]
    SizeMismatch {
        /// Width and height of the first image.
        left: (u32, u32),
        /// Width and height of the second.
        right: (u32, u32),
    },
    /// An [`Rgb8Image`] whose `data` length does not match its size.
    #[error("invalid image: {reason}")]
    InvalidImage {
        /// What is wrong with it.
        reason: String,
    },
}

impl From<FileError> for ImageError {
    fn from(e: FileError) -> Self {
        match e {
            FileError::Read { path, reason } => ImageError::Read { path, reason },
            FileError::Write { path, reason } => ImageError::Write { path, reason },
        }
    }
}

/// The most specific message in an `image` error: for decoding and encoding errors the
/// underlying codec's message ("Invalid PNG signature.") rather than the wrapper's.
fn image_reason(e: &image::ImageError) -> String {
    use std::error::Error;
    let text = match e {
        image::ImageError::Decoding(d) => {
            d.source().map_or_else(|| d.to_string(), |s| s.to_string())
        }
        image::ImageError::Encoding(d) => {
            d.source().map_or_else(|| d.to_string(), |s| s.to_string())
        }
        other => other.to_string(),
    };
    tidy(&text)
}

pub use crate::files::{check_output, same_file};

/// Writes `img` as a PNG file at `path` with [`crate::files::write_atomic`]: never a partial
/// file, never through a link, never over something that is not a regular file. On any failure
/// an existing file at `path` is left untouched and no temporary file remains. The parent
/// directory must exist; it is not created.
pub fn write_png_atomic(path: &Path, img: &Rgb8Image) -> Result<(), ImageError> {
    if let Some(problem) = img.buffer_problem() {
        return Err(ImageError::Write {
            path: path.to_path_buf(),
            reason: problem,
        });
    }
    crate::files::write_atomic(path, |w| encode_png(w, img))?;
    Ok(())
}

/// `img` encoded as a PNG file in memory (for standard output).
pub fn png_bytes(img: &Rgb8Image) -> Result<Vec<u8>, ImageError> {
    let fail = |reason: String| ImageError::Write {
        path: PathBuf::from("-"),
        reason,
    };
    if let Some(problem) = img.buffer_problem() {
        return Err(fail(problem));
    }
    let mut bytes = Vec::new();
    encode_png(&mut bytes, img).map_err(fail)?;
    Ok(bytes)
}

/// Encodes into `out`; the error is a message for [`ImageError::Write`].
fn encode_png(out: &mut dyn Write, img: &Rgb8Image) -> Result<(), String> {
    image::codecs::png::PngEncoder::new(out)
        .write_image(
            &img.data,
            img.width,
            img.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| image_reason(&e))
}

/// Reads an image file (PNG, JPEG or BMP, recognised by its contents, falling back to the
/// extension) and converts it to 8-bit RGB: 16-bit channels are scaled down, grey is copied
/// to all three channels, and alpha is dropped (not composited). Broken or truncated files give
/// [`ImageError::Read`], never a panic.
///
/// Like a scene file, the file must be a regular file of at most
/// [`crate::files::MAX_INPUT_BYTES`] (a FIFO or a device is refused without being read), and
/// like a render, the image may have at most [`MAX_PIXELS`] pixels, which is checked from its
/// header before anything is decoded.
pub fn read_png(path: &Path) -> Result<Rgb8Image, ImageError> {
    let fail = |reason: String| ImageError::Read {
        path: path.to_path_buf(),
        reason,
    };
    let file = crate::files::open_input(path, crate::files::MAX_INPUT_BYTES)
        .map_err(|r| fail(tidy(&r)))?;
    let mut reader = image::ImageReader::new(std::io::BufReader::new(file));
    if let Ok(format) = image::ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let decoder = reader
        .with_guessed_format()
        .map_err(|e| fail(tidy(&e.to_string())))?
        .into_decoder()
        .map_err(|e| fail(image_reason(&e)))?;
    let (width, height) = image::ImageDecoder::dimensions(&decoder);
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_PIXELS {
        return Err(fail(format!(
            "a {width}x{height} image is too large to compare: {pixels} pixels, at most {MAX_PIXELS} (e.g. 8192x8192)"
        )));
    }
    let decoded = image::DynamicImage::from_decoder(decoder).map_err(|e| fail(image_reason(&e)))?;
    let rgb = decoded.into_rgb8();
    Ok(Rgb8Image {
        width: rgb.width(),
        height: rgb.height(),
        data: rgb.into_raw(),
    })
}

/// Factor by which [`diff`] multiplies each channel's absolute difference in the difference
/// image (then clamped to 255), so that a one-level difference shows as 16, not as black.
pub const DIFF_AMPLIFICATION: u32 = 16;

/// Comparison of two equally sized images, as reported by the course's compare tool.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffStats {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height`.
    pub pixels: u64,
    /// Pixels whose three channels are all equal.
    pub identical: u64,
    /// Pixels whose largest channel difference is at most 1 (includes the identical ones).
    pub within_one: u64,
    /// Largest absolute difference over all channels of all pixels, in 8-bit levels.
    pub max_diff: u8,
    /// Mean over all channel values (3 per pixel) of `(a - b)^2`, in squared 8-bit levels;
    /// 0 for empty images.
    pub mean_square: f64,
}

impl DiffStats {
    /// Percentage of identical pixels; 100 for empty images.
    pub fn identical_pct(&self) -> f64 {
        percent(self.identical, self.pixels)
    }

    /// Percentage of pixels within one level; 100 for empty images.
    pub fn within_one_pct(&self) -> f64 {
        percent(self.within_one, self.pixels)
    }
}

fn percent(part: u64, whole: u64) -> f64 {
    if whole == 0 {
        100.0
    } else {
        100.0 * part as f64 / whole as f64
    }
}

/// Compares `a` with `b` pixel by pixel.
///
/// Returns the statistics and a difference image whose channels are
/// `min(255, |a - b| * DIFF_AMPLIFICATION)`. The sizes must match ([`ImageError::SizeMismatch`]),
/// and each `data` must have the length its size needs ([`ImageError::InvalidImage`]).
pub fn diff(a: &Rgb8Image, b: &Rgb8Image) -> Result<(DiffStats, Rgb8Image), ImageError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(ImageError::SizeMismatch {
            left: (a.width, a.height),
            right: (b.width, b.height),
        });
    }
    for img in [a, b] {
        if let Some(reason) = img.buffer_problem() {
            return Err(ImageError::InvalidImage { reason });
        }
    }

    let mut out = Rgb8Image::new(a.width, a.height);
    let (mut identical, mut within_one, mut max_diff, mut sum_sq) = (0u64, 0u64, 0u8, 0u64);
    for ((pa, pb), po) in a
        .data
        .chunks_exact(3)
        .zip(b.data.chunks_exact(3))
        .zip(out.data.chunks_exact_mut(3))
    {
        let mut pixel_max = 0u8;
        for c in 0..3 {
            let d = pa[c].abs_diff(pb[c]);
            pixel_max = pixel_max.max(d);
            sum_sq += u64::from(d) * u64::from(d);
            po[c] = (u32::from(d) * DIFF_AMPLIFICATION).min(255) as u8;
        }
        identical += u64::from(pixel_max == 0);
        within_one += u64::from(pixel_max <= 1);
        max_diff = max_diff.max(pixel_max);
    }

    let pixels = u64::from(a.width) * u64::from(a.height);
    let mean_square = if pixels == 0 {
        0.0
    } else {
        sum_sq as f64 / (3 * pixels) as f64
    };
    let stats = DiffStats {
        width: a.width,
        height: a.height,
        pixels,
        identical,
        within_one,
        max_diff,
        mean_square,
    };
    Ok((stats, out))
}

/// Percentage with two decimals, truncated (not rounded) so that "100.00 %" means every pixel.
fn format_percent(part: u64, whole: u64) -> String {
    if whole == 0 {
        return "100.00".to_string();
    }
    let hundredths = u128::from(part) * 10_000 / u128::from(whole);
    format!("{}.{:02}", hundredths / 100, hundredths % 100)
}

/// Human-readable report, four lines each ending in `\n`:
///
/// ```text
/// identical: 99.87 % (89883 of 90000)
/// within one level: 99.99 % (89990 of 90000)
/// max difference: 3
/// mean square deviation: 0.0123
/// ```
///
/// Percentages are truncated to two decimals, so 89999 of 90000 shows as 99.99 %, never 100.00 %.
pub fn format_diff_report(stats: &DiffStats) -> String {
    format!(
        "identical: {} % ({} of {})\n\
         within one level: {} % ({} of {})\n\
         max difference: {}\n\
         mean square deviation: {:.4}\n",
        format_percent(stats.identical, stats.pixels),
        stats.identical,
        stats.pixels,
        format_percent(stats.within_one, stats.pixels),
        stats.within_one,
        stats.pixels,
        stats.max_diff,
        stats.mean_square,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_byte_boundaries() {
        assert_eq!(to_byte(0.0), 0);
        assert_eq!(to_byte(1.0), 255);
        // 255 * 0.999 = 254.745: truncation gives 254 where rounding would give 255.
        assert_eq!(to_byte(0.999), 254);
        // 0.5 * 255 = 127.5: truncation gives 127, rounding 128.
        assert_eq!(to_byte(0.5), 127);
        assert_eq!(to_byte(-1.0), 0);
        assert_eq!(to_byte(2.0), 255);
        assert_eq!(to_byte(f64::INFINITY), 255);
        assert_eq!(to_byte(f64::NEG_INFINITY), 0);
        assert_eq!(to_byte(f64::NAN), 0);
        assert_eq!(to_byte(-f64::NAN), 0);
    }

    #[test]
    fn to_byte_one_level_is_exact_in_f64() {
        // 1/255 is not representable, but in f64 the product 255 * (1/255) rounds to exactly
        // 1.0 (checked here), so it becomes 1, not 0.
        let c = 1.0f64 / 255.0;
        assert_eq!(255.0 * c, 1.0);
        assert_eq!(to_byte(c), 1);
        // The next double below 1/255 gives a product just under 1, which truncates to 0.
        let below = f64::from_bits(c.to_bits() - 1);
        assert!(255.0 * below < 1.0);
        assert_eq!(to_byte(below), 0);
        // Every k/255 maps back to k in f64 (with truncation this is not automatic).
        for k in 0..=255u8 {
            assert_eq!(to_byte(f64::from(k) / 255.0), k, "k = {k}");
        }
    }

    #[test]
    fn image_layout_is_row_major_from_the_top() {
        let mut img = Rgb8Image::new(3, 2);
        assert_eq!(img.data, vec![0; 18]);
        img.set(1, 0, [1, 2, 3]);
        img.set(0, 1, [4, 5, 6]);
        img.set(2, 1, [7, 8, 9]);
        assert_eq!(&img.data[3..6], &[1, 2, 3]);
        assert_eq!(&img.data[9..12], &[4, 5, 6]);
        assert_eq!(&img.data[15..18], &[7, 8, 9]);
        assert_eq!(img.get(1, 0), [1, 2, 3]);
        assert_eq!(img.get(0, 1), [4, 5, 6]);
        assert_eq!(img.get(2, 1), [7, 8, 9]);
        assert_eq!(img.get(0, 0), [0, 0, 0]);
    }

    #[test]
    #[should_panic(expected = "outside a 3x2 image")]
    fn get_past_the_row_end_panics_instead_of_wrapping() {
        // (3, 0) would be the in-buffer pixel (0, 1) if only the buffer length were checked.
        let img = Rgb8Image::new(3, 2);
        img.get(3, 0);
    }

    #[test]
    #[should_panic(expected = "outside a 3x2 image")]
    fn set_below_the_last_row_panics() {
        let mut img = Rgb8Image::new(3, 2);
        img.set(0, 2, [1, 1, 1]);
    }

    fn image_from(width: u32, height: u32, pixels: &[[u8; 3]]) -> Rgb8Image {
        Rgb8Image {
            width,
            height,
            data: pixels.concat(),
        }
    }

    #[test]
    fn diff_statistics_by_hand() {
        // Pixel 0 identical, pixel 1 off by one in one channel, pixel 2 off by (1, 1, 1),
        // pixel 3 off by (3, 0, 2) in both directions.
        let a = image_from(2, 2, &[[10, 20, 30], [0, 0, 0], [5, 5, 5], [100, 50, 7]]);
        let b = image_from(2, 2, &[[10, 20, 30], [0, 1, 0], [6, 4, 6], [97, 50, 9]]);
        let (stats, out) = diff(&a, &b).unwrap();
        assert_eq!(stats.width, 2);
        assert_eq!(stats.height, 2);
        assert_eq!(stats.pixels, 4);
        assert_eq!(stats.identical, 1);
        assert_eq!(stats.within_one, 3);
        assert_eq!(stats.max_diff, 3);
        // Squares: 0+0+0, 0+1+0, 1+1+1, 9+0+4 = 17 over 12 channel values.
        assert_eq!(stats.mean_square, 17.0 / 12.0);
        assert_eq!(stats.identical_pct(), 25.0);
        assert_eq!(stats.within_one_pct(), 75.0);
        // Difference image: |a-b| * 16.
        assert_eq!(out.width, 2);
        assert_eq!(out.height, 2);
        assert_eq!(out.get(0, 0), [0, 0, 0]);
        assert_eq!(out.get(1, 0), [0, 16, 0]);
        assert_eq!(out.get(0, 1), [16, 16, 16]);
        assert_eq!(out.get(1, 1), [48, 0, 32]);
    }

    #[test]
    fn diff_is_symmetric_and_clamps_amplification() {
        let a = image_from(3, 1, &[[0, 255, 16], [200, 0, 0], [15, 16, 17]]);
        let b = image_from(3, 1, &[[255, 0, 0], [184, 0, 1], [0, 0, 0]]);
        let (ab, out_ab) = diff(&a, &b).unwrap();
        let (ba, out_ba) = diff(&b, &a).unwrap();
        assert_eq!(ab, ba);
        assert_eq!(out_ab, out_ba);
        assert_eq!(ab.max_diff, 255);
        assert_eq!(ab.identical, 0);
        assert_eq!(ab.within_one, 0);
        // 255*16 and 16*16 clamp to 255; 15*16 = 240 is the largest unclamped value.
        assert_eq!(out_ab.get(0, 0), [255, 255, 255]);
        assert_eq!(out_ab.get(1, 0), [255, 0, 16]);
        assert_eq!(out_ab.get(2, 0), [240, 255, 255]);
        let sq: u64 = [255u64, 255, 16, 16, 0, 1, 15, 16, 17]
            .iter()
            .map(|d| d * d)
            .sum();
        assert_eq!(ab.mean_square, sq as f64 / 9.0);
    }

    #[test]
    fn diff_of_identical_images() {
        let a = image_from(2, 1, &[[1, 2, 3], [4, 5, 6]]);
        let (stats, out) = diff(&a, &a.clone()).unwrap();
        assert_eq!(
            (stats.identical, stats.within_one, stats.max_diff),
            (2, 2, 0)
        );
        assert_eq!(stats.mean_square, 0.0);
        assert_eq!(out, Rgb8Image::new(2, 1));
    }

    #[test]
    fn diff_of_empty_images_has_no_nan() {
        let (stats, out) = diff(&Rgb8Image::new(0, 5), &Rgb8Image::new(0, 5)).unwrap();
        assert_eq!(stats.pixels, 0);
        assert_eq!(stats.mean_square, 0.0);
        assert_eq!(stats.identical_pct(), 100.0);
        assert_eq!(stats.within_one_pct(), 100.0);
        assert!(out.data.is_empty());
    }

    #[test]
    fn diff_rejects_different_sizes_naming_both() {
        // Same pixel count, different shape: a length check alone would not catch it.
        let err = diff(&Rgb8Image::new(4, 3), &Rgb8Image::new(3, 4)).unwrap_err();
        assert!(matches!(
            err,
            ImageError::SizeMismatch {
                left: (4, 3),
                right: (3, 4)
            }
        ));
        assert_eq!(
            err.to_string(),
            "cannot compare images of different sizes: 4x3 and 3x4"
        );
    }

    #[test]
    fn diff_rejects_inconsistent_buffers() {
        let good = Rgb8Image::new(2, 2);
        let bad = Rgb8Image {
            width: 2,
            height: 2,
            data: vec![0; 11],
        };
        let err = diff(&good, &bad).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid image: pixel buffer holds 11 bytes, a 2x2 RGB image needs 12"
        );
    }

    fn stats(pixels: u64, identical: u64, within_one: u64, max_diff: u8, ms: f64) -> DiffStats {
        DiffStats {
            width: 300,
            height: 300,
            pixels,
            identical,
            within_one,
            max_diff,
            mean_square: ms,
        }
    }

    #[test]
    fn report_format() {
        let report = format_diff_report(&stats(90000, 89883, 89990, 3, 0.0123));
        assert_eq!(
            report,
            "identical: 99.87 % (89883 of 90000)\n\
             within one level: 99.98 % (89990 of 90000)\n\
             max difference: 3\n\
             mean square deviation: 0.0123\n"
        );
    }

    #[test]
    fn report_percentages_truncate_so_100_means_all() {
        // 89999/90000 = 99.9989 %: rounding would print 100.00.
        let report = format_diff_report(&stats(90000, 89999, 90000, 1, 1.0 / 270000.0));
        assert_eq!(
            report,
            "identical: 99.99 % (89999 of 90000)\n\
             within one level: 100.00 % (90000 of 90000)\n\
             max difference: 1\n\
             mean square deviation: 0.0000\n"
        );
        let report = format_diff_report(&stats(3, 1, 2, 200, 2.0 / 3.0));
        assert!(
            report.starts_with("identical: 33.33 % (1 of 3)\nwithin one level: 66.66 % (2 of 3)\n")
        );
        assert!(report.ends_with("mean square deviation: 0.6667\n"));
    }

    #[test]
    fn report_for_empty_images() {
        let report = format_diff_report(&stats(0, 0, 0, 0, 0.0));
        assert!(report.starts_with("identical: 100.00 % (0 of 0)\n"));
    }

    #[test]
    fn write_rejects_inconsistent_buffer_before_touching_disk() {
        let bad = Rgb8Image {
            width: 2,
            height: 1,
            data: vec![0; 5],
        };
        // The directory does not exist either: the buffer check must come first and the
        // message must still name the file.
        let err = write_png_atomic(Path::new("/nonexistent-raystep-dir/x.png"), &bad).unwrap_err();
        assert_eq!(
            err.to_string(),
            "cannot write '/nonexistent-raystep-dir/x.png': pixel buffer holds 5 bytes, a 2x1 RGB image needs 6"
        );
    }
}
