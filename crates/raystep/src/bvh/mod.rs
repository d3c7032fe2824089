//! A bounding volume hierarchy: binned-SAH build, flattened 32-byte nodes, explicit-stack traversal.
//!
//! One type serves both levels: a BVH over a mesh's triangles (bottom level, object space) and a BVH
//! over the scene's objects by their world bounds (top level; rays enter each object by its inverse
//! matrix). The BVH knows only boxes: the caller's closure intersects the primitives of a leaf, so
//! closest-hit (`closest`) and any-hit (`any`) traversals share the tree but not their logic.
//!
//! Why the choices:
//! - **32-byte nodes with `f32` bounds**, rounded *outward* from the `f64` input, so that a node's
//!   box always contains the exact box of its primitives. The slab test itself runs in `f64` on the
//!   widened box (the same arithmetic as [`Aabb::hit`]): a box can only admit more rays than the
//!   exact one, never fewer, so culling never changes which primitive is hit.
//! - **Leaves are ranges.** Primitives are kept in leaf order ([`Bvh::indices`] maps a leaf slot to
//!   the caller's primitive index). The mesh level stores its triangles in slot order, so a leaf
//!   reads consecutive memory and nothing is duplicated.
//! - **Binned SAH** (12 bins, all three axes in one pass over the primitives).
//!
//! How the build runs:
//! - The primitives' rounded boxes are moved together with their indices, so every pass over a
//!   node reads consecutive memory (no indirection into a box array).
//! - Two passes per node: the binning pass, which also folds the node's own bounds, and a Lomuto
//!   partition, which also bounds the children's centroids. Nothing is allocated per node.
//! - Nodes of two primitives, and of three or four, are evaluated without bins (`pair_sah`,
//!   `sparse_sah`); larger ones sweep only their occupied bins (`sweep`). Both give exactly the
//!   candidates, costs and choice of the full 12-bin sweep.
//! - Bins are found for three axes at once (`bins3`) without float-to-integer conversions.
//! - Centroids are `min * 0.5 + max * 0.5`, clamped only if some box is infinite (read off the
//!   union of all boxes: `all_finite`); meshes whose coordinates are all zero or between 2^-100
//!   and 2^100 in magnitude take `(min + max) * 0.5`, the same bits in fewer instructions (`SUM`).
//!
//! Up to `SAMPLED_TOP_MIN` (65,536) primitives this is the straightforward binned SAH, bit for bit
//! (the test module keeps that build as the reference and compares the trees). Larger inputs choose
//! the splits of their upper levels on a sample (`sampled_build`): every fourth primitive, 16
//! bins (a node of more than 4,096 sampled primitives bins an evenly strided 4,096 of them), down to
//! nodes of about 512 primitives, which are then built exactly. The input is read in one pass that
//! rounds and validates each box; the sample is taken from those, each box is routed to its leaf
//! (trying its predecessor's leaf first) and the boxes are gathered in leaf order. Their trees
//! differ from the exact build's in the upper levels; the SAH cost stays within a few 1e-4 of it
//! (better on some inputs, worse on others).
//!
//! Meshes build from their vertices and triangles ([`Bvh::build_triangles`]), so that no array of
//! `f64` boxes (48 bytes per triangle) is made for the build to read once. Each vertex is rounded
//! once, and a triangle's rounded box is the union of its three rounded vertices: the same bits as
//! rounding its `f64` box, unless a coordinate is infinite, NaN or a nonzero below 2^-149 in
//! magnitude, when the triangles' boxes are rounded instead (`rounded_vertices`).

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

/// Build-time state. Slot `s` holds the primitive `idx[s]` and its rounded box `prims[s]`; a node
/// owns a range of slots, and partitioning permutes both arrays together, so that every pass over a
/// node reads consecutive memory.
struct Builder<F, const C: u8> {
    /// The caller's rounded boxes, by primitive index (read again only by the rare median split).
    round: F,
    prims: Vec<Bounds>,
    idx: Vec<u32>,
    nodes: Vec<Node>,
    /// Empty bins for [`dense_sah`], which leaves them empty.
    bins: Box<BinSet>,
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

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Primitive indices in slot order: leaf ranges index this array.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Node `i` as `(min, max, offset, count)`, for [`crate::bvh4`], which collapses this tree:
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

    /// Closest-hit traversal. `hit(slot, t_max)` intersects the primitive in leaf slot `slot` (its
    /// index is `indices()[slot]`) and returns its distance if it is nearer than `t_max`; the
    /// traversal shrinks `t_max` as hits are found and visits the nearer child first.
    #[inline]
    pub fn closest_slots(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        hit: impl FnMut(usize, f64) -> Option<f64>,
    ) {
        let inv = dir.recip();
        if inv.is_finite() {
            self.closest_impl::<true>(origin, inv, t_max, hit);
        } else {
            self.closest_impl::<false>(origin, inv, t_max, hit);
        }
    }

