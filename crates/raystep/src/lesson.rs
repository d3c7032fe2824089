//! Lessons: guided walkthroughs of the lecture on the project's scenes.
//!
//! A lesson is a TOML file in `lessons/` (format in `lessons/README.md`): a title, a scene from
//! `scenes/`, a pixel, and ordered steps. A step has narrative text, optionally something to
//! highlight (a node id such as `0.T`, or a term), trace settings (depth, toggles, epsilon), a
//! question with its answer, and **claims**: facts about the pixel's ray tree that the step's text
//! relies on (`tir`, `blocked 0.L1`, `acne 0.L1`, ...). Tests check every claim against the tree the
//! renderer's own recursion records, so a lesson cannot silently go wrong when the renderer changes.
//!
//! Lessons and the scenes they use are embedded in the binary, so `raystep lesson` works anywhere.

use std::fmt::Write as _;

use serde::Deserialize;

use crate::render::RenderSettings;
use crate::scene::Shape;
use crate::trace::{EndReason, EpsilonPolicy, RayKind, TraceOptions};
use crate::tree::{PixelTree, record_pixel, to_text};
use crate::world::World;

/// Every lesson file, in order (file name, text). A test checks this matches `lessons/`.
pub const LESSON_FILES: &[(&str, &str)] = &[
    (
        "01-eye-rays.toml",
        include_str!("../../../lessons/01-eye-rays.toml"),
    ),
    (
        "02-shading-equation.toml",
        include_str!("../../../lessons/02-shading-equation.toml"),
    ),
    (
        "03-shadows.toml",
        include_str!("../../../lessons/03-shadows.toml"),
    ),
    (
        "04-reflection.toml",
        include_str!("../../../lessons/04-reflection.toml"),
    ),
    (
        "05-refraction-tir.toml",
        include_str!("../../../lessons/05-refraction-tir.toml"),
    ),
    (
        "06-entering-leaving.toml",
        include_str!("../../../lessons/06-entering-leaving.toml"),
    ),
    (
        "07-epsilons-acne.toml",
        include_str!("../../../lessons/07-epsilons-acne.toml"),
    ),
    (
        "08-ray-sphere.toml",
        include_str!("../../../lessons/08-ray-sphere.toml"),
    ),
    (
        "09-ray-triangle.toml",
        include_str!("../../../lessons/09-ray-triangle.toml"),
    ),
    (
        "10-transformed-geometry.toml",
        include_str!("../../../lessons/10-transformed-geometry.toml"),
    ),
    (
        "11-terminating-recursion.toml",
        include_str!("../../../lessons/11-terminating-recursion.toml"),
    ),
    (
        "12-accuracy-costs-time.toml",
        include_str!("../../../lessons/12-accuracy-costs-time.toml"),
    ),
];

/// Scenes lessons may use (path under `scenes/`, text).
pub const SCENE_FILES: &[(&str, &str)] = &[
    ("whitted.ray", crate::builtin::WHITTED),
    (
        "lessons/prism.ray",
        include_str!("../../../scenes/lessons/prism.ray"),
    ),
    (
        "lessons/mesh.ray",
        include_str!("../../../scenes/lessons/mesh.ray"),
    ),
    (
        "lessons/ellipsoid.ray",
        include_str!("../../../scenes/lessons/ellipsoid.ray"),
    ),
    (
        "lessons/mirrors.ray",
        include_str!("../../../scenes/lessons/mirrors.ray"),
    ),
];

/// Trace settings a step may change; unset fields keep the lesson's defaults.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    pub depth: Option<u32>,
    pub shadows: Option<bool>,
    pub reflections: Option<bool>,
    pub refractions: Option<bool>,
    pub transparent_shadows: Option<bool>,
    /// `course`, `zero`, `auto` or a number.
    pub epsilon: Option<String>,
    pub threshold: Option<f64>,
}

/// One step of a lesson.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Step {
    pub text: String,
    /// A node id (`0`, `0.L1`, `0.T.R`) or a term (`ambient`, `diffuse`, `specular`, ...).
    pub highlight: Option<String>,
    /// Another pixel for this step (PNG coordinates at the lesson's width).
    pub pixel: Option<[u32; 2]>,
    #[serde(default)]
    pub settings: Settings,
    pub question: Option<String>,
    pub answer: Option<String>,
    /// Facts about this step's tree that its text relies on; checked by tests.
    #[serde(default)]
    pub claims: Vec<String>,
}

