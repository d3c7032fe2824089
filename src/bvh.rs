//! A bounding volume hierarchy: binned-SAH build, flattened nodes, explicit-stack traversal.
//!
//! One type serves both levels: a BVH over a mesh's triangles (bottom level, object space) and a BVH
//! over the scene's objects by their world bounds (top level; rays enter each object by its inverse
//! matrix). The BVH knows only boxes: the caller's closure intersects the primitives of a leaf, so
//! closest-hit (`closest`) and any-hit (`any`) traversals share the tree but not their logic.

use glam::DVec3;

use crate::geometry::Aabb;

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
/// Cost of one box test relative to one primitive test, for the SAH.
const TRAVERSAL_COST: f64 = 1.0;
/// Below this depth the build stops using the SAH and splits at the median, which halves the count:
/// the tree's depth is then at most `SAH_DEPTH + 32`, and traversal stacks of `STACK` entries suffice.
const SAH_DEPTH: usize = 48;
const STACK: usize = SAH_DEPTH + 40;

/// A flattened node. For an interior node the left child is the next node in the array and
/// `offset` is the right child; for a leaf `offset` is the first primitive and `count > 0`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    offset: u32,
    count: u32,
}

#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Primitive indices in leaf order.
    indices: Vec<u32>,
}

struct BuildItem {
    bounds: Aabb,
    centroid: DVec3,
}

