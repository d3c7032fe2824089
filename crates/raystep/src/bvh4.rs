//! A 4-wide BVH for meshes: the binary tree of [`Bvh`] collapsed into nodes of up to four
//! children, whose boxes are tested together.
//!
//! Why: a mesh ray spent most of its time in the binary tree's box tests, one dependent load and
//! one unpredictable branch per node (the terrain: about 47 box tests per primary ray, 57 per
//! shadow ray, against 2-4 triangle tests). A wide node holds its children's boxes side by side
//! (structure of arrays, 128 bytes, two cache lines), so one visit tests four boxes with
//! straight-line code that the compiler vectorizes, and the tree is about half as deep.
//!
//! What stays exactly as in [`Bvh`]:
//! - **The boxes.** A child's box is its binary node's `f32` box (rounded outward from the
//!   primitives' `f64` bounds). Each lane runs either the binary node's own `f64` slab test or,
//!   for rays of moderate size, an `f32` test four lanes at a time whose error bound is proved in
//!   `Node4::hit32`: it admits every ray the `f64` test admits, and a few more. The collapsed
//!   tree also skips some of the binary tree's intermediate boxes, so it can offer *more* leaves
//!   to the caller, never fewer; the caller's exact primitive test decides.
//! - **Leaves are slot ranges** into the same slot order ([`Bvh4::indices`]).
//!
//! The collapse takes a binary node's two children and repeatedly opens the interior child of
//! largest surface area until four children are collected (the usual greedy rule; it keeps the
//! wide tree close to the binary tree's SAH cost).

use std::cell::RefCell;

use glam::{DVec3, Vec4};

use crate::bvh::{Bvh, MAX_BVH_DEPTH, round_up_fast};
use crate::geometry::{SLAB_SLACK, slab_interval};

/// The binary tree's depth is at most [`MAX_BVH_DEPTH`], and the collapse never makes a path
/// longer; a traversal holds at most three pending children per level plus four at the bottom.
const STACK: usize = 3 * MAX_BVH_DEPTH + 4;

/// Which lane test a traversal runs: `f32` ([`Node4::hit32`]), or the binary tree's `f64` test
/// for rays outside the `f32` test's range, with the NaN-aware general path for directions with
/// a zero component.
const F32: u8 = 0;
const F64: u8 = 1;
const GENERAL: u8 = 2;

/// A wide node (128 bytes). Lane `i` is a child: `count[i] > 0` a leaf of slots
/// `child[i]..child[i] + count[i]`, `count[i] == 0` an interior node `child[i]`; lanes at and past
/// `len` are unused (their boxes are zero and never tested).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    /// `bounds[0]` the minima, `bounds[1]` the maxima, per axis, per lane.
    bounds: [[[f32; 4]; 3]; 2],
    child: [u32; 4],
    count: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<Node4>() == 128);

/// Per-ray constants of the wide slab tests.
#[derive(Clone, Copy)]
struct RayBox {
    origin: [f64; 3],
    inv: [f64; 3],
    /// The `f32` test's origin and inverse direction (rounded to nearest), each repeated for the
    /// four lanes (so a node's test loads them as vectors instead of broadcasting them anew),
    /// and its absolute slack `2.1 max_a |o_a - o32_a| |inv_a|` plus a hair for underflow (see
    /// [`Node4::hit32`]).
    o32: [Vec4; 3],
    inv32: [Vec4; 3],
    err2: f32,
}

/// `1 - 2^-20` and `2^-20`: the relative slack of the `f32` test (16 units of `f32` rounding, of
/// which the proof in [`Node4::hit32`] needs under 5).
const K_LO: f32 = 1.0 - 1.0 / (1 << 20) as f32;
const K_REL: f32 = 1.0 / (1 << 20) as f32;

/// The `f32` test is used when its inputs are comfortably inside the normal range of `f32`.
const F32_LIMIT: f64 = 1e30;

impl RayBox {
    fn new(origin: DVec3, inv: DVec3) -> RayBox {
        let o32 = origin.to_array().map(|x| x as f32);
        let inv32 = inv.to_array().map(|x| x as f32);
        let mut a = 0.0f64;
        for k in 0..3 {
            a = a.max((origin[k] - o32[k] as f64).abs() * inv[k].abs());
        }
        RayBox {
            origin: origin.to_array(),
            inv: inv.to_array(),
            o32: o32.map(Vec4::splat),
            inv32: inv32.map(Vec4::splat),
            err2: (2.1 * a) as f32 * (1.0 + 1e-6) + 1e-44,
        }
    }

