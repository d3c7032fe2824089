//! The Whitted recursion: one trace path for the renderer, the stepper and the ray-tree dump.
//!
//! `trace_ray` reads like the lecture's pseudocode:
//!
//! ```text
//! traceRay(scene, P, d):
//!     (t, N, mtrl) <- scene.intersect(P, d)
//!     Q <- ray(P, d) evaluated at t
//!     I <- shade(scene, mtrl, Q, N, -d)
//!     R <- reflectDirection(N, -d);       I <- I + mtrl.kr * traceRay(scene, Q, R)
//!     if ray is entering: n_i = n_air, n_t = mtrl.index  else: n_i = mtrl.index, n_t = n_air
//!     if notTIR(): T <- refractDirection(); I <- I + mtrl.kt * traceRay(scene, Q, T)
//! ```
//!
//! Conventions (each reproduces the course's sample solution; see `spec/trace-format.md` §1.12):
//! - **Normals face the ray.** Whether a ray enters or leaves is decided once, from the sign of
//!   `d . N`; a leaving ray's normal is negated before shading, reflection and refraction.
//! - **Air has index 1.0003** ([`AIR_INDEX`]), not 1: an object of index 1 bends rays very slightly.
//! - **Depth.** The primary ray has depth 0 and a ray spawns children while `depth < max_depth`:
//!   depth 3 means up to three bounces, depth 0 local shading only.
//! - **Epsilon policy.** The course starts secondary rays exactly at the hit point and accepts hits
//!   with `t > 1e-5` in the object's local units ([`EpsilonPolicy::Course`]). `Zero` drops the
//!   epsilon (shadow acne appears); `Auto` offsets the origin along the normal by an amount relative
//!   to the hit point's magnitude, so a scene scaled by 1e-6 or 1e8 gives the same picture. Every
//!   spawned ray is made by [`EpsilonPolicy::spawn`] ([`crate::epsilon`]), the one owner of these.
//! - **Only the effects a scene calls for.** No reflected ray where `kr = 0`, no refracted ray where
//!   `kt = 0`, no shadow ray to a light behind the surface (`N.L <= 0`: the course adds neither
//!   diffuse nor specular light from it, see [`shade_light`]).
//!
//! - **Beyond the course, off by default** (so parity holds): [`Fresnel`] reflectance on
//!   transmissive surfaces and Beer's law absorption inside them ([`TraceOptions::beer`]). How they
//!   combine with the scene's kr and kt is documented on [`Fresnel`] and [`beer_attenuation`].
//!
//! Recording is a parameter: every step reports to a [`Recorder`]. [`NoRecord`] is zero-sized and
//! its `ENABLED = false` removes every recording branch at compile time.

use glam::DVec3;

use crate::epsilon::SpawnedRay;
pub use crate::epsilon::{AUTO_OFFSET, EpsilonPolicy};
use crate::geometry::Ray;
use crate::material::Shading;
use crate::scene::Light;
use crate::world::{Blocker, Hit, NoCount, WorkCounter, World};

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

/// Beer's law (beyond the course; [`TraceOptions::beer`]): the fraction of light left after
/// `distance` world units inside a transmissive object, per channel `exp(-sigma d)` with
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

/// The deepest recursion any command traces (`TraceOptions::max_depth`): a tree of depth `d` may
/// hold `2^d` rays, and 64 is far beyond any picture's need.
pub const MAX_RECURSION: u32 = 64;

/// A mistake the lecture warns about, made on purpose by a teaching switch so that a lesson can
/// show its artefact beside the right picture. Each is off by default and costs nothing when off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mistake {
    /// Normals carried to the world by `M` instead of `M^-T`: wrong wherever an object is scaled
    /// non-uniformly or sheared (rotations and uniform scales hide it).
    NormalsByM,
    /// No epsilon on spawned rays: `t > 0` and the origin exactly at the hit point, whatever the
    /// epsilon policy, so reflected, refracted and shadow rays find their own surface (acne).
    NoEpsilon,
    /// A ray leaving an object keeps the outward normal instead of negating it: shading,
    /// reflection and refraction inside use a normal that points away from the ray.
    NoNormalFlip,
    /// Shadow rays pass transmissive surfaces without multiplying in their kt: glass casts no
    /// shadow at all.
    NoGlassAttenuation,
}

impl Mistake {
    /// Every mistake, in the order the command line lists them.
    pub const ALL: [Mistake; 4] = [
        Mistake::NormalsByM,
        Mistake::NoEpsilon,
        Mistake::NoNormalFlip,
        Mistake::NoGlassAttenuation,
    ];

    /// The name `--mistake` takes.
    pub fn name(self) -> &'static str {
        match self {
            Mistake::NormalsByM => "normals-by-M",
            Mistake::NoEpsilon => "no-epsilon",
            Mistake::NoNormalFlip => "no-normal-flip",
            Mistake::NoGlassAttenuation => "no-glass-attenuation",
        }
    }

    /// Parses a name (case-insensitive: `normals-by-m` too).
    pub fn parse(s: &str) -> Result<Mistake, String> {
        Mistake::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<&str> = Mistake::ALL.iter().map(|m| m.name()).collect();
                format!("'{s}' is not a mistake: {}", names.join(", "))
            })
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// The set of teaching switches that are on (none by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Mistakes(u8);

impl Mistakes {
    /// None: the right algorithm.
    pub const NONE: Mistakes = Mistakes(0);

    #[must_use]
    pub fn with(self, m: Mistake) -> Mistakes {
        Mistakes(self.0 | m.bit())
    }

    #[must_use]
    pub fn without(self, m: Mistake) -> Mistakes {
        Mistakes(self.0 & !m.bit())
    }

