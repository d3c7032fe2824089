//! A bounding volume hierarchy: binned-SAH build, flattened 32-byte nodes, explicit-stack traversal.
//!
//! One type serves both levels: a BVH over a mesh's triangles (bottom level, object space) and a BVH
//! over the scene's objects by their world bounds (top level; rays enter each object by its inverse
//! matrix). The BVH knows only boxes: the caller's closure intersects the primitives of a leaf, so
//! closest-hit (`closest`) and any-hit (`any`) traversals share the tree but not their logic.
//!
//! Why it stays exact: node bounds are `f32` rounded *outward* from the `f64` input and the slab
//! test runs in `f64` on that widened box ([`Aabb::hit`]'s arithmetic), so a box admits only more
//! rays than the exact one, never fewer, and culling never changes which primitive is hit. How the
//! build runs (binning, the sampled build of large inputs, the centroid modes) is in docs/bvh.md.

use glam::{DVec3, Vec3A};

use crate::geometry::{Aabb, SLAB_SLACK, slab_interval};

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
/// Cost of one box test relative to one primitive test, for the SAH.
const TRAVERSAL_COST: f32 = 1.0;
/// Below this depth the build stops using the SAH and splits at the median, which halves the count:
/// the tree's depth is then at most `SAH_DEPTH + 32`, and traversal stacks of `STACK` entries suffice.
const SAH_DEPTH: usize = 48;
/// The deepest a built tree can be (the wide BVH's traversal stack is sized from it).
pub(crate) const MAX_BVH_DEPTH: usize = SAH_DEPTH + 32;
const STACK: usize = SAH_DEPTH + 40;

/// A flattened node (32 bytes). For an interior node the left child is the next node in the array
/// and `offset` is the right child; for a leaf `offset` is the first slot and `count > 0`.
#[derive(Debug, Clone, Copy)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    offset: u32,
    count: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

impl Node {
    /// The slab test of [`Aabb::hit`], in `f64`, on the (widened) box of this node.
    ///
    /// `FINITE` promises that every component of `inv_dir` is finite: then no `0 * inf` NaN can
    /// arise, and the `min`/`max` of the two distances per axis by plain comparisons give exactly
    /// what [`slab_interval`] gives, at a fraction of the cost. Rays with a zero direction
    /// component take [`slab_interval`] itself.
    #[inline(always)]
    fn hit<const FINITE: bool>(&self, origin: DVec3, inv_dir: DVec3, t_max: f64) -> Option<f64> {
        let min = DVec3::new(self.min[0] as f64, self.min[1] as f64, self.min[2] as f64);
        let max = DVec3::new(self.max[0] as f64, self.max[1] as f64, self.max[2] as f64);
        let (enter, exit) = if FINITE {
            let t0 = (min - origin) * inv_dir;
            let t1 = (max - origin) * inv_dir;
            let lo = |a: f64, b: f64| if a < b { a } else { b };
            let hi = |a: f64, b: f64| if a > b { a } else { b };
            let enter = hi(hi(hi(lo(t0.x, t1.x), lo(t0.y, t1.y)), lo(t0.z, t1.z)), 0.0);
            let exit = lo(
                lo(lo(hi(t0.x, t1.x), hi(t0.y, t1.y)), hi(t0.z, t1.z)),
                t_max,
            );
            (enter, exit)
        } else {
            slab_interval(min, max, origin, inv_dir, t_max)
        };
        (enter <= exit * SLAB_SLACK).then_some(enter)
    }
}

/// A bounding volume hierarchy over boxes (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Primitive indices in leaf (slot) order.
    indices: Vec<u32>,
}

