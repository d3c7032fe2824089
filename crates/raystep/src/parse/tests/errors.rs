//! The header, the top level, extensions, and errors in attributes and values.

use super::*;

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
