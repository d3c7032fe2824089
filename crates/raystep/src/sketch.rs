//! A scene and one pixel's ray tree seen from outside, as 2D line drawings: the stepper's scene
//! view draws them (top, side and front orthographic views, and the camera's own perspective),
//! and its preview marks where the tree's hit points lie in the picture.
//!
//! Outlines are exact for what the format has: every primitive is convex (a mesh is drawn as its
//! convex hull), and the projection of a convex body, orthographic or perspective, is the convex
//! hull of the projections of its boundary. So each shape gives loops of points on its boundary
//! in object space (a sphere its parallels, a box its faces, a cylinder its rims), the object's
//! transform takes them to the world, the view projects them, and a 2D convex hull is the
//! outline: a scaled sphere becomes the right ellipse, a rotated box the right hexagon. In the
//! camera view, loop segments are first cut at a near plane, so that what lies behind the eye
//! (a floor under the camera) is cut off rather than folded over.

use glam::{DVec2, DVec3};

use crate::camera::Camera;
use crate::geometry::Ray;
use crate::scene::{Light, Object, Shape};
use crate::trace::RayKind;
use crate::tree::PixelTree;
use crate::world::World;

/// Where the scene is seen from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// Looking down the y axis: x to the right, z downward.
    Top,
    /// Looking along the x axis: z to the right, y up.
    Side,
    /// Looking along the z axis: x to the right, y up.
    Front,
    /// The scene camera's perspective: the image plane at distance 1, its frame drawn.
    Camera,
}

impl Projection {
    /// The view's name with its axes, as the pane title shows it.
    pub fn title(self) -> &'static str {
        match self {
            Projection::Top => "top (x →, z ↓)",
            Projection::Side => "side (z →, y ↑)",
            Projection::Front => "front (x →, y ↑)",
            Projection::Camera => "camera view",
        }
    }
}

/// Points closer to the eye than this (along the view direction) are cut in the camera view.
const NEAR: f64 = 1e-3;

/// Projects world points for one view.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    /// How world points are projected.
    pub projection: Projection,
    camera: Camera,
}

impl Projector {
    /// A projector of `camera`'s view by `projection`.
    pub fn new(projection: Projection, camera: Camera) -> Projector {
        Projector { projection, camera }
    }

    fn camera_depth(&self, p: DVec3) -> f64 {
        (p - self.camera.eye).dot(self.camera.look)
    }

    /// The 2D point of `p` (y up), or `None` for a point at or behind the camera's near plane.
    pub fn point(&self, p: DVec3) -> Option<DVec2> {
        match self.projection {
            Projection::Top => Some(DVec2::new(p.x, -p.z)),
            Projection::Side => Some(DVec2::new(p.z, p.y)),
            Projection::Front => Some(DVec2::new(p.x, p.y)),
            Projection::Camera => {
                let d = p - self.camera.eye;
                let z = d.dot(self.camera.look);
                // Half the near distance: a segment cut at the near plane keeps its end.
                if z < NEAR / 2.0 {
                    return None;
                }
                let (u, v) = (self.camera.u.normalize(), self.camera.v.normalize());
                Some(DVec2::new(d.dot(u) / z, d.dot(v) / z))
            }
        }
    }

    /// The segment `a`-`b` projected; in the camera view, cut at the near plane (`None` when it
    /// lies wholly behind it).
    pub fn segment(&self, a: DVec3, b: DVec3) -> Option<(DVec2, DVec2)> {
        if self.projection != Projection::Camera {
            return Some((self.point(a)?, self.point(b)?));
        }
        let (za, zb) = (self.camera_depth(a), self.camera_depth(b));
        if za < NEAR && zb < NEAR {
            return None;
        }
        let cut = |from: DVec3, zf: f64, to: DVec3, zt: f64| {
            from + (to - from) * ((NEAR - zf) / (zt - zf))
        };
        let a2 = if za < NEAR { cut(a, za, b, zb) } else { a };
        let b2 = if zb < NEAR { cut(b, zb, a, za) } else { b };
        Some((self.point(a2)?, self.point(b2)?))
    }

