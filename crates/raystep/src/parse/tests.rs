//! Tests of the whole reader (lexer-level tests are in `lexer.rs`). Every expected position and
//! value below was worked out by hand; positions are 1-based `line:col`, and most test scenes put
//! the interesting text on line 2, after the header line.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec2, DVec3};

use super::desc::{Node, TopItem, TransformKind};
use super::*;
use crate::material::{ColorParam, Material, ScalarParam};
use crate::scene::{Light, Object, Shape};

const H: &str = "SBT-raytracer 1.0\n";

fn scene(body: &str) -> Scene {
    let src = format!("{H}{body}");
    parse_scene(&src, "t.ray", None).unwrap_or_else(|e| panic!("unexpected error: {e}"))
}

/// (line, col, message) of the error for `H + body`.
fn error(body: &str) -> (u32, u32, String) {
    let src = format!("{H}{body}");
    let e = parse_scene(&src, "t.ray", None).expect_err("expected an error");
    assert!(!e.to_string().contains('\n'));
    assert_eq!(e.file, "t.ray");
    (e.line, e.col, e.message)
}

fn assert_err(body: &str, line: u32, col: u32, needle: &str) {
    let (l, c, m) = error(body);
    assert_eq!((l, c), (line, col), "wrong position for message: {m}");
    assert!(
        m.contains(needle),
        "message {m:?} does not contain {needle:?}"
    );
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().max_element() < 1e-12
}

fn assert_close(a: DVec3, b: DVec3) {
    assert!(close(a, b), "{a:?} != {b:?}");
}

fn konst(p: &ColorParam) -> DVec3 {
    match p {
        ColorParam::Const(c) => *c,
        ColorParam::Map(_) => panic!("unexpected texture"),
    }
}

fn kscalar(p: &ScalarParam) -> f64 {
    match p {
        ScalarParam::Const(c) => *c,
        ScalarParam::Map(_) => panic!("unexpected texture"),
    }
}

fn only_object(s: &Scene) -> &Object {
    assert_eq!(s.objects.len(), 1);
    &s.objects[0]
}

fn mesh_of(o: &Object) -> &crate::mesh::Mesh {
    match &o.shape {
        Shape::Mesh(m) => m,
        other => panic!("not a mesh: {other:?}"),
    }
}

/// A fresh directory for texture tests.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raystep-parse-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ----- header and top level ----------------------------------------------------------------------

#[test]
fn header_is_required_and_version_is_checked() {
    let e = parse_scene("camera {}", "t.ray", None).unwrap_err();
    assert_eq!((e.line, e.col), (1, 1));
    assert_eq!(
        e.message,
        "expected the header 'SBT-raytracer 1.0' at the start of the file, found 'camera'"
    );
    let e = parse_scene("SBT-raytracer 1.2", "t.ray", None).unwrap_err();
    assert_eq!((e.line, e.col), (1, 15));
    assert!(
        e.message.starts_with("version number 1.2 is too high"),
        "{}",
        e.message
    );
    // A huge version is shown as a number, not as its 309 digits.
    let e = parse_scene("SBT-raytracer 1e308", "t.ray", None).unwrap_err();
    assert_eq!(
        e.message,
        "version number 1e308 is too high; only able to parse v1.1 and below"
    );
    let e = parse_scene("SBT-raytracer x", "t.ray", None).unwrap_err();
    assert_eq!((e.line, e.col), (1, 15));
    assert_eq!(
        e.message,
        "expected a number after 'SBT-raytracer', found 'x'"
    );
    // 1.1 is the highest accepted; comments may precede the header.
    assert!(parse_scene("// hi\n/* x */ SBT-raytracer 1.1", "t.ray", None).is_ok());
    let e = parse_scene("", "t.ray", None).unwrap_err();
    assert!(e.message.ends_with("found end of file"), "{}", e.message);
}

#[test]
fn display_is_one_line_with_location() {
    let e = parse_scene("SBT-raytracer 1.0\n  spehre {}", "dir/s.ray", None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "dir/s.ray:2:3: unknown keyword 'spehre' at top level; did you mean 'sphere'?"
    );
    let e = SceneError {
        file: "a\nb".into(),
        line: 1,
        col: 2,
        message: "x\ny".into(),
    };
    // Control characters are escaped, a newline included: still one line, and nothing lost.
    assert_eq!(e.to_string(), "a\\nb:1:2: x\\ny");
    let e = load_scene(Path::new("/nonexistent/raystep/x.ray")).unwrap_err();
    assert_eq!(e.line, 0);
    let shown = e.to_string();
    assert!(
        shown.starts_with("/nonexistent/raystep/x.ray: cannot read: "),
        "{shown}"
    );
    assert!(!shown.contains('\n'));
}

#[test]
fn top_level_errors() {
    assert_err(
        "spehre { }",
        2,
        1,
        "unknown keyword 'spehre' at top level; did you mean 'sphere'?",
    );
    let (_, _, m) = error("teapot { }");
    assert_eq!(m, "unknown keyword 'teapot' at top level");
    assert_err(
        "( 1 )",
        2,
        1,
        "expected a camera, light, material, geometry or transform at top level, found '('",
    );
    assert_err(
        "\"sphere\" {}",
        2,
        1,
        "expected a keyword at top level, found string \"sphere\"",
    );
    assert_err("height = 1;", 2, 1, "'height' is not allowed at top level");
    // Lexer errors come through with positions too.
    assert_err(
        "translate(1-2,0,0, sphere{})",
        2,
        11,
        "malformed number '1-2'",
    );
    assert_err(
        "translate(1E6,0,0, sphere{})",
        2,
        12,
        "expected ',' after a number in 'translate', found 'E6'",
    );
    assert_err(
        "translate(+1,0,0, sphere{})",
        2,
        11,
        "unexpected character '+'",
    );
    assert_err(
        "scale(1e999, sphere{})",
        2,
        7,
        "number '1e999' is out of range",
    );
}

#[test]
fn stray_semicolons_comments_and_aliases() {
    let s = scene(
        ";;\n// comment\npoint_light /* c */ { position = (1,2,3) colour = (1,1,1) };\n\
         polymesh { points = ((0,0,0),(1,0,0),(0,1,0)) faces = ((0,1,2)) gennormals };;",
    );
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].color(), DVec3::ONE);
    assert_eq!(mesh_of(only_object(&s)).triangles, vec![[0, 1, 2]]);
    assert_eq!(s.name, "t.ray");
}

// ----- extensions --------------------------------------------------------------------------------

