//! The optics of one interaction, as the lecture writes it: reflection, Snell's law, Fresnel
//! reflectance, Beer's law, distance attenuation and the Blinn-Phong terms of one light.

use glam::DVec3;

use crate::material::Shading;

/// Fresnel reflectance at transmissive surfaces (beyond the course; `Off` by default).
///
/// The course weights the reflected ray by the constant `kr` and the refracted ray by the constant
/// `kt`. With Fresnel on, at a surface with `kt != 0` the interface reflectance `F(theta_i, n_i,
/// n_t)` moves a share `F` of the transmitted light to the reflected ray:
///
/// ```text
/// kr' = kr + F * kt_i        kt' = (1 - F) * kt_i
/// ```
///
/// where `kt_i` is the interface's transmission colour: `kt` itself, or white when Beer's law is
/// on (then `kt` is the absorption per unit length instead, see [`beer_attenuation`]). So
/// `kr' + kt' = kr + kt_i` (no energy is made or lost at the interface), the scene's own `kr` (a
/// mirror coating) is kept, total internal reflection (`F = 1`) reflects all of `kt_i`, and opaque
/// surfaces (`kt = 0`) are unchanged. Shadow rays keep the course's constant `kt` per crossing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fresnel {
    /// Constant kr and kt (the course).
    #[default]
    Off,
    /// Schlick's approximation `R0 + (1 - R0)(1 - cos)^5`, with the cosine of the larger angle
    /// (the transmitted one when leaving a denser medium).
    Schlick,
    /// The exact dielectric Fresnel equations for unpolarised light, `(Rs + Rp) / 2`.
    Exact,
}

impl Fresnel {
    /// The reflectance at incidence cosine `cos_i` from index `n_i` into `n_t` (1 on TIR).
    #[must_use]
    pub fn reflectance(self, cos_i: f64, n_i: f64, n_t: f64) -> f64 {
        match self {
            Fresnel::Off => 0.0,
            Fresnel::Schlick => schlick(cos_i, n_i, n_t),
            Fresnel::Exact => fresnel_dielectric(cos_i, n_i, n_t),
        }
    }

    /// The mode's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Fresnel::Off => "off",
            Fresnel::Schlick => "schlick",
            Fresnel::Exact => "exact",
        }
    }
}

impl std::str::FromStr for Fresnel {
    type Err = String;

    /// `off`, `schlick` or `exact`.
    fn from_str(s: &str) -> Result<Fresnel, String> {
        match s {
            "off" => Ok(Fresnel::Off),
            "schlick" => Ok(Fresnel::Schlick),
            "exact" => Ok(Fresnel::Exact),
            v => Err(format!("'{v}' is not off, schlick or exact")),
        }
    }
}

/// Schlick's approximation of the Fresnel reflectance. `cos_i` is clamped to `[0, 1]`; the result
/// is 1 on total internal reflection. At normal incidence it is exactly `((n_i - n_t) / (n_i +
/// n_t))^2`.
#[must_use]
pub fn schlick(cos_i: f64, n_i: f64, n_t: f64) -> f64 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let r0 = ((n_i - n_t) / (n_i + n_t)).powi(2);
    let cos = if n_i > n_t {
        // Leaving the denser medium: use the transmitted angle (Shirley), TIR beyond critical.
        let sin2_t = (n_i / n_t).powi(2) * (1.0 - cos_i * cos_i);
        if sin2_t > 1.0 {
            return 1.0;
        }
        (1.0 - sin2_t).sqrt()
    } else {
        cos_i
    };
    r0 + (1.0 - r0) * (1.0 - cos).powi(5)
}

