//! The key map: one table from keys to actions. The help overlay and the hint bar are generated
//! from it, so they cannot go stale.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

/// Everything a key can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Left,
    Right,
    Up,
    Down,
    Left10,
    Right10,
    Up10,
    Down10,
    Trace,
    Next,
    Prev,
    First,
    Last,
    DepthUp,
    DepthDown,
    ToggleShadows,
    ToggleReflections,
    ToggleRefractions,
    ToggleTransparentShadows,
    CycleEpsilon,
    /// The adaptive threshold: off, 0.001, 0.01, 0.1.
    CycleThreshold,
    SwitchPane,
    /// The diagram pane: local diagram, top, side, front, camera view.
    CycleView,
    ZoomIn,
    ZoomOut,
    PanLeft,
    PanRight,
    PanUp,
    PanDown,
    /// The scene view fits the tree again.
    ResetView,
    /// Braille or half blocks in the scene view.
    ToggleBraille,
    /// The preview on the whole screen.
    Present,
    /// A prompt for the pixel to go to.
    GotoPixel,
    ScrollDown,
    ScrollUp,
    Export,
    ToggleMouse,
    /// Lesson mode: the next / previous lesson step, and show or hide the step's answer.
    LessonNext,
    LessonPrev,
    RevealAnswer,
    /// Lesson mode: a step that makes a mistake on purpose shows the right picture, and back.
    ToggleMistakes,
    Help,
    /// Esc: closes an overlay or a prompt; never quits (a lone Esc also arrives when a key's
    /// escape sequence is split in two, and a demo must not end on it).
    Back,
    Quit,
}

/// One key, as the table spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A character, with or without Shift (the character already says which).
    Char(char),
    /// Ctrl plus a character.
    Ctrl(char),
    /// A named key without modifiers.
    Code(KeyCode),
    /// A named key with Shift.
    Shift(KeyCode),
    /// A named key with Ctrl.
    CtrlCode(KeyCode),
}

impl Key {
    fn matches(self, ev: &KeyEvent) -> bool {
        let m = ev.modifiers;
        let no_ctrl_alt = !m.intersects(KeyModifiers::CONTROL | KeyModifiers::ALT);
        match self {
            Key::Char(c) => ev.code == KeyCode::Char(c) && no_ctrl_alt,
            Key::Ctrl(c) => ev.code == KeyCode::Char(c) && m.contains(KeyModifiers::CONTROL),
            Key::Code(k) => ev.code == k && no_ctrl_alt && !m.contains(KeyModifiers::SHIFT),
            Key::Shift(k) => ev.code == k && m.contains(KeyModifiers::SHIFT),
            Key::CtrlCode(k) => ev.code == k && m.contains(KeyModifiers::CONTROL),
        }
    }

    /// How the help overlay writes the key.
    pub fn label(self) -> String {
        fn code(k: KeyCode) -> String {
            match k {
                KeyCode::Left => "←".into(),
                KeyCode::Right => "→".into(),
                KeyCode::Up => "↑".into(),
                KeyCode::Down => "↓".into(),
                KeyCode::Enter => "Enter".into(),
                KeyCode::Backspace => "Backspace".into(),
                KeyCode::Esc => "Esc".into(),
                KeyCode::Tab => "Tab".into(),
                KeyCode::Home => "Home".into(),
                KeyCode::End => "End".into(),
                KeyCode::PageUp => "PgUp".into(),
                KeyCode::PageDown => "PgDn".into(),
                other => format!("{other}"),
            }
        }
        match self {
            Key::Char(' ') => "Space".into(),
            Key::Char(c) => c.to_string(),
            Key::Ctrl(c) => format!("Ctrl+{}", c.to_ascii_uppercase()),
            Key::Code(k) => code(k),
            Key::Shift(k) => format!("S-{}", code(k)),
            Key::CtrlCode(k) => format!("C-{}", code(k)),
        }
    }
}

/// One row of the key map.
pub struct Binding {
    pub keys: &'static [Key],
    pub action: Action,
    /// What the help overlay says.
    pub help: &'static str,
    /// Bound only in lesson mode (and listed only there).
    pub lesson: bool,
}

use Key::{Char, Code, Ctrl, Shift};

