//! Colour modes and the preview/diagram widgets against a `Buffer`.

use super::*;

#[test]
fn auto_colour_follows_no_color_colorterm_term() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let auto = ColorChoice::Auto;
    assert_eq!(
        ColorMode::detect(auto, env(&[("COLORTERM", "truecolor"), ("TERM", "xterm")])),
        ColorMode::Truecolor
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("COLORTERM", "24bit")])),
        ColorMode::Truecolor
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "xterm-256color")])),
        ColorMode::Ansi256
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "xterm")])),
        ColorMode::Ansi16
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "dumb")])),
        ColorMode::Mono
    );
    assert_eq!(ColorMode::detect(auto, env(&[])), ColorMode::Mono);
    assert_eq!(
        ColorMode::detect(
            auto,
            env(&[
                ("NO_COLOR", "1"),
                ("COLORTERM", "truecolor"),
                ("TERM", "xterm-256color")
            ])
        ),
        ColorMode::Mono
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("NO_COLOR", ""), ("TERM", "xterm-256color")])),
        ColorMode::Ansi256,
        "empty NO_COLOR is unset"
    );
    // An explicit choice wins over the environment.
    assert_eq!(
        ColorMode::detect(ColorChoice::Ansi256, env(&[("NO_COLOR", "1")])),
        ColorMode::Ansi256
    );
    assert_eq!(
        ColorMode::detect(ColorChoice::Mono, env(&[("COLORTERM", "truecolor")])),
        ColorMode::Mono
    );
}

#[test]
fn the_256_colour_palette_by_perceived_colour() {
    // Colours of the palette are their own entries, the cube's and the ramp's.
    assert_eq!(theme::ansi256([0, 0, 0]), 16);
    assert_eq!(theme::ansi256([255, 255, 255]), 231);
    assert_eq!(theme::ansi256([255, 0, 0]), 196);
    assert_eq!(theme::ansi256([95, 135, 175]), 16 + 36 + 12 + 3);
    assert_eq!(theme::ansi256([128, 128, 128]), 232 + 12);
    assert_eq!(theme::ansi256([238, 238, 238]), 255);
    use ratatui::style::Color::Indexed;
    assert_eq!(theme::ansi16([200, 10, 10]), Indexed(1), "red");
    assert_eq!(theme::ansi16([250, 250, 250]), Indexed(15), "white");
    assert_eq!(ColorMode::Mono.color([1, 2, 3]), None);
}

#[test]
fn mono_preview_is_a_ramp_of_ink() {
    // A left-to-right gradient, rendered twice as fine as the cells (the mono preview's
    // resolution): the ink grows darkest to brightest across (the image's range is stretched
    // to the ramp), and every shade occurs.
    let mut img = raystep::imageio::Rgb8Image::new(80, 16);
    for y in 0..16 {
        for x in 0..80 {
            img.set(x, y, [(40 + x * 2) as u8; 3]);
        }
    }
    let area = Rect::new(0, 0, 40, 4);
    let mut buf = Buffer::empty(area);
    preview::PreviewView {
        image: &img,
        pw: 40,
        ph: 8,
        theme: Theme::new(ColorMode::Mono),
        marks: &[],
        colors: None,
        objects: None,
    }
    .render(area, &mut buf);
    let ink = |x: u16, y: u16| {
        let c = buf[(x, y)].symbol().chars().next().unwrap();
        let q = raystep::palette::mono_ink(c).unwrap_or_else(|| panic!("{c:?}"));
        q.iter().sum::<f32>() / 4.0
    };
    let mean = |x0: u16| {
        let mut sum = 0.0;
        for x in x0..x0 + 8 {
            for y in 0..4 {
                sum += ink(x, y);
            }
        }
        sum / 32.0
    };
    assert!(mean(0) < 0.15, "{}", mean(0));
    assert!(mean(32) > 0.85, "{}", mean(32));
    assert!(mean(0) < mean(8) && mean(8) < mean(16) && mean(16) < mean(24) && mean(24) < mean(32));
    for s in ['░', '▒', '▓', '█'] {
        assert!(buffer_text(&buf).contains(s), "{s:?}");
    }
}

