//! The ray tree of one pixel: a [`Recorder`] that keeps every step of the recursion, and its dumps.
//!
//! Node ids are stable paths: the primary ray is `0`; its shadow ray toward light j (1-based) is
//! `0.L<j>`, its reflected ray `0.R`, its refracted ray `0.T`, then `0.T.R`, `0.T.T.L1`, ... Nodes
//! are stored in evaluation order (the order the recursion started them).
//!
//! The text format (`raytree v1`) is line-oriented for snapshot tests: a header, one line per
//! node in evaluation order, the final colour last; fixed decimals, `-0` printed as `0`, no timings
//! and no file paths. The JSON format carries the same content (schema `raystep-raytree/1`, see
//! `docs/raytree.md`).

use std::fmt::Write as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;
use serde::Serialize;
use serde_json::{Value, json};

use crate::camera::course_coords;
use crate::imageio::to_rgb8;
use crate::node::{
    AbsorptionView, CrossingView, HitView, ImagePlaneView, LightView, LocalView, MaterialView,
    NodeView, ObjectSpaceView, QuadraticView, ReflectView, RefractView, TriangleView, V3,
};
use crate::settings::{RenderSettings, trace_pixel};
use crate::trace::{
    Absorption, Crossing, EndReason, HitRecord, LightTerm, RayKind, RayStart, Recorder,
    ReflectStep, RefractStep,
};
use crate::world::World;

/// One ray of the tree with everything the recursion computed for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The node's path from the primary ray (`0`, `0.R`, `0.R.L1`, ...), as the dumps write it.
    pub id: String,
    /// How the ray started: kind, depth, origin, direction, epsilon.
    pub start: RayStart,
    /// What it hit and the shading there, if it hit something.
    pub hit: Option<HitRecord>,
    /// `(ke, ka I_a [times kt inside])`.
    pub local: Option<(DVec3, DVec3)>,
    /// Per light, in light order; `shadow_node` is the index of its shadow ray, if one was cast.
    pub lights: Vec<(LightTerm, Option<usize>)>,
    /// Surfaces a shadow ray crossed.
    pub crossings: Vec<Crossing>,
    /// The reflection step, if a reflected ray was spawned.
    pub reflect: Option<ReflectStep>,
    /// The refraction step (or total internal reflection), if one was taken.
    pub refract: Option<RefractStep>,
    /// Beer's law only: what the medium absorbed on the way to this ray's hit.
    pub absorption: Option<Absorption>,
    /// The colour the ray returned.
    pub color: DVec3,
    /// Why the recursion stopped here, if it did.
    pub end: Option<EndReason>,
    /// The parent node's index, `None` for the primary ray.
    pub parent: Option<usize>,
    /// The child nodes' indices, in the order they were traced.
    pub children: Vec<usize>,
}

/// Records a whole tree.
#[derive(Debug, Clone, Default)]
pub struct TreeRecorder {
    /// The nodes, in the order their rays started (the primary ray first).
    pub nodes: Vec<Node>,
    stack: Vec<usize>,
    /// The shadow node most recently ended, waiting for its light term.
    last_shadow: Option<usize>,
    /// Stop tracing once this many nodes are kept (`None`: no limit).
    limit: Option<usize>,
    /// Stop tracing once this is raised: whoever asked for the tree no longer wants it.
    cancel: Option<Arc<AtomicBool>>,
}

impl Recorder for TreeRecorder {
    const ENABLED: bool = true;

    fn begin(&mut self, ray: &RayStart) {
        let parent = self.stack.last().copied();
        let id = match parent {
            None => "0".to_string(),
            Some(p) => {
                let pid = &self.nodes[p].id;
                match ray.kind {
                    RayKind::Shadow => format!("{pid}.L{}", ray.light.map_or(0, |l| l + 1)),
                    RayKind::Reflected => format!("{pid}.R"),
                    RayKind::Refracted => format!("{pid}.T"),
                    RayKind::Primary => format!("{pid}.P"),
                }
            }
        };
        let index = self.nodes.len();
        self.nodes.push(Node {
            id,
            start: *ray,
            hit: None,
            local: None,
            lights: Vec::new(),
            crossings: Vec::new(),
            reflect: None,
            refract: None,
            absorption: None,
            color: DVec3::ZERO,
            end: None,
            parent,
            children: Vec::new(),
        });
        if let Some(p) = parent {
            self.nodes[p].children.push(index);
        }
        self.stack.push(index);
    }