    /// The image frame in the camera view (the image plane at distance 1): `(min, max)`.
    pub fn frame(&self) -> Option<(DVec2, DVec2)> {
        (self.projection == Projection::Camera).then(|| {
            let h = DVec2::new(self.camera.u.length(), self.camera.v.length()) / 2.0;
            (-h, h)
        })
    }
}

/// Loops of points on a shape's boundary, in object space.
fn boundary_loops(shape: &Shape) -> Vec<Vec<DVec3>> {
    let circle = |z: f64, r: f64, n: usize| -> Vec<DVec3> {
        (0..n)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / n as f64;
                DVec3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect()
    };
    match shape {
        Shape::Sphere => {
            // Parallels and meridians: the hull of their projections is the ellipse to within
            // a fraction of a percent.
            let mut loops: Vec<Vec<DVec3>> = (1..12)
                .map(|k| {
                    let th = k as f64 * std::f64::consts::PI / 12.0;
                    circle(th.cos(), th.sin(), 48)
                })
                .collect();
            for k in 0..12 {
                let ph = k as f64 * std::f64::consts::PI / 12.0;
                loops.push(
                    (0..48)
                        .map(|j| {
                            let a = j as f64 * std::f64::consts::TAU / 48.0;
                            DVec3::new(a.sin() * ph.cos(), a.sin() * ph.sin(), a.cos())
                        })
                        .collect(),
                );
            }
            loops
        }
        Shape::Box => {
            let c = |x: f64, y: f64, z: f64| DVec3::new(x, y, z) * 0.5;
            let mut loops = Vec::new();
            for s in [-1.0, 1.0] {
                loops.push(vec![
                    c(s, -1., -1.),
                    c(s, 1., -1.),
                    c(s, 1., 1.),
                    c(s, -1., 1.),
                ]);
                loops.push(vec![
                    c(-1., s, -1.),
                    c(1., s, -1.),
                    c(1., s, 1.),
                    c(-1., s, 1.),
                ]);
                loops.push(vec![
                    c(-1., -1., s),
                    c(1., -1., s),
                    c(1., 1., s),
                    c(-1., 1., s),
                ]);
            }
            loops
        }
        Shape::Square => vec![vec![
            DVec3::new(-0.5, -0.5, 0.0),
            DVec3::new(0.5, -0.5, 0.0),
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(-0.5, 0.5, 0.0),
        ]],
        Shape::Cylinder { .. } => vec![circle(0.0, 1.0, 48), circle(1.0, 1.0, 48)],
        Shape::Cone {
            height,
            bottom_radius,
            top_radius,
            ..
        } => vec![
            circle(0.0, *bottom_radius, 48),
            circle(*height, *top_radius, 48),
        ],
        Shape::Mesh(m) => {
            // The vertices (every one up to a bound: the hull needs no more than a sample of a
            // huge mesh's to look right at terminal resolution).
            let step = (m.positions.len() / 20_000).max(1);
            vec![m.positions.iter().step_by(step).copied().collect()]
        }
    }
}

/// The 2D convex hull of points, counter-clockwise (Andrew's monotone chain). Fewer than three
/// points, or collinear ones, give the extreme points (a segment seen edge-on).
pub fn convex_hull(mut pts: Vec<DVec2>) -> Vec<DVec2> {
    pts.retain(|p| p.is_finite());
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        // Collinear: the two extremes.
        return vec![pts[0], pts[pts.len() - 1]];
    }
    hull
}