    #[inline]
    pub fn contains(self, m: Mistake) -> bool {
        self.0 & m.bit() != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The mistakes that are on, in [`Mistake::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Mistake> {
        Mistake::ALL.into_iter().filter(move |m| self.contains(*m))
    }

    /// Their names joined by `+` (`normals-by-M+no-epsilon`), or `none`.
    pub fn names(self) -> String {
        if self.is_empty() {
            return "none".into();
        }
        self.iter().map(Mistake::name).collect::<Vec<_>>().join("+")
    }
}

impl FromIterator<Mistake> for Mistakes {
    fn from_iter<I: IntoIterator<Item = Mistake>>(it: I) -> Mistakes {
        it.into_iter().fold(Mistakes::NONE, Mistakes::with)
    }
}

/// What the tracer simulates. The default reproduces the course's sample solution at depth 3.
///
/// Teaching switches that get a step wrong on purpose are [`TraceOptions::mistakes`], each read in
/// one place: no epsilon resolves to the zero policy when the tracer is made, normals by `M` and
/// no normal flip where `Tracer::surface` turns the normal to face the ray, no attenuation through
/// glass where `Tracer::shadow_through` multiplies in kt. (Treating glass as opaque, the other
/// naive shadow, is [`TraceOptions::transparent_shadows`] off.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceOptions {
    /// Rays spawn children while `depth < max_depth` (0: local shading only).
    pub max_depth: u32,
    /// Shadow rays toward each light (off: every light is seen).
    pub shadows: bool,
    /// Shadow rays pass transmissive surfaces, dimmed by their kt (off: any surface blocks).
    pub transparent_shadows: bool,
    /// Reflected rays where kr is not zero.
    pub reflections: bool,
    /// Refracted rays where kt is not zero.
    pub refractions: bool,
    /// How spawned rays avoid their own surface.
    pub epsilon: EpsilonPolicy,
    /// Adaptive termination: a secondary ray is not traced when the largest component of its
    /// accumulated weight (product of kr/kt along the path) is below this. 0 disables it.
    pub threshold: f64,
    /// Fresnel reflectance on transmissive surfaces instead of constant kr/kt (default off).
    pub fresnel: Fresnel,
    /// Beer's law absorption inside transmissive objects instead of kt at each crossing (default
    /// off); see [`beer_attenuation`].
    pub beer: bool,
    /// Teaching switches: mistakes made on purpose (none by default); see [`Mistake`].
    pub mistakes: Mistakes,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            max_depth: 3,
            shadows: true,
            transparent_shadows: true,
            reflections: true,
            refractions: true,
            epsilon: EpsilonPolicy::Course,
            threshold: 0.0,
            fresnel: Fresnel::Off,
            beer: false,
            mistakes: Mistakes::NONE,
        }
    }
}

/// The kinds of rays of the Whitted algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RayKind {
    Primary,
    Shadow,
    Reflected,
    Refracted,
}

impl RayKind {
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Reflected => "reflected",
            RayKind::Refracted => "refracted",
        }
    }
}

/// Why a ray's recursion ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndReason {
    /// Nothing hit: the background (black).
    Miss,
    /// The material reflects or transmits, but the depth limit stops the recursion here.
    DepthLimit,
    /// The material neither reflects nor transmits: nothing more to trace.
    NothingToTrace,
    /// Children were traced (reflection and/or refraction).
    Traced,
    /// Total internal reflection, and no reflected ray (kr = 0): nothing was traced.
    Tir,
    /// The path's weight fell below the adaptive threshold.
    Threshold,
    /// A shadow ray reached its light (possibly attenuated).
    ReachedLight,
    /// A shadow ray met an opaque object.
    Blocked,
}

impl EndReason {
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Miss => "miss",
            EndReason::DepthLimit => "depth limit",
            EndReason::NothingToTrace => "nothing to trace (no kr, no kt)",
            EndReason::Traced => "traced",
            EndReason::Tir => "total internal reflection",
            EndReason::Threshold => "below threshold",
            EndReason::ReachedLight => "reached light",
            EndReason::Blocked => "blocked",
        }
    }
}

/// A ray about to be traced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayStart {
    pub kind: RayKind,
    /// For shadow rays: the light's index.
    pub light: Option<usize>,
    pub depth: u32,
    /// The point the ray was spawned from (the hit point, or the eye).
    pub origin: DVec3,
    /// The origin actually used, if the policy moved it.
    pub offset_origin: Option<DVec3>,
    /// The `t_min` the ray was traced with.
    pub t_min: f64,
    pub dir: DVec3,
}

/// A ray's closest hit, as the tracer sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HitRecord {
    pub hit: Hit,
    /// True when the ray leaves the object (d . N > 0): the normal was negated.
    pub leaving: bool,
    /// The shading normal after flipping to face the ray.
    pub normal: DVec3,
    pub material: Shading,
}

/// One light's contribution at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightTerm {
    pub light: usize,
    /// Unit direction to the light.
    pub l: DVec3,
    pub n_dot_l: f64,
    pub h: DVec3,
    pub n_dot_h: f64,
    /// Distance to a point light.
    pub distance: Option<f64>,
    pub distance_attenuation: f64,
    pub shadow_attenuation: DVec3,
    /// `kd max(N.L, 0)`.
    pub diffuse: DVec3,
    /// `ks max(N.H, 0)^n`.
    pub specular: DVec3,
    /// `I_L * f_dist * S_L * (diffuse + specular)`.
    pub contribution: DVec3,
    /// True when no shadow ray was cast because the term is zero anyway: the light is behind
    /// the surface (`N.L <= 0`) or the material has no diffuse and no specular colour.
    pub behind: bool,
}

/// One surface a shadow ray crossed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub object: u32,
    pub t: f64,
    pub point: DVec3,
    pub kt: DVec3,
}

/// The reflection step at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectStep {
    pub kr: DVec3,
    pub r: DVec3,
    /// With Fresnel on: the interface's reflectance `F`, so that `kr = kr_material + F kt`.
    pub fresnel: Option<f64>,
}

/// The refraction step at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefractStep {
    pub kt: DVec3,
    pub n_i: f64,
    pub n_t: f64,
    pub cos_i: f64,
    pub sin2_t: f64,
    /// `None` on total internal reflection.
    pub t: Option<DVec3>,
    /// With Fresnel on: the interface's reflectance `F`, so that `kt = (1 - F) kt_material`.
    pub fresnel: Option<f64>,
}

/// Beer's law on a ray that travelled inside a medium: its colour is multiplied by `factor`, the
/// medium's `kt` to the power of the distance (see [`beer_attenuation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Absorption {
    pub distance: f64,
    pub factor: DVec3,
}

/// Receives every step of the recursion, in evaluation order. All methods default to nothing.
pub trait Recorder {
    /// When false, the tracer skips building the event values altogether.
    const ENABLED: bool;
    fn begin(&mut self, _ray: &RayStart) {}
    fn hit(&mut self, _hit: &HitRecord) {}
    /// The local terms: emissive `ke` and ambient `ka * I_a` (times kt when inside).
    fn local(&mut self, _emissive: DVec3, _ambient: DVec3) {}
    fn crossing(&mut self, _c: &Crossing) {}
    fn light(&mut self, _term: &LightTerm) {}
    fn reflect(&mut self, _step: &ReflectStep) {}
    fn refract(&mut self, _step: &RefractStep) {}
    fn absorb(&mut self, _a: &Absorption) {}
    fn end(&mut self, _color: DVec3, _reason: EndReason) {}
    /// True once the recorder has kept all it may, or its trace was abandoned: the tracer then
    /// starts no further ray (the colour is no longer the pixel's, so the caller discards it).
    /// Checked even when `ENABLED` is false, so that a render can be abandoned within a pixel;
    /// [`NoRecord`] keeps this default, which compiles to nothing.
    fn full(&self) -> bool {
        false
    }
}

/// The recorder of bulk renders: records nothing, costs nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRecord;

impl Recorder for NoRecord {
    const ENABLED: bool = false;
}

/// Rays cast, by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RayCounts {
    pub primary: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
    /// Samples whose colour was NaN or infinite (replaced by black).
    pub non_finite: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflected + self.refracted
    }

    pub fn add(&mut self, o: &RayCounts) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.non_finite += o.non_finite;
    }

