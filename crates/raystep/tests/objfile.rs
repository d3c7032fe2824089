//! The `objfile` extension: a trimesh's points, faces, normals and texture coordinates from a
//! Wavefront OBJ file (docs/extensions.md).

use std::path::PathBuf;

use raystep::parse::Limits;
use raystep::scene::{Scene, Shape};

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

/// `SCENE` naming `file` as its objfile, read from `d` within `limits`.
fn load_with(d: &std::path::Path, file: &str, limits: &Limits) -> Result<Scene, String> {
    let src = format!("SBT-raytracer 1.0\ntrimesh {{ objfile = \"{file}\"; }}\n");
    raystep::parse::parse_scene_with(&src, "s.ray", Some(d), limits).map_err(|e| e.to_string())
}

/// A sparse file of `len` zero bytes (it takes no space on disk).
fn sparse(path: &std::path::Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

#[test]
fn a_huge_objfile_is_refused_by_its_size_before_it_is_read() {
    let d = dir("huge");
    let p = d.join("sparse.obj");
    sparse(&p, 3 << 30);
    let start = std::time::Instant::now();
    assert_eq!(
        load_with(&d, "sparse.obj", &Limits::default()).unwrap_err(),
        "s.ray:2:11: cannot load OBJ file 'sparse.obj': the file is too large \
         (3221225472 bytes; at most 2147483648)"
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(10));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_line_too_long_is_refused_after_the_limit_not_after_the_line() {
    let d = dir("line");
    // Within the size limit, a line of zeros: refused once the line limit is passed.
    sparse(&d.join("zeros.obj"), 64 << 20);
    let limits = Limits {
        max_obj_line: 1000,
        ..Limits::default()
    };
    assert_eq!(
        load_with(&d, "zeros.obj", &limits).unwrap_err(),
        "s.ray:2:11: OBJ file 'zeros.obj' is too large: line 1 is longer than 1000 bytes"
    );
    // The default line limit is a mebibyte, far beyond any face of a real model.
    assert_eq!(Limits::default().max_obj_line, 1 << 20);
    std::fs::write(
        d.join("long.obj"),
        format!(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n# {}\nf 1 2 3\n",
            "x".repeat(5000)
        ),
    )
    .unwrap();
    assert!(
        load_with(&d, "long.obj", &limits)
            .unwrap_err()
            .contains("line 4 is longer")
    );
    assert!(load_with(&d, "long.obj", &Limits::default()).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn objfile_elements_are_limited_as_they_are_read() {
    let d = dir("elements");
    let limits = Limits {
        max_obj_elements: 4,
        ..Limits::default()
    };
    let cases = [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n", None),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 2 2\nf 1 2 3\n",
            Some("more than 4 vertices"),
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\nf 1 2 3\nf 1 2 3\nf 1 2 3\n",
            Some("more than 4 faces"),
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 1 2 3 1\n",
            Some("more than 4 triangles"),
        ),
    ];
    for (k, (obj, want)) in cases.iter().enumerate() {
        let name = format!("{k}.obj");
        std::fs::write(d.join(&name), obj).unwrap();
        match (load_with(&d, &name, &limits), want) {
            (Ok(s), None) => assert_eq!(s.objects.len(), 1),
            (Err(e), Some(w)) => assert_eq!(
                e,
                format!("s.ray:2:11: OBJ file '{name}' is too large: {w}"),
                "case {k}"
            ),
            (got, _) => panic!("case {k}: {got:?}"),
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