    /// Whether the `f32` test applies: a finite origin and inverse direction of moderate size.
    fn f32_ok(&self) -> bool {
        (0..3).all(|k| {
            let (o, i) = (self.origin[k].abs(), self.inv[k].abs());
            o <= F32_LIMIT && (1.0 / F32_LIMIT..=F32_LIMIT).contains(&i)
        })
    }

    /// The right-hand side of the `f32` test for an exit distance (see [`Node4::hit32`]).
    #[inline(always)]
    fn hi32(&self, exit: f32) -> f32 {
        self.hi32x4(Vec4::splat(exit)).x
    }

    /// [`RayBox::hi32`] on four lanes (the one place its formula is written).
    #[inline(always)]
    fn hi32x4(&self, exit: Vec4) -> Vec4 {
        exit + exit.abs() * K_REL + Vec4::splat(self.err2)
    }

    /// The bound beyond which a pending child of a closest-hit traversal is skipped, for the
    /// current `t_max` (and its `f32` rounding up, `t_max32`).
    #[inline(always)]
    fn limit<const MODE: u8>(&self, t_max: f64, t_max32: f32) -> f64 {
        if MODE == F32 {
            self.hi32(t_max32) as f64
        } else {
            t_max * SLAB_SLACK
        }
    }
}

impl Node4 {
    /// The slab test of the binary node ([`Bvh`]'s `Node::hit`) on the four lanes: each lane's
    /// entry distance and whether it is hit within `t_max`, as a bit mask. Unused lanes hold a
    /// NaN box, which the `FINITE` path always misses (every comparison with NaN fails, so the
    /// entry and exit become NaN); the general path ([`slab_interval`] per lane, for directions
    /// with a zero component) skips NaN distances, so it masks them by their child instead.
    ///
    /// `FINITE` (every component of `inv` finite, so no `0 * inf` NaN): a lane's near and far
    /// distances per axis are the `min`/`max` of its two slab distances, which is what
    /// [`slab_interval`] computes (there by the direction's sign: with a box's min not above its
    /// max, `(min - o) * inv` is not above `(max - o) * inv` for `inv > 0`, rounding being
    /// monotone, and not below it for `inv < 0`). A comparison per lane costs less than choosing
    /// the near bound per axis and ray (index arithmetic and bounds checks on every node).
    #[inline(always)]
    fn hit<const FINITE: bool>(&self, r: &RayBox, t_max: f64) -> ([f64; 4], u32) {
        let mut enter = [0.0f64; 4];
        let mut exit = [t_max; 4];
        if FINITE {
            for a in 0..3 {
                for i in 0..4 {
                    let t0 = (self.bounds[0][a][i] as f64 - r.origin[a]) * r.inv[a];
                    let t1 = (self.bounds[1][a][i] as f64 - r.origin[a]) * r.inv[a];
                    let near = if t0 < t1 { t0 } else { t1 };
                    let far = if t0 > t1 { t0 } else { t1 };
                    enter[i] = if enter[i] > near { enter[i] } else { near };
                    exit[i] = if exit[i] < far { exit[i] } else { far };
                }
            }
        } else {
            // The binary test's general path, lane by lane.
            let (o, inv) = (DVec3::from_array(r.origin), DVec3::from_array(r.inv));
            for i in 0..4 {
                let b =
                    |k: usize| DVec3::from_array([0, 1, 2].map(|a| self.bounds[k][a][i] as f64));
                (enter[i], exit[i]) = slab_interval(b(0), b(1), o, inv, t_max);
            }
        }
        let mut mask = 0;
        for i in 0..4 {
            mask |= ((enter[i] <= exit[i] * SLAB_SLACK) as u32) << i;
        }
        if !FINITE {
            for i in 0..4 {
                if self.child[i] == u32::MAX {
                    mask &= !(1 << i);
                }
            }
        }
        (enter, mask)
    }