    #[inline(always)]
    fn closest_impl<const FINITE: bool>(
        &self,
        origin: DVec3,
        inv: DVec3,
        mut t_max: f64,
        mut hit: impl FnMut(usize, f64) -> Option<f64>,
    ) {
        let Some(root) = self.nodes.first() else {
            return;
        };
        if root.hit::<FINITE>(origin, inv, t_max).is_none() {
            return;
        }
        let nodes = &self.nodes[..];
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &nodes[node];
            if n.count > 0 {
                let start = n.offset as usize;
                for slot in start..start + n.count as usize {
                    if let Some(t) = hit(slot, t_max) {
                        t_max = t_max.min(t);
                    }
                }
            } else {
                let (l, r) = (node + 1, n.offset as usize);
                let tl = nodes[l].hit::<FINITE>(origin, inv, t_max);
                let tr = nodes[r].hit::<FINITE>(origin, inv, t_max);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (l, r) } else { (r, l) };
                        // Depth is bounded at build time, so the stack cannot overflow.
                        stack[sp] = far as u32;
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop, skipping nodes that are now farther than the nearest hit.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let cand = stack[sp] as usize;
                if nodes[cand].hit::<FINITE>(origin, inv, t_max).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }

    /// [`Bvh::closest_slots`] with the primitive's index instead of its slot.
    #[inline]
    pub fn closest(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        mut hit: impl FnMut(u32, f64) -> Option<f64>,
    ) {
        let idx = &self.indices[..];
        self.closest_slots(origin, dir, t_max, |s, t| hit(idx[s], t));
    }

    /// Any-hit traversal: calls `visit(slot)` for every primitive whose leaf the ray reaches within
    /// `t_max`, until `visit` returns `true` (stop). Returns whether it stopped.
    #[inline]
    pub fn any_slots(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        visit: impl FnMut(usize) -> bool,
    ) -> bool {
        let inv = dir.recip();
        if inv.is_finite() {
            self.any_impl::<true>(origin, inv, t_max, visit)
        } else {
            self.any_impl::<false>(origin, inv, t_max, visit)
        }
    }

