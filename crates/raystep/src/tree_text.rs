//! The multi-line text dump of a pixel's ray tree (`raytree-text v2`, `raystep tree --format
//! text`), made for snapshot tests: one line per part of a node (its ray, image-plane point, hit,
//! material, object-space ray, sphere quadratic,
//! local terms, each light's term, reflection, refraction, absorption, result), indented by the
//! node's level, numbers with six significant digits. A change in one quantity changes one line,
//! so a snapshot diff points at it; rounding to six digits keeps the last-bit noise of another
//! compiler or CPU out of the diff. The one-line `raytree v1` form is [`crate::tree::to_text`].

use std::fmt::Write as _;

use glam::DVec3;

use crate::camera::course_coords;
use crate::node::NodeView;
use crate::text::{SIGNIFICANT_DIGITS, printable, significant};
use crate::tree::{PixelTree, describe, node_head, node_parts};
use crate::world::World;

/// The first line of the dump; bumped when a line's meaning changes.
pub const VERSION_LINE: &str = "raytree-text v2";

fn num(x: f64) -> String {
    significant(x, SIGNIFICANT_DIGITS)
}

fn v3(v: DVec3) -> String {
    format!("({} {} {})", num(v.x), num(v.y), num(v.z))
}

/// The `raytree-text v2` dump of `tree`.
pub fn to_text_lines(world: &World, tree: &PixelTree) -> String {
    let s = &tree.settings;
    let (i, j) = course_coords(s.height, tree.x, tree.y);
    let mut out = String::new();
    let _ = writeln!(out, "{VERSION_LINE}");
    // One line whatever the file is called: a newline in its name is written `\n`.
    let _ = writeln!(out, "scene {}", printable(&tree.scene));
    let _ = writeln!(
        out,
        "pixel {},{} (course i,j {i},{j}) image {}x{} depth={} epsilon={}",
        tree.x,
        tree.y,
        s.width,
        s.height,
        s.opts.max_depth,
        s.opts.epsilon.name()
    );
    out.push_str(&crate::tree::wrong_on_purpose_line(tree));
    for i in 0..tree.nodes.len() {
        write_node(&mut out, &describe(world, tree, i));
    }
    let b = tree.rgb8();
    let _ = writeln!(
        out,
        "color linear {} rgb8 ({} {} {})",
        v3(tree.color),
        b[0],
        b[1],
        b[2]
    );
    out
}