    /// The slab test in `f32`, four lanes in one vector, admitting every ray the `f64` test
    /// ([`Node4::hit`]) admits: a conservative bound on each side.
    ///
    /// With `u = 2^-24`, the computed `t~ = fl(fl(b - o32) * inv32)` of the true
    /// `t = (b - o) inv` satisfies `|t~ - t| <= 3.01 u |t~| + A` per axis, where
    /// `A = 1.01 |o - o32| |inv|` comes from rounding the origin (the subtraction, the product and
    /// the rounded `inv` give the relative part; products below the normal range add at most
    /// `2^-149`). Maxima and minima of such values keep the bound, so with `enter` and `exit`
    /// computed as in the `f64` test, the true ones satisfy
    /// `enter_true >= enter (1 - 3.01 u) - A` and `exit_true <= exit + 3.01 u |exit| + A`, and a
    /// lane is kept when `fl(enter K_LO) <= fl(fl(exit + fl(|exit| K_REL)) + err2)` (`K_REL`
    /// is 16 u, `err2 >= 2.1 A`: the rounding of this comparison itself is inside the margins).
    /// So every lane whose exact slab interval is not empty is kept, and also every lane the `f64`
    /// test keeps (its own error is a few `2^-52`). Returns the kept lanes' lower bounds
    /// `fl(enter K_LO)`, which the closest-hit traversal compares with [`RayBox::hi32`] of a
    /// shorter `t_max`.
    ///
    /// Needs [`RayBox::f32_ok`]. No NaN arises from a used lane but one: an exit of `-inf`
    /// gives `-inf + inf`, which fails the comparison, as it should (the true exit is below
    /// `-3e38`). Unused lanes (NaN boxes) enter and exit at NaN: never kept. The near and far
    /// distances are the `min`/`max` of the two slab distances, as in [`Node4::hit`].
    ///
    /// Written with [`Vec4`] (SSE2 on x86-64): the same loop over plain arrays vectorized well on
    /// its own, but inlined into the traversals the compiler regrouped it into shuffled pairs of
    /// lanes (measured: 40 % more instructions per node). `a.min(b)` is `if a < b { a } else { b }`
    /// (`minps`) and `a.max(b)` likewise, so a NaN lane ends NaN; on a target without SSE2 glam's
    /// `min`/`max` would ignore the NaN and enter unused lanes (the tests on sparse trees would
    /// index past the nodes).
    #[inline(always)]
    fn hit32(&self, r: &RayBox, t_max32: f32) -> (Vec4, u32) {
        let mut enter = Vec4::ZERO;
        let mut exit = Vec4::splat(t_max32);
        for a in 0..3 {
            let t0 = (Vec4::from_array(self.bounds[0][a]) - r.o32[a]) * r.inv32[a];
            let t1 = (Vec4::from_array(self.bounds[1][a]) - r.o32[a]) * r.inv32[a];
            enter = enter.max(t0.min(t1));
            exit = exit.min(t0.max(t1));
        }
        let lo = enter * K_LO;
        (lo, lo.cmple(r.hi32x4(exit)).bitmask())
    }
}

/// A 4-wide BVH over a mesh's triangles (or any primitives), made from a binary [`Bvh`].
#[derive(Debug, Clone)]
pub struct Bvh4 {
    nodes: Vec<Node4>,
    indices: Vec<u32>,
    bounds: crate::geometry::Aabb,
}

impl Default for Bvh4 {
    fn default() -> Bvh4 {
        Bvh4 {
            nodes: Vec::new(),
            indices: Vec::new(),
            bounds: crate::geometry::Aabb::EMPTY,
        }
    }
}

/// Traversal stacks, one per thread, reused by every ray (a fresh array per ray would be cleared
/// per ray: 4 KB of stores).
struct Stack {
    refs: [(u32, u32); STACK],
    dist: [f64; STACK],
}

thread_local! {
    static STACKS: RefCell<Stack> = const {
        RefCell::new(Stack { refs: [(0, 0); STACK], dist: [0.0; STACK] })
    };
}

/// Runs `f` with this thread's stack, or with a fresh one if it is in use (a traversal started
/// from inside another one's callback).
#[inline(always)]
fn with_stack<T>(f: impl FnOnce(&mut Stack) -> T) -> T {
    STACKS.with(|s| match s.try_borrow_mut() {
        Ok(mut st) => f(&mut st),
        Err(_) => f(&mut Box::new(Stack {
            refs: [(0, 0); STACK],
            dist: [0.0; STACK],
        })),
    })
}

impl Bvh4 {
    /// Collapses a binary tree (consumed: its nodes are dropped, its slot order kept).
    pub fn from_binary(bin: Bvh) -> Bvh4 {
        let bounds = bin.bounds();
        let mut nodes = Vec::new();
        if !bin.is_empty() {
            let (mn, mx, offset, count) = bin.node_parts(0);
            if count > 0 {
                // A single leaf: one node with one lane.
                let mut n = empty_node();
                set_lane(&mut n, 0, mn, mx, offset, count);
                nodes.push(n);
            } else {
                collapse(&bin, 0, &mut nodes, 1);
            }
        }
        nodes.shrink_to_fit();
        Bvh4 {
            nodes,
            indices: bin.into_indices(),
            bounds,
        }
    }

