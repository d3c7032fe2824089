//! The scene reader must never panic: every prefix of a few rich scenes and a few thousand
//! deterministic mutations of them either parse or give a one-line `FILE:LINE:COL: message`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use raystep::parse::{parse_description, parse_scene};

const NAME: &str = "fuzz.ray";

const SCENE_CAMERA_LIGHTS: &str = r#"SBT-raytracer 1.0
// camera, all lights, default materials, both material syntaxes
camera {
    position = (1, 2, -3.5);
    viewdir = (-.25, 0, 1);
    updir = (0, 1, 0)
    fov = 45; aspectratio = 1.5;
    quaternian = (1, 0, 0, 0);
}
point_light { position = (0, 5, 0); colour = (1, 1, 1);
  constant_attenuation_coeff = 0.25; linear_attenuation_coeff = 0.003372407;
  quadratic_attenuation_coeff = 4.5492e-5; }
directional_light { direction = (0, -1, -1); color = (0.5, 0.5, 0.5) }
ambient_light { color = (0.1, 0.1, 0.1); }
ambient_light { colour = (0.2, 0.2, 0.2) };
/* a block
   comment */
material = { name base; diffuse = (0.8, 0.2, 0.2); specular = (1, 1, 1); shininess = 64 };
material { name = "glass"; transmissive = (0.9, 0.9, 0.9); index = 1.5; reflective = (0.1, 0.1, 0.1) }
sphere { material = base; }
sphere { name = "s2"; material = "glass"; }
material = base;
box { }
;;
"#;

const SCENE_TRANSFORMS: &str = r#"SBT-raytracer 1.0
camera { position = (0, 0, 10); look_at = (0, 0, 0); updir = (0, 1, 0); }
point_light { position = (1, 1, 1); color = (1, 1, 1); }
translate(1, 2, 3,
  rotate(0, 0, 1, 1.5707963,
    scale(2,
      sphere { material = { diffuse = (1, 0, 0); } })));
scale(1, 2, 3, box { material = { emissive = (0, 0, 1) } });
transform((1, 0, 0, 5), (0, 1, 0, 6), (0, 0, 1, 7), (0, 0, 0, 1),
  {
    square { }
    material = { ambient = (0.3, 0.3, 0.3); }
    cylinder { capped = false; material = { specular = (0.5, 0.5, 0.5) } }
    { cone { height = 2; bottom_radius = 0.5; top_radius = -0.1; capped = true; } }
    translate(0, 0, 1, { })
  })
rotate(1, 1, 1, 3., scale(0.5, 0.5, 0.5, cylinder { }))
"#;

const SCENE_MESHES: &str = r#"SBT-raytracer 1.0
directional_light { direction = (0, 0, -1); color = (1, 1, 1); }
polymesh {
  faces = ((0, 1, 2, 3), (4, 5, 6), (0, 4, 5, 1));
  name = "m";
  material = { diffuse = (0.5, 0.5, 0.5); specular = (0.2, 0.2, 0.2) };
  points = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1))
  normals = ((0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0));
  texture_uv = ((0, 0), (1, 0), (1, 1), (0, 1), (0, .5), (.5, 0), (.5, .5));
  materials = ({ diffuse = (1, 0, 0); }, { }, { }, { }, { }, { }, { shininess = 3; });
}
trimesh {
  points = ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1));
  faces = ((0, 1, 2), (0, 3, 1), (0.9, 2.5, 3));
  gennormals
}
trimesh { }
"#;

const SCENE_TEXTURES: &str = r#"SBT-raytracer 1.0
camera { position = (0, 0, 5); viewdir = (0, 0, -1); updir = (0, 1, 0); }
point_light { position = (0, 0, 5); color = (1, 1, 1); }
square {
  material = {
    diffuse = map("tex.png");
    specular = map( "tex.png" );
    shininess = map("tex.png");
    index = 1.2;
    name "textured";
  }
}
translate(0, 0, -1, sphere { material = textured })
"#;

fn scenes() -> Vec<(&'static str, &'static str, bool)> {
    // (name, text, uses textures)
    vec![
        ("camera_lights", SCENE_CAMERA_LIGHTS, false),
        ("transforms", SCENE_TRANSFORMS, false),
        ("meshes", SCENE_MESHES, false),
        ("textures", SCENE_TEXTURES, true),
    ]
}