    #[inline(always)]
    fn any_impl<const FINITE: bool>(
        &self,
        origin: DVec3,
        inv: DVec3,
        t_max: f64,
        mut visit: impl FnMut(usize) -> bool,
    ) -> bool {
        let Some(root) = self.nodes.first() else {
            return false;
        };
        if root.hit::<FINITE>(origin, inv, t_max).is_none() {
            return false;
        }
        let nodes = &self.nodes[..];
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &nodes[node];
            if n.count > 0 {
                let start = n.offset as usize;
                for slot in start..start + n.count as usize {
                    if visit(slot) {
                        return true;
                    }
                }
            } else {
                let (l, r) = (node + 1, n.offset as usize);
                let hl = nodes[l].hit::<FINITE>(origin, inv, t_max).is_some();
                let hr = nodes[r].hit::<FINITE>(origin, inv, t_max).is_some();
                if hl {
                    if hr {
                        stack[sp] = r as u32;
                        sp += 1;
                    }
                    node = l;
                    continue;
                }
                if hr {
                    node = r;
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }

    /// [`Bvh::any_slots`] with the primitive's index instead of its slot.
    #[inline]
    pub fn any(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        mut visit: impl FnMut(u32) -> bool,
    ) -> bool {
        let idx = &self.indices[..];
        self.any_slots(origin, dir, t_max, |s| visit(idx[s]))
    }

    /// Depth of the tree (for tests and statistics).
    pub fn depth(&self) -> usize {
        fn go(b: &Bvh, i: usize) -> usize {
            let n = &b.nodes[i];
            if n.count > 0 {
                1
            } else {
                1 + go(b, i + 1).max(go(b, n.offset as usize))
            }
        }
        if self.nodes.is_empty() {
            0
        } else {
            go(self, 0)
        }
    }
}

/// The build of a large input ([`Bvh::build_with`] of more than `SAMPLED_TOP_MIN` primitives):
/// the splits of its upper levels are chosen by the binned SAH run on every `SAMPLE_STRIDE`-th
/// primitive only (a tree over the sample, [`sample_tree`], down to nodes of about `SAMPLED_LEAF`
/// primitives). The input is read once, into rounded boxes in input order, from which the sample is
/// taken; then every primitive is routed down that tree, and in a second pass written, in input
/// order, to the range of its leaf; each leaf range is then built exactly by [`Builder::node`], and
/// the upper nodes' bounds are the unions of their leaves' bounds. The sample and every primitive
/// take the same side of each plane (the same test on the same centroid), so no leaf is empty.
/// `None` when few enough primitives are valid for the exact build.
fn sampled_build<const FINITE: u8>(
    n: usize,
    round: impl Fn(usize) -> Option<Bounds> + Copy,
) -> Option<Bvh> {
    // Every box, rounded, in input order (`Bounds::EMPTY` for an invalid one: a rounded valid box
    // has `min <= max`, as rounding is monotone), read from the input once.
    let mut rounded: Vec<Bounds> = Vec::with_capacity(n);
    let mut all = Bounds::EMPTY;
    for i in 0..n {
        rounded.push(if let Some(p) = round(i) {
            all = all.union(p);
            p
        } else {
            Bounds::EMPTY
        });
    }
    let is_valid = |p: &Bounds| p.min.x <= p.max.x;
    let mut sample = Vec::with_capacity(n / SAMPLE_STRIDE + 1);
    let mut scb = Bounds::EMPTY;
    for p in rounded
        .iter()
        .step_by(SAMPLE_STRIDE)
        .filter(|p| is_valid(p))
    {
        scb = scb.grow(p.centroid2());
        sample.push(*p);
    }
    if sample.is_empty() {
        return None;
    }
    let mut top = Vec::new();
    let mut leaf_id = Vec::new();
    let mut cells = Vec::new();
    let mut leaves = 0;
    let mut scratch = Vec::new();
    // Finite boxes need no clamped centroids (the same values, in fewer instructions).
    let finite = all_finite(&all);
    let tree = if finite {
        sample_tree::<FINITE>
    } else {
        sample_tree::<CLAMPED>
    };
    tree(
        &mut sample,
        scb,
        0,
        &mut TopTree {
            nodes: &mut top,
            leaf_id: &mut leaf_id,
            leaves: &mut leaves,
            cells: &mut cells,
            scratch: &mut scratch,
        },
        Bounds {
            min: Vec3A::NEG_INFINITY,
            max: Vec3A::INFINITY,
        },
    );
    drop(sample);
    drop(scratch);
    // Route every primitive to its leaf, count the leaves' primitives and bound their centroids.
    // Neighbouring primitives mostly share a leaf, so the previous primitive's leaf cell is tried
    // first (one vector test, exactly the walk's decision: see `TopTree::cells`); the walk down
    // the tree is the fallback. Centroids are clamped (`centroid2`), which changes no finite box's.
    // (The leaf's cell is kept at hand, and `leaf_of` is collected from the pass, not pushed to.)
    let mut agg = vec![(0u32, Bounds::EMPTY); leaves];
    let (mut last, mut cell) = (0, cells[0]);
    let leaf_of: Vec<u32> = rounded
        .iter()
        .map(|p| {
            if !is_valid(p) {
                return u32::MAX;
            }
            let c = p.centroid2();
            if !(c.cmpge(cell.min) & c.cmplt(cell.max)).all() {
                let ca = c.to_array();
                let mut t = 0;
                while leaf_id[t] == u32::MAX {
                    let nd = &top[t];
                    t = nd.next[(ca[nd.axis as usize] >= nd.thr) as usize] as usize;
                }
                last = leaf_id[t] as usize;
                cell = cells[last];
            }
            let a = &mut agg[last];
            a.0 += 1;
            a.1 = a.1.grow(c);
            last as u32
        })
        .collect();
    let mut start = Vec::with_capacity(leaves + 1);
    let mut m = 0;
    for a in &agg {
        start.push(m);
        m += a.0 as usize;
    }
    start.push(m);
    if m <= SAMPLED_TOP_MIN {
        return None;
    }
    // Move the primitives to their leaves' ranges, keeping their order within a leaf (a counting
    // sort): `idx[s]` is the input index of slot `s`, and the boxes are gathered (written in order;
    // the reads come in runs, as the leaves' primitives were neighbours).
    let mut next = start.clone();
    let mut idx = vec![0u32; m];
    for (i, &leaf) in leaf_of.iter().enumerate() {
        if leaf != u32::MAX {
            let to = &mut next[leaf as usize];
            idx[*to] = i as u32;
            *to += 1;
        }
    }
    let prims = idx.iter().map(|&i| rounded[i as usize]).collect();
    drop(rounded);
    drop(leaf_of);
    let (nodes, indices) = if finite {
        Builder::<_, FINITE>::run_top(round, prims, idx, &top, &leaf_id, &start, &agg)
    } else {
        Builder::<_, CLAMPED>::run_top(round, prims, idx, &top, &leaf_id, &start, &agg)
    };
    Some(Bvh { nodes, indices })
}

/// The output of [`sample_tree`].
struct TopTree<'a> {
    nodes: &'a mut Vec<TopNode>,
    /// Each node's leaf number (depth-first, counted in `leaves`; `u32::MAX` for planes).
    leaf_id: &'a mut Vec<u32>,
    leaves: &'a mut usize,
    /// Each leaf's cell (by leaf number): a centroid `c` reaches leaf `l` exactly when
    /// `c >= cells[l].min && c < cells[l].max` on every axis. A walk sends `c` right at a plane
    /// when `c[axis] >= thr`, else left (`c < thr`, as centroids are not NaN), so the path to a leaf
    /// is the intersection of those half-lines: `min` is the largest threshold of a right turn on
    /// each axis, `max` the smallest of a left turn.
    cells: &'a mut Vec<Bounds>,
    /// Room for the strided subsample of a large node.
    scratch: &'a mut Vec<Bounds>,
}

/// The tree over the sample `s` (centroid bounds `cb`, depth `depth`), in `out`. Nodes of more than
/// `TOP_BIN_MAX` sampled primitives choose their plane on an evenly strided subsample of at most
/// that many (and partition all of them). `cell` is the node's cell ([`TopTree::cells`]). Returns
/// the root's index. `C` as in [`Bounds::centroid`].
fn sample_tree<const C: u8>(
    s: &mut [Bounds],
    cb: Bounds,
    depth: usize,
    out: &mut TopTree,
    cell: Bounds,
) -> usize {
    let at = out.nodes.len();
    let extent = cb.max - cb.min;
    let split = if s.len() <= SAMPLED_LEAF / SAMPLE_STRIDE
        || depth >= SAMPLED_DEPTH
        || extent.max_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
    {
        None
    } else {
        let lo = cb.min;
        let scale = Vec3A::select(
            extent.cmpgt(Vec3A::ZERO),
            Vec3A::splat(TOP_BINS as f32) / extent,
            Vec3A::ZERO,
        );
        let binned: &[Bounds] = if s.len() > TOP_BIN_MAX {
            let step = s.len().div_ceil(TOP_BIN_MAX);
            out.scratch.clear();
            out.scratch.extend(s.iter().step_by(step));
            out.scratch
        } else {
            s
        };
        let mut bins = BinSet::EMPTY;
        dense_sah::<C, TOP_BINS>(&mut bins, binned, lo, scale, extent)
            .1
            .map(|(_, axis, bin)| (axis, bin, lo[axis], scale[axis]))
    };
    let Some((axis, bin, lo, scale)) = split else {
        // A leaf: its plane sends everything to itself.
        out.nodes.push(TopNode {
            thr: f32::INFINITY,
            axis: 0,
            next: [at as u32; 2],
        });
        out.leaf_id.push(*out.leaves as u32);
        out.cells.push(cell);
        *out.leaves += 1;
        return at;
    };
    let thr = threshold(lo, scale, bin as f32);
    let (mut lcb, mut rcb) = (Bounds::EMPTY, Bounds::EMPTY);
    let mut left = 0;
    // `c[axis] >= thr` as a lane of a vector comparison (no store and reload of the lane).
    let (thr4, bit) = (Vec3A::splat(thr), 1 << axis);
    for k in 0..s.len() {
        let it = s[k];
        let c = it.centroid::<C>();
        if c.cmpge(thr4).bitmask() & bit == 0 {
            lcb = lcb.grow(c);
            // Until the first right slot, the swap would change nothing.
            if left < k {
                s[k] = s[left];
                s[left] = it;
            }
            left += 1;
        } else {
            rcb = rcb.grow(c);
        }
    }
    out.nodes.push(TopNode {
        thr,
        axis: axis as u32,
        next: [0; 2],
    });
    out.leaf_id.push(u32::MAX);
    let (ls, rs) = s.split_at_mut(left);
    let (mut lcell, mut rcell) = (cell, cell);
    let (lmax, rmin) = (&mut lcell.max[axis], &mut rcell.min[axis]);
    *lmax = lmax.min(thr);
    *rmin = rmin.max(thr);
    let l = sample_tree::<C>(ls, lcb, depth + 1, out, lcell);
    let r = sample_tree::<C>(rs, rcb, depth + 1, out, rcell);
    out.nodes[at].next = [l as u32, r as u32];
    at
}

impl<F: Fn(usize) -> Option<Bounds>, const C: u8> Builder<F, C> {
    fn new(round: F, prims: Vec<Bounds>, idx: Vec<u32>) -> Self {
        // A binary tree over `n` leaves of one primitive has `2n - 1` nodes: reserving that (only
        // the touched pages cost anything) means the array never moves while it grows.
        let n = idx.len();
        Builder {
            round,
            prims,
            idx,
            nodes: Vec::with_capacity(2 * n),
            bins: Box::new(BinSet::EMPTY),
        }
    }

