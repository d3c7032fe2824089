//! The validated scene: what the parser produces and the tracer reads.
//!
//! Everything here is in `f64` (glam's `DVec3`/`DMat4`): the course's sample solution computes in
//! double precision, and pixel parity at 8 bits depends on it near silhouettes and shadow terminators.
//!
//! Objects keep their local geometry (unit sphere, unit box, ...) plus a [`Transform`]; rays enter an
//! object through its inverse matrix, as the lecture says, and normals leave it by the inverse transpose.

use std::sync::Arc;

use glam::{DMat3, DMat4, DVec2, DVec3};

use crate::material::Material;
use crate::mesh::Mesh;

/// Where something came from in a scene file: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    pub line: u32,
    pub col: u32,
}

/// An affine object-to-world transform with its inverse and normal matrix cached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Maps object-local points to world points (column vectors, translation in the 4th column).
    pub world_from_object: DMat4,
    /// The inverse: maps world points into object space. Rays enter objects through this.
    pub object_from_world: DMat4,
    /// `(M3x3)^-T`: maps object-space normals to world-space normals (then normalize).
    pub normal_to_world: DMat3,
    /// True when `world_from_object` is the identity (lets the tracer skip two matrix products).
    pub is_identity: bool,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        world_from_object: DMat4::IDENTITY,
        object_from_world: DMat4::IDENTITY,
        normal_to_world: DMat3::IDENTITY,
        is_identity: true,
    };

    /// Builds a transform from an object-to-world matrix. Returns `None` when the matrix cannot be
    /// inverted reliably (zero or near-zero determinant, or non-finite entries).
    pub fn new(world_from_object: DMat4) -> Option<Transform> {
        if !world_from_object.is_finite() {
            return None;
        }
        let m3 = DMat3::from_mat4(world_from_object);
        let det = m3.determinant();
        // Relative test: the determinant is compared with the product of the column lengths, so a
        // uniformly tiny scale (1e-6) is fine while a collapsed axis is not.
        let scale = m3.x_axis.length() * m3.y_axis.length() * m3.z_axis.length();
        if !(det.is_finite() && scale > 0.0 && det.abs() > 1e-12 * scale) {
            return None;
        }
        let object_from_world = world_from_object.inverse();
        if !object_from_world.is_finite() {
            return None;
        }
        let normal_to_world = m3.inverse().transpose();
        Some(Transform {
            world_from_object,
            object_from_world,
            normal_to_world,
            is_identity: world_from_object == DMat4::IDENTITY,
        })
    }

    /// World point to object space.
    #[inline]
    pub fn point_to_object(&self, p: DVec3) -> DVec3 {
        self.object_from_world.transform_point3(p)
    }

    /// World direction to object space (not normalized).
    #[inline]
    pub fn vector_to_object(&self, v: DVec3) -> DVec3 {
        self.object_from_world.transform_vector3(v)
    }

    /// Object point to world space.
    #[inline]
    pub fn point_to_world(&self, p: DVec3) -> DVec3 {
        self.world_from_object.transform_point3(p)
    }

    /// Object-space normal to a unit world-space normal (by `M^-T`).
    #[inline]
    pub fn normal_to_world(&self, n: DVec3) -> DVec3 {
        (self.normal_to_world * n).normalize()
    }
}

/// The closed set of primitives of the format, in their local frames (see the spec, §1.6).
#[derive(Debug, Clone)]
pub enum Shape {
    /// Unit sphere at the origin.
    Sphere,
    /// Axis-aligned cube `[-0.5, 0.5]^3`.
    Box,
    /// The square `z = 0`, `x, y in [-0.5, 0.5]`.
    Square,
    /// Radius 1 about the z axis, `z in [0, 1]`.
    Cylinder { capped: bool },
    /// Along z, `z in [0, height]`, radius `bottom_radius` at z = 0 and `top_radius` at `z = height`.
    Cone {
        height: f64,
        bottom_radius: f64,
        top_radius: f64,
        capped: bool,
    },
    /// A triangle mesh (shared so that the acceleration structure can reference it).
    Mesh(Arc<Mesh>),
}

impl Shape {
    /// A short lower-case name, as the format spells it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Box => "box",
            Shape::Square => "square",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Cone { .. } => "cone",
            Shape::Mesh(_) => "trimesh",
        }
    }
}

/// One placed primitive. Small (80 bytes): the transform and the material are shared, since
/// scenes of many objects have few distinct ones (every object without a material of its own
/// has the default, every untransformed object the identity).
#[derive(Debug, Clone)]
pub struct Object {
    pub shape: Shape,
    pub transform: Arc<Transform>,
    pub material: Arc<Material>,
    /// Where the primitive's keyword is in the scene file.
    pub span: Span,
    /// The object's `name = "..."`, if it has a non-empty one (the course parses and ignores it;
    /// dumps show it beside the object's index).
    pub name: Option<String>,
}

