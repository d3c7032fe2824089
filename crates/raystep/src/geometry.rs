//! Rays, bounding boxes and the ray-primitive intersection routines, each in its primitive's local
//! frame.
//!
//! Conventions, chosen to reproduce the course's sample solution:
//! - A routine receives a local ray with a **unit** direction and a lower bound `t_min` on the ray
//!   parameter. The course's `RAY_EPSILON = 1e-5` is applied here, in local units, exactly where the
//!   sample solution applies it; other epsilon policies pass a different `t_min` (see `epsilon`).
//! - A routine returns the nearest hit with `t > t_min`, the **outward** geometric normal (not
//!   necessarily unit length), and texture coordinates. Deciding which side was hit, and flipping the
//!   normal to face the ray, happens once, in the tracer. The exceptions are the course's two-sided
//!   surfaces: the square and the body of an uncapped cylinder or cone return the normal facing the
//!   ray, as the sample solution does.
//! - Quadratics are solved in the stable form (`q = -(b + sign(b) sqrt(disc)) / 2`), so a ray starting
//!   on a surface finds its own surface at `t ~ 0`, not at a cancelled large number.

use glam::{DVec2, DVec3};

/// A ray `P + t d`. `dir` is unit length for every ray the tracer spawns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: DVec3,
    /// Its direction (not necessarily unit).
    pub dir: DVec3,
}

impl Ray {
    /// A ray from `origin` along `dir`.
    pub fn new(origin: DVec3, dir: DVec3) -> Ray {
        Ray { origin, dir }
    }

    /// The point at parameter `t`: `origin + t dir`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }
}

/// The relative slack of every slab test (here, and in the BVH nodes): flat boxes (a square's, a
/// planar mesh's) are never culled by rounding.
pub const SLAB_SLACK: f64 = 1.0 + 4.0 * f64::EPSILON;

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// The low corner.
    pub min: DVec3,
    /// The high corner.
    pub max: DVec3,
}

impl Aabb {
    /// The empty box: `union` with it changes nothing.
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// The box with these corners.
    pub fn new(min: DVec3, max: DVec3) -> Aabb {
        Aabb { min, max }
    }

    /// The smallest box containing both.
    #[inline]
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb::new(self.min.min(o.min), self.max.max(o.max))
    }

    /// The smallest box containing this one and `p`.
    #[inline]
    pub fn grow(self, p: DVec3) -> Aabb {
        Aabb::new(self.min.min(p), self.max.max(p))
    }

    /// The box's centre.
    pub fn centroid(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }

    /// Whether it contains no point (`min > max` on some axis).
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// Half the surface area (the constant factor does not matter to the SAH).
    pub fn half_area(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.max - self.min;
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// The eight corners.
    pub fn corners(&self) -> [DVec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            DVec3::new(a.x, a.y, a.z),
            DVec3::new(b.x, a.y, a.z),
            DVec3::new(a.x, b.y, a.z),
            DVec3::new(b.x, b.y, a.z),
            DVec3::new(a.x, a.y, b.z),
            DVec3::new(b.x, a.y, b.z),
            DVec3::new(a.x, b.y, b.z),
            DVec3::new(b.x, b.y, b.z),
        ]
    }

    /// Slab test: the entry distance if the ray meets the closed box within `[0, t_max]` (see
    /// [`slab_interval`]; any `inv_dir`, infinite components included).
    #[inline]
    pub fn hit(&self, origin: DVec3, inv_dir: DVec3, t_max: f64) -> Option<f64> {
        let (enter, exit) = slab_interval(self.min, self.max, origin, inv_dir, t_max);
        (enter <= exit * SLAB_SLACK).then_some(enter)
    }
}

/// The slab test's entry and exit distances of the ray `origin + t / inv_dir` in the closed box
/// `[min, max]`, clamped to `[0, t_max]`; the box is hit if `enter <= exit` (up to
/// [`SLAB_SLACK`]). Valid for every inverse direction, infinite components included; the BVHs
/// run this on rays with a zero direction component and a cheaper equivalent on the others.
///
/// Each axis is entered at the plane facing the ray, chosen by the sign of `inv_dir` (a `-0.0`
/// component gives `-inf`), so the entry distance is never above the exit one. A zero direction
/// component makes the axis's distances infinite, or `0 * inf = NaN` where the origin lies on the
/// plane: the ray then runs *in* a face, which belongs to the closed box, so that axis bounds
/// nothing, and the comparisons below (false on NaN) skip it. Taking the `min` and `max` of the
/// two distances instead would let a NaN pick its partner: an entry at `+inf` and a missed box
/// (and, in a BVH, every triangle under it), for a ray along a shared edge at x = 0, say.
#[inline(always)]
pub fn slab_interval(
    min: DVec3,
    max: DVec3,
    origin: DVec3,
    inv_dir: DVec3,
    t_max: f64,
) -> (f64, f64) {
    let mut enter = 0.0f64;
    let mut exit = t_max;
    for a in 0..3 {
        let (near, far) = if inv_dir[a].is_sign_negative() {
            (max[a], min[a])
        } else {
            (min[a], max[a])
        };
        let t_near = (near - origin[a]) * inv_dir[a];
        let t_far = (far - origin[a]) * inv_dir[a];
        if t_near > enter {
            enter = t_near;
        }
        if t_far < exit {
            exit = t_far;
        }
    }
    (enter, exit)
}

