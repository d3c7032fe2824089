//! The sampled build of large inputs: upper levels split on a sample, leaves built exactly.

use super::*;

/// The build of a large input ([`Bvh::build_with`] of more than `SAMPLED_TOP_MIN` primitives):
/// the splits of its upper levels are chosen by the binned SAH run on every `SAMPLE_STRIDE`-th
/// primitive only (a tree over the sample, [`sample_tree`], down to nodes of about `SAMPLED_LEAF`
/// primitives). The input is read once, into rounded boxes in input order, from which the sample is
/// taken; then every primitive is routed down that tree, and in a second pass written, in input
/// order, to the range of its leaf; each leaf range is then built exactly by [`Builder::node`], and
/// the upper nodes' bounds are the unions of their leaves' bounds. The sample and every primitive
/// take the same side of each plane (the same test on the same centroid), so no leaf is empty.
/// `None` when few enough primitives are valid for the exact build.
pub(super) fn sampled_build<const FINITE: u8>(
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
pub(super) struct TopTree<'a> {
    pub(super) nodes: &'a mut Vec<TopNode>,
    /// Each node's leaf number (depth-first, counted in `leaves`; `u32::MAX` for planes).
    pub(super) leaf_id: &'a mut Vec<u32>,
    pub(super) leaves: &'a mut usize,
    /// Each leaf's cell (by leaf number): a centroid `c` reaches leaf `l` exactly when
    /// `c >= cells[l].min && c < cells[l].max` on every axis. A walk sends `c` right at a plane
    /// when `c[axis] >= thr`, else left (`c < thr`, as centroids are not NaN), so the path to a leaf
    /// is the intersection of those half-lines: `min` is the largest threshold of a right turn on
    /// each axis, `max` the smallest of a left turn.
    pub(super) cells: &'a mut Vec<Bounds>,
    /// Room for the strided subsample of a large node.
    pub(super) scratch: &'a mut Vec<Bounds>,
}

/// The tree over the sample `s` (centroid bounds `cb`, depth `depth`), in `out`. Nodes of more than
/// `TOP_BIN_MAX` sampled primitives choose their plane on an evenly strided subsample of at most
/// that many (and partition all of them). `cell` is the node's cell ([`TopTree::cells`]). Returns
/// the root's index. `C` as in [`Bounds::centroid`].
pub(super) fn sample_tree<const C: u8>(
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

/// Inputs of more primitives than this choose their upper levels' splits on a sample
/// ([`Builder::sampled_top`]); smaller ones are built exactly, split by split.
pub(super) const SAMPLED_TOP_MIN: usize = 1 << 16;
/// Every this many-th primitive is in the sample.
pub(super) const SAMPLE_STRIDE: usize = 4;
/// Bins of the sampled levels (at most 16, the size of a [`BinSet`]).
pub(super) const TOP_BINS: usize = 16;
/// The sampled levels stop at nodes of about this many primitives.
pub(super) const SAMPLED_LEAF: usize = 512;
/// ... or at this depth.
pub(super) const SAMPLED_DEPTH: usize = 24;
/// Nodes of the sampled tree bin at most this many of their sampled primitives.
pub(super) const TOP_BIN_MAX: usize = 4096;

/// A node of the sampled upper tree: a plane, which sends a centroid `c` to `next[1]` when
/// `c[axis] >= thr`, else to `next[0]`; a leaf leads to itself. `thr` is the [`threshold`] of the
/// binned test `(c[axis] - lo) * scale >= bin` (that of [`Builder::partition`]), so the split is
/// the one the bins chose, at the cost of one comparison per level when routing.
#[derive(Clone, Copy)]
pub(super) struct TopNode {
    pub(super) thr: f32,
    pub(super) axis: u32,
    pub(super) next: [u32; 2],
}

/// The smallest `f32` `x` for which `(x - lo) * scale >= limit` holds (`-inf` if every finite `x`
/// passes, `+inf` if none does), so that `x >= threshold(..)` is that test for every finite `x` and
/// for NaN. The test is monotone in `x` (both roundings are, and `scale > 0`), so a binary search
/// over the `f32`s in order finds it.
pub(super) fn threshold(lo: f32, scale: f32, limit: f32) -> f32 {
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