    fn finish(self) -> (Vec<Node>, Vec<u32>) {
        let Builder { mut nodes, idx, .. } = self;
        nodes.shrink_to_fit();
        (nodes, idx)
    }

    /// The exact build over all of `prims` (centroid bounds `cb`).
    fn run(round: F, prims: Vec<Bounds>, idx: Vec<u32>, cb: Bounds) -> (Vec<Node>, Vec<u32>) {
        let n = idx.len();
        let mut b = Self::new(round, prims, idx);
        if n > 0 {
            b.node(0, n, cb, 0);
        }
        b.finish()
    }

    /// The nodes of a sampled top (`top`, whose leaf `l` owns slots `start[l]..start[l + 1]`, with
    /// the counts and centroid bounds `agg[l]`) and of the exact builds below it.
    fn run_top(
        round: F,
        prims: Vec<Bounds>,
        idx: Vec<u32>,
        top: &[TopNode],
        leaf_id: &[u32],
        start: &[usize],
        agg: &[(u32, Bounds)],
    ) -> (Vec<Node>, Vec<u32>) {
        let mut b = Self::new(round, prims, idx);
        b.emit_top(top, leaf_id, 0, 0, start, agg);
        b.finish()
    }

    /// Emits the nodes of top node `t` (depth `depth`) and everything below it, in the array's
    /// depth-first order; returns the bounds of its primitives.
    fn emit_top(
        &mut self,
        top: &[TopNode],
        leaf_id: &[u32],
        t: usize,
        depth: usize,
        start: &[usize],
        agg: &[(u32, Bounds)],
    ) -> Bounds {
        let nd = top[t];
        if leaf_id[t] != u32::MAX {
            let leaf = leaf_id[t] as usize;
            let i = self.node(start[leaf], start[leaf + 1], agg[leaf].1, depth);
            let n = &self.nodes[i];
            return Bounds {
                min: Vec3A::from_array(n.min),
                max: Vec3A::from_array(n.max),
            };
        }
        let at = self.nodes.len();
        self.nodes.push(Node {
            min: [0.0; 3],
            max: [0.0; 3],
            offset: 0,
            count: 0,
        });
        let lb = self.emit_top(top, leaf_id, nd.next[0] as usize, depth + 1, start, agg);
        let right = self.nodes.len();
        let rb = self.emit_top(top, leaf_id, nd.next[1] as usize, depth + 1, start, agg);
        let b = lb.union(rb);
        self.nodes[at] = Node {
            min: b.min.to_array(),
            max: b.max.to_array(),
            offset: right as u32,
            count: 0,
        };
        b
    }

