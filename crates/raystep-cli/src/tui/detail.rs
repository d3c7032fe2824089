//! The numbers of one node, as labelled lines: the node's description ([`raystep::tree::describe`]), one
//! quantity per line, only the sections the node has. Every number the stepper prints goes
//! through [`num`]: significant digits ([`raystep::text::significant`], like C's `%g`), so that a
//! self-hit's `t` of 1e-16 reads 1e-16 and an offset origin differs visibly from the origin.

use glam::DVec3;
use ratatui::text::{Line, Span};
use raystep::render::to_rgb8;
use raystep::text::{SIGNIFICANT_DIGITS, significant};
use raystep::trace::RayKind;
use raystep::tree::{Node, PixelTree, describe};
use raystep::world::World;

use super::theme::Theme;

pub use raystep::tree::object_label;

/// A number as the stepper prints it: [`SIGNIFICANT_DIGITS`] significant digits.
pub fn num(x: f64) -> String {
    significant(x, SIGNIFICANT_DIGITS)
}

/// A vector as `(x y z)` with [`num`] components.
pub fn v3(v: DVec3) -> String {
    format!("({} {} {})", num(v.x), num(v.y), num(v.z))
}

/// How deep node `i` sits in the tree (the primary ray is 0; a shadow ray is one below its hit).
pub fn tree_depth(nodes: &[Node], i: usize) -> usize {
    let mut d = 0;
    let mut at = nodes[i].parent;
    while let Some(p) = at {
        d += 1;
        at = nodes[p].parent;
    }
    d
}

/// A one-line summary of a node, for the tree pane: what it hit, or how a shadow ray ended.
pub fn summary(world: &World, n: &Node) -> String {
    match (&n.hit, n.start.kind) {
        (_, RayKind::Shadow) => {
            let what = n.end.map_or("", |e| e.name());
            match n.crossings.last() {
                Some(c) if c.kt == DVec3::ZERO => {
                    format!("{what} by {}", object_label(world, c.object))
                }
                Some(_) if n.color.x == n.color.y && n.color.y == n.color.z => {
                    format!("{what}, atten {}", num(n.color.x))
                }
                Some(_) => format!("{what}, atten {}", v3(n.color)),
                None => what.to_string(),
            }
        }
        (Some(h), _) => format!("{} t={}", object_label(world, h.hit.object), num(h.hit.t)),
        (None, _) => "miss".to_string(),
    }
}

/// The line of `lines` a lesson's term ("diffuse", "ambient") points at: the first whose label
/// is the term, else the first heading or value that mentions it.
pub fn find_term(lines: &[Line], term: &str) -> Option<usize> {
    let label = |l: &Line| l.spans.first().map(|s| s.content.trim().to_string());
    lines
        .iter()
        .position(|l| label(l).as_deref() == Some(term))
        .or_else(|| lines.iter().position(|l| l.to_string().contains(term)))
}

struct Out<'t> {
    lines: Vec<Line<'static>>,
    theme: &'t Theme,
}

impl Out<'_> {
    fn heading(&mut self, s: impl Into<String>) {
        self.lines
            .push(Line::from(Span::styled(s.into(), self.theme.heading())));
    }
    fn kv(&mut self, k: &str, v: impl Into<String>) {
        self.lines.push(Line::from(vec![
            Span::styled(format!("{k:<8}"), self.theme.label()),
            Span::raw(v.into()),
        ]));
    }
    fn warn(&mut self, s: impl Into<String>) {
        self.lines
            .push(Line::from(Span::styled(s.into(), self.theme.warn())));
    }
}

/// The detail lines of node `i`.
/// A lecture quantity with significant digits ([`raystep::text::significant`]).
fn sig(x: f64) -> String {
    raystep::text::significant(x, raystep::text::SIGNIFICANT_DIGITS)
}

fn sig3(v: DVec3) -> String {
    format!("({} {} {})", sig(v.x), sig(v.y), sig(v.z))
}