/// What a local intersection routine reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalHit {
    /// Ray parameter in the local frame (unit local direction).
    pub t: f64,
    /// Geometric normal, local frame, not necessarily unit.
    pub normal: DVec3,
    /// Texture coordinates (zero where the primitive defines none).
    pub uv: DVec2,
}

/// The part of a hit a mesh adds: which triangle and the barycentric weights of its vertices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    /// The triangle's index in its mesh.
    pub triangle: u32,
    /// Weights of vertices a, b, c (alpha, beta, gamma), summing to 1.
    pub bary: [f64; 3],
}

/// Roots of `a t^2 + b t + c = 0` in ascending order, by the numerically stable formula.
#[inline]
pub fn solve_quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let q = -0.5 * (b + s.copysign(b));
    let (t0, t1) = if q == 0.0 {
        // b == 0 and disc == 0 (c == 0): double root at 0.
        (0.0, 0.0)
    } else {
        (q / a, c / q)
    };
    Some(if t0 <= t1 { (t0, t1) } else { (t1, t0) })
}

/// Unit sphere at the origin. The normal is the hit point.
///
/// The discriminant is computed geometrically, `a (1 - |f|^2)` with `f = o - (o.d / a) d` the
/// ray's closest approach to the centre, instead of `b^2 - 4ac`: when the origin is far away in the
/// sphere's own units (a very flat ellipsoid seen from afar), `b^2` and `4ac` are huge and nearly
/// equal, and their difference loses every digit; `f` keeps them. The roots then come from the
/// stable form (`q = -(b' + sign(b') sqrt(disc))`, roots `q / a` and `c / q`).
pub fn intersect_sphere(o: DVec3, d: DVec3, t_min: f64) -> Option<LocalHit> {
    let t = sphere_t(o, d, t_min)?;
    let p = o + t * d;
    Some(LocalHit {
        t,
        normal: p,
        uv: sphere_uv(p),
    })
}