/// The key map, in the order the help overlay lists it.
pub const BINDINGS: &[Binding] = &[
    Binding {
        keys: &[Code(KeyCode::Left), Char('h')],
        action: Action::Left,
        help: "cursor left 1 pixel",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Right), Char('l')],
        action: Action::Right,
        help: "cursor right 1 pixel",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Up), Char('k')],
        action: Action::Up,
        help: "cursor up 1 pixel",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Down), Char('j')],
        action: Action::Down,
        help: "cursor down 1 pixel",
        lesson: false,
    },
    Binding {
        keys: &[Shift(KeyCode::Left), Char('H')],
        action: Action::Left10,
        help: "left 10 pixels",
        lesson: false,
    },
    Binding {
        keys: &[Shift(KeyCode::Right), Char('L')],
        action: Action::Right10,
        help: "right 10 pixels",
        lesson: false,
    },
    Binding {
        keys: &[Shift(KeyCode::Up), Char('K')],
        action: Action::Up10,
        help: "up 10 pixels",
        lesson: false,
    },
    Binding {
        keys: &[Shift(KeyCode::Down), Char('J')],
        action: Action::Down10,
        help: "down 10 pixels",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Enter), Char('t')],
        action: Action::Trace,
        help: "trace the pixel",
        lesson: false,
    },
    Binding {
        keys: &[Char('n'), Char(' ')],
        action: Action::Next,
        help: "next step",
        lesson: false,
    },
    Binding {
        keys: &[Char('p'), Code(KeyCode::Backspace)],
        action: Action::Prev,
        help: "previous step",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Home)],
        action: Action::First,
        help: "first step",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::End), Char('G')],
        action: Action::Last,
        help: "last step",
        lesson: false,
    },
    Binding {
        keys: &[Char('+'), Char('=')],
        action: Action::DepthUp,
        help: "max depth + 1",
        lesson: false,
    },
    Binding {
        keys: &[Char('-'), Char('_')],
        action: Action::DepthDown,
        help: "max depth - 1",
        lesson: false,
    },
    Binding {
        keys: &[Char('s')],
        action: Action::ToggleShadows,
        help: "shadows on/off",
        lesson: false,
    },
    Binding {
        keys: &[Char('r')],
        action: Action::ToggleReflections,
        help: "reflection on/off",
        lesson: false,
    },
    Binding {
        keys: &[Char('f')],
        action: Action::ToggleRefractions,
        help: "refraction on/off",
        lesson: false,
    },
    Binding {
        keys: &[Char('a')],
        action: Action::ToggleTransparentShadows,
        help: "transparent shadows",
        lesson: false,
    },
    Binding {
        keys: &[Char('E')],
        action: Action::CycleEpsilon,
        help: "epsilon course/zero/auto",
        lesson: false,
    },
    Binding {
        keys: &[Char('T')],
        action: Action::CycleThreshold,
        help: "threshold 0/.001/.01/.1",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Tab), Char('d')],
        action: Action::SwitchPane,
        help: "detail / diagram pane",
        lesson: false,
    },
    Binding {
        keys: &[Char('v')],
        action: Action::CycleView,
        help: "diagram ↔ scene views",
        lesson: false,
    },
    Binding {
        keys: &[Char('{'), Char('}')],
        action: Action::ZoomOut,
        help: "scene view zoom out/in",
        lesson: false,
    },
    Binding {
        keys: &[
            Key::CtrlCode(KeyCode::Left),
            Key::CtrlCode(KeyCode::Right),
            Key::CtrlCode(KeyCode::Up),
            Key::CtrlCode(KeyCode::Down),
        ],
        action: Action::PanLeft,
        help: "pan the scene view",
        lesson: false,
    },
    Binding {
        keys: &[Char('0')],
        action: Action::ResetView,
        help: "scene view fits the tree",
        lesson: false,
    },
    Binding {
        keys: &[Char('b')],
        action: Action::ToggleBraille,
        help: "braille/blocks in views",
        lesson: false,
    },
    Binding {
        keys: &[Char('z')],
        action: Action::Present,
        help: "preview full screen",
        lesson: false,
    },
    Binding {
        keys: &[Char('g')],
        action: Action::GotoPixel,
        help: "go to pixel (type x,y)",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::PageDown), Char(']')],
        action: Action::ScrollDown,
        help: "scroll detail down",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::PageUp), Char('[')],
        action: Action::ScrollUp,
        help: "scroll detail up",
        lesson: false,
    },
    Binding {
        keys: &[Char('e')],
        action: Action::Export,
        help: "export (asks where)",
        lesson: false,
    },
    Binding {
        keys: &[Char('m')],
        action: Action::ToggleMouse,
        help: "mouse capture on/off",
        lesson: false,
    },
    Binding {
        keys: &[Char('N'), Char('>')],
        action: Action::LessonNext,
        help: "next lesson step",
        lesson: true,
    },
    Binding {
        keys: &[Char('P'), Char('<')],
        action: Action::LessonPrev,
        help: "previous lesson step",
        lesson: true,
    },
    Binding {
        keys: &[Char('A')],
        action: Action::RevealAnswer,
        help: "show/hide the answer",
        lesson: true,
    },
    Binding {
        keys: &[Char('W')],
        action: Action::ToggleMistakes,
        help: "wrong on purpose / right",
        lesson: true,
    },
    Binding {
        keys: &[Char('?')],
        action: Action::Help,
        help: "this help",
        lesson: false,
    },
    Binding {
        keys: &[Code(KeyCode::Esc)],
        action: Action::Back,
        help: "close overlay / prompt",
        lesson: false,
    },
    Binding {
        keys: &[Char('q'), Ctrl('c')],
        action: Action::Quit,
        help: "quit",
        lesson: false,
    },
];