    #[cfg(test)]
    /// The wide tree of a binary build over `bounds` (tests only).
    pub fn build(bounds: &[crate::geometry::Aabb]) -> Bvh4 {
        Bvh4::from_binary(Bvh::build(bounds))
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

    /// Bytes used by nodes and indices.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node4>() + self.indices.len() * 4
    }

    /// The bounds of everything in the tree (widened to `f32`).
    pub fn bounds(&self) -> crate::geometry::Aabb {
        self.bounds
    }

    /// Closest-hit traversal, as [`Bvh::closest_slots`]: `hit(slot, t_max)` intersects the
    /// primitive in leaf slot `slot` and returns its distance if nearer than `t_max`; children are
    /// visited nearest entry first, and pending ones beyond the nearest hit are skipped.
    #[inline]
    pub fn closest_slots(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        hit: impl FnMut(usize, f64) -> Option<f64>,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = dir.recip();
        let r = RayBox::new(origin, inv);
        with_stack(|st| {
            if !inv.is_finite() {
                self.closest_impl::<GENERAL>(&r, t_max, hit, st);
            } else if r.f32_ok() {
                self.closest_impl::<F32>(&r, t_max, hit, st);
            } else {
                self.closest_impl::<F64>(&r, t_max, hit, st);
            }
        })
    }

    /// The four lanes' entry bounds and hit mask by the test `MODE` selects.
    #[inline(always)]
    fn test<const MODE: u8>(n: &Node4, r: &RayBox, t_max: f64, t_max32: f32) -> ([f64; 4], u32) {
        match MODE {
            F32 => {
                let (lo, mask) = n.hit32(r, t_max32);
                (lo.to_array().map(f64::from), mask)
            }
            F64 => n.hit::<true>(r, t_max),
            _ => n.hit::<false>(r, t_max),
        }
    }

    #[inline(always)]
    fn closest_impl<const MODE: u8>(
        &self,
        r: &RayBox,
        mut t_max: f64,
        mut hit: impl FnMut(usize, f64) -> Option<f64>,
        st: &mut Stack,
    ) {
        let nodes = &self.nodes[..];
        let mut t_max32 = round_up_fast(t_max);
        // A pending child is skipped when its entry bound exceeds this (see the pop below).
        let mut limit = r.limit::<MODE>(t_max, t_max32);
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &nodes[node];
            let (enter, mut mask) = Self::test::<MODE>(n, r, t_max, t_max32);
            // Push the hit lanes farthest first (so the nearest is on top); of equal distances the
            // lower lane (the binary tree's left) is on top.
            let base = sp;
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let e = enter[i];
                let mut k = sp;
                while k > base && st.dist[k - 1] <= e {
                    st.refs[k] = st.refs[k - 1];
                    st.dist[k] = st.dist[k - 1];
                    k -= 1;
                }
                st.refs[k] = (n.child[i], n.count[i]);
                st.dist[k] = e;
                sp += 1;
            }
            // Pop until an interior node; leaves are intersected on the way. A pending child
            // entered beyond the nearest hit is skipped: the same decision as testing its box
            // again with the shorter `t_max` (it passed with a longer one, and both tests are
            // monotone in `t_max`).
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                if st.dist[sp] > limit {
                    continue;
                }
                let (c, count) = st.refs[sp];
                if count == 0 {
                    node = c as usize;
                    break;
                }
                let start = c as usize;
                let before = t_max;
                for slot in start..start + count as usize {
                    if let Some(t) = hit(slot, t_max) {
                        t_max = t_max.min(t);
                    }
                }
                if t_max != before {
                    t_max32 = round_up_fast(t_max);
                    limit = r.limit::<MODE>(t_max, t_max32);
                }
            }
        }
    }

    /// Any-hit traversal, as [`Bvh::any_slots`]: calls `visit(slot)` for primitives whose leaf
    /// the ray reaches within `t_max`, until `visit` returns `true`. Returns whether it stopped.
    #[inline]
    pub fn any_slots(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_max: f64,
        visit: impl FnMut(usize) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let inv = dir.recip();
        let r = RayBox::new(origin, inv);
        with_stack(|st| {
            if !inv.is_finite() {
                self.any_impl::<GENERAL>(&r, t_max, visit, st)
            } else if r.f32_ok() {
                self.any_impl::<F32>(&r, t_max, visit, st)
            } else {
                self.any_impl::<F64>(&r, t_max, visit, st)
            }
        })
    }

    #[inline(always)]
    fn any_impl<const MODE: u8>(
        &self,
        r: &RayBox,
        t_max: f64,
        mut visit: impl FnMut(usize) -> bool,
        st: &mut Stack,
    ) -> bool {
        let nodes = &self.nodes[..];
        let t_max32 = round_up_fast(t_max);
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &nodes[node];
            let mut mask = match MODE {
                F32 => n.hit32(r, t_max32).1,
                F64 => n.hit::<true>(r, t_max).1,
                _ => n.hit::<false>(r, t_max).1,
            };
            // Leaves at once (a blocker ends the search); interior children onto the stack.
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (c, count) = (n.child[i], n.count[i]);
                if count == 0 {
                    st.refs[sp] = (c, 0);
                    sp += 1;
                } else {
                    let start = c as usize;
                    for slot in start..start + count as usize {
                        if visit(slot) {
                            return true;
                        }
                    }
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = st.refs[sp].0 as usize;
        }
    }

    /// Depth of the tree in wide nodes (for tests and statistics).
    pub fn depth(&self) -> usize {
        fn go(b: &Bvh4, i: usize) -> usize {
            let n = &b.nodes[i];
            1 + (0..4)
                .filter(|&k| n.count[k] == 0 && n.child[k] != u32::MAX)
                .map(|k| go(b, n.child[k] as usize))
                .max()
                .unwrap_or(0)
        }
        if self.nodes.is_empty() {
            0
        } else {
            go(self, 0)
        }
    }
}

