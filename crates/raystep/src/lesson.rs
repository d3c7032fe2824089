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

use crate::render::{RenderSettings, to_rgb8, trace_pixel};
use crate::scene::Shape;
use crate::trace::{EndReason, EpsilonPolicy, Fresnel, Mistake, NoRecord, RayKind, TraceOptions};
use crate::tree::{PixelTree, record_pixel, to_text};
use crate::world::World;

/// Every lesson file, in order (file name, text). A test checks this matches `lessons/`.
pub const LESSON_FILES: &[(&str, &str)] = &[
    (
        "01-eye-rays.toml",
        include_str!("../../../lessons/01-eye-rays.toml"),
    ),
    (
        "02-ray-casting.toml",
        include_str!("../../../lessons/02-ray-casting.toml"),
    ),
    (
        "03-whitted-stages.toml",
        include_str!("../../../lessons/03-whitted-stages.toml"),
    ),
    (
        "04-shading-equation.toml",
        include_str!("../../../lessons/04-shading-equation.toml"),
    ),
    (
        "05-shadows.toml",
        include_str!("../../../lessons/05-shadows.toml"),
    ),
    (
        "06-directional-lights.toml",
        include_str!("../../../lessons/06-directional-lights.toml"),
    ),
    (
        "07-reflection.toml",
        include_str!("../../../lessons/07-reflection.toml"),
    ),
    (
        "08-terminating-recursion.toml",
        include_str!("../../../lessons/08-terminating-recursion.toml"),
    ),
    (
        "09-refraction-tir.toml",
        include_str!("../../../lessons/09-refraction-tir.toml"),
    ),
    (
        "10-kr-kt-fresnel.toml",
        include_str!("../../../lessons/10-kr-kt-fresnel.toml"),
    ),
    (
        "11-branching-tree.toml",
        include_str!("../../../lessons/11-branching-tree.toml"),
    ),
    (
        "12-entering-leaving.toml",
        include_str!("../../../lessons/12-entering-leaving.toml"),
    ),
    (
        "13-beers-law.toml",
        include_str!("../../../lessons/13-beers-law.toml"),
    ),
    (
        "14-ray-sphere.toml",
        include_str!("../../../lessons/14-ray-sphere.toml"),
    ),
    (
        "15-ray-triangle.toml",
        include_str!("../../../lessons/15-ray-triangle.toml"),
    ),
    (
        "16-interpolating-vertex-properties.toml",
        include_str!("../../../lessons/16-interpolating-vertex-properties.toml"),
    ),
    (
        "17-epsilons-acne.toml",
        include_str!("../../../lessons/17-epsilons-acne.toml"),
    ),
    (
        "18-secondary-self-hits.toml",
        include_str!("../../../lessons/18-secondary-self-hits.toml"),
    ),
    (
        "19-transformed-geometry.toml",
        include_str!("../../../lessons/19-transformed-geometry.toml"),
    ),
    (
        "20-accuracy-costs-time.toml",
        include_str!("../../../lessons/20-accuracy-costs-time.toml"),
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
    (
        "lessons/glass.ray",
        include_str!("../../../scenes/lessons/glass.ray"),
    ),
    (
        "lessons/beer.ray",
        include_str!("../../../scenes/lessons/beer.ray"),
    ),
    (
        "lessons/directional.ray",
        include_str!("../../../scenes/lessons/directional.ray"),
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
    /// `off`, `schlick` or `exact` (beyond the course).
    pub fresnel: Option<String>,
    /// Beer's law inside transmissive objects (beyond the course).
    pub beer: Option<bool>,
    /// Teaching switches: mistakes made on purpose (`normals-by-M`, `no-epsilon`,
    /// `no-normal-flip`, `no-glass-attenuation`); an empty list turns them all off.
    pub mistakes: Option<Vec<String>>,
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
            e.parse::<EpsilonPolicy>().map_err(|m| err(file, m))?;
        }
        if let Some(f) = &s.settings.fresnel {
            f.parse::<Fresnel>().map_err(|m| err(file, m))?;
        }
        for m in s.settings.mistakes.iter().flatten() {
            Mistake::parse(m).map_err(|e| err(file, e))?;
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
    // A full stem of another number (`07-epsilons-acne` from before lessons were renumbered)
    // finds the lesson by its name.
    let key_l = match key_l.split_once('-') {
        Some((n, rest)) if n.parse::<usize>().is_ok() && !rest.is_empty() => rest.to_string(),
        _ => key_l,
    };
    let mut matches: Vec<Lesson> = lessons
        .into_iter()
        .filter(|l| {
            let stem = l.file.trim_end_matches(".toml");
            stem.split_once('-')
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

impl Settings {
    /// `self` with every field `over` sets replacing this one's.
    fn overridden_by(&self, over: &Settings) -> Settings {
        Settings {
            depth: over.depth.or(self.depth),
            shadows: over.shadows.or(self.shadows),
            reflections: over.reflections.or(self.reflections),
            refractions: over.refractions.or(self.refractions),
            transparent_shadows: over.transparent_shadows.or(self.transparent_shadows),
            epsilon: over.epsilon.clone().or_else(|| self.epsilon.clone()),
            threshold: over.threshold.or(self.threshold),
            fresnel: over.fresnel.clone().or_else(|| self.fresnel.clone()),
            beer: over.beer.or(self.beer),
            mistakes: over.mistakes.clone().or_else(|| self.mistakes.clone()),
        }
    }

    /// Parses a claim's settings: `step` (the step's own), or comma-separated `key=value` pairs
    /// changed on top of the step's: `depth=1`, `shadows=off`, `epsilon=zero`, `fresnel=exact`,
    /// `beer=on`, `threshold=0.01`, `transparent_shadows=off`, `mistake=normals-by-M` (repeatable;
    /// `mistake=none` turns the step's mistakes off).
    pub fn parse_variant(s: &str) -> Result<Settings, String> {
        let mut out = Settings::default();
        if s == "step" {
            return Ok(out);
        }
        for kv in s.split(',') {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| format!("'{kv}' is not KEY=VALUE (or 'step')"))?;
            let flag = || match v {
                "on" | "true" => Ok(true),
                "off" | "false" => Ok(false),
                _ => Err(format!("'{kv}': expected on or off")),
            };
            match k.replace('-', "_").as_str() {
                "depth" => {
                    out.depth = Some(v.parse().map_err(|_| format!("'{kv}': not a depth"))?);
                }
                "shadows" => out.shadows = Some(flag()?),
                "reflections" => out.reflections = Some(flag()?),
                "refractions" => out.refractions = Some(flag()?),
                "transparent_shadows" => out.transparent_shadows = Some(flag()?),
                "beer" => out.beer = Some(flag()?),
                "epsilon" => {
                    v.parse::<EpsilonPolicy>()?;
                    out.epsilon = Some(v.to_string());
                }
                "fresnel" => {
                    v.parse::<Fresnel>()?;
                    out.fresnel = Some(v.to_string());
                }
                "mistake" => {
                    let list = out.mistakes.get_or_insert_with(Vec::new);
                    if v != "none" {
                        Mistake::parse(v)?;
                        list.push(v.to_string());
                    }
                }
                "threshold" => {
                    out.threshold = Some(
                        v.parse()
                            .ok()
                            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
                            .ok_or_else(|| format!("'{kv}': not a threshold"))?,
                    );
                }
                _ => return Err(format!("'{kv}': unknown setting '{k}'")),
            }
        }
        Ok(out)
    }
}

impl Lesson {
    /// The trace options of a step: the lesson's depth, then the step's settings.
    pub fn options(&self, step: &Step) -> TraceOptions {
        self.options_with(&step.settings)
    }

    /// The trace options of settings `s` on top of the lesson's defaults.
    pub fn options_with(&self, s: &Settings) -> TraceOptions {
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
                .map_or(base.epsilon, |e| e.parse().unwrap_or(base.epsilon)),
            threshold: s.threshold.unwrap_or(base.threshold),
            fresnel: s
                .fresnel
                .as_deref()
                .map_or(base.fresnel, |f| f.parse().unwrap_or(base.fresnel)),
            beer: s.beer.unwrap_or(base.beer),
            mistakes: s.mistakes.as_ref().map_or(base.mistakes, |list| {
                list.iter().filter_map(|m| Mistake::parse(m).ok()).collect()
            }),
        }
    }

    /// The options of a claim's settings `variant` on top of step `step`'s.
    pub fn variant_options(&self, step: &Step, variant: &Settings) -> TraceOptions {
        self.options_with(&step.settings.overridden_by(variant))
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
    /// A ray finds the very object its origin lies on again, at `t < 1e-6`: self-intersection (a
    /// shadow ray crosses it, a reflected or refracted ray hits it).
    SelfHit(String),
    /// The ray does not find the object its origin lies on at `t < 1e-6`.
    NoSelfHit(String),
    /// The node's hit has a shading normal different from its geometric normal (interpolated).
    Interpolated(String),
    /// The node's light term for light `j` is distance-attenuated (`f < 1`).
    DistanceAttenuated(String, usize),
    /// A quantity of a node (see [`quantity`]) compares to a number: `value 0.T theta_i > 41.8`.
    Value(String, String, Cmp, f64),
    /// A quantity of the quadratic of a node's ray against a named sphere (`sphere#0`, as the
    /// dumps name objects), hit or not, compares to a number: `quadratic 0 sphere#0 disc < 0`.
    /// Quantities: `a`, `b`, `c`, `disc`, `root0`, `root1`.
    Quadratic(String, usize, String, Cmp, f64),
    /// The step's pixel differs between settings A and B by at least `by` levels (of 255) in
    /// some channel: `pixel-differs depth=1 depth=4 by 20`.
    PixelDiffers(Variant, Variant, u8),
    /// The step's pixel is the same 8-bit colour under settings A and B.
    PixelEquals(Variant, Variant),
    /// The brightest channel of the step's pixel under settings A compares to a level (of 255):
    /// `pixel-max step <= 40` (a dark pixel), `pixel-max shadows=off >= 100`.
    PixelMax(Variant, Cmp, u8),
    /// The share of the image's pixels whose 8-bit colour differs between settings A and B (by at
    /// least `by` levels in some channel, default 1) compares to a percentage:
    /// `image-differs shadows=off step >= 10 %`, `image-differs depth=3 depth=4 by 4 <= 3 %`.
    ImageDiffers(Variant, Variant, u8, Cmp, f64),
}

/// A comparison in a claim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
}

impl Cmp {
    fn parse(s: &str) -> Option<Cmp> {
        Some(match s {
            "<" => Cmp::Lt,
            "<=" => Cmp::Le,
            ">" => Cmp::Gt,
            ">=" => Cmp::Ge,
            _ => return None,
        })
    }

    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
        }
    }

    fn symbol(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
        }
    }
}