    fn count(&mut self, kind: RayKind) {
        match kind {
            RayKind::Primary => self.primary += 1,
            RayKind::Shadow => self.shadow += 1,
            RayKind::Reflected => self.reflected += 1,
            RayKind::Refracted => self.refracted += 1,
        }
    }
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
/// with `n_air = 1.0003` (the physical value, 1.000293, rounded), not 1.
///
/// Measured against its renders (`ref-compare`, 300 px, depth 3). With air of index 1,
/// `trimeshes/mess.ray` (three transmissive boxes of the default index 1) had 161 pixels off (99.82 %
/// identical, 99.88 % within one level): shadow and silhouette edges seen through the boxes sat a
/// fraction of a pixel away, as if the rays had bent at an index ratio of 0.9997 (giving the boxes
/// index 0.9996, 0.99965, 0.9997, 0.99975, 0.9998 left 55, 30, 1, 24, 48 pixels off). With 1.0003
/// all of mess.ray's pixels match, and so do the 16 that were off in `box_cyl_transp_shadow`
/// (index 1), `cylinder_refract` and `sphere_refract` (index 1.5); `cube_transparent` goes from 4
/// pixels off to 1 (a ray through a corner of the cube). 1.000293 leaves mess.ray 99.99 %
/// identical, with a largest difference of 10.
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

/// Tracing state of one thread: the world, the options, counters and the recorder. `work`
/// counts the intersection queries' work ([`crate::world::WorkCounts`], for `raystep cost`); the
/// default [`NoCount`] compiles it away.
pub struct Tracer<'w, R: Recorder, C: WorkCounter = NoCount> {
    pub world: &'w World,
    pub opts: TraceOptions,
    pub counts: RayCounts,
    pub rec: R,
    pub work: C,
}

impl<'w, R: Recorder> Tracer<'w, R> {
    pub fn new(world: &'w World, opts: TraceOptions, rec: R) -> Self {
        Tracer::with_counter(world, opts, rec, NoCount)
    }
}

impl<'w, R: Recorder, C: WorkCounter> Tracer<'w, R, C> {
    /// A tracer that counts the work of its intersection queries into `work`.
    pub fn with_counter(world: &'w World, mut opts: TraceOptions, rec: R, work: C) -> Self {
        // Teaching switch: no epsilon is the zero policy, whatever policy was asked for.
        if opts.mistakes.contains(Mistake::NoEpsilon) {
            opts.epsilon = EpsilonPolicy::Zero;
        }
        Tracer {
            world,
            opts,
            counts: RayCounts::default(),
            rec,
            work,
        }
    }

    /// The colour seen along a primary ray from the camera (black if it is not finite).
    pub fn trace_primary(&mut self, dir: DVec3) -> DVec3 {
        let eye = self.world.scene.camera.eye;
        let c = self.trace_ray(RayKind::Primary, eye, dir, 0, DVec3::ONE);
        if c.is_finite() {
            c
        } else {
            self.counts.non_finite += 1;
            DVec3::ZERO
        }
    }

    /// Traces one ray from `from`, not moved by the epsilon policy, through air, and returns the
    /// intensity seen along it (unclamped). `weight` is the path's product of kr and kt so far.
    pub fn trace_ray(
        &mut self,
        kind: RayKind,
        from: DVec3,
        d: DVec3,
        depth: u32,
        weight: DVec3,
    ) -> DVec3 {
        let ray = self.opts.epsilon.unmoved(from, d);
        let path = Path {
            depth,
            weight,
            medium: None,
        };
        // The teaching switches are read once per ray tree: the right algorithm's recursion is
        // compiled without them, so they cost a default render nothing.
        if self.opts.mistakes.is_empty() {
            self.trace::<false>(kind, &ray, path)
        } else {
            self.trace::<true>(kind, &ray, path)
        }
    }

