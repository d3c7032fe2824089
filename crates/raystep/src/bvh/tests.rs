use super::*;
use crate::test_rng::rng;

/// The bin of centroid coordinate `c` (the reference build's arithmetic).
fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// The build as it was before the optimized one (three passes per node over the primitives,
/// through the index array): the specification of [`Builder::node`], whose trees must be the
/// same bit for bit on inputs of up to `SAMPLED_TOP_MIN` primitives.
fn reference_build(bounds: &[Aabb]) -> (Vec<Node>, Vec<u32>) {
    struct Ref<'a> {
        items: &'a [Bounds],
        nodes: Vec<Node>,
    }
    enum S {
        Leaf,
        Sah(usize, usize, f32, f32),
        Median,
    }
    impl Ref<'_> {
        fn bounds_of(&self, idx: &[u32]) -> (Bounds, Bounds) {
            let (mut nb, mut cb) = (Bounds::EMPTY, Bounds::EMPTY);
            for &i in idx {
                let it = self.items[i as usize];
                nb = nb.union(it);
                cb = cb.grow(it.centroid2());
            }
            (nb, cb)
        }

        fn node(&mut self, idx: &mut [u32], start: usize, nb: Bounds, cb: Bounds, d: usize) {
            let at = self.nodes.len();
            let n = idx.len();
            self.nodes.push(Node {
                min: nb.min.to_array(),
                max: nb.max.to_array(),
                offset: start as u32,
                count: n as u32,
            });
            if n <= 1 {
                return;
            }
            let split = if d < SAH_DEPTH {
                self.find_split(idx, &nb, &cb)
            } else {
                S::Median
            };
            let mid = match split {
                S::Leaf => return,
                S::Sah(axis, bin, lo, scale) => {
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
                S::Median => {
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
            self.node(li, start, lb, lc, d + 1);
            let (rb, rc) = self.bounds_of(ri);
            let right = self.nodes.len();
            self.node(ri, start + mid, rb, rc, d + 1);
            self.nodes[at].offset = right as u32;
            self.nodes[at].count = 0;
        }

        fn find_split(&self, idx: &[u32], nb: &Bounds, cb: &Bounds) -> S {
            let n = idx.len();
            let leaf_or_median = if n <= MAX_LEAF { S::Leaf } else { S::Median };
            let extent = cb.max - cb.min;
            if extent.max_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return leaf_or_median;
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
                let mut right_area = [0.0f32; BINS];
                let mut right_count = [0u32; BINS];
                let (mut acc, mut cnt) = (Bounds::EMPTY, 0);
                for b in (1..BINS).rev() {
                    acc = acc.union(bins[axis][b]);
                    cnt += counts[axis][b];
                    right_area[b] = acc.half_area();
                    right_count[b] = cnt;
                }
                let (mut acc, mut cnt) = (Bounds::EMPTY, 0);
                for b in 0..BINS - 1 {
                    acc = acc.union(bins[axis][b]);
                    cnt += counts[axis][b];
                    if cnt == 0 || right_count[b + 1] == 0 {
                        continue;
                    }
                    let cost = acc.half_area() * cnt as f32
                        + right_area[b + 1] * right_count[b + 1] as f32;
                    if best.is_none_or(|(c, _, _)| cost < c) {
                        best = Some((cost, axis, b + 1));
                    }
                }
            }
            let Some((cost, axis, bin)) = best else {
                return leaf_or_median;
            };
            let area = nb.half_area();
            let split_cost = if area > 0.0 {
                TRAVERSAL_COST + cost / area
            } else {
                TRAVERSAL_COST + cost
            };
            if split_cost < n as f32 || n > MAX_LEAF {
                S::Sah(axis, bin, lo[axis], scale[axis])
            } else {
                S::Leaf
            }
        }
    }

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
    let mut r = Ref {
        items: &items,
        nodes: Vec::new(),
    };
    if !indices.is_empty() {
        let (nb, cb) = r.bounds_of(&indices);
        r.node(&mut indices, 0, nb, cb, 0);
    }
    (r.nodes, indices)
}