/// A node whose four lanes are unused: NaN boxes (missed by every lane test), no child.
fn empty_node() -> Node4 {
    Node4 {
        bounds: [[[f32::NAN; 4]; 3]; 2],
        child: [u32::MAX; 4],
        count: [0; 4],
    }
}

/// Fills lane `i`. A box inverted on some axis (empty: it bounds no primitive that can be hit) is
/// stored as NaN, which the lane tests miss; as it is, their `min`/`max` of the slab distances
/// would turn it inside out and enter it.
fn set_lane(n: &mut Node4, i: usize, mn: [f32; 3], mx: [f32; 3], child: u32, count: u32) {
    let empty = (0..3).any(|a| mn[a] > mx[a] || mn[a].is_nan() || mx[a].is_nan());
    let (mn, mx) = if empty {
        ([f32::NAN; 3], [f32::NAN; 3])
    } else {
        (mn, mx)
    };
    for a in 0..3 {
        n.bounds[0][a][i] = mn[a];
        n.bounds[1][a][i] = mx[a];
    }
    n.child[i] = child;
    n.count[i] = count;
}

/// Half the surface area of a binary node's box.
fn half_area(bin: &Bvh, i: usize) -> f32 {
    let (mn, mx, _, _) = bin.node_parts(i);
    let e = [0, 1, 2].map(|a| (mx[a] - mn[a]).max(0.0));
    e[0] * e[1] + e[1] * e[2] + e[2] * e[0]
}

