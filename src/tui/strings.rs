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
pub const HELP: &str = "Keys";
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
pub const DIAGRAM_MISS: &str = "The ray missed: no surface, no normal.";

pub fn cursor_moved(x: u32, y: u32) -> String {
    format!("cursor at {x},{y}: Enter traces it")
}

/// Tab when the layout already shows every pane.
pub const ALL_PANES_SHOWN: &str =
    "every pane is shown at this size (Tab switches panes below 110x32)";

pub const MOUSE_ON: &str = "mouse capture on (m: off, to select text)";
pub const MOUSE_OFF: &str = "mouse capture off: the terminal selects text (m: on)";

pub fn exported(paths: &[String]) -> String {
    format!("wrote {}", paths.join(", "))
}

pub fn export_failed(e: &str) -> String {
    format!("export failed: {e}")
}

pub const LESSON: &str = "Lesson";
pub const LESSON_FIRST: &str = "this is the lesson's first step";
pub const LESSON_LAST: &str = "this is the lesson's last step";
pub const NO_QUESTION: &str = "this step asks no question";
pub const QUESTION: &str = "Q: ";
pub const ANSWER: &str = "A: ";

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