/// Settings a visual claim compares: as written (`depth=1,shadows=off`, or `step`) and parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub text: String,
    pub settings: Settings,
}

impl Variant {
    fn parse(s: &str) -> Result<Variant, String> {
        Ok(Variant {
            text: s.to_string(),
            settings: Settings::parse_variant(s)?,
        })
    }

    /// How the variant reads in a sentence: `depth 1`, `shadows off`, `this step` (its own settings).
    pub fn describe(&self) -> String {
        if self.text == "step" {
            "this step".into()
        } else {
            self.text.replace('=', " ").replace(',', ", ")
        }
    }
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
            Some("value") => {
                let q = w.get(2).ok_or_else(|| {
                    format!("claim '{s}': expected 'value ID QUANTITY OP NUMBER'")
                })?;
                if !QUANTITIES.contains(&q.split('.').next().unwrap_or("")) {
                    return Err(format!("claim '{s}': unknown quantity '{q}'"));
                }
                let cmp = w
                    .get(3)
                    .and_then(|c| Cmp::parse(c))
                    .ok_or_else(|| format!("claim '{s}': expected <, <=, > or >="))?;
                let x = w
                    .get(4)
                    .and_then(|x| x.parse::<f64>().ok())
                    .ok_or_else(|| format!("claim '{s}': expected a number"))?;
                if w.len() != 5 {
                    return Err(format!(
                        "claim '{s}': expected 'value ID QUANTITY OP NUMBER'"
                    ));
                }
                Claim::Value(id(1)?, q.to_string(), cmp, x)
            }
            Some("quadratic") => {
                let usage =
                    || format!("claim '{s}': expected 'quadratic ID sphere#N QUANTITY OP NUMBER'");
                if w.len() != 6 {
                    return Err(usage());
                }
                let object = w[2]
                    .strip_prefix("sphere#")
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(usage)?;
                if !QUADRATIC.contains(&w[3]) {
                    return Err(format!(
                        "claim '{s}': unknown quantity '{}' (expected {})",
                        w[3],
                        QUADRATIC.join(", ")
                    ));
                }
                Claim::Quadratic(
                    id(1)?,
                    object,
                    w[3].to_string(),
                    Cmp::parse(w[4]).ok_or_else(usage)?,
                    w[5].parse::<f64>().map_err(|_| usage())?,
                )
            }
            Some("pixel-max") => {
                let usage = || format!("claim '{s}': expected 'pixel-max A OP LEVEL'");
                if w.len() != 4 {
                    return Err(usage());
                }
                Claim::PixelMax(
                    Variant::parse(w[1]).map_err(|e| format!("claim '{s}': {e}"))?,
                    Cmp::parse(w[2]).ok_or_else(usage)?,
                    w[3].parse().map_err(|_| usage())?,
                )
            }
            Some(kind @ ("pixel-differs" | "pixel-equals" | "image-differs")) => {
                let usage = || {
                    format!(
                        "claim '{s}': expected 'pixel-differs A B [by N]', 'pixel-equals A B' or \
                         'image-differs A B [by N] >= P %'"
                    )
                };
                let a = Variant::parse(w.get(1).ok_or_else(usage)?)
                    .map_err(|e| format!("claim '{s}': {e}"))?;
                let b = Variant::parse(w.get(2).ok_or_else(usage)?)
                    .map_err(|e| format!("claim '{s}': {e}"))?;
                match kind {
                    "pixel-differs" => match w.len() {
                        3 => Claim::PixelDiffers(a, b, 1),
                        5 if w[3] == "by" => Claim::PixelDiffers(
                            a,
                            b,
                            w[4].parse().ok().filter(|&n| n >= 1).ok_or_else(usage)?,
                        ),
                        _ => return Err(usage()),
                    },
                    "pixel-equals" if w.len() == 3 => Claim::PixelEquals(a, b),
                    "image-differs" => {
                        // `image-differs A B [by N] OP P %`
                        let (by, rest) = match w.get(3) {
                            Some(&"by") => (
                                w.get(4)
                                    .and_then(|n| n.parse::<u8>().ok())
                                    .filter(|&n| n >= 1)
                                    .ok_or_else(usage)?,
                                &w[5.min(w.len())..],
                            ),
                            _ => (1, &w[3..]),
                        };
                        if rest.len() != 3 || rest[2] != "%" {
                            return Err(usage());
                        }
                        Claim::ImageDiffers(
                            a,
                            b,
                            by,
                            Cmp::parse(rest[0]).ok_or_else(usage)?,
                            rest[1]
                                .parse()
                                .ok()
                                .filter(|p: &f64| (0.0..=100.0).contains(p))
                                .ok_or_else(usage)?,
                        )
                    }
                    _ => return Err(usage()),
                }
            }
            _ => return Err(format!("unknown claim '{s}'")),
        })
    }

    /// True for claims about the picture (checked on renders, not on the tree).
    pub fn is_visual(&self) -> bool {
        matches!(
            self,
            Claim::PixelDiffers(..)
                | Claim::PixelEquals(..)
                | Claim::PixelMax(..)
                | Claim::ImageDiffers(..)
        )
    }

    /// A claim the tree does not show as a sentence, for the lesson pane and the plain text: the
    /// claims about the picture and the sign of the discriminant of a sphere a ray may miss
    /// (`None` for the others: the tree shows them, and `--plain` prints a quadratic's numbers).
    pub fn describe(&self) -> Option<String> {
        Some(match self {
            Claim::Quadratic(id, o, q, c, x) if q == "disc" && *x == 0.0 && *c == Cmp::Lt => {
                format!("ray {id} misses sphere#{o}: b^2 - 4ac < 0, no real root")
            }
            Claim::Quadratic(id, o, q, c, x) if q == "disc" && *x == 0.0 => {
                format!("ray {id} against sphere#{o}: b^2 - 4ac {} 0", c.symbol())
            }
            Claim::PixelDiffers(a, b, 1) => format!(
                "this pixel changes from {} to {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelDiffers(a, b, n) => format!(
                "this pixel changes by at least {n}/255 from {} to {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelEquals(a, b) => format!(
                "this pixel is the same with {} as with {}",
                a.describe(),
                b.describe()
            ),
            Claim::PixelMax(a, c, n) => format!(
                "with {}, this pixel's brightest channel is {} {n}/255",
                a.describe(),
                c.symbol()
            ),
            Claim::ImageDiffers(a, b, by, c, p) => format!(
                "{} {} % of the picture changes{} from {} to {}",
                c.symbol(),
                crate::text::significant(*p, crate::text::SIGNIFICANT_DIGITS),
                if *by > 1 {
                    format!(" by at least {by}/255")
                } else {
                    String::new()
                },
                a.describe(),
                b.describe()
            ),
            _ => return None,
        })
    }

    /// Checks a visual claim on step `step` of lesson `l`, rendering through `cache`.
    fn check_visual(
        &self,
        l: &Lesson,
        step: &Step,
        world: &World,
        cache: &mut RenderCache,
    ) -> Result<(), String> {
        let pixel = |v: &Variant| {
            let opts = l.variant_options(step, &v.settings);
            let s = RenderSettings::for_width(world, l.width, opts);
            let (x, y) = l.pixel(step);
            to_rgb8(trace_pixel(world, &s, x, y, NoRecord).0)
        };
        match self {
            Claim::PixelDiffers(a, b, by) => {
                let (pa, pb) = (pixel(a), pixel(b));
                let d = (0..3).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
                if d >= *by {
                    Ok(())
                } else {
                    Err(format!(
                        "{pa:?} with {} and {pb:?} with {} differ by {d}, not {by}",
                        a.text, b.text
                    ))
                }
            }
            Claim::PixelEquals(a, b) => {
                let (pa, pb) = (pixel(a), pixel(b));
                if pa == pb {
                    Ok(())
                } else {
                    Err(format!("{pa:?} with {} but {pb:?} with {}", a.text, b.text))
                }
            }
            Claim::PixelMax(a, cmp, n) => {
                let pa = pixel(a);
                let m = pa.into_iter().max().unwrap_or(0);
                if cmp.holds(f64::from(m), f64::from(*n)) {
                    Ok(())
                } else {
                    Err(format!("{pa:?} with {}", a.text))
                }
            }
            Claim::ImageDiffers(a, b, by, cmp, p) => {
                let oa = l.variant_options(step, &a.settings);
                let ob = l.variant_options(step, &b.settings);
                let ia = cache.image(world, l.width, oa);
                let ib = cache.image(world, l.width, ob);
                let differ = ia
                    .chunks_exact(3)
                    .zip(ib.chunks_exact(3))
                    .filter(|(x, y)| (0..3).any(|c| x[c].abs_diff(y[c]) >= *by))
                    .count();
                let share = 100.0 * differ as f64 / (ia.len() / 3).max(1) as f64;
                if cmp.holds(share, *p) {
                    Ok(())
                } else {
                    Err(format!(
                        "{} % of the pixels differ by {by} or more between {} and {}",
                        crate::text::significant(share, 4),
                        a.text,
                        b.text
                    ))
                }
            }
            _ => Err("not a visual claim".into()),
        }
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
                let n = node(id)?;
                let parent = n
                    .parent
                    .map(|p| &tree.nodes[p])
                    .ok_or(format!("{id} has no parent"))?;
                let own = parent
                    .hit
                    .ok_or(format!("{id}'s parent misses"))?
                    .hit
                    .object;
                // A shadow ray crosses its own surface; a reflected or refracted ray hits it.
                let self_hit = if n.start.kind == RayKind::Shadow {
                    n.crossings.iter().any(|c| c.object == own && c.t < 1e-6)
                } else {
                    n.hit.is_some_and(|h| h.hit.object == own && h.hit.t < 1e-6)
                };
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
            Claim::Value(id, q, cmp, x) => {
                let v = quantity(world, tree, id, q)?;
                ok(
                    cmp.holds(v, *x),
                    &format!(
                        "{id} {q} is {}",
                        crate::text::significant(v, crate::text::SIGNIFICANT_DIGITS)
                    ),
                )
            }
            Claim::Quadratic(id, o, q, cmp, x) => {
                let n = node(id)?;
                let (qd, hit) = crate::quantities::quadratic_against(world, n, *o)
                    .ok_or(format!("object {o} is not a sphere"))?;
                // The lecture's sign test and the renderer's intersection must agree.
                if qd.discriminant < 0.0 && hit {
                    return Err(format!(
                        "disc is {} yet the sphere code finds a hit",
                        qd.discriminant
                    ));
                }
                let v = match q.as_str() {
                    "a" => qd.a,
                    "b" => qd.b,
                    "c" => qd.c,
                    "disc" => qd.discriminant,
                    "root0" => qd.roots.ok_or(format!("{id} has no real root"))?.0,
                    _ => qd.roots.ok_or(format!("{id} has no real root"))?.1,
                };
                ok(
                    cmp.holds(v, *x),
                    &format!(
                        "{id} against sphere#{o}: {q} is {}",
                        crate::text::significant(v, crate::text::SIGNIFICANT_DIGITS)
                    ),
                )
            }
            Claim::PixelDiffers(..)
            | Claim::PixelEquals(..)
            | Claim::PixelMax(..)
            | Claim::ImageDiffers(..) => {
                Err("a claim about the picture needs its lesson (check_claims)".into())
            }
        }
    }
}

