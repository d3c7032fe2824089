//! A scene prepared for tracing: a BVH over every mesh's triangles and a top-level BVH over the
//! objects' world bounds. Rays enter each object through its inverse matrix (the lecture's
//! "apply M^-1 to the ray first"), are intersected in local space with a unit direction, and
//! leave with `t_world = t_local / |M^-1 d|` and the normal transformed by `M^-T`.

use std::cell::Cell;

use glam::{DVec2, DVec3};

use crate::bvh::Bvh;
use crate::bvh4::Bvh4;
use crate::geometry::{self, Aabb, LocalHit, Ray, TriangleHit, TriangleRay};
use crate::material::{Material, Shading};
use crate::mesh::Mesh;
use crate::scene::{Object, Scene, Shape};

/// The bottom level of a mesh: its 4-wide BVH and its triangles in the BVH's slot order (vertex
/// indices into the mesh's own positions, which are not copied). `bvh.indices()[slot]` is the
/// triangle's index in [`Mesh::triangles`].
#[derive(Debug, Clone, Default)]
struct MeshAccel {
    bvh: Bvh4,
    tris: Vec<[u32; 3]>,
}

/// A world-space sphere that contains an analytic object: rays that miss it (with a margin far
/// above rounding) skip the object's inverse transform and exact intersection.
#[derive(Debug, Clone, Copy)]
struct BoundSphere {
    center: DVec3,
    radius: f64,
}

impl BoundSphere {
    /// True only when the ray `o + t d`, `t in (0, t_max)`, certainly misses the sphere.
    /// `inv_d2 = 1 / |d|^2`, `inv_len = 1 / |d|`.
    #[inline(always)]
    fn misses(&self, ray: &Ray, inv_d2: f64, inv_len: f64, t_max: f64) -> bool {
        let oc = ray.origin - self.center;
        let b = oc.dot(ray.dir);
        let tc = -b * inv_d2;
        let oc2 = oc.length_squared();
        // The squared distance of the centre from the line. The subtraction cancels when the
        // sphere is far away, by at most a few ulps of |oc|^2: inside the margin below.
        let perp2 = oc2 - b * b * inv_d2;
        let r2 = self.radius * self.radius;
        // Margins far above the rounding of this test and of the exact one in the object's frame.
        if perp2 > r2 * (1.0 + 1e-6) + 1e-9 * oc2 {
            return true;
        }
        // The sphere spans ray parameters [tc - r / |d|, tc + r / |d|].
        let half = self.radius * inv_len;
        let slack = 1e-6 * (half + tc.abs());
        tc + half < -slack || tc - half > t_max + slack
    }
}

/// How a ray is culled from an object before its exact test: by the bounding sphere, or by the
/// world box where that is tighter (a square's box is flat where its sphere is not; a mesh has
/// only a box). Both are conservative: a ray they cull cannot hit the object.
#[derive(Debug, Clone, Copy)]
enum Cull {
    Sphere(BoundSphere),
    Box(Aabb),
}

impl Cull {
    fn new(sphere: Option<BoundSphere>, bounds: Aabb) -> Cull {
        let e = bounds.max - bounds.min;
        match sphere {
            Some(s) if 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3) <= e.x * e.y * e.z => {
                Cull::Sphere(s)
            }
            _ => Cull::Box(bounds),
        }
    }

    #[inline(always)]
    fn misses(&self, ray: &Ray, pre: &RayPre, t_max: f64) -> bool {
        match self {
            Cull::Sphere(s) => s.misses(ray, pre.inv_d2, pre.inv_len, t_max),
            Cull::Box(b) => b.hit(ray.origin, pre.inv_dir, t_max).is_none(),
        }
    }
}

/// Per-ray constants of the culling tests.
#[derive(Debug, Clone, Copy)]
struct RayPre {
    /// `1 / |d|^2` and `1 / |d|` (the bounding-sphere test).
    inv_d2: f64,
    inv_len: f64,
    /// `1 / d` per axis (the slab test).
    inv_dir: DVec3,
}

/// A closest-hit candidate: which object, its world `t`, and for meshes the triangle's slot and
/// barycentrics. Normals and texture coordinates are computed for the winner only.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    object: u32,
    t: f64,
    slot: u32,
    beta: f64,
    gamma: f64,
    /// The ray in the object's frame and the local `t`, kept so that completing the winner
    /// repeats none of the arithmetic (the values are the ones a recomputation would give).
    local_origin: DVec3,
    local_dir: DVec3,
    t_local: f64,
}