/// The outline of one object in a view: a closed polygon (empty when it is wholly behind the
/// camera).
pub fn outline(object: &Object, view: &Projector) -> Vec<DVec2> {
    let m = object.transform.world_from_object;
    let mut pts = Vec::new();
    for lp in boundary_loops(&object.shape) {
        let world: Vec<DVec3> = lp.iter().map(|&p| m.transform_point3(p)).collect();
        if view.projection == Projection::Camera && world.len() > 1 {
            for k in 0..world.len() {
                let (a, b) = (world[k], world[(k + 1) % world.len()]);
                if let Some((p, q)) = view.segment(a, b) {
                    pts.push(p);
                    pts.push(q);
                }
            }
        } else {
            pts.extend(world.iter().filter_map(|&p| view.point(p)));
        }
    }
    convex_hull(pts)
}

/// Squares in one plane from which on they are drawn as one outline: a tiled surface (the
/// built-in scene's floor is 320 squares) would otherwise fill a view with its grid and hide
/// the spheres and rays on it. Fewer squares in a plane keep their own outlines.
pub const TILED: usize = 16;

/// Every object's outline ([`outline`]), but the squares of a tiled plane (at least [`TILED`] in
/// one plane) as one: the hull of all of theirs.
pub fn outlines(objects: &[Object], view: &Projector) -> Vec<Vec<DVec2>> {
    let mut planes: std::collections::BTreeMap<[i64; 4], Vec<usize>> = Default::default();
    for (i, o) in objects.iter().enumerate() {
        if matches!(o.shape, Shape::Square) {
            if let Some(key) = plane_key(o) {
                planes.entry(key).or_default().push(i);
            }
        }
    }
    let mut merged = vec![false; objects.len()];
    let mut out = Vec::new();
    for tiles in planes.values().filter(|t| t.len() >= TILED) {
        let pts = tiles
            .iter()
            .flat_map(|&i| outline(&objects[i], view))
            .collect();
        out.push(convex_hull(pts));
        for &i in tiles {
            merged[i] = true;
        }
    }
    out.extend(
        objects
            .iter()
            .zip(&merged)
            .filter(|(_, m)| !**m)
            .map(|(o, _)| outline(o, view)),
    );
    out
}

/// A square's plane in world space, rounded to a millionth so tiles of one floor agree: its
/// unit normal (pointing the same way for both faces) and its distance from the origin.
fn plane_key(square: &Object) -> Option<[i64; 4]> {
    let m = square.transform.world_from_object;
    let c = m.transform_point3(DVec3::ZERO);
    let n = (m.transform_point3(DVec3::X) - c)
        .cross(m.transform_point3(DVec3::Y) - c)
        .try_normalize()?;
    let first = [n.x, n.y, n.z].into_iter().find(|v| v.abs() > 1e-9)?;
    let n = if first < 0.0 { -n } else { n };
    let q = |v: f64| (v * 1e6).round() as i64;
    Some([q(n.x), q(n.y), q(n.z), q(n.dot(c))])
}

/// How a drawn ray ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayEnd {
    /// At the surface it hit.
    Hit,
    /// A shadow ray at its (point) light: nothing in between blocks it fully.
    Light,
    /// A shadow ray at the opaque surface that blocks it.
    Blocked,
    /// It hit nothing (or a directional light's shadow ray was not blocked): it runs on.
    Escapes,
}

/// One ray of a tree as a segment in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RaySegment {
    /// Index into the tree's nodes.
    pub node: usize,
    /// The ray's kind.
    pub kind: RayKind,
    /// Where it starts.
    pub from: DVec3,
    /// Its direction.
    pub dir: DVec3,
    /// Where it ends, unless it escapes.
    pub to: Option<DVec3>,
    /// How it ends.
    pub end: RayEnd,
}

