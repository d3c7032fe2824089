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
//! - **Binned SAH** (12 bins, all three axes in one pass over the primitives, the children's
//!   bounds taken from the bin sweep, the centroid bounds from the partition pass): one thread
//!   builds a million triangles in a fraction of a second.

use glam::{DVec3, Vec3A};

use crate::geometry::Aabb;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
/// Cost of one box test relative to one primitive test, for the SAH.
const TRAVERSAL_COST: f32 = 1.0;
/// Below this depth the build stops using the SAH and splits at the median, which halves the count:
/// the tree's depth is then at most `SAH_DEPTH + 32`, and traversal stacks of `STACK` entries suffice.
const SAH_DEPTH: usize = 48;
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
    /// arise, and plain comparisons give exactly what the NaN-aware `min`/`max` give, at a
    /// fraction of the cost. Rays with an axis-parallel direction take the general path.
    #[inline(always)]
    fn hit<const FINITE: bool>(&self, origin: DVec3, inv_dir: DVec3, t_max: f64) -> Option<f64> {
        let min = DVec3::new(self.min[0] as f64, self.min[1] as f64, self.min[2] as f64);
        let max = DVec3::new(self.max[0] as f64, self.max[1] as f64, self.max[2] as f64);
        let t0 = (min - origin) * inv_dir;
        let t1 = (max - origin) * inv_dir;
        let (enter, exit) = if FINITE {
            let lo = |a: f64, b: f64| if a < b { a } else { b };
            let hi = |a: f64, b: f64| if a > b { a } else { b };
            let enter = hi(hi(hi(lo(t0.x, t1.x), lo(t0.y, t1.y)), lo(t0.z, t1.z)), 0.0);
            let exit = lo(
                lo(lo(hi(t0.x, t1.x), hi(t0.y, t1.y)), hi(t0.z, t1.z)),
                t_max,
            );
            (enter, exit)
        } else {
            let tmin = t0.min(t1);
            let tmax = t0.max(t1);
            (
                tmin.x.max(tmin.y).max(tmin.z).max(0.0),
                tmax.x.min(tmax.y).min(tmax.z).min(t_max),
            )
        };
        // A little slack so that flat boxes (a square's, a planar mesh's) are never culled by rounding.
        (enter <= exit * (1.0 + 4.0 * f64::EPSILON)).then_some(enter)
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
        let big = Vec3A::splat(f32::MAX);
        self.min.max(-big) * 0.5 + self.max.min(big) * 0.5
    }
}

/// The largest `f32` not above `x` (`x` finite or infinite, not NaN).
fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x {
        next_toward_neg_inf(f)
    } else {
        f
    }
}

/// The smallest `f32` not below `x`.
fn round_up(x: f64) -> f32 {
    -round_down(-x)
}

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

struct Builder<'a> {
    items: &'a [Bounds],
    nodes: Vec<Node>,
}