/// A lesson file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Lesson {
    pub title: String,
    /// One line: which part of the lecture.
    pub summary: String,
    /// A scene under `scenes/` (see [`SCENE_FILES`]).
    pub scene: String,
    #[serde(default = "default_width")]
    pub width: u32,
    #[serde(default = "default_depth")]
    pub depth: u32,
    pub pixel: [u32; 2],
    #[serde(rename = "step")]
    pub steps: Vec<Step>,
    /// File name (set when loaded).
    #[serde(skip)]
    pub file: String,
}

fn default_width() -> u32 {
    160
}

fn default_depth() -> u32 {
    3
}

/// A lesson problem: which file, what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct LessonError {
    pub file: String,
    pub message: String,
}

fn err(file: &str, message: impl Into<String>) -> LessonError {
    LessonError {
        file: file.to_string(),
        message: message.into(),
    }
}

/// Parses one lesson file.
pub fn parse_lesson(file: &str, text: &str) -> Result<Lesson, LessonError> {
    let mut l: Lesson = toml::from_str(text).map_err(|e| err(file, e.message().to_string()))?;
    l.file = file.to_string();
    if l.steps.is_empty() {
        return Err(err(file, "a lesson needs at least one [[step]]"));
    }
    for s in &l.steps {
        if s.answer.is_some() && s.question.is_none() {
            return Err(err(file, "a step has an answer but no question"));
        }
        if let Some(e) = &s.settings.epsilon {
            parse_epsilon(e).map_err(|m| err(file, m))?;
        }
        for c in &s.claims {
            Claim::parse(c).map_err(|m| err(file, m))?;
        }
    }
    Ok(l)
}

/// All embedded lessons, in order.
pub fn all() -> Result<Vec<Lesson>, LessonError> {
    LESSON_FILES
        .iter()
        .map(|(f, t)| parse_lesson(f, t))
        .collect()
}