/// A directory holding `tex.png`, one per test (tests run in parallel).
fn texture_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("raystep-nopanic-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let img = image::RgbImage::from_fn(3, 2, |x, y| {
        image::Rgb([(x * 80) as u8, (y * 120) as u8, 7])
    });
    img.save(dir.join("tex.png")).unwrap();
    dir
}

/// `NAME:LINE:COL: message`, all on one line, without control characters (they are escaped).
fn check_error_format(shown: &str, input: &str) {
    assert!(
        !shown.chars().any(char::is_control),
        "control characters (or several lines) in error {shown:?} for {input:?}"
    );
    let rest = shown
        .strip_prefix(NAME)
        .and_then(|r| r.strip_prefix(':'))
        .unwrap_or_else(|| panic!("error {shown:?} does not start with '{NAME}:' for {input:?}"));
    let mut parts = rest.splitn(3, ':');
    let line = parts.next().unwrap_or("");
    let col = parts.next().unwrap_or("");
    let msg = parts.next().unwrap_or("");
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    assert!(
        digits(line) && digits(col),
        "bad location in {shown:?} for {input:?}"
    );
    assert!(
        msg.starts_with(' ') && msg.len() > 1,
        "no message in {shown:?} for {input:?}"
    );
}

/// Parses `input` (text, or bytes as a file may hold them); panics (failing the test) if the reader
/// panicked or gave a badly formed error.
fn run<S: AsRef<[u8]> + ?Sized>(input: &S, base: Option<&Path>) -> bool {
    let input = input.as_ref();
    let result = catch_unwind(AssertUnwindSafe(|| {
        let d = parse_description(input, NAME).map(|_| ());
        let s = parse_scene(input, NAME, base).map(|_| ());
        (d, s)
    }));
    let Ok((d, s)) = result else {
        panic!("the reader panicked on input {input:?}");
    };
    for e in [d.err(), s.as_ref().err().cloned()].into_iter().flatten() {
        check_error_format(&e.to_string(), &String::from_utf8_lossy(input));
    }
    s.is_ok()
}

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Bytes inserted by the mutations: syntax, a control character (ESC) and bytes that are not
/// UTF-8 on their own (a Latin-1 `é`, a UTF-8 lead byte).
const ALPHABET: &[u8] = b"(){},;=-.e0123456789 abc\"/*\x1b\xe9\xc3";
const TOKENS: &[&str] = &[
    "sphere",
    "{",
    "}",
    "(",
    ")",
    "translate(0,0,0,",
    "scale(",
    "material",
    "=",
    "map(\"tex.png\")",
    "1e999",
    "-",
    "faces",
    "points",
    "((0,1,2))",
    "name",
    "\"",
    "/*",
    "//",
    "\n",
    "camera",
    "0",
    "transform(",
    "spot_light",
    "look_at",
    "gennormals",
    "\u{e9}",
    "+",
    // A string with a terminal escape: every error quoting it must escape it.
    "\"\u{1b}]0;x\u{7}\"",
];

/// `src` with a few random edits, as bytes: edits may split a UTF-8 character.
fn mutate(rng: &mut XorShift, src: &str) -> Vec<u8> {
    let mut b = src.as_bytes().to_vec();
    let edits = 1 + rng.below(3);
    for _ in 0..edits {
        let at = rng.below(b.len() + 1);
        match rng.below(6) {
            0 if at < b.len() => {
                b.remove(at);
            }
            1 => b.insert(at, ALPHABET[rng.below(ALPHABET.len())]),
            2 if at < b.len() => b[at] = ALPHABET[rng.below(ALPHABET.len())],
            3 => {
                let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                b.splice(at..at, t.iter().copied());
            }
            4 => {
                // Delete a "token": a run of up to 12 bytes.
                let end = (at + 1 + rng.below(12)).min(b.len());
                if at < end {
                    b.drain(at..end);
                }
            }
            _ => {
                // Duplicate a slice somewhere else (makes nesting and repetition).
                let len = rng.below(40);
                let from = rng.below(b.len().saturating_sub(len) + 1);
                let piece: Vec<u8> = b[from..(from + len).min(b.len())].to_vec();
                let to = rng.below(b.len() + 1);
                b.splice(to..to, piece);
            }
        }
    }
    b
}