/// The tree's rays: a hit ray ends at its hit; a shadow ray at its occluder when one blocks it
/// (`kt` zero), else at its point light, else runs on; a ray that hit nothing runs on.
pub fn ray_segments(world: &World, tree: &PixelTree) -> Vec<RaySegment> {
    tree.nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let s = &n.start;
            let from = s.origin;
            let (to, end) = if s.kind == RayKind::Shadow {
                match n.crossings.last() {
                    Some(c) if c.kt == DVec3::ZERO => (Some(c.point), RayEnd::Blocked),
                    _ => match s.light.and_then(|j| world.scene.lights.get(j)) {
                        Some(Light::Point { position, .. }) => (Some(*position), RayEnd::Light),
                        _ => (None, RayEnd::Escapes),
                    },
                }
            } else if let Some(h) = &n.hit {
                (Some(h.hit.point), RayEnd::Hit)
            } else {
                (None, RayEnd::Escapes)
            };
            RaySegment {
                node: i,
                kind: s.kind,
                from,
                dir: s.dir,
                to,
                end,
            }
        })
        .collect()
}

/// The part of segment `a`-`b` inside the box `lo`-`hi` (Liang-Barsky), if any.
pub fn clip(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> Option<(DVec2, DVec2)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
        if t0 > t1 {
            return None;
        }
    }
    Some((a + d * t0, a + d * t1))
}

/// The 2D segment of a ray in a view, an escaping ray run far enough to leave any fitted view
/// (the drawing clips it at the edge).
pub fn ray_2d(seg: &RaySegment, view: &Projector, reach: f64) -> Option<(DVec2, DVec2)> {
    let to = seg.to.unwrap_or(seg.from + seg.dir * reach);
    view.segment(seg.from, to)
}

/// How much farther from the eye than what is already framed a point of the tree may lie and
/// still be framed. A ray that leaves the scene for a far backdrop (a sky sphere of radius 60
/// around a scene of a few units) would otherwise shrink everything else to a dot; past this it
/// runs to the edge of the view, as a ray that escapes does.
pub const FAR_FACTOR: f64 = 3.0;

/// What every scene view frames: the camera's eye, the corners of its image plane (at distance
/// 1 along the view direction) and the point lights.
pub fn anchors(world: &World) -> Vec<DVec3> {
    let cam = &world.scene.camera;
    let mut pts = vec![cam.eye];
    for (x, y) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
        pts.push(cam.eye + cam.look + x * cam.u + y * cam.v);
    }
    for l in &world.scene.lights {
        if let Light::Point { position, .. } = l {
            pts.push(*position);
        }
    }
    pts
}

/// The points of the tree the view frames, with `anchors` (see [`anchors`]): where rays start and
/// end (escaping rays count by their start), nearest to `eye` first, each as long as it is no
/// more than [`FAR_FACTOR`] times as far from the eye as the farthest point framed before it (the
/// tree's nearest point away from the eye is always framed).
pub fn framed_points(anchors: &[DVec3], segments: &[RaySegment], eye: DVec3) -> Vec<DVec3> {
    let mut tree: Vec<(f64, DVec3)> = segments
        .iter()
        .flat_map(|s| std::iter::once(s.from).chain(s.to))
        .filter(|p| p.is_finite())
        .map(|p| ((p - eye).length(), p))
        .collect();
    tree.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut reach = anchors
        .iter()
        .map(|p| (*p - eye).length())
        .fold(0.0f64, f64::max);
    let mut framed_any = false;
    let mut out = anchors.to_vec();
    for (d, p) in tree {
        // The tree's nearest point away from the eye is framed however far it is (the tree
        // must show); later ones while they are not much farther than what is framed.
        if framed_any && d > FAR_FACTOR * reach {
            break;
        }
        framed_any |= d > 1e-9;
        reach = reach.max(d);
        out.push(p);
    }
    out
}

