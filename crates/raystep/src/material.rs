//! Materials of the Trace shading model and their evaluation at a hit point.
//!
//! A [`Material`] is what the scene file says (constants or texture maps); a [`Shading`] is the
//! material evaluated at one hit (textures looked up, per-vertex materials interpolated), with plain
//! numbers only. The tracer shades with a `Shading`, and the ray tree records it.

use std::sync::Arc;

use glam::{DVec2, DVec3};

/// A colour parameter: a constant or a texture looked up at the hit's uv.
#[derive(Debug, Clone, PartialEq)]
pub enum ColorParam {
    /// The same colour everywhere.
    Const(DVec3),
    /// The texture's colour at the hit's uv.
    Map(Arc<Texture>),
}

/// A scalar parameter (`shininess`, `index`): a constant or the luminance of a texture.
#[derive(Debug, Clone, PartialEq)]
pub enum ScalarParam {
    /// The same value everywhere.
    Const(f64),
    /// The luminance of the texture at the hit's uv.
    Map(Arc<Texture>),
}

impl Default for ColorParam {
    fn default() -> Self {
        ColorParam::Const(DVec3::ZERO)
    }
}

impl ColorParam {
    /// The colour at `uv`.
    #[inline]
    pub fn eval(&self, uv: DVec2) -> DVec3 {
        match self {
            ColorParam::Const(c) => *c,
            ColorParam::Map(t) => t.sample(uv),
        }
    }

    /// True if this parameter is zero everywhere (a constant zero; a map is assumed non-zero).
    pub fn is_zero(&self) -> bool {
        matches!(self, ColorParam::Const(c) if *c == DVec3::ZERO)
    }

    /// Whether the colour comes from a texture.
    pub fn is_map(&self) -> bool {
        matches!(self, ColorParam::Map(_))
    }
}

/// `0.299 R + 0.587 G + 0.114 B`, the luminance the course uses for texture-mapped scalars.
#[inline]
pub fn luminance(c: DVec3) -> f64 {
    0.299 * c.x + 0.587 * c.y + 0.114 * c.z
}

/// A material as written in the scene: `Material()` defaults are all-zero colours, shininess 0,
/// index 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// `emissive`: light the surface gives off (`ke`).
    pub emissive: ColorParam,
    /// `ambient`: reflectance of the ambient light (`ka`).
    pub ambient: ColorParam,
    /// `specular`: Blinn-Phong highlight colour (`ks`).
    pub specular: ColorParam,
    /// `diffuse`: Lambertian reflectance (`kd`).
    pub diffuse: ColorParam,
    /// `reflective`: mirror reflectance (`kr`).
    pub reflective: ColorParam,
    /// `transmissive`: transmittance (`kt`).
    pub transmissive: ColorParam,
    /// `shininess`: the Blinn-Phong exponent (a texture gives `128 * luminance`).
    pub shininess: ScalarParam,
    /// `index`: index of refraction.
    pub index: ScalarParam,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            emissive: ColorParam::default(),
            ambient: ColorParam::default(),
            specular: ColorParam::default(),
            diffuse: ColorParam::default(),
            reflective: ColorParam::default(),
            transmissive: ColorParam::default(),
            shininess: ScalarParam::Const(0.0),
            index: ScalarParam::Const(1.0),
        }
    }
}

impl Material {
    /// Evaluates every parameter at `uv`. A texture-mapped shininess is `128 * luminance`, as in the
    /// course's `Material::shininess`.
    pub fn eval(&self, uv: DVec2) -> Shading {
        Shading {
            ke: self.emissive.eval(uv),
            ka: self.ambient.eval(uv),
            ks: self.specular.eval(uv),
            kd: self.diffuse.eval(uv),
            kr: self.reflective.eval(uv),
            kt: self.transmissive.eval(uv),
            shininess: match &self.shininess {
                ScalarParam::Const(s) => *s,
                ScalarParam::Map(t) => 128.0 * luminance(t.sample(uv)),
            },
            index: match &self.index {
                ScalarParam::Const(s) => *s,
                ScalarParam::Map(t) => luminance(t.sample(uv)),
            },
        }
    }