/// The lights of the format. Ambient light is not a light here: all ambient lights add up into
/// [`Scene::ambient`].
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// `f(d) = min(1, 1 / (a + b d + c d^2))`; defaults a = 0, b = 0, c = 1.
    Point {
        position: DVec3,
        color: DVec3,
        constant: f64,
        linear: f64,
        quadratic: f64,
    },
    /// Light arriving along `direction` (unit, pointing away from the light); no attenuation.
    Directional { direction: DVec3, color: DVec3 },
}

impl Light {
    pub fn color(&self) -> DVec3 {
        match self {
            Light::Point { color, .. } | Light::Directional { color, .. } => *color,
        }
    }

    pub fn kind_name(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Directional { .. } => "directional",
        }
    }
}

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
}

/// A texture image: the 8-bit RGB texels of its file, bottom row first, so `(u, v) = (0, 0)` is
/// the image's bottom-left corner, as the course's image loader does.
///
/// Texels stay bytes (3 per texel, an eighth of three `f64`) and become colours as they are
/// sampled, by the same `byte / 255` the course's loader computes once per texel: the colours,
/// and the bilinear blend of them, are bit for bit those of a texture converted up front.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub name: String,
    width: u32,
    height: u32,
    /// `width * height` RGB triples, row 0 = bottom (never empty).
    texels: Vec<[u8; 3]>,
}

/// `byte / 255` for every byte, divided as the course divides (a product with `1 / 255` rounds
/// differently for some bytes).
const CHANNEL: [f64; 256] = {
    let mut t = [0.0; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = i as f64 / 255.0;
        i += 1;
    }
    t
};

impl Texture {
    /// A `width x height` texture from RGB bytes, bottom row first. `None` if the image is empty
    /// or `rgb` does not hold exactly `3 * width * height` bytes.
    pub fn from_rgb8(name: String, width: u32, height: u32, rgb: Vec<u8>) -> Option<Texture> {
        let n = (width as usize).checked_mul(height as usize)?;
        if n == 0 || n.checked_mul(3) != Some(rgb.len()) {
            return None;
        }
        // The same allocation, seen as triples (a copy only if its capacity is not a multiple
        // of 3, which a decoded image's is).
        let texels = bytemuck::allocation::try_cast_vec(rgb)
            .unwrap_or_else(|(_, rgb)| rgb.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect());
        Some(Texture {
            name,
            width,
            height,
            texels,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The bytes the texels take (3 per texel).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(&self.texels[..])
    }

    /// The colour of texel `(x, y)`, row 0 = bottom, in linear `[0, 1]` RGB.
    #[inline]
    pub fn texel(&self, x: u32, y: u32) -> DVec3 {
        self.texel_at(y as usize * self.width as usize + x as usize)
    }

    #[inline(always)]
    fn texel_at(&self, i: usize) -> DVec3 {
        let p = self.texels[i];
        DVec3::new(
            CHANNEL[p[0] as usize],
            CHANNEL[p[1] as usize],
            CHANNEL[p[2] as usize],
        )
    }

    /// Colour at texture coordinates `(u, v)`: bilinear between texel `floor(u W), floor(v H)` and
    /// its +1 neighbours, with the texel grid at `(u W, v H)` (no half-texel shift) and clamped at
    /// the edges. This is the lookup that reproduces the course's textured reference renders pixel
    /// for pixel (nearest-texel lookups match only 82-89 % of their pixels).
    pub fn sample(&self, uv: DVec2) -> DVec3 {
        let (w, h) = (self.width as usize, self.height as usize);
        let fx = if uv.x.is_finite() {
            (uv.x * w as f64).clamp(0.0, (w - 1) as f64)
        } else {
            0.0
        };
        let fy = if uv.y.is_finite() {
            (uv.y * h as f64).clamp(0.0, (h - 1) as f64)
        } else {
            0.0
        };
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
        let t = |x: usize, y: usize| self.texel_at(y * w + x);
        let bottom = t(x0, y0) * (1.0 - ax) + t(x1, y0) * ax;
        let top = t(x0, y1) * (1.0 - ax) + t(x1, y1) * ax;
        bottom * (1.0 - ay) + top * ay
    }
}

#[cfg(test)]
mod texture_tests {
    use super::*;
    use crate::test_rng::rng;

    fn tex() -> Texture {
        // 2 x 2: bottom row black, white; top row red, blue.
        let rgb = [[0, 0, 0], [255, 255, 255], [255, 0, 0], [0, 0, 255]].concat();
        Texture::from_rgb8("t".into(), 2, 2, rgb).unwrap()
    }

    #[test]
    fn texel_corners_are_exact() {
        let t = tex();
        assert_eq!(t.sample(DVec2::new(0.0, 0.0)), DVec3::ZERO);
        assert_eq!(t.sample(DVec2::new(0.5, 0.0)), DVec3::ONE);
        assert_eq!(t.sample(DVec2::new(0.0, 0.5)), DVec3::X);
        // u = 1 clamps to the last texel.
        assert_eq!(t.sample(DVec2::new(1.0, 1.0)), DVec3::Z);
    }

    #[test]
    fn bilinear_between_texels() {
        let t = tex();
        // u W = 0.5, v H = 0.5: the mean of all four.
        let c = t.sample(DVec2::new(0.25, 0.25));
        assert!((c - (DVec3::ZERO + DVec3::ONE + DVec3::X + DVec3::Z) / 4.0).length() < 1e-15);
        // Halfway along the bottom row only.
        assert_eq!(t.sample(DVec2::new(0.25, 0.0)), DVec3::splat(0.5));
    }

    #[test]
    fn out_of_range_and_nan_coordinates_clamp() {
        let t = tex();
        assert_eq!(t.sample(DVec2::new(-3.0, -1.0)), DVec3::ZERO);
        assert_eq!(t.sample(DVec2::new(f64::NAN, 0.0)), DVec3::ZERO);
    }

    #[test]
    fn sizes_must_agree() {
        assert!(Texture::from_rgb8("t".into(), 2, 2, vec![0; 11]).is_none());
        assert!(Texture::from_rgb8("t".into(), 0, 2, vec![]).is_none());
        assert!(Texture::from_rgb8("t".into(), 1, 1, vec![1, 2, 3]).is_some());
    }

    /// The lookup as it was when texels were converted to colours at load time: `DVec3` texels
    /// of `byte / 255`, blended by the same formula.
    fn f64_texels(rgb: &[u8]) -> Vec<DVec3> {
        rgb.chunks_exact(3)
            .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) / 255.0)
            .collect()
    }