#[test]
fn base_scenes_parse() {
    let dir = texture_dir("base");
    for (name, src, textures) in scenes() {
        let base = textures.then_some(dir.as_path());
        let r = parse_scene(src, NAME, base);
        assert!(
            r.is_ok(),
            "{name}: {}",
            r.err().map(|e| e.to_string()).unwrap_or_default()
        );
    }
    // Without a directory the texture scene is an error at its first `map`, not a panic.
    let e = parse_scene(SCENE_TEXTURES, NAME, None).unwrap_err();
    assert_eq!((e.line, e.col), (6, 15));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_prefix_is_handled() {
    let dir = texture_dir("prefix");
    for (_, src, textures) in scenes() {
        let base = textures.then_some(dir.as_path());
        let mut ok = 0;
        // Every byte prefix: one ending inside a UTF-8 character too.
        for end in 0..=src.len() {
            if run(&src.as_bytes()[..end], base) {
                ok += 1;
            }
        }
        // At least the full text parses.
        assert!(ok >= 1);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn deterministic_mutations_never_panic() {
    let dir = texture_dir("mutate");
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let mut parsed = 0;
    let mut total = 0;
    for round in 0..1200 {
        for (_, src, textures) in scenes() {
            let base = if textures || round % 7 == 0 {
                Some(dir.as_path())
            } else {
                None
            };
            let m = mutate(&mut rng, src);
            total += 1;
            if run(&m, base) {
                parsed += 1;
            }
        }
    }
    // Both outcomes must occur, or the mutations are not exploring anything.
    assert!(parsed > 0 && parsed < total, "parsed {parsed} of {total}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pathological_inputs() {
    let deep = |open: &str, close: &str, n: usize| {
        format!(
            "SBT-raytracer 1.0\n{}sphere{{}}{}",
            open.repeat(n),
            close.repeat(n)
        )
    };
    for input in [
        deep("{", "}", 100_000),
        deep("translate(0,0,0,", ")", 50_000),
        deep("scale(2,", ")", 50_000),
        deep("(", ")", 10_000),
        format!(
            "SBT-raytracer 1.0\ntrimesh {{ faces = ({}) }}",
            "(0,1,2),".repeat(2000) + "(0,1,2)"
        ),
        format!("SBT-raytracer 1.0\n{}", "a".repeat(100_000)),
        format!(
            "SBT-raytracer 1.0\nsphere {{ name = \"{}\" }}",
            "x".repeat(100_000)
        ),
        "SBT-raytracer 1.0\n\u{0}\u{7f}".to_string(),
        "SBT-raytracer 1.0\ntrimesh { points = ((0,0,0)); faces = ((0,0,4294967296)); }"
            .to_string(),
        "SBT-raytracer 1.0\nscale(1e300, scale(1e300, sphere{}))".to_string(),
        "SBT-raytracer 1.0\ncamera { fov = 179.9999999999; position = (1e308, 0, 0); }".to_string(),
        "SBT-raytracer 1.0\ncamera { viewdir = (1e-320, 0, 0); updir = (0, 1e-320, 0); }"
            .to_string(),
        "SBT-raytracer 1.0\nrotate(1e-320, 0, 0, 1, box{})".to_string(),
        "SBT-raytracer 1.0\ndirectional_light { direction = (1e-320, 0, 0); color = (1,1,1); }"
            .to_string(),
        "SBT-raytracer 1.0\nsphere { material = { diffuse = map(\"\"); } }".to_string(),
        "SBT-raytracer 1.0\nsphere { material = { diffuse = map(\"/\"); } }".to_string(),
    ] {
        let base = std::env::temp_dir();
        run(&input, Some(&base));
        run(&input, None);
    }
    // The error for a huge identifier is still short.
    let e = parse_scene(
        &format!("SBT-raytracer 1.0\n{}", "a".repeat(100_000)),
        NAME,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().len() < 200);
}