/// A closest hit in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// World-space ray parameter.
    pub t: f64,
    /// Index into `Scene::objects`.
    pub object: u32,
    /// World-space hit point.
    pub point: DVec3,
    /// Unit geometric normal in world space (outward, or facing the ray for two-sided surfaces).
    pub geometric_normal: DVec3,
    /// Unit shading normal in world space: the geometric one, or the Phong-interpolated one on a
    /// mesh with vertex normals. The course shades, reflects, refracts and decides inside/outside
    /// with this one.
    pub normal: DVec3,
    /// Texture coordinates at the hit.
    pub uv: DVec2,
    /// Which triangle, for a mesh.
    pub triangle: Option<TriangleHit>,
}

/// A scene ready to trace: the scene and its acceleration structures (a top-level BVH over the objects, one per mesh).
#[derive(Debug, Clone)]
pub struct World {
    /// The scene it was built from.
    pub scene: Scene,
    top: Bvh,
    /// Per object, its mesh's bottom level (boxed: most objects have none).
    meshes: Vec<Option<Box<MeshAccel>>>,
    /// Per object, the conservative test that spares most rays its exact one.
    cull: Vec<Cull>,
    /// Few objects: scan them in order (each behind its cull) instead of the top BVH.
    flat: bool,
    /// Whether any material can transmit light (decides how shadow rays are traced).
    pub has_transmissive: bool,
    /// Per object: every material it can show transmits nothing (kt is a constant zero), so a
    /// shadow ray that meets it is blocked without evaluating the hit.
    opaque: Vec<bool>,
    /// Per object: some material it can show is texture-mapped, so shading needs the hit's uv.
    reads_uv: Vec<bool>,
}

/// What a shadow ray meets first (see [`World::first_blocker`]).
#[derive(Debug, Clone, Copy)]
pub enum Blocker {
    /// An object that transmits nothing: the light is blocked, whatever the hit's details.
    Opaque,
    /// A surface that may transmit light, with its full hit.
    Surface(Hit),
}

/// Counts the work of intersection queries, for `raystep cost` ([`WorkCells`]). Counting is a
/// parameter of the one intersection path: every method defaults to nothing, and the renderer's
/// [`NoCount`] is a zero-sized `Copy` value with `ON = false`, passed by value, so that its
/// monomorphized path has neither counting code nor an extra argument.
pub trait WorkCounter: Copy {
    /// False for [`NoCount`]: callers skip computing what they would only count.
    const ON: bool;
    /// One world query (a closest-hit or an any-hit search): one ray, or one more stretch of a
    /// shadow ray past a surface it crosses.
    #[inline(always)]
    fn query(self) {}
    /// One object's bounding test (its sphere or box cull, before the exact test).
    #[inline(always)]
    fn bound(self) {}
    /// One exact intersection test: an analytic object in its own frame, or one triangle.
    #[inline(always)]
    fn test(self) {}
    /// One hit found closer than [`SELF_HIT_T`] times the ray origin's largest coordinate.
    #[inline(always)]
    fn self_hit(self) {}
}

/// The renderer's counter: counts nothing, costs nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCount;

impl WorkCounter for NoCount {
    const ON: bool = false;
}

/// What intersection queries did, summed over a render (see [`WorkCounter`]'s methods).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WorkCounts {
    /// World queries (closest hit or any hit), one per ray asked.
    pub queries: u64,
    /// Bounding tests of objects (their boxes or bounding shapes).
    pub bounds: u64,
    /// Exact intersection tests (objects past their bounding test, and triangles).
    pub tests: u64,
    /// Hits closer than `SELF_HIT_T` times the origin's magnitude.
    pub self_hits: u64,
}

impl WorkCounts {
    /// Adds another count to this one.
    pub fn add(&mut self, o: &WorkCounts) {
        self.queries += o.queries;
        self.bounds += o.bounds;
        self.tests += o.tests;
        self.self_hits += o.self_hits;
    }
}

/// The counting counter: cells, so that a shared reference to them is `Copy` like [`NoCount`]
/// and goes down the same by-value parameter. One per thread (not `Sync`).
#[derive(Debug, Default)]
pub struct WorkCells {
    queries: Cell<u64>,
    bounds: Cell<u64>,
    tests: Cell<u64>,
    self_hits: Cell<u64>,
}

impl WorkCells {
    /// The counts so far.
    pub fn counts(&self) -> WorkCounts {
        WorkCounts {
            queries: self.queries.get(),
            bounds: self.bounds.get(),
            tests: self.tests.get(),
            self_hits: self.self_hits.get(),
        }
    }
}

fn bump(c: &Cell<u64>) {
    c.set(c.get() + 1);
}