/// A build-time box in `f32` (already rounded outward).
#[derive(Clone, Copy)]
struct Bounds {
    min: Vec3A,
    max: Vec3A,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn union(self, o: Bounds) -> Bounds {
        Bounds {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline(always)]
    fn grow(self, p: Vec3A) -> Bounds {
        Bounds {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    #[inline(always)]
    fn half_area(&self) -> f32 {
        let e = (self.max - self.min).max(Vec3A::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// The centroid, with infinite bounds (objects too large for `f32`) clamped so that it stays
    /// finite.
    #[inline(always)]
    fn centroid2(&self) -> Vec3A {
        self.centroid::<CLAMPED>()
    }

    /// [`Bounds::centroid2`], computed as `C` says ([`CLAMPED`], [`HALVES`] or [`SUM`]); the three
    /// give the same values where the caller may use them.
    #[inline(always)]
    fn centroid<const C: u8>(&self) -> Vec3A {
        match C {
            CLAMPED => {
                let big = Vec3A::splat(f32::MAX);
                self.min.max(-big) * 0.5 + self.max.min(big) * 0.5
            }
            HALVES => self.min * 0.5 + self.max * 0.5,
            _ => (self.min + self.max) * 0.5,
        }
    }
}

/// How [`Bounds::centroid`] computes, for any box: with infinite bounds (objects too large for
/// `f32`) clamped.
const CLAMPED: u8 = 0;
/// `min * 0.5 + max * 0.5`: for finite boxes (a rounded box's `min` is never `+inf` nor its `max`
/// `-inf`), where the clamps change nothing.
const HALVES: u8 = 1;
/// `(min + max) * 0.5`, two instructions fewer than [`HALVES`], whose bits it gives when every
/// coordinate is zero or between 2^-100 and 2^100 in magnitude ([`sum_centroids`]): then `a * 0.5`
/// and `b * 0.5` are exact, so `HALVES` is `(a + b) / 2` rounded once; `a + b` is a multiple of
/// 2^-123 (as `a` and `b` are) below 2^101, so it rounds to zero or to a normal number of at least
/// 2^-123, which halves exactly and rounds alike: `round(a + b) / 2 = round((a + b) / 2)`. A zero
/// sum is `-0` exactly when both are `-0` either way.
const SUM: u8 = 2;

/// Whether `x` allows [`SUM`] centroids: zero, or between 2^-100 and 2^100 in magnitude (the
/// `f32` roundings of such an `f64` stay in that range, as both ends are `f32`s).
#[inline(always)]
fn sum_centroids(x: f64) -> bool {
    let a = x.abs();
    (x == 0.0) | ((a >= 2f64.powi(-100)) & (a <= 2f64.powi(100)))
}

/// The largest `f32` not above `x` (`x` finite or infinite, not NaN): the reference for
/// [`round_down_fast`].
#[cfg(test)]
fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x {
        next_toward_neg_inf(f)
    } else {
        f
    }
}

/// The smallest `f32` not below `x`.
#[cfg(test)]
fn round_up(x: f64) -> f32 {
    -round_down(-x)
}

#[cfg(test)]
fn next_toward_neg_inf(f: f32) -> f32 {
    if f.is_nan() || f == f32::NEG_INFINITY {
        f
    } else if f == 0.0 {
        -f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}

/// [`round_down`] without branches (the build rounds six numbers per primitive, about half of them
/// down by one step). The step is taken on the `f32`s as integers in their order (`flip`: -0 just
/// below +0, so one step below -0 is the negative number nearest to zero); `+0` never steps, as
/// an `x < 0` converts to `-0` or below.
#[inline(always)]
fn round_down_fast(x: f64) -> f32 {
    let f = x as f32;
    let step = ((f as f64) > x) as u32;
    let flip = |b: u32| b ^ (((b as i32) >> 31) as u32 >> 1);
    f32::from_bits(flip(flip(f.to_bits()).wrapping_sub(step)))
}

/// The smallest `f32` not below `x` (not NaN), by [`round_down_fast`]: also the wide BVH's
/// rounding of a ray's `t_max`.
#[inline(always)]
pub(crate) fn round_up_fast(x: f64) -> f32 {
    -round_down_fast(-x)
}

/// Whether a primitive with these bounds can be hit (empty or non-finite ones are left out):
/// `!b.is_empty() && b.min.is_finite() && b.max.is_finite()`, in fewer instructions: for bounds
/// that are not NaN, not empty is `min <= max`, and `x * 0 + y * 0` is (plus or minus) zero
/// exactly when `x` and `y` are finite (`inf * 0` and NaN give NaN).
#[inline(always)]
fn valid(b: &Aabb) -> bool {
    b.min.cmple(b.max).all() & (b.min * 0.0 + b.max * 0.0).cmpeq(DVec3::ZERO).all()
}

/// A triangle's bounds: the box of its three vertices, in `f64`.
#[inline(always)]
pub fn triangle_box(positions: &[DVec3], t: [u32; 3]) -> Aabb {
    t.iter()
        .fold(Aabb::EMPTY, |b, &i| b.grow(positions[i as usize]))
}

/// A primitive's box in `f32`, rounded outward (`max` as `-round_down(-max)`; the six roundings
/// as one array, which the compiler can vectorize).
#[inline(always)]
fn round_box(b: &Aabb) -> Bounds {
    let r = [b.min.x, b.min.y, b.min.z, -b.max.x, -b.max.y, -b.max.z].map(round_down_fast);
    Bounds {
        min: Vec3A::new(r[0], r[1], r[2]),
        max: Vec3A::new(-r[3], -r[4], -r[5]),
    }
}

/// Whether every rounded box in the union `all` of rounded valid boxes is finite (`f64` bounds
/// beyond the range of `f32` round to infinity). Such a box's `min` is never `+inf` (nor NaN) and
/// its `max` never `-inf`, so it is infinite exactly when its `min` is `-inf` or its `max` `+inf`,
/// which the union keeps; two comparisons per build instead of per box.
#[inline(always)]
fn all_finite(all: &Bounds) -> bool {
    all.min.cmpgt(Vec3A::NEG_INFINITY).all() & all.max.cmplt(Vec3A::INFINITY).all()
}

/// A primitive's rounded box, or `None` if it can never be hit ([`valid`]).
#[inline(always)]
fn rounded(b: &Aabb) -> Option<Bounds> {
    valid(b).then(|| round_box(b))
}

/// Each vertex rounded outward (a box around the point), for [`Bvh::build_triangles`]; `None`
/// unless every coordinate is finite and none is a nonzero that rounds to a zero (below 2^-149
/// in magnitude), which is what makes the union of a triangle's three rounded vertices the
/// rounding of its box, bit for bit:
///
/// - Rounding down (`g`) is monotone, and `f64` and `f32` minima pick alike: [`DVec3::min`] and
///   [`Vec3A::min`] are both `if a < b { a } else { b }` per lane, and [`triangle_box`] and the
///   union fold in the same order. So `g(min(a, b))` is `min(g(a), g(b))`, except where
///   `a < b` but `g(a) == g(b)`: the same value, and the same bits unless they are zeros of
///   opposite signs. `g(x)` is `-0` only for `x = -0` and `+0` only for `+0` or `0 < x < 2^-149`:
///   with `a = -0 < b` that needs such a tiny `b`. Rounding up and maxima mirror this.
/// - Finite vertices make every triangle's box valid (not empty, finite), as [`rounded`] requires.
///
/// With them, whether every coordinate allows [`SUM`] centroids (then so do the triangles' boxes,
/// whose coordinates are the vertices').
fn rounded_vertices(positions: &[DVec3]) -> Option<(Vec<Bounds>, bool)> {
    // Not NaN, not infinite, and zero or at least 2^-149 in magnitude (`&`, not `&&`: no branches).
    let plain =
        |x: f64| (x == 0.0) | ((x.abs() >= f32::from_bits(1) as f64) & (x.abs() <= f64::MAX));
    let (ok, sum) = positions.iter().fold((true, true), |(ok, sum), p| {
        (
            ok & plain(p.x) & plain(p.y) & plain(p.z),
            sum & sum_centroids(p.x) & sum_centroids(p.y) & sum_centroids(p.z),
        )
    });
    ok.then(|| (positions.iter().map(|&p| round_point(p)).collect(), sum))
}

/// `round_box` of the box `p..p`, rounding each coordinate to nearest once: with `f` the nearest
/// `f32` to `x`, [`round_down_fast`] steps `f` down when `f > x`, and [`round_up_fast`] (the
/// mirror image: `-x` rounds to `-f`, and negation reverses the order of the `f32`s) steps it up
/// when `f < x`, one step in the order of the `f32`s either way.
#[inline(always)]
fn round_point(p: DVec3) -> Bounds {
    let flip = |b: u32| b ^ (((b as i32) >> 31) as u32 >> 1);
    let r = p.to_array().map(|x| {
        let f = x as f32;
        let key = flip(f.to_bits());
        let (down, up) = (((f as f64) > x) as u32, ((f as f64) < x) as u32);
        (
            f32::from_bits(flip(key.wrapping_sub(down))),
            f32::from_bits(flip(key.wrapping_add(up))),
        )
    });
    Bounds {
        min: Vec3A::new(r[0].0, r[1].0, r[2].0),
        max: Vec3A::new(r[0].1, r[1].1, r[2].1),
    }
}

impl Bvh {
    /// Builds over primitives with the given bounds. Primitives with empty or non-finite bounds are
    /// left out (they can never be hit).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        Self::build_with::<HALVES>(
            bounds.len(),
            // Called in two places (the pass over the input and the median split), the closure was
            // otherwise left out of line in the pass (+18 M instructions on the terrain).
            #[inline(always)]
            |i| rounded(&bounds[i]),
        )
    }

    /// [`Bvh::build`] over the triangles of a mesh, bounded by the `f64` boxes of their vertices
    /// ([`triangle_box`]), without the caller's array of boxes (48 bytes per triangle).
    ///
    /// When `rounded_vertices` can round the vertices instead (almost always), a triangle's
    /// rounded box is the union of its vertices' rounded points: the same bits as rounding its
    /// `f64` box, for a fraction of the work (each vertex is rounded once, not once per
    /// triangle, and no triangle's box is validated).
    pub fn build_triangles(positions: &[DVec3], triangles: &[[u32; 3]]) -> Bvh {
        if let Some((v, sum)) = rounded_vertices(positions) {
            let round = |i: usize| {
                let [a, b, c] = triangles[i].map(|k| v[k as usize]);
                Some(a.union(b).union(c))
            };
            if sum {
                Self::build_with::<SUM>(triangles.len(), round)
            } else {
                Self::build_with::<HALVES>(triangles.len(), round)
            }
        } else {
            Self::build_with::<HALVES>(triangles.len(), |i| {
                rounded(&triangle_box(positions, triangles[i]))
            })
        }
    }

    /// The build over `n` primitives whose rounded boxes `round(i)` gives (`None` for a primitive
    /// that is left out; called once per primitive, and again by the rare median split). `FINITE`
    /// is how finite boxes compute their centroids ([`HALVES`], or [`SUM`] if the caller knows it
    /// gives the same values); boxes of which some are infinite use [`CLAMPED`].
    fn build_with<const FINITE: u8>(
        n: usize,
        round: impl Fn(usize) -> Option<Bounds> + Copy,
    ) -> Bvh {
        if n > SAMPLED_TOP_MIN {
            if let Some(bvh) = sampled_build::<FINITE>(n, round) {
                return bvh;
            }
        }
        let mut prims = Vec::with_capacity(n);
        let mut idx = Vec::with_capacity(n);
        // The centroid bounds, and the union of the rounded boxes (for [`all_finite`]).
        let mut cb = Bounds::EMPTY;
        let mut all = Bounds::EMPTY;
        for i in 0..n {
            if let Some(p) = round(i) {
                cb = cb.grow(p.centroid2());
                all = all.union(p);
                prims.push(p);
                idx.push(i as u32);
            }
        }
        let (nodes, indices) = if all_finite(&all) {
            Builder::<_, FINITE>::run(round, prims, idx, cb)
        } else {
            Builder::<_, CLAMPED>::run(round, prims, idx, cb)
        };
        Bvh { nodes, indices }
    }

    /// Whether the tree holds no primitive.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Primitive indices in slot order: leaf ranges index this array.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Node `i` as `(min, max, offset, count)`, for the wide BVH (`bvh4`), which collapses this tree:
    /// a leaf when `count > 0` (slots `offset..offset + count`), otherwise an interior node whose
    /// children are `i + 1` and `offset`.
    pub(crate) fn node_parts(&self, i: usize) -> ([f32; 3], [f32; 3], u32, u32) {
        let n = &self.nodes[i];
        (n.min, n.max, n.offset, n.count)
    }

    /// The slot-to-primitive map, dropping the nodes.
    pub(crate) fn into_indices(self) -> Vec<u32> {
        self.indices
    }

    /// Bytes used by nodes and indices.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.indices.len() * 4
    }

    /// The bounds of everything in the tree (widened to `f32`).
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, |n| {
            Aabb::new(
                DVec3::new(n.min[0] as f64, n.min[1] as f64, n.min[2] as f64),
                DVec3::new(n.max[0] as f64, n.max[1] as f64, n.max[2] as f64),
            )
        })
    }
}

mod build;
mod sah;
mod sampled;
mod traverse;

use build::*;
use sah::*;
use sampled::*;

#[cfg(test)]
pub(crate) mod tests;