/// Whether two trees are the same, bit for bit.
fn same_tree(a: &Bvh, nodes: &[Node], indices: &[u32]) -> bool {
    let bits = |n: &Node| {
        (
            n.min.map(f32::to_bits),
            n.max.map(f32::to_bits),
            n.offset,
            n.count,
        )
    };
    a.indices == indices
        && a.nodes.len() == nodes.len()
        && a.nodes.iter().zip(nodes).all(|(x, y)| bits(x) == bits(y))
}

/// Triangle bounds of an `n x n` heightfield over [-50, 50]^2 (y up), the shape of the
/// benchmark terrain, coordinates rounded to four decimals as written to its files.
fn terrain(n: usize) -> Vec<Aabb> {
    let h = |x: f64, z: f64| {
        3.0 * (0.11 * x + 0.3).sin() * (0.07 * z).cos()
            + 1.5 * (0.23 * x + 0.31 * z).sin()
            + 0.6 * (0.71 * x - 0.53 * z).sin()
    };
    let r = |v: f64| (v * 1e4).round() / 1e4;
    let p = |i: usize, j: usize| {
        let (x, z) = (
            -50.0 + 100.0 * i as f64 / (n - 1) as f64,
            -50.0 + 100.0 * j as f64 / (n - 1) as f64,
        );
        DVec3::new(r(x), r(h(x, z)), r(z))
    };
    let mut out = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            for t in [
                [p(i, j), p(i, j + 1), p(i + 1, j)],
                [p(i + 1, j), p(i, j + 1), p(i + 1, j + 1)],
            ] {
                out.push(t.iter().fold(Aabb::EMPTY, |b, &v| b.grow(v)));
            }
        }
    }
    out
}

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

/// A 16 x 16 grid of unit boxes `[i, i + 1] x [j, j + 1] x [0, 1]` over `[-8, 8]^2`, sharing
/// faces: node boxes then have faces at every integer x and y.
pub(crate) fn grid_boxes() -> Vec<Aabb> {
    (0..256)
        .map(|k| {
            let (i, j) = ((k % 16) as f64 - 8.0, (k / 16) as f64 - 8.0);
            Aabb::new(DVec3::new(i, j, 0.0), DVec3::new(i + 1.0, j + 1.0, 1.0))
        })
        .collect()
}

/// Rays onto the grid's top at `z = 1` from 4 away, through points on shared faces, edges and
/// corners (integer coordinates, halves between), with directions whose zero components put
/// the ray in those faces' planes; the top is first hit at `t = 4` wherever `|x|, |y| <= 8`.
pub(crate) fn boundary_rays() -> Vec<(DVec3, DVec3, Option<f64>)> {
    let mut v = Vec::new();
    for xi in -18..=18 {
        for yi in [-17, -16, -9, -3, 0, 5, 16] {
            let p = DVec3::new(xi as f64 * 0.5, yi as f64 * 0.5, 1.0);
            let on = p.x.abs() <= 8.0 && p.y.abs() <= 8.0;
            for d in [
                DVec3::NEG_Z,
                DVec3::new(-0.0, -0.0, -1.0),
                DVec3::new(0.0, 0.6, -0.8),
                DVec3::new(-0.6, 0.0, -0.8),
            ] {
                let o = p - 4.0 * d;
                // A tilted ray may still meet the grid's side off the top's edge.
                let want = if on { Some(4.0) } else { None };
                if on || d == DVec3::NEG_Z {
                    v.push((o, d, want));
                }
            }
        }
    }
    v
}

