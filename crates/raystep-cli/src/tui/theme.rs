//! Colour modes and the stepper's styles, in one place.
//!
//! The preview maps 8-bit pixels to the terminal's colour model: 24-bit truecolor, the xterm
//! 256-colour cube (levels 0/95/135/175/215/255) plus its grey ramp, the 16 ANSI colours, or an
//! ASCII brightness ramp without colour. Meaning is never carried by colour alone: every style
//! here has a symbol or a label next to it on screen, so mono mode loses nothing but looks.

use ratatui::style::{Color, Modifier, Style};
use raystep::trace::RayKind;

use super::ColorChoice;

/// The colour model actually used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorMode {
    Truecolor,
    Ansi256,
    Ansi16,
    Mono,
}

impl ColorMode {
    /// Decides the mode: an explicit choice wins; `auto` looks at `NO_COLOR` (set and non-empty:
    /// mono), `COLORTERM` (`truecolor`/`24bit`), then `TERM` (`*256color*`: 256, `dumb` or
    /// unset: mono, anything else: 16). `env` reads one variable.
    pub fn detect(choice: ColorChoice, env: impl Fn(&str) -> Option<String>) -> ColorMode {
        match choice {
            ColorChoice::Truecolor => return ColorMode::Truecolor,
            ColorChoice::Ansi256 => return ColorMode::Ansi256,
            ColorChoice::Ansi16 => return ColorMode::Ansi16,
            ColorChoice::Mono => return ColorMode::Mono,
            ColorChoice::Auto => {}
        }
        if env("NO_COLOR").is_some_and(|v| !v.is_empty()) {
            return ColorMode::Mono;
        }
        if let Some(ct) = env("COLORTERM") {
            let ct = ct.to_ascii_lowercase();
            if ct == "truecolor" || ct == "24bit" {
                return ColorMode::Truecolor;
            }
        }
        match env("TERM") {
            None => ColorMode::Mono,
            Some(t) if t.is_empty() || t == "dumb" => ColorMode::Mono,
            Some(t) if t.contains("256color") => ColorMode::Ansi256,
            Some(_) => ColorMode::Ansi16,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Truecolor => "truecolor",
            ColorMode::Ansi256 => "256",
            ColorMode::Ansi16 => "16",
            ColorMode::Mono => "mono",
        }
    }

    /// The terminal colour of an 8-bit RGB pixel; `None` in mono.
    pub fn color(self, rgb: [u8; 3]) -> Option<Color> {
        match self {
            ColorMode::Truecolor => Some(Color::Rgb(rgb[0], rgb[1], rgb[2])),
            ColorMode::Ansi256 => Some(Color::Indexed(ansi256(rgb))),
            ColorMode::Ansi16 => Some(ansi16(rgb)),
            ColorMode::Mono => None,
        }
    }
}

/// The levels of the xterm 6x6x6 colour cube.
pub const CUBE_LEVELS: [u8; 6] = [0, 95, 135, 175, 215, 255];

fn nearest_level(v: u8) -> usize {
    let mut best = 0;
    for (i, &l) in CUBE_LEVELS.iter().enumerate() {
        if (v as i32 - l as i32).abs() < (v as i32 - CUBE_LEVELS[best] as i32).abs() {
            best = i;
        }
    }
    best
}

fn dist2(a: [u8; 3], b: [u8; 3]) -> i32 {
    (0..3).map(|i| (a[i] as i32 - b[i] as i32).pow(2)).sum()
}

/// The nearest xterm-256 index: the colour cube (16..=231) or the grey ramp (232..=255, levels
/// 8, 18, ..., 238), whichever is closer.
pub fn ansi256(rgb: [u8; 3]) -> u8 {
    let [r, g, b] = rgb.map(nearest_level);
    let cube = [CUBE_LEVELS[r], CUBE_LEVELS[g], CUBE_LEVELS[b]];
    let cube_index = 16 + 36 * r + 6 * g + b;
    let mean = (rgb[0] as i32 + rgb[1] as i32 + rgb[2] as i32) / 3;
    let k = ((mean - 8 + 5) / 10).clamp(0, 23);
    let grey = (8 + 10 * k) as u8;
    if dist2(rgb, [grey; 3]) < dist2(rgb, cube) {
        (232 + k) as u8
    } else {
        cube_index as u8
    }
}

