//! The exact binned-SAH build: one node at a time over consecutive slots.

use super::*;

/// Build-time state. Slot `s` holds the primitive `idx[s]` and its rounded box `prims[s]`; a node
/// owns a range of slots, and partitioning permutes both arrays together, so that every pass over a
/// node reads consecutive memory.
pub(super) struct Builder<F, const C: u8> {
    /// The caller's rounded boxes, by primitive index (read again only by the rare median split).
    pub(super) round: F,
    pub(super) prims: Vec<Bounds>,
    pub(super) idx: Vec<u32>,
    pub(super) nodes: Vec<Node>,
    /// Empty bins for [`dense_sah`], which leaves them empty.
    pub(super) bins: Box<BinSet>,
}

impl<F: Fn(usize) -> Option<Bounds>, const C: u8> Builder<F, C> {
    pub(super) fn new(round: F, prims: Vec<Bounds>, idx: Vec<u32>) -> Self {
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

    pub(super) fn finish(self) -> (Vec<Node>, Vec<u32>) {
        let Builder { mut nodes, idx, .. } = self;
        nodes.shrink_to_fit();
        (nodes, idx)
    }

    /// The exact build over all of `prims` (centroid bounds `cb`).
    pub(super) fn run(
        round: F,
        prims: Vec<Bounds>,
        idx: Vec<u32>,
        cb: Bounds,
    ) -> (Vec<Node>, Vec<u32>) {
        let n = idx.len();
        let mut b = Self::new(round, prims, idx);
        if n > 0 {
            b.node(0, n, cb, 0);
        }
        b.finish()
    }

    /// The nodes of a sampled top (`top`, whose leaf `l` owns slots `start[l]..start[l + 1]`, with
    /// the counts and centroid bounds `agg[l]`) and of the exact builds below it.
    pub(super) fn run_top(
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
    pub(super) fn emit_top(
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
    pub(super) fn node(&mut self, start: usize, end: usize, cb: Bounds, depth: usize) -> usize {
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
    pub(super) fn fold(&self, start: usize, end: usize) -> Bounds {
        self.prims[start..end]
            .iter()
            .fold(Bounds::EMPTY, |a, p| a.union(*p))
    }

    /// The centroid bounds of slots `start..end`.
    pub(super) fn fold_centroids(&self, start: usize, end: usize) -> Bounds {
        self.prims[start..end]
            .iter()
            .fold(Bounds::EMPTY, |a, p| a.grow(p.centroid::<C>()))
    }

    /// Moves the slots whose centroid falls in a bin below `bin` on `axis` to the front, in the
    /// order of a Lomuto partition (left slots keep their order), and returns the boundary and the
    /// centroid bounds of both sides.
    pub(super) fn partition(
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
    pub(super) fn median(
        &mut self,
        start: usize,
        end: usize,
        cb: &Bounds,
    ) -> (usize, Bounds, Bounds) {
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
    pub(super) fn find_split(&mut self, start: usize, end: usize, cb: &Bounds) -> (Bounds, Split) {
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
pub(super) fn bins3<const NB: usize>(c: Vec3A, lo: Vec3A, scale: Vec3A) -> [usize; 3] {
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