impl WorkCounter for &WorkCells {
    const ON: bool = true;
    fn query(self) {
        bump(&self.queries);
    }
    fn bound(self) {
        bump(&self.bounds);
    }
    fn test(self) {
        bump(&self.tests);
    }
    fn self_hit(self) {
        bump(&self.self_hits);
    }
}

/// A hit this close to the ray's origin, relative to the origin's largest coordinate, is taken to
/// be the surface the ray starts on, found again through rounding: a hit point is computed to a
/// few ulps, so a spawned ray that re-finds its own surface does so at `t` of that order.
/// Measured with `t > 0` on reflected, refracted and shadow rays from every primary hit of the
/// built-in scene and of six course scenes (spheres, meshes, boxes, a cone): such hits fall at
/// 1e-21 .. 1e-12 of `|Q|`, genuine ones at 1e-5 and beyond; 1e-9 sits three decades from both.
/// Only counted (`raystep cost`'s self-hits column), never used to trace.
pub const SELF_HIT_T: f64 = 1e-9;

/// Counts a hit at world `t` of `ray` as a self-hit when it is that close (see [`SELF_HIT_T`]).
#[inline(always)]
fn count_hit<C: WorkCounter>(work: C, ray: &Ray, t: f64) {
    if C::ON && t < SELF_HIT_T * ray.origin.abs().max_element() {
        work.self_hit();
    }
}

/// Up to this many objects, a linear scan behind the culls beats the top-level BVH.
const FLAT_MAX: usize = 12;

/// Local-space bounds of a primitive.
fn local_bounds(shape: &Shape) -> Aabb {
    match shape {
        Shape::Sphere => Aabb::new(DVec3::splat(-1.0), DVec3::splat(1.0)),
        Shape::Box => Aabb::new(DVec3::splat(-0.5), DVec3::splat(0.5)),
        Shape::Square => Aabb::new(DVec3::new(-0.5, -0.5, 0.0), DVec3::new(0.5, 0.5, 0.0)),
        Shape::Cylinder { .. } => Aabb::new(DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 1.0)),
        Shape::Cone {
            height,
            bottom_radius,
            top_radius,
            ..
        } => {
            let r = cone_radius(*height, *bottom_radius, *top_radius);
            Aabb::new(DVec3::new(-r, -r, 0.0), DVec3::new(r, r, *height))
        }
        Shape::Mesh(m) => m.positions.iter().fold(Aabb::EMPTY, |b, p| b.grow(*p)),
    }
}

/// The largest radius of a cone's body or caps (the course's minimum slope can widen the body past
/// both radii, see [`geometry::intersect_cone`]).
fn cone_radius(h: f64, r0: f64, r1: f64) -> f64 {
    r0.max(r1) + geometry::MIN_CONE_SLOPE * h
}

/// A local-space sphere around an analytic primitive (`None` for meshes).
fn local_sphere(shape: &Shape) -> Option<(DVec3, f64)> {
    Some(match shape {
        Shape::Sphere => (DVec3::ZERO, 1.0),
        Shape::Box => (DVec3::ZERO, 0.75f64.sqrt()),
        Shape::Square => (DVec3::ZERO, 0.5f64.sqrt()),
        Shape::Cylinder { .. } => (DVec3::new(0.0, 0.0, 0.5), 1.25f64.sqrt()),
        Shape::Cone {
            height,
            bottom_radius,
            top_radius,
            ..
        } => {
            let r = cone_radius(*height, *bottom_radius, *top_radius);
            (
                DVec3::new(0.0, 0.0, height * 0.5),
                (r * r + height * height * 0.25).sqrt(),
            )
        }
        Shape::Mesh(_) => return None,
    })
}

/// The world bounding sphere of an analytic object: the local one mapped by the object's matrix,
/// its radius scaled by an upper bound of the matrix's largest singular value (Gershgorin on
/// `M^T M`, exact for rotations with any axis scaling applied first).
fn bound_sphere(o: &Object) -> Option<BoundSphere> {
    let (c, r) = local_sphere(&o.shape)?;
    let m = glam::DMat3::from_mat4(o.transform.world_from_object);
    let g = m.transpose() * m;
    let cols = [g.x_axis, g.y_axis, g.z_axis];
    let lambda = (0..3)
        .map(|i| cols[0][i].abs() + cols[1][i].abs() + cols[2][i].abs())
        .fold(0.0, f64::max);
    let radius = r * lambda.sqrt() * (1.0 + 1e-9);
    let center = o.transform.point_to_world(c);
    (radius.is_finite() && center.is_finite()).then_some(BoundSphere { center, radius })
}