/// The bounds `(min, max)` of `points` in a view, with a margin. In the camera view the image
/// frame, and of the points only those within twice its size: the camera's view is the
/// picture with the rays over it, and a light off to one side would shrink the picture into a
/// corner (what lies beyond runs to the edge).
pub fn fit(points: &[DVec3], view: &Projector) -> (DVec2, DVec2) {
    let frame = view.frame();
    let near_frame =
        |q: DVec2| frame.is_none_or(|(_, h)| q.x.abs() <= 2.0 * h.x && q.y.abs() <= 2.0 * h.y);
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    let mut add = |p: DVec2| {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    for p in points {
        if let Some(q) = view.point(*p).filter(|&q| near_frame(q)) {
            add(q);
        }
    }
    if let Some((a, b)) = frame {
        add(a);
        add(b);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (DVec2::splat(-1.0), DVec2::splat(1.0));
    }
    let size = (hi - lo).max(DVec2::splat(1e-3));
    let margin = size * 0.08;
    (lo - margin, hi + margin)
}

/// A hit point of the tree as the camera sees it: the node, and where in the image (PNG
/// coordinates, `(0, 0)` the top-left corner, in `[0, width) x [0, height)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeenHit {
    /// Index into the tree's nodes.
    pub node: usize,
    /// PNG x.
    pub x: f64,
    /// PNG y (down from the top).
    pub y: f64,
}

