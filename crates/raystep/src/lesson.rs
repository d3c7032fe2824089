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

mod claim;
mod quantity;
pub use claim::{Claim, Cmp, RenderCache, Variant};
pub use quantity::{QUADRATIC, QUANTITIES, quantity};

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
    /// The recursion depth (`-r`).
    pub depth: Option<u32>,
    /// Shadow rays on or off.
    pub shadows: Option<bool>,
    /// Reflected rays on or off.
    pub reflections: Option<bool>,
    /// Refracted rays on or off.
    pub refractions: Option<bool>,
    /// Shadow rays through glass filtered by kt (on) or blocked (off).
    pub transparent_shadows: Option<bool>,
    /// `course`, `zero`, `auto` or a number.
    pub epsilon: Option<String>,
    /// The adaptive termination threshold (0: off).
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
    /// The narrative, as the lesson pane shows it.
    pub text: String,
    /// A node id (`0`, `0.L1`, `0.T.R`) or a term (`ambient`, `diffuse`, `specular`, ...).
    pub highlight: Option<String>,
    /// Another pixel for this step (PNG coordinates at the lesson's width).
    pub pixel: Option<[u32; 2]>,
    /// What this step traces differently from the lesson's defaults.
    #[serde(default)]
    pub settings: Settings,
    /// A question for the class.
    pub question: Option<String>,
    /// Its answer (shown on `A`).
    pub answer: Option<String>,
    /// Facts about this step's tree that its text relies on; checked by tests.
    #[serde(default)]
    pub claims: Vec<String>,
}

/// A lesson file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Lesson {
    /// The lesson's title.
    pub title: String,
    /// One line: which part of the lecture.
    pub summary: String,
    /// A scene under `scenes/` (see [`SCENE_FILES`]).
    pub scene: String,
    /// The image width the lesson's pixels refer to (160 by default).
    #[serde(default = "default_width")]
    pub width: u32,
    /// The recursion depth (3 by default).
    #[serde(default = "default_depth")]
    pub depth: u32,
    /// The pixel the lesson starts at (PNG coordinates).
    pub pixel: [u32; 2],
    /// The steps, in order (`[[step]]` tables).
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
    /// The lesson or scene file.
    pub file: String,
    /// What is wrong, in one line.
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