/// A mono preview of `cols x rows` cells from `tones` (one grey per fine pixel: two across and
/// four down a cell, twice as fine each way as the preview) with the objects `ids` at the same
/// fine resolution, none outlined.
fn mono_with_objects(tones: &[u8], ids: Vec<u32>, cols: u16, rows: u16) -> Buffer {
    let (fw, fh) = (2 * cols as u32, 4 * rows as u32);
    let mut img = raystep::imageio::Rgb8Image::new(fw, fh);
    for y in 0..fh {
        for x in 0..fw {
            let l = tones[(y * fw + x) as usize];
            img.set(x, y, [l; 3]);
        }
    }
    let objects = preview::ObjectIds {
        pw: fw,
        ph: fh,
        outlined: vec![false; 1 + *ids.iter().max().unwrap() as usize],
        ids,
    };
    let area = Rect::new(0, 0, cols, rows);
    let mut buf = Buffer::empty(area);
    preview::PreviewView {
        image: &img,
        pw: cols as u32,
        ph: 2 * rows as u32,
        theme: Theme::new(ColorMode::Mono),
        marks: &[],
        colors: None,
        objects: Some(&objects),
    }
    .render(area, &mut buf);
    buf
}

#[test]
fn mono_draws_edges_between_objects_and_shades_detail() {
    // Left: two objects, dark and light, meeting half-way through column 2 (fine x = 5):
    // that cell draws the edge as a right half block and the cells beside it are flat.
    // Right (columns 4-7): one fine pixel tiles of two objects in a checker, dark and light,
    // as a far floor's tiles are: no edge crosses a cell, so each is the medium shade.
    let (cols, rows) = (8u16, 2u16);
    let fw = 2 * cols as u32;
    let (mut tones, mut ids) = (Vec::new(), Vec::new());
    for y in 0..4 * rows as u32 {
        for x in 0..fw {
            let (id, light) = if x < 8 {
                (u32::from(x >= 5), x >= 5)
            } else {
                let t = (x + y / 2) % 2 == 1;
                (2 + u32::from(t), t)
            };
            ids.push(id);
            tones.push(if light { 230 } else { 20 });
        }
    }
    let buf = mono_with_objects(&tones, ids, cols, rows);
    let row: String = (0..cols)
        .map(|x| buf[(x, 0)].symbol().to_string())
        .collect();
    assert_eq!(row, "  ▐█▒▒▒▒", "{row:?}");
}

#[test]
fn fit_keeps_the_camera_aspect() {
    let w = world();
    let cam = &w.scene.camera;
    assert_eq!(preview::fit(cam, 38, 15, 300), (38, 29));
    // Height-limited: 10 rows = 20 pixels -> 26 wide at 4:3.
    let (pw, ph) = preview::fit(cam, 100, 10, 300);
    assert!(ph <= 20 && (25..=27).contains(&pw), "{pw}x{ph}");
    assert_eq!(
        preview::fit(cam, 100, 100, 40),
        (40, 30),
        "never wider than the image"
    );
}

#[test]
fn preview_widget_draws_half_blocks_with_upper_fg_lower_bg() {
    let mut img = raystep::imageio::Rgb8Image::new(2, 3);
    img.set(0, 0, [255, 0, 0]);
    img.set(0, 1, [0, 0, 255]);
    img.set(1, 2, [255, 255, 255]);
    let area = Rect::new(0, 0, 2, 2);
    let mut buf = Buffer::empty(area);
    preview::PreviewView {
        image: &img,
        pw: 2,
        ph: 3,
        theme: Theme::new(ColorMode::Truecolor),
        marks: &[],
        colors: None,
        objects: None,
    }
    .render(area, &mut buf);
    use ratatui::style::Color::Rgb;
    assert_eq!(buf[(0, 0)].symbol(), "▀");
    assert_eq!(
        (buf[(0, 0)].fg, buf[(0, 0)].bg),
        (Rgb(255, 0, 0), Rgb(0, 0, 255))
    );
    assert_eq!(
        buf[(1, 1)].fg,
        Rgb(255, 255, 255),
        "the odd last row is an upper half"
    );
    let mut mono = Buffer::empty(area);
    let marks = [preview::Mark {
        px: 0,
        py: 1,
        glyph: 'X',
    }];
    preview::PreviewView {
        image: &img,
        pw: 2,
        ph: 3,
        theme: Theme::new(ColorMode::Mono),
        marks: &marks,
        colors: None,
        objects: None,
    }
    .render(area, &mut mono);
    assert_eq!(
        buffer_text(&mono),
        "X \n ▀\n",
        "white on black stretched: full ink; the odd last row an upper half, as in colour"
    );
}

