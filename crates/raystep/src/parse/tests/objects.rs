//! Objects, transforms, shapes and the camera.

use super::*;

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