    fn hit(&mut self, hit: &HitRecord) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].hit = Some(*hit);
        }
    }

    fn local(&mut self, emissive: DVec3, ambient: DVec3) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].local = Some((emissive, ambient));
        }
    }

    fn crossing(&mut self, c: &Crossing) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].crossings.push(*c);
        }
    }

    fn light(&mut self, term: &LightTerm) {
        let shadow = self.last_shadow.take();
        if let Some(&i) = self.stack.last() {
            self.nodes[i].lights.push((*term, shadow));
        }
    }

    fn reflect(&mut self, step: &ReflectStep) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].reflect = Some(*step);
        }
    }

    fn refract(&mut self, step: &RefractStep) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].refract = Some(*step);
        }
    }

    fn absorb(&mut self, a: &Absorption) {
        if let Some(&i) = self.stack.last() {
            self.nodes[i].absorption = Some(*a);
        }
    }

    fn end(&mut self, color: DVec3, reason: EndReason) {
        if let Some(i) = self.stack.pop() {
            self.nodes[i].color = color;
            self.nodes[i].end = Some(reason);
            self.last_shadow = (self.nodes[i].start.kind == RayKind::Shadow).then_some(i);
        }
    }

    fn full(&self) -> bool {
        self.limit.is_some_and(|l| self.nodes.len() >= l)
            || self
                .cancel
                .as_ref()
                .is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// A recorded pixel: the tree plus what it is the tree of.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelTree {
    /// The scene's name.
    pub scene: String,
    /// PNG column of the pixel.
    pub x: u32,
    /// PNG row of the pixel (0 at the top).
    pub y: u32,
    /// The image and trace settings it was traced with.
    pub settings: RenderSettings,
    /// The nodes, primary ray first.
    pub nodes: Vec<Node>,
    /// The primary ray's colour (after the non-finite guard).
    pub color: DVec3,
}

impl PixelTree {
    /// The primary colour as the PNG's bytes.
    pub fn rgb8(&self) -> [u8; 3] {
        to_rgb8(self.color)
    }

    /// The node with this id, if there is one.
    pub fn node(&self, id: &str) -> Option<&Node> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// True if any refraction in the tree was total internal reflection.
    pub fn has_tir(&self) -> bool {
        self.nodes
            .iter()
            .any(|n| n.refract.is_some_and(|r| r.t.is_none()))
    }
}

/// Traces PNG pixel `(x, y)` and records its tree through the renderer's own recursion.
pub fn record_pixel(world: &World, settings: &RenderSettings, x: u32, y: u32) -> PixelTree {
    record(world, settings, x, y, TreeRecorder::default())
}

/// The most rays `raystep tree` dumps: a tree branching at every surface doubles with each level
/// of depth, and its dump grows faster than the tree (nested JSON: about 50 KB of memory per ray
/// at depth 16). Lesson trees have tens of rays.
pub const MAX_TREE_NODES: usize = 20_000;

/// [`record_pixel`] that gives up, returning `None`, once the tree has more than `max_nodes`
/// rays; it stops tracing there, so an exponential tree costs no more than `max_nodes` rays.
pub fn record_pixel_limited(
    world: &World,
    settings: &RenderSettings,
    x: u32,
    y: u32,
    max_nodes: usize,
) -> Option<PixelTree> {
    record_pixel_within(world, settings, x, y, max_nodes, None).ok()
}

/// Why [`record_pixel_within`] gave no tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unrecorded {
    /// The tree has more rays than allowed.
    TooLarge,
    /// The cancel flag was raised before the tree was complete.
    Cancelled,
}

/// [`record_pixel_limited`] that also gives up as soon as `cancel` is raised (checked before each
/// ray), for a caller that may stop wanting the tree while it is traced: the stepper traces on a
/// worker thread and drops a tree that a newer request or quitting has made stale.
pub fn record_pixel_within(
    world: &World,
    settings: &RenderSettings,
    x: u32,
    y: u32,
    max_nodes: usize,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<PixelTree, Unrecorded> {
    let rec = TreeRecorder {
        // One more than allowed, to tell a tree of exactly `max_nodes` from a cut one.
        limit: Some(max_nodes.saturating_add(1)),
        cancel: cancel.clone(),
        ..TreeRecorder::default()
    };
    let tree = record(world, settings, x, y, rec);
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        Err(Unrecorded::Cancelled)
    } else if tree.nodes.len() > max_nodes {
        Err(Unrecorded::TooLarge)
    } else {
        Ok(tree)
    }
}