#[test]
fn preview_and_image_coordinates_round_trip() {
    for (w, h, pw, ph) in [(80, 60, 38, 29), (300, 225, 58, 44), (80, 60, 80, 60)] {
        for (x, y) in [(0, 0), (w - 1, h - 1), (w / 2, h / 3)] {
            let (px, py) = preview::to_preview(x, y, w, h, pw, ph);
            let (x2, y2) = preview::cell_to_image(px as u16, (py / 2) as u16, w, h, pw, ph);
            let (px2, py2) = preview::to_preview(x2, y2, w, h, pw, ph);
            assert_eq!(
                (px2, py2 / 2),
                (px, py / 2),
                "{w}x{h} at {pw}x{ph}: {x},{y}"
            );
        }
    }
}

#[test]
fn raster_uses_upper_lower_and_full_blocks() {
    let mut r = diagram::Raster::new(3, 2);
    r.set(0, 0, None);
    r.set(1, 1, None);
    r.set(2, 0, None);
    r.set(2, 1, None);
    let area = Rect::new(0, 0, 3, 1);
    let mut buf = Buffer::empty(area);
    r.render(area, &mut buf);
    assert_eq!(buffer_text(&buf), "▀▄█\n");
    let mut l = diagram::Raster::new(5, 5);
    l.line((0.0, 0.0), (4.0, 4.0), None);
    for i in 0..5 {
        assert!(l.get(i, i).is_some());
    }
    assert!(l.get(1, 0).is_none());
}

#[test]
fn diagram_notes_wrap_rather_than_lose_their_end() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    step_to_kind(&mut a, RayKind::Shadow);
    let t = a.traced.as_ref().unwrap();
    let end = t.tree.nodes[t.step].end.unwrap().name();
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let long = d.notes.iter().map(|n| n.chars().count()).max().unwrap();
    // The diagram pane's inside at 80x24 is 38 columns; at 60x16, 29.
    for w in [38, 29] {
        assert!(
            long > w as usize,
            "a note longer than the pane: {:?}",
            d.notes
        );
        let area = Rect::new(0, 0, w, 14);
        let mut buf = Buffer::empty(area);
        diagram::DiagramView {
            diagram: &d,
            theme: a.theme,
        }
        .render(area, &mut buf);
        let text = words(&buffer_text(&buf));
        assert!(text.contains(end), "{w} columns: '{end}' in {text}");
        assert!(text.contains(&words(d.notes.last().unwrap())), "{text}");
    }
}