impl Bvh {
    /// Builds over primitives with the given bounds. Primitives with empty or non-finite bounds are
    /// left out (they can never be hit).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let items: Vec<BuildItem> = bounds
            .iter()
            .map(|b| BuildItem { bounds: *b, centroid: b.centroid() })
            .collect();
        let mut indices: Vec<u32> = (0..bounds.len() as u32)
            .filter(|&i| {
                let b = &bounds[i as usize];
                !b.is_empty() && b.min.is_finite() && b.max.is_finite()
            })
            .collect();
        let mut bvh = Bvh { nodes: Vec::with_capacity(2 * indices.len() / MAX_LEAF + 1), indices: Vec::new() };
        if !indices.is_empty() {
            let n = indices.len();
            bvh.build_node(&items, &mut indices, 0, n, 0);
        }
        bvh.indices = indices;
        bvh
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes used by nodes and indices.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.indices.len() * 4
    }

    /// The bounds of everything in the tree.
    pub fn bounds(&self) -> Aabb {
        self.nodes.first().map_or(Aabb::EMPTY, |n| n.bounds)
    }

    fn build_node(&mut self, items: &[BuildItem], idx: &mut [u32], start: usize, end: usize, depth: usize) -> usize {
        let node_index = self.nodes.len();
        let slice = &mut idx[start..end];
        let mut bounds = Aabb::EMPTY;
        let mut cbounds = Aabb::EMPTY;
        for &i in slice.iter() {
            bounds = bounds.union(items[i as usize].bounds);
            cbounds = cbounds.grow(items[i as usize].centroid);
        }
        self.nodes.push(Node { bounds, offset: start as u32, count: (end - start) as u32 });
        let n = end - start;
        if n <= 1 {
            return node_index;
        }
        let split = if depth < SAH_DEPTH { self.find_split(items, slice, &bounds, &cbounds) } else { None };
        let mid = match split {
            Some((axis, pos)) => {
                let mut left = 0;
                for k in 0..slice.len() {
                    if items[slice[k] as usize].centroid[axis] < pos {
                        slice.swap(k, left);
                        left += 1;
                    }
                }
                if left == 0 || left == n {
                    if n <= MAX_LEAF {
                        return node_index;
                    }
                    n / 2
                } else {
                    left
                }
            }
            None if n <= MAX_LEAF => return node_index,
            None => {
                // No useful split by SAH, but too many primitives for a leaf: median split on the
                // widest centroid axis.
                let axis = widest_axis(&cbounds);
                slice.sort_unstable_by(|a, b| {
                    items[*a as usize].centroid[axis].total_cmp(&items[*b as usize].centroid[axis])
                });
                n / 2
            }
        };
        self.build_node(items, idx, start, start + mid, depth + 1);
        let right = self.build_node(items, idx, start + mid, end, depth + 1);
        self.nodes[node_index].offset = right as u32;
        self.nodes[node_index].count = 0;
        node_index
    }

    /// Binned SAH: the best (axis, position) or `None` if a leaf is cheaper.
    fn find_split(&self, items: &[BuildItem], slice: &[u32], bounds: &Aabb, cb: &Aabb) -> Option<(usize, f64)> {
        let n = slice.len();
        let leaf_cost = n as f64;
        let mut best: Option<(f64, usize, f64)> = None;
        for axis in 0..3 {
            let (lo, hi) = (cb.min[axis], cb.max[axis]);
            if hi.is_nan() || lo.is_nan() || hi <= lo {
                continue;
            }
            let scale = BINS as f64 / (hi - lo);
            let mut bin_bounds = [Aabb::EMPTY; BINS];
            let mut bin_count = [0usize; BINS];
            for &i in slice {
                let it = &items[i as usize];
                let b = (((it.centroid[axis] - lo) * scale) as usize).min(BINS - 1);
                bin_bounds[b] = bin_bounds[b].union(it.bounds);
                bin_count[b] += 1;
            }
            // Sweep from the right to get suffix areas/counts.
            let mut right_area = [0.0; BINS];
            let mut right_count = [0usize; BINS];
            let mut acc = Aabb::EMPTY;
            let mut cnt = 0;
            for b in (1..BINS).rev() {
                acc = acc.union(bin_bounds[b]);
                cnt += bin_count[b];
                right_area[b] = acc.half_area();
                right_count[b] = cnt;
            }
            let mut acc = Aabb::EMPTY;
            let mut cnt = 0;
            for b in 0..BINS - 1 {
                acc = acc.union(bin_bounds[b]);
                cnt += bin_count[b];
                if cnt == 0 || right_count[b + 1] == 0 {
                    continue;
                }
                let cost = acc.half_area() * cnt as f64 + right_area[b + 1] * right_count[b + 1] as f64;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, lo + (b + 1) as f64 / scale));
                }
            }
        }
        let (cost, axis, pos) = best?;
        let area = bounds.half_area();
        let split_cost = if area > 0.0 { TRAVERSAL_COST + cost / area } else { TRAVERSAL_COST + cost };
        (split_cost < leaf_cost || n > MAX_LEAF).then_some((axis, pos))
    }

    /// Closest-hit traversal. `hit(prim, t_max)` intersects one primitive and returns its distance if
    /// it is nearer than `t_max`; the traversal shrinks `t_max` as hits are found and visits the
    /// nearer child first.
    #[inline]
    pub fn closest(&self, origin: DVec3, dir: DVec3, mut t_max: f64, mut hit: impl FnMut(u32, f64) -> Option<f64>) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = dir.recip();
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        if self.nodes[0].bounds.hit(origin, inv, t_max).is_none() {
            return;
        }
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                for &p in &self.indices[n.offset as usize..(n.offset + n.count) as usize] {
                    if let Some(t) = hit(p, t_max) {
                        t_max = t_max.min(t);
                    }
                }
            } else {
                let (l, r) = (node + 1, n.offset as usize);
                let tl = self.nodes[l].bounds.hit(origin, inv, t_max);
                let tr = self.nodes[r].bounds.hit(origin, inv, t_max);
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
                if self.nodes[cand].bounds.hit(origin, inv, t_max).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: calls `visit(prim)` for every primitive whose leaf the ray reaches within
    /// `t_max`, until `visit` returns `true` (stop).
    #[inline]
    pub fn any(&self, origin: DVec3, dir: DVec3, t_max: f64, mut visit: impl FnMut(u32) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let inv = dir.recip();
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        stack[sp] = 0;
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let node = stack[sp] as usize;
            let n = &self.nodes[node];
            if n.bounds.hit(origin, inv, t_max).is_none() {
                continue;
            }
            if n.count > 0 {
                for &p in &self.indices[n.offset as usize..(n.offset + n.count) as usize] {
                    if visit(p) {
                        return true;
                    }
                }
            } else {
                stack[sp] = n.offset;
                stack[sp + 1] = (node + 1) as u32;
                sp += 2;
            }
        }
        false
    }

    /// Depth of the tree (for tests and statistics).
    pub fn depth(&self) -> usize {
        fn go(b: &Bvh, i: usize) -> usize {
            let n = &b.nodes[i];
            if n.count > 0 { 1 } else { 1 + go(b, i + 1).max(go(b, n.offset as usize)) }
        }
        if self.nodes.is_empty() { 0 } else { go(self, 0) }
    }
}

fn widest_axis(b: &Aabb) -> usize {
    let e = b.max - b.min;
    if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    }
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
            let o = DVec3::new(-10.0, (k % 20) as f64 * 5.0 + 0.3, (k / 20) as f64 * 10.0 + 0.7);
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
            assert_eq!(best.map(|b| b.1), brute(&boxes, o, d).map(|b| b.1), "ray {k}");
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
            let found = bvh.any(o, d, f64::INFINITY, |p| boxes[p as usize].hit(o, inv, f64::INFINITY).is_some());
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