impl Bvh {
    /// Builds over primitives with the given bounds. Primitives with empty or non-finite bounds are
    /// left out (they can never be hit).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let items: Vec<Bounds> = bounds
            .iter()
            .map(|b| Bounds {
                min: Vec3A::new(
                    round_down(b.min.x),
                    round_down(b.min.y),
                    round_down(b.min.z),
                ),
                max: Vec3A::new(round_up(b.max.x), round_up(b.max.y), round_up(b.max.z)),
            })
            .collect();
        let mut indices: Vec<u32> = (0..bounds.len() as u32)
            .filter(|&i| {
                let b = &bounds[i as usize];
                !b.is_empty() && b.min.is_finite() && b.max.is_finite()
            })
            .collect();
        let mut b = Builder {
            items: &items,
            nodes: Vec::with_capacity(2 * indices.len() / 2 + 1),
        };
        if !indices.is_empty() {
            let (mut nb, mut cb) = (Bounds::EMPTY, Bounds::EMPTY);
            for &i in &indices {
                let it = items[i as usize];
                nb = nb.union(it);
                cb = cb.grow(it.centroid2());
            }
            b.node(&mut indices, 0, nb, cb, 0);
        }
        let mut nodes = b.nodes;
        nodes.shrink_to_fit();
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

impl Builder<'_> {
    /// Builds the subtree over `idx` (slots `start..start + idx.len()`), whose bounds `nb` and centroid
    /// bounds `cb` the caller computed. Returns the node's index.
    fn node(
        &mut self,
        idx: &mut [u32],
        start: usize,
        nb: Bounds,
        cb: Bounds,
        depth: usize,
    ) -> usize {
        let node_index = self.nodes.len();
        let n = idx.len();
        self.nodes.push(Node {
            min: nb.min.to_array(),
            max: nb.max.to_array(),
            offset: start as u32,
            count: n as u32,
        });
        if n <= 1 {
            return node_index;
        }
        let split = if depth < SAH_DEPTH {
            self.find_split(idx, &nb, &cb)
        } else {
            Split::Median
        };
        let mid = match split {
            Split::Leaf => return node_index,
            Split::Sah {
                axis,
                bin,
                lo,
                scale,
            } => {
                // Partition by bin, as binned (the same arithmetic, so the counts agree).
                let mut left = 0;
                for k in 0..n {
                    let c = self.items[idx[k] as usize].centroid2()[axis];
                    if bin_of(c, lo, scale) < bin {
                        idx.swap(k, left);
                        left += 1;
                    }
                }
                left
            }
            Split::Median => {
                let e = cb.max - cb.min;
                let axis = if e.x >= e.y && e.x >= e.z {
                    0
                } else if e.y >= e.z {
                    1
                } else {
                    2
                };
                if e[axis] > 0.0 {
                    let items = self.items;
                    idx.select_nth_unstable_by(n / 2, |a, b| {
                        items[*a as usize].centroid2()[axis]
                            .total_cmp(&items[*b as usize].centroid2()[axis])
                    });
                }
                n / 2
            }
        };
        let (li, ri) = idx.split_at_mut(mid);
        let (lb, lc) = self.bounds_of(li);
        self.node(li, start, lb, lc, depth + 1);
        let (rb, rc) = self.bounds_of(ri);
        let right = self.node(ri, start + mid, rb, rc, depth + 1);
        let nd = &mut self.nodes[node_index];
        nd.offset = right as u32;
        nd.count = 0;
        node_index
    }

    fn bounds_of(&self, idx: &[u32]) -> (Bounds, Bounds) {
        let (mut nb, mut cb) = (Bounds::EMPTY, Bounds::EMPTY);
        for &i in idx {
            let it = self.items[i as usize];
            nb = nb.union(it);
            cb = cb.grow(it.centroid2());
        }
        (nb, cb)
    }

    /// Binned SAH over all three axes in one pass.
    fn find_split(&self, idx: &[u32], nb: &Bounds, cb: &Bounds) -> Split {
        let n = idx.len();
        let extent = cb.max - cb.min;
        if extent.max_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            // All centroids coincide (or are not comparable): no plane separates them.
            return if n <= MAX_LEAF {
                Split::Leaf
            } else {
                Split::Median
            };
        }
        let lo = cb.min;
        let scale = Vec3A::select(
            extent.cmpgt(Vec3A::ZERO),
            Vec3A::splat(BINS as f32) / extent,
            Vec3A::ZERO,
        );
        let mut bins = [[Bounds::EMPTY; BINS]; 3];
        let mut counts = [[0u32; BINS]; 3];
        for &i in idx {
            let it = self.items[i as usize];
            let c = it.centroid2();
            for axis in 0..3 {
                let b = bin_of(c[axis], lo[axis], scale[axis]);
                bins[axis][b] = bins[axis][b].union(it);
                counts[axis][b] += 1;
            }
        }
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            // Sweep from the right to get suffix areas and counts.
            let mut right_area = [0.0f32; BINS];
            let mut right_count = [0u32; BINS];
            let mut acc = Bounds::EMPTY;
            let mut cnt = 0;
            for b in (1..BINS).rev() {
                acc = acc.union(bins[axis][b]);
                cnt += counts[axis][b];
                right_area[b] = acc.half_area();
                right_count[b] = cnt;
            }
            let mut acc = Bounds::EMPTY;
            let mut cnt = 0;
            for b in 0..BINS - 1 {
                acc = acc.union(bins[axis][b]);
                cnt += counts[axis][b];
                if cnt == 0 || right_count[b + 1] == 0 {
                    continue;
                }
                let cost =
                    acc.half_area() * cnt as f32 + right_area[b + 1] * right_count[b + 1] as f32;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b + 1));
                }
            }
        }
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