#[test]
fn rays_in_the_plane_of_shared_faces_reach_the_boxes() {
    // With a zero direction component and the origin on a node's face plane, the slab test
    // computes 0 * inf = NaN; the node must still be entered (the ray runs in the closed box).
    let boxes = grid_boxes();
    let bvh = Bvh::build(&boxes);
    assert!(bvh.depth() >= 5);
    for (o, d, want) in boundary_rays() {
        let inv = d.recip();
        let mut best: Option<f64> = None;
        bvh.closest(o, d, f64::INFINITY, |p, tmax| {
            let t = boxes[p as usize].hit(o, inv, tmax)?;
            best = Some(best.map_or(t, |b: f64| b.min(t)));
            Some(t)
        });
        let best = best.map(|t| (t * 1e9).round() / 1e9);
        assert_eq!(best, want, "closest from {o} along {d}");
        let found = bvh.any(o, d, f64::INFINITY, |p| {
            boxes[p as usize].hit(o, inv, f64::INFINITY).is_some()
        });
        assert_eq!(found, want.is_some(), "any from {o} along {d}");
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

/// Inputs of the exact build that exercise its paths: random boxes, a terrain (whose
/// coordinates include -0.0), coincident centroids (median splits, leaves of equal boxes),
/// boxes too large for `f32` (infinite rounded bounds), flat boxes, empty and non-finite
/// boxes (left out), and boxes spaced geometrically (the SAH splits one off at a time, down
/// past `SAH_DEPTH`, where median splits take over).
fn exact_inputs() -> Vec<(&'static str, Vec<Aabb>)> {
    let mut r = rng(99);
    let mut mixed: Vec<Aabb> = (0..3000)
        .map(|_| {
            let c = DVec3::new(r(), r(), r()) * 10.0;
            let h = DVec3::new(r(), r(), r()) * r() * r() * 4.0;
            Aabb::new(c - h, c + h)
        })
        .collect();
    mixed.extend(vec![Aabb::new(DVec3::ONE, DVec3::splat(2.0)); 40]);
    mixed.push(Aabb::EMPTY);
    mixed.push(Aabb::new(DVec3::ZERO, DVec3::new(f64::INFINITY, 1.0, 1.0)));
    mixed.push(Aabb::new(DVec3::splat(f64::NAN), DVec3::ONE));
    let huge: Vec<Aabb> = (0..200)
        .map(|i| {
            let c = DVec3::new(i as f64, (i % 7) as f64, 0.0);
            let big = if i % 3 == 0 { 1e39 } else { 0.5 };
            Aabb::new(c - DVec3::new(big, 0.5, 0.5), c + 0.5)
        })
        .collect();
    let flat: Vec<Aabb> = (0..500)
        .map(|i| {
            let c = DVec3::new((i % 25) as f64, (i / 25) as f64, 0.0);
            Aabb::new(c, c + DVec3::new(0.9, 0.9, 0.0))
        })
        .collect();
    let deep: Vec<Aabb> = (-44..36)
        .flat_map(|k| {
            let x = 13f64.powi(k);
            [0.0, 1.0].map(|y| Aabb::new(DVec3::new(x, y, 0.0), DVec3::new(x, y, 0.0)))
        })
        .collect();
    // Bounds of both signed zeros in the same nodes (for the order of folds).
    let signed_zeros: Vec<Aabb> = (0..4000)
        .map(|k| {
            let c = DVec3::new(r(), 0.0, r()) * 10.0;
            let z = |s: bool| if s { -0.0 } else { 0.0 };
            let top = if k % 3 == 0 { z(k % 5 < 2) } else { r() };
            Aabb::new(
                DVec3::new(c.x, z(k % 2 == 0), c.z),
                DVec3::new(c.x + r(), top, c.z + r()),
            )
        })
        .collect();
    let mut dups = vec![Aabb::new(DVec3::ZERO, DVec3::ONE); 300];
    dups.extend(unit_boxes(50));
    vec![
        ("unit boxes", unit_boxes(2000)),
        ("terrain", terrain(60)),
        ("mixed sizes, duplicates, invalid", mixed),
        ("beyond f32", huge),
        ("flat", flat),
        ("deep", deep),
        ("coincident", dups),
        ("one", unit_boxes(1)),
        ("two", unit_boxes(2)),
        ("three", unit_boxes(3)),
        ("signed zeros", signed_zeros),
    ]
}

/// The wide BVH's traversal stack is sized by `MAX_BVH_DEPTH`: no build may go deeper, the
/// deep input (median splits below `SAH_DEPTH`) and a sampled build included.
#[test]
fn no_build_is_deeper_than_max_depth() {
    let mut inputs = exact_inputs();
    inputs.push(("sampled terrain", terrain(200)));
    assert!(inputs.last().unwrap().1.len() > SAMPLED_TOP_MIN);
    for (name, boxes) in inputs {
        let d = Bvh::build(&boxes).depth();
        assert!(d <= MAX_BVH_DEPTH, "{name}: depth {d}");
    }
}

#[test]
fn exact_build_is_the_reference_tree_bit_for_bit() {
    for (name, boxes) in exact_inputs() {
        assert!(boxes.len() <= SAMPLED_TOP_MIN);
        let bvh = Bvh::build(&boxes);
        let (nodes, indices) = reference_build(&boxes);
        assert!(same_tree(&bvh, &nodes, &indices), "{name}");
    }
    let deep = Bvh::build(&exact_inputs()[5].1);
    assert!(
        deep.depth() > SAH_DEPTH,
        "the deep input reaches the median splits"
    );
}

#[test]
fn small_node_evaluations_match_the_binned_sweep() {
    // pair_sah and sparse_sah against dense_sah on the same primitives: the same node bounds
    // (bit for bit) and the same best candidate (cost bits, axis, plane).
    let mut r = rng(5);
    for case in 0..4000 {
        let n = 2 + case % (SMALL - 1);
        let grid = [1.0, 4.0, 1e3][case % 3];
        let prims: Vec<Bounds> = (0..n)
            .map(|_| {
                let c = DVec3::new(r(), r(), r()) * grid;
                let c = c.round() / grid * 10.0;
                let h = DVec3::new(r(), r(), r()) * 2.0;
                round_box(&Aabb::new(c - h, c + h))
            })
            .collect();
        let cb = prims
            .iter()
            .fold(Bounds::EMPTY, |a, p| a.grow(p.centroid2()));
        let extent = cb.max - cb.min;
        if extent.max_element() <= 0.0 {
            continue;
        }
        let scale = Vec3A::select(
            extent.cmpgt(Vec3A::ZERO),
            Vec3A::splat(BINS as f32) / extent,
            Vec3A::ZERO,
        );
        let mut bins = BinSet::EMPTY;
        let dense = dense_sah::<HALVES, BINS>(&mut bins, &prims, cb.min, scale, extent);
        let small = if n == 2 {
            pair_sah(prims[0], prims[1], extent)
        } else {
            sparse_sah::<HALVES>(&prims, cb.min, scale, extent)
        };
        let key = |(b, best): (Bounds, Best)| {
            (
                b.min.to_array().map(f32::to_bits),
                b.max.to_array().map(f32::to_bits),
                best.map(|(c, a, p)| (c.to_bits(), a, p)),
            )
        };
        assert_eq!(key(small), key(dense), "case {case}");
    }
}

#[test]
fn fast_rounding_and_binning_match_their_definitions() {
    let mut r = rng(17);
    let mut xs = vec![
        0.0,
        -0.0,
        1e-50,
        -1e-50,
        1e-40,
        -1e-40,
        f32::MAX as f64,
        -(f32::MAX as f64),
        f32::MAX as f64 * (1.0 + 1e-12),
        1e39,
        -1e39,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.1,
        -0.1,
        1.0,
        -1.0,
        f32::MIN_POSITIVE as f64,
    ];
    xs.extend((0..20000).map(|_| (r() - 0.5) * 10f64.powi((r() * 80.0) as i32 - 40)));
    for &x in &xs {
        let (a, b) = (round_down_fast(x), round_down(x));
        assert_eq!(a.to_bits(), b.to_bits(), "{x:e}");
        assert!((a as f64) <= x || x.is_nan());
        let (a, b) = (round_up_fast(x), round_up(x));
        assert_eq!(a.to_bits(), b.to_bits(), "{x:e}");
        assert!((a as f64) >= x || x.is_nan());
        if !x.is_nan() {
            let p = round_point(DVec3::new(x, -x, x * 0.3));
            let want = round_box(&Aabb::new(
                DVec3::new(x, -x, x * 0.3),
                DVec3::new(x, -x, x * 0.3),
            ));
            assert_eq!(
                p.min.to_array().map(f32::to_bits),
                want.min.to_array().map(f32::to_bits),
                "{x:e}"
            );
            assert_eq!(
                p.max.to_array().map(f32::to_bits),
                want.max.to_array().map(f32::to_bits),
                "{x:e}"
            );
        }
    }
    // SUM centroids are HALVES centroids where `sum_centroids` allows them: magnitudes from
    // 2^-100 to 2^100 (and their ends), both signs, zeros of both signs.
    let mut coords = vec![
        0.0,
        -0.0,
        2f64.powi(-100),
        -(2f64.powi(100)),
        2f64.powi(100),
    ];
    coords.extend((0..4000).map(|_| {
        let x = (1.0 + r()) * 2f64.powi((r() * 200.0) as i32 - 100);
        if r() < 0.5 { -x } else { x }
    }));
    for (k, &a) in coords.iter().enumerate() {
        for &b in &coords[k.saturating_sub(40)..k + 1] {
            assert!(sum_centroids(a) && sum_centroids(b));
            // Rounded as the build rounds them, in either order.
            let (p, q) = (round_point(DVec3::splat(a)), round_point(DVec3::splat(b)));
            for (lo, hi) in [(p.min, q.max), (q.min, p.max), (p.min, p.max)] {
                let bx = Bounds { min: lo, max: hi };
                let (sum, halves) = (bx.centroid::<SUM>(), bx.centroid::<HALVES>());
                assert_eq!(sum.x.to_bits(), halves.x.to_bits(), "{a:e} {b:e}");
            }
        }
    }
    assert!(!sum_centroids(2f64.powi(-101)) && !sum_centroids(2f64.powi(101)));
    // bins3 is bin_of on each lane, for centroids above `lo`, including overflowing scales.
    for k in 0..20000 {
        let lo = Vec3A::new(r() as f32, -(r() as f32), 0.0) * 100.0;
        let c = lo + Vec3A::new(r() as f32, r() as f32, r() as f32) * [1e-3, 1.0, 1e3][k % 3];
        let extent = Vec3A::new(r() as f32, r() as f32, 1e-44) * 50.0;
        let scale = Vec3A::splat(BINS as f32) / extent;
        let scale = if k % 5 == 0 {
            Vec3A::new(f32::INFINITY, 0.0, scale.z)
        } else {
            scale
        };
        let want = [0, 1, 2].map(|a| bin_of(c[a], lo[a], scale[a]));
        assert_eq!(bins3::<BINS>(c, lo, scale), want, "{c} {lo} {scale}");
        assert_eq!(
            bins3::<BINS>(lo, lo, scale),
            [0, 1, 2].map(|a| bin_of(lo[a], lo[a], scale[a]))
        );
    }
}

#[test]
fn the_sorting_network_sorts() {
    for code in 0..6u32.pow(4) {
        let mut key = [u8::MAX; SMALL];
        for (i, k) in key.iter_mut().enumerate() {
            *k = (code / 6u32.pow(i as u32) % 6) as u8;
        }
        let mut want = key;
        want.sort_unstable();
        sort_network(&mut key, &SORT4);
        assert_eq!(key, want);
    }
}

/// Every slot in exactly one leaf, in order; every node's box contains its children's boxes and
/// its primitives' rounded boxes; the depth fits the traversal stack.
fn check_structure(bvh: &Bvh, boxes: &[Aabb]) {
    let n = bvh.indices.len();
    let mut seen = bvh.indices.clone();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), n, "each primitive once");
    fn walk(b: &Bvh, i: usize, boxes: &[Aabb], next_slot: &mut u32) -> Bounds {
        let nd = &b.nodes[i];
        let inner = if nd.count > 0 {
            assert_eq!(nd.offset, *next_slot, "leaves cover the slots in order");
            *next_slot += nd.count;
            (nd.offset..nd.offset + nd.count).fold(Bounds::EMPTY, |a, s| {
                a.union(round_box(&boxes[b.indices[s as usize] as usize]))
            })
        } else {
            assert!(nd.offset as usize > i + 1);
            let l = walk(b, i + 1, boxes, next_slot);
            l.union(walk(b, nd.offset as usize, boxes, next_slot))
        };
        let (mn, mx) = (Vec3A::from_array(nd.min), Vec3A::from_array(nd.max));
        assert!(
            mn.cmple(inner.min).all() && mx.cmpge(inner.max).all(),
            "node {i}"
        );
        inner
    }
    let mut next = 0;
    walk(bvh, 0, boxes, &mut next);
    assert_eq!(next as usize, n);
    assert!(bvh.depth() < STACK);
}