#[test]
fn extensions_are_reported_wherever_they_appear() {
    let (l, c, m) = error("spot_light { position = (0,0,0); }");
    assert_eq!((l, c), (2, 1));
    assert_eq!(
        m,
        "unsupported extension 'spot_light' (from another course's copy of the project); \
         raystep supports SBT-raytracer 1.0 as the UW course defines it"
    );
    assert_err(
        "camera { focaldistance = 3; }",
        2,
        10,
        "unsupported extension 'focaldistance'",
    );
    assert_err("scale(2, torus {})", 2, 10, "unsupported extension 'torus'");
    assert_err("{ csg { } }", 2, 3, "unsupported extension 'csg'");
    // `objfile` is supported now (a raystep extension); without a scene file on disk it is an
    // error at the keyword.
    assert_err(
        "polymesh { objfile = \"a.obj\"; }",
        2,
        12,
        "cannot load OBJ file 'a.obj': objfile needs a scene file on disk",
    );
    assert_err(
        "point_light { light_radius = 1; }",
        2,
        15,
        "unsupported extension 'light_radius'",
    );
    assert_err(
        "sphere { material = { bump = map(\"b.png\"); } }",
        2,
        23,
        "unsupported extension 'bump'",
    );
}

// ----- attribute and value errors ----------------------------------------------------------------

#[test]
fn attribute_syntax_errors() {
    assert_err(
        "sphere { material = { diffuse (1,1,1) } }",
        2,
        31,
        "expected '=' after 'diffuse', found '('",
    );
    assert_err(
        "sphere { height = 1; }",
        2,
        10,
        "'height' is not allowed in a sphere",
    );
    assert_err(
        "material { difuse = (1,1,1); }",
        2,
        12,
        "unknown keyword 'difuse' in a material; did you mean 'diffuse'?",
    );
    assert_err(
        "camera { position = (1,2); }",
        2,
        25,
        "expected ',' in 'position' (3 numbers), found ')'",
    );
    assert_err(
        "camera { position = (1,2,3,4); }",
        2,
        27,
        "expected ')' to close 'position' (3 numbers), found ','",
    );
    assert_err(
        "camera { fov = (1); }",
        2,
        16,
        "expected a number after 'fov =', found '('",
    );
    assert_err(
        "cylinder { capped = 1; }",
        2,
        21,
        "expected 'true' or 'false' after 'capped =', found '1'",
    );
    assert_err(
        "sphere { material = 5; }",
        2,
        21,
        "expected '{' or a material name after 'material =', found '5'",
    );
    assert_err(
        "sphere { material = { diffuse = 0.5; } }",
        2,
        33,
        "expected '(' or 'map(...)' after 'diffuse =', found '0.5'",
    );
    assert_err(
        "material { shininess = (1,1,1); }",
        2,
        24,
        "expected a number or 'map(...)' after 'shininess =', found '('",
    );
    assert_err(
        "point_light { colr = (1,1,1); }",
        2,
        15,
        "unknown keyword 'colr' in point_light; did you mean 'color'?",
    );
    assert_err("camera ( )", 2, 8, "expected '{' after 'camera', found '('");
    assert_err(
        "sphere {",
        2,
        9,
        "expected '}' to close the sphere opened at 2:8, found end of file",
    );
    assert_err(
        "{ sphere {} ",
        2,
        13,
        "expected '}' to close the group opened at 2:1, found end of file",
    );
    assert_err(
        "{ camera {} }",
        2,
        3,
        "'camera' is not allowed inside a group",
    );
    assert_err(
        "trimesh { faces = ((0,1,2) (0,2,3)); }",
        2,
        28,
        "expected ',' or ')' in the faces list, found '('",
    );
    assert_err(
        "trimesh { faces = ((0,1,)); }",
        2,
        25,
        "expected a number as a face index, found ')'",
    );
}

#[test]
fn light_errors() {
    assert_err(
        "point_light { position = (0,0,0); position = (1,1,1); color = (1,1,1); }",
        2,
        35,
        "repeated 'position' attribute",
    );
    assert_err(
        "point_light { color = (1,1,1); }",
        2,
        1,
        "point_light needs 'position'",
    );
    assert_err(
        "point_light { position = (1,1,1); }",
        2,
        1,
        "point_light needs 'color'",
    );
    assert_err(
        "directional_light { direction = (0,0,-1); }",
        2,
        1,
        "directional_light needs 'color'",
    );
    assert_err(
        "directional_light { color = (1,1,1); }",
        2,
        1,
        "directional_light needs 'direction'",
    );
    assert_err(
        "directional_light { direction = (0,0,0); color = (1,1,1); }",
        2,
        33,
        "directional_light direction is zero",
    );
    assert_err("ambient_light { }", 2, 1, "ambient_light needs 'color'");
    assert_err(
        "ambient_light { color = (1,1,1); colour = (1,1,1); }",
        2,
        34,
        "repeated 'colour' attribute",
    );
}

#[test]
fn transform_errors() {
    assert_err(
        "translate(1,2,3)",
        2,
        16,
        "expected ',' after a number in 'translate', found ')'",
    );
    assert_err(
        "translate(1,2,3, sphere{} box{})",
        2,
        27,
        "expected ')' to close 'translate' (it wraps exactly one item), found 'box'",
    );
    assert_err(
        "scale(1,2, sphere{})",
        2,
        12,
        "expected a number in 'scale', found 'sphere'",
    );
    assert_err(
        "rotate(1,0,0,1, 5)",
        2,
        17,
        "expected geometry, a transform or '{' as the child of 'rotate', found '5'",
    );
    assert_err("scale(0, sphere {})", 2, 1, "transform is singular");
    assert_err(
        "translate(1,0,0, scale(1,0,1, box{}))",
        2,
        18,
        "transform is singular",
    );
    // Each factor alone is fine; their product overflows the determinant. That is not singular,
    // and the message does not say it is.
    assert_err(
        "scale(1e100, scale(1e100, box{}))",
        2,
        14,
        "transform is too large to invert (its determinant overflows)",
    );
    assert_err(
        "scale(1e200, sphere{})",
        2,
        1,
        "transform is too large to invert",
    );
    // Underflow to a zero determinant is singular in f64.
    assert_err("scale(1e-200, sphere{})", 2, 1, "transform is singular");
    assert_err("rotate(0,0,0,1, sphere{})", 2, 1, "rotation axis is zero");
    assert_err(
        "transform((1,0,0,0),(0,1,0,0),(0,0,0,0),(0,0,0,1), sphere{})",
        2,
        1,
        "transform is singular",
    );
}

#[test]
fn nesting_depth_is_capped() {
    let body = "{".repeat(300);
    let (l, c, m) = error(&body);
    assert_eq!((l, c), (2, 257));
    assert!(m.starts_with("nesting too deep"), "{m}");
    let body = format!(
        "{}sphere{{}}{}",
        "translate(0,0,0,".repeat(1000),
        ")".repeat(1000)
    );
    let (l, c, m) = error(&body);
    // The 257th `translate` starts at column 1 + 256 * 16.
    assert_eq!((l, c), (2, 1 + 256 * 16));
    assert!(m.starts_with("nesting too deep"), "{m}");
    // 256 levels are fine.
    let body = format!("{}sphere{{}}{}", "{".repeat(255), "}".repeat(255));
    assert_eq!(scene(&body).objects.len(), 1);
}