    fn f64_sample(texels: &[DVec3], w: usize, h: usize, uv: DVec2) -> DVec3 {
        let fx = if uv.x.is_finite() {
            (uv.x * w as f64).clamp(0.0, (w - 1) as f64)
        } else {
            0.0
        };
        let fy = if uv.y.is_finite() {
            (uv.y * h as f64).clamp(0.0, (h - 1) as f64)
        } else {
            0.0
        };
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
        let t = |x: usize, y: usize| texels[y * w + x];
        let bottom = t(x0, y0) * (1.0 - ax) + t(x1, y0) * ax;
        let top = t(x0, y1) * (1.0 - ax) + t(x1, y1) * ax;
        bottom * (1.0 - ay) + top * ay
    }

    fn bits(c: DVec3) -> [u64; 3] {
        c.to_array().map(f64::to_bits)
    }

    /// Every byte becomes the colour channel the load-time conversion gave, to the bit.
    #[test]
    fn every_byte_converts_as_the_division_by_255() {
        let all: Vec<u8> = (0..=255u8).flat_map(|b| [b, 255 - b, b / 3]).collect();
        let t = Texture::from_rgb8("t".into(), 16, 16, all.clone()).unwrap();
        let old = f64_texels(&all);
        for (i, want) in old.iter().enumerate() {
            let got = t.texel(i as u32 % 16, i as u32 / 16);
            assert_eq!(bits(got), bits(*want), "byte {i}");
        }
        // The division is not the product with the reciprocal for every byte: the table must be
        // the division's.
        assert!((0..=255).any(|b| b as f64 / 255.0 != b as f64 * (1.0 / 255.0)));
    }

    /// Bilinear samples of random textures, at random, edge, out-of-range and non-finite
    /// coordinates, are bit for bit those of the load-time conversion.
    #[test]
    fn bilinear_samples_match_the_f64_texels_bit_for_bit() {
        let mut r = rng(11);
        for (w, h) in [(1, 1), (1, 7), (5, 1), (3, 4), (64, 37)] {
            let rgb: Vec<u8> = (0..3 * w * h).map(|_| (r() * 256.0) as u8).collect();
            let old = f64_texels(&rgb);
            let t = Texture::from_rgb8("t".into(), w as u32, h as u32, rgb).unwrap();
            let special = [
                0.0,
                -0.0,
                1.0,
                0.5,
                -0.25,
                1.5,
                1e-300,
                f64::NAN,
                f64::INFINITY,
            ];
            for k in 0..20_000 {
                let coord = |r: &mut dyn FnMut() -> f64| {
                    if k % 10 == 0 {
                        special[(r() * special.len() as f64) as usize]
                    } else {
                        r() * 1.2 - 0.1
                    }
                };
                let uv = DVec2::new(coord(&mut r), coord(&mut r));
                assert_eq!(
                    bits(t.sample(uv)),
                    bits(f64_sample(&old, w, h, uv)),
                    "{w}x{h} at {uv}"
                );
            }
        }
    }
}

/// A whole validated scene.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub camera: Camera,
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    /// The sum of all `ambient_light` colours (`I_a`).
    pub ambient: DVec3,
    /// Display name of the scene (file name, or `<built-in>`), control characters escaped.
    pub name: String,
    /// The files read to build the scene, as opened: the scene file, then every texture and OBJ
    /// file (each once). Empty for a scene built from text alone. Outputs must be none of them.
    pub input_files: Vec<std::path::PathBuf>,
}