#[test]
fn exact_trees_are_well_formed() {
    for (_, boxes) in exact_inputs() {
        let bvh = Bvh::build(&boxes);
        // Only valid boxes (finite, not empty) are kept.
        let valid = boxes
            .iter()
            .filter(|b| !b.is_empty() && b.min.is_finite() && b.max.is_finite())
            .count();
        assert_eq!(bvh.indices.len(), valid);
        check_structure(&bvh, &boxes);
    }
}

#[test]
fn sampled_build_keeps_every_primitive_and_contains_it() {
    let boxes = unit_boxes(SAMPLED_TOP_MIN + 4321);
    let bvh = Bvh::build(&boxes);
    assert_eq!(bvh.indices.len(), boxes.len());
    check_structure(&bvh, &boxes);
    let terrain = terrain(200);
    assert!(terrain.len() > SAMPLED_TOP_MIN);
    check_structure(&Bvh::build(&terrain), &terrain);
    // Coincident centroids: the sample cannot split, the exact build takes all.
    let same = vec![Aabb::new(DVec3::ZERO, DVec3::ONE); SAMPLED_TOP_MIN + 10];
    let bvh = Bvh::build(&same);
    check_structure(&bvh, &same);
    let (nodes, indices) = reference_build(&same);
    assert!(same_tree(&bvh, &nodes, &indices));
}

