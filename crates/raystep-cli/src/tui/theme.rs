//! Colour modes and the stepper's styles, in one place.
//!
//! The preview maps 8-bit pixels to the terminal's colour model: 24-bit truecolor, the xterm
//! 256-colour cube (levels 0/95/135/175/215/255) plus its grey ramp, the 16 ANSI colours, or an
//! ASCII brightness ramp without colour. Meaning is never carried by colour alone: every style
//! here has a symbol or a label next to it on screen, so mono mode loses nothing but looks.

use ratatui::style::{Color, Modifier, Style};
use raystep::palette::{self, Palette};
use raystep::trace::RayKind;

/// How the preview uses colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorChoice {
    Auto,
    Truecolor,
    #[value(name = "256")]
    Ansi256,
    #[value(name = "16")]
    Ansi16,
    Mono,
}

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

    /// The mode as the status bar names it.
    pub fn label(self) -> &'static str {
        match self {
            ColorMode::Truecolor => "truecolor",
            ColorMode::Ansi256 => "256 colours",
            ColorMode::Ansi16 => "16 colours",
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

/// The nearest xterm-256 index by perceived colour (OKLab), over the cube and the grey ramp.
pub fn ansi256(rgb: [u8; 3]) -> u8 {
    palette::nearest(rgb)
}

/// The nearest of the 16 ANSI colours (by xterm's default palette, in OKLab).
pub fn ansi16(rgb: [u8; 3]) -> Color {
    Color::Indexed(palette::Palette::ansi16().nearest(rgb))
}

/// Perceived brightness of an 8-bit pixel, 0..=255 (Rec. 601 weights).
pub fn luma(rgb: [u8; 3]) -> u8 {
    ((299 * rgb[0] as u32 + 587 * rgb[1] as u32 + 114 * rgb[2] as u32) / 1000) as u8
}

/// The styles of the interface for one colour mode.
#[derive(Clone, Copy, Debug)]
pub struct Theme {
    pub mode: ColorMode,
    /// Ordered dithering of the colour preview (on by default; `--dither off`).
    pub dither: bool,
    /// The Linux console (`TERM=linux`): eight background colours, no bright ones (100-107).
    pub linux: bool,
}

impl Theme {
    pub fn new(mode: ColorMode) -> Theme {
        Theme {
            mode,
            dither: true,
            linux: false,
        }
    }

    /// The terminal colour of preview pixel `(x, y)`: the perceptually nearest palette entry
    /// of the pixel, dithered unless dithering is off; `bg` for a background (on the Linux
    /// console, one of eight). `None` in mono.
    pub fn preview_color(&self, rgb: [u8; 3], x: u32, y: u32, bg: bool) -> Option<Color> {
        match self.mode {
            ColorMode::Truecolor => Some(Color::Rgb(rgb[0], rgb[1], rgb[2])),
            ColorMode::Mono => None,
            _ => self
                .palette(bg)
                .map(|p| Color::Indexed(palette::quantize(p, rgb, x, y, self.dither))),
        }
    }

    /// The palette the preview's foregrounds (or, with `bg`, backgrounds) are quantized to:
    /// `None` in truecolor and mono.
    pub fn palette(&self, bg: bool) -> Option<&'static Palette> {
        match self.mode {
            ColorMode::Truecolor | ColorMode::Mono => None,
            ColorMode::Ansi256 => Some(Palette::xterm256()),
            ColorMode::Ansi16 if bg && self.linux => Some(Palette::ansi8()),
            ColorMode::Ansi16 => Some(Palette::ansi16()),
        }
    }

    /// A background for a mark on the preview (no dithering).
    pub fn mark_bg(&self, rgb: [u8; 3]) -> Option<Color> {
        if self.mode == ColorMode::Ansi16 && self.linux {
            return Some(Color::Indexed(Palette::ansi8().nearest(rgb)));
        }
        self.mode.color(rgb)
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

    /// The node pane's line a lesson step points at (also named in the lesson pane).
    pub fn look(&self) -> Style {
        Style::new().add_modifier(Modifier::BOLD | Modifier::UNDERLINED)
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