    /// `traceRay`: the intensity seen along `ray` (unclamped). `WRONG`: some teaching switch is on
    /// (see [`Mistake`]).
    fn trace<const WRONG: bool>(&mut self, kind: RayKind, ray: &SpawnedRay, path: Path) -> DVec3 {
        if self.rec.full() {
            return DVec3::ZERO;
        }
        self.counts.count(kind);
        if R::ENABLED {
            self.rec.begin(&ray.start(kind, None, path.depth));
        }
        // (t, N, mtrl) <- scene.intersect(P, d)
        let Some(hit) = self.intersect(ray) else {
            return self.end(DVec3::ZERO, EndReason::Miss);
        };
        let s = self.surface::<WRONG>(&hit, ray.ray.dir);
        // I <- shade(scene, mtrl, Q, N, -d)
        let mut color = self.shade::<WRONG>(&s, -ray.ray.dir, path.depth);
        // I <- I + kr * traceRay(Q, R) + kt * traceRay(Q, T), while depth < max depth.
        let reason = self.secondary::<WRONG>(&s, ray.ray.dir, path, &mut color);
        // Beer's law (off by default): what the medium absorbed between the ray's origin and Q.
        if let Some(kt) = path.medium {
            color *= self.absorption(kt, s.hit.t);
        }
        self.end(color, reason)
    }

    /// The closest hit along `ray`.
    #[inline]
    fn intersect(&mut self, ray: &SpawnedRay) -> Option<Hit> {
        let (r, t_min) = (&ray.ray, ray.t_min);
        (self.world).intersect_detail_counted(r, t_min, f64::INFINITY, R::ENABLED, self.work)
    }