#[test]
fn sampled_build_is_as_good_by_the_sah() {
    // A 100k-triangle terrain and the 100k random boxes of benches/accel.rs. Splits chosen on a
    // sample are not always the exact build's: measured, the SAH cost moves by a few 1e-4 either
    // way (here -0.017 % on the boxes, +0.028 % on the terrain), so this allows 0.1 %.
    let mut r = rng(0x2545F4914F6CDD1D);
    let boxes: Vec<Aabb> = (0..100_000)
        .map(|_| {
            let p = DVec3::new(r(), r(), r()) * 100.0;
            Aabb::new(p, p + DVec3::splat(0.3))
        })
        .collect();
    for (name, input) in [("terrain", terrain(224)), ("boxes", boxes)] {
        assert!(input.len() > SAMPLED_TOP_MIN);
        let new = sah_cost(&Bvh::build(&input).nodes);
        let old = sah_cost(&reference_build(&input).0);
        assert!(
            new <= old * 1.001,
            "{name}: SAH cost {new}, the exact build's {old}"
        );
    }
}

/// The bits of a tree, for comparing builds.
fn tree_bits(b: &Bvh) -> Vec<([u32; 3], [u32; 3], u32, u32)> {
    b.nodes
        .iter()
        .map(|n| {
            (
                n.min.map(f32::to_bits),
                n.max.map(f32::to_bits),
                n.offset,
                n.count,
            )
        })
        .collect()
}