#[test]
fn diagram_labels_keep_a_space_between_them() {
    // Glass to air, every incidence angle, at the diagram sizes of 60x16 to 120x40: no two
    // labels may run together (at the built-in scene's pixel 150,112, node 0.T, "θc" and "d"
    // read "θcd").
    let c = (AIR_INDEX / 1.5).asin();
    let ray = |label: &str, dir: (f64, f64), incoming| diagram::DRay {
        label: label.into(),
        dir,
        incoming,
        color: ratatui::style::Color::White,
    };
    let labels = ["N", "d", "R", "θc", "T"];
    for deg in 1..90 {
        let i = (deg as f64).to_radians();
        let mut rays = vec![
            ray("N", (0.0, 1.0), false),
            ray("d", (i.sin(), -i.cos()), true),
            ray("R", (i.sin(), i.cos()), false),
            ray("θc", (-c.sin(), c.cos()), false),
        ];
        let s = 1.5 / AIR_INDEX * i.sin();
        if s < 1.0 {
            rays.push(ray("T", (s, -(1.0 - s * s).sqrt()), false));
        }
        let d = diagram::Diagram {
            rays,
            notes: vec![],
        };
        for (w, h) in [(58, 9), (58, 13), (38, 8), (38, 12), (29, 6), (29, 10)] {
            let area = Rect::new(0, 0, w, h);
            let mut buf = Buffer::empty(area);
            diagram::DiagramView {
                diagram: &d,
                theme: Theme::new(ColorMode::Mono),
            }
            .render(area, &mut buf);
            let text = buffer_text(&buf);
            for a in labels {
                for b in labels {
                    let pair = format!("{a}{b}");
                    assert!(
                        !text.contains(&pair),
                        "{deg}° at {w}x{h}: '{pair}' in\n{text}"
                    );
                }
            }
        }
    }
}

#[test]
fn diagram_of_a_refracted_ray_inside_glass() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    step_to_kind(&mut a, RayKind::Refracted);
    let t = a.traced.as_ref().unwrap();
    let node = &t.tree.nodes[t.step];
    assert!(
        node.hit.unwrap().leaving,
        "0.T hits the far side of the sphere from inside"
    );
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let ray = |l: &str| {
        d.rays
            .iter()
            .find(|r| r.label == l)
            .unwrap_or_else(|| panic!("no {l} in {d:?}"))
    };
    assert_eq!(ray("N").dir, (0.0, 1.0));
    let inc = ray("d");
    assert!(
        inc.incoming && inc.dir.1 < 0.0 && inc.dir.0 >= 0.0,
        "d arrives from the upper left: {inc:?}"
    );
    let r = ray("R");
    assert!(
        (r.dir.0 - inc.dir.0).abs() < 1e-9 && (r.dir.1 + inc.dir.1).abs() < 1e-9,
        "mirror of d about N"
    );
    // Glass to air: the critical angle matters.
    let c = ray("θc");
    let theta_c = (AIR_INDEX / 1.5).asin();
    assert!((c.dir.0 + theta_c.sin()).abs() < 1e-9 && (c.dir.1 - theta_c.cos()).abs() < 1e-9);
    assert!(
        d.notes.iter().any(|n| n.contains("n_i 1.5 → n_t 1.0003")),
        "{:?}",
        d.notes
    );
    if let Ok(tr) = std::panic::catch_unwind(|| ray("T").clone()) {
        assert!(
            tr.dir.1 < 0.0 && tr.dir.0 > inc.dir.0,
            "T bends away from N leaving glass: {tr:?}"
        );
    } else {
        assert!(d.notes.iter().any(|n| n.starts_with("TIR")));
    }
}

#[test]
fn diagram_of_a_shadow_ray_shows_its_light() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.L1");
    let t = a.traced.as_ref().unwrap();
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let l = d
        .rays
        .iter()
        .find(|r| r.label == "L1")
        .expect("the light direction");
    assert!(l.dir.1 > 0.0, "a shadow ray leaves on the normal's side");
}