/// A node's header line and one indented line per part. The level is the number of steps in the
/// id (`0` is level 0, `0.T.R` level 2), so the indentation draws the tree.
fn write_node(out: &mut String, n: &NodeView) {
    let indent = "  ".repeat(n.id.matches('.').count());
    let _ = writeln!(out, "{indent}node {}", node_head(n));
    for p in node_parts(n, num) {
        let _ = writeln!(out, "{indent}    {:<10}{}", p.label, p.body);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epsilon::EpsilonPolicy;
    use crate::settings::RenderSettings;
    use crate::trace::{Fresnel, TraceOptions};
    use crate::tree::{record_pixel, to_text};

    /// Every number in `text` after its version line, in order (ids, labels and `sin2_t` count
    /// too: the two dumps carry the same words around their numbers).
    fn numbers(text: &str) -> Vec<f64> {
        let body = text.split_once('\n').unwrap().1;
        let b = body.as_bytes();
        let (mut out, mut i) = (Vec::new(), 0);
        while i < b.len() {
            let starts = b[i].is_ascii_digit()
                || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
            if !starts || (i > 0 && (b[i - 1].is_ascii_alphanumeric() && b[i] == b'-')) {
                i += 1;
                continue;
            }
            let mut j = i + 1;
            while j < b.len()
                && (b[j].is_ascii_digit()
                    || b[j] == b'.' && b.get(j + 1).is_some_and(u8::is_ascii_digit)
                    || b[j] == b'e'
                        && b.get(j + 1)
                            .is_some_and(|c| *c == b'-' || c.is_ascii_digit())
                    || b[j] == b'-' && b[j - 1] == b'e')
            {
                j += 1;
            }
            out.push(
                body[i..j]
                    .parse()
                    .unwrap_or_else(|e| panic!("{:?}: {e}", &body[i..j])),
            );
            i = j;
        }
        out
    }

    fn trees() -> Vec<(World, PixelTree)> {
        let whitted = || World::new(crate::builtin::whitted().unwrap());
        let file = |name: &str| {
            let path = format!("{}/../../scenes/tests/{name}", env!("CARGO_MANIFEST_DIR"));
            World::new(crate::parse::load_scene(path.as_ref()).unwrap())
        };
        let opts = |f: &dyn Fn(&mut TraceOptions)| {
            let mut o = TraceOptions::default();
            f(&mut o);
            o
        };
        let cases: Vec<(World, TraceOptions, u32, u32)> = vec![
            (whitted(), opts(&|_| {}), 150, 100),
            (whitted(), opts(&|o| o.fresnel = Fresnel::Schlick), 150, 100),
            (whitted(), opts(&|o| o.beer = true), 150, 100),
            (
                whitted(),
                opts(&|o| o.epsilon = EpsilonPolicy::Auto),
                60,
                180,
            ),
            (file("tir_box.ray"), opts(&|_| {}), 150, 150),
            (file("trimesh_normals.ray"), opts(&|_| {}), 150, 150),
            (file("transparent_shadow.ray"), opts(&|_| {}), 150, 200),
            (file("miss.ray"), opts(&|_| {}), 10, 10),
        ];
        cases
            .into_iter()
            .map(|(w, o, x, y)| {
                let s = RenderSettings::for_width(&w, 300, o);
                let t = record_pixel(&w, &s, x, y);
                (w, t)
            })
            .collect()
    }

    /// The `raytree v1` dump is checked against an independent computation
    /// (`tests/snapshots/verify_trees.py`); this one must say the same, number for number, only
    /// rounded to six significant digits instead of six decimals.
    #[test]
    fn the_lines_carry_every_number_of_the_one_line_dump() {
        let mut seen = [false; 5];
        for (world, tree) in trees() {
            let (v1, v2) = (to_text(&world, &tree), to_text_lines(&world, &tree));
            let (a, b) = (numbers(&v1), numbers(&v2));
            assert_eq!(a.len(), b.len(), "{v1}\n{v2}");
            for (x, y) in a.iter().zip(&b) {
                // v1 rounds to 5e-7 absolute, v2 to 5e-6 relative.
                assert!((x - y).abs() <= 5e-7 + 5e-6 * y.abs(), "{x} vs {y}\n{v2}");
            }
            for (i, word) in [" offset_o=", " crosses   ", " F=", " absorbed  ", " TIR"]
                .iter()
                .enumerate()
            {
                seen[i] |= v2.contains(word);
            }
        }
        assert_eq!(seen, [true; 5], "every optional part appears in some case");
    }

    /// One line per part: a node with a hit has a header, a ray line, a hit, a material, the
    /// local terms, a line per light and its reflection, refraction and result lines, each
    /// indented under its header, the header indented by the node's level.
    #[test]
    fn each_part_of_a_node_has_its_own_line_under_its_indented_header() {
        let world = World::new(crate::builtin::whitted().unwrap());
        let s = RenderSettings::for_width(&world, 300, TraceOptions::default());
        let tree = record_pixel(&world, &s, 150, 100);
        let text = to_text_lines(&world, &tree);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "raytree-text v2");
        assert_eq!(lines[1], "scene whitted.ray (built-in)");
        assert_eq!(
            lines[2],
            "pixel 150,100 (course i,j 150,124) image 300x225 depth=3 epsilon=course"
        );
        let start = lines
            .iter()
            .position(|l| *l == "    node 0.T.R reflected depth=2");
        let block: Vec<&str> = lines[start.expect(&text) + 1..]
            .iter()
            .take_while(|l| !l.trim_start().starts_with("node "))
            .map(|l| l.split_whitespace().next().unwrap())
            .collect();
        let labels = [
            "ray",
            "hit",
            "material",
            "object",
            "quadratic",
            "local",
            "light",
            "light",
            "reflect",
            "refract",
            "result",
        ];
        assert_eq!(block, labels, "{text}");
        // Parts sit four columns right of their header; the origin prints as the scene wrote it.
        assert!(
            text.contains("\nnode 0 primary depth=0\n    ray       o=(0 1.7 6.5) eps=1e-5 d=(")
        );
        assert!(text.contains("\n      node 0.T.R.L1 shadow light=1 depth=2\n          ray"));
        assert!(text.ends_with("color linear (0.481272 0.471098 0.24255) rgb8 (122 120 61)\n"));
    }

    /// The example of docs/raytree.md, written out by hand from the scene (a floor square at
    /// z = 0, scaled by 10, seen from (0 0 5) through the image-plane centre (0 0 4); light 1 at
    /// (3 0 4) behind an opaque sphere): round numbers print as the scene wrote them.
    #[test]
    fn a_shadowed_floor_reads_as_written_by_hand() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenes/tests/opaque_shadow.ray"
        );
        let world = World::new(crate::parse::load_scene(path.as_ref()).unwrap());
        let s = RenderSettings::for_width(&world, 20, TraceOptions::default());
        let mut tree = record_pixel(&world, &s, 10, 9);
        tree.scene = "opaque_shadow.ray".into();
        let expected = "\
raytree-text v2
scene opaque_shadow.ray
pixel 10,9 (course i,j 10,10) image 20x20 depth=3 epsilon=course
node 0 primary depth=0
    ray       o=(0 0 5) eps=1e-5 d=(0 0 -1)
    image     x=0.5 y=0.5 A=(0 0 4)
    hit       square#0 t=5 p=(0 0 0) ng=(0 0 1) ns=(0 0 1) entering
    material  ke=(0 0 0) ka=(0.2 0.4 0.6) kd=(0.8 0.8 0.8) ks=(0 0 0) kr=(0 0 0) kt=(0 0 0) n=0 index=1
    object    o=(0 0 0.5) d=(0 0 -0.1) p=(0 0 0) n=(0 0 1)
    local     emissive=(0 0 0) ambient=(0.1 0.2 0.3)
    light     L1 L=(0.6 0 0.8) N.L=0.8 H=(0.316228 0 0.948683) N.H=0.948683 dist=5 fdist=0.04 \