#[test]
fn triangle_builds_are_the_box_builds() {
    // Small (exact) and large (sampled) meshes: with an infinite vertex (its triangles are
    // left out; the vertices are not rounded alone), with heights of both signed zeros among
    // others (rounded alone), and with a tiny height as well (not rounded alone).
    for n in [40, 200] {
        for case in ["infinite vertex", "signed zeros", "tiny"] {
            let mut r = rng(n as u64);
            let mut pos: Vec<DVec3> = (0..n * n)
                .map(|k| {
                    let y = match (case, k % 5) {
                        ("infinite vertex", _) | (_, 0 | 1) => r() * 3.0 - 1.5,
                        (_, 2 | 3) => 0.0,
                        _ => -0.0,
                    };
                    DVec3::new((k % n) as f64, y, (k / n) as f64)
                })
                .collect();
            match case {
                "infinite vertex" => pos[7] = DVec3::new(f64::INFINITY, 0.0, 0.0),
                "tiny" => pos[n + 3].y = 1e-300,
                _ => {}
            }
            assert_eq!(rounded_vertices(&pos).is_some(), case == "signed zeros");
            let tris: Vec<[u32; 3]> = (0..(n - 1) * (n - 1))
                .flat_map(|k| {
                    let a = (k / (n - 1) * n + k % (n - 1)) as u32;
                    let n = n as u32;
                    [[a, a + n, a + 1], [a + 1, a + n, a + n + 1]]
                })
                .collect();
            let boxes: Vec<Aabb> = tris.iter().map(|&t| triangle_box(&pos, t)).collect();
            let (a, b) = (Bvh::build_triangles(&pos, &tris), Bvh::build(&boxes));
            assert_eq!(a.indices, b.indices, "{n} {case}");
            assert_eq!(tree_bits(&a), tree_bits(&b), "{n} {case}");
            let left_out = if case == "infinite vertex" { 3 } else { 0 };
            assert_eq!(a.indices.len(), tris.len() - left_out, "{n} {case}");
            check_structure(&a, &boxes);
        }
    }
}