/// Emits the wide node for the binary interior node `i` (and, depth first, its subtree); returns
/// its index.
fn collapse(bin: &Bvh, i: usize, out: &mut Vec<Node4>, depth: usize) -> u32 {
    assert!(
        depth <= MAX_BVH_DEPTH,
        "BVH deeper than the traversal stack"
    );
    let at = out.len();
    out.push(empty_node());
    let (_, _, right, _) = bin.node_parts(i);
    // The children, in the binary tree's left-to-right order.
    let mut kids = [i + 1, right as usize, 0, 0];
    let mut len = 2;
    while len < 4 {
        let open = (0..len)
            .filter(|&k| bin.node_parts(kids[k]).3 == 0)
            .max_by(|&a, &b| half_area(bin, kids[a]).total_cmp(&half_area(bin, kids[b])));
        let Some(k) = open else { break };
        let j = kids[k];
        let (_, _, r, _) = bin.node_parts(j);
        kids.copy_within(k + 1..len, k + 2);
        kids[k] = j + 1;
        kids[k + 1] = r as usize;
        len += 1;
    }
    // Lanes are written in place (children are pushed after `at`, so it does not move).
    for (lane, &k) in kids[..len].iter().enumerate() {
        let (mn, mx, offset, count) = bin.node_parts(k);
        let child = if count > 0 {
            offset
        } else {
            collapse(bin, k, out, depth + 1)
        };
        set_lane(&mut out[at], lane, mn, mx, child, count);
    }
    at as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::test_rng::rng;

    /// Random boxes of mixed sizes, some flat, a few duplicates, at scale `scale` around `shift`.
    fn boxes(n: usize, seed: u64, scale: f64, shift: f64) -> Vec<Aabb> {
        let mut r = rng(seed);
        (0..n)
            .map(|k| {
                let c = DVec3::new(r(), r(), r()) * 10.0;
                let mut h = DVec3::new(r(), r(), r()) * r() * r() * 2.0;
                if k % 7 == 0 {
                    h.z = 0.0;
                }
                let c = if k % 50 == 1 { DVec3::splat(5.0) } else { c };
                Aabb::new((c - h) * scale + shift, (c + h) * scale + shift)
            })
            .collect()
    }

    /// Rays from outside and inside, some axis-parallel (infinite inverse components), some
    /// starting on a box face.
    fn rays(n: usize, seed: u64, scale: f64, shift: f64) -> Vec<(DVec3, DVec3)> {
        let mut r = rng(seed);
        (0..n)
            .map(|k| {
                let o = DVec3::new(r() * 14.0 - 2.0, r() * 14.0 - 2.0, r() * 14.0 - 2.0);
                let mut d = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5);
                match k % 9 {
                    0 => d.x = 0.0,
                    1 => d = DVec3::new(0.0, 0.0, -1.0),
                    2 => d = DVec3::new(1.0, 0.0, 0.0),
                    _ => {}
                }
                (o * scale + shift, d.normalize())
            })
            .collect()
    }

    fn leaves_reached_binary(b: &Bvh, o: DVec3, d: DVec3, t_max: f64) -> Vec<u32> {
        let mut v = Vec::new();
        b.any_slots(o, d, t_max, |s| {
            v.push(s as u32);
            false
        });
        v.sort_unstable();
        v
    }

    fn leaves_reached_wide(b: &Bvh4, o: DVec3, d: DVec3, t_max: f64) -> Vec<u32> {
        let mut v = Vec::new();
        b.any_slots(o, d, t_max, |s| {
            v.push(s as u32);
            false
        });
        v.sort_unstable();
        v
    }

    #[test]
    fn wide_traversals_find_what_the_binary_tree_and_brute_force_find() {
        for (scale, shift) in [(1.0, 0.0), (1e-7, 3e-6), (1e6, -2e8), (3.0, 1e5)] {
            for (n, seed) in [(1, 1), (2, 2), (5, 3), (17, 4), (300, 5), (3000, 6)] {
                let bx = boxes(n, seed, scale, shift);
                let bin = Bvh::build(&bx);
                let wide = Bvh4::build(&bx);
                assert_eq!(wide.indices(), bin.indices());
                assert!(wide.depth() <= bin.depth());
                for (k, (o, d)) in rays(400, seed * 31, scale, shift).into_iter().enumerate() {
                    let t_max = if k % 3 == 0 {
                        f64::INFINITY
                    } else {
                        4.0 * scale
                    };
                    let inv = d.recip();
                    // Every slot the binary tree offers, the wide one offers too (it skips
                    // some intermediate boxes, so it may offer more).
                    let a = leaves_reached_binary(&bin, o, d, t_max);
                    let w = leaves_reached_wide(&wide, o, d, t_max);
                    assert!(a.iter().all(|s| w.binary_search(s).is_ok()), "{n} {k}");
                    // Closest hit: the box nearest by entry distance, against brute force.
                    let prim_t = |s: usize, tm: f64| bx[wide.indices()[s] as usize].hit(o, inv, tm);
                    let mut best: Option<(f64, usize)> = None;
                    wide.closest_slots(o, d, t_max, |s, tm| {
                        let t = prim_t(s, tm)?;
                        if best.is_none_or(|b| t < b.0) {
                            best = Some((t, s));
                        }
                        Some(t)
                    });
                    let brute = (0..bx.len())
                        .filter_map(|s| prim_t(s, t_max))
                        .min_by(f64::total_cmp);
                    assert_eq!(best.map(|b| b.0), brute, "{n} {k}");
                    // Any hit: a blocker is found iff one exists.
                    let found = wide.any_slots(o, d, t_max, |s| prim_t(s, t_max).is_some());
                    assert_eq!(found, brute.is_some(), "{n} {k}");
                }
            }
        }
    }

    #[test]
    fn the_f32_lane_test_keeps_every_lane_the_f64_test_keeps() {
        // Boxes at many scales and offsets (flat ones, ones far from the origin); rays from
        // origins not representable in f32, aimed at box corners, edge points and face points
        // (grazing), and at random. Wherever the f64 test keeps a lane, the f32 test must too.
        let mut r = rng(77);
        let mut kept = [0usize; 2];
        for case in 0..20000 {
            let scale = 10f64.powi((r() * 16.0) as i32 - 8);
            let shift = (r() - 0.5) * 10f64.powi((r() * 14.0) as i32 - 4);
            let mut n = empty_node();
            for lane in 0..4 {
                let c = DVec3::new(r(), r(), r()) * scale + shift;
                let mut h = DVec3::new(r(), r(), r()) * scale * 0.3;
                if (case + lane) % 5 == 0 {
                    h[lane % 3] = 0.0;
                }
                let (lo, hi) = (c - h, c + h);
                let mn = [0, 1, 2].map(|a| -round_up_fast(-lo[a]));
                let mx = [0, 1, 2].map(|a| round_up_fast(hi[a]));
                set_lane(&mut n, lane, mn, mx, lane as u32, 1);
            }
            let lane = case % 4;
            let b = |k: usize, a: usize| n.bounds[k][a][lane] as f64;
            // A target on the lane's box: a corner, a point on an edge or on a face.
            let f = [r(), r(), r()];
            let target = DVec3::from_array([0, 1, 2].map(|a| match (case / 4) % 3 {
                0 => b((f[a] < 0.5) as usize, a),
                1 if a == 0 => b(0, a) + f[a] * (b(1, a) - b(0, a)),
                1 => b((f[a] < 0.5) as usize, a),
                _ if a == 2 => b((f[a] < 0.5) as usize, a),
                _ => b(0, a) + f[a] * (b(1, a) - b(0, a)),
            }));
            let o = shift
                + DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * scale * [3.0, 1e3, 1e6][case % 3]
                + DVec3::splat(1e-9 * scale * r());
            let d = if case % 7 == 0 {
                DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5)
            } else {
                target - o
            };
            let Some(d) = d.try_normalize() else { continue };
            let inv = d.recip();
            if !inv.is_finite() {
                continue;
            }
            let ray = RayBox::new(o, inv);
            if !ray.f32_ok() {
                continue;
            }
            for t_max in [
                f64::INFINITY,
                (target - o).length(),
                (target - o).length() * 0.5,
            ] {
                let (_, m64) = n.hit::<true>(&ray, t_max);
                let (_, m32) = n.hit32(&ray, round_up_fast(t_max));
                assert_eq!(m64 & !m32, 0, "case {case}: f64 {m64:b} f32 {m32:b}");
                kept[0] += m64.count_ones() as usize;
                kept[1] += m32.count_ones() as usize;
            }
        }
        // Conservative, and not much looser than the f64 test even on these grazing rays from
        // up to 1e6 box sizes away (measured: 17 % more lanes kept, from the origin's rounding).
        assert!(kept[1] < kept[0] + kept[0] / 4, "{kept:?}");
        assert!(round_up_fast(0.1) as f64 >= 0.1 && round_up_fast(-0.1) as f64 >= -0.1);
        assert_eq!(round_up_fast(1e300), f32::INFINITY);
    }

    #[test]
    fn rays_in_the_plane_of_shared_faces_reach_the_wide_boxes() {
        // The binary tree's case (`bvh::tests::rays_in_the_plane_of_shared_faces_reach_the_boxes`)
        // through the wide nodes' general lane test.
        let boxes = crate::bvh::tests::grid_boxes();
        let wide = Bvh4::build(&boxes);
        assert!(wide.depth() >= 3);
        for (o, d, want) in crate::bvh::tests::boundary_rays() {
            let inv = d.recip();
            let mut best: Option<f64> = None;
            wide.closest_slots(o, d, f64::INFINITY, |s, tmax| {
                let t = boxes[wide.indices()[s] as usize].hit(o, inv, tmax)?;
                best = Some(best.map_or(t, |b: f64| b.min(t)));
                Some(t)
            });
            let best = best.map(|t| (t * 1e9).round() / 1e9);
            assert_eq!(best, want, "closest from {o} along {d}");
            let found = wide.any_slots(o, d, f64::INFINITY, |s| {
                boxes[wide.indices()[s] as usize]
                    .hit(o, inv, f64::INFINITY)
                    .is_some()
            });
            assert_eq!(found, want.is_some(), "any from {o} along {d}");
        }
    }

    #[test]
    fn unused_and_empty_lanes_are_never_entered() {
        // Lane 0 a unit box, lane 1 a box inverted in x (empty), lanes 2 and 3 unused: NaN boxes,
        // which the lane tests' min/max must never turn into a hit (an entered unused lane would
        // be followed to node `u32::MAX`).
        let mut n = empty_node();
        set_lane(&mut n, 0, [0.0; 3], [1.0; 3], 0, 1);
        set_lane(&mut n, 1, [2.0, 0.0, 0.0], [1.0, 1.0, 1.0], 1, 1);
        let mut r = rng(5);
        let mut kept = 0;
        for k in 0..20000 {
            let o = DVec3::new(r() * 4.0 - 1.5, r() * 4.0 - 1.5, r() * 4.0 - 1.5);
            let mut d = DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5);
            if k % 3 == 0 {
                // Aimed into the used lane's box.
                d = DVec3::new(r(), r(), r()) - o;
            }
            if k % 5 == 0 {
                d.y = 0.0;
            }
            let inv = d.normalize().recip();
            let ray = RayBox::new(o, inv);
            let t_max = if k % 2 == 0 { f64::INFINITY } else { r() * 3.0 };
            if !inv.is_finite() {
                // The general path masks unused lanes (and may enter the empty one: its leaf's
                // exact test decides).
                assert_eq!(n.hit::<false>(&ray, t_max).1 & 0b1100, 0, "ray {k}");
                continue;
            }
            let m64 = n.hit::<true>(&ray, t_max).1;
            assert_eq!(m64 & !1, 0, "ray {k}");
            if ray.f32_ok() {
                let m32 = n.hit32(&ray, round_up_fast(t_max)).1;
                assert_eq!(m32 & !1, 0, "ray {k}");
                assert_eq!(m64 & !m32, 0, "ray {k}");
            }
            kept += m64 as usize;
        }
        // The rays do reach the used lane.
        assert!(kept > 3000, "{kept}");
    }

    #[test]
    fn the_wide_tree_keeps_every_slot_once_inside_its_boxes() {
        let bx = boxes(5000, 9, 1.0, 0.0);
        let wide = Bvh4::build(&bx);
        let mut covered = vec![0u32; bx.len()];
        fn walk(b: &Bvh4, i: usize, bx: &[Aabb], covered: &mut [u32]) {
            let n = &b.nodes[i];
            for k in (0..4).filter(|&k| n.child[k] != u32::MAX) {
                let mn = DVec3::from_array([0, 1, 2].map(|a| n.bounds[0][a][k] as f64));
                let mx = DVec3::from_array([0, 1, 2].map(|a| n.bounds[1][a][k] as f64));
                let inside = |p: Aabb| mn.cmple(p.min).all() && mx.cmpge(p.max).all();
                if n.count[k] > 0 {
                    for s in n.child[k]..n.child[k] + n.count[k] {
                        covered[s as usize] += 1;
                        assert!(inside(bx[b.indices[s as usize] as usize]));
                    }
                } else {
                    let c = &b.nodes[n.child[k] as usize];
                    for j in (0..4).filter(|&j| c.child[j] != u32::MAX) {
                        let cmn = DVec3::from_array([0, 1, 2].map(|a| c.bounds[0][a][j] as f64));
                        let cmx = DVec3::from_array([0, 1, 2].map(|a| c.bounds[1][a][j] as f64));
                        assert!(inside(Aabb::new(cmn, cmx)));
                    }
                    walk(b, n.child[k] as usize, bx, covered);
                }
            }
        }
        walk(&wide, 0, &bx, &mut covered);
        assert!(covered.iter().all(|&c| c == 1));
        // Most nodes are full: the wide tree has about a third of the binary interior nodes.
        let bin = Bvh::build(&bx);
        assert!(
            wide.node_count() * 2 < bin.node_count() / 2,
            "{}",
            wide.node_count()
        );
        assert!(Bvh4::build(&[]).is_empty());
        assert!(!Bvh4::build(&[]).any_slots(DVec3::ZERO, DVec3::X, 1.0, |_| true));
    }
}
