//! Property tests (proptest, seeded) for the intersection routines and the reflection and
//! refraction helpers. Bounds: hit points lie on the surface within 1e-9 (relative to the
//! distance travelled, which is at most ~20 here), normals are unit within 1e-12 after
//! normalisation, R and T stay in the plane of incidence within 1e-12 and obey Snell within 1e-12.

use glam::DVec3;
use proptest::prelude::*;
use raystep::geometry::{intersect_box, intersect_sphere, intersect_triangle};
use raystep::trace::{reflect, refract};

fn unit() -> impl Strategy<Value = DVec3> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-4)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z).normalize())
}

fn point(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn sphere_hits_lie_on_the_sphere(o in point(10.0), d in unit()) {
        if let Some(h) = intersect_sphere(o, d, 1e-5) {
            let p = o + h.t * d;
            prop_assert!((p.length() - 1.0).abs() < 1e-9, "|p| = {}", p.length());
            prop_assert!((h.normal.normalize().length() - 1.0).abs() < 1e-12);
            prop_assert!((h.normal.normalize() - p.normalize()).length() < 1e-9);
            prop_assert!(h.t > 1e-5);
        }
    }

    #[test]
    fn box_hits_lie_on_a_face(o in point(5.0), d in unit()) {
        if let Some(h) = intersect_box(o, d, 1e-5) {
            let p = o + h.t * d;
            // On the boundary: the largest |coordinate| is 0.5, along the normal's axis.
            prop_assert!((p.abs().max_element() - 0.5).abs() < 1e-9, "{p}");
            prop_assert!((h.normal.length() - 1.0).abs() < 1e-12);
            let axis = h.normal.abs().max_position();
            prop_assert!((p[axis].abs() - 0.5).abs() < 1e-9);
        }
    }

    #[test]
    fn triangle_hits_lie_in_the_triangle(a in point(3.0), b in point(3.0), c in point(3.0), o in point(8.0), d in unit()) {
        let (e1, e2) = (b - a, c - a);
        prop_assume!(e1.cross(e2).length() > 1e-3);
        if let Some((t, beta, gamma)) = intersect_triangle(o, d, a, b, c, 1e-5, f64::INFINITY) {
            let p = o + t * d;
            let q = a + beta * e1 + gamma * e2;
            prop_assert!((p - q).length() < 1e-9 * (1.0 + t), "{p} vs {q}");
            prop_assert!(beta >= 0.0 && gamma >= 0.0 && beta + gamma <= 1.0);
            // On the plane: (p - a) . n = 0.
            let n = e1.cross(e2).normalize();
            prop_assert!((p - a).dot(n).abs() < 1e-9 * (1.0 + t));
        }
    }

    #[test]
    fn reflection_keeps_the_plane_and_the_angle(d in unit(), n in unit()) {
        // The incoming ray faces the normal (the tracer's convention).
        let d = if d.dot(n) > 0.0 { -d } else { d };
        prop_assume!(d.dot(n) < -1e-6);
        let r = reflect(d, n);
        prop_assert!((r.length() - 1.0).abs() < 1e-12);
        // Angle of reflection = angle of incidence.
        prop_assert!((r.dot(n) + d.dot(n)).abs() < 1e-12);
        // Coplanar with d and n.
        let plane = d.cross(n);
        if plane.length() > 1e-6 {
            prop_assert!(r.dot(plane.normalize()).abs() < 1e-12);
        }
    }

    #[test]
    fn refraction_obeys_snell_in_the_plane(d in unit(), n in unit(), n_i in 1.0f64..2.5, n_t in 1.0f64..2.5) {
        // The incoming ray faces the normal (the tracer's convention).
        let d = if d.dot(n) > 0.0 { -d } else { d };
        prop_assume!(d.dot(n) < -1e-6);
        let (cos_i, sin2_t, t) = refract(d, n, n_i / n_t);
        let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
        match t {
            None => prop_assert!(n_i * sin_i > n_t * (1.0 - 1e-12), "TIR only beyond the critical angle"),
            Some(t) => {
                prop_assert!((t.length() - 1.0).abs() < 1e-12);
                // Into the other side.
                prop_assert!(t.dot(n) < 0.0 || sin2_t >= 1.0 - 1e-9);
                let sin_t = t.cross(n).length();
                prop_assert!((n_i * sin_i - n_t * sin_t).abs() < 1e-9, "{} vs {}", n_i * sin_i, n_t * sin_t);
                let plane = d.cross(n);
                if plane.length() > 1e-6 {
                    prop_assert!(t.dot(plane.normalize()).abs() < 1e-12);
                }
            }
        }
    }
}