/// The quantities a `quadratic` claim may compare.
pub const QUADRATIC: &[&str] = &["a", "b", "c", "disc", "root0", "root1"];

/// The quantities a `value` claim may compare (a light's term takes a suffix: `ndotl.L1`).
pub const QUANTITIES: &[&str] = &[
    "t",
    "crossing_t",
    "cos_i",
    "sin2_t",
    "theta_i",
    "theta_t",
    "ndotl",
    "fdist",
    "ambient",
    "color",
    "kr",
    "kt",
    "fresnel",
    "absorbed",
    "depth",
    "nodes",
    "u",
    "v",
    "ng_x",
    "ng_y",
    "ng_z",
    "ngdotl",
    "alpha",
    "beta",
    "gamma",
    "a",
    "b",
    "c",
    "disc",
    "root0",
    "root1",
    "image_x",
    "image_y",
];

/// A number the tree records for node `id`: hit `t`; the smallest `t` at which a shadow ray
/// crosses a surface (`crossing_t`); the refraction's `cos_i`, `sin2_t` and Snell's angles
/// `theta_i`, `theta_t` in degrees (`theta_t` is 90 on TIR); light j's `ndotl.Lj` and `fdist.Lj`;
/// and the largest channel of the `ambient` term, the node's `color` (a shadow ray's
/// attenuation), `kr`, `kt`, the Fresnel reflectance `fresnel` and Beer's `absorbed` factor.
/// `depth` is the ray's depth, `nodes` the number of rays in the whole tree (any id), `u` and `v`
/// the hit's texture coordinates and `ng_x`, `ng_y`, `ng_z` its geometric normal's components,
/// `ngdotl.Lj` that normal's N.L (the flat face's, where `ndotl` is the shading normal's) and
/// `alpha`, `beta`, `gamma` a triangle hit's barycentric coordinates.
/// The lecture's quantities ([`crate::quantities`]): a sphere hit's quadratic `a`, `b`, `c`,
/// `disc` and roots `root0 <= root1`; a primary ray's image-plane `image_x`, `image_y`.
pub fn quantity(world: &World, tree: &PixelTree, id: &str, q: &str) -> Result<f64, String> {
    if q == "nodes" {
        return Ok(tree.nodes.len() as f64);
    }
    let n = tree.node(id).ok_or_else(|| format!("no node {id}"))?;
    let missing = || format!("{id} has no {q}");
    let (name, light) = match q.split_once('.') {
        Some((name, l)) => (
            name,
            Some(
                l.trim_start_matches('L')
                    .parse::<usize>()
                    .ok()
                    .filter(|&j| j >= 1)
                    .ok_or_else(|| format!("'{q}': expected QUANTITY.Lj"))?
                    - 1,
            ),
        ),
        None => (q, None),
    };
    let term = || {
        let j = light.unwrap_or(0);
        n.lights
            .iter()
            .find(|(t, _)| t.light == j)
            .map(|(t, _)| *t)
            .ok_or_else(missing)
    };
    Ok(match name {
        "t" => n.hit.ok_or_else(missing)?.hit.t,
        "crossing_t" => n
            .crossings
            .iter()
            .map(|c| c.t)
            .reduce(f64::min)
            .ok_or_else(missing)?,
        "cos_i" => n.refract.ok_or_else(missing)?.cos_i,
        "sin2_t" => n.refract.ok_or_else(missing)?.sin2_t,
        "theta_i" => n
            .refract
            .ok_or_else(missing)?
            .cos_i
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees(),
        "theta_t" => n
            .refract
            .ok_or_else(missing)?
            .sin2_t
            .clamp(0.0, 1.0)
            .sqrt()
            .asin()
            .to_degrees(),
        "ndotl" => term()?.n_dot_l,
        "fdist" => term()?.distance_attenuation,
        "ambient" => n.local.ok_or_else(missing)?.1.max_element(),
        "color" => n.color.max_element(),
        "kr" => n.reflect.ok_or_else(missing)?.kr.max_element(),
        "kt" => n.refract.ok_or_else(missing)?.kt.max_element(),
        "fresnel" => n
            .refract
            .and_then(|r| r.fresnel)
            .or_else(|| n.reflect.and_then(|r| r.fresnel))
            .ok_or_else(missing)?,
        "absorbed" => n.absorption.ok_or_else(missing)?.factor.max_element(),
        "depth" => f64::from(n.start.depth),
        "u" => n.hit.ok_or_else(missing)?.hit.uv.x,
        "v" => n.hit.ok_or_else(missing)?.hit.uv.y,
        "ng_x" => n.hit.ok_or_else(missing)?.hit.geometric_normal.x,
        "ng_y" => n.hit.ok_or_else(missing)?.hit.geometric_normal.y,
        "ng_z" => n.hit.ok_or_else(missing)?.hit.geometric_normal.z,
        // The flat face's own N.L, beside the shading normal's `ndotl`.
        "ngdotl" => n
            .hit
            .ok_or_else(missing)?
            .hit
            .geometric_normal
            .dot(term()?.l),
        "alpha" | "beta" | "gamma" => {
            let b = n
                .hit
                .ok_or_else(missing)?
                .hit
                .triangle
                .ok_or_else(missing)?
                .bary;
            b[match name {
                "alpha" => 0,
                "beta" => 1,
                _ => 2,
            }]
        }
        "a" | "b" | "c" | "disc" | "root0" | "root1" => {
            let qd = crate::quantities::of_node(world, tree, n)
                .quadratic
                .ok_or_else(missing)?;
            match name {
                "a" => qd.a,
                "b" => qd.b,
                "c" => qd.c,
                "disc" => qd.discriminant,
                "root0" => qd.roots.ok_or_else(missing)?.0,
                _ => qd.roots.ok_or_else(missing)?.1,
            }
        }
        "image_x" | "image_y" => {
            let ip = crate::quantities::of_node(world, tree, n)
                .image_plane
                .ok_or_else(missing)?;
            if name == "image_x" { ip.x } else { ip.y }
        }
        _ => return Err(format!("unknown quantity '{q}'")),
    })
}