/// Finds a lesson by number (1-based), file name, or a word of its file name (`tir`, `acne`).
pub fn find(key: &str) -> Result<Lesson, LessonError> {
    if key.trim().is_empty() {
        return Err(err(
            "lesson",
            "the name is empty; `raystep lesson` lists them",
        ));
    }
    let lessons = all()?;
    if let Ok(n) = key.parse::<usize>() {
        return lessons.into_iter().nth(n.wrapping_sub(1)).ok_or_else(|| {
            err(
                key,
                format!("no lesson number {n}; `raystep lesson` lists them"),
            )
        });
    }
    let key_l = key.to_lowercase();
    let mut matches: Vec<Lesson> = lessons
        .into_iter()
        .filter(|l| {
            let stem = l.file.trim_end_matches(".toml");
            stem == key_l
                || stem
                    .split_once('-')
                    .is_some_and(|(_, rest)| rest == key_l || rest.split('-').any(|w| w == key_l))
        })
        .collect();
    match matches.len() {
        1 => Ok(matches.remove(0)),
        0 => Err(err(key, "no such lesson; `raystep lesson` lists them")),
        _ => Err(err(
            key,
            format!(
                "ambiguous: {}",
                matches
                    .iter()
                    .map(|l| l.file.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

/// The text of a scene lessons may use.
pub fn scene_text(name: &str) -> Option<&'static str> {
    SCENE_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}

/// Loads the lesson's scene.
pub fn load_world(l: &Lesson) -> Result<World, LessonError> {
    let text =
        scene_text(&l.scene).ok_or_else(|| err(&l.file, format!("unknown scene '{}'", l.scene)))?;
    let scene =
        crate::parse::parse_scene(text, &l.scene, None).map_err(|e| err(&l.file, e.to_string()))?;
    Ok(World::new(scene))
}

pub fn parse_epsilon(s: &str) -> Result<EpsilonPolicy, String> {
    match s {
        "course" => Ok(EpsilonPolicy::Course),
        "zero" => Ok(EpsilonPolicy::Zero),
        "auto" => Ok(EpsilonPolicy::Auto),
        v => match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 0.0 => Ok(EpsilonPolicy::Fixed(x)),
            _ => Err(format!(
                "epsilon '{v}' is not course, zero, auto or a non-negative number"
            )),
        },
    }
}

impl Lesson {
    /// The trace options of a step: the lesson's depth, then the step's settings.
    pub fn options(&self, step: &Step) -> TraceOptions {
        let s = &step.settings;
        let base = TraceOptions {
            max_depth: self.depth,
            ..TraceOptions::default()
        };
        TraceOptions {
            max_depth: s.depth.unwrap_or(base.max_depth),
            shadows: s.shadows.unwrap_or(base.shadows),
            reflections: s.reflections.unwrap_or(base.reflections),
            refractions: s.refractions.unwrap_or(base.refractions),
            transparent_shadows: s.transparent_shadows.unwrap_or(base.transparent_shadows),
            epsilon: s
                .epsilon
                .as_deref()
                .map_or(base.epsilon, |e| parse_epsilon(e).unwrap_or(base.epsilon)),
            threshold: s.threshold.unwrap_or(base.threshold),
            ..base
        }
    }

    /// The pixel of a step.
    pub fn pixel(&self, step: &Step) -> (u32, u32) {
        let p = step.pixel.unwrap_or(self.pixel);
        (p[0], p[1])
    }

    /// Records the tree a step talks about.
    pub fn trace_step(&self, world: &World, step: &Step) -> PixelTree {
        let settings = RenderSettings::for_width(world, self.width, self.options(step));
        let (x, y) = self.pixel(step);
        record_pixel(world, &settings, x, y)
    }
}

/// A checkable fact about a pixel's tree.
#[derive(Debug, Clone, PartialEq)]
pub enum Claim {
    /// A node with this id exists.
    Node(String),
    /// No node with this id exists.
    NoNode(String),
    /// The node's ray hits an object of this kind (`sphere`, `box`, `square`, `trimesh`, ...).
    Hits(String, String),
    /// The node's ray misses everything.
    Misses(String),
    /// Some refraction in the tree (or at the given node) is total internal reflection.
    Tir(Option<String>),
    /// No refraction in the tree (or at the given node) is total internal reflection.
    NoTir(Option<String>),
    /// The node's ray enters / leaves the object it hits.
    Entering(String),
    Leaving(String),
    /// A shadow ray is fully blocked / partly transmitted (0 < attenuation < 1 somewhere).
    Blocked(String),
    Filtered(String),
    /// A shadow ray reaches its light unattenuated.
    Lit(String),
    /// The node ended for this reason (`depth-limit`, `miss`, `nothing-to-trace`, `threshold`).
    Ends(String, EndReason),
    /// A shadow ray crosses the very object its origin lies on, at `t < 1e-6`: self-intersection.
    SelfHit(String),
    /// The shadow ray does not cross the object its origin lies on.
    NoSelfHit(String),
    /// The node's hit has a shading normal different from its geometric normal (interpolated).
    Interpolated(String),
    /// The node's light term for light `j` is distance-attenuated (`f < 1`).
    DistanceAttenuated(String, usize),
}

impl Claim {
    pub fn parse(s: &str) -> Result<Claim, String> {
        let w: Vec<&str> = s.split_whitespace().collect();
        let id = |i: usize| {
            w.get(i)
                .map(|x| x.to_string())
                .ok_or_else(|| format!("claim '{s}' needs a node id"))
        };
        Ok(match w.first().copied() {
            Some("node") => Claim::Node(id(1)?),
            Some("no-node") => Claim::NoNode(id(1)?),
            Some("hits") => Claim::Hits(
                id(1)?,
                w.get(2)
                    .ok_or_else(|| format!("claim '{s}' needs an object kind"))?
                    .to_string(),
            ),
            Some("misses") => Claim::Misses(id(1)?),
            Some("tir") => Claim::Tir(w.get(1).map(|x| x.to_string())),
            Some("no-tir") => Claim::NoTir(w.get(1).map(|x| x.to_string())),
            Some("entering") => Claim::Entering(id(1)?),
            Some("leaving") => Claim::Leaving(id(1)?),
            Some("blocked") => Claim::Blocked(id(1)?),
            Some("filtered") => Claim::Filtered(id(1)?),
            Some("lit") => Claim::Lit(id(1)?),
            Some("self-hit") => Claim::SelfHit(id(1)?),
            Some("no-self-hit") => Claim::NoSelfHit(id(1)?),
            Some("interpolated") => Claim::Interpolated(id(1)?),
            Some("attenuated") => {
                let light = w
                    .get(2)
                    .and_then(|x| x.trim_start_matches('L').parse::<usize>().ok())
                    .filter(|&j| j >= 1);
                Claim::DistanceAttenuated(
                    id(1)?,
                    light.ok_or_else(|| format!("claim '{s}': expected 'attenuated ID Lj'"))? - 1,
                )
            }
            Some("ends") => {
                let reason = match w.get(2).copied() {
                    Some("depth-limit") => EndReason::DepthLimit,
                    Some("miss") => EndReason::Miss,
                    Some("nothing-to-trace") => EndReason::NothingToTrace,
                    Some("traced") => EndReason::Traced,
                    Some("tir") => EndReason::Tir,
                    Some("threshold") => EndReason::Threshold,
                    Some("blocked") => EndReason::Blocked,
                    Some("reached-light") => EndReason::ReachedLight,
                    _ => return Err(format!("claim '{s}': unknown end reason")),
                };
                Claim::Ends(id(1)?, reason)
            }
            _ => return Err(format!("unknown claim '{s}'")),
        })
    }

    /// Checks the claim against a recorded tree.
    pub fn check(&self, world: &World, tree: &PixelTree) -> Result<(), String> {
        let node = |id: &str| tree.node(id).ok_or_else(|| format!("no node {id}"));
        let ok = |c: bool, what: &str| if c { Ok(()) } else { Err(what.to_string()) };
        match self {
            Claim::Node(id) => node(id).map(|_| ()),
            Claim::NoNode(id) => ok(tree.node(id).is_none(), &format!("node {id} exists")),
            Claim::Hits(id, kind) => {
                let h = node(id)?.hit.ok_or(format!("{id} misses"))?;
                let k = world.scene.objects[h.hit.object as usize].shape.kind_name();
                ok(k == kind, &format!("{id} hits a {k}, not a {kind}"))
            }
            Claim::Misses(id) => ok(
                node(id)?.hit.is_none() && node(id)?.start.kind != RayKind::Shadow,
                &format!("{id} hits something"),
            ),
            Claim::Tir(None) => ok(tree.has_tir(), "no total internal reflection in the tree"),
            Claim::NoTir(None) => ok(!tree.has_tir(), "the tree has a total internal reflection"),
            Claim::Tir(Some(id)) | Claim::NoTir(Some(id)) => {
                let r = node(id)?.refract.ok_or(format!("{id} does not refract"))?;
                let want_tir = matches!(self, Claim::Tir(_));
                ok(
                    r.t.is_none() == want_tir,
                    &format!("{id}: TIR is {}", r.t.is_none()),
                )
            }
            Claim::Entering(id) => ok(
                !node(id)?.hit.ok_or(format!("{id} misses"))?.leaving,
                &format!("{id} leaves"),
            ),
            Claim::Leaving(id) => ok(
                node(id)?.hit.ok_or(format!("{id} misses"))?.leaving,
                &format!("{id} enters"),
            ),
            Claim::Blocked(id) => ok(
                shadow(tree, id)?.color == glam::DVec3::ZERO,
                &format!("{id} is not blocked"),
            ),
            Claim::Filtered(id) => {
                let c = shadow(tree, id)?.color;
                ok(
                    c.max_element() > 0.0 && c.min_element() < 1.0,
                    &format!("{id} attenuation is {c}"),
                )
            }
            Claim::Lit(id) => ok(
                shadow(tree, id)?.color == glam::DVec3::ONE,
                &format!("{id} is attenuated"),
            ),
            Claim::Ends(id, r) => ok(
                node(id)?.end == Some(*r),
                &format!("{id} ends with {:?}", node(id)?.end),
            ),
            Claim::SelfHit(id) | Claim::NoSelfHit(id) => {
                let n = shadow(tree, id)?;
                let parent = n
                    .parent
                    .map(|p| &tree.nodes[p])
                    .ok_or(format!("{id} has no parent"))?;
                let own = parent
                    .hit
                    .ok_or(format!("{id}'s parent misses"))?
                    .hit
                    .object;
                let self_hit = n.crossings.iter().any(|c| c.object == own && c.t < 1e-6);
                if matches!(self, Claim::SelfHit(_)) {
                    ok(self_hit, &format!("{id} does not hit its own surface"))
                } else {
                    ok(!self_hit, &format!("{id} hits its own surface"))
                }
            }
            Claim::Interpolated(id) => {
                let h = node(id)?.hit.ok_or(format!("{id} misses"))?;
                let is_mesh = matches!(
                    world.scene.objects[h.hit.object as usize].shape,
                    Shape::Mesh(_)
                );
                ok(
                    is_mesh && (h.hit.normal - h.hit.geometric_normal).length() > 1e-6,
                    &format!("{id} has no interpolated normal"),
                )
            }
            Claim::DistanceAttenuated(id, j) => {
                let t = node(id)?
                    .lights
                    .iter()
                    .find(|(t, _)| t.light == *j)
                    .ok_or(format!("{id} has no term for light {}", j + 1))?;
                ok(
                    t.0.distance_attenuation < 1.0,
                    &format!("{id} light {} is not attenuated", j + 1),
                )
            }
        }
    }
}

fn shadow<'t>(tree: &'t PixelTree, id: &str) -> Result<&'t crate::tree::Node, String> {
    let n = tree.node(id).ok_or_else(|| format!("no node {id}"))?;
    if n.start.kind == RayKind::Shadow {
        Ok(n)
    } else {
        Err(format!("{id} is not a shadow ray"))
    }
}

/// Checks every claim of every step; returns the failures as `step N: claim: why`.
pub fn check_claims(l: &Lesson, world: &World) -> Vec<String> {
    let mut out = Vec::new();
    for (i, step) in l.steps.iter().enumerate() {
        if step.claims.is_empty() {
            continue;
        }
        let tree = l.trace_step(world, step);
        for c in &step.claims {
            match Claim::parse(c).and_then(|cl| cl.check(world, &tree)) {
                Ok(()) => {}
                Err(why) => out.push(format!("step {}: {c}: {why}", i + 1)),
            }
        }
    }
    out
}

/// The one-line list entry of a lesson.
pub fn list_line(n: usize, l: &Lesson) -> String {
    let stem = l.file.trim_end_matches(".toml");
    format!("{n:>2}  {stem:<28} {}", l.title)
}

/// The lesson as plain text, for handouts and screen readers: every step's text, settings,
/// question and answer, and the ray-tree dump it talks about.
pub fn to_plain(l: &Lesson, world: &World) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{}\n{}\n", l.title, "=".repeat(l.title.chars().count()));
    let _ = writeln!(o, "{}\n", l.summary);
    let _ = writeln!(
        o,
        "Scene: scenes/{}  width {}  pixel {},{}\n",
        l.scene, l.width, l.pixel[0], l.pixel[1]
    );
    let mut last_tree: Option<String> = None;
    for (i, step) in l.steps.iter().enumerate() {
        let _ = writeln!(o, "Step {} of {}", i + 1, l.steps.len());
        let _ = writeln!(o, "{}\n", step.text.trim());
        let opts = l.options(step);
        let (x, y) = l.pixel(step);
        let _ = writeln!(
            o,
            "Settings: pixel {x},{y}, depth {}, shadows {}, reflections {}, refractions {}, transparent shadows {}, epsilon {}",
            opts.max_depth,
            on(opts.shadows),
            on(opts.reflections),
            on(opts.refractions),
            on(opts.transparent_shadows),
            opts.epsilon.name()
        );
        let tree = l.trace_step(world, step);
        if let Some(h) = &step.highlight {
            match tree.node(h) {
                Some(_) => {
                    let _ = writeln!(o, "Look at: node {h}");
                }
                None => {
                    let _ = writeln!(o, "Look at: {h}");
                }
            }
        }
        if let Some(q) = &step.question {
            let _ = writeln!(o, "\nQuestion: {}", q.trim());
            if let Some(a) = &step.answer {
                let _ = writeln!(o, "Answer: {}", a.trim());
            }
        }
        let dump = to_text(world, &tree);
        if last_tree.as_deref() != Some(dump.as_str()) {
            let _ = writeln!(o, "\nRay tree:\n{dump}");
            last_tree = Some(dump);
        } else {
            let _ = writeln!(o, "\n(Ray tree as above.)\n");
        }
    }
    o
}

fn on(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}