    /// Whether any parameter is a texture map (evaluating it then needs texture coordinates).
    pub fn uses_texture(&self) -> bool {
        [
            &self.emissive,
            &self.ambient,
            &self.specular,
            &self.diffuse,
            &self.reflective,
            &self.transmissive,
        ]
        .iter()
        .any(|p| p.is_map())
            || matches!(self.shininess, ScalarParam::Map(_))
            || matches!(self.index, ScalarParam::Map(_))
    }
}

/// A material evaluated at one point: the numbers the shading equation uses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shading {
    /// Emissive colour.
    pub ke: DVec3,
    /// Ambient reflectance.
    pub ka: DVec3,
    /// Specular reflectance.
    pub ks: DVec3,
    /// Diffuse reflectance.
    pub kd: DVec3,
    /// Mirror reflectance.
    pub kr: DVec3,
    /// Transmittance.
    pub kt: DVec3,
    /// The Blinn-Phong exponent.
    pub shininess: f64,
    /// Index of refraction.
    pub index: f64,
}

impl Shading {
    /// Barycentric blend `a*x + b*y + c*z` of three evaluated materials (per-vertex materials).
    pub fn blend(m: [&Shading; 3], w: [f64; 3]) -> Shading {
        let v = |f: fn(&Shading) -> DVec3| f(m[0]) * w[0] + f(m[1]) * w[1] + f(m[2]) * w[2];
        let s = |f: fn(&Shading) -> f64| f(m[0]) * w[0] + f(m[1]) * w[1] + f(m[2]) * w[2];
        Shading {
            ke: v(|m| m.ke),
            ka: v(|m| m.ka),
            ks: v(|m| m.ks),
            kd: v(|m| m.kd),
            kr: v(|m| m.kr),
            kt: v(|m| m.kt),
            shininess: s(|m| m.shininess),
            index: s(|m| m.index),
        }
    }

    /// Whether reflected rays are spawned (`kr` not zero).
    pub fn is_reflective(&self) -> bool {
        self.kr != DVec3::ZERO
    }

    /// Whether refracted rays are spawned (`kt` not zero).
    pub fn is_transmissive(&self) -> bool {
        self.kt != DVec3::ZERO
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
    /// The file name as the scene wrote it (for messages and dumps).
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

    /// Width in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_material_matches_course_defaults() {
        let s = Material::default().eval(DVec2::ZERO);
        assert_eq!(s.kd, DVec3::ZERO);
        assert_eq!(s.shininess, 0.0);
        assert_eq!(s.index, 1.0);
    }

    #[test]
    fn luminance_weights_sum_to_one() {
        assert!((luminance(DVec3::ONE) - 1.0).abs() < 1e-15);
        assert_eq!(luminance(DVec3::new(1.0, 0.0, 0.0)), 0.299);
    }

    #[test]
    fn blend_is_barycentric() {
        let a = Shading {
            kd: DVec3::X,
            index: 1.0,
            ..Default::default()
        };
        let b = Shading {
            kd: DVec3::Y,
            index: 2.0,
            ..Default::default()
        };
        let c = Shading {
            kd: DVec3::Z,
            index: 3.0,
            ..Default::default()
        };
        let m = Shading::blend([&a, &b, &c], [0.5, 0.25, 0.25]);
        assert_eq!(m.kd, DVec3::new(0.5, 0.25, 0.25));
        assert_eq!(m.index, 1.75);
    }

    #[test]
    fn mapped_shininess_is_128_times_luminance() {
        // One grey texel of 51 / 255 = 0.2.
        let t = Arc::new(Texture::from_rgb8("t".into(), 1, 1, vec![51; 3]).unwrap());
        let m = Material {
            shininess: ScalarParam::Map(t),
            ..Default::default()
        };
        assert!((m.eval(DVec2::ZERO).shininess - 25.6).abs() < 1e-12);
    }
}