    /// The surface at `hit` as ray `d` sees it: its material, and its normal turned to face the ray.
    #[inline]
    fn surface<'h, const WRONG: bool>(&mut self, hit: &'h Hit, d: DVec3) -> Surface<'h> {
        // Normals face the ray: a ray leaving the object sees the negated normal.
        let (leaving, normal) = if !WRONG {
            let leaving = d.dot(hit.normal) > 0.0;
            (leaving, if leaving { -hit.normal } else { hit.normal })
        } else {
            self.mistaken_facing(hit, d)
        };
        let s = Surface {
            hit,
            leaving,
            normal,
            material: self.world.shading(hit),
        };
        if R::ENABLED {
            self.rec.hit(&s.record());
        }
        s
    }

    /// Teaching switches: `(leaving, normal)` of [`Tracer::surface`] with normals by `M` and
    /// without the flip of a leaving ray's normal, as they are on. Out of line, so that the
    /// right algorithm's path stays what it was without the switches.
    #[cold]
    #[inline(never)]
    fn mistaken_facing(&self, hit: &Hit, d: DVec3) -> (bool, DVec3) {
        let normal = self.mistaken_normal(hit);
        let leaving = d.dot(normal) > 0.0;
        let flip = leaving && !self.opts.mistakes.contains(Mistake::NoNormalFlip);
        (leaving, if flip { -normal } else { normal })
    }

    /// Teaching switch: the outward normal at `hit` as it would be if the object's normals were
    /// carried to the world by `M` instead of `M^-T`. The world normal is `M^-T n` for the object
    /// normal `n`, so `n` is along `M^T N` and the wrong normal is `M M^T N`, normalized.
    fn mistaken_normal(&self, hit: &Hit) -> DVec3 {
        if !self.opts.mistakes.contains(Mistake::NormalsByM) {
            return hit.normal;
        }
        let m = glam::DMat3::from_mat4(
            self.world.scene.objects[hit.object as usize]
                .transform
                .world_from_object,
        );
        (m * (m.transpose() * hit.normal))
            .try_normalize()
            .unwrap_or(hit.normal)
    }

    /// Records the end of a ray and hands its colour back.
    #[inline]
    fn end(&mut self, color: DVec3, reason: EndReason) -> DVec3 {
        if R::ENABLED {
            self.rec.end(color, reason);
        }
        color
    }

    /// The reflected and refracted rays at `s`, added to `color`; returns why the node ends.
    fn secondary<const WRONG: bool>(
        &mut self,
        s: &Surface,
        d: DVec3,
        path: Path,
        color: &mut DVec3,
    ) -> EndReason {
        let m = &s.material;
        let transmits = self.opts.refractions && m.is_transmissive();
        let fresnel = self.opts.fresnel != Fresnel::Off && transmits;
        let reflects = self.opts.reflections && (m.is_reflective() || fresnel);
        if !reflects && !transmits {
            return EndReason::NothingToTrace;
        }
        if path.depth >= self.opts.max_depth {
            return EndReason::DepthLimit;
        }
        let iface = self.interface(s, d, fresnel);
        let mut reflected = Branch::NotCast;
        if reflects {
            reflected = self.reflection::<WRONG>(s, d, &iface, path);
            reflected.add_to(color);
        }
        let mut refracted = Branch::NotCast;
        if transmits {
            refracted = self.refraction::<WRONG>(s, d, &iface, path);
            refracted.add_to(color);
        }
        // At least one branch was cast: if neither was traced, TIR or the threshold stopped it.
        if matches!(reflected, Branch::Traced(_)) || matches!(refracted, Branch::Traced(_)) {
            EndReason::Traced
        } else if refracted == Branch::Tir {
            EndReason::Tir
        } else {
            EndReason::Threshold
        }
    }

    /// The indices on both sides of the interface at `s` and the weights of its reflected and
    /// transmitted rays: the course's constant kr and kt, or, with Fresnel on, `kr + F kt_i` and
    /// `(1 - F) kt_i` (see [`Fresnel`]). With Beer's law on, the interface itself is clear
    /// (`kt_i = 1`).
    #[inline]
    fn interface(&self, s: &Surface, d: DVec3, fresnel: bool) -> Interface {
        let m = &s.material;
        // Object versus air (of index AIR_INDEX, as the course's solution has it).
        let (n_i, n_t) = if s.leaving {
            (m.index, AIR_INDEX)
        } else {
            (AIR_INDEX, m.index)
        };
        let kt_i = if self.opts.beer && m.is_transmissive() {
            DVec3::ONE
        } else {
            m.kt
        };
        if !fresnel {
            return Interface {
                n_i,
                n_t,
                kr: m.kr,
                kt: kt_i,
                fresnel: None,
            };
        }
        let f = self.opts.fresnel.reflectance(-d.dot(s.normal), n_i, n_t);
        Interface {
            n_i,
            n_t,
            kr: m.kr + f * kt_i,
            kt: (1.0 - f) * kt_i,
            fresnel: Some(f),
        }
    }

    /// Reflection: `R = d - 2 (d . N) N`, traced with weight kr.
    fn reflection<const WRONG: bool>(
        &mut self,
        s: &Surface,
        d: DVec3,
        iface: &Interface,
        path: Path,
    ) -> Branch {
        let r = reflect(d, s.normal);
        if R::ENABLED {
            self.rec.reflect(&ReflectStep {
                kr: iface.kr,
                r,
                fresnel: iface.fresnel,
            });
        }
        // A reflected ray stays on the side it came from, in the same medium.
        self.follow::<WRONG>(RayKind::Reflected, s, r, iface.kr, path, path.medium)
    }

    /// Refraction by Snell's law, traced with weight kt, unless total internal reflection.
    fn refraction<const WRONG: bool>(
        &mut self,
        s: &Surface,
        d: DVec3,
        iface: &Interface,
        path: Path,
    ) -> Branch {
        let (cos_i, sin2_t, t) = refract(d, s.normal, iface.n_i / iface.n_t);
        if R::ENABLED {
            self.rec.refract(&RefractStep {
                kt: iface.kt,
                n_i: iface.n_i,
                n_t: iface.n_t,
                cos_i,
                sin2_t,
                t,
                fresnel: iface.fresnel,
            });
        }
        let Some(t) = t else {
            return Branch::Tir;
        };
        // Beer's law only: entering puts the ray inside this object's medium, leaving in air.
        let medium = (self.opts.beer && !s.leaving).then_some(s.material.kt);
        self.follow::<WRONG>(RayKind::Refracted, s, t, iface.kt, path, medium)
    }

    /// Traces the child ray `dir` from `s` with weight `k`, unless the path's weight falls below
    /// the adaptive threshold.
    #[inline]
    fn follow<const WRONG: bool>(
        &mut self,
        kind: RayKind,
        s: &Surface,
        dir: DVec3,
        k: DVec3,
        path: Path,
        medium: Option<DVec3>,
    ) -> Branch {
        let weight = path.weight * k;
        if weight.max_element() >= self.opts.threshold {
            let ray = self.opts.epsilon.spawn(s.hit.point, s.normal, dir);
            let child = Path {
                depth: path.depth + 1,
                weight,
                medium,
            };
            Branch::Traced(k * self.trace::<WRONG>(kind, &ray, child))
        } else {
            Branch::BelowThreshold
        }
    }

    /// Beer's law: the factor by which the medium `kt` dims light over `distance`, recorded.
    #[inline]
    fn absorption(&mut self, kt: DVec3, distance: f64) -> DVec3 {
        let factor = beer_attenuation(kt, distance);
        if R::ENABLED {
            self.rec.absorb(&Absorption { distance, factor });
        }
        factor
    }

    /// The Trace shading equation at `s`, seen along `v`:
    /// `ke + ka I_a + sum_j S_j f_j I_j [kd (N.L_j)+ + ks (N.H_j)+^n]`, with `ka I_a` multiplied
    /// by kt when the point is seen from inside the object (that light crossed the object).
    fn shade<const WRONG: bool>(&mut self, s: &Surface, v: DVec3, depth: u32) -> DVec3 {
        let m = &s.material;
        let mut ambient = m.ka * self.world.scene.ambient;
        if s.leaving {
            ambient *= m.kt;
        }
        let mut color = m.ke + ambient;
        if R::ENABLED {
            self.rec.local(m.ke, ambient);
        }
        let world = self.world;
        for (j, light) in world.scene.lights.iter().enumerate() {
            color += self.light_term::<WRONG>(j, light, s, v, depth);
        }
        color
    }

    /// Light `j`'s term of the shading equation at `s`.
    fn light_term<const WRONG: bool>(
        &mut self,
        j: usize,
        light: &Light,
        s: &Surface,
        v: DVec3,
        depth: u32,
    ) -> DVec3 {
        let to = ToLight::new(light, s.hit.point, s.normal);
        let (n_dot_l, h, n_dot_h, diffuse, specular) = shade_light(&s.material, s.normal, to.l, v);
        // No shadow ray to a light behind the surface, nor where the material reflects none of
        // its light (kd = ks = 0, e.g. a purely emissive sky): it would contribute nothing.
        let behind = n_dot_l <= 0.0 || (diffuse + specular) == DVec3::ZERO;
        let shadow = if behind || !self.opts.shadows {
            DVec3::ONE
        } else {
            self.shadow_attenuation::<WRONG>(j, s, &to, depth)
        };
        let contribution = light.color() * to.attenuation * shadow * (diffuse + specular);
        if R::ENABLED {
            self.rec.light(&LightTerm {
                light: j,
                l: to.l,
                n_dot_l,
                h,
                n_dot_h,
                distance: to.distance,
                distance_attenuation: to.attenuation,
                shadow_attenuation: shadow,
                diffuse,
                specular,
                contribution,
                behind,
            });
        }
        contribution
    }

    /// Colour-filtered shadow attenuation toward light `j`: the product of kt over every surface
    /// the shadow ray crosses before the light (entering and leaving both count); 0 at the first
    /// opaque one.
    fn shadow_attenuation<const WRONG: bool>(
        &mut self,
        j: usize,
        s: &Surface,
        to: &ToLight,
        depth: u32,
    ) -> DVec3 {
        self.counts.count(RayKind::Shadow);
        let ray = self.opts.epsilon.spawn(s.hit.point, s.normal, to.l);
        if R::ENABLED {
            self.rec.begin(&ray.start(RayKind::Shadow, Some(j), depth));
        }
        let dist = to.distance.unwrap_or(f64::INFINITY);
        // Without transparency anywhere, one any-hit query decides (same result, less work).
        let atten = if !self.world.has_transmissive || !self.opts.transparent_shadows {
            self.shadow_any_hit(&ray, dist)
        } else {
            self.shadow_through::<WRONG>(ray.ray, ray.t_min, dist)
        };
        let reason = if atten == DVec3::ZERO {
            EndReason::Blocked
        } else {
            EndReason::ReachedLight
        };
        self.end(atten, reason)
    }

    /// A shadow ray where every surface is opaque: 0 if anything lies before the light, else 1.
    /// A recorded tree shows the blocker's hit; a render asks only whether there is one.
    fn shadow_any_hit(&mut self, ray: &SpawnedRay, dist: f64) -> DVec3 {
        let (r, t_min) = (&ray.ray, ray.t_min);
        let blocker = if R::ENABLED {
            self.world
                .intersect_counted(r, t_min, dist, self.work)
                .map(|h| (h.object, h.t, h.point))
        } else {
            self.world
                .occluded_counted(r, t_min, dist, self.work)
                .map(|o| (o, 0.0, ray.from()))
        };
        let Some((object, t, point)) = blocker else {
            return DVec3::ONE;
        };
        if R::ENABLED {
            self.rec.crossing(&Crossing {
                object,
                t,
                point,
                kt: DVec3::ZERO,
            });
        }
        DVec3::ZERO
    }

    /// A shadow ray followed through every surface that transmits, multiplying their kt (or,
    /// under Beer's law, the absorption of each stretch inside), until the light or an opaque one.
    #[inline]
    fn shadow_through<const WRONG: bool>(
        &mut self,
        mut ray: Ray,
        mut t_min: f64,
        dist: f64,
    ) -> DVec3 {
        let l = ray.dir;
        let mut atten = DVec3::ONE;
        let (mut remaining, mut travelled) = (dist, 0.0);
        // Beer's law only: where the shadow ray last entered a surface (0: it may start inside).
        let mut entered = 0.0;
        for _ in 0..=MAX_SHADOW_CROSSINGS {
            let blocker =
                (self.world).first_blocker_counted(&ray, t_min, remaining, R::ENABLED, self.work);
            // An opaque object (kt = 0) zeroes the product, under Beer's law too; its hit is only
            // computed for a recorded tree.
            let hit = match blocker {
                None => return atten,
                Some(Blocker::Opaque) => return DVec3::ZERO,
                Some(Blocker::Surface(hit)) => hit,
            };
            let at = travelled + hit.t;
            let mut kt = self.world.shading(&hit).kt;
            // Teaching switch: glass lets shadow rays through unattenuated.
            if WRONG
                && self.opts.mistakes.contains(Mistake::NoGlassAttenuation)
                && kt != DVec3::ZERO
            {
                kt = DVec3::ONE;
            }
            if self.opts.beer {
                let leaving = l.dot(hit.normal) > 0.0;
                if !leaving {
                    entered = at;
                }
                // The surface itself is clear; leaving, the stretch inside absorbs.
                if kt != DVec3::ZERO {
                    kt = if leaving {
                        beer_attenuation(kt, at - entered)
                    } else {
                        DVec3::ONE
                    };
                }
            }
            atten *= kt;
            if R::ENABLED {
                self.rec.crossing(&Crossing {
                    object: hit.object,
                    t: at,
                    point: hit.point,
                    kt,
                });
            }
            if atten == DVec3::ZERO {
                return atten;
            }
            // Continue from the crossing toward the light.
            remaining -= hit.t;
            travelled = at;
            let next = self.opts.epsilon.spawn(hit.point, hit.normal, l);
            (ray, t_min) = (next.ray, next.t_min);
        }
        DVec3::ZERO
    }
}