/// The bindings in effect: the lesson keys only in lesson mode.
pub fn bindings(lesson: bool) -> impl Iterator<Item = &'static Binding> {
    BINDINGS.iter().filter(move |b| lesson || !b.lesson)
}

/// The action of a key press, if any (the lesson keys only in lesson mode). The zoom and pan
/// rows of the table are one row each (the help stays one screen at 80x24); the key says which
/// way.
pub fn action_in(ev: &KeyEvent, lesson: bool) -> Option<Action> {
    let action = bindings(lesson)
        .find(|b| b.keys.iter().any(|k| k.matches(ev)))
        .map(|b| b.action)?;
    Some(match (action, ev.code) {
        (Action::ZoomOut, KeyCode::Char('}')) => Action::ZoomIn,
        (Action::PanLeft, KeyCode::Right) => Action::PanRight,
        (Action::PanLeft, KeyCode::Up) => Action::PanUp,
        (Action::PanLeft, KeyCode::Down) => Action::PanDown,
        (a, _) => a,
    })
}

/// The keys of a binding as the help overlay writes them (`←/h`).
pub fn keys_label(b: &Binding) -> String {
    if b.keys.len() == 4 && b.keys.iter().all(|k| matches!(k, Key::CtrlCode(_))) {
        return "C-arrows".into();
    }
    b.keys
        .iter()
        .map(|k| k.label())
        .collect::<Vec<_>>()
        .join("/")
}

/// The hint bar's entries, most important first: the actions and the word shown after their keys.
/// Entries of lesson actions appear only in lesson mode.
const HINTS: &[(&[Action], &str)] = &[
    (&[Action::Help], "help"),
    (&[Action::Quit], "quit"),
    (&[Action::LessonNext, Action::LessonPrev], "lesson"),
    (&[Action::RevealAnswer], "answer"),
    (&[Action::Trace], "trace"),
    (&[Action::Next, Action::Prev], "step"),
    (
        &[Action::Left, Action::Down, Action::Up, Action::Right],
        "move",
    ),
    (&[Action::DepthUp, Action::DepthDown], "depth"),
    (
        &[
            Action::ToggleShadows,
            Action::ToggleReflections,
            Action::ToggleRefractions,
            Action::ToggleTransparentShadows,
        ],
        "toggles",
    ),
    (&[Action::CycleEpsilon], "epsilon"),
    (&[Action::Present], "present"),
    (&[Action::CycleView], "view"),
    (&[Action::GotoPixel], "go to"),
    (&[Action::Export], "export"),
    (&[Action::SwitchPane], "pane"),
];

/// The hint bar for a width: `? help  q quit  Enter trace  n/p step ...`, as many entries as
/// fit; in lesson mode `N/P lesson  A answer` come third. Keys come from the key map (the first
/// key of each action).
pub fn hint_line(width: usize, lesson: bool) -> String {
    let mut out = String::new();
    for (actions, word) in HINTS {
        let labels: Vec<String> = actions
            .iter()
            .filter_map(|a| bindings(lesson).find(|b| b.action == *a))
            .filter_map(|b| b.keys.first().map(|k| k.label()))
            .collect();
        if labels.is_empty() {
            continue;
        }
        let sep = if labels.len() > 2 { "" } else { "/" };
        let entry = format!("{} {word}", labels.join(sep));
        let len = out.chars().count() + if out.is_empty() { 0 } else { 2 } + entry.chars().count();
        if len > width {
            break;
        }
        if !out.is_empty() {
            out.push_str("  ");
        }
        out.push_str(&entry);
    }
    out
}