fn record(
    world: &World,
    settings: &RenderSettings,
    x: u32,
    y: u32,
    rec: TreeRecorder,
) -> PixelTree {
    let (color, tracer) = trace_pixel(world, settings, x, y, rec);
    // The scene's file name only: dumps carry no paths (they are compared across machines).
    let scene = std::path::Path::new(&world.scene.name)
        .file_name()
        .map_or_else(
            || world.scene.name.clone(),
            |n| n.to_string_lossy().into_owned(),
        );
    PixelTree {
        scene,
        x,
        y,
        settings: *settings,
        nodes: tracer.rec.nodes,
        color,
    }
}

/// A number with fixed decimals; `-0` prints as `0`.
pub fn num(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    let s = format!("{x:.6}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A vector as `(x y z)` with [`num`] components.
pub fn v3(v: DVec3) -> String {
    format!("({} {} {})", num(v.x), num(v.y), num(v.z))
}

/// An object as `kind#index`, e.g. `sphere#2`.
pub fn object_label(world: &World, i: u32) -> String {
    let kind = world
        .scene
        .objects
        .get(i as usize)
        .map_or("?", |o| o.shape.kind_name());
    format!("{kind}#{i}")
}

/// A number of the lecture's quantities, with significant digits ([`crate::text::significant`]).
fn sig(x: f64) -> String {
    crate::text::significant(x, crate::text::SIGNIFICANT_DIGITS)
}

/// A vector as `(x y z)` with [`sig`] components.
fn sig3(v: DVec3) -> String {
    format!("({} {} {})", sig(v.x), sig(v.y), sig(v.z))
}

/// The text dumps' warning line for a tree traced with teaching switches on, or nothing: only
/// such a tree says so, every other dump stays as it was.
pub fn wrong_on_purpose_line(tree: &PixelTree) -> String {
    let m = tree.settings.opts.mistakes;
    if m.is_empty() {
        return String::new();
    }
    format!(
        "WRONG ON PURPOSE: mistakes {} (teaching switches)\n",
        m.names()
    )
}

/// The `raytree v1` text dump.
pub fn to_text(world: &World, tree: &PixelTree) -> String {
    let s = &tree.settings;
    let (i, j) = course_coords(s.height, tree.x, tree.y);
    let mut out = String::new();
    let _ = writeln!(out, "raytree v1");
    // One line whatever the file is called: a newline in its name is written `\n`.
    let _ = writeln!(
        out,
        "scene {} | pixel {},{} (course i,j {},{}) | image {}x{} | depth {} | epsilon {}",
        crate::text::printable(&tree.scene),
        tree.x,
        tree.y,
        i,
        j,
        s.width,
        s.height,
        s.opts.max_depth,
        s.opts.epsilon.name()
    );
    out.push_str(&wrong_on_purpose_line(tree));
    for i in 0..tree.nodes.len() {
        let _ = writeln!(out, "{}", node_line(&describe(world, tree, i)));
    }
    let c = tree.color;
    let b = tree.rgb8();
    let _ = writeln!(
        out,
        "color linear {} rgb8 ({} {} {})",
        v3(c),
        b[0],
        b[1],
        b[2]
    );
    out
}

/// Node `i` of `tree`, described.
pub fn describe<'t>(world: &'t World, tree: &'t PixelTree, i: usize) -> NodeView<'t> {
    let n = &tree.nodes[i];
    let st = &n.start;
    let objects = &world.scene.objects;
    let object_kind = |o: u32| objects.get(o as usize).map(|o| o.shape.kind_name());
    let light_kind = |j: usize| world.scene.lights.get(j).map_or("?", |l| l.kind_name());
    let q = crate::quantities::of_node(world, tree, n);
    NodeView {
        id: &n.id,
        kind: st.kind,
        depth: st.depth,
        light: st.light.map(|j| j + 1),
        light_kind: st.light.map(light_kind),
        origin: V3(st.origin),
        offset_origin: st.offset_origin.map(V3),
        epsilon: st.t_min,
        direction: V3(st.dir),
        image_plane: q.image_plane.map(|p| ImagePlaneView {
            x: p.x,
            y: p.y,
            point: V3(p.point),
        }),
        crossings: n
            .crossings
            .iter()
            .map(|c| CrossingView {
                object: c.object,
                object_kind: object_kind(c.object),
                t: c.t,
                point: V3(c.point),
                kt: V3(c.kt),
            })
            .collect(),
        hit: n.hit.as_ref().map(|h| {
            let m = &h.material;
            HitView {
                t: h.hit.t,
                object: h.hit.object,
                object_kind: object_kind(h.hit.object),
                object_name: objects
                    .get(h.hit.object as usize)
                    .and_then(|o| o.name.as_deref()),
                point: V3(h.hit.point),
                geometric_normal: V3(h.hit.geometric_normal),
                shading_normal: V3(h.normal),
                leaving: h.leaving,
                uv: h.hit.uv.to_array(),
                triangle: h.hit.triangle.map(|t| TriangleView {
                    index: t.triangle,
                    bary: t.bary,
                }),
                material: MaterialView {
                    ke: V3(m.ke),
                    ka: V3(m.ka),
                    kd: V3(m.kd),
                    ks: V3(m.ks),
                    kr: V3(m.kr),
                    kt: V3(m.kt),
                    shininess: m.shininess,
                    index: m.index,
                },
                object_space: q.object.map(|o| ObjectSpaceView {
                    origin: V3(o.origin),
                    direction: V3(o.dir),
                    point: V3(o.point),
                    normal: V3(o.normal),
                }),
                quadratic: q.quadratic.map(|k| QuadraticView {
                    a: k.a,
                    b: k.b,
                    c: k.c,
                    disc: k.discriminant,
                    roots: k.roots.map(|(r0, r1)| [r0, r1]),
                }),
            }
        }),
        local: n.local.map(|(ke, amb)| LocalView {
            emissive: V3(ke),
            ambient: V3(amb),
        }),
        lights: n
            .lights
            .iter()
            .map(|(t, s)| LightView {
                light: t.light + 1,
                kind: light_kind(t.light),
                L: V3(t.l),
                N_dot_L: t.n_dot_l,
                H: V3(t.h),
                N_dot_H: t.n_dot_h,
                distance: t.distance,
                distance_attenuation: t.distance_attenuation,
                shadow_attenuation: V3(t.shadow_attenuation),
                diffuse: V3(t.diffuse),
                specular: V3(t.specular),
                contribution: V3(t.contribution),
                behind: t.behind,
                shadow_ray: s.map(|i| tree.nodes[i].id.as_str()),
            })
            .collect(),
        reflect: n.reflect.map(|r| ReflectView {
            kr: V3(r.kr),
            R: V3(r.r),
            F: r.fresnel,
        }),
        refract: n.refract.map(|r| RefractView {
            kt: V3(r.kt),
            n_i: r.n_i,
            n_t: r.n_t,
            cos_i: r.cos_i,
            sin2_t: r.sin2_t,
            tir: r.t.is_none(),
            T: r.t.map(V3),
            theta_i: q.snell.map_or(f64::NAN, |s| s.theta_i),
            theta_t: q.snell.and_then(|s| s.theta_t),
            F: r.fresnel,
        }),
        absorption: n.absorption.map(|a| AbsorptionView {
            distance: a.distance,
            factor: V3(a.factor),
        }),
        color: V3(n.color),
        end: n.end,
    }
}

/// One part of a node as the text dumps print it: the one-line dump writes `prefix body` after
/// a ` | ` (the ray part joins the node's head), the multi-line dump writes `label` then `body`.
pub(crate) struct Part {
    pub label: &'static str,
    pub prefix: &'static str,
    pub body: String,
}

/// A node's id, kind, light and depth: the head both text dumps start a node with.
pub(crate) fn node_head(n: &NodeView) -> String {
    let mut l = format!("{} {}", n.id, n.kind.name());
    if let Some(j) = n.light {
        let _ = write!(l, " light={j}");
    }
    let _ = write!(l, " depth={}", n.depth);
    l
}

/// A node's parts in dump order, the recorded numbers printed with `num` (the one-line dump's
/// fixed decimals or significant digits); the lecture's derived quantities always with
/// significant digits.
pub(crate) fn node_parts(n: &NodeView, num: fn(f64) -> String) -> Vec<Part> {
    let v3 = |v: DVec3| format!("({} {} {})", num(v.x), num(v.y), num(v.z));
    let mut parts = Vec::new();
    let mut part = |label, prefix, body| {
        parts.push(Part {
            label,
            prefix,
            body,
        })
    };

    let mut ray = format!("o={}", v3(n.origin.0));
    if let Some(o) = n.offset_origin {
        let _ = write!(ray, " offset_o={}", v3(o.0));
    }
    let _ = write!(ray, " eps={} d={}", num(n.epsilon), v3(n.direction.0));
    part("ray", "", ray);
    if let Some(p) = &n.image_plane {
        let (x, y, a) = (sig(p.x), sig(p.y), sig3(p.point.0));
        part("image", "image", format!("x={x} y={y} A={a}"));
    }
    for c in &n.crossings {
        let (t, p, kt) = (num(c.t), v3(c.point.0), v3(c.kt.0));
        part(
            "crosses",
            "crosses",
            format!("{} t={t} p={p} kt={kt}", c.label()),
        );
    }
    if let Some(h) = &n.hit {
        let side = if h.leaving {
            "leaving (normal flipped)"
        } else {
            "entering"
        };
        let mut hit = format!(
            "{} t={} p={} ng={} ns={} {side}",
            h.label(),
            num(h.t),
            v3(h.point.0),
            v3(h.geometric_normal.0),
            v3(h.shading_normal.0)
        );
        if let Some(t) = h.triangle {
            let [a, b, c] = t.bary.map(num);
            let _ = write!(hit, " tri={} bary=({a} {b} {c})", t.index);
        }
        part("hit", "hit", hit);
        let m = &h.material;
        let mat = format!(
            "ke={} ka={} kd={} ks={} kr={} kt={} n={} index={}",
            v3(m.ke.0),
            v3(m.ka.0),
            v3(m.kd.0),
            v3(m.ks.0),
            v3(m.kr.0),
            v3(m.kt.0),
            num(m.shininess),
            num(m.index)
        );
        part("material", "mat", mat);
        if let Some(o) = &h.object_space {
            let body = format!(
                "o={} d={} p={} n={}",
                sig3(o.origin.0),
                sig3(o.direction.0),
                sig3(o.point.0),
                sig3(o.normal.0)
            );
            part("object", "object", body);
        }
        if let Some(q) = &h.quadratic {
            let (a, b, c, d) = (sig(q.a), sig(q.b), sig(q.c), sig(q.disc));
            let mut body = format!("a={a} b={b} c={c} disc={d}");
            if let Some([r0, r1]) = q.roots {
                let _ = write!(body, " roots=({} {})", sig(r0), sig(r1));
            }
            part("quadratic", "quadratic", body);
        }
    }
    if let Some(local) = &n.local {
        let (ke, amb) = (v3(local.emissive.0), v3(local.ambient.0));
        part("local", "", format!("emissive={ke} ambient={amb}"));
    }
    for t in &n.lights {
        let mut term = format!(
            "L{} L={} N.L={} H={} N.H={}",
            t.light,
            v3(t.L.0),
            num(t.N_dot_L),
            v3(t.H.0),
            num(t.N_dot_H)
        );
        if let Some(d) = t.distance {
            let _ = write!(term, " dist={}", num(d));
        }
        let _ = write!(
            term,
            " fdist={} shadow={} diffuse={} specular={} adds={}",
            num(t.distance_attenuation),
            v3(t.shadow_attenuation.0),
            v3(t.diffuse.0),
            v3(t.specular.0),
            v3(t.contribution.0)
        );
        if t.behind {
            term.push_str(" (term is zero: no shadow ray)");
        }
        part("light", "", term);
    }
    if let Some(r) = &n.reflect {
        let mut body = format!("kr={} R={}", v3(r.kr.0), v3(r.R.0));
        if let Some(f) = r.F {
            let _ = write!(body, " F={}", num(f));
        }
        part("reflect", "reflect", body);
    }
    if let Some(r) = &n.refract {
        let mut body = format!(
            "kt={} n_i={} n_t={} cos_i={} sin2_t={}",
            v3(r.kt.0),
            num(r.n_i),
            num(r.n_t),
            num(r.cos_i),
            num(r.sin2_t)
        );
        match r.T {
            Some(t) => {
                let _ = write!(body, " T={}", v3(t.0));
            }
            None => body.push_str(" TIR"),
        }
        if let Some(f) = r.F {
            let _ = write!(body, " F={}", num(f));
        }
        let _ = write!(body, " theta_i={}", sig(r.theta_i));
        if let Some(t) = r.theta_t {
            let _ = write!(body, " theta_t={}", sig(t));
        }
        part("refract", "refract", body);
    }
    if let Some(a) = &n.absorption {
        let (d, f) = (num(a.distance), v3(a.factor.0));
        part("absorbed", "absorbed", format!("d={d} factor={f}"));
    }
    let end = n.end.map_or("unfinished", |e| e.name());
    let what = if n.kind == RayKind::Shadow {
        "atten"
    } else {
        "color"
    };
    part("result", "", format!("{what}={} end={end}", v3(n.color.0)));
    parts
}

fn node_line(n: &NodeView) -> String {
    let mut l = node_head(n);
    for (i, p) in node_parts(n, num).iter().enumerate() {
        l.push_str(if i == 0 { " " } else { " | " });
        if !p.prefix.is_empty() {
            l.push_str(p.prefix);
            l.push(' ');
        }
        l.push_str(&p.body);
    }
    l
}

/// A node and its children, nested: the JSON dump's `root`.
#[derive(Serialize)]
struct Nested<'t> {
    #[serde(flatten)]
    node: NodeView<'t>,
    children: Vec<Nested<'t>>,
}

fn nested<'t>(world: &'t World, tree: &'t PixelTree, i: usize) -> Nested<'t> {
    Nested {
        node: describe(world, tree, i),
        children: tree.nodes[i]
            .children
            .iter()
            .map(|&c| nested(world, tree, c))
            .collect(),
    }
}

/// The JSON dump (schema `raystep-raytree/1`).
pub fn to_json(world: &World, tree: &PixelTree) -> Value {
    let s = &tree.settings;
    let (i, j) = course_coords(s.height, tree.x, tree.y);
    let root = if tree.nodes.is_empty() {
        Value::Null
    } else {
        serde_json::to_value(nested(world, tree, 0)).unwrap_or(Value::Null)
    };
    let mut v = json!({
        "schema": "raystep-raytree/1",
        "scene": tree.scene,
        "pixel": [tree.x, tree.y],
        "course_ij": [i, j],
        "image": [s.width, s.height],
        "depth": s.opts.max_depth,
        "epsilon": s.opts.epsilon.name(),
        "color": tree.color.to_array(),
        "rgb8": tree.rgb8(),
        "root": root,
    });
    // Present only when a teaching switch is on (the mistakes' command-line names).
    if !s.opts.mistakes.is_empty() {
        v["mistakes"] = s.opts.mistakes.iter().map(|m| m.name()).collect();
    }
    v
}

/// A Graphviz DOT rendering of the tree.
pub fn to_dot(world: &World, tree: &PixelTree) -> String {
    let mut out = String::from("digraph raytree {\n  node [shape=box, fontname=\"monospace\"];\n");
    for (i, node) in tree.nodes.iter().enumerate() {
        let n = describe(world, tree, i);
        let what = match &n.hit {
            Some(h) => format!("hit {} t={}", h.label(), num(h.t)),
            None if n.kind == RayKind::Shadow => format!("atten {}", v3(n.color.0)),
            None => "miss".into(),
        };
        let _ = writeln!(
            out,
            "  \"{}\" [label=\"{} {}\\n{}\\ncolor {}\\n{}\"];",
            n.id,
            n.id,
            n.kind.name(),
            what,
            v3(n.color.0),
            n.end.map_or("", |e| e.name())
        );
        if let Some(p) = node.parent {
            let _ = writeln!(out, "  \"{}\" -> \"{}\";", tree.nodes[p].id, n.id);
        }
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::TraceOptions;

    #[test]
    fn the_text_header_is_one_line_whatever_the_file_name() {
        let src = "SBT-raytracer 1.0\ncamera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\nsphere {}\n";
        let world =
            World::new(crate::parse::parse_scene(src, "dir/a\nb\u{1b}[2J.ray", None).unwrap());
        let s = RenderSettings::for_width(&world, 4, TraceOptions::default());
        let mut tree = record_pixel(&world, &s, 2, 2);
        let expected = "scene a\\nb\\u{1b}[2J.ray | pixel 2,2 (course i,j 2,1) | image 4x4 | depth 3 | epsilon course";
        let text = to_text(&world, &tree);
        assert_eq!(text.lines().nth(1), Some(expected), "{text}");
        // The dump escapes whatever name the tree carries, not only names the parser made.
        tree.scene = "a\nb\r.ray".into();
        let text = to_text(&world, &tree);
        assert!(
            text.lines()
                .nth(1)
                .unwrap()
                .starts_with("scene a\\nb\\r.ray | pixel"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 2 + tree.nodes.len() + 1);
    }
}