/// The tree's hit points the camera sees: inside the image frame, and not hidden behind another
/// surface (the eye's ray toward the point hits nothing closer). The primary ray's own hit is
/// left out (it is the pixel itself).
pub fn seen_hits(world: &World, tree: &PixelTree, width: u32, height: u32) -> Vec<SeenHit> {
    let cam = &world.scene.camera;
    let view = Projector::new(Projection::Camera, *cam);
    let (lo, hi) = view.frame().expect("the camera view has a frame");
    let mut out = Vec::new();
    for (i, n) in tree.nodes.iter().enumerate() {
        let Some(h) = &n.hit else { continue };
        if n.parent.is_none() {
            continue;
        }
        let p = h.hit.point;
        let Some(q) = view.point(p) else { continue };
        if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y {
            continue;
        }
        let d = p - cam.eye;
        let dist = d.length();
        let ray = Ray::new(cam.eye, d / dist);
        // Hidden when something is hit clearly before the point (a relative tolerance: the
        // point was found by another ray, with its own rounding).
        let hidden = world
            .intersect(&ray, 1e-9, dist * (1.0 - 1e-7))
            .is_some_and(|hit| hit.t < dist * (1.0 - 1e-6));
        if hidden {
            continue;
        }
        let fx = (q.x - lo.x) / (hi.x - lo.x);
        let fy = (hi.y - q.y) / (hi.y - lo.y);
        out.push(SeenHit {
            node: i,
            x: (fx * width as f64).clamp(0.0, width as f64 - 1e-9),
            y: (fy * height as f64).clamp(0.0, height as f64 - 1e-9),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Transform;
    use glam::DMat4;
    use std::sync::Arc;

    fn object(shape: Shape, m: DMat4) -> Object {
        Object {
            shape,
            transform: Arc::new(Transform::new(m).unwrap()),
            material: Arc::default(),
            span: Default::default(),
            name: None,
        }
    }

    fn extent(pts: &[DVec2]) -> (DVec2, DVec2) {
        pts.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        )
    }

    #[test]
    fn a_scaled_sphere_projects_to_its_ellipse() {
        // scale(2, 1, 0.5) then translate (3, 0, 0): seen from the front, an ellipse of
        // half-axes 2 and 1 about (3, 0); from the top, half-axes 2 and 0.5.
        let m = DMat4::from_translation(DVec3::new(3.0, 0.0, 0.0))
            * DMat4::from_scale(DVec3::new(2.0, 1.0, 0.5));
        let o = object(Shape::Sphere, m);
        let front = outline(&o, &Projector::new(Projection::Front, Camera::default()));
        let (lo, hi) = extent(&front);
        assert!(
            (lo - DVec2::new(1.0, -1.0)).abs().max_element() < 1e-9,
            "{lo}"
        );
        assert!(
            (hi - DVec2::new(5.0, 1.0)).abs().max_element() < 1e-9,
            "{hi}"
        );
        // Every outline point lies on the ellipse (x-3)²/4 + y² = 1, to the sampling's
        // accuracy from inside.
        for p in &front {
            let r = ((p.x - 3.0) / 2.0).powi(2) + p.y.powi(2);
            assert!(r <= 1.0 + 1e-9 && r > 0.98, "{p} {r}");
        }
        let top = outline(&o, &Projector::new(Projection::Top, Camera::default()));
        let (lo, hi) = extent(&top);
        assert!((hi.y - lo.y - 1.0).abs() < 1e-9, "depth 2 x 0.5: {lo} {hi}");
    }

    #[test]
    fn a_rotated_box_seen_from_the_top_is_its_rotated_square() {
        let m = DMat4::from_rotation_y(std::f64::consts::FRAC_PI_4);
        let o = object(Shape::Box, m);
        let top = outline(&o, &Projector::new(Projection::Top, Camera::default()));
        assert_eq!(top.len(), 4, "{top:?}");
        let (lo, hi) = extent(&top);
        let half_diag = 0.5 * 2f64.sqrt();
        assert!((hi.x - half_diag).abs() < 1e-12 && (lo.x + half_diag).abs() < 1e-12);
    }

    #[test]
    fn a_tiled_floor_is_one_outline_and_a_few_squares_keep_theirs() {
        // A 4x5 floor of unit tiles in the plane y = -1 (squares lie in their local xy plane:
        // rotated to face up), and two squares in the plane z = 2.
        let floor = |x: f64, z: f64| {
            DMat4::from_translation(DVec3::new(x, -1.0, z))
                * DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2)
        };
        let mut objects: Vec<Object> = (0..4)
            .flat_map(|i| (0..5).map(move |k| (i, k)))
            .map(|(i, k)| object(Shape::Square, floor(i as f64, k as f64)))
            .collect();
        let wall = |x: f64| DMat4::from_translation(DVec3::new(x, 0.0, 2.0));
        objects.push(object(Shape::Square, wall(0.0)));
        objects.push(object(Shape::Square, wall(3.0)));
        objects.push(object(Shape::Sphere, DMat4::IDENTITY));
        let top = Projector::new(Projection::Top, Camera::default());
        let drawn = outlines(&objects, &top);
        // One hull for the 20 tiles, the two wall squares and the sphere on their own.
        assert_eq!(drawn.len(), 1 + 2 + 1);
        // The top view draws (x, -z): x from -0.5 to 3.5, z from -0.5 to 4.5.
        let (lo, hi) = extent(&drawn[0]);
        assert!((lo - DVec2::new(-0.5, -4.5)).length() < 1e-9, "{lo:?}");
        assert!((hi - DVec2::new(3.5, 0.5)).length() < 1e-9, "{hi:?}");
        assert_eq!(drawn[0].len(), 4, "the floor's hull is its four corners");
        // Below the threshold each tile is drawn.
        let few: Vec<Object> = objects[..TILED - 1].to_vec();
        assert_eq!(outlines(&few, &top).len(), TILED - 1);
    }

    #[test]
    fn hull_of_a_square_with_inner_points_is_its_corners() {
        let mut pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        pts.push(DVec2::new(0.5, 0.5));
        pts.push(DVec2::new(0.5, 0.0));
        let h = convex_hull(pts);
        assert_eq!(h.len(), 4, "{h:?}");
        // Collinear points: the two ends.
        let h = convex_hull(vec![DVec2::ZERO, DVec2::X, DVec2::X * 2.0]);
        assert_eq!(h, vec![DVec2::ZERO, DVec2::X * 2.0]);
    }

    #[test]
    fn camera_view_cuts_what_is_behind_the_eye() {
        let cam = Camera::default(); // at the origin looking down -z
        let v = Projector::new(Projection::Camera, cam);
        assert!(v.point(DVec3::new(0.0, 0.0, 1.0)).is_none());
        let p = v.point(DVec3::new(1.0, 0.5, -2.0)).unwrap();
        assert!((p - DVec2::new(0.5, 0.25)).length() < 1e-12);
        // A segment from behind to in front is cut at the near plane.
        let (a, b) = v
            .segment(DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.0, 1.0, -1.0))
            .unwrap();
        assert!(b == DVec2::new(0.0, 1.0) && a.y > 1.0, "{a} {b}");
    }

    #[test]
    fn a_far_backdrop_is_not_framed_but_the_camera_and_lights_are() {
        let eye = DVec3::new(0.0, 0.0, 6.0);
        let anchors = vec![eye, DVec3::new(4.0, 8.0, 6.0)];
        let seg = |from: DVec3, to: DVec3| RaySegment {
            node: 0,
            kind: RayKind::Reflected,
            from,
            dir: (to - from).normalize(),
            to: Some(to),
            end: RayEnd::Hit,
        };
        // The eye to a sphere at the origin, and on to a sky 60 away.
        let near = DVec3::new(0.0, 0.0, 1.0);
        let sky = DVec3::new(0.0, 0.0, -60.0);
        let pts = framed_points(&anchors, &[seg(eye, near), seg(near, sky)], eye);
        assert!(pts.contains(&near) && pts.contains(&anchors[1]), "{pts:?}");
        assert!(!pts.contains(&sky), "{pts:?}");
        let (lo, hi) = fit(&pts, &Projector::new(Projection::Front, Camera::default()));
        assert!(lo.y < 0.0 && hi.y > 8.0 && hi.x > 4.0, "{lo} {hi}");
        assert!(hi.x < 6.0, "the sky does not widen the fit: {lo} {hi}");
        // A tree whose nearest point is far is still framed from its nearest point on.
        let pts = framed_points(&[eye], &[seg(eye, sky), seg(sky, sky * 1.1)], eye);
        // The anchor, then the tree's eye, sky (as one ray's end and the next one's start) and
        // the point past it.
        assert_eq!(pts.len(), 5, "{pts:?}");
        assert!(pts.contains(&(sky * 1.1)), "{pts:?}");
    }

    #[test]
    fn the_camera_view_frames_the_picture_not_a_light_off_to_the_side() {
        let cam = Camera::default(); // at the origin looking down -z
        let v = Projector::new(Projection::Camera, cam);
        let (_, h) = v.frame().unwrap();
        // A hit inside the frame, one just outside it, and a light far to the right (at x 10
        // over depth 1: ten image-plane units).
        let inside = DVec3::new(0.1, 0.1, -2.0);
        let beside = DVec3::new(1.5 * h.x * 2.0, 0.0, -2.0);
        let light = DVec3::new(10.0, 0.0, -1.0);
        let (lo, hi) = fit(&[inside, beside, light], &v);
        assert!(
            hi.x >= 1.5 * h.x,
            "the point beside the frame is framed: {hi}"
        );
        assert!(hi.x < 2.0 * h.x * 1.2, "the light is not: {hi}");
        assert!(
            lo.x <= -h.x && lo.y <= -h.y && hi.y >= h.y,
            "the frame is: {lo} {hi}"
        );
        // Other views frame everything.
        let (_, hi) = fit(&[inside, light], &Projector::new(Projection::Front, cam));
        assert!(hi.x > 10.0, "{hi}");
    }

    #[test]
    fn clip_keeps_the_inside_part() {
        let (lo, hi) = (DVec2::ZERO, DVec2::ONE);
        let (a, b) = clip(DVec2::new(-1.0, 0.5), DVec2::new(2.0, 0.5), lo, hi).unwrap();
        assert_eq!((a, b), (DVec2::new(0.0, 0.5), DVec2::new(1.0, 0.5)));
        assert!(clip(DVec2::new(-1.0, 2.0), DVec2::new(2.0, 2.0), lo, hi).is_none());
    }
}