    /// Builds the subtree over slots `start..end` (not empty), whose centroid bounds `cb` the caller
    /// computed; the node's own bounds are folded here, in slot order. Returns the node's index.
    fn node(&mut self, start: usize, end: usize, cb: Bounds, depth: usize) -> usize {
        let node_index = self.nodes.len();
        let n = end - start;
        let (nb, split) = if n <= 1 {
            (self.prims[start], Split::Leaf)
        } else if depth < SAH_DEPTH {
            self.find_split(start, end, &cb)
        } else {
            (self.fold(start, end), Split::Median)
        };
        self.nodes.push(Node {
            min: nb.min.to_array(),
            max: nb.max.to_array(),
            offset: start as u32,
            count: n as u32,
        });
        let (mid, lcb, rcb) = match split {
            Split::Leaf => return node_index,
            Split::Sah {
                axis,
                bin,
                lo,
                scale,
            } => self.partition(start, end, axis, bin, lo, scale),
            Split::Median => self.median(start, end, &cb),
        };
        self.node(start, mid, lcb, depth + 1);
        let right = self.node(mid, end, rcb, depth + 1);
        let nd = &mut self.nodes[node_index];
        nd.offset = right as u32;
        nd.count = 0;
        node_index
    }

    /// The bounds of slots `start..end`, folded in slot order.
    fn fold(&self, start: usize, end: usize) -> Bounds {
        self.prims[start..end]
            .iter()
            .fold(Bounds::EMPTY, |a, p| a.union(*p))
    }

    /// The centroid bounds of slots `start..end`.
    fn fold_centroids(&self, start: usize, end: usize) -> Bounds {
        self.prims[start..end]
            .iter()
            .fold(Bounds::EMPTY, |a, p| a.grow(p.centroid::<C>()))
    }

    /// Moves the slots whose centroid falls in a bin below `bin` on `axis` to the front, in the
    /// order of a Lomuto partition (left slots keep their order), and returns the boundary and the
    /// centroid bounds of both sides.
    fn partition(
        &mut self,
        start: usize,
        end: usize,
        axis: usize,
        bin: usize,
        lo: f32,
        scale: f32,
    ) -> (usize, Bounds, Bounds) {
        // `bin_of(c, lo, scale) < bin` is `!((c - lo) * scale >= bin)`: the truncation of a value
        // that is not negative is below an integer exactly when the value is, and NaN goes to bin 0.
        let limit = Vec3A::splat(bin as f32);
        let (lo, scale) = (Vec3A::splat(lo), Vec3A::splat(scale));
        let bit = 1 << axis;
        let (mut lcb, mut rcb) = (Bounds::EMPTY, Bounds::EMPTY);
        let prims = &mut self.prims[start..end];
        let idx = &mut self.idx[start..end];
        // Lets the compiler drop the bounds checks of `idx.swap`.
        assert_eq!(prims.len(), idx.len());
        let mut left = 0;
        for k in 0..prims.len() {
            let it = prims[k];
            let c = it.centroid::<C>();
            if ((c - lo) * scale).cmpge(limit).bitmask() & bit == 0 {
                lcb = lcb.grow(c);
                // Until the first right slot, the swap would change nothing.
                if left < k {
                    prims[k] = prims[left];
                    prims[left] = it;
                    idx.swap(k, left);
                }
                left += 1;
            } else {
                rcb = rcb.grow(c);
            }
        }
        (start + left, lcb, rcb)
    }

    /// Object median on the widest centroid axis.
    fn median(&mut self, start: usize, end: usize, cb: &Bounds) -> (usize, Bounds, Bounds) {
        let n = end - start;
        let e = cb.max - cb.min;
        let axis = if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        };
        if e[axis] > 0.0 {
            // Only valid primitives are in the tree, so `round` gives their boxes.
            let round = |i: u32| (self.round)(i as usize).unwrap_or(Bounds::EMPTY);
            let key = |i: u32| round(i).centroid2()[axis];
            self.idx[start..end].select_nth_unstable_by(n / 2, |a, b| key(*a).total_cmp(&key(*b)));
            for s in start..end {
                self.prims[s] = round(self.idx[s]);
            }
        }
        let mid = start + n / 2;
        (
            mid,
            self.fold_centroids(start, mid),
            self.fold_centroids(mid, end),
        )
    }

    /// Binned SAH over all three axes in one pass, which also folds the node's bounds.
    ///
    /// (The inlining here and of [`dense_sah`] and [`sparse_sah`] is fixed because the compiler's
    /// choice moved with the number of builder instances: with `dense_sah` and `sparse_sah` inlined
    /// into an out-of-line `find_split`, `World::new` took about 28 M more instructions
    /// on the terrain.)
    #[inline(always)]
    fn find_split(&mut self, start: usize, end: usize, cb: &Bounds) -> (Bounds, Split) {
        let n = end - start;
        let extent = cb.max - cb.min;
        if extent.max_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            // All centroids coincide (or are not comparable): no plane separates them.
            let nb = self.fold(start, end);
            return (
                nb,
                if n <= MAX_LEAF {
                    Split::Leaf
                } else {
                    Split::Median
                },
            );
        }
        let lo = cb.min;
        let scale = Vec3A::select(
            extent.cmpgt(Vec3A::ZERO),
            Vec3A::splat(BINS as f32) / extent,
            Vec3A::ZERO,
        );
        let prims = &self.prims[start..end];
        let (nb, best) = if n == 2 {
            pair_sah(prims[0], prims[1], extent)
        } else if n <= SMALL {
            sparse_sah::<C>(prims, lo, scale, extent)
        } else {
            dense_sah::<C, BINS>(&mut self.bins, prims, lo, scale, extent)
        };
        (nb, decide(n, &nb, best, lo, scale))
    }
}

