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

mod mistake;
mod optics;
pub use mistake::{Mistake, Mistakes};
pub use optics::{
    AIR_INDEX, Fresnel, beer_attenuation, distance_attenuation, fresnel_dielectric, fresnel_rs_rp,
    reflect, refract, schlick, shade_light, spec_pow,
};

/// The deepest recursion any command traces (`TraceOptions::max_depth`): a tree of depth `d` may
/// hold `2^d` rays, and 64 is far beyond any picture's need.
pub const MAX_RECURSION: u32 = 64;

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
    /// From the eye through a pixel.
    Primary,
    /// From a hit point towards a light, to find what blocks or filters it.
    Shadow,
    /// The mirror direction at a hit with `kr != 0`.
    Reflected,
    /// Snell's direction at a hit with `kt != 0`.
    Refracted,
}

impl RayKind {
    /// The word the dumps and the stepper print.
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
    /// The words the dumps and the stepper print.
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
    /// What the ray is for.
    pub kind: RayKind,
    /// For shadow rays: the light's index.
    pub light: Option<usize>,
    /// Bounces from the eye (0 for the primary ray; a shadow ray has its hit's depth).
    pub depth: u32,
    /// The point the ray was spawned from (the hit point, or the eye).
    pub origin: DVec3,
    /// The origin actually used, if the policy moved it.
    pub offset_origin: Option<DVec3>,
    /// The `t_min` the ray was traced with.
    pub t_min: f64,
    /// The unit direction.
    pub dir: DVec3,
}

/// A ray's closest hit, as the tracer sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HitRecord {
    /// The closest intersection (object, t, point, normals, uv).
    pub hit: Hit,
    /// True when the ray leaves the object (d . N > 0): the normal was negated.
    pub leaving: bool,
    /// The shading normal after flipping to face the ray.
    pub normal: DVec3,
    /// The material's values at the hit (textures looked up).
    pub material: Shading,
}

/// One light's contribution at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightTerm {
    /// The light's index in the scene.
    pub light: usize,
    /// Unit direction to the light.
    pub l: DVec3,
    /// `N . L`, the cosine of the light's incidence.
    pub n_dot_l: f64,
    /// The Blinn-Phong half vector `normalize(L + V)`.
    pub h: DVec3,
    /// `N . H`, raised to the shininess for the specular term.
    pub n_dot_h: f64,
    /// Distance to a point light.
    pub distance: Option<f64>,
    /// `f_dist = min(1, 1 / (a + b d + c d^2))` (1 for a directional light).
    pub distance_attenuation: f64,
    /// What the shadow ray let through: 1 unblocked, 0 blocked, the product of kt through glass.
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
    /// The object crossed.
    pub object: u32,
    /// Where along the shadow ray.
    pub t: f64,
    /// The crossing point.
    pub point: DVec3,
    /// The object's transmission there, multiplied into the shadow attenuation.
    pub kt: DVec3,
}

/// The reflection step at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectStep {
    /// The weight of the reflected ray's colour.
    pub kr: DVec3,
    /// The mirror direction `R = d - 2 (d . N) N`.
    pub r: DVec3,
    /// With Fresnel on: the interface's reflectance `F`, so that `kr = kr_material + F kt`.
    pub fresnel: Option<f64>,
}

/// The refraction step at a hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefractStep {
    /// The weight of the refracted ray's colour.
    pub kt: DVec3,
    /// The index of the side the ray comes from.
    pub n_i: f64,
    /// The index of the side it goes to.
    pub n_t: f64,
    /// `cos(theta_i) = -d . N`.
    pub cos_i: f64,
    /// `sin^2(theta_t) = (n_i / n_t)^2 (1 - cos_i^2)`; above 1: total internal reflection.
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
    /// The distance travelled inside.
    pub distance: f64,
    /// `kt^distance` per channel.
    pub factor: DVec3,
}

/// Receives every step of the recursion, in evaluation order. All methods default to nothing.
pub trait Recorder {
    /// When false, the tracer skips building the event values altogether.
    const ENABLED: bool;
    /// A ray is about to be traced.
    fn begin(&mut self, _ray: &RayStart) {}
    /// It hit something.
    fn hit(&mut self, _hit: &HitRecord) {}
    /// The local terms: emissive `ke` and ambient `ka * I_a` (times kt when inside).
    fn local(&mut self, _emissive: DVec3, _ambient: DVec3) {}
    /// A shadow ray crossed a transmissive surface.
    fn crossing(&mut self, _c: &Crossing) {}
    /// One light's term at the hit.
    fn light(&mut self, _term: &LightTerm) {}
    /// The reflected ray is about to be spawned.
    fn reflect(&mut self, _step: &ReflectStep) {}
    /// The refraction step (with or without a refracted ray).
    fn refract(&mut self, _step: &RefractStep) {}
    /// Beer's law dimmed the ray's colour.
    fn absorb(&mut self, _a: &Absorption) {}
    /// The ray's colour and why its recursion ended.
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
    /// Eye rays.
    pub primary: u64,
    /// Shadow rays.
    pub shadow: u64,
    /// Reflected rays.
    pub reflected: u64,
    /// Refracted rays.
    pub refracted: u64,
    /// Samples whose colour was NaN or infinite (replaced by black).
    pub non_finite: u64,
}

impl RayCounts {
    /// Rays of every kind.
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflected + self.refracted
    }

    /// Adds another thread's counts.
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

/// Tracing state of one thread: the world, the options, counters and the recorder. `work`
/// counts the intersection queries' work ([`crate::world::WorkCounts`], for `raystep cost`); the
/// default [`NoCount`] compiles it away.
pub struct Tracer<'w, R: Recorder, C: WorkCounter = NoCount> {
    /// The scene and its acceleration structures.
    pub world: &'w World,
    /// What is simulated.
    pub opts: TraceOptions,
    /// Rays cast so far.
    pub counts: RayCounts,
    /// Where the steps go.
    pub rec: R,
    /// The intersection work counted so far.
    pub work: C,
}

impl<'w, R: Recorder> Tracer<'w, R> {
    /// A tracer that counts no work.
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
mod tests;