fn world_bounds(o: &Object, mesh: Option<&MeshAccel>) -> Aabb {
    let local = mesh.map_or_else(|| local_bounds(&o.shape), |m| m.bvh.bounds());
    if local.is_empty() {
        return local;
    }
    let b = local
        .corners()
        .iter()
        .fold(Aabb::EMPTY, |b, c| b.grow(o.transform.point_to_world(*c)));
    // Pad by a relative hair so that rounding in the transform never culls a grazing hit.
    let pad = (b.max - b.min).max_element().max(b.max.abs().max_element()) * 1e-12;
    Aabb::new(b.min - pad, b.max + pad)
}

fn build_mesh(m: &Mesh) -> MeshAccel {
    let bvh = Bvh4::from_binary(Bvh::build_triangles(&m.positions, &m.triangles));
    let tris = bvh
        .indices()
        .iter()
        .map(|&p| m.triangles[p as usize])
        .collect();
    MeshAccel { bvh, tris }
}

/// The three vertices of a triangle.
#[inline(always)]
fn triangle_vertices(pos: &[DVec3], t: [u32; 3]) -> [DVec3; 3] {
    t.map(|i| pos[i as usize])
}

/// The vertices of triangle `t`, read in place (for [`TriangleRay::intersect_refs`]).
#[inline(always)]
fn triangle_refs(pos: &[DVec3], t: [u32; 3]) -> [&[f64; 3]; 3] {
    t.map(|i| pos[i as usize].as_ref())
}

impl World {
    /// Builds the acceleration structures for `scene`.
    pub fn new(scene: Scene) -> World {
        let meshes: Vec<Option<Box<MeshAccel>>> = scene
            .objects
            .iter()
            .map(|o| match &o.shape {
                Shape::Mesh(m) => Some(Box::new(build_mesh(m))),
                _ => None,
            })
            .collect();
        let bounds: Vec<Aabb> = scene
            .objects
            .iter()
            .zip(&meshes)
            .map(|(o, m)| world_bounds(o, m.as_deref()))
            .collect();
        let top = Bvh::build(&bounds);
        let cull = scene
            .objects
            .iter()
            .zip(&bounds)
            .map(|(o, b)| Cull::new(bound_sphere(o), *b))
            .collect();
        // The materials a hit on an object can evaluate: per-vertex ones replace the object's.
        fn materials(o: &Object) -> Vec<&Material> {
            match &o.shape {
                Shape::Mesh(m) if m.materials.is_some() => m.materials.iter().flatten().collect(),
                _ => vec![&*o.material],
            }
        }
        let (opaque, reads_uv): (Vec<bool>, Vec<bool>) = scene
            .objects
            .iter()
            .map(|o| {
                let ms = materials(o);
                (
                    ms.iter().all(|m| m.transmissive.is_zero()),
                    ms.iter().any(|m| m.uses_texture()),
                )
            })
            .unzip();
        let has_transmissive = opaque.iter().any(|o| !o);
        let flat = scene.objects.len() <= FLAT_MAX;
        World {
            scene,
            top,
            meshes,
            cull,
            flat,
            has_transmissive,
            opaque,
            reads_uv,
        }
    }