/// The bins of a centroid on the three axes among `NB` (at most 16): `(((c - lo) * scale) as
/// usize).min(NB - 1)` for each coordinate, computed for the three lanes at once.
/// `f = (c - lo) * scale` is not negative, or NaN (`c >= lo`); clamped to `[0, NB - 1]` (NaN to 0,
/// as `as usize` does) it is truncated exactly: `f + 2^23` rounds it to the nearest integer `r`
/// (the spacing of `f32` is 1 there), the truncation is `r - 1` when `r > f`, else `r`, and
/// `2^23 + trunc(f)` holds `trunc(f)` in its low mantissa bits.
#[inline(always)]
fn bins3<const NB: usize>(c: Vec3A, lo: Vec3A, scale: Vec3A) -> [usize; 3] {
    const MAGIC: Vec3A = Vec3A::splat(8_388_608.0); // 2^23
    // `min(NB - 1, f)` keeps a NaN `f` (the second operand), `max(.., 0)` then turns it into 0.
    let f = Vec3A::splat((NB - 1) as f32)
        .min((c - lo) * scale)
        .max(Vec3A::ZERO);
    let t = f + MAGIC;
    let t = t - Vec3A::select((t - MAGIC).cmpgt(f), Vec3A::ONE, Vec3A::ZERO);
    let t = t.to_array();
    [
        (t[0].to_bits() & 15) as usize,
        (t[1].to_bits() & 15) as usize,
        (t[2].to_bits() & 15) as usize,
    ]
}

/// Inputs of more primitives than this choose their upper levels' splits on a sample
/// ([`Builder::sampled_top`]); smaller ones are built exactly, split by split.
const SAMPLED_TOP_MIN: usize = 1 << 16;
/// Every this many-th primitive is in the sample.
const SAMPLE_STRIDE: usize = 4;
/// Bins of the sampled levels (at most 16, the size of a [`BinSet`]).
const TOP_BINS: usize = 16;
/// The sampled levels stop at nodes of about this many primitives.
const SAMPLED_LEAF: usize = 512;
/// ... or at this depth.
const SAMPLED_DEPTH: usize = 24;
/// Nodes of the sampled tree bin at most this many of their sampled primitives.
const TOP_BIN_MAX: usize = 4096;

/// A node of the sampled upper tree: a plane, which sends a centroid `c` to `next[1]` when
/// `c[axis] >= thr`, else to `next[0]`; a leaf leads to itself. `thr` is the [`threshold`] of the
/// binned test `(c[axis] - lo) * scale >= bin` (that of [`Builder::partition`]), so the split is
/// the one the bins chose, at the cost of one comparison per level when routing.
#[derive(Clone, Copy)]
struct TopNode {
    thr: f32,
    axis: u32,
    next: [u32; 2],
}

/// The smallest `f32` `x` for which `(x - lo) * scale >= limit` holds (`-inf` if every finite `x`
/// passes, `+inf` if none does), so that `x >= threshold(..)` is that test for every finite `x` and
/// for NaN. The test is monotone in `x` (both roundings are, and `scale > 0`), so a binary search
/// over the `f32`s in order finds it.
fn threshold(lo: f32, scale: f32, limit: f32) -> f32 {
    let pass = |x: f32| (x - lo) * scale >= limit;
    // The `f32`s that are not NaN, in order, as `u32` keys (-0 just below +0).
    let key = |x: f32| {
        let b = x.to_bits();
        if b >> 31 == 1 { !b } else { b | 1 << 31 }
    };
    let value = |k: u32| f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k });
    let (mut fail, mut ok) = (key(-f32::MAX), key(f32::MAX));
    if !pass(value(ok)) {
        return f32::INFINITY;
    }
    if pass(value(fail)) {
        return f32::NEG_INFINITY;
    }
    // `pass(value(fail))` is false and `pass(value(ok))` true.
    while ok - fail > 1 {
        let mid = fail + (ok - fail) / 2;
        if pass(value(mid)) {
            ok = mid;
        } else {
            fail = mid;
        }
    }
    value(ok)
}

/// Nodes of at most this many primitives are evaluated by [`sparse_sah`].
const SMALL: usize = 4;
/// A slot in a sorting key of [`sparse_sah`] (`bin << 3 | slot`): masked, it indexes the padded
/// array of `SMALL` primitives without a bounds check.
const SLOT_MASK: u8 = (SMALL - 1) as u8;
const _: () = assert!(SMALL.is_power_of_two() && SMALL <= 8);
/// Nodes of at least this many primitives bin into two sets of bins (even and odd slots), which
/// halves the chains of dependent updates when neighbouring primitives share a bin.
const TWO_SETS: usize = 64;

type Best = Option<(f32, usize, usize)>;

/// Bins on three axes (16 per axis so that a 4-bit index needs no bounds check; `BINS` are used).
#[derive(Clone, Copy)]
struct BinSet {
    bounds: [[Bounds; 16]; 3],
    counts: [[u32; 16]; 3],
}

impl BinSet {
    const EMPTY: BinSet = BinSet {
        bounds: [[Bounds::EMPTY; 16]; 3],
        counts: [[0; 16]; 3],
    };

    #[inline(always)]
    fn add(&mut self, it: Bounds, b: [usize; 3]) {
        for (axis, &b) in b.iter().enumerate() {
            let b = b & 15;
            self.bounds[axis][b] = self.bounds[axis][b].union(it);
            self.counts[axis][b] += 1;
        }
    }

    /// Empties the first `NB` bins of each axis (the only ones [`bins3`] among `NB` fills).
    #[inline(always)]
    fn clear<const NB: usize>(&mut self) {
        for axis in 0..3 {
            self.bounds[axis][..NB].fill(Bounds::EMPTY);
            self.counts[axis][..NB].fill(0);
        }
    }

