//! Traversal: closest hit (`closest`) and any hit (`any`), each an explicit-stack walk of the
//! flattened nodes with the nearer child first.

use super::*;

impl Bvh {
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