    /// Triangles in all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().flatten().map(|m| m.tris.len()).sum()
    }

    /// Bytes used by the acceleration structures: both levels of BVH nodes, the slot-to-triangle
    /// maps and the slot-ordered vertex indices (the meshes' own vertex data is not counted here).
    pub fn accel_bytes(&self) -> usize {
        self.top.memory_bytes()
            + self.cull.len() * std::mem::size_of::<Cull>()
            + self
                .meshes
                .iter()
                .flatten()
                .map(|m| m.bvh.memory_bytes() + m.tris.len() * std::mem::size_of::<[u32; 3]>())
                .sum::<usize>()
    }

    /// Per-ray constants of the culling tests.
    #[inline(always)]
    fn ray_pre(ray: &Ray) -> RayPre {
        let d2 = ray.dir.length_squared();
        // The tracer's directions are unit up to rounding: skip a division and a square root
        // (an error of 1e-12 is far inside the test's margins).
        let (inv_d2, inv_len) = if (d2 - 1.0).abs() < 1e-12 {
            (1.0, 1.0)
        } else {
            (1.0 / d2, 1.0 / d2.sqrt())
        };
        RayPre {
            inv_d2,
            inv_len,
            inv_dir: ray.dir.recip(),
        }
    }

    /// The ray in the object's frame: origin, unit direction, and the length of the transformed
    /// world direction (`t_world = t_local / len`).
    #[inline(always)]
    fn local_ray(obj: &Object, ray: &Ray) -> Option<(DVec3, DVec3, f64)> {
        if obj.transform.is_identity {
            return Some((ray.origin, ray.dir, 1.0));
        }
        let o = obj.transform.point_to_object(ray.origin);
        let d = obj.transform.vector_to_object(ray.dir);
        let len = d.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        Some((o, d / len, len))
    }

    /// The nearest hit on one object with local `t > t_min` and world `t < t_max`: its world `t`
    /// (and triangle, for meshes). Nothing else is computed.
    #[inline]
    fn candidate<C: WorkCounter>(
        &self,
        index: u32,
        ray: &Ray,
        pre: &RayPre,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> Option<Candidate> {
        work.bound();
        if self.cull[index as usize].misses(ray, pre, t_max) {
            return None;
        }
        self.exact_candidate(index, ray, t_min, t_max, work)
    }

    /// [`World::candidate`] without the cull.
    #[inline(never)]
    fn exact_candidate<C: WorkCounter>(
        &self,
        index: u32,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> Option<Candidate> {
        let i = index as usize;
        let obj = &self.scene.objects[i];
        if C::ON && !matches!(obj.shape, Shape::Mesh(_)) {
            work.test();
        }
        let (o, d, len) = Self::local_ray(obj, ray)?;
        let (t_local, slot, beta, gamma) = match &obj.shape {
            Shape::Sphere => (geometry::sphere_t(o, d, t_min)?, 0, 0.0, 0.0),
            Shape::Box => (geometry::box_t(o, d, t_min)?.0, 0, 0.0, 0.0),
            Shape::Square => (geometry::square_t(o, d, t_min)?, 0, 0.0, 0.0),
            Shape::Mesh(mesh) => {
                let acc = self.meshes[i].as_ref()?;
                let pos = &mesh.positions[..];
                let tris = &acc.tris[..];
                let tray = TriangleRay::new(o, d);
                let mut best: Option<(f64, usize, f64, f64)> = None;
                acc.bvh.closest_slots(o, d, t_max * len, |s, tmax| {
                    work.test();
                    let [a, b, c] = triangle_refs(pos, tris[s]);
                    let (t, b, g) = tray.intersect_refs(a, b, c, t_min, tmax)?;
                    if best.is_none_or(|bb| t < bb.0) {
                        best = Some((t, s, b, g));
                    }
                    Some(t)
                });
                let (t, s, b, g) = best?;
                (t, s as u32, b, g)
            }
            shape => (Self::analytic(shape, o, d, t_min)?.t, 0, 0.0, 0.0),
        };
        let t = t_local / len;
        if t < t_max && t.is_finite() {
            count_hit(work, ray, t);
        }
        (t < t_max && t.is_finite()).then_some(Candidate {
            object: index,
            t,
            slot,
            beta,
            gamma,
            local_origin: o,
            local_dir: d,
            t_local,
        })
    }

    /// Whether one object blocks the ray within local `t > t_min` and world `t < t_max` (the same
    /// decision as `candidate(..).is_some()`, by an any-hit search inside meshes).
    #[inline]
    fn blocks<C: WorkCounter>(
        &self,
        index: u32,
        ray: &Ray,
        pre: &RayPre,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> bool {
        let i = index as usize;
        let obj = &self.scene.objects[i];
        let Shape::Mesh(mesh) = &obj.shape else {
            return self
                .candidate(index, ray, pre, t_min, t_max, work)
                .is_some();
        };
        work.bound();
        if self.cull[i].misses(ray, pre, t_max) {
            return false;
        }
        let Some(acc) = self.meshes[i].as_ref() else {
            return false;
        };
        let Some((o, d, len)) = Self::local_ray(obj, ray) else {
            return false;
        };
        let pos = &mesh.positions[..];
        let tris = &acc.tris[..];
        let t_max_local = t_max * len;
        let tray = TriangleRay::new(o, d);
        // Blocked iff some triangle is hit within both bounds: the closest one then is too.
        acc.bvh.any_slots(o, d, t_max_local, |s| {
            work.test();
            let [a, b, c] = triangle_refs(pos, tris[s]);
            tray.intersect_refs(a, b, c, t_min, t_max_local)
                .is_some_and(|(t, _, _)| {
                    let blocked = t / len < t_max;
                    if blocked {
                        count_hit(work, ray, t / len);
                    }
                    blocked
                })
        })
    }

    /// The full local hit of an analytic primitive.
    #[inline]
    fn analytic(shape: &Shape, o: DVec3, d: DVec3, t_min: f64) -> Option<LocalHit> {
        match shape {
            Shape::Sphere => geometry::intersect_sphere(o, d, t_min),
            Shape::Box => geometry::intersect_box(o, d, t_min),
            Shape::Square => geometry::intersect_square(o, d, t_min),
            Shape::Cylinder { capped } => geometry::intersect_cylinder(o, d, t_min, *capped),
            Shape::Cone {
                height,
                bottom_radius,
                top_radius,
                capped,
            } => {
                geometry::intersect_cone(o, d, t_min, *height, *bottom_radius, *top_radius, *capped)
            }
            Shape::Mesh(_) => None,
        }
    }

    /// Completes the winning candidate into a world-space [`Hit`]: the local normal and texture
    /// coordinates (on the candidate's local ray, by the primitive's full routine, which finds the
    /// same `t`; a sphere's normal is its hit point), then the normal by `M^-T`.
    ///
    /// Texture coordinates are computed when `full` is set or the object's material reads them;
    /// otherwise a sphere's `uv` (two inverse trigonometric calls) is left at zero.
    fn finish(&self, ray: &Ray, t_min: f64, c: Candidate, full: bool) -> Option<Hit> {
        let index = c.object;
        let obj = &self.scene.objects[index as usize];
        let (o, d) = (c.local_origin, c.local_dir);
        let to_world = |n: DVec3| {
            let w = if obj.transform.is_identity {
                n
            } else {
                obj.transform.normal_to_world * n
            };
            w.try_normalize().unwrap_or(DVec3::Z)
        };
        let (normal, geometric_normal, uv, triangle) = match &obj.shape {
            Shape::Mesh(mesh) => {
                let acc = self.meshes[index as usize].as_ref()?;
                let p = acc.bvh.indices()[c.slot as usize];
                let idx = acc.tris[c.slot as usize];
                let [v0, v1, v2] = triangle_vertices(&mesh.positions, idx);
                let (e1, e2) = (v1 - v0, v2 - v0);
                let (beta, gamma) = (c.beta, c.gamma);
                let bary = [1.0 - beta - gamma, beta, gamma];
                let face = e1.cross(e2);
                let normal = match &mesh.normals {
                    Some(ns) => {
                        let n = ns[idx[0] as usize] * bary[0]
                            + ns[idx[1] as usize] * bary[1]
                            + ns[idx[2] as usize] * bary[2];
                        if n.length_squared() > 0.0 { n } else { face }
                    }
                    None => face,
                };
                let uv = match &mesh.uvs {
                    Some(uvs) => {
                        uvs[idx[0] as usize] * bary[0]
                            + uvs[idx[1] as usize] * bary[1]
                            + uvs[idx[2] as usize] * bary[2]
                    }
                    None => DVec2::new(beta, gamma),
                };
                (
                    to_world(normal),
                    to_world(face),
                    uv,
                    Some(TriangleHit { triangle: p, bary }),
                )
            }
            // The unit sphere's normal is the hit point.
            Shape::Sphere if !(full || self.reads_uv[index as usize]) => {
                let n = to_world(o + c.t_local * d);
                (n, n, DVec2::ZERO, None)
            }
            shape => {
                let h = Self::analytic(shape, o, d, t_min)?;
                let n = to_world(h.normal);
                (n, n, h.uv, None)
            }
        };
        Some(Hit {
            t: c.t,
            object: index,
            point: ray.at(c.t),
            geometric_normal,
            normal,
            uv,
            triangle,
        })
    }

    /// The closest hit with local `t > t_min` and world `t < t_max`, with every field computed.
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        self.intersect_detail(ray, t_min, t_max, true)
    }

    /// [`World::intersect`], counting its work.
    pub fn intersect_counted<C: WorkCounter>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> Option<Hit> {
        self.intersect_detail_counted(ray, t_min, t_max, true, work)
    }

    /// [`World::intersect`], with texture coordinates only where the material reads them unless
    /// `full` (the renderer's path: `uv` cannot change a pixel where no texture is sampled).
    pub fn intersect_detail(&self, ray: &Ray, t_min: f64, t_max: f64, full: bool) -> Option<Hit> {
        self.intersect_detail_counted(ray, t_min, t_max, full, NoCount)
    }

    /// [`World::intersect_detail`], counting its work.
    pub fn intersect_detail_counted<C: WorkCounter>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        full: bool,
        work: C,
    ) -> Option<Hit> {
        let c = self.closest(ray, t_min, t_max, work)?;
        self.finish(ray, t_min, c, full)
    }

    /// What a shadow ray meets first within local `t > t_min` and world `t < t_max`: an opaque
    /// object (its hit is not computed, unless `full`) or a surface that may transmit light.
    pub fn first_blocker(&self, ray: &Ray, t_min: f64, t_max: f64, full: bool) -> Option<Blocker> {
        self.first_blocker_counted(ray, t_min, t_max, full, NoCount)
    }

    /// [`World::first_blocker`], counting its work.
    pub fn first_blocker_counted<C: WorkCounter>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        full: bool,
        work: C,
    ) -> Option<Blocker> {
        let c = self.closest(ray, t_min, t_max, work)?;
        if self.opaque[c.object as usize] && !full {
            return Some(Blocker::Opaque);
        }
        self.finish(ray, t_min, c, full).map(Blocker::Surface)
    }

    /// The closest candidate: which object, its `t`, and for meshes the triangle.
    fn closest<C: WorkCounter>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> Option<Candidate> {
        work.query();
        let mut best: Option<Candidate> = None;
        let pre = Self::ray_pre(ray);
        if self.flat {
            let mut t_max = t_max;
            for (i, cull) in self.cull.iter().enumerate() {
                // The cull inline, the exact test out of line: most objects stop at the cull.
                work.bound();
                if cull.misses(ray, &pre, t_max) {
                    continue;
                }
                if let Some(c) = self.exact_candidate(i as u32, ray, t_min, t_max, work) {
                    if best.is_none_or(|b| c.t < b.t) {
                        best = Some(c);
                    }
                    t_max = t_max.min(c.t);
                }
            }
            return best;
        }
        self.top.closest(ray.origin, ray.dir, t_max, |i, tmax| {
            let c = self.candidate(i, ray, &pre, t_min, tmax, work)?;
            if best.is_none_or(|b| c.t < b.t) {
                best = Some(c);
            }
            Some(c.t)
        });
        best
    }

    /// Whether anything lies on the ray within local `t > t_min` and world `t < t_max` (any hit;
    /// for shadow rays in scenes where nothing transmits).
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<u32> {
        self.occluded_counted(ray, t_min, t_max, NoCount)
    }

    /// [`World::occluded`], counting its work.
    pub fn occluded_counted<C: WorkCounter>(
        &self,
        ray: &Ray,
        t_min: f64,
        t_max: f64,
        work: C,
    ) -> Option<u32> {
        work.query();
        let mut found = None;
        let pre = Self::ray_pre(ray);
        if self.flat {
            return (0..self.scene.objects.len() as u32)
                .find(|&i| self.blocks(i, ray, &pre, t_min, t_max, work));
        }
        self.top.any(ray.origin, ray.dir, t_max, |i| {
            if self.blocks(i, ray, &pre, t_min, t_max, work) {
                found = Some(i);
                true
            } else {
                false
            }
        });
        found
    }

    /// The material of a hit, evaluated: textures at the hit's uv, per-vertex materials blended by
    /// the barycentric weights.
    pub fn shading(&self, hit: &Hit) -> Shading {
        let obj = &self.scene.objects[hit.object as usize];
        if let (Shape::Mesh(m), Some(th)) = (&obj.shape, hit.triangle) {
            if let Some(ms) = &m.materials {
                let idx = m.triangles[th.triangle as usize];
                let s = idx.map(|i| ms[i as usize].eval(hit.uv));
                return Shading::blend([&s[0], &s[1], &s[2]], th.bary);
            }
        }
        obj.material.eval(hit.uv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_scene;
    use crate::test_rng::rng;

    /// Ten objects, one per line: of every analytic kind, transformed (rotated, non-uniformly scaled, one
    /// square flat in world space), plus a small mesh: flat scan.
    const SCENE: &str = r#"SBT-raytracer 1.0
camera { position = (0, 0, 10); look_at = (0, 0, 0); }
sphere { material = { diffuse = (1, 0, 0); } }
translate(2, 0.5, -1, scale(0.5, 1.5, 0.8, sphere { material = { diffuse = (1, 0, 0); } }))
translate(-2, 1, 0, rotate(1, 1, 0, 0.7, box { material = { diffuse = (1, 0, 0); } }))
translate(0, -2, 0, scale(6, rotate(1, 0, 0, -1.5707963267948966, square { material = { diffuse = (1, 0, 0); } })))
translate(1, 2, 1, rotate(0, 1, 1, 0.4, cylinder { capped = false; material = { diffuse = (1, 0, 0); } }))
translate(-1, -1, 2, scale(0.4, 0.4, 2, cylinder { material = { diffuse = (1, 0, 0); } }))
translate(3, -1, 1, cone { height = 1.5; bottom_radius = 0.7; top_radius = 0.1; material = { diffuse = (1, 0, 0); } })
translate(-3, -1, -2, scale(1.5, sphere { material = { diffuse = (1, 0, 0); } }))
translate(0, 3, -2, scale(3, 0.2, 1, box { material = { diffuse = (1, 0, 0); } }))
trimesh { points = ((0, 0, 3), (1, 0, 3), (0, 1, 3.5), (1, 1, 2.5)); faces = ((0, 1, 2), (1, 3, 2)); material = { diffuse = (1, 0, 0); } }
"#;

    /// The nearest exact hit over every object, with no cull at all.
    fn brute(w: &World, ray: &Ray, t_min: f64, t_max: f64) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        let mut t_max = t_max;
        for i in 0..w.scene.objects.len() as u32 {
            if let Some(c) = w.exact_candidate(i, ray, t_min, t_max, NoCount) {
                best = Some((i, c.t));
                t_max = c.t;
            }
        }
        best
    }

    /// The flat scan's culls must never drop an object the exact test hits: closest and occluded
    /// agree with the unculled brute force on rays from everywhere, in every direction
    /// (including from on and inside the objects, and with finite `t_max` like shadow rays).
    #[test]
    fn flat_scan_culls_nothing_the_exact_test_hits() {
        let w = World::new(parse_scene(SCENE, "t.ray", None).unwrap());
        assert!(w.flat && w.scene.objects.len() == 10);
        agrees_with_brute_force(&w);
    }

    /// The same through the top-level BVH: the scene twice, the copy shifted and turned, is too
    /// many objects for the flat scan.
    #[test]
    fn top_bvh_culls_nothing_the_exact_test_hits() {
        let (head, objects) = SCENE.split_at(SCENE.find("sphere {").unwrap());
        let copy: String = objects
            .lines()
            .map(|o| format!("translate(0.3, -0.2, 0.5, rotate(0, 1, 0, 0.5, {o}))\n"))
            .collect();
        let src = format!("{head}{objects}{copy}");
        let w = World::new(parse_scene(&src, "t.ray", None).unwrap());
        assert!(!w.flat && w.scene.objects.len() == 20);
        agrees_with_brute_force(&w);
    }

    fn agrees_with_brute_force(w: &World) {
        let n = w.scene.objects.len();
        // Both kinds of cull are exercised.
        assert!(w.cull.iter().any(|c| matches!(c, Cull::Box(_))));
        assert!(w.cull.iter().any(|c| matches!(c, Cull::Sphere(_))));
        let mut r = rng(7);
        let (mut hits, mut objects_hit) = (0, 0u32);
        for k in 0..40_000 {
            let o = DVec3::new(r() * 10.0 - 5.0, r() * 10.0 - 5.0, r() * 10.0 - 5.0);
            let mut d = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize();
            let mut t_max = if k % 2 == 0 { f64::INFINITY } else { r() * 6.0 };
            if k % 4 < 2 {
                // Aimed at a point of an object's local bounding sphere (the sphere itself for
                // spheres): silhouettes and grazing rays, ending just before or after the point.
                let obj = &w.scene.objects[k % n];
                if let Some((c, radius)) = local_sphere(&obj.shape) {
                    let u = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize();
                    let p = obj.transform.point_to_world(c + radius * u);
                    d = (p - o).normalize();
                    if k % 4 == 1 {
                        t_max = (p - o).length() * (1.0 + (r() - 0.5) * 1e-3);
                    }
                }
            }
            if k % 7 == 0 {
                // Axis-parallel directions (infinite inverse components).
                d = [DVec3::X, DVec3::NEG_Y, DVec3::Z][k % 3];
            }
            if k % 5 == 0 {
                // A direction of length 3: the culls' 1/|d| path.
                d *= 3.0;
            }
            let ray = Ray::new(o, d);
            let want = brute(w, &ray, 1e-5, t_max);
            let got = w
                .closest(&ray, 1e-5, t_max, NoCount)
                .map(|c| (c.object, c.t));
            assert_eq!(got, want, "ray {k}: {ray:?} t_max {t_max}");
            assert_eq!(
                w.occluded(&ray, 1e-5, t_max).is_some(),
                want.is_some(),
                "ray {k}"
            );
            if let Some((i, _)) = want {
                hits += 1;
                objects_hit |= 1 << i;
            }
        }
        // The rays do exercise the test: many hits, on every object.
        assert!(hits > 10_000, "{hits}");
        assert_eq!(objects_hit, (1 << n) - 1);
    }
}