    fn merge<const NB: usize>(&mut self, o: &BinSet) {
        for axis in 0..3 {
            for b in 0..NB {
                self.bounds[axis][b] = self.bounds[axis][b].union(o.bounds[axis][b]);
                self.counts[axis][b] += o.counts[axis][b];
            }
        }
    }
}

/// The binned SAH of a large node: the node's bounds (folded in slot order) and the best
/// candidate. `bins` is empty (in its first `NB` bins) and is left so: clearing `NB` bins costs
/// a fraction of copying a fresh [`BinSet`] (1.7 kB) per node.
#[inline(never)]
fn dense_sah<const C: u8, const NB: usize>(
    bins: &mut BinSet,
    prims: &[Bounds],
    lo: Vec3A,
    scale: Vec3A,
    extent: Vec3A,
) -> (Bounds, Best) {
    let mut nb = Bounds::EMPTY;
    if prims.len() >= TWO_SETS {
        let mut odd = BinSet::EMPTY;
        let mut pairs = prims.chunks_exact(2);
        for p in &mut pairs {
            let (a, b) = (p[0], p[1]);
            // (Taking `nb` from the bins after the loop instead saves 14 of 127 instructions per
            // pair, but took about a quarter more CPU time in this function: not done.)
            nb = nb.union(a).union(b);
            bins.add(a, bins3::<NB>(a.centroid::<C>(), lo, scale));
            odd.add(b, bins3::<NB>(b.centroid::<C>(), lo, scale));
        }
        for &a in pairs.remainder() {
            nb = nb.union(a);
            bins.add(a, bins3::<NB>(a.centroid::<C>(), lo, scale));
        }
        bins.merge::<NB>(&odd);
    } else {
        for &a in prims {
            nb = nb.union(a);
            bins.add(a, bins3::<NB>(a.centroid::<C>(), lo, scale));
        }
    }
    let mut best: Best = None;
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let counts = &bins.counts[axis];
        let mask = (0..NB).fold(0u32, |m, b| m | (((counts[b] > 0) as u32) << b));
        sweep(&bins.bounds[axis], counts, mask, axis, &mut best);
    }
    bins.clear::<NB>();
    (nb, best)
}

/// [`sparse_sah`] of two primitives: every axis that puts them in different bins offers the same
/// candidate (one primitive on each side, cost `area(a) * 1 + area(b) * 1`, the same bits whichever
/// comes first), so the first such axis is the one a sweep keeps, with the plane after the lower bin.
///
/// That is the first axis whose centroid extent `e` is positive and finite, with the plane 1: the
/// lower centroid is `lo` (bin 0), the upper one is at `lo + e` exactly, so its `(c - lo) * scale`
/// is `e * (BINS / e)`, within two roundings of `BINS` (bin `BINS - 1`), or `+inf` when `BINS / e`
/// overflows (bin `BINS - 1` too); an infinite `e` gives a zero `scale` and `inf * 0`, NaN, which
/// [`bins3`] puts in bin 0, as a zero `e` does. (`lo` and `scale` are the node's bins; the
/// decision needs neither, so they are not passed.)
#[inline(always)]
fn pair_sah(a: Bounds, b: Bounds, extent: Vec3A) -> (Bounds, Best) {
    let nb = Bounds::EMPTY.union(a).union(b);
    let apart = (extent.cmpgt(Vec3A::ZERO) & extent.cmplt(Vec3A::INFINITY)).bitmask();
    if apart == 0 {
        return (nb, None);
    }
    let cost = a.half_area() * 1.0 + b.half_area() * 1.0;
    (nb, Some((cost, apart.trailing_zeros() as usize, 1)))
}

/// The binned SAH of a small node (3 to [`SMALL`] primitives) without bins: per axis, the
/// primitives sorted by bin (by a sorting network on `bin << 3 | slot`), and a plane after each
/// last primitive of a bin. The candidates, their order and their costs are those of
/// [`dense_sah`] (see [`sweep`]): the union of the primitives of some bins has the values of the
/// union of those bins, whatever the order.
#[inline(never)]
fn sparse_sah<const C: u8>(
    prims: &[Bounds],
    lo: Vec3A,
    scale: Vec3A,
    extent: Vec3A,
) -> (Bounds, Best) {
    // One copy per count, so that the loops unroll; the primitives in an array of `SMALL`
    // (padded with the last) so that a slot from a key needs no bounds check.
    let p: [Bounds; SMALL] = std::array::from_fn(|k| prims[k.min(prims.len() - 1)]);
    if prims.len() == 3 {
        sparse_n::<C, 3>(&p, lo, scale, extent)
    } else {
        sparse_n::<C, SMALL>(&p, lo, scale, extent)
    }
}

