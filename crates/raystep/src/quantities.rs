//! The lecture's quantities of one recorded ray: the image-plane point and `(x, y)` of a primary
//! ray, the ray and normal in the hit object's own space, the sphere quadratic and Snell's angles.
//!
//! They are derived from what the recursion recorded (the ray, its hit, its refraction step) and
//! the scene, after the trace: a render computes none of them, and the dumps, the stepper's detail
//! pane and the lessons' claims all read them from here.

use glam::{DMat3, DVec3};

use crate::camera::course_coords;
use crate::geometry;
use crate::scene::Shape;
use crate::trace::RayKind;
use crate::tree::{Node, PixelTree};
use crate::world::World;

/// Where a primary ray crosses the image plane (lecture: `A = pixelToWorld(i, j)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePlane {
    /// The course's normalized image coordinates of the pixel's sample: `x = i / W`, `y = j / H`
    /// (lower-left corner of the pixel, `j = 0` the bottom row).
    pub x: f64,
    /// `j / H` (see `x`).
    pub y: f64,
    /// `A = P + look + (x - 0.5) u + (y - 0.5) v`; the ray's direction is `(A - P) / |A - P|`.
    pub point: DVec3,
}

/// The ray and the hit in the hit object's own (local) space: the lecture's "apply M^-1 to the ray
/// first and intersect in object coordinates".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectSpace {
    /// `M^-1 P`, from the origin the ray was traced from.
    pub origin: DVec3,
    /// `M^-1 d`, not normalized: `P + t d` in the world is `M^-1 P + t M^-1 d` here, with the same
    /// `t`.
    pub dir: DVec3,
    /// `M^-1 Q`.
    pub point: DVec3,
    /// The outward geometric normal there, unit length: `M^T N` normalized (the world normal is
    /// `M^-T` of it).
    pub normal: DVec3,
}

/// The ray-sphere quadratic `a t^2 + b t + c = 0` of a ray that hit a sphere, in the sphere's own
/// space (the unit sphere at the origin): `a = d.d`, `b = 2 P.d`, `c = P.P - 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereQuadratic {
    /// `d.d`.
    pub a: f64,
    /// `2 P.d`.
    pub b: f64,
    /// `P.P - 1`.
    pub c: f64,
    /// `b^2 - 4 a c`: negative for a miss.
    pub discriminant: f64,
    /// `(-b -+ sqrt(disc)) / 2a`, smaller first; world distances along the ray (see
    /// [`ObjectSpace::dir`]). `None` when the discriminant is negative.
    pub roots: Option<(f64, f64)>,
}

/// Snell's angles at a refraction step, in degrees; `theta_t` is `None` on total internal
/// reflection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snell {
    /// The angle of incidence, from the normal.
    pub theta_i: f64,
    /// The angle of the transmitted ray, `None` on total internal reflection.
    pub theta_t: Option<f64>,
}

/// All of a node's lecture quantities that apply to it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quantities {
    /// Primary rays: where the ray crosses the image plane.
    pub image_plane: Option<ImagePlane>,
    /// Rays that hit: the ray and the hit in the object's own space.
    pub object: Option<ObjectSpace>,
    /// Rays that hit a sphere: its quadratic.
    pub quadratic: Option<SphereQuadratic>,
    /// Refraction steps: Snell's angles.
    pub snell: Option<Snell>,
}

/// The quantities of node `n` of `tree`.
pub fn of_node(world: &World, tree: &PixelTree, n: &Node) -> Quantities {
    let mut q = Quantities::default();
    if n.start.kind == RayKind::Primary {
        let s = &tree.settings;
        let (i, j) = course_coords(s.height, tree.x, tree.y);
        let (x, y) = (i as f64 / s.width as f64, j as f64 / s.height as f64);
        let cam = &world.scene.camera;
        q.image_plane = Some(ImagePlane {
            x,
            y,
            point: cam.eye + cam.look + (x - 0.5) * cam.u + (y - 0.5) * cam.v,
        });
    }
    if let (Some(h), true) = (&n.hit, n.start.kind != RayKind::Shadow) {
        if let Some(obj) = world.scene.objects.get(h.hit.object as usize) {
            let t = &obj.transform;
            let from = n.start.offset_origin.unwrap_or(n.start.origin);
            let m3 = DMat3::from_mat4(t.world_from_object);
            let os = ObjectSpace {
                origin: t.point_to_object(from),
                dir: t.vector_to_object(n.start.dir),
                point: t.point_to_object(h.hit.point),
                normal: (m3.transpose() * h.hit.geometric_normal).normalize_or_zero(),
            };
            if matches!(obj.shape, Shape::Sphere) {
                q.quadratic = Some(sphere_quadratic(os.origin, os.dir));
            }
            q.object = Some(os);
        }
    }
    if let Some(r) = &n.refract {
        q.snell = Some(Snell {
            theta_i: r.cos_i.clamp(-1.0, 1.0).acos().to_degrees(),
            theta_t: (r.sin2_t <= 1.0).then(|| r.sin2_t.max(0.0).sqrt().asin().to_degrees()),
        });
    }
    q
}