#[test]
fn camera_value_errors() {
    assert_err(
        "camera { fov = 180; }",
        2,
        16,
        "fov must be between 0 and 180 degrees, found 180",
    );
    assert_err(
        "camera { fov = 0; }",
        2,
        16,
        "fov must be between 0 and 180 degrees, found 0",
    );
    assert_err("camera { fov = -5; }", 2, 16, "found -5");
    assert_err(
        "camera { aspectratio = 0; }",
        2,
        24,
        "aspectratio must be positive, found 0",
    );
    assert_err(
        "camera { viewdir = (0,0,-1); }",
        2,
        10,
        "camera 'viewdir' needs 'updir' too",
    );
    assert_err(
        "camera { updir = (0,1,0); }",
        2,
        10,
        "camera 'updir' needs 'viewdir' (or 'look_at') too",
    );
    assert_err(
        "camera { viewdir = (0,1,0); updir = (0,2,0); }",
        2,
        10,
        "zero or parallel",
    );
    assert_err(
        "camera { position = (1,2,3); look_at = (1,2,3); }",
        2,
        30,
        "camera cannot look at its own position",
    );
    assert_err(
        "camera { quaternian = (0,0,0,0); }",
        2,
        23,
        "camera quaternian is zero",
    );
    // Not zero: its length overflows.
    assert_err(
        "camera { quaternian = (1e308,1e308,0,0); }",
        2,
        23,
        "camera quaternian is too large to normalize",
    );
}

#[test]
fn shape_value_errors() {
    assert_err(
        "cone { height = 0; }",
        2,
        17,
        "cone height must be positive, found 0",
    );
    assert_err(
        "cone { height = -1; }",
        2,
        17,
        "cone height must be positive, found -1",
    );
}

// ----- meshes ------------------------------------------------------------------------------------

const TRI: &str = "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); ";

#[test]
fn mesh_errors() {
    assert_err(
        &format!("{TRI}faces = ((0,1,3)); }}"),
        2,
        56,
        "bad face in trimesh: (0, 1, 3): index 3 is out of range for 3 points",
    );
    assert_err(
        &format!("{TRI}faces = ((0,-1,2)); }}"),
        2,
        56,
        "bad face in trimesh: (0, -1, 2): negative index -1",
    );
    assert_err(
        &format!("{TRI}faces = ((0,1)); }}"),
        2,
        56,
        "faces must have at least 3 vertices, found 2",
    );
    assert_err(
        &format!("{TRI}normals = ((0,0,1)); }}"),
        2,
        47,
        "bad trimesh: wrong number of normals: 1 for 3 points",
    );
    assert_err(
        &format!("{TRI}texture_uv = ((0,0)); }}"),
        2,
        47,
        "wrong number of texture_uv entries: 1 for 3 points",
    );
    assert_err(
        &format!("{TRI}materials = ({{}}); }}"),
        2,
        47,
        "wrong number of materials: 1 for 3 points",
    );
    // Faces before points are fine, but a face is checked against the final point count.
    assert_err(
        "trimesh { faces = ((0,1,2)); }",
        2,
        20,
        "index 0 is out of range for 0 points",
    );
}

#[test]
fn fan_triangulation_and_faces_before_points() {
    let s = scene(
        "polymesh { faces = ((0,1,2,3,4), (4,3,2)); \
         points = ((0,0,0),(1,0,0),(1,1,0),(0.5,1.5,0),(0,1,0)); }",
    );
    let m = mesh_of(only_object(&s));
    assert_eq!(
        m.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 2]]
    );
    assert_eq!(m.positions.len(), 5);
    assert_eq!(m.positions[3], DVec3::new(0.5, 1.5, 0.0));
    assert!(m.normals.is_none() && m.materials.is_none() && m.uvs.is_none());
    // Indices are truncated like C's (int) cast.
    let s = scene(&format!("{TRI}faces = ((0.9, 1.5, 2.99)); }}"));
    assert_eq!(mesh_of(only_object(&s)).triangles, vec![[0, 1, 2]]);
}

#[test]
fn gennormals_uses_the_unit_face_normals_of_adjacent_faces() {
    // Face (0,1,2) has normal +z, face (0,3,1) has normal +y; vertices 0 and 1 share both.
    let s = scene(
        "trimesh { gennormals; points = ((0,0,0),(1,0,0),(0,1,0),(0,0,1)) \
         faces = ((0,1,2),(0,3,1)) }",
    );
    let m = mesh_of(only_object(&s));
    let n = m.normals.clone().unwrap();
    // Directions by hand (whether `Mesh::generate_normals` renormalizes is the mesh module's call;
    // the 2014 skeleton's average would be (0, 0.5, 0.5) for vertex 0).
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert_close(n[0].normalize(), DVec3::new(0.0, h, h));
    assert_close(n[1].normalize(), DVec3::new(0.0, h, h));
    assert_close(n[2].normalize(), DVec3::Z);
    assert_close(n[3].normalize(), DVec3::Y);
    // And exactly what the mesh module computes for the same triangles.
    let mut expected = crate::mesh::Mesh {
        positions: m.positions.clone(),
        triangles: vec![[0, 1, 2], [0, 3, 1]],
        ..Default::default()
    };
    expected.generate_normals();
    assert_eq!(m.normals, expected.normals);
    assert_eq!(m.triangles, expected.triangles);
}

#[test]
fn given_normals_and_uvs_are_stored_as_written() {
    let s = scene(&format!(
        "{TRI}normals = ((0,0,2),(0,0,1),(1,1,1)); texture_uv = ((0,0),(1,0),(0.5,1)); faces = ((0,1,2)); }}"
    ));
    let m = mesh_of(only_object(&s));
    let n = m.normals.as_ref().unwrap();
    assert_eq!(n[0], DVec3::new(0.0, 0.0, 2.0));
    assert_eq!(n[2], DVec3::ONE);
    assert_eq!(m.uvs.as_ref().unwrap()[2], DVec2::new(0.5, 1.0));
}

#[test]
fn vertex_materials_inherit_from_the_mesh_material_before_them() {
    let s = scene(&format!(
        "{TRI}material = {{ diffuse = (1,0,0); }} \
         materials = ({{ specular = (0,1,0); }}, {{ }}, {{ diffuse = (0,0,1); }}); faces = ((0,1,2)); }}"
    ));
    let o = only_object(&s);
    let mats = mesh_of(o).materials.as_ref().unwrap();
    assert_eq!(konst(&mats[0].diffuse), DVec3::X);
    assert_eq!(konst(&mats[0].specular), DVec3::Y);
    assert_eq!(konst(&mats[0].reflective), DVec3::Y);
    assert_eq!(konst(&mats[1].diffuse), DVec3::X);
    assert_eq!(konst(&mats[2].diffuse), DVec3::Z);
    assert_eq!(konst(&o.material.diffuse), DVec3::X);
    // `materials` before `material`: the vertex materials start from the default.
    let s = scene(&format!(
        "{TRI}materials = ({{}}, {{}}, {{}}); material = {{ diffuse = (1,0,0); }} }}"
    ));
    let o = only_object(&s);
    assert_eq!(
        konst(&mesh_of(o).materials.as_ref().unwrap()[0].diffuse),
        DVec3::ZERO
    );
    assert_eq!(konst(&o.material.diffuse), DVec3::X);
}

