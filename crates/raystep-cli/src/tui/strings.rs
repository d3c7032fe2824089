//! Every sentence the stepper shows, in one place.

/// The smallest terminal the layout works in.
pub const MIN_WIDTH: u16 = 60;
pub const MIN_HEIGHT: u16 = 16;

pub fn too_small(w: u16, h: u16) -> String {
    format!("terminal too small ({w}x{h}): need at least {MIN_WIDTH}x{MIN_HEIGHT}")
}

pub const TOO_SMALL_HINT: &str = "enlarge the window, or press q to quit";

pub const PREVIEW: &str = "Preview";
pub const TREE: &str = "Ray tree";
pub const DETAIL: &str = "Node";
pub const DIAGRAM: &str = "Diagram";
pub const STEP: &str = "Step";
pub const SCENE: &str = "Scene";
/// The scene view's legend (its bottom border).
pub const SCENE_LEGEND: &str = " L light C camera x blocked ▶ selected ";
pub const HELP: &str = "Keys";
/// The help overlay's line for a served student's `f`.
pub const FOLLOW_HELP: &str = "follow the instructor / free";
pub const HELP_FOOTER: &str = "Esc or ? closes this help";

pub const RENDERING: &str = "rendering";
pub const NO_TREE: &[&str] = &[
    "No pixel traced yet.",
    "",
    "Move the cursor X with the arrows,",
    "hjkl or a mouse click, then press",
    "Enter to trace that pixel.",
    "",
    "? lists every key.",
];
pub const NO_DIAGRAM: &str = "Trace a pixel to draw its rays.";
pub const NO_DIAGRAM_TOO_LARGE: &str = "No rays to draw: the tree is too large.";

/// Shown while a tree is being traced (after a moment: most take milliseconds).
pub const TRACING: &str = "tracing…";

pub fn tracing_pixel(x: u32, y: u32) -> String {
    format!("Tracing pixel {x},{y}…")
}

/// The status bar when a tree was refused: what to lower, in keys where there is one.
pub fn tree_too_large(x: u32, y: u32, max: usize, depth: u32) -> String {
    format!("tree of {x},{y} too large (over {max} rays at depth {depth}): lower the depth with -")
}

/// The step summary (small layout) when a tree was refused.
pub const TREE_TOO_LARGE_SHORT: &str = "Tree too large: lower the depth (-)";

/// The tree pane when a tree was refused.
pub fn tree_too_large_pane(max: usize, depth: u32) -> Vec<String> {
    vec![
        format!("Over {max} rays at depth {depth}: too large to step through."),
        String::new(),
        "Lower the depth (-), turn reflections (r) or refractions (f) off, or restart with --threshold.".into(),
    ]
}
pub const DIAGRAM_MISS: &str = "The ray missed: no surface, no normal.";

pub fn cursor_moved(x: u32, y: u32) -> String {
    format!("cursor at {x},{y}: Enter traces it")
}

/// Tab when the layout already shows every pane.
pub const ALL_PANES_SHOWN: &str =
    "every pane is shown at this size (Tab switches panes below 110x32)";

/// Esc on the main screen: nothing to close.
pub const ESC_DOES_NOT_QUIT: &str = "Esc closes overlays and prompts; q or Ctrl+C quits";

/// Keys that do nothing in the presentation.
pub const PRESENT_KEYS: &str =
    "presentation: arrows move, Enter traces, n/p step, g goes to; z or Esc leaves";

pub const PIXEL_SYNTAX: &str = "type the pixel as x,y (two whole numbers), e.g. 123,45";

pub fn pixel_outside(x: u32, y: u32, w: u32, h: u32) -> String {
    format!("{x},{y} is outside the {w}x{h} image (x < {w}, y < {h})")
}

pub fn not_a_directory(dir: &std::path::Path) -> String {
    format!("no such directory: {}", raystep::text::printable_path(dir))
}

/// The prompts' labels.
pub const PROMPT_PIXEL: &str = "go to pixel x,y: ";
pub const PROMPT_EXPORT: &str = "export into directory: ";
pub const PROMPT_KEYS: &str = "Enter ok · Esc cancels";

pub const MOUSE_ON: &str = "mouse capture on (m: off, to select text)";
pub const MOUSE_OFF: &str = "mouse capture off: the terminal selects text (m: on)";

/// The files an export wrote, the shared start said once: `wrote ./x.txt, .png, -marked.png`.
pub fn exported(paths: &[String]) -> String {
    let Some(first) = paths.first() else {
        return "wrote nothing".into();
    };
    let base = first.rsplit_once('.').map_or(first.as_str(), |(b, _)| b);
    let rest: Vec<&str> = paths[1..]
        .iter()
        .map(|p| p.strip_prefix(base).unwrap_or(p))
        .collect();
    let mut out = format!("wrote {first}");
    for r in rest {
        out.push_str(", ");
        out.push_str(r);
    }
    out
}

pub fn export_failed(e: &str) -> String {
    format!("export failed: {e}")
}

pub const LESSON: &str = "Lesson";
/// On the compact lesson pane's border: the node pane a step names is a Tab away.
pub const LESSON_TAB: &str = " Tab: node pane ";
pub const LESSON_FIRST: &str = "this is the lesson's first step";
pub const LESSON_LAST: &str = "this is the lesson's last step";
pub const NO_QUESTION: &str = "this step asks no question";
pub const NO_MISTAKE: &str = "this step makes no mistake on purpose";
pub const QUESTION: &str = "Q: ";
pub const ANSWER: &str = "A: ";
/// Marks a tree, a detail pane and the status bar traced with a teaching switch on.
pub const WRONG: &str = "WRONG ON PURPOSE";

/// The status bar's marker of the teaching switches that are on (`normals-by-M+no-epsilon`).
pub fn wrong_on_purpose(names: &str) -> String {
    format!("{WRONG}: {names}")
}

/// The lesson pane's line for a step that makes mistakes on purpose, while they are on.
pub fn lesson_wrong(names: &str, key: &str) -> String {
    format!("{WRONG}: {names} ({key}: the right picture)")
}

/// The same line while the student has turned the step's mistakes off to compare.
pub fn lesson_right(names: &str, key: &str) -> String {
    format!("Now the right algorithm, without {names} ({key}: the mistake again)")
}

/// Before the settings of a lesson step that the status bar does not show (Fresnel, Beer's law).
pub const ALSO_ON: &str = "Also on: ";

/// Before each claim about the picture that a lesson step's text relies on (checked by tests).
pub const CHECKED: &str = "Checked: ";

pub fn lesson_title(step: usize, steps: usize) -> String {
    format!("{LESSON} · step {step}/{steps}")
}

/// What a step points at: a node of the tree (selected) or a term of the shading equation.
pub fn look_at(highlight: &str, is_node: bool) -> String {
    if is_node {
        format!("Look at: node {highlight} (selected)")
    } else {
        format!("Look at: {highlight}")
    }
}

/// The placeholder for a hidden answer, with the key that reveals it.
pub fn answer_hidden(key: &str) -> String {
    format!("(press {key} for the answer)")
}
