//! Materials of the Trace shading model and their evaluation at a hit point.
//!
//! A [`Material`] is what the scene file says (constants or texture maps); a [`Shading`] is the
//! material evaluated at one hit (textures looked up, per-vertex materials interpolated), with plain
//! numbers only. The tracer shades with a `Shading`, and the ray tree records it.

use std::sync::Arc;

use glam::{DVec2, DVec3};

use crate::scene::Texture;

/// A colour parameter: a constant or a texture looked up at the hit's uv.
#[derive(Debug, Clone, PartialEq)]
pub enum ColorParam {
    Const(DVec3),
    Map(Arc<Texture>),
}

/// A scalar parameter (`shininess`, `index`): a constant or the luminance of a texture.
#[derive(Debug, Clone, PartialEq)]
pub enum ScalarParam {
    Const(f64),
    Map(Arc<Texture>),
}

impl Default for ColorParam {
    fn default() -> Self {
        ColorParam::Const(DVec3::ZERO)
    }
}

impl ColorParam {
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
    pub emissive: ColorParam,
    pub ambient: ColorParam,
    pub specular: ColorParam,
    pub diffuse: ColorParam,
    pub reflective: ColorParam,
    pub transmissive: ColorParam,
    pub shininess: ScalarParam,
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
    pub ke: DVec3,
    pub ka: DVec3,
    pub ks: DVec3,
    pub kd: DVec3,
    pub kr: DVec3,
    pub kt: DVec3,
    pub shininess: f64,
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

    pub fn is_reflective(&self) -> bool {
        self.kr != DVec3::ZERO
    }

    pub fn is_transmissive(&self) -> bool {
        self.kt != DVec3::ZERO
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