/// How many transmissive surfaces a shadow ray crosses before it is taken as blocked (a bound on
/// the work of a ray caught between coincident surfaces).
const MAX_SHADOW_CROSSINGS: u32 = 1000;

/// A hit as the recursion shades it.
#[derive(Debug, Clone, Copy)]
struct Surface<'h> {
    hit: &'h Hit,
    /// The ray leaves the object (d . N > 0).
    leaving: bool,
    /// The shading normal, turned to face the ray.
    normal: DVec3,
    material: Shading,
}

impl Surface<'_> {
    /// The recorder's view of this hit.
    fn record(&self) -> HitRecord {
        HitRecord {
            hit: *self.hit,
            leaving: self.leaving,
            normal: self.normal,
            material: self.material,
        }
    }
}

/// What a ray carries down the recursion besides its geometry.
#[derive(Debug, Clone, Copy)]
struct Path {
    /// 0 for the primary ray.
    depth: u32,
    /// The product of kr and kt along the path (for the adaptive threshold).
    weight: DVec3,
    /// The transmission per unit length of the medium the ray travels in (`Some` only inside an
    /// object, with Beer's law on).
    medium: Option<DVec3>,
}

/// The two sides of the surface a ray hit, and the weights of its children.
#[derive(Debug, Clone, Copy)]
struct Interface {
    n_i: f64,
    n_t: f64,
    kr: DVec3,
    kt: DVec3,
    /// With Fresnel on: the interface's reflectance.
    fresnel: Option<f64>,
}

/// What became of a reflected or refracted ray.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Branch {
    /// The material or the options call for none.
    NotCast,
    /// Traced: its weighted colour.
    Traced(DVec3),
    /// Not traced: total internal reflection.
    Tir,
    /// Not traced: the path's weight fell below the threshold.
    BelowThreshold,
}

impl Branch {
    /// Adds a traced branch's colour (and nothing else, not even a zero).
    #[inline]
    fn add_to(self, color: &mut DVec3) {
        if let Branch::Traced(c) = self {
            *color += c;
        }
    }
}

/// The direction and falloff of one light seen from a point.
#[derive(Debug, Clone, Copy)]
struct ToLight {
    /// Unit direction to the light.
    l: DVec3,
    /// Distance to a point light.
    distance: Option<f64>,
    /// Distance attenuation (1 for a directional light).
    attenuation: f64,
}

