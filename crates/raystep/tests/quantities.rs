//! The lecture's quantities in the dumps agree with the geometry they describe, checked on every
//! pixel of small renders: a sphere hit's `t` is a root of its quadratic, the image-plane point
//! lies on the primary ray, a unit sphere's object-space normal is its object-space point, and
//! Snell's law holds between the two angles.

use raystep::parse::parse_scene;
use raystep::render::RenderSettings;
use raystep::trace::{AIR_INDEX, TraceOptions};
use raystep::tree::describe;
use raystep::tree::record_pixel;
use raystep::world::World;

#[test]
fn quantities_agree_with_the_geometry() {
    let scenes = [
        ("whitted.ray", raystep::builtin::WHITTED),
        (
            "ellipsoid.ray",
            include_str!("../../../scenes/lessons/ellipsoid.ray"),
        ),
        (
            "glass.ray",
            include_str!("../../../scenes/lessons/glass.ray"),
        ),
    ];
    let (mut spheres, mut snells) = (0, 0);
    for (name, text) in scenes {
        let w = World::new(parse_scene(text, name, None).unwrap());
        let s = RenderSettings::for_width(&w, 24, TraceOptions::default());
        for y in 0..s.height {
            for x in 0..s.width {
                let t = record_pixel(&w, &s, x, y);
                for i in 0..t.nodes.len() {
                    let n = describe(&w, &t, i);
                    let what = format!("{name} {x},{y} {}", n.id);
                    if let Some(p) = &n.image_plane {
                        // d = (A - P) / |A - P|.
                        let ap = p.point.0 - n.origin.0;
                        assert!((ap.normalize() - n.direction.0).length() < 1e-12, "{what}");
                        assert!(
                            (0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y),
                            "{what}"
                        );
                    } else {
                        assert!(n.kind != raystep::trace::RayKind::Primary, "{what}");
                    }
                    let Some(h) = &n.hit else { continue };
                    if let Some(q) = &h.quadratic {
                        spheres += 1;
                        let [r0, r1] = q.roots.expect("a hit has real roots");
                        // The hit is the smaller root unless that one is behind the epsilon.
                        let rel = |r: f64| (r - h.t).abs() / h.t.max(1.0);
                        assert!(
                            rel(r0) < 1e-9 || rel(r1) < 1e-9,
                            "{what}: {r0} {r1} vs {}",
                            h.t
                        );
                        assert!(r0 <= r1);
                        let os = h.object_space.unwrap();
                        assert!((os.point.0.length() - 1.0).abs() < 1e-9, "{what}");
                        assert!(
                            (os.normal.0 - os.point.0.normalize()).length() < 1e-9,
                            "{what}"
                        );
                        // c = |P|^2 - 1 and a = |d|^2 from the object-space ray itself.
                        assert!((q.a - os.direction.0.length_squared()).abs() < 1e-12);
                        assert!((q.c - (os.origin.0.length_squared() - 1.0)).abs() < 1e-9);
                    }
                    if let (Some(r), Some(tt)) = (&n.refract, n.refract.and_then(|r| r.theta_t)) {
                        snells += 1;
                        // eta_i sin(theta_i) = eta_t sin(theta_t).
                        let lhs = r.n_i * r.theta_i.to_radians().sin();
                        let rhs = r.n_t * tt.to_radians().sin();
                        assert!((lhs - rhs).abs() < 1e-9, "{what}: {lhs} {rhs}");
                        assert!(r.n_i == AIR_INDEX || r.n_t == AIR_INDEX);
                    }
                }
            }
        }
    }
    assert!(spheres > 500 && snells > 100, "{spheres} {snells}");
}