#[test]
fn sampled_build_leaves_out_invalid_boxes() {
    // Invalid boxes everywhere, also in the sample (every fourth input), and so many that only
    // few valid ones remain: then the build is the exact one.
    let mut boxes = unit_boxes(SAMPLED_TOP_MIN + 25_000);
    for (k, b) in boxes.iter_mut().enumerate() {
        if k % 7 == 0 {
            *b = Aabb::EMPTY;
        } else if k % 11 == 0 {
            *b = Aabb::new(DVec3::splat(f64::NAN), DVec3::ONE);
        }
    }
    let valid = boxes.iter().filter(|b| valid(b)).count();
    assert!(valid > SAMPLED_TOP_MIN);
    let bvh = Bvh::build(&boxes);
    assert_eq!(bvh.indices.len(), valid);
    check_structure(&bvh, &boxes);
    for b in boxes.iter_mut().skip(SAMPLED_TOP_MIN / 2) {
        *b = Aabb::EMPTY;
    }
    let bvh = Bvh::build(&boxes);
    let (nodes, indices) = reference_build(&boxes);
    assert!(same_tree(&bvh, &nodes, &indices));
    // Nothing valid at all.
    assert!(Bvh::build(&vec![Aabb::EMPTY; SAMPLED_TOP_MIN + 1]).is_empty());
}

#[test]
fn sampled_tree_traversals_match_brute_force() {
    let boxes = unit_boxes(SAMPLED_TOP_MIN + 1000);
    let bvh = Bvh::build(&boxes);
    for k in 0..60 {
        let o = DVec3::new(
            -10.0,
            (k % 10) as f64 * 10.0 + 0.3,
            (k / 10) as f64 * 15.0 + 0.7,
        );
        let d = DVec3::new(1.0, 0.03 * ((k % 7) as f64 - 3.0), 0.01).normalize();
        let inv = d.recip();
        let mut best: Option<f64> = None;
        bvh.closest(o, d, f64::INFINITY, |p, tmax| {
            let t = boxes[p as usize].hit(o, inv, tmax)?;
            if best.is_none_or(|bt| t < bt) {
                best = Some(t);
            }
            Some(t)
        });
        let want = brute(&boxes, o, d);
        assert_eq!(best, want.map(|b| b.1), "ray {k}");
        let found = bvh.any(o, d, f64::INFINITY, |p| {
            boxes[p as usize].hit(o, inv, f64::INFINITY).is_some()
        });
        assert_eq!(found, want.is_some(), "ray {k}");
    }
}

/// The routing threshold is the binned test it replaces, on every kind of coordinate.
#[test]
fn threshold_is_the_binned_test() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let specials = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        f32::MAX,
        -f32::MAX,
        1e-40,
        -1e-40,
        3.5,
    ];
    for _ in 0..2000 {
        let r = next();
        let lo = f32::from_bits(r as u32 & 0x7fff_ffff | (r as u32 & 1) << 31) % 1e4;
        let extent = (((r >> 32) as u32 % 1_000_000) as f32 + 1.0) * 1e-3;
        let scale = [16.0 / extent, f32::INFINITY, 1e30][(r >> 60) as usize % 3];
        let limit = ((r >> 40) % 15 + 1) as f32;
        let t = threshold(lo, scale, limit);
        let near = |x: f32| [x, x.next_up(), x.next_down()];
        let mut xs: Vec<f32> = specials.to_vec();
        xs.extend(near(t).iter().filter(|v| v.is_finite()));
        xs.extend(near(lo + limit / scale));
        xs.extend(near(lo));
        for _ in 0..8 {
            xs.push(lo + (next() % 2000) as f32 * extent / 1000.0 - extent / 2.0);
        }
        for x in xs.into_iter().filter(|x| x.is_finite()) {
            assert_eq!(
                x >= t,
                (x - lo) * scale >= limit,
                "{lo} {scale} {limit} {x}"
            );
        }
    }
}