/// The exact Fresnel reflectances `(Rs, Rp)` of a dielectric interface for s- and p-polarised
/// light (both 1 on total internal reflection). `cos_i` is clamped to `[0, 1]`.
#[must_use]
pub fn fresnel_rs_rp(cos_i: f64, n_i: f64, n_t: f64) -> (f64, f64) {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (n_i / n_t).powi(2) * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return (1.0, 1.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (n_i * cos_i - n_t * cos_t) / (n_i * cos_i + n_t * cos_t);
    let rp = (n_t * cos_i - n_i * cos_t) / (n_t * cos_i + n_i * cos_t);
    (rs * rs, rp * rp)
}

/// The exact unpolarised Fresnel reflectance `(Rs + Rp) / 2`.
#[must_use]
pub fn fresnel_dielectric(cos_i: f64, n_i: f64, n_t: f64) -> f64 {
    let (rs, rp) = fresnel_rs_rp(cos_i, n_i, n_t);
    0.5 * (rs + rp)
}

/// Beer's law (beyond the course; [`TraceOptions::beer`](super::TraceOptions::beer)): the
/// fraction of light left after `distance` world units inside a transmissive object, per channel `exp(-sigma d)` with
/// `sigma = -ln kt`. So `kt` is read as the fraction transmitted through **one world unit** of
/// the material (kt = 1: clear, kt = 0: opaque after any positive distance), and the interface
/// itself is clear (before Fresnel). A ray is inside an object's medium after it refracts into
/// it and until it refracts out; reflections inside stay in it. The eye is in air, and a ray that
/// leaves an inner object of a nested pair is taken to be in air (the medium is not a stack).
/// Shadow rays are attenuated by `kt^d` over each stretch between entering and leaving a surface
/// (from their start if they start inside), instead of by `kt` at each crossing.
#[must_use]
pub fn beer_attenuation(kt: DVec3, distance: f64) -> DVec3 {
    let d = distance.max(0.0);
    let kt = kt.max(DVec3::ZERO);
    DVec3::new(kt.x.powf(d), kt.y.powf(d), kt.z.powf(d))
}

/// `x^n` for the specular exponent: `powi` when `n` is a small integer (exact repeated products,
/// the same on every platform), `powf` otherwise.
#[inline]
pub fn spec_pow(x: f64, n: f64) -> f64 {
    if n.fract() == 0.0 && n.abs() <= 1024.0 {
        x.powi(n as i32)
    } else {
        x.powf(n)
    }
}

/// The refractive index of the air around every object: the course's sample solution refracts
/// with `n_air = 1.0003` (the physical value, 1.000293, rounded), not 1; with air of index 1 its
/// refracting scenes are not matched pixel for pixel (measurements: docs/history.md).
pub const AIR_INDEX: f64 = 1.0003;

/// Mirror reflection of `d` about the unit normal `n`: `R = d - 2 (d . N) N`.
#[inline]
pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - 2.0 * d.dot(n) * n
}

/// Snell's law. `n` faces the incoming ray (`d . n <= 0`), `eta = n_i / n_t`. Returns
/// `(cos_i, sin2_t, T)` with `T = None` on total internal reflection (`sin2_t > 1`).
#[inline]
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> (f64, f64, Option<DVec3>) {
    let cos_i = (-d.dot(n)).min(1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t > 1.0 {
        return (cos_i, sin2_t, None);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let t = eta * d + (eta * cos_i - cos_t) * n;
    (cos_i, sin2_t, Some(t.normalize()))
}

/// Distance attenuation of a point light: `min(1, 1 / (a + b d + c d^2))`.
#[inline]
pub fn distance_attenuation(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let denom = a + b * d + c * d * d;
    if denom <= 0.0 {
        1.0
    } else {
        (1.0 / denom).min(1.0)
    }
}

/// The Blinn-Phong terms of one light (before attenuation): `(N.L, H, N.H, diffuse, specular)`.
/// `H = normalize(L + V)`. A light behind the surface (`N.L <= 0`) contributes nothing, neither
/// diffuse nor specular: the sample solution's renders show no highlight there (a Blinn-Phong
/// `N.H` can still be positive when `N.L < 0`; keeping that term costs 0.5 % of the dragon's
/// pixels), and it is what lets the tracer skip the shadow ray.
#[inline]
pub fn shade_light(m: &Shading, n: DVec3, l: DVec3, v: DVec3) -> (f64, DVec3, f64, DVec3, DVec3) {
    let n_dot_l = n.dot(l);
    let h = (l + v).try_normalize().unwrap_or(n);
    let n_dot_h = n.dot(h);
    if n_dot_l <= 0.0 {
        return (n_dot_l, h, n_dot_h, DVec3::ZERO, DVec3::ZERO);
    }
    let diffuse = m.kd * n_dot_l;
    let specular = m.ks * spec_pow(n_dot_h.max(0.0), m.shininess);
    (n_dot_l, h, n_dot_h, diffuse, specular)
}
