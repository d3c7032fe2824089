//! Materials (defaults, inheritance, names) and textures.

use super::*;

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