/// The nearest `t > t_min` on the unit sphere (the arithmetic of [`intersect_sphere`], without the
/// normal and texture coordinates, for traversals that need only the distance).
#[inline]
pub fn sphere_t(o: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
    let a = d.length_squared();
    let bh = o.dot(d);
    let f = o - (bh / a) * d;
    let disc = a * (1.0 - f.length_squared());
    if disc.is_nan() || disc < 0.0 || a == 0.0 {
        return None;
    }
    let q = -(bh + disc.sqrt().copysign(bh));
    let c = o.length_squared() - 1.0;
    let (r0, r1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    let (t0, t1) = if r0 <= r1 { (r0, r1) } else { (r1, r0) };
    if t0 > t_min {
        Some(t0)
    } else if t1 > t_min {
        Some(t1)
    } else {
        None
    }
}

/// Longitude/latitude texture coordinates on the unit sphere (z up); u = 0 at -x.
fn sphere_uv(p: DVec3) -> DVec2 {
    let u = 0.5 + p.y.atan2(-p.x) / std::f64::consts::TAU;
    let v = 0.5 + p.z.clamp(-1.0, 1.0).asin() / std::f64::consts::PI;
    DVec2::new(u, v)
}

/// Axis-aligned cube `[-0.5, 0.5]^3`, by slabs. The normal is the axis of the slab that was entered
/// (or left, for a ray starting inside).
pub fn intersect_box(o: DVec3, d: DVec3, t_min: f64) -> Option<LocalHit> {
    let (t, axis) = box_t(o, d, t_min)?;
    let p = o + t * d;
    let mut normal = DVec3::ZERO;
    normal[axis] = if p[axis] > 0.0 { 1.0 } else { -1.0 };
    Some(LocalHit {
        t,
        normal,
        uv: box_uv(p, axis),
    })
}

/// The slab test of [`intersect_box`]: the nearest `t > t_min` and the axis of its face, without
/// the normal and texture coordinates (for traversals that need only the distance).
#[inline]
pub fn box_t(o: DVec3, d: DVec3, t_min: f64) -> Option<(f64, usize)> {
    let mut t_near = f64::NEG_INFINITY;
    let mut t_far = f64::INFINITY;
    let mut near_axis = 0usize;
    let mut far_axis = 0usize;
    for axis in 0..3 {
        let (oa, da) = (o[axis], d[axis]);
        if da == 0.0 {
            if !(-0.5..=0.5).contains(&oa) {
                return None;
            }
            continue;
        }
        let mut t0 = (-0.5 - oa) / da;
        let mut t1 = (0.5 - oa) / da;
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > t_near {
            t_near = t0;
            near_axis = axis;
        }
        if t1 < t_far {
            t_far = t1;
            far_axis = axis;
        }
    }
    if t_near > t_far {
        return None;
    }
    if t_near > t_min {
        Some((t_near, near_axis))
    } else if t_far > t_min {
        Some((t_far, far_axis))
    } else {
        None
    }
}

/// Per-face coordinates: the face is projected onto the two other axes, in `[0, 1]`.
fn box_uv(p: DVec3, axis: usize) -> DVec2 {
    let (a, b) = match axis {
        0 => (p.y, p.z),
        1 => (p.x, p.z),
        _ => (p.x, p.y),
    };
    DVec2::new(a + 0.5, b + 0.5)
}

/// The square `z = 0`, `|x|, |y| <= 0.5`; the normal faces the ray (a two-sided surface).
pub fn intersect_square(o: DVec3, d: DVec3, t_min: f64) -> Option<LocalHit> {
    let t = square_t(o, d, t_min)?;
    let p = o + t * d;
    let normal = if d.z > 0.0 { DVec3::NEG_Z } else { DVec3::Z };
    Some(LocalHit {
        t,
        normal,
        uv: DVec2::new(p.x + 0.5, p.y + 0.5),
    })
}

/// The distance test of [`intersect_square`] alone.
#[inline]
pub fn square_t(o: DVec3, d: DVec3, t_min: f64) -> Option<f64> {
    if d.z == 0.0 {
        return None;
    }
    let t = -o.z / d.z;
    if t.is_nan() || t <= t_min {
        return None;
    }
    let p = o + t * d;
    if p.x.abs() > 0.5 || p.y.abs() > 0.5 {
        return None;
    }
    Some(t)
}

/// Keeps the nearest candidate with `t > t_min`.
#[inline]
fn nearer(best: &mut Option<LocalHit>, cand: LocalHit, t_min: f64) {
    if cand.t > t_min && best.is_none_or(|b| cand.t < b.t) {
        *best = Some(cand);
    }
}

/// The caps of a z-axis cylinder or cone: disc of `radius` at height `z`, outward normal `sign * z`.
#[inline]
fn cap(o: DVec3, d: DVec3, z: f64, radius: f64, sign: f64) -> Option<LocalHit> {
    if d.z == 0.0 {
        return None;
    }
    let t = (z - o.z) / d.z;
    let p = o + t * d;
    (p.x * p.x + p.y * p.y <= radius * radius).then(|| LocalHit {
        t,
        normal: DVec3::new(0.0, 0.0, sign),
        uv: DVec2::new(p.x * 0.5 / radius + 0.5, p.y * 0.5 / radius + 0.5),
    })
}

/// Radius-1 cylinder about z, `z in [0, 1]`, optionally capped.
pub fn intersect_cylinder(o: DVec3, d: DVec3, t_min: f64, capped: bool) -> Option<LocalHit> {
    let mut best = None;
    let a = d.x * d.x + d.y * d.y;
    if a > 0.0 {
        if let Some((t0, t1)) = solve_quadratic(
            a,
            2.0 * (o.x * d.x + o.y * d.y),
            o.x * o.x + o.y * o.y - 1.0,
        ) {
            for t in [t0, t1] {
                let p = o + t * d;
                if t > t_min && (0.0..=1.0).contains(&p.z) {
                    let mut normal = DVec3::new(p.x, p.y, 0.0);
                    if !capped && normal.dot(d) > 0.0 {
                        normal = -normal;
                    }
                    let u = 0.5 + p.y.atan2(p.x) / std::f64::consts::TAU;
                    nearer(
                        &mut best,
                        LocalHit {
                            t,
                            normal,
                            uv: DVec2::new(u, p.z),
                        },
                        t_min,
                    );
                    break;
                }
            }
        }
    }
    if capped {
        for (z, sign) in [(0.0, -1.0), (1.0, 1.0)] {
            if let Some(h) = cap(o, d, z, 1.0, sign) {
                nearer(&mut best, h, t_min);
            }
        }
    }
    best
}

/// Cone along z: radius `r0` at z = 0 and `r1` at z = `h`. The side satisfies
/// `x^2 + y^2 = (r0 + k z)^2` with `k = (r1 - r0) / h`.
///
/// Course quirk, kept for parity: the sample solution's cone forces a slope of at least 0.001
/// (`|k| < 0.001` becomes `k = +0.001`), so a cone with equal radii widens very slightly toward its
/// top (`r0 + 0.001 h`) while its top cap keeps radius `r1`. The turtle scene's legs show it.
pub fn intersect_cone(
    o: DVec3,
    d: DVec3,
    t_min: f64,
    h: f64,
    r0: f64,
    r1: f64,
    capped: bool,
) -> Option<LocalHit> {
    let k = (r1 - r0) / h;
    let k = if k.abs() < MIN_CONE_SLOPE {
        MIN_CONE_SLOPE
    } else {
        k
    };
    let ro = r0 + k * o.z;
    let a = d.x * d.x + d.y * d.y - k * k * d.z * d.z;
    let b = 2.0 * (o.x * d.x + o.y * d.y - k * ro * d.z);
    let c = o.x * o.x + o.y * o.y - ro * ro;
    let mut best = None;
    if let Some((t0, t1)) = solve_quadratic(a, b, c) {
        for t in [t0, t1] {
            let p = o + t * d;
            if t > t_min && (0.0..=h).contains(&p.z) {
                let r = r0 + k * p.z;
                let mut normal = DVec3::new(p.x, p.y, -k * r);
                if !capped && normal.dot(d) > 0.0 {
                    normal = -normal;
                }
                let u = 0.5 + p.y.atan2(p.x) / std::f64::consts::TAU;
                nearer(
                    &mut best,
                    LocalHit {
                        t,
                        normal,
                        uv: DVec2::new(u, p.z / h),
                    },
                    t_min,
                );
                break;
            }
        }
    }
    if capped {
        for (z, r, sign) in [(0.0, r0, -1.0), (h, r1, 1.0)] {
            if let Some(hit) = cap(o, d, z, r, sign) {
                nearer(&mut best, hit, t_min);
            }
        }
    }
    best
}

/// The smallest cone slope the course's cone accepts (see [`intersect_cone`]).
pub const MIN_CONE_SLOPE: f64 = 0.001;

/// A ray prepared for the watertight ray-triangle test of Woop, Benthin and Wald (JCGT 2013):
/// translated to the origin, with its direction's largest axis as `z` and a shear that maps the
/// direction onto `(0, 0, 1)`. One per ray and mesh, reused for every triangle the BVH offers.
///
/// Why this test and not Möller-Trumbore: Möller-Trumbore computes each triangle's barycentrics
/// from its own edge vectors, so two triangles sharing an edge round it differently and a ray
/// exactly through the edge (or a vertex) can miss both. Here every edge function is a 2x2
/// determinant of two sheared *vertices*, computed identically (up to sign) by both triangles
/// that share the edge, so the two always agree on which side of the edge the ray passes: a ray
/// never slips through a closed mesh.
#[derive(Debug, Clone, Copy)]
pub struct TriangleRay {
    origin: DVec3,
    /// Axes `(x, y, z)` of the permuted frame; `z` is the direction's dominant axis.
    k: [usize; 3],
    /// `(d_x / d_z, d_y / d_z, 1 / d_z)` in the permuted frame.
    shear: DVec3,
}

impl TriangleRay {
    /// A ray prepared for many triangle tests (its shear and permutation computed once).
    #[inline]
    pub fn new(origin: DVec3, dir: DVec3) -> TriangleRay {
        let kz = dir.abs().max_position();
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        // Keep the permuted frame right-handed, so the edge functions keep the winding's sign.
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let dz = dir[kz];
        TriangleRay {
            origin,
            k: [kx, ky, kz],
            shear: DVec3::new(dir[kx] / dz, dir[ky] / dz, 1.0 / dz),
        }
    }

    /// The hit on triangle `abc` with `t_min < t < t_max`: `(t, beta, gamma)` with the hit point
    /// `a + beta (b - a) + gamma (c - a)`. Edges and vertices count as inside.
    #[inline(always)]
    pub fn intersect(
        &self,
        a: DVec3,
        b: DVec3,
        c: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        self.intersect_refs(a.as_ref(), b.as_ref(), c.as_ref(), t_min, t_max)
    }

    /// [`TriangleRay::intersect`] on vertices read in place (a mesh's positions).
    ///
    /// Each permuted coordinate is one indexed load, `v[k]`: with the vertices in registers the
    /// compiler picked each `v[k]` by a chain of branches on `k` (about 60 of the test's 210
    /// instructions, and mispredicted where consecutive rays differ in their dominant axis, as
    /// shadow rays toward two lights do). The arithmetic is the same, operation for operation,
    /// as translating the vertices first: `(v - o)[k]` is `v[k] - o[k]`.
    ///
    /// Always inlined: called out of line from the BVH leaves, its three vertices went through
    /// the stack (measured: the copies' store-forwarding stalls were the hottest instructions of
    /// the shadow traversal).
    #[inline(always)]
    pub fn intersect_refs(
        &self,
        a: &[f64; 3],
        b: &[f64; 3],
        c: &[f64; 3],
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        let [kx, ky, kz] = self.k;
        let s = self.shear;
        let o = self.origin.as_ref();
        let (ax, ay, az) = (a[kx] - o[kx], a[ky] - o[ky], a[kz] - o[kz]);
        let (bx, by, bz) = (b[kx] - o[kx], b[ky] - o[ky], b[kz] - o[kz]);
        let (cx, cy, cz) = (c[kx] - o[kx], c[ky] - o[ky], c[kz] - o[kz]);
        let (ax, ay) = (ax - s.x * az, ay - s.y * az);
        let (bx, by) = (bx - s.x * bz, by - s.y * bz);
        let (cx, cy) = (cx - s.x * cz, cy - s.y * cz);
        // Edge functions: twice the signed areas of the projected ray point with each edge.
        let u = edge_function(cx, by, cy, bx);
        let v = edge_function(ax, cy, ay, cx);
        let w = edge_function(bx, ay, by, ax);
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let t = (u * az + v * bz + w * cz) * s.z / det;
        (t > t_min && t < t_max).then(|| (t, v / det, w / det))
    }
}

/// `p q - r s`, the edge function of two sheared vertices. The plain difference is exactly
/// antisymmetric (the neighbouring triangle computes `r s - p q` from the same rounded products),
/// which is what watertightness needs; only when it rounds to zero is the sign recomputed exactly
/// (Kahan's fused difference of products is exact in sign), so that a ray grazing an edge is
/// decided by where it really passes.
#[inline(always)]
fn edge_function(p: f64, q: f64, r: f64, s: f64) -> f64 {
    let e = p * q - r * s;
    if e != 0.0 {
        return e;
    }
    let rs = r * s;
    let err = (-r).mul_add(s, rs);
    p.mul_add(q, -rs) + err
}

/// The watertight ray-triangle test ([`TriangleRay`]) for one ray and one triangle `abc`.
#[inline]
pub fn intersect_triangle(
    o: DVec3,
    d: DVec3,
    a: DVec3,
    b: DVec3,
    c: DVec3,
    t_min: f64,
    t_max: f64,
) -> Option<(f64, f64, f64)> {
    TriangleRay::new(o, d).intersect(a, b, c, t_min, t_max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epsilon::COURSE_EPSILON;

    const E: f64 = 1e-12;

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).abs().max_element() < 1e-9
    }

    #[test]
    fn quadratic_roots_are_ordered_and_exact() {
        // (t - 1)(t - 3) = t^2 - 4t + 3
        assert_eq!(solve_quadratic(1.0, -4.0, 3.0), Some((1.0, 3.0)));
        // No real roots.
        assert_eq!(solve_quadratic(1.0, 0.0, 1.0), None);
        // Cancellation case: roots 1e-9 and 1e9 are both recovered to full relative precision.
        let (t0, t1) = solve_quadratic(1.0, -(1e9 + 1e-9), 1.0).unwrap();
        assert!((t0 - 1e-9).abs() < 1e-24, "{t0}");
        assert!((t1 - 1e9).abs() < 1e-6);
    }

    #[test]
    fn sphere_front_hit_from_outside() {
        let h = intersect_sphere(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z, COURSE_EPSILON).unwrap();
        assert!((h.t - 4.0).abs() < E);
        assert!(close(h.normal, DVec3::Z));
    }

    #[test]
    fn sphere_from_inside_hits_far_side() {
        let h = intersect_sphere(DVec3::ZERO, DVec3::X, COURSE_EPSILON).unwrap();
        assert!((h.t - 1.0).abs() < E);
        assert!(close(h.normal, DVec3::X)); // outward; the tracer flips it
    }

    #[test]
    fn sphere_miss_and_behind() {
        assert!(intersect_sphere(DVec3::new(0.0, 2.0, 5.0), DVec3::NEG_Z, 0.0).is_none());
        assert!(intersect_sphere(DVec3::new(0.0, 0.0, 5.0), DVec3::Z, 0.0).is_none());
    }

    #[test]
    fn sphere_offset_ray_hits_at_analytic_t() {
        // Ray at height y = 0.6 along -z from z = 3: hits z = sqrt(1 - 0.36) = 0.8, t = 2.2.
        let h = intersect_sphere(DVec3::new(0.0, 0.6, 3.0), DVec3::NEG_Z, 0.0).unwrap();
        assert!((h.t - 2.2).abs() < E);
        assert!(close(h.normal, DVec3::new(0.0, 0.6, 0.8)));
    }

    #[test]
    fn far_origin_keeps_the_hit_on_the_surface() {
        // 3e6 radii away: b^2 - 4ac would lose about 1e-3 of t here.
        let o = DVec3::new(0.0, 3e6, 0.0);
        let h = intersect_sphere(o, DVec3::NEG_Y, 0.0).unwrap();
        assert_eq!(h.t, 3e6 - 1.0);
        let d = DVec3::new(0.3e-6, -1.0, 0.0).normalize();
        let h = intersect_sphere(o, d, 0.0).unwrap();
        let p = o + h.t * d;
        assert!((p.length() - 1.0).abs() < 1e-9, "{}", p.length());
    }

    #[test]
    fn ray_leaving_sphere_surface_ignores_its_origin() {
        // Start on the surface going inwards: the next hit is the far side at t = 2.
        let h = intersect_sphere(DVec3::Z, DVec3::NEG_Z, COURSE_EPSILON).unwrap();
        assert!((h.t - 2.0).abs() < E);
    }

    #[test]
    fn box_faces_and_inside() {
        let h = intersect_box(DVec3::new(3.0, 0.1, 0.2), DVec3::NEG_X, COURSE_EPSILON).unwrap();
        assert!((h.t - 2.5).abs() < E);
        assert_eq!(h.normal, DVec3::X);
        let h = intersect_box(DVec3::ZERO, DVec3::NEG_Y, COURSE_EPSILON).unwrap();
        assert!((h.t - 0.5).abs() < E);
        assert_eq!(h.normal, DVec3::NEG_Y);
        assert!(intersect_box(DVec3::new(3.0, 0.6, 0.0), DVec3::NEG_X, 0.0).is_none());
        // Parallel to a slab but outside it.
        assert!(intersect_box(DVec3::new(0.0, 0.7, 3.0), DVec3::NEG_Z, 0.0).is_none());
    }

    #[test]
    fn box_diagonal_hit_point() {
        let d = DVec3::new(-1.0, -1.0, 0.0).normalize();
        let h = intersect_box(DVec3::new(2.0, 1.5, 0.0), d, 0.0).unwrap();
        // Enters x = 0.5 at y = 0.0 (after travelling 1.5 in x and 1.5 in y): t = 1.5 * sqrt 2.
        assert!((h.t - 1.5 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(h.normal, DVec3::X);
    }

    #[test]
    fn square_two_sided() {
        let h = intersect_square(DVec3::new(0.1, 0.2, 2.0), DVec3::NEG_Z, 0.0).unwrap();
        assert!((h.t - 2.0).abs() < E);
        assert_eq!(h.normal, DVec3::Z);
        assert!(close(h.uv.extend(0.0), DVec3::new(0.6, 0.7, 0.0)));
        let h = intersect_square(DVec3::new(0.1, 0.2, -2.0), DVec3::Z, 0.0).unwrap();
        assert_eq!(h.normal, DVec3::NEG_Z);
        assert!(intersect_square(DVec3::new(0.6, 0.0, 1.0), DVec3::NEG_Z, 0.0).is_none());
        assert!(intersect_square(DVec3::new(0.0, 0.0, 1.0), DVec3::X, 0.0).is_none());
    }

    #[test]
    fn cylinder_body_and_caps() {
        let h = intersect_cylinder(DVec3::new(3.0, 0.0, 0.5), DVec3::NEG_X, 0.0, true).unwrap();
        assert!((h.t - 2.0).abs() < E);
        assert!(close(h.normal, DVec3::X));
        let h = intersect_cylinder(DVec3::new(0.2, 0.0, 3.0), DVec3::NEG_Z, 0.0, true).unwrap();
        assert!((h.t - 2.0).abs() < E);
        assert_eq!(h.normal, DVec3::Z);
        // Uncapped: the same ray passes the top and hits nothing (the body is vertical).
        assert!(intersect_cylinder(DVec3::new(0.2, 0.0, 3.0), DVec3::NEG_Z, 0.0, false).is_none());
        // Above the top, going sideways: miss.
        assert!(intersect_cylinder(DVec3::new(3.0, 0.0, 1.5), DVec3::NEG_X, 0.0, true).is_none());
    }

    #[test]
    fn uncapped_cylinder_inner_wall_faces_the_ray() {
        let d = DVec3::new(-1.0, 0.0, -1.0).normalize();
        // From above the open top into the tube: the first hit is the inner wall at x = -1.
        let h = intersect_cylinder(DVec3::new(0.5, 0.0, 2.0), d, 0.0, false).unwrap();
        let p = DVec3::new(0.5, 0.0, 2.0) + h.t * d;
        assert!((p.x + 1.0).abs() < 1e-12);
        assert!(h.normal.dot(d) < 0.0);
    }

    #[test]
    fn cone_side_and_caps() {
        // Default cone: r0 = 1 at z = 0, r1 = 0 at z = 1. At z = 0.5 the radius is 0.5.
        let h = intersect_cone(
            DVec3::new(3.0, 0.0, 0.5),
            DVec3::NEG_X,
            0.0,
            1.0,
            1.0,
            0.0,
            true,
        )
        .unwrap();
        assert!((h.t - 2.5).abs() < E);
        // Normal of x^2 + y^2 = (1 - z)^2 at (0.5, 0, 0.5): (x, y, (1 - z)) ~ (1, 0, 1).
        assert!(close(
            h.normal.normalize(),
            DVec3::new(1.0, 0.0, 1.0).normalize()
        ));
        let h = intersect_cone(
            DVec3::new(0.2, 0.0, -3.0),
            DVec3::Z,
            0.0,
            1.0,
            1.0,
            0.0,
            true,
        )
        .unwrap();
        assert!((h.t - 3.0).abs() < E);
        assert_eq!(h.normal, DVec3::NEG_Z);
        // A cylinder-shaped cone (r0 == r1) gets the course's minimum slope: radius 1.0005 at
        // z = 0.5, so the hit is 0.0005 earlier than the cylinder's.
        let h = intersect_cone(
            DVec3::new(3.0, 0.0, 0.5),
            DVec3::NEG_X,
            0.0,
            1.0,
            1.0,
            1.0,
            true,
        )
        .unwrap();
        assert!((h.t - (2.0 - 0.0005)).abs() < E, "{}", h.t);
    }

    #[test]
    fn triangle_barycentrics() {
        let a = DVec3::ZERO;
        let b = DVec3::X;
        let c = DVec3::Y;
        let (t, beta, gamma) =
            intersect_triangle(DVec3::new(0.25, 0.5, 1.0), DVec3::NEG_Z, a, b, c, 0.0, 10.0)
                .unwrap();
        assert!((t - 1.0).abs() < E);
        assert!((beta - 0.25).abs() < E && (gamma - 0.5).abs() < E);
        assert!(
            intersect_triangle(DVec3::new(0.6, 0.6, 1.0), DVec3::NEG_Z, a, b, c, 0.0, 10.0)
                .is_none()
        );
        // Parallel ray.
        assert!(
            intersect_triangle(DVec3::new(0.1, 0.1, 1.0), DVec3::X, a, b, c, 0.0, 10.0).is_none()
        );
        // t_max bounds.
        assert!(
            intersect_triangle(DVec3::new(0.25, 0.5, 1.0), DVec3::NEG_Z, a, b, c, 0.0, 0.5)
                .is_none()
        );
    }

    #[test]
    fn edge_function_sign_is_exact_when_the_products_round_equal() {
        // p q = 1 + 2^-29 + 2^-60 rounds to r s = 1 + 2^-29: the plain difference is 0.
        let p = 1.0 + 2f64.powi(-30);
        let (r, s) = (1.0 + 2f64.powi(-29), 1.0);
        assert_eq!(p * p - r * s, 0.0);
        assert_eq!(edge_function(p, p, r, s), 2f64.powi(-60));
        assert_eq!(edge_function(r, s, p, p), -(2f64.powi(-60)));
        // An exact zero stays zero.
        assert_eq!(edge_function(3.0, 2.0, 6.0, 1.0), 0.0);
    }

    #[test]
    fn triangles_sharing_an_edge_agree_on_rays_through_it() {
        // Two triangles of a skewed quad; rays through points of the shared diagonal (not its
        // ends, which are boundary vertices of the open quad), from directions that make the
        // projected coordinates round, hit at least one of them.
        let (a, b, c, d) = (
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(1.3, 0.1, -0.2),
            DVec3::new(0.2, 1.7, 0.1),
            DVec3::new(1.1, 1.3, -0.4),
        );
        let mut misses = 0;
        for i in 1..200 {
            let s = i as f64 / 200.0;
            let p = b.lerp(c, s);
            for j in 0..10 {
                let o = DVec3::new(0.3 + 0.11 * j as f64, -0.7 + 0.05 * j as f64, 3.0);
                let dir = (p - o).normalize();
                let hit = intersect_triangle(o, dir, a, b, c, 0.0, f64::INFINITY).is_some()
                    || intersect_triangle(o, dir, c, b, d, 0.0, f64::INFINITY).is_some();
                misses += usize::from(!hit);
            }
        }
        assert_eq!(misses, 0);
    }

    /// The slab test by its definition, independently of [`slab_interval`]: the closed box is hit
    /// iff some `t in [0, t_max]` has `min <= o + t d <= max` on every axis; an axis along which
    /// the ray does not move holds for all `t` or for none.
    fn slab_by_definition(b: &Aabb, o: DVec3, d: DVec3, t_max: f64) -> bool {
        let (mut lo, mut hi) = (0.0f64, t_max);
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < b.min[a] || o[a] > b.max[a] {
                    return false;
                }
            } else {
                let (t0, t1) = ((b.min[a] - o[a]) / d[a], (b.max[a] - o[a]) / d[a]);
                lo = lo.max(t0.min(t1));
                hi = hi.min(t0.max(t1));
            }
        }
        lo <= hi
    }

    #[test]
    fn slab_test_keeps_rays_running_in_a_face_edge_or_corner() {
        // Two unit boxes sharing the face x = 0. Rays along -z from origins on that face, its
        // edges and corners (a zero direction component from an origin on the face's plane gives
        // 0 * inf = NaN): every such ray runs on the closed boxes' boundary and hits both, at 4.
        let left = Aabb::new(DVec3::new(-1.0, -1.0, -1.0), DVec3::new(0.0, 1.0, 1.0));
        let right = Aabb::new(DVec3::new(0.0, -1.0, -1.0), DVec3::new(1.0, 1.0, 1.0));
        for d in [
            DVec3::NEG_Z,
            DVec3::new(-0.0, 0.0, -1.0),
            DVec3::new(0.0, -0.0, -1.0),
        ] {
            for (x, y) in [
                (0.0, 0.3),
                (0.0, 1.0),
                (0.0, -1.0),
                (-1.0, 0.5),
                (1.0, -1.0),
            ] {
                let o = DVec3::new(x, y, 5.0);
                for b in [left, right] {
                    let inside = b.min.x <= x && x <= b.max.x;
                    let want = inside.then_some(4.0);
                    assert_eq!(b.hit(o, d.recip(), 100.0), want, "{b:?} from {o} along {d}");
                    assert_eq!(b.hit(o, d.recip(), 3.0), None, "{b:?} from {o}: t_max");
                }
            }
        }
        // One zero component: a ray in the plane x = 0, climbing in y, enters through z = 1.
        let d = DVec3::new(0.0, 0.6, -0.8);
        let t = left.hit(DVec3::new(0.0, -2.0, 3.0), d.recip(), 100.0);
        assert!((t.unwrap() - 2.5).abs() < 1e-12, "{t:?}");
        // A flat box (a planar mesh's) and a ray in its plane.
        let flat = Aabb::new(DVec3::new(0.0, -1.0, -1.0), DVec3::new(0.0, 1.0, 1.0));
        assert_eq!(
            flat.hit(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z.recip(), 9.0),
            Some(4.0)
        );
        // A hair off the face, the same ray misses.
        let off = DVec3::new(f64::EPSILON, 0.0, 5.0);
        assert_eq!(left.hit(off, DVec3::NEG_Z.recip(), 100.0), None);
    }

    #[test]
    fn slab_test_matches_its_definition_on_boundary_rays() {
        // Boxes with faces through the ray's origin or a unit away on every axis, and directions
        // with zero components of either sign: hit iff the definition says so.
        let mut r = crate::test_rng::rng(11);
        let steps = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let mut hits = 0;
        for k in 0..20000 {
            let o = DVec3::new(r() * 4.0 - 2.0, r() * 4.0 - 2.0, r() * 4.0 - 2.0).floor();
            let pick = |r: &mut dyn FnMut() -> f64| steps[(r() * 5.0) as usize];
            let (a, b) = (
                DVec3::new(pick(&mut r), pick(&mut r), pick(&mut r)),
                DVec3::new(pick(&mut r), pick(&mut r), pick(&mut r)),
            );
            let bx = Aabb::new(o + a.min(b), o + a.max(b));
            let mut d = DVec3::new(pick(&mut r), pick(&mut r), pick(&mut r));
            if d == DVec3::ZERO {
                continue;
            }
            if k % 2 == 0 {
                // Negative zeros.
                d = DVec3::from_array(d.to_array().map(|c| if c == 0.0 { -0.0 } else { c }));
            }
            let t_max = [f64::INFINITY, 0.25, 1.0][k % 3];
            let want = slab_by_definition(&bx, o, d, t_max);
            assert_eq!(
                bx.hit(o, d.recip(), t_max).is_some(),
                want,
                "{bx:?} {o} {d} {t_max}"
            );
            hits += want as usize;
        }
        assert!(hits > 2000, "{hits}");
    }

    #[test]
    fn triangles_sharing_an_edge_or_vertex_agree_on_axis_parallel_rays() {
        // A fan of four triangles around the vertex (0, 0, 1), with edges along x = 0 and y = 0:
        // rays along -z (two zero components) or in the plane x = 0 or y = 0 (one) through points
        // of those edges and through the common vertex hit at least one triangle, at the
        // plane's distance; edges and vertices count as inside.
        let v = |x: f64, y: f64| DVec3::new(x, y, 1.0);
        let c = v(0.0, 0.0);
        let ring = [v(1.0, 0.0), v(0.0, 1.0), v(-1.0, 0.0), v(0.0, -1.0)];
        let fan: Vec<[DVec3; 3]> = (0..4).map(|i| [c, ring[i], ring[(i + 1) % 4]]).collect();
        for s in [0.0, 0.125, 0.3, 0.5, 1.0 / 3.0, 0.9] {
            for p in [v(s, 0.0), v(-s, 0.0), v(0.0, s), v(0.0, -s)] {
                for d in [
                    DVec3::NEG_Z,
                    DVec3::new(0.0, 0.6, -0.8),
                    DVec3::new(0.6, 0.0, -0.8),
                    DVec3::new(-0.0, -0.6, -0.8),
                ] {
                    let o = p - 4.0 * d;
                    let hits: Vec<f64> = fan
                        .iter()
                        .filter_map(|[a, b, c]| intersect_triangle(o, d, *a, *b, *c, 0.0, 9.0))
                        .map(|h| h.0)
                        .collect();
                    assert!(!hits.is_empty(), "{p} along {d}");
                    assert!(hits.iter().all(|t| (t - 4.0).abs() < 1e-12), "{hits:?}");
                }
            }
        }
    }

    #[test]
    fn aabb_slab() {
        let b = Aabb::new(DVec3::splat(-1.0), DVec3::splat(1.0));
        let d = DVec3::NEG_Z;
        assert_eq!(
            b.hit(DVec3::new(0.0, 0.0, 5.0), d.recip(), 100.0),
            Some(4.0)
        );
        assert_eq!(b.hit(DVec3::new(0.0, 0.0, 5.0), d.recip(), 3.0), None);
        assert_eq!(b.hit(DVec3::new(2.0, 0.0, 5.0), d.recip(), 100.0), None);
        // Inside: entry clamps to 0.
        assert_eq!(b.hit(DVec3::ZERO, d.recip(), 100.0), Some(0.0));
        // A flat box is still hit.
        let flat = Aabb::new(DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 0.0));
        assert!(
            flat.hit(DVec3::new(0.0, 0.0, 5.0), d.recip(), 100.0)
                .is_some()
        );
    }
}