/// The 16 ANSI colours with xterm's default RGB values.
const ANSI16: [(Color, [u8; 3]); 16] = [
    (Color::Black, [0, 0, 0]),
    (Color::Red, [205, 0, 0]),
    (Color::Green, [0, 205, 0]),
    (Color::Yellow, [205, 205, 0]),
    (Color::Blue, [0, 0, 238]),
    (Color::Magenta, [205, 0, 205]),
    (Color::Cyan, [0, 205, 205]),
    (Color::Gray, [229, 229, 229]),
    (Color::DarkGray, [127, 127, 127]),
    (Color::LightRed, [255, 0, 0]),
    (Color::LightGreen, [0, 255, 0]),
    (Color::LightYellow, [255, 255, 0]),
    (Color::LightBlue, [92, 92, 255]),
    (Color::LightMagenta, [255, 0, 255]),
    (Color::LightCyan, [0, 255, 255]),
    (Color::White, [255, 255, 255]),
];

/// The nearest of the 16 ANSI colours (by xterm's default palette).
pub fn ansi16(rgb: [u8; 3]) -> Color {
    ANSI16
        .iter()
        .min_by_key(|(_, c)| dist2(rgb, *c))
        .map(|(c, _)| *c)
        .unwrap_or(Color::Reset)
}

/// The mono preview's brightness ramp, darkest first.
pub const RAMP: &[u8] = b" .:-=+*#%@";

/// Perceived brightness of an 8-bit pixel, 0..=255 (Rec. 601 weights).
pub fn luma(rgb: [u8; 3]) -> u8 {
    ((299 * rgb[0] as u32 + 587 * rgb[1] as u32 + 114 * rgb[2] as u32) / 1000) as u8
}

/// The ramp character for a brightness.
pub fn ramp_char(l: u8) -> char {
    let i = (l as usize * RAMP.len()) / 256;
    RAMP[i.min(RAMP.len() - 1)] as char
}

/// The styles of the interface for one colour mode.
#[derive(Clone, Copy, Debug)]
pub struct Theme {
    pub mode: ColorMode,
}

impl Theme {
    pub fn new(mode: ColorMode) -> Theme {
        Theme { mode }
    }

    fn fg(&self, c: Color) -> Style {
        if self.mode == ColorMode::Mono {
            Style::new()
        } else {
            Style::new().fg(c)
        }
    }

    pub fn border(&self) -> Style {
        self.fg(Color::DarkGray)
    }

    pub fn title(&self) -> Style {
        Style::new().add_modifier(Modifier::BOLD)
    }

    /// Labels in the detail pane.
    pub fn label(&self) -> Style {
        self.fg(Color::Cyan)
    }

    /// Section headings in the detail pane.
    pub fn heading(&self) -> Style {
        self.fg(Color::Yellow).add_modifier(Modifier::BOLD)
    }

    /// The current step in the tree (also marked with a `▶`).
    pub fn current(&self) -> Style {
        if self.mode == ColorMode::Mono {
            Style::new().add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::BOLD | Modifier::REVERSED)
        }
    }

    /// Steps the recursion has not reached yet.
    pub fn future(&self) -> Style {
        if self.mode == ColorMode::Mono {
            Style::new()
        } else {
            Style::new().add_modifier(Modifier::DIM)
        }
    }

    pub fn warn(&self) -> Style {
        self.fg(Color::LightRed).add_modifier(Modifier::BOLD)
    }

    pub fn status(&self) -> Style {
        if self.mode == ColorMode::Mono {
            Style::new()
        } else {
            Style::new().fg(Color::Black).bg(Color::Gray)
        }
    }

    pub fn hint(&self) -> Style {
        self.fg(Color::DarkGray)
    }

    /// The colour of a ray kind in the tree and the diagram (the kind is always written too).
    pub fn kind(&self, k: RayKind) -> Style {
        self.fg(kind_color(k))
    }

    /// A raw diagram colour (`None` in mono).
    pub fn diagram_color(&self, c: Color) -> Option<Color> {
        (self.mode != ColorMode::Mono).then_some(c)
    }
}

/// The colour of each ray kind.
pub fn kind_color(k: RayKind) -> Color {
    match k {
        RayKind::Primary => Color::White,
        RayKind::Shadow => Color::LightYellow,
        RayKind::Reflected => Color::LightCyan,
        RayKind::Refracted => Color::LightMagenta,
    }
}
