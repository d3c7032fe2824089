//! The `objfile` extension: a trimesh's points, faces, normals and texture coordinates from a
//! Wavefront OBJ file (docs/extensions.md).

use std::path::PathBuf;

use raystep::scene::Shape;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raystep-objfile-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const QUAD: &str = "# a unit quad as one polygon, with normals and uvs\n\
v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 1/1/1 2/2/1 3/3/1 4/4/1\n";

#[test]
fn obj_polygons_are_triangulated_and_merged_into_the_mesh() {
    let d = dir("ok");
    std::fs::write(d.join("quad.obj"), QUAD).unwrap();
    std::fs::write(d.join("s.ray"), "SBT-raytracer 1.0\npolymesh { objfile = \"quad.obj\"; material = { diffuse = (1, 0, 0); } }\n").unwrap();
    let scene = raystep::parse::load_scene(&d.join("s.ray")).unwrap();
    let Shape::Mesh(m) = &scene.objects[0].shape else {
        panic!("not a mesh")
    };
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.triangles.len(), 2);
    assert!(m.normals.as_ref().unwrap().iter().all(|n| n.z == 1.0));
    assert_eq!(m.uvs.as_ref().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn obj_mesh_renders_like_the_same_ray_trimesh() {
    let d = dir("same");
    std::fs::write(d.join("t.obj"), "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let head = "SBT-raytracer 1.0\ncamera { position = (0, 0, 3); look_at = (0, 0, 0); }\n\
directional_light { direction = (0, 0, -1); color = (1, 1, 1); }\n";
    let mat = "material = { diffuse = (0.8, 0.5, 0.2); }";
    std::fs::write(
        d.join("a.ray"),
        format!("{head}trimesh {{ objfile = \"t.obj\"; {mat} }}\n"),
    )
    .unwrap();
    std::fs::write(
        d.join("b.ray"),
        format!(
            "{head}trimesh {{ points = ((-1,-1,0),(1,-1,0),(0,1,0)); faces = ((0,1,2)); {mat} }}\n"
        ),
    )
    .unwrap();
    let render = |f: &str| {
        let w = raystep::world::World::new(raystep::parse::load_scene(&d.join(f)).unwrap());
        let s = raystep::render::RenderSettings::for_width(
            &w,
            40,
            raystep::trace::TraceOptions::default(),
        );
        raystep::render::render(&w, &s, None).image.data
    };
    assert_eq!(render("a.ray"), render("b.ray"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn objfile_errors_point_at_the_keyword() {
    let d = dir("err");
    std::fs::write(
        d.join("missing.ray"),
        "SBT-raytracer 1.0\n\ntrimesh {\n  objfile = \"nope.obj\";\n}\n",
    )
    .unwrap();
    let e = raystep::parse::load_scene(&d.join("missing.ray")).unwrap_err();
    assert_eq!((e.line, e.col), (4, 3), "{e}");
    assert!(
        e.message.starts_with("cannot load OBJ file 'nope.obj'"),
        "{e}"
    );
    std::fs::write(
        d.join("both.ray"),
        "SBT-raytracer 1.0\ntrimesh { points = ((0,0,0)); objfile = \"x.obj\"; }\n",
    )
    .unwrap();
    let e = raystep::parse::load_scene(&d.join("both.ray")).unwrap_err();
    assert_eq!((e.line, e.col), (2, 31), "{e}");
    assert!(
        e.message.contains("cannot be combined with 'points'"),
        "{e}"
    );
    std::fs::write(
        d.join("sphere.ray"),
        "SBT-raytracer 1.0\nsphere { objfile = \"x.obj\"; }\n",
    )
    .unwrap();
    let e = raystep::parse::load_scene(&d.join("sphere.ray")).unwrap_err();
    assert!(
        e.message.contains("'objfile' is not allowed in a sphere"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