shadow=(0 0 0) diffuse=(0.64 0.64 0.64) specular=(0 0 0) adds=(0 0 0)
    result    color=(0.1 0.2 0.3) end=nothing to trace (no kr, no kt)
  node 0.L1 shadow light=1 depth=0
      ray       o=(0 0 0) eps=1e-5 d=(0.6 0 0.8)
      crosses   sphere#1 t=2 p=(1.2 0 1.6) kt=(0 0 0)
      result    atten=(0 0 0) end=blocked
color linear (0.1 0.2 0.3) rgb8 (25 51 76)
";
        assert_eq!(to_text_lines(&world, &tree), expected);
    }

    /// A tree traced with a teaching switch says so under its header, in both text forms.
    #[test]
    fn a_tree_with_a_mistake_on_says_so() {
        let world = World::new(crate::builtin::whitted().unwrap());
        let mut o = TraceOptions::default();
        o.mistakes = o.mistakes.with(crate::trace::Mistake::NoEpsilon);
        let s = RenderSettings::for_width(&world, 40, o);
        let tree = record_pixel(&world, &s, 20, 20);
        let line = "WRONG ON PURPOSE: mistakes no-epsilon (teaching switches)";
        assert_eq!(to_text_lines(&world, &tree).lines().nth(3), Some(line));
        assert_eq!(to_text(&world, &tree).lines().nth(2), Some(line));
        let right = record_pixel(
            &world,
            &RenderSettings::for_width(&world, 40, TraceOptions::default()),
            20,
            20,
        );
        assert!(!to_text_lines(&world, &right).contains("WRONG"));
    }
}
