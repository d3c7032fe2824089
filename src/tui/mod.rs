//! The terminal stepper (work in progress).

use raystep::world::World;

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

/// Everything the stepper starts from.
pub struct StepConfig {
    pub world: World,
    /// What to call the scene in the status bar.
    pub scene_label: String,
    /// The pixel to select at start (PNG coordinates at `width`).
    pub pixel: Option<(u32, u32)>,
    /// The render width whose pixel coordinates the stepper shows (as `raystep render -w`).
    pub width: u32,
    pub opts: raystep::trace::TraceOptions,
    pub color: ColorChoice,
}

pub fn run(_config: StepConfig) -> anyhow::Result<()> {
    anyhow::bail!("the terminal stepper is not built yet")
}