/// Mean ΔE (OKLab x 100) of the 2x2-pixel blocks of `img` shown through `index` (pixel and its
/// coordinates to an xterm-256 index), against the blocks of the image itself, each block's
/// colours averaged in linear light as the eye averages neighbouring dots.
fn mean_block_delta_e(
    img: &raystep::imageio::Rgb8Image,
    index: impl Fn([u8; 3], u32, u32) -> u8,
) -> f64 {
    use raystep::palette::{mean_oklab, xterm256};
    let (mut sum, mut n) = (0.0, 0);
    for by in 0..img.height / 2 {
        for bx in 0..img.width / 2 {
            let px: Vec<(u32, u32)> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(dx, dy)| (2 * bx + dx, 2 * by + dy))
                .collect();
            let truth: Vec<[u8; 3]> = px.iter().map(|&(x, y)| img.get(x, y)).collect();
            let shown: Vec<[u8; 3]> = px
                .iter()
                .map(|&(x, y)| xterm256(index(img.get(x, y), x, y)))
                .collect();
            sum += mean_oklab(&truth).delta_e(mean_oklab(&shown));
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn the_256_colour_preview_is_at_least_30_percent_closer_than_cube_rounding() {
    // The preview path itself (Theme::preview_color, dithering on), on the Whitted scene and on
    // this file's scene, at preview resolutions.
    let theme = Theme::new(ColorMode::Ansi256);
    let ours = |rgb, x, y| match theme.preview_color(rgb, x, y, false) {
        Some(ratatui::style::Color::Indexed(i)) => i,
        other => panic!("{other:?}"),
    };
    let mut plain = Theme::new(ColorMode::Ansi256);
    plain.dither = false;
    let undithered = |rgb, x, y| match plain.preview_color(rgb, x, y, false) {
        Some(ratatui::style::Color::Indexed(i)) => i,
        other => panic!("{other:?}"),
    };
    let whitted = World::new(raystep::builtin::whitted().unwrap());
    for (name, w, width) in [("whitted", &whitted, 160u32), ("t.ray", &*world(), 80)] {
        let settings = RenderSettings::for_width(w, width, TraceOptions::default());
        let img = render(w, &settings, None).image;
        let rounding = mean_block_delta_e(&img, |rgb, _, _| raystep::palette::cube_rounding(rgb));
        let nearest = mean_block_delta_e(&img, undithered);
        let dithered = mean_block_delta_e(&img, ours);
        println!(
            "{name} {}x{}: mean ΔE of 2x2 blocks: cube rounding {rounding:.3}, perceptual nearest {nearest:.3}, nearest + ordered dithering {dithered:.3} ({:.0} % closer)",
            img.width,
            img.height,
            100.0 * (1.0 - dithered / rounding)
        );
        assert!(
            dithered <= 0.7 * rounding,
            "{name}: {dithered} vs {rounding}"
        );
    }
}

#[test]
fn linux_console_backgrounds_are_the_eight_normal_colours() {
    let mut th = Theme::new(ColorMode::Ansi16);
    th.linux = true;
    for rgb in [
        [255, 255, 255],
        [92, 92, 255],
        [255, 255, 0],
        [128, 128, 128],
    ] {
        for (x, y) in [(0, 0), (1, 0), (0, 1), (3, 3)] {
            match th.preview_color(rgb, x, y, true) {
                Some(ratatui::style::Color::Indexed(i)) => assert!(i < 8, "{rgb:?}: {i}"),
                other => panic!("{other:?}"),
            }
        }
    }
    // Foregrounds may still be bright.
    th.dither = false;
    assert_eq!(
        th.preview_color([255, 255, 255], 0, 0, false),
        Some(ratatui::style::Color::Indexed(15))
    );
}

/// Per 2x2 block of `img` whose four pixels look alike (within ΔE 1 of each other), the range of
/// OKLab lightness (x 100) of the entries shown through `index`: how much of a light/dark pattern
/// dithering draws where the picture has none.
fn flat_block_lightness_ranges(
    img: &raystep::imageio::Rgb8Image,
    index: impl Fn([u8; 3], u32, u32) -> u8,
) -> Vec<f64> {
    use raystep::palette::{oklab, xterm256};
    let mut out = Vec::new();
    for by in 0..img.height / 2 {
        for bx in 0..img.width / 2 {
            let px: Vec<(u32, u32)> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|&(dx, dy)| (2 * bx + dx, 2 * by + dy))
                .collect();
            let truth: Vec<_> = px.iter().map(|&(x, y)| oklab(img.get(x, y))).collect();
            if truth
                .iter()
                .any(|a| truth.iter().any(|b| a.delta_e(*b) > 1.0))
            {
                continue;
            }
            let l: Vec<f64> = px
                .iter()
                .map(|&(x, y)| oklab(xterm256(index(img.get(x, y), x, y))).l)
                .collect();
            let (lo, hi) = l
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            out.push(100.0 * (hi - lo));
        }
    }
    out
}

#[test]
fn dithering_draws_no_light_dark_pattern_on_a_flat_sky() {
    // The Whitted scene's sky is one flat colour between cube levels: a pattern of four entries
    // from dark to light read as a checker (lightness range 11 there). The eye blends a checker
    // of two equally light entries; one of light and dark it sees.
    let theme = Theme::new(ColorMode::Ansi256);
    let ours = |rgb, x, y| match theme.preview_color(rgb, x, y, false) {
        Some(ratatui::style::Color::Indexed(i)) => i,
        other => panic!("{other:?}"),
    };
    let whitted = World::new(raystep::builtin::whitted().unwrap());
    let settings = RenderSettings::for_width(&whitted, 160, TraceOptions::default());
    let img = render(&whitted, &settings, None).image;
    let ranges = flat_block_lightness_ranges(&img, ours);
    let mean = ranges.iter().sum::<f64>() / ranges.len() as f64;
    let worst = ranges.iter().copied().fold(0.0, f64::max);
    println!(
        "whitted 160: {} flat 2x2 blocks, lightness range shown: mean {mean:.2}, worst {worst:.2}",
        ranges.len()
    );
    assert!(ranges.len() > 2000, "the sky is flat: {}", ranges.len());
    assert!(mean <= 3.5, "mean lightness range {mean}");
    // The sky's own colour: two entries, at most 5.5 apart in lightness (the four-entry pattern
    // spanned 11.4: 51.6 to 63.0).
    let sky = raystep::palette::Palette::xterm256().plan([63, 114, 216]);
    let (a, b) = (
        raystep::palette::oklab(raystep::palette::xterm256(sky.a)),
        raystep::palette::oklab(raystep::palette::xterm256(sky.b)),
    );
    assert!(sky.k > 0, "the sky is mixed, not flat: {sky:?}");
    assert!(100.0 * (a.l - b.l).abs() <= 5.5, "{sky:?} {a:?} {b:?}");
}

#[test]
fn a_plan_is_the_nearest_entry_where_that_is_close_and_a_mix_that_is_closer_otherwise() {
    use raystep::palette::{NO_DITHER_BELOW, Palette, mean_oklab, oklab, xterm256};
    let pal = Palette::xterm256();
    // A palette colour: itself, flat.
    let p = pal.plan([95, 135, 215]);
    assert_eq!((p.a, p.k), (68, 0), "{p:?}");
    // Over a lattice of colours, each plan's 2x2 block mean is never farther from the colour
    // than the nearest entry alone, and a pattern is used only where the nearest is farther
    // than NO_DITHER_BELOW.
    for r in (0..=255).step_by(17) {
        for g in (0..=255).step_by(17) {
            for b in (0..=255).step_by(17) {
                let c = [r as u8, g as u8, b as u8];
                let p = pal.plan(c);
                let near = oklab(c).delta_e(oklab(xterm256(pal.nearest(c))));
                let block: Vec<[u8; 3]> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .iter()
                    .map(|&(x, y)| xterm256(p.at(x, y)))
                    .collect();
                let shown = oklab(c).delta_e(mean_oklab(&block));
                assert!(shown <= near + 1e-9, "{c:?}: {p:?} {shown} > {near}");
                if p.k > 0 {
                    assert!(near > NO_DITHER_BELOW, "{c:?}");
                    // k of the four pixels show b.
                    let n = block.iter().filter(|&&e| e == xterm256(p.b)).count();
                    assert_eq!(n, p.k as usize, "{c:?} {p:?}");
                }
            }
        }
    }
}

#[test]
fn mono_glyphs_cached_once_per_image_draw_what_a_fresh_fit_draws() {
    // The whitted scene at 38x15 cells (odd preview height 29: a last half row), rendered twice
    // as fine with its objects: the cached glyphs and the frame's own fit give one picture.
    let w = World::new(raystep::builtin::whitted().unwrap());
    let (pw, ph) = preview::fit(&w.scene.camera, 38, 15, 300);
    assert_eq!(ph % 2, 1, "{pw}x{ph}");
    let settings = RenderSettings::for_width(&w, 2 * pw, TraceOptions::default());
    let img =
        preview::PreviewImage::new(&w, settings, render(&w, &settings, None), true, None).unwrap();
    let theme = Theme::new(ColorMode::Mono);
    let key = preview::QuantKey {
        image: 1,
        pw,
        ph,
        mode: ColorMode::Mono,
        dither: true,
        linux: false,
    };
    let objects = img.objects.as_deref();
    let cached = preview::Quantized::new(key, &img.image, theme, objects);
    let area = preview::image_rect(Rect::new(0, 0, 38, 15), pw, ph);
    assert_eq!(cached.glyphs.len(), (area.width * area.height) as usize);
    let draw = |colors: Option<&preview::Quantized>| {
        let mut buf = Buffer::empty(area);
        preview::PreviewView {
            image: &img.image,
            pw,
            ph,
            theme,
            marks: &[],
            colors,
            objects,
        }
        .render(area, &mut buf);
        buffer_text(&buf)
    };
    let fresh = draw(None);
    assert_eq!(draw(Some(&cached)), fresh);
    // The objects shape the picture (outlines, shades between edges): a cache fitted without
    // them would draw another one.
    let blind = preview::Quantized::new(key, &img.image, theme, None);
    assert_ne!(blind.glyphs, cached.glyphs);
}

#[test]
fn object_ids_give_up_once_cancelled() {
    // Cast on the preview worker after the render: a newer request stops them too.
    let w = world();
    let cancel = std::sync::atomic::AtomicBool::new(true);
    assert!(preview::ObjectIds::new(&w, 8, 6, Some(&cancel)).is_none());
    let ids = preview::ObjectIds::new(&w, 8, 6, None).unwrap();
    assert_eq!((ids.pw, ids.ph, ids.ids.len()), (8, 6, 48));
    assert_eq!(ids.outlined.len(), w.scene.objects.len());
}

#[test]
fn mono_outlines_stop_at_the_pictures_end_in_an_odd_last_row() {
    // One outlined object over the whole of a black picture: no outline anywhere, also where
    // an odd height leaves the last row's lower half below the picture.
    for ph in [3u32, 4] {
        let (cols, rows) = (4u16, 2u16);
        let img = raystep::imageio::Rgb8Image::new(2 * cols as u32, 2 * ph);
        let objects = preview::ObjectIds {
            pw: img.width,
            ph: img.height,
            ids: vec![0; (img.width * img.height) as usize],
            outlined: vec![true],
        };
        let area = Rect::new(0, 0, cols, rows);
        let mut buf = Buffer::empty(area);
        preview::PreviewView {
            image: &img,
            pw: cols as u32,
            ph,
            theme: Theme::new(ColorMode::Mono),
            marks: &[],
            colors: None,
            objects: Some(&objects),
        }
        .render(area, &mut buf);
        assert_eq!(buffer_text(&buf), "    \n    \n", "ph {ph}");
    }
}

#[test]
fn mono_tones_separate_what_covers_much_of_the_picture() {
    // Half the picture one brightness (a sky), a tenth a little darker (its reflection in a
    // mirror sphere), the rest from dark to light: the two get tones a shade apart (a quarter
    // of the ramp; a linear ramp puts them 0.06 apart), the darkest black, the lightest full.
    let mut hist = [0u32; 256];
    hist[110] = 500;
    hist[96] = 100;
    for l in (0..=250).step_by(10) {
        hist[l] += 15;
    }
    let tones = preview::mono_tones(&hist);
    assert!(tones[110] - tones[96] >= 0.25, "{:?}", &tones[90..120]);
    assert_eq!(tones[0], 0.0);
    assert_eq!(tones[250], 1.0);
    // Monotonic.
    assert!(tones.windows(2).all(|w| w[0] <= w[1]));
}
