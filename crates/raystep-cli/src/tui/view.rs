//! What drawing computed that input handling needs: where each pane went, how far each one can
//! scroll, which preview resolution the layout wants. The draw returns a [`View`], the event loop
//! hands it to the app ([`super::app::App::drawn`]), and `update` reads the last one instead of
//! laying the screen out again (as gitui keeps its last draw's geometry). Keys that arrive
//! between two draws therefore see the screen the user sees.

use ratatui::layout::{Margin, Rect};

/// Where each pane is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Panes {
    pub compact: bool,
    pub preview: Rect,
    pub tree: Rect,
    pub detail: Option<Rect>,
    pub diagram: Option<Rect>,
    /// The step summary under the preview (small layout).
    pub summary: Option<Rect>,
    /// The lesson text (lesson mode).
    pub lesson: Option<Rect>,
    pub status: Rect,
    pub hint: Rect,
}

/// The geometry of one drawn frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct View {
    /// The screen drawn on.
    pub area: Rect,
    /// `None`: the screen is below the minimum size.
    pub panes: Option<Panes>,
    /// The cells the preview image occupies and the preview resolution they stand for.
    pub preview_image: Option<(Rect, u32, u32)>,
    /// The preview resolution the layout wants rendered.
    pub wanted_preview: Option<(u32, u32)>,
    /// The tree pane's inside and the index of its first line shown.
    pub tree_rows: Option<(Rect, usize)>,
    /// How far the node pane scrolls (its last wrapped row at the bottom).
    pub detail_max_scroll: u16,
    /// The wrapped row of the node pane where the lesson's "Look at" term is, if it is there.
    pub detail_look_row: Option<u16>,
    /// The lesson pane's lines and the rows it shows.
    pub lesson_extent: Option<(usize, usize)>,
    /// How far the help overlay scrolls.
    pub help_max_scroll: u16,
}

impl View {
    /// How far the lesson pane scrolls.
    pub fn lesson_max_scroll(&self) -> u16 {
        self.lesson_extent
            .map_or(0, |(n, h)| n.saturating_sub(h))
            .min(u16::MAX as usize) as u16
    }
}

/// The inside of a bordered pane.
pub fn inner(r: Rect) -> Rect {
    r.inner(Margin::new(1, 1))
}