/// Renders a lesson's claims compare, each once per set of options (claims of one lesson share
/// them: the image with shadows on is the reference of several steps).
#[derive(Default)]
pub struct RenderCache {
    images: Vec<(u32, TraceOptions, Vec<u8>)>,
}

impl RenderCache {
    fn image(&mut self, world: &World, width: u32, opts: TraceOptions) -> Vec<u8> {
        if let Some((_, _, img)) = self
            .images
            .iter()
            .find(|(w, o, _)| *w == width && *o == opts)
        {
            return img.clone();
        }
        let s = RenderSettings::for_width(world, width, opts);
        let img = crate::render::render(world, &s, None).image.data;
        self.images.push((width, opts, img.clone()));
        img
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
    let mut cache = RenderCache::default();
    for (i, step) in l.steps.iter().enumerate() {
        if step.claims.is_empty() {
            continue;
        }
        let tree = l.trace_step(world, step);
        for c in &step.claims {
            let result = Claim::parse(c).and_then(|cl| {
                if cl.is_visual() {
                    cl.check_visual(l, step, world, &mut cache)
                } else {
                    cl.check(world, &tree)
                }
            });
            if let Err(why) = result {
                out.push(format!("step {}: {c}: {why}", i + 1));
            }
        }
    }
    out
}

/// The sentences of a step's claims that the tree does not show: about the picture, and about
/// the quadratic of a sphere a ray misses (what the lesson pane lists as checked).
pub fn visual_claims(step: &Step) -> Vec<String> {
    step.claims
        .iter()
        .filter_map(|c| Claim::parse(c).ok()?.describe())
        .collect()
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
            "Settings: pixel {x},{y}, depth {}, shadows {}, reflections {}, refractions {}, transparent shadows {}, epsilon {}{}{}",
            opts.max_depth,
            on(opts.shadows),
            on(opts.reflections),
            on(opts.refractions),
            on(opts.transparent_shadows),
            opts.epsilon.name(),
            if opts.fresnel == Fresnel::Off {
                String::new()
            } else {
                format!(", fresnel {}", opts.fresnel.name())
            },
            if opts.beer { ", beer's law on" } else { "" }
        );
        if !opts.mistakes.is_empty() {
            let _ = writeln!(
                o,
                "WRONG ON PURPOSE: {} (a teaching switch: the picture shows the mistake)",
                opts.mistakes.names()
            );
        }
        for v in visual_claims(step) {
            let _ = writeln!(o, "Checked: {v}");
        }
        let tree = l.trace_step(world, step);
        for line in missed_quadratics(world, &tree, step) {
            let _ = writeln!(o, "{line}");
        }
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

/// The numbers of a step's `quadratic` claims, which the dump does not carry for a sphere the
/// ray misses: `Quadratic: ray 0 against sphere#0: a = 1, b = -9.7, c = 24.4, b^2 - 4ac = -3.4`.
fn missed_quadratics(world: &World, tree: &PixelTree, step: &Step) -> Vec<String> {
    let mut seen = Vec::new();
    let mut out = Vec::new();
    for c in &step.claims {
        let Ok(Claim::Quadratic(id, o, ..)) = Claim::parse(c) else {
            continue;
        };
        if seen.contains(&(id.clone(), o)) {
            continue;
        }
        let Some(n) = tree.node(&id) else { continue };
        let Some((q, _)) = crate::quantities::quadratic_against(world, n, o) else {
            continue;
        };
        let sig = |x: f64| crate::text::significant(x, crate::text::SIGNIFICANT_DIGITS);
        out.push(format!(
            "Quadratic: ray {id} against sphere#{o}: a = {}, b = {}, c = {}, b^2 - 4ac = {}{}",
            sig(q.a),
            sig(q.b),
            sig(q.c),
            sig(q.discriminant),
            q.roots.map_or_else(
                || ", no real root".to_string(),
                |(r0, r1)| format!(", roots {} and {}", sig(r0), sig(r1))
            )
        ));
        seen.push((id, o));
    }
    out
}

fn on(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}