impl ToLight {
    #[inline]
    fn new(light: &Light, q: DVec3, n: DVec3) -> ToLight {
        match *light {
            Light::Point {
                position,
                constant,
                linear,
                quadratic,
                ..
            } => {
                let to = position - q;
                let dist = to.length();
                ToLight {
                    l: if dist > 0.0 { to / dist } else { n },
                    distance: Some(dist),
                    attenuation: distance_attenuation(constant, linear, quadratic, dist),
                }
            }
            Light::Directional { direction, .. } => ToLight {
                l: -direction,
                distance: None,
                attenuation: 1.0,
            },
        }
    }
}

impl SpawnedRay {
    /// The recorder's view of this ray about to be traced.
    fn start(&self, kind: RayKind, light: Option<usize>, depth: u32) -> RayStart {
        RayStart {
            kind,
            light,
            depth,
            origin: self.from(),
            offset_origin: self.offset(),
            t_min: self.t_min,
            dir: self.ray.dir,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).abs().max_element() < 1e-12
    }

    #[test]
    fn distance_attenuation_is_clamped_at_one() {
        // Default coefficients (0, 0, 1): 1/d^2, clamped below d = 1.
        assert_eq!(distance_attenuation(0.0, 0.0, 1.0, 2.0), 0.25);
        assert_eq!(distance_attenuation(0.0, 0.0, 1.0, 0.5), 1.0);
        // 1 / (0.25 + 0.5 * 2 + 0.125 * 4) = 1 / 1.75
        assert!((distance_attenuation(0.25, 0.5, 0.125, 2.0) - 1.0 / 1.75).abs() < 1e-15);
        // A zero denominator means no attenuation rather than infinity.
        assert_eq!(distance_attenuation(0.0, 0.0, 0.0, 3.0), 1.0);
    }

    #[test]
    fn blinn_phong_terms_by_hand() {
        let m = Shading {
            kd: DVec3::new(0.5, 0.25, 1.0),
            ks: DVec3::splat(0.8),
            shininess: 2.0,
            ..Default::default()
        };
        let n = DVec3::Z;
        // Light at 60 degrees from the normal in the x-z plane, viewer along the normal.
        let l = DVec3::new(3f64.sqrt() / 2.0, 0.0, 0.5);
        let v = DVec3::Z;
        let (ndl, h, ndh, diffuse, specular) = shade_light(&m, n, l, v);
        assert!((ndl - 0.5).abs() < 1e-15);
        // H = normalize(L + V) bisects: 30 degrees from N, so N.H = cos 30.
        assert!((ndh - 3f64.sqrt() / 2.0).abs() < 1e-15);
        assert!(close(h, DVec3::new(0.5, 0.0, 3f64.sqrt() / 2.0)));
        assert!(close(diffuse, m.kd * 0.5));
        // ks (N.H)^2 = 0.8 * 0.75
        assert!(close(specular, DVec3::splat(0.6)));
    }