/// The quadratic of node `n`'s ray against the sphere `object` of the scene, whether the ray hit
/// it or not: a ray that passes beside a sphere records no quadratic of its own (it has no hit
/// there), yet its negative discriminant is the lecture's answer to "what does a miss look like".
/// The second value says whether the renderer's own sphere intersection ([`geometry::sphere_t`],
/// on the ray mapped into the sphere's space the way the world maps it) finds the sphere beyond
/// the ray's epsilon. `None` when `object` is not a sphere.
pub fn quadratic_against(
    world: &World,
    n: &Node,
    object: usize,
) -> Option<(SphereQuadratic, bool)> {
    let obj = world.scene.objects.get(object)?;
    if !matches!(obj.shape, Shape::Sphere) {
        return None;
    }
    let t = &obj.transform;
    let from = n.start.offset_origin.unwrap_or(n.start.origin);
    let (o, d) = (t.point_to_object(from), t.vector_to_object(n.start.dir));
    let q = sphere_quadratic(o, d);
    // The world intersects with the object-space direction normalized, `t_min` in its units.
    let len = d.length();
    let hit =
        len > 0.0 && len.is_finite() && geometry::sphere_t(o, d / len, n.start.t_min).is_some();
    Some((q, hit))
}

/// The quadratic of the ray `p + t d` against the unit sphere at the origin.
pub fn sphere_quadratic(p: DVec3, d: DVec3) -> SphereQuadratic {
    let a = d.dot(d);
    let b = 2.0 * p.dot(d);
    let c = p.dot(p) - 1.0;
    let discriminant = b * b - 4.0 * a * c;
    let roots = (discriminant >= 0.0 && a > 0.0).then(|| {
        let s = discriminant.sqrt();
        ((-b - s) / (2.0 * a), (-b + s) / (2.0 * a))
    });
    SphereQuadratic {
        a,
        b,
        c,
        discriminant,
        roots,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_by_hand() {
        // From (0, 0, 5) straight at the unit sphere: |d| = 1, a = 1, b = 2 * (5 * -1) = -10,
        // c = 25 - 1 = 24, disc = 100 - 96 = 4, roots (10 -+ 2) / 2 = 4 and 6.
        let q = sphere_quadratic(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z);
        assert_eq!((q.a, q.b, q.c, q.discriminant), (1.0, -10.0, 24.0, 4.0));
        assert_eq!(q.roots, Some((4.0, 6.0)));
        // Passing at distance 2 from the centre: disc = 0 - 4 * 1 * 3 < 0, no root.
        let q = sphere_quadratic(DVec3::new(2.0, 0.0, 5.0), DVec3::NEG_Z);
        assert!(q.discriminant < 0.0 && q.roots.is_none());
        // From inside: c < 0, one root behind and one ahead.
        let q = sphere_quadratic(DVec3::ZERO, DVec3::X);
        assert_eq!(q.roots, Some((-1.0, 1.0)));
        // An unnormalized direction (a scaled sphere's M^-1 d) keeps t in the ray's own units:
        // d = (0, 0, -0.5) reaches the surface at z = 1 after t = 8.
        let q = sphere_quadratic(DVec3::new(0.0, 0.0, 5.0), DVec3::new(0.0, 0.0, -0.5));
        assert_eq!(q.a, 0.25);
        assert_eq!(q.roots, Some((8.0, 12.0)));
    }
}