// ----- materials ---------------------------------------------------------------------------------

#[test]
fn material_inheritance_from_the_current_default() {
    let s = scene(
        "material { diffuse = (1,0,0); shininess = 5; }\n\
         sphere { material = { specular = (0,1,0); index = 1.5 } }\n\
         material = { ambient = (0.1,0.1,0.1); };\n\
         box { }\n\
         square { material = { emissive = (0,0,1); } material = { diffuse = (0,1,1); } }",
    );
    let [sp, bx, sq] = &s.objects[..] else {
        panic!("3 objects expected")
    };
    assert_eq!(konst(&sp.material.diffuse), DVec3::X);
    assert_eq!(kscalar(&sp.material.shininess), 5.0);
    assert_eq!(kscalar(&sp.material.index), 1.5);
    assert_eq!(konst(&sp.material.specular), DVec3::Y);
    assert_eq!(konst(&sp.material.ambient), DVec3::ZERO);
    // The second default inherits from the first; a primitive without material copies it.
    assert_eq!(konst(&bx.material.diffuse), DVec3::X);
    assert_eq!(konst(&bx.material.ambient), DVec3::splat(0.1));
    assert_eq!(konst(&bx.material.specular), DVec3::ZERO);
    assert_eq!(kscalar(&bx.material.index), 1.0);
    // The last `material` of a primitive wins, and starts from the default, not the earlier one.
    assert_eq!(konst(&sq.material.diffuse), DVec3::new(0.0, 1.0, 1.0));
    assert_eq!(konst(&sq.material.emissive), DVec3::ZERO);
    assert_eq!(konst(&sq.material.ambient), DVec3::splat(0.1));
}

#[test]
fn untouched_material_is_the_course_default() {
    let s = scene("sphere {}");
    assert_eq!(*only_object(&s).material, Material::default());
}

#[test]
fn reflective_defaults_to_specular_in_all_three_orders() {
    let s = scene(
        "sphere { material = { reflective = (0.1,0.1,0.1); specular = (0.5,0.5,0.5); } }\n\
         sphere { material = { specular = (0.5,0.5,0.5); reflective = (0.1,0.1,0.1); } }\n\
         sphere { material = { specular = (0.5,0.5,0.5); } }\n\
         material { reflective = (0.3,0.3,0.3); }\n\
         sphere { material = { specular = (0.5,0.5,0.5); } }\n\
         sphere { material = { diffuse = (1,1,1); } }",
    );
    let kr: Vec<DVec3> = s
        .objects
        .iter()
        .map(|o| konst(&o.material.reflective))
        .collect();
    assert_eq!(
        kr[0],
        DVec3::splat(0.1),
        "reflective then specular keeps reflective"
    );
    assert_eq!(
        kr[1],
        DVec3::splat(0.1),
        "specular then reflective overrides"
    );
    assert_eq!(kr[2], DVec3::splat(0.5), "specular alone sets reflective");
    assert_eq!(
        kr[3],
        DVec3::splat(0.5),
        "a child's specular overwrites the inherited reflective"
    );
    assert_eq!(
        kr[4],
        DVec3::splat(0.3),
        "without specular the inherited reflective stays"
    );
}

#[test]
fn named_materials_both_syntaxes_and_references() {
    let s = scene(
        "material = { name red; diffuse = (1,0,0); }\n\
         material { name = \"blue\"; diffuse = (0,0,1); }\n\
         sphere { material = red; }\n\
         sphere { material = \"blue\" }\n\
         sphere { }\n\
         material = red;\n\
         box { }\n\
         sphere { material { name = \"\"; diffuse = (0,1,0); } }\n\
         sphere { material = { name = \"\"; } }",
    );
    let d: Vec<DVec3> = s
        .objects
        .iter()
        .map(|o| konst(&o.material.diffuse))
        .collect();
    assert_eq!(
        d,
        vec![DVec3::X, DVec3::Z, DVec3::Z, DVec3::X, DVec3::Y, DVec3::X]
    );
    assert_err(
        "sphere { material = foo; }",
        2,
        21,
        "unknown material 'foo'",
    );
    assert_err(
        "material { name a; } material { name a; }",
        2,
        38,
        "redefinition of material 'a'",
    );
    // A reference is the named material itself, not re-parented on the current default.
    let s = scene(
        "material { name m; specular = (0,1,0); }\nmaterial { diffuse = (1,0,0); }\nsphere { material = m; }",
    );
    assert_eq!(konst(&only_object(&s).material.diffuse), DVec3::ZERO);
}

#[test]
fn group_material_sets_the_default_for_the_rest_of_the_group() {
    let s = scene(
        "{ sphere {} material = { diffuse = (0,1,0); } sphere {} { box {} } material { ambient = (1,1,1); } cone {} }\n\
         square {}",
    );
    let d: Vec<DVec3> = s
        .objects
        .iter()
        .map(|o| konst(&o.material.diffuse))
        .collect();
    assert_eq!(
        d,
        vec![DVec3::ZERO, DVec3::Y, DVec3::Y, DVec3::Y, DVec3::ZERO]
    );
    assert_eq!(konst(&s.objects[3].material.ambient), DVec3::ONE);
    assert_eq!(konst(&s.objects[4].material.ambient), DVec3::ZERO);
}

// ----- textures ----------------------------------------------------------------------------------

#[test]
fn textures_need_a_directory() {
    assert_err(
        "sphere { material = { diffuse = map(\"x.png\"); } }",
        2,
        33,
        "cannot load texture 'x.png': textures need a scene file on disk",
    );
}