    /// kd = ks = 1, shininess 1: the shading terms are the dot products themselves.
    fn white_phong() -> Shading {
        Shading {
            kd: DVec3::ONE,
            ks: DVec3::ONE,
            shininess: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn light_behind_the_surface_contributes_nothing() {
        let m = white_phong();
        // N.L < 0 but N.H > 0 (viewer along N, light slightly below the horizon).
        let l = DVec3::new(1.0, 0.0, -0.1).normalize();
        let (ndl, _, ndh, d, s) = shade_light(&m, DVec3::Z, l, DVec3::Z);
        assert!(ndl < 0.0 && ndh > 0.0);
        assert_eq!(d, DVec3::ZERO);
        assert_eq!(s, DVec3::ZERO);
    }

    #[test]
    fn light_in_the_tangent_plane_contributes_nothing() {
        // N.L = 0 exactly (light along the surface) while N.H = cos 45 > 0 (viewer along N): the
        // light is not in front of the surface, so neither diffuse nor specular light is added.
        let m = white_phong();
        let (ndl, _, ndh, d, s) = shade_light(&m, DVec3::Z, DVec3::X, DVec3::Z);
        assert_eq!(ndl, 0.0);
        assert!((ndh - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(d, DVec3::ZERO);
        assert_eq!(s, DVec3::ZERO);
    }

    #[test]
    fn specular_power_of_zero_is_one() {
        // Shininess 0 (the default material) makes the specular term ks everywhere N.L > 0.
        assert_eq!(spec_pow(0.3, 0.0), 1.0);
        assert_eq!(spec_pow(0.5, 3.0), 0.125);
        assert!((spec_pow(0.5, 0.5) - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn reflection_mirrors_about_the_normal() {
        let d = DVec3::new(1.0, -1.0, 0.0).normalize();
        assert!(close(
            reflect(d, DVec3::Y),
            DVec3::new(1.0, 1.0, 0.0).normalize()
        ));
    }

    #[test]
    fn refraction_obeys_snell_and_detects_tir() {
        // 45 degrees into glass (1 -> 1.5): sin t = sin 45 / 1.5.
        let d = DVec3::new(1.0, -1.0, 0.0).normalize();
        let (cos_i, sin2_t, t) = refract(d, DVec3::Y, 1.0 / 1.5);
        let t = t.unwrap();
        assert!((cos_i - 0.5f64.sqrt()).abs() < 1e-15);
        let sin_t = (0.5f64.sqrt()) / 1.5;
        assert!((sin2_t - sin_t * sin_t).abs() < 1e-15);
        assert!((t.x - sin_t).abs() < 1e-15, "{t}");
        assert!((t.length() - 1.0).abs() < 1e-15);
        // T stays in the plane of incidence.
        assert_eq!(t.z, 0.0);
        // From glass to air beyond the critical angle (41.8 degrees): TIR.
        let (_, sin2_t, t) = refract(d, DVec3::Y, 1.5);
        assert!(sin2_t > 1.0);
        assert!(t.is_none());
        // Normal incidence passes straight through.
        let (_, _, t) = refract(DVec3::NEG_Y, DVec3::Y, 1.0 / 1.5);
        assert!(close(t.unwrap(), DVec3::NEG_Y));
    }

    #[test]
    fn critical_angle_boundary() {
        // sin(theta_c) = 1 / 1.5. A hair inside transmits, a hair beyond is TIR.
        let theta_c = (1.0f64 / 1.5).asin();
        for (delta, tir) in [(-1e-9, false), (1e-9, true)] {
            let th = theta_c + delta;
            let d = DVec3::new(th.sin(), -th.cos(), 0.0);
            let (_, _, t) = refract(d, DVec3::Y, 1.5);
            assert_eq!(t.is_none(), tir, "delta {delta}");
        }
    }

    #[test]
    fn grazing_ray_between_equal_indices_is_not_tir() {
        // eta = 1, cos_i = 0: sin^2 t = 1 exactly, the boundary itself. Snell with equal indices
        // gives theta_t = theta_i = 90 degrees: the ray goes on unbent, it is not reflected (TIR
        // is sin^2 t > 1 only).
        let (cos_i, sin2_t, t) = refract(DVec3::X, DVec3::Y, 1.0);
        assert_eq!(cos_i, 0.0);
        assert_eq!(sin2_t, 1.0);
        assert_eq!(t, Some(DVec3::X));
    }

    #[test]
    fn schlick_at_normal_incidence_is_r0() {
        // ((n1 - n2) / (n1 + n2))^2 = (0.5 / 2.5)^2 = 0.04, from either side.
        assert!((schlick(1.0, 1.0, 1.5) - 0.04).abs() < 1e-15);
        assert!((schlick(1.0, 1.5, 1.0) - 0.04).abs() < 1e-15);
        // Grazing incidence from air reflects everything; beyond the critical angle from glass too.
        assert!((schlick(0.0, 1.0, 1.5) - 1.0).abs() < 1e-15);
        assert_eq!(schlick(0.1, 1.5, 1.0), 1.0);
    }

    #[test]
    fn exact_fresnel_by_hand() {
        // Normal incidence: Rs = Rp = 0.04.
        let (rs, rp) = fresnel_rs_rp(1.0, 1.0, 1.5);
        assert!((rs - 0.04).abs() < 1e-15 && (rp - 0.04).abs() < 1e-15);
        // Brewster's angle tan(theta_B) = n_t / n_i: p-polarised light is not reflected at all.
        for (n_i, n_t) in [(1.0f64, 1.5f64), (1.5, 1.0), (1.0, 2.4)] {
            let theta_b = (n_t / n_i).atan();
            let (rs, rp) = fresnel_rs_rp(theta_b.cos(), n_i, n_t);
            assert!(rp < 1e-30, "Rp = {rp} at Brewster for {n_i} -> {n_t}");
            // Rs there is sin^2(theta_i - theta_t) / sin^2(theta_i + theta_t), theta_t = 90 - theta_i.
            let theta_t = std::f64::consts::FRAC_PI_2 - theta_b;
            let expect = ((theta_b - theta_t).sin() / (theta_b + theta_t).sin()).powi(2);
            assert!((rs - expect).abs() < 1e-12, "{rs} vs {expect}");
        }
        // Total internal reflection: everything reflects; the critical angle is the boundary.
        let theta_c = (1.0f64 / 1.5).asin();
        assert_eq!(fresnel_dielectric((theta_c + 1e-9).cos(), 1.5, 1.0), 1.0);
        assert!(fresnel_dielectric((theta_c - 1e-6).cos(), 1.5, 1.0) < 1.0);
        // Off contributes nothing; the enum dispatches to the functions.
        assert_eq!(Fresnel::Off.reflectance(0.3, 1.0, 1.5), 0.0);
        assert_eq!(
            Fresnel::Exact.reflectance(0.3, 1.0, 1.5),
            fresnel_dielectric(0.3, 1.0, 1.5)
        );
        assert_eq!(
            Fresnel::Schlick.reflectance(0.3, 1.0, 1.5),
            schlick(0.3, 1.0, 1.5)
        );
    }

    #[test]
    fn schlick_tracks_the_exact_curve() {
        // Schlick's approximation stays within 0.036 of the exact reflectance from air into glass
        // (the largest gap, 0.0357, is near cos = 0.05).
        for k in 0..=1000 {
            let c = k as f64 / 1000.0;
            assert!(
                (schlick(c, 1.0, 1.5) - fresnel_dielectric(c, 1.0, 1.5)).abs() < 0.036,
                "cos {c}"
            );
        }
    }

    #[test]
    fn beer_law_is_exponential_in_distance() {
        // kt = exp(-sigma): after distance d, exp(-sigma d).
        let sigma = DVec3::new(0.1, 1.0, 3.0);
        let kt = DVec3::new((-sigma.x).exp(), (-sigma.y).exp(), (-sigma.z).exp());
        for d in [0.0, 0.5, 1.0, 2.5, 10.0] {
            let a = beer_attenuation(kt, d);
            for c in 0..3 {
                assert!(
                    (a[c] - (-sigma[c] * d).exp()).abs() < 1e-14,
                    "d {d} channel {c}"
                );
            }
        }
        // One unit transmits exactly kt; clear stays clear; opaque is dark after any distance and
        // zero distance absorbs nothing (no 0 * inf).
        assert!(close(
            beer_attenuation(DVec3::new(0.5, 0.8, 1.0), 1.0),
            DVec3::new(0.5, 0.8, 1.0)
        ));
        assert_eq!(beer_attenuation(DVec3::ONE, 1e9), DVec3::ONE);
        assert_eq!(beer_attenuation(DVec3::ZERO, 1e-9), DVec3::ZERO);
        assert_eq!(beer_attenuation(DVec3::ZERO, 0.0), DVec3::ONE);
    }

    #[test]
    fn defaults_are_the_course() {
        let o = TraceOptions::default();
        assert_eq!(o.fresnel, Fresnel::Off);
        assert!(!o.beer);
        assert_eq!(o.threshold, 0.0);
        assert_eq!(o.epsilon, EpsilonPolicy::Course);
    }
}