/// [`sparse_sah`] of the first `N` of `prims`.
#[inline(always)]
fn sparse_n<const C: u8, const N: usize>(
    prims: &[Bounds; SMALL],
    lo: Vec3A,
    scale: Vec3A,
    extent: Vec3A,
) -> (Bounds, Best) {
    let mut nb = Bounds::EMPTY;
    // Unused keys sort last.
    let mut keys = [[u8::MAX; SMALL]; 3];
    for (k, &it) in prims[..N].iter().enumerate() {
        nb = nb.union(it);
        let b3 = bins3::<BINS>(it.centroid::<C>(), lo, scale);
        for axis in 0..3 {
            keys[axis][k] = (b3[axis] as u8) << 3 | k as u8;
        }
    }
    let mut best: Best = None;
    for (axis, key) in keys.iter_mut().enumerate() {
        if extent[axis] <= 0.0 {
            continue;
        }
        sort_network(key, &SORT4);
        let bin = |j: usize| (key[j] >> 3) as usize;
        let prim = |j: usize| prims[(key[j] & SLOT_MASK) as usize];
        if bin(0) == bin(N - 1) {
            continue;
        }
        // right_area[j]: the area of the primitives in sorted places j..N.
        let mut right_area = [0.0f32; SMALL];
        let mut acc = Bounds::EMPTY;
        for j in (1..N).rev() {
            acc = acc.union(prim(j));
            right_area[j] = acc.half_area();
        }
        let mut acc = Bounds::EMPTY;
        for j in 0..N - 1 {
            acc = acc.union(prim(j));
            let (cnt, right) = ((j + 1) as u32, (N - j - 1) as u32);
            let cost = acc.half_area() * cnt as f32 + right_area[j + 1] * right as f32;
            if bin(j) != bin(j + 1) && best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, bin(j) + 1));
            }
        }
    }
    (nb, best)
}

/// A sorting network (compare-exchange pairs) for 4 keys.
const SORT4: [(u8, u8); 5] = [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)];

#[inline(always)]
fn sort_network<const N: usize>(key: &mut [u8; SMALL], pairs: &[(u8, u8); N]) {
    for &(i, j) in pairs {
        let (a, b) = (key[i as usize], key[j as usize]);
        key[i as usize] = a.min(b);
        key[j as usize] = a.max(b);
    }
}

/// The SAH sweep over the occupied bins `mask` of one axis, updating `best` with the cheapest
/// `(cost, axis, first bin of the right side)`.
///
/// This evaluates exactly the candidates of a sweep over all `BINS` bins, in the same order: a
/// plane between two empty bins, or between an occupied bin and the empty bins after it, has the
/// cost of the plane right after the last occupied bin before it (the unions with empty bins change
/// no bit), and only a strictly smaller cost replaces the best, so the first plane of such a run is
/// the one a full sweep keeps. Planes with nothing on one side are skipped, as there.
#[inline(always)]
fn sweep(bins: &[Bounds; 16], counts: &[u32; 16], mask: u32, axis: usize, best: &mut Best) {
    if mask.count_ones() < 2 {
        return;
    }
    // Suffix areas and counts, at every occupied bin but the lowest.
    let mut right_area = [0.0f32; 16];
    let mut right_count = [0u32; 16];
    let mut acc = Bounds::EMPTY;
    let mut cnt = 0;
    let mut rest = mask & (mask - 1);
    while rest != 0 {
        let b = 31 - rest.leading_zeros() as usize;
        rest &= !(1 << b);
        acc = acc.union(bins[b]);
        cnt += counts[b];
        right_area[b] = acc.half_area();
        right_count[b] = cnt;
    }
    let mut acc = Bounds::EMPTY;
    let mut cnt = 0;
    let mut rest = mask;
    loop {
        let b = rest.trailing_zeros() as usize;
        rest &= rest - 1;
        if rest == 0 {
            break;
        }
        acc = acc.union(bins[b]);
        cnt += counts[b];
        let next = rest.trailing_zeros() as usize;
        let cost = acc.half_area() * cnt as f32 + right_area[next] * right_count[next] as f32;
        if best.is_none_or(|(c, _, _)| cost < c) {
            *best = Some((cost, axis, b + 1));
        }
    }
}

/// The split (or leaf) the SAH chooses, given the best candidate `(cost, axis, bin)`.
fn decide(
    n: usize,
    nb: &Bounds,
    best: Option<(f32, usize, usize)>,
    lo: Vec3A,
    scale: Vec3A,
) -> Split {
    let Some((cost, axis, bin)) = best else {
        return if n <= MAX_LEAF {
            Split::Leaf
        } else {
            Split::Median
        };
    };
    let area = nb.half_area();
    let split_cost = if area > 0.0 {
        TRAVERSAL_COST + cost / area
    } else {
        TRAVERSAL_COST + cost
    };
    if split_cost < n as f32 || n > MAX_LEAF {
        Split::Sah {
            axis,
            bin,
            lo: lo[axis],
            scale: scale[axis],
        }
    } else {
        Split::Leaf
    }
}

enum Split {
    Leaf,
    /// Primitives whose centroid falls in a bin below `bin` go left.
    Sah {
        axis: usize,
        bin: usize,
        lo: f32,
        scale: f32,
    },
    /// Object median on the widest centroid axis.
    Median,
}

/// The SAH cost of a tree: the sum over nodes of area times (primitives in a leaf, or the
/// traversal cost), relative to the root's area (tests and build statistics).
fn sah_cost(nodes: &[Node]) -> f64 {
    let area = |n: &Node| {
        let e = [0, 1, 2].map(|a| n.max[a] as f64 - n.min[a] as f64);
        e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
    };
    let sum: f64 = nodes
        .iter()
        .map(|n| {
            area(n)
                * if n.count > 0 {
                    n.count as f64
                } else {
                    TRAVERSAL_COST as f64
                }
        })
        .sum();
    sum / area(&nodes[0])
}

impl Bvh {
    /// The tree's SAH cost (the free function `sah_cost`; 0 for an empty tree), to compare builds.
    pub fn sah_cost(&self) -> f64 {
        if self.nodes.is_empty() {
            0.0
        } else {
            sah_cost(&self.nodes)
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