pub fn lines(world: &World, tree: &PixelTree, i: usize, theme: &Theme) -> Vec<Line<'static>> {
    let n = describe(world, tree, i);
    let mut o = Out {
        lines: Vec::new(),
        theme,
    };
    o.heading(format!(
        "{} {} · step {}/{} · depth {}",
        n.id,
        n.kind.name(),
        i + 1,
        tree.nodes.len(),
        n.depth
    ));
    if let Some(j) = n.light {
        o.kv("light", format!("L{j} ({})", n.light_kind.unwrap_or("?")));
    }
    o.kv("origin", v3(n.origin.0));
    if let Some(off) = n.offset_origin {
        o.kv("offset", v3(off.0));
    }
    o.kv("epsilon", format!("t > {}", num(n.epsilon)));
    o.kv("dir", v3(n.direction.0));
    if let Some(p) = &n.image_plane {
        o.heading("image plane");
        o.kv("x, y", format!("{}  {}  (i/W, j/H)", sig(p.x), sig(p.y)));
        o.kv("A", sig3(p.point.0));
    }
    for c in &n.crossings {
        o.kv("crosses", format!("{} t={}", c.label(), num(c.t)));
        o.kv("  kt", v3(c.kt.0));
    }
    if let Some(h) = &n.hit {
        o.heading("hit");
        o.kv("object", format!("{} t={}", h.label(), num(h.t)));
        o.kv("point", v3(h.point.0));
        o.kv("N geom", v3(h.geometric_normal.0));
        o.kv("N shade", v3(h.shading_normal.0));
        if h.leaving {
            o.warn("leaving the object: normal flipped");
        } else {
            o.kv("side", "entering (outside)");
        }
        if let Some(t) = h.triangle {
            let [a, b, c] = t.bary.map(num);
            o.kv("tri", format!("{} bary ({a} {b} {c})", t.index));
        }
        if let Some(os) = &h.object_space {
            o.heading("object space (M^-1)");
            o.kv("origin", sig3(os.origin.0));
            o.kv("dir", sig3(os.direction.0));
            o.kv("point", sig3(os.point.0));
            o.kv("normal", sig3(os.normal.0));
        }
        if let Some(q) = &h.quadratic {
            o.heading("quadratic a t² + b t + c");
            o.kv("a b c", format!("{}  {}  {}", sig(q.a), sig(q.b), sig(q.c)));
            o.kv("disc", sig(q.disc));
            match q.roots {
                Some([r0, r1]) => o.kv("roots", format!("{}  {}", sig(r0), sig(r1))),
                None => o.warn("no real root"),
            }
        }
        let m = &h.material;
        o.heading("material");
        o.kv("ke", v3(m.ke.0));
        o.kv("ka", v3(m.ka.0));
        o.kv("kd", v3(m.kd.0));
        o.kv("ks", v3(m.ks.0));
        o.kv("kr", v3(m.kr.0));
        o.kv("kt", v3(m.kt.0));
        o.kv("shine n", num(m.shininess));
        o.kv("index", num(m.index));
    }
    if let Some(local) = &n.local {
        o.heading("local terms");
        o.kv("emit", v3(local.emissive.0));
        o.kv("ambient", v3(local.ambient.0));
    }
    for t in &n.lights {
        o.heading(format!("light L{} ({})", t.light, t.kind));
        o.kv("L", v3(t.L.0));
        o.kv("N.L", num(t.N_dot_L));
        if t.behind {
            o.warn("behind the surface: no shadow ray, adds 0");
        }
        o.kv("H", v3(t.H.0));
        o.kv("N.H", num(t.N_dot_H));
        if let Some(d) = t.distance {
            o.kv("dist", num(d));
        }
        o.kv("f_dist", num(t.distance_attenuation));
        let ray = t
            .shadow_ray
            .map(|id| format!("  ray {id}"))
            .unwrap_or_default();
        o.kv("shadow", format!("{}{ray}", v3(t.shadow_attenuation.0)));
        o.kv("diffuse", v3(t.diffuse.0));
        o.kv("spec", v3(t.specular.0));
        o.kv("adds", v3(t.contribution.0));
    }
    if let Some(r) = &n.reflect {
        o.heading("reflection");
        o.kv("kr", v3(r.kr.0));
        if let Some(f) = r.F {
            o.kv("F", format!("{}  (kr + F kt)", num(f)));
        }
        o.kv("R", v3(r.R.0));
    }
    if let Some(r) = &n.refract {
        o.heading("refraction");
        o.kv("kt", v3(r.kt.0));
        o.kv("n_i n_t", format!("{}  {}", num(r.n_i), num(r.n_t)));
        o.kv("cos_i", num(r.cos_i));
        o.kv("sin²t", num(r.sin2_t));
        let theta_t = r
            .theta_t
            .map_or_else(|| "-".to_string(), |t| format!("{}°", sig(t)));
        o.kv("θi θt", format!("{}°  {theta_t}", sig(r.theta_i)));
        match r.T {
            Some(t) => o.kv("T", v3(t.0)),
            None => o.warn("TIR: sin²t > 1, no refracted ray"),
        }
        if let Some(f) = r.F {
            o.kv("F", format!("{}  ((1 - F) kt)", num(f)));
        }
    }
    if let Some(a) = &n.absorption {
        o.heading("absorption (Beer)");
        o.kv("distance", num(a.distance));
        o.kv("factor", v3(a.factor.0));
    }
    o.heading("result");
    if n.kind == RayKind::Shadow {
        o.kv("atten", v3(n.color.0));
    } else {
        o.kv("color", v3(n.color.0));
        if tree.nodes[i].parent.is_none() {
            let b = to_rgb8(tree.color);
            o.kv("rgb8", format!("({} {} {})", b[0], b[1], b[2]));
        }
    }
    o.kv("end", n.end.map_or("unfinished", |e| e.name()));
    o.lines
}
