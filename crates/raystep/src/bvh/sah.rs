//! The surface area heuristic: binning, the sweeps over bins and the choice of a split.

use super::*;

/// Nodes of at most this many primitives are evaluated by [`sparse_sah`].
pub(super) const SMALL: usize = 4;
/// A slot in a sorting key of [`sparse_sah`] (`bin << 3 | slot`): masked, it indexes the padded
/// array of `SMALL` primitives without a bounds check.
pub(super) const SLOT_MASK: u8 = (SMALL - 1) as u8;
const _: () = assert!(SMALL.is_power_of_two() && SMALL <= 8);
/// Nodes of at least this many primitives bin into two sets of bins (even and odd slots), which
/// halves the chains of dependent updates when neighbouring primitives share a bin.
pub(super) const TWO_SETS: usize = 64;

pub(super) type Best = Option<(f32, usize, usize)>;

/// Bins on three axes (16 per axis so that a 4-bit index needs no bounds check; `BINS` are used).
#[derive(Clone, Copy)]
pub(super) struct BinSet {
    pub(super) bounds: [[Bounds; 16]; 3],
    pub(super) counts: [[u32; 16]; 3],
}

impl BinSet {
    pub(super) const EMPTY: BinSet = BinSet {
        bounds: [[Bounds::EMPTY; 16]; 3],
        counts: [[0; 16]; 3],
    };

    #[inline(always)]
    pub(super) fn add(&mut self, it: Bounds, b: [usize; 3]) {
        for (axis, &b) in b.iter().enumerate() {
            let b = b & 15;
            self.bounds[axis][b] = self.bounds[axis][b].union(it);
            self.counts[axis][b] += 1;
        }
    }

    /// Empties the first `NB` bins of each axis (the only ones [`bins3`] among `NB` fills).
    #[inline(always)]
    pub(super) fn clear<const NB: usize>(&mut self) {
        for axis in 0..3 {
            self.bounds[axis][..NB].fill(Bounds::EMPTY);
            self.counts[axis][..NB].fill(0);
        }
    }

    pub(super) fn merge<const NB: usize>(&mut self, o: &BinSet) {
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
pub(super) fn dense_sah<const C: u8, const NB: usize>(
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
pub(super) fn pair_sah(a: Bounds, b: Bounds, extent: Vec3A) -> (Bounds, Best) {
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
pub(super) fn sparse_sah<const C: u8>(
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
pub(super) fn sparse_n<const C: u8, const N: usize>(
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
pub(super) const SORT4: [(u8, u8); 5] = [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)];

#[inline(always)]
pub(super) fn sort_network<const N: usize>(key: &mut [u8; SMALL], pairs: &[(u8, u8); N]) {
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
pub(super) fn sweep(
    bins: &[Bounds; 16],
    counts: &[u32; 16],
    mask: u32,
    axis: usize,
    best: &mut Best,
) {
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
pub(super) fn decide(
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

pub(super) enum Split {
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
pub(super) fn sah_cost(nodes: &[Node]) -> f64 {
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