#[inline(always)]
fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_boxes(n: usize) -> Vec<Aabb> {
        // A deterministic scatter of small boxes.
        let mut s = 0x2545F4914F6CDD1Du64;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let c = DVec3::new(r(), r(), r()) * 100.0;
                Aabb::new(c - 0.5, c + 0.5)
            })
            .collect()
    }

    /// Ray-box distance by brute force, for checking traversals.
    fn brute(boxes: &[Aabb], o: DVec3, d: DVec3) -> Option<(u32, f64)> {
        let inv = d.recip();
        boxes
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.hit(o, inv, f64::INFINITY).map(|t| (i as u32, t)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    #[test]
    fn closest_matches_brute_force() {
        let boxes = unit_boxes(2000);
        let bvh = Bvh::build(&boxes);
        assert!(bvh.depth() < 40, "depth {}", bvh.depth());
        for k in 0..200 {
            let o = DVec3::new(
                -10.0,
                (k % 20) as f64 * 5.0 + 0.3,
                (k / 20) as f64 * 10.0 + 0.7,
            );
            let d = DVec3::new(1.0, 0.05 * ((k % 7) as f64 - 3.0), 0.02).normalize();
            let mut best: Option<(u32, f64)> = None;
            let inv = d.recip();
            bvh.closest(o, d, f64::INFINITY, |p, tmax| {
                let t = boxes[p as usize].hit(o, inv, tmax)?;
                if best.is_none_or(|(_, bt)| t < bt) {
                    best = Some((p, t));
                }
                Some(t)
            });
            assert_eq!(
                best.map(|b| b.1),
                brute(&boxes, o, d).map(|b| b.1),
                "ray {k}"
            );
        }
    }

    #[test]
    fn any_finds_a_blocker_iff_one_exists() {
        let boxes = unit_boxes(500);
        let bvh = Bvh::build(&boxes);
        for k in 0..100 {
            let o = DVec3::new(-10.0, k as f64, 50.0);
            let d = DVec3::X;
            let inv = d.recip();
            let found = bvh.any(o, d, f64::INFINITY, |p| {
                boxes[p as usize].hit(o, inv, f64::INFINITY).is_some()
            });
            assert_eq!(found, brute(&boxes, o, d).is_some(), "ray {k}");
        }
    }

    #[test]
    fn every_primitive_is_in_exactly_one_leaf() {
        let boxes = unit_boxes(777);
        let bvh = Bvh::build(&boxes);
        let mut seen = bvh.indices.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..777).collect::<Vec<u32>>());
        // Leaves cover the slots exactly once, in order.
        let mut covered = vec![0u32; 777];
        for n in &bvh.nodes {
            if n.count > 0 {
                for s in n.offset..n.offset + n.count {
                    covered[s as usize] += 1;
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
    }

    #[test]
    fn node_boxes_contain_their_primitives_exactly() {
        // Bounds that are not representable in f32 are widened, never narrowed.
        let boxes: Vec<Aabb> = unit_boxes(300)
            .into_iter()
            .map(|b| Aabb::new(b.min + DVec3::splat(1e-9), b.max - DVec3::splat(1e-9)))
            .collect();
        let bvh = Bvh::build(&boxes);
        fn check(b: &Bvh, i: usize, boxes: &[Aabb]) -> Aabb {
            let n = &b.nodes[i];
            let mn = DVec3::new(n.min[0] as f64, n.min[1] as f64, n.min[2] as f64);
            let mx = DVec3::new(n.max[0] as f64, n.max[1] as f64, n.max[2] as f64);
            let inner = if n.count > 0 {
                (n.offset..n.offset + n.count).fold(Aabb::EMPTY, |a, s| {
                    a.union(boxes[b.indices[s as usize] as usize])
                })
            } else {
                check(b, i + 1, boxes).union(check(b, n.offset as usize, boxes))
            };
            assert!(mn.cmple(inner.min).all() && mx.cmpge(inner.max).all());
            inner
        }
        check(&bvh, 0, &boxes);
        assert!((round_down(0.1) as f64) <= 0.1 && (round_up(0.1) as f64) >= 0.1);
        assert_eq!(round_down(-0.0), 0.0);
        assert_eq!(round_up(1e300), f32::INFINITY);
    }

    #[test]
    fn identical_centroids_still_build() {
        let boxes = vec![Aabb::new(DVec3::ZERO, DVec3::ONE); 100];
        let bvh = Bvh::build(&boxes);
        assert_eq!(bvh.indices.len(), 100);
        let mut n = 0;
        bvh.any(DVec3::new(0.5, 0.5, -1.0), DVec3::Z, 10.0, |_| {
            n += 1;
            false
        });
        assert_eq!(n, 100);
    }

    #[test]
    fn empty_and_degenerate_inputs() {
        let bvh = Bvh::build(&[]);
        assert!(bvh.is_empty());
        assert!(!bvh.any(DVec3::ZERO, DVec3::X, 1.0, |_| true));
        let bvh = Bvh::build(&[Aabb::EMPTY, Aabb::new(DVec3::ZERO, DVec3::ONE)]);
        assert_eq!(bvh.indices, vec![1]);
    }
}
