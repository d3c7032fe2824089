//! The course's pinhole camera and how a pixel of the image maps onto its image plane.
//!
//! The course samples pixel `(i, j)` at the image-plane point `(i / W, j / H)`, its lower-left
//! corner, with `j = 0` the bottom row; the PNG is written top row first ([`course_coords`]).

use glam::DVec3;

/// The pinhole camera of the format, already orthonormalized (spec §1.9: the sample solution's
/// renders match an orthonormal basis, not the raw 2014 `setLook`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The centre of projection.
    pub eye: DVec3,
    /// Unit viewing direction.
    pub look: DVec3,
    /// Image-plane vector spanning the full width: `x_axis * normalized_height * aspect`.
    pub u: DVec3,
    /// Image-plane vector spanning the full height: `y_axis * normalized_height`.
    pub v: DVec3,
    /// Width / height.
    pub aspect: f64,
    /// `2 tan(fov / 2)`; 1.0 by default (a vertical fov of about 53.13 degrees).
    pub normalized_height: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera::new(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 1.0, 1.0)
            .expect("default camera basis is valid")
    }
}

impl Camera {
    /// Builds the orthonormal camera from a view direction and an up vector. `None` if they are
    /// parallel or zero.
    pub fn new(
        eye: DVec3,
        viewdir: DVec3,
        updir: DVec3,
        aspect: f64,
        normalized_height: f64,
    ) -> Option<Camera> {
        let z = (-viewdir).try_normalize()?;
        let x = updir.cross(z).try_normalize()?;
        let y = z.cross(x).normalize();
        Some(Camera {
            eye,
            look: -z,
            u: x * normalized_height * aspect,
            v: y * normalized_height,
            aspect,
            normalized_height,
        })
    }

    /// Unit direction through the image-plane point `(x, y)` in `[0, 1]^2`, with y = 0 at the bottom.
    #[inline]
    pub fn direction(&self, x: f64, y: f64) -> DVec3 {
        (self.look + (x - 0.5) * self.u + (y - 0.5) * self.v).normalize()
    }

    /// Output height for a given width: `(int)(w / aspect + 0.5)`, as the course does.
    pub fn height_for_width(&self, width: u32) -> u32 {
        ((width as f64 / self.aspect + 0.5) as u32).max(1)
    }

    /// Direction of the primary ray of PNG pixel `(x, y)` (x right, y down from the top-left) in
    /// a `width x height` image: through the pixel's lower-left corner, the course's sample point.
    #[must_use]
    pub fn primary_direction(&self, width: u32, height: u32, x: u32, y: u32) -> DVec3 {
        let (i, j) = course_coords(height, x, y);
        self.direction(i as f64 / width as f64, j as f64 / height as f64)
    }
}

/// The course's `(i, j)` of a PNG pixel: `j` counted from the bottom row.
#[must_use]
pub fn course_coords(height: u32, x: u32, y: u32) -> (u32, u32) {
    (x, height - 1 - y)
}
