//! What an image is asked for: its size, the options of the trace, and the limits a render or a
//! ray tree refuses; and the primary ray of one pixel under them.

use glam::DVec3;

use crate::trace::{MAX_RECURSION, Recorder, TraceOptions, Tracer};
use crate::world::World;

/// Image size and what to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// What to simulate.
    pub opts: TraceOptions,
}

/// Settings a render or a tree refuses, each with the message the command prints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// The width is 0 or above [`MAX_SIDE`].
    #[error("width {0} is out of range (1 to {MAX_SIDE})")]
    Width(u32),
    /// The height that follows from the width and the camera is 0 or above [`MAX_SIDE`].
    #[error("image height {height} (from width {width} and aspect ratio {}) is out of range (1 to {MAX_SIDE})", crate::text::number(*.aspect))]
    Height {
        /// The height that followed.
        height: u32,
        /// The width asked for.
        width: u32,
        /// The camera's aspect ratio.
        aspect: f64,
    },
    /// The recursion depth is above [`MAX_RECURSION`].
    #[error("depth {0} is out of range (0 to {MAX_RECURSION})")]
    Depth(u32),
    /// The adaptive threshold is negative or not a number.
    #[error("--threshold {0} is not a non-negative number")]
    Threshold(f64),
    /// A whole image of more than [`MAX_PIXELS`].
    #[error("a {width}x{height} image is too large to render: {} pixels, at most {MAX_PIXELS} (e.g. 8192x8192)", u64::from(*.width) * u64::from(*.height))]
    TooManyPixels {
        /// The image width.
        width: u32,
        /// The image height.
        height: u32,
    },
}

impl RenderSettings {
    /// Settings for a `width`-wide image of `world` (the height follows from the camera), once
    /// both sides, the depth and the threshold are in range. A tree may be asked of any such
    /// image; a whole render checks [`RenderSettings::check_whole_image`] too.
    pub fn new(world: &World, width: u32, opts: TraceOptions) -> Result<Self, SettingsError> {
        if width == 0 || width > MAX_SIDE {
            return Err(SettingsError::Width(width));
        }
        let camera = &world.scene.camera;
        let height = camera.height_for_width(width);
        if height == 0 || height > MAX_SIDE {
            let aspect = camera.aspect;
            return Err(SettingsError::Height {
                height,
                width,
                aspect,
            });
        }
        if opts.max_depth > MAX_RECURSION {
            return Err(SettingsError::Depth(opts.max_depth));
        }
        if !(opts.threshold.is_finite() && opts.threshold >= 0.0) {
            return Err(SettingsError::Threshold(opts.threshold));
        }
        Ok(RenderSettings {
            width,
            height,
            opts,
        })
    }

    /// Refuses, before any memory is taken for it, a whole image of more than [`MAX_PIXELS`].
    pub fn check_whole_image(&self) -> Result<(), SettingsError> {
        check_pixels(self.width, self.height)
    }

    /// The course's sizing: the height follows from the width and the camera's aspect ratio.
    pub fn for_width(world: &World, width: u32, opts: TraceOptions) -> RenderSettings {
        RenderSettings {
            width,
            height: world.scene.camera.height_for_width(width),
            opts,
        }
    }
}

/// Refuses, before any memory is taken for it, a whole `width x height` image of more than
/// [`MAX_PIXELS`].
pub fn check_pixels(width: u32, height: u32) -> Result<(), SettingsError> {
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(SettingsError::TooManyPixels { width, height });
    }
    Ok(())
}

/// The largest image side raystep renders (a guard against absurd sizes).
pub const MAX_SIDE: u32 = 16384;

/// The most pixels a whole-image render may have: a render keeps 27 bytes per pixel (the linear
/// colour and the bytes), so this is about 1.8 GB. 8192x8192 or 16384x4096; a single pixel's ray
/// tree may be asked of any image up to [`MAX_SIDE`] a side.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Traces the primary ray of one PNG pixel with any recorder.
pub fn trace_pixel<'w, R: Recorder>(
    world: &'w World,
    s: &RenderSettings,
    x: u32,
    y: u32,
    rec: R,
) -> (DVec3, Tracer<'w, R>) {
    let mut tracer = Tracer::new(world, s.opts, rec);
    let c = tracer.trace_primary(
        world
            .scene
            .camera
            .primary_direction(s.width, s.height, x, y),
    );
    (c, tracer)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_checked_by_the_library() {
        let world = World::new(crate::builtin::whitted().unwrap());
        let opts = |max_depth, threshold| TraceOptions {
            max_depth,
            threshold,
            ..TraceOptions::default()
        };
        let s = RenderSettings::new(&world, 300, opts(MAX_RECURSION, 0.0)).unwrap();
        assert_eq!(
            (s.width, s.height),
            (300, world.scene.camera.height_for_width(300))
        );
        let err = |w, d, t| RenderSettings::new(&world, w, opts(d, t)).unwrap_err();
        assert_eq!(err(0, 3, 0.0), SettingsError::Width(0));
        assert_eq!(
            err(MAX_SIDE + 1, 3, 0.0),
            SettingsError::Width(MAX_SIDE + 1)
        );
        assert_eq!(err(300, MAX_RECURSION + 1, 0.0), SettingsError::Depth(65));
        assert_eq!(
            err(300, 3, -1.0).to_string(),
            "--threshold -1 is not a non-negative number"
        );
        assert!(matches!(err(300, 3, f64::NAN), SettingsError::Threshold(_)));
        // 8192 x 8192 is the most a whole image may have; the tree of one pixel has no such limit.
        let big = RenderSettings::new(&world, 16384, opts(3, 0.0)).unwrap();
        assert!(big.check_whole_image().is_err());
        assert_eq!(check_pixels(8192, 8192), Ok(()));
        assert!(check_pixels(8192, 8193).is_err());
    }
}