#[test]
fn textures_load_bottom_row_first_and_are_shared() {
    let dir = temp_dir("tex");
    // Top row: red, green; bottom row: blue, (255, 128, 0).
    let img = image::RgbImage::from_fn(2, 2, |x, y| match (x, y) {
        (0, 0) => image::Rgb([255, 0, 0]),
        (1, 0) => image::Rgb([0, 255, 0]),
        (0, 1) => image::Rgb([0, 0, 255]),
        _ => image::Rgb([255, 128, 0]),
    });
    img.save(dir.join("t.png")).unwrap();
    std::fs::write(dir.join("broken.png"), b"not an image").unwrap();
    let src = format!(
        "{H}sphere {{ material = {{ diffuse = map(\"t.png\"); shininess = map(t.png) }} }}\n\
         box {{ material = {{ emissive = map(\"t.png\") }} }}"
    );
    // `map(t.png)`: a bare word cannot contain '.', so this is a lexer error...
    assert!(parse_scene(&src, "s.ray", Some(&dir)).is_err());
    let src = format!(
        "{H}sphere {{ material = {{ diffuse = map(\"t.png\"); shininess = map(\"t.png\") }} }}\n\
         box {{ material = {{ emissive = map(\"t.png\") }} }}"
    );
    let s = parse_scene(&src, "s.ray", Some(&dir)).unwrap();
    let ColorParam::Map(t) = &s.objects[0].material.diffuse else {
        panic!("no map")
    };
    assert_eq!((t.width(), t.height(), t.name.as_str()), (2, 2, "t.png"));
    assert_eq!(t.texel(0, 0), DVec3::new(0.0, 0.0, 1.0)); // bottom-left
    assert_eq!(t.texel(1, 0), DVec3::new(1.0, 128.0 / 255.0, 0.0)); // bottom-right
    assert_eq!(t.texel(0, 1), DVec3::new(1.0, 0.0, 0.0)); // top-left
    assert_eq!(t.texel(1, 1), DVec3::new(0.0, 1.0, 0.0)); // top-right
    // Stored as the file's bytes: 3 per texel.
    assert_eq!(t.memory_bytes(), 2 * 2 * 3);
    let ColorParam::Map(t2) = &s.objects[1].material.emissive else {
        panic!("no map")
    };
    let ScalarParam::Map(t3) = &s.objects[0].material.shininess else {
        panic!("no map")
    };
    assert!(
        Arc::ptr_eq(t, t2) && Arc::ptr_eq(t, t3),
        "the same file is loaded once"
    );

    let src =
        format!("{H}sphere {{}}\nsquare {{ material {{ diffuse = map(\"missing.bmp\"); }} }}");
    let e = parse_scene(&src, "s.ray", Some(&dir)).unwrap_err();
    assert_eq!((e.line, e.col), (3, 31));
    assert!(
        e.message.starts_with("cannot load texture 'missing.bmp': "),
        "{}",
        e.message
    );
    let src = format!("{H}sphere {{ material {{ diffuse = map(\"broken.png\"); }} }}");
    let e = parse_scene(&src, "s.ray", Some(&dir)).unwrap_err();
    assert_eq!((e.line, e.col), (2, 31));
    assert!(
        e.message.starts_with("cannot load texture 'broken.png': "),
        "{}",
        e.message
    );
    // load_scene reads textures next to the scene file.
    std::fs::write(dir.join("scene.ray"), src.replace("broken", "t")).unwrap();
    let s = load_scene(&dir.join("scene.ray")).unwrap();
    assert!(s.objects[0].material.uses_texture());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `w x h` PNG of one colour in `dir`.
fn write_png(dir: &Path, name: &str, w: u32, h: u32, rgb: [u8; 3]) {
    image::RgbImage::from_pixel(w, h, image::Rgb(rgb))
        .save(dir.join(name))
        .unwrap();
}

#[test]
fn texture_rows_are_stored_bottom_first_for_any_row_count() {
    let dir = temp_dir("rows");
    for (w, h) in [(2, 1), (2, 3), (3, 4), (1, 5)] {
        let px = |x: u32, y: u32| image::Rgb([x as u8, y as u8, (10 * x + y) as u8]);
        image::RgbImage::from_fn(w, h, px)
            .save(dir.join("r.png"))
            .unwrap();
        let src = format!("{H}sphere {{ material = {{ diffuse = map(\"r.png\"); }} }}");
        let s = parse_scene(&src, "s.ray", Some(&dir)).unwrap();
        let ColorParam::Map(t) = &s.objects[0].material.diffuse else {
            panic!("no map")
        };
        for y in 0..h {
            for x in 0..w {
                // Texel row 0 is the image's last (bottom) row.
                let p = px(x, h - 1 - y).0.map(|c| c as f64 / 255.0);
                assert_eq!(t.texel(x, y), DVec3::from_array(p), "{w}x{h} at {x},{y}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_texture_is_loaded_once_however_its_path_is_spelled() {
    let dir = temp_dir("spellings");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    write_png(&dir, "t.png", 4, 2, [10, 20, 30]);
    let absolute = dir.join("t.png");
    let spellings = [
        "t.png",
        "./t.png",
        "sub/../t.png",
        absolute.to_str().unwrap(),
    ];
    let body: String = spellings
        .iter()
        .map(|f| format!("sphere {{ material = {{ diffuse = map(\"{f}\"); }} }}\n"))
        .collect();
    // The budget has room for the file once, not four times.
    let limits = Limits {
        max_texels: 8,
        ..Limits::default()
    };
    let s = parse_scene_with(&format!("{H}{body}"), "s.ray", Some(&dir), &limits).unwrap();
    let maps: Vec<&Arc<crate::material::Texture>> = s
        .objects
        .iter()
        .map(|o| match &o.material.diffuse {
            ColorParam::Map(t) => t,
            _ => panic!("no map"),
        })
        .collect();
    assert_eq!(maps.len(), 4);
    assert!(maps.iter().all(|t| Arc::ptr_eq(t, maps[0])), "one texture");
    // The first spelling names it.
    assert_eq!(maps[0].name, "t.png");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn textures_share_a_budget_and_the_one_over_it_is_named() {
    let dir = temp_dir("budget");
    write_png(&dir, "a.png", 2, 2, [1, 2, 3]);
    write_png(&dir, "b.png", 3, 1, [4, 5, 6]);
    write_png(&dir, "c.png", 1, 1, [7, 8, 9]);
    let src = format!(
        "{H}sphere {{ material = {{ diffuse = map(\"a.png\"); }} }}\n\
         box {{ material = {{ ambient = map(\"b.png\"); emissive = map(\"c.png\"); }} }}\n"
    );
    let with = |max_texels| {
        let limits = Limits {
            max_texels,
            ..Limits::default()
        };
        parse_scene_with(&src, "s.ray", Some(&dir), &limits)
    };
    // 4 + 3 + 1 texels: a budget of exactly 8 is enough.
    assert!(with(8).is_ok());
    let e = with(7).unwrap_err();
    assert_eq!(
        e.to_string(),
        "s.ray:3:55: cannot load texture 'c.png': 1x1 would exceed the scene's texture budget \
         (at most 7 texels in all textures; 7 already loaded)"
    );
    let e = with(6).unwrap_err();
    assert_eq!((e.line, e.col), (3, 30));
    assert!(
        e.message
            .starts_with("cannot load texture 'b.png': 3x1 would exceed"),
        "{e}"
    );
    // The default budget is four of the largest textures.
    assert_eq!(Limits::default().max_texels, 4 * limits::MAX_TEXELS);
    let _ = std::fs::remove_dir_all(&dir);
}

// ----- objects ----------------------------------------------------------------------------------

#[test]
fn the_object_limit_is_enforced_by_the_parser_at_the_first_object_too_many() {
    let limits = Limits {
        max_objects: 3,
        ..Limits::default()
    };
    let parse = |body: &str| parse_scene_with(&format!("{H}{body}"), "t.ray", None, &limits);
    assert_eq!(
        parse("sphere {}\nbox {}\nsquare {}\n")
            .unwrap()
            .objects
            .len(),
        3
    );
    // Objects in groups and transforms count as well; the error is at the fourth.
    let e = parse("sphere {}\n{ box {}\n translate(1, 0, 0, { cone {}\n  cylinder {} }) }\n")
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.ray:5:3: too many objects: a scene may have at most 3 primitives"
    );
    // Refused before the file's end is parsed: a later syntax error is not reached.
    let e = parse("sphere {}\nsphere {}\nsphere {}\nsphere {}\nsphere { foo = 1; }\n").unwrap_err();
    assert_eq!((e.line, e.col), (5, 1), "{e}");
    // No limit is hit by the course's scenes: the default is two million.
    assert_eq!(Limits::default().max_objects, 1 << 21);
}

/// Objects are small: a scene of a million primitives is a million of each of these.
#[test]
fn objects_and_their_descriptions_are_small() {
    use std::mem::size_of;
    assert!(size_of::<Object>() <= 80, "{}", size_of::<Object>());
    assert!(size_of::<TopItem>() <= 40, "{}", size_of::<TopItem>());
    assert!(size_of::<Node>() <= 32, "{}", size_of::<Node>());
    let prim = size_of::<desc::PrimitiveDesc>();
    assert!(prim <= 104, "{prim}");
    let transform = size_of::<desc::TransformDesc>();
    assert!(transform <= 80, "{transform}");
}

#[test]
fn objects_share_the_default_material_and_equal_transforms() {
    let s = scene(
        "sphere {}\nbox {}\nsphere { material = { diffuse = (1, 0, 0); } }\n\
         material = { diffuse = (0, 1, 0); }\nsquare {}\ncone {}\n\
         translate(1, 2, 3, { sphere {} box {} })\ntranslate(1, 2, 3, sphere {})\n\
         translate(1, 2, 4, sphere {})\nsphere {}\n",
    );
    let o = &s.objects;
    assert_eq!(o.len(), 10);
    let same_material = |a: usize, b: usize| Arc::ptr_eq(&o[a].material, &o[b].material);
    // 0-1 have the first default, 3-9 the second; 2 has its own.
    assert!(same_material(0, 1) && (3..9).all(|i| same_material(i, i + 1)));
    assert!(!same_material(0, 2) && !same_material(1, 3) && !same_material(2, 3));
    assert_eq!(*o[0].material, Material::default());
    assert_eq!(konst(&o[3].material.diffuse), DVec3::Y);
    let same_transform = |a: usize, b: usize| Arc::ptr_eq(&o[a].transform, &o[b].transform);
    // Consecutive objects with the same matrix share it, wherever it comes from.
    assert!((0..4).all(|i| same_transform(i, i + 1)));
    assert!(same_transform(5, 6) && same_transform(6, 7));
    assert!(!same_transform(4, 5) && !same_transform(7, 8) && !same_transform(8, 9));
    // A shared transform is the one each object would have had.
    for obj in o {
        let own = crate::scene::Transform::new(obj.transform.world_from_object).unwrap();
        assert_eq!(*obj.transform, own);
    }
    assert!(o[9].transform.is_identity);
    assert_eq!(
        o[9].transform.point_to_world(DVec3::ZERO),
        DVec3::ZERO,
        "back to the identity"
    );
    assert_eq!(
        o[8].transform.point_to_world(DVec3::ZERO),
        DVec3::new(1.0, 2.0, 4.0)
    );
}

// ----- transforms --------------------------------------------------------------------------------

#[test]
fn transforms_compose_parent_times_local() {
    let s = scene("translate(1,2,3, rotate(0,0,1,1.5707963267948966, scale(2, sphere{})))");
    let t = *only_object(&s).transform;
    // (1,0,0) -> scale (2,0,0) -> rotate +90 deg about z (0,2,0) -> translate (1,4,3).
    assert_close(t.point_to_world(DVec3::X), DVec3::new(1.0, 4.0, 3.0));
    // (0,1,0) -> (0,2,0) -> (-2,0,0) -> (-1,2,3).
    assert_close(t.point_to_world(DVec3::Y), DVec3::new(-1.0, 2.0, 3.0));
    assert_close(t.point_to_object(DVec3::new(1.0, 4.0, 3.0)), DVec3::X);
    assert!(!t.is_identity);
    // The other order gives a different point: scale(2, translate(1,0,0, ...)) maps 0 to (2,0,0).
    let s = scene("scale(2, translate(1,0,0, box{}))");
    assert_close(
        only_object(&s).transform.point_to_world(DVec3::ZERO),
        DVec3::new(2.0, 0.0, 0.0),
    );
}

#[test]
fn scale_forms_rotate_radians_and_matrix_rows() {
    let s = scene(
        "scale(1,2,3, box{})\nscale(2, box{});\nrotate(2,0,0,3.141592653589793, box{})\n\
         transform((0,-1,0,5),(1,0,0,6),(0,0,1,7),(0,0,0,1), box{})\nbox{}",
    );
    let p = |i: usize, v: DVec3| s.objects[i].transform.point_to_world(v);
    assert_close(p(0, DVec3::ONE), DVec3::new(1.0, 2.0, 3.0));
    assert_close(p(1, DVec3::ONE), DVec3::splat(2.0));
    // Half a turn about x (axis normalized): y -> -y.
    assert_close(p(2, DVec3::Y), DVec3::new(0.0, -1.0, 0.0));
    // Rows act on column vectors: (1,0,0) -> (row0.p, row1.p, row2.p) + translation = (5, 7, 7).
    assert_close(p(3, DVec3::X), DVec3::new(5.0, 7.0, 7.0));
    assert_close(p(3, DVec3::ZERO), DVec3::new(5.0, 6.0, 7.0));
    assert!(s.objects[4].transform.is_identity);
    // Groups share their parent transform.
    let s = scene("translate(0,0,1, { sphere{} translate(1,0,0, box{}) })");
    assert_close(s.objects[0].transform.point_to_world(DVec3::ZERO), DVec3::Z);
    assert_close(
        s.objects[1].transform.point_to_world(DVec3::ZERO),
        DVec3::new(1.0, 0.0, 1.0),
    );
}

// ----- shapes ------------------------------------------------------------------------------------

#[test]
fn shapes_defaults_and_cone_radius_rules() {
    let s = scene(
        "cylinder {}\ncylinder { capped = false; }\ncone {}\n\
         cone { height = 2; bottom_radius = -2; top_radius = 0.00001; capped = false }",
    );
    assert!(matches!(
        s.objects[0].shape,
        Shape::Cylinder { capped: true }
    ));
    assert!(matches!(
        s.objects[1].shape,
        Shape::Cylinder { capped: false }
    ));
    let Shape::Cone {
        height,
        bottom_radius,
        top_radius,
        capped,
    } = s.objects[2].shape
    else {
        panic!()
    };
    assert_eq!(
        (height, bottom_radius, top_radius, capped),
        (1.0, 1.0, 1e-4, true)
    );
    let Shape::Cone {
        height,
        bottom_radius,
        top_radius,
        capped,
    } = s.objects[3].shape
    else {
        panic!()
    };
    assert_eq!(
        (height, bottom_radius, top_radius, capped),
        (2.0, 2.0, 1e-4, false)
    );
    // Object spans are the primitive keywords.
    assert_eq!((s.objects[3].span.line, s.objects[3].span.col), (5, 1));
    let s = scene("  translate(0,0,0,\n    square {})");
    assert_eq!((s.objects[0].span.line, s.objects[0].span.col), (3, 5));
}

// ----- camera ------------------------------------------------------------------------------------

#[test]
fn camera_defaults() {
    let c = scene("").camera;
    assert_eq!(c.eye, DVec3::ZERO);
    assert_close(c.look, DVec3::NEG_Z);
    assert_close(c.u, DVec3::X);
    assert_close(c.v, DVec3::Y);
    assert_eq!((c.aspect, c.normalized_height), (1.0, 1.0));
    let c = scene("camera { }").camera;
    assert_close(c.look, DVec3::NEG_Z);
}

#[test]
fn camera_fov_aspect_and_orthonormal_basis() {
    // fov 90: normalized height 2 tan 45 = 2; aspect 2 makes u twice as long again.
    let c = scene("camera { position = (1,2,3); fov = 90; aspectratio = 2; }").camera;
    assert_eq!(c.eye, DVec3::new(1.0, 2.0, 3.0));
    assert!((c.normalized_height - 2.0).abs() < 1e-12);
    assert_close(c.u, DVec3::new(4.0, 0.0, 0.0));
    assert_close(c.v, DVec3::new(0.0, 2.0, 0.0));
    // Non-unit, non-orthogonal viewdir/updir: z = (0,0,1), x = up x z = (1,0,0), y = z x x = (0,1,0).
    let c = scene("camera { viewdir = (0,0,-2); updir = (0,1,1); }").camera;
    assert_close(c.look, DVec3::NEG_Z);
    assert_close(c.u, DVec3::X);
    assert_close(c.v, DVec3::Y);
    // Looking along +x with +y up: right is +z.
    let c = scene("camera { updir = (0,3,0) viewdir = (5,0,0) }").camera;
    assert_close(c.look, DVec3::X);
    assert_close(c.u, DVec3::Z);
    assert_close(c.v, DVec3::Y);
}

#[test]
fn camera_look_at() {
    let c = scene("camera { position = (0,0,5); look_at = (0,0,0); }").camera;
    assert_close(c.look, DVec3::NEG_Z);
    assert_close(c.u, DVec3::X);
    let c = scene("camera { look_at = (1,0,0); }").camera;
    assert_close(c.look, DVec3::X);
    assert_close(c.u, DVec3::Z);
    assert_close(c.v, DVec3::Y);
    // Straight down: up becomes (1,0,0); z = (0,1,0), x = X x z = (0,0,1), y = z x x = (1,0,0).
    let c = scene("camera { position = (0,5,0); look_at = (0,0,0); }").camera;
    assert_close(c.look, DVec3::NEG_Y);
    assert_close(c.u, DVec3::Z);
    assert_close(c.v, DVec3::X);
    // With updir: z = (0,0,1), x = (1,0,0) x z = (0,-1,0), y = z x x = (1,0,0).
    let c = scene("camera { look_at = (0,0,-3); updir = (1,0,0); }").camera;
    assert_close(c.look, DVec3::NEG_Z);
    assert_close(c.u, DVec3::NEG_Y);
    assert_close(c.v, DVec3::X);
    assert_err(
        "camera { look_at = (0,0,-3); viewdir = (0,0,-1); updir = (0,1,0) }",
        2,
        10,
        "both 'look_at' and 'viewdir'",
    );
}

#[test]
fn camera_quaternian() {
    let c = scene("camera { quaternian = (1,0,0,0); }").camera;
    assert_close(c.look, DVec3::NEG_Z);
    assert_close(c.u, DVec3::X);
    // 90 degrees about +y, given unnormalized as (r,i,j,k) = (2,0,2,0): -z turns to -x.
    let c = scene("camera { quaternian = (2,0,2,0); }").camera;
    assert_close(c.look, DVec3::NEG_X);
    assert_close(c.v, DVec3::Y);
    assert_close(c.u, DVec3::NEG_Z);
    // A later viewdir/updir overrides it.
    let c = scene("camera { quaternian = (2,0,2,0); viewdir = (0,0,-1); updir = (0,1,0) }").camera;
    assert_close(c.look, DVec3::NEG_Z);
}

// ----- lights ------------------------------------------------------------------------------------

#[test]
fn lights_defaults_normalization_and_ambient_sum() {
    let s = scene(
        "point_light { position = (1,2,3); color = (1,0.5,0.25); }\n\
         point_light { position = (0,0,0); colour = (1,1,1); constant_attenuation_coeff = 0.25; \
         linear_attenuation_coeff = 0.5; quadratic_attenuation_coeff = 0; }\n\
         directional_light { direction = (0,0,-2); color = (1,1,1); }\n\
         ambient_light { color = (0.125,0.25,0.5); }\nambient_light { colour = (0.125,0.125,0.125) }",
    );
    assert_eq!(
        s.lights[0],
        Light::Point {
            position: DVec3::new(1.0, 2.0, 3.0),
            color: DVec3::new(1.0, 0.5, 0.25),
            constant: 0.0,
            linear: 0.0,
            quadratic: 1.0
        }
    );
    let Light::Point {
        constant,
        linear,
        quadratic,
        ..
    } = s.lights[1]
    else {
        panic!()
    };
    assert_eq!((constant, linear, quadratic), (0.25, 0.5, 0.0));
    assert_eq!(
        s.lights[2],
        Light::Directional {
            direction: DVec3::NEG_Z,
            color: DVec3::ONE
        }
    );
    assert_eq!(s.ambient, DVec3::new(0.25, 0.375, 0.625));
    assert_eq!(s.lights.len(), 3);
}

// ----- phase 1 on its own ------------------------------------------------------------------------

#[test]
fn description_keeps_structure_and_spans() {
    let src = "SBT-raytracer 1.0\nscale(1, 2, 3,\n  sphere { })\nmaterial = m;";
    let d = parse_description(src, "d.ray").unwrap();
    assert_eq!(d.version.value, 1.0);
    assert_eq!(d.items.len(), 2);
    let TopItem::Node(Node::Transform(t)) = &d.items[0] else {
        panic!("{:?}", d.items[0])
    };
    assert_eq!((t.span.line, t.span.col), (2, 1));
    assert_eq!(t.kind, TransformKind::Scale(DVec3::new(1.0, 2.0, 3.0)));
    let Node::Primitive(p) = &t.child else {
        panic!()
    };
    assert_eq!((p.span.line, p.span.col), (3, 3));
    // Phase 1 does not resolve names: the unknown `m` is only an error in phase 2.
    assert!(
        matches!(&d.items[1], TopItem::DefaultMaterial(m) if matches!(&**m, desc::MaterialRef::Named(n) if n.value == "m"))
    );
    let e = parse_scene(src, "d.ray", None).unwrap_err();
    assert_eq!(
        (e.line, e.col, e.message.as_str()),
        (4, 12, "unknown material 'm'")
    );
}

#[test]
fn more_parser_error_paths() {
    assert_err(
        "sphere { name = 5 }",
        2,
        17,
        "expected a name after 'name =', found '5'",
    );
    assert_err(
        "sphere { material = { diffuse = map(5) } }",
        2,
        37,
        "expected a name in 'map(...)', found '5'",
    );
    assert_err(
        "sphere { material = { diffuse = map(\"x\" } }",
        2,
        41,
        "expected ')' to close 'map(...)', found '}'",
    );
    assert_err(
        "trimesh { points = 5 }",
        2,
        20,
        "expected '(' to start the points list, found '5'",
    );
    assert_err(
        "trimesh { points = ((0,0,0) (1,1,1)) }",
        2,
        29,
        "expected ',' or ')' in the points list, found '('",
    );
    assert_err(
        "trimesh { texture_uv = ((0,0,0)) }",
        2,
        29,
        "expected ')' to close an entry of 'texture_uv' (2 numbers), found ','",
    );
    assert_err(
        "transform((1,0,0),(0,1,0,0),(0,0,1,0),(0,0,0,1), box{})",
        2,
        17,
        "expected ',' in row 1 of 'transform' (4 numbers), found ')'",
    );
    assert_err(
        "transform((1,0,0,0) (0,1,0,0)",
        2,
        21,
        "expected ',' after row 1 of 'transform', found '('",
    );
    assert_err(
        "translate 1,2,3",
        2,
        11,
        "expected '(' after 'translate', found '1'",
    );
    assert_err("sphere ( )", 2, 8, "expected '{' after 'sphere', found '('");
    assert_err(
        "trimesh { materials = (5) }",
        2,
        24,
        "expected '{' or a material name in 'materials', found '5'",
    );
    assert_err(
        "{ 5 }",
        2,
        3,
        "expected geometry, a transform, 'material' or '}' in a group, found '5'",
    );
    assert_err(
        "sphere { 5 }",
        2,
        10,
        "expected a keyword in a sphere, found '5'",
    );
    assert_err(
        "camera { 5 }",
        2,
        10,
        "expected a keyword in camera, found '5'",
    );
    assert_err(
        "trimesh { points ((0,0,0)) }",
        2,
        18,
        "expected '=' after 'points', found '('",
    );
    assert_err(
        "{ \"x\" }",
        2,
        3,
        "expected a keyword inside a group, found string \"x\"",
    );
    assert_err(
        "material = ;",
        2,
        12,
        "expected '{' or a material name after 'material', found ';'",
    );
    assert_err(
        "scale(2, \"x\")",
        2,
        10,
        "expected a keyword as the child of 'scale', found string \"x\"",
    );
}

// ----- the files a scene reads, file names as bytes, what messages show --------------------------

#[test]
fn input_files_are_the_scene_its_textures_and_obj_files_each_once() {
    let dir = temp_dir("inputs");
    image::RgbImage::new(1, 1).save(dir.join("t.png")).unwrap();
    std::fs::write(dir.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let src = format!(
        "{H}sphere {{ material = {{ diffuse = map(\"t.png\"); emissive = map(\"t.png\") }} }}\n\
         polymesh {{ objfile = \"m.obj\"; }}\npolymesh {{ objfile = \"m.obj\"; }}\n"
    );
    std::fs::write(dir.join("s.ray"), &src).unwrap();
    let s = load_scene(&dir.join("s.ray")).unwrap();
    assert_eq!(
        s.input_files,
        vec![dir.join("s.ray"), dir.join("t.png"), dir.join("m.obj")]
    );
    // A scene from text reads no file of its own.
    let s = parse_scene(&src, "s.ray", Some(&dir)).unwrap();
    assert_eq!(s.input_files, vec![dir.join("t.png"), dir.join("m.obj")]);
    assert!(scene("sphere {}").input_files.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn file_names_keep_the_bytes_the_scene_gives() {
    use std::os::unix::ffi::OsStrExt;
    let dir = temp_dir("latin1");
    // `té.png` in Latin-1: the byte 0xE9, which is not UTF-8.
    let name = std::ffi::OsStr::from_bytes(b"t\xe9.png");
    image::RgbImage::new(1, 1).save(dir.join(name)).unwrap();
    let src: &[u8] = b"SBT-raytracer 1.0\n// caf\xe9\n\
        sphere { material = { diffuse = map(\"t\xe9.png\"); } }\n\
        polymesh { objfile = \"m\xe9.obj\"; }\n";
    // The texture is found; the OBJ file (missing) is named with its byte shown.
    let e = parse_scene(src, "s.ray", Some(&dir)).unwrap_err();
    assert_eq!((e.line, e.col), (4, 12));
    assert!(
        e.message
            .starts_with("cannot load OBJ file 'm\\xE9.obj': No such file"),
        "{}",
        e.message
    );
    let src = &src[..src.len() - b"polymesh { objfile = \"m\xe9.obj\"; }\n".len()];
    let s = parse_scene(src, "s.ray", Some(&dir)).unwrap();
    let ColorParam::Map(t) = &s.objects[0].material.diffuse else {
        panic!("no map")
    };
    assert_eq!(t.name, "t\\xE9.png");
    assert_eq!(s.input_files, vec![dir.join(name)]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn control_characters_from_scene_strings_are_escaped_in_messages() {
    // A title-setting sequence and a colour change, as a material name.
    let evil = "\u{1b}]0;PWNED\u{7}\u{1b}[31m";
    let escaped = "\\u{1b}]0;PWNED\\u{7}\\u{1b}[31m";
    for (body, expected) in [
        (
            format!("sphere {{ material = \"{evil}\"; }}"),
            format!("unknown material '{escaped}'"),
        ),
        (
            format!("sphere {{ material = {{ diffuse = map(\"{evil}\"); }} }}"),
            format!("cannot load texture '{escaped}': textures need a scene file on disk"),
        ),
        (
            format!("polymesh {{ objfile = \"{evil}\"; }}"),
            format!("cannot load OBJ file '{escaped}': objfile needs a scene file on disk"),
        ),
        (
            format!("\"{evil}\""),
            format!("expected a keyword at top level, found string \"{escaped}\""),
        ),
    ] {
        let e = parse_scene(&format!("{H}{body}"), "s.ray", None).unwrap_err();
        assert!(e.message.contains(&expected), "{:?}", e.message);
        let shown = e.to_string();
        assert!(!shown.chars().any(char::is_control), "{shown:?}");
    }
    // The scene's name comes from its file name.
    let s = parse_scene(H, "a\u{1b}[2J\n.ray", None).unwrap();
    assert_eq!(s.name, "a\\u{1b}[2J\\n.ray");
}

#[test]
fn huge_numbers_in_messages_are_short() {
    let (_, _, m) = error("trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,1e300)); }");
    assert_eq!(
        m,
        "bad face in trimesh: (0, 1, 1e300): index 1e300 is out of range for 3 points"
    );
    let (_, _, m) =
        error("trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,-1e300)); }");
    assert_eq!(
        m,
        "bad face in trimesh: (0, 1, -1e300): negative index -1e300"
    );
    let (_, _, m) = error("camera { fov = 1e300; }");
    assert_eq!(m, "fov must be between 0 and 180 degrees, found 1e300");
    let (_, _, m) = error("camera { aspectratio = -1e300; }");
    assert_eq!(m, "aspectratio must be positive, found -1e300");
    let (_, _, m) = error("cone { height = -1e300; }");
    assert_eq!(m, "cone height must be positive, found -1e300");
}
