//! Layout and drawing: `impl Widget for &App` only decides where things go and delegates to the
//! small widgets (preview, diagram) and the line builders (detail). [`panes`] is the one layout
//! function, shared by drawing and by mouse hit-testing in `update`.
//!
//! Two layouts: at 110x32 and above, preview and diagram on the left, tree and node detail on the
//! right; below that (80x24 is the target), preview and a step summary on the left, the tree and
//! one of detail/diagram (Tab switches) on the right. Under 60x16, a 'too small' message.
//!
//! In lesson mode the lesson pane (title, step, text, question, answer) joins them: in the large
//! layout between the tree and the detail pane, as tall as the step needs; in the small one as a
//! third choice for Tab, shown first, where it takes the whole right column and the tree moves
//! under a smaller preview, so that a step reads whole at 80x24.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};
use raystep::camera::course_coords;
use raystep::trace::{EpsilonPolicy, RayKind};
use raystep::tree::MAX_TREE_NODES;

use super::app::{App, Mode, PromptKind, Side};
use super::detail::{self, tree_depth};
use super::diagram::{self, DiagramView};
use super::keys::{self, Action, BINDINGS};
use super::preview::{self, Mark, PreviewView, QuantKey, Quantized};
use super::scene_view::SceneView;
use super::strings::{self, MIN_HEIGHT, MIN_WIDTH};
use super::theme::ColorMode;
use super::view::{Panes, View, inner};
use super::wrap::{paragraphs, wrap};

/// The layout for a screen, or `None` when it is below the minimum size.
pub fn panes(area: Rect, app: &App) -> Option<Panes> {
    if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
        return None;
    }
    let [main, status, hint] = Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(1),
        Constraint::Length(1),
    ])
    .areas(area);
    let compact = !(area.width >= 110 && area.height >= 32);
    if compact && app.lesson.is_some() && app.side == Side::Lesson {
        return Some(compact_lesson_panes(main, status, hint, app));
    }
    // The small layout gives the numbers a little more room than the picture.
    let share = if compact { 48 } else { 50 };
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(share), Constraint::Fill(1)]).areas(main);
    let (_, ph) = preview::fit(
        &app.world.scene.camera,
        left.width - 2,
        main.height - 2,
        u32::MAX,
    );
    let natural = ph.div_ceil(2) as u16 + 2;
    // The large layout leaves the diagram a dozen rows and gives the preview the rest it can
    // fill: on a big terminal the picture fills its pane in both directions.
    let max = if compact {
        main.height.saturating_sub(4)
    } else {
        main.height.saturating_sub(12).max(main.height * 65 / 100)
    };
    let mut preview_h = natural.min(max).max(4);
    if main.height - preview_h < 4 {
        preview_h = main.height;
    }
    let [preview, below] =
        Layout::vertical([Constraint::Length(preview_h), Constraint::Fill(1)]).areas(left);
    let below = (below.height > 0).then_some(below);
    let tree_share = if compact { 40 } else { 35 };
    let [tree, side] =
        Layout::vertical([Constraint::Percentage(tree_share), Constraint::Fill(1)]).areas(right);
    let lesson = app.lesson.is_some();
    let mut p = Panes {
        compact,
        preview,
        tree,
        detail: None,
        diagram: None,
        summary: None,
        lesson: None,
        status,
        hint,
    };
    if compact || below.is_none() {
        p.summary = below;
        match app.side {
            Side::Detail => p.detail = Some(side),
            Side::Diagram => p.diagram = Some(side),
            Side::Lesson if lesson => p.lesson = Some(side),
            Side::Lesson => p.detail = Some(side),
        }
    } else if lesson {
        p.diagram = below;
        // As tall as the step's text needs, so a step reads whole; the tree and the node pane
        // keep at least a few lines each.
        let want = lesson_lines(app, right.width.saturating_sub(2) as usize, true).len() as u16 + 2;
        let low = right.height * 38 / 100;
        let high = right.height.saturating_sub(2 * LARGE_PANE_MIN).max(low);
        let lesson_h = want.clamp(low, high);
        let tree_h =
            (right.height * 30 / 100).min(right.height.saturating_sub(lesson_h + LARGE_PANE_MIN));
        let [tree, lesson, detail] = Layout::vertical([
            Constraint::Length(tree_h),
            Constraint::Length(lesson_h),
            Constraint::Fill(1),
        ])
        .areas(right);
        p.tree = tree;
        p.lesson = Some(lesson);
        p.detail = Some(detail);
    } else {
        p.diagram = below;
        p.detail = Some(side);
    }
    Some(p)
}

/// The fewest rows the tree and the node pane keep beside a tall lesson pane (large layout).
const LARGE_PANE_MIN: u16 = 6;

/// The fewest rows the tree keeps under the preview in the small lesson layout.
const COMPACT_TREE_MIN: u16 = 8;

/// The small layout while the lesson pane is shown: the step's text is what the student reads,
/// so it takes the whole right column, as wide as the picture allows; the preview (with the
/// pixel marked) and the ray tree share the left one. The node pane and the diagram are a Tab
/// away, in the usual small layout.
fn compact_lesson_panes(main: Rect, status: Rect, hint: Rect, app: &App) -> Panes {
    let left_w = (main.width * 7 / 20).max(24);
    let [left, right] =
        Layout::horizontal([Constraint::Length(left_w), Constraint::Fill(1)]).areas(main);
    let (_, ph) = preview::fit(
        &app.world.scene.camera,
        left.width - 2,
        main.height - 2,
        u32::MAX,
    );
    let natural = ph.div_ceil(2) as u16 + 2;
    let preview_h = natural
        .min(main.height.saturating_sub(COMPACT_TREE_MIN))
        .max(4);
    let [preview, tree] =
        Layout::vertical([Constraint::Length(preview_h), Constraint::Fill(1)]).areas(left);
    Panes {
        compact: true,
        preview,
        tree,
        detail: None,
        diagram: None,
        summary: None,
        lesson: Some(right),
        status,
        hint,
    }
}

/// The cells the preview image occupies, with the preview resolution they stand for.
pub fn preview_image_rect(app: &App, p: &Panes) -> Option<(Rect, u32, u32)> {
    let inner = inner(p.preview);
    if inner.width == 0 || inner.height == 0 {
        return None;
    }
    // Shown at the pane's size even when rendered smaller (nearest neighbour): a small image
    // still fills a big pane.
    let (pw, ph) = preview::fit(&app.world.scene.camera, inner.width, inner.height, u32::MAX);
    Some((preview::image_rect(inner, pw, ph), pw, ph))
}

/// The preview resolution to render for cells `area`: the pane's own, or twice as fine each way
/// in mono, whose glyphs draw a cell's quadrants.
fn wanted(app: &App, area: Rect) -> (u32, u32) {
    let k = if app.theme.mode == ColorMode::Mono {
        2
    } else {
        1
    };
    let cam = &app.world.scene.camera;
    preview::fit(
        cam,
        area.width.saturating_mul(k),
        area.height.saturating_mul(k),
        app.width,
    )
}

/// The first tree line shown: scrolled only as far as needed to keep the current step visible
/// with two lines of what comes next below it.
pub fn tree_offset(step: usize, n: usize, height: usize) -> usize {
    if n <= height {
        0
    } else {
        (step + 3).saturating_sub(height).min(n - height)
    }
}

fn block<'a>(app: &App, title: impl Into<Line<'a>>) -> Block<'a> {
    Block::bordered()
        .border_style(app.theme.border())
        .title(title.into().style(app.theme.title()))
}

fn human(n: u64) -> String {
    match n {
        0..10_000 => n.to_string(),
        10_000..10_000_000 => format!("{:.1}k", n as f64 / 1e3),
        _ => format!("{:.1}M", n as f64 / 1e6),
    }
}

fn on(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

fn eps_name(e: EpsilonPolicy) -> String {
    match e {
        EpsilonPolicy::Fixed(v) => detail::num(v),
        other => other.name(),
    }
}

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        draw(self, area, buf);
    }
}

/// Draws the whole screen and returns its geometry, for [`App::drawn`](super::app::App::drawn).
pub fn draw(app: &App, area: Rect, buf: &mut Buffer) -> View {
    let mut view = View {
        area,
        ..View::default()
    };
    let (help_box, help_lines) = help_layout(app, area);
    view.help_max_scroll = help_lines
        .len()
        .saturating_sub(inner(help_box).height as usize) as u16;
    if app.present && area.width >= MIN_WIDTH && area.height >= MIN_HEIGHT {
        draw_present(app, area, buf, &mut view);
        if app.mode == Mode::Help {
            draw_help(app, (help_box, help_lines), buf);
        }
        return view;
    }
    let Some(p) = panes(area, app) else {
        too_small(app, area, buf);
        return view;
    };
    view.panes = Some(p);
    view.preview_image = preview_image_rect(app, &p);
    let pi = inner(p.preview);
    view.wanted_preview = (pi.width > 0 && pi.height > 0).then(|| wanted(app, pi));
    draw_preview(app, &p, buf);
    view.tree_rows = draw_tree(app, p.tree, buf);
    if let Some(r) = p.detail {
        (view.detail_max_scroll, view.detail_look_row) = draw_detail(app, r, buf);
    }
    if let Some(r) = p.lesson {
        view.lesson_extent = Some(draw_lesson(app, r, p.compact, buf));
    }
    paint_rest(app, &p, buf);
    if app.mode == Mode::Help {
        draw_help(app, (help_box, help_lines), buf);
    }
    view
}

fn paint_rest(app: &App, p: &Panes, buf: &mut Buffer) {
    if let Some(r) = p.diagram {
        draw_diagram(app, r, buf);
    }
    if let Some(r) = p.summary {
        draw_summary(app, r, buf);
    }
    draw_status(app, p.status, buf);
    let room = draw_tag(app, p.hint, buf);
    let hint = keys::hint_line(room as usize, app.lesson.is_some());
    Line::styled(hint, app.theme.hint()).render(Rect::new(p.hint.x, p.hint.y, room, 1), buf);
}

/// Draws the app's tag, if any, at the right end of `line`; returns the columns left of it.
fn draw_tag(app: &App, line: Rect, buf: &mut Buffer) -> u16 {
    let Some(tag) = app.tag else {
        return line.width;
    };
    let w = tag.chars().count() as u16;
    // Not on a line too narrow for it and something else.
    if line.width < w + 20 {
        return line.width;
    }
    let x = line.right() - w;
    buf.set_stringn(x, line.y, tag, w as usize, app.theme.status());
    // One blank column between the hints and the tag.
    line.width - w - 1
}

fn too_small(app: &App, area: Rect, buf: &mut Buffer) {
    let lines = vec![
        Line::styled(
            strings::too_small(area.width, area.height),
            app.theme.warn(),
        ),
        Line::raw(strings::TOO_SMALL_HINT),
    ];
    let p = Paragraph::new(lines).wrap(Wrap { trim: true }).centered();
    // As many rows as the wrapped text takes, centred.
    let h = (p.line_count(area.width) as u16).min(area.height);
    let y = area.y + (area.height - h) / 2;
    p.render(Rect::new(area.x, y, area.width, h), buf);
}

/// The presentation: the preview on the whole screen but one line, aspect-correct, and a
/// one-line summary of the tree (or the prompt, or a message) under it.
fn draw_present(app: &App, area: Rect, buf: &mut Buffer, view: &mut View) {
    let pic = Rect::new(area.x, area.y, area.width, area.height - 1);
    let line = Rect::new(area.x, area.bottom() - 1, area.width, 1);
    let cam = &app.world.scene.camera;
    let (pw, ph) = preview::fit(cam, pic.width, pic.height, u32::MAX);
    let rect = preview::image_rect(pic, pw, ph);
    view.preview_image = Some((rect, pw, ph));
    view.wanted_preview = Some(wanted(app, pic));
    paint_preview(app, rect, pw, ph, buf);
    if app.prompt.is_some() {
        draw_status(app, line, buf);
    } else {
        buf.set_style(line, app.theme.status());
        let room = draw_tag(app, line, buf);
        let line = Rect::new(line.x, line.y, room, 1);
        let text = app
            .message
            .clone()
            .unwrap_or_else(|| present_summary(app, line.width as usize));
        buf.set_style(line, app.theme.status());
        buf.set_stringn(
            line.x,
            line.y,
            text,
            line.width as usize,
            app.theme.status(),
        );
    }
}

/// The presentation's one line: the scene, the pixel, the tree in counts, the selected step.
pub fn present_summary(app: &App, width: usize) -> String {
    let (x, y) = app.cursor;
    let mut parts = vec![format!(" {} · pixel {x},{y}", app.scene_stem())];
    match &app.traced {
        Some(t) => {
            let counts = kind_counts(app, usize::MAX);
            parts.push(format!("{} rays:{}", t.tree.nodes.len(), counts.trim_end()));
            let n = &t.tree.nodes[t.step];
            parts.push(format!(
                "▶ {} {} {}",
                n.id,
                n.start.kind.name(),
                detail::summary(&app.world, n)
            ));
            let b = t.tree.rgb8();
            parts.push(format!("rgb8 {} {} {}", b[0], b[1], b[2]));
        }
        None => parts.push("Enter traces the pixel".into()),
    }
    // The way back stays, at the end.
    let tail = " │ z/Esc back";
    let room = width.saturating_sub(tail.chars().count());
    let mut out = String::new();
    for p in parts {
        let sep = if out.is_empty() { "" } else { " │ " };
        if out.chars().count() + sep.chars().count() + p.chars().count() <= room {
            out.push_str(sep);
            out.push_str(&p);
        }
    }
    out.push_str(tail);
    out
}

/// The preview image with its marks (the cursor, the traced pixel, the hit points the camera
/// sees) into `rect`, which stands for a `pw x ph` preview.
fn paint_preview(app: &App, rect: Rect, pw: u32, ph: u32, buf: &mut Buffer) {
    let Some(img) = &app.preview.image else {
        let msg = format!("{}...", strings::RENDERING);
        Line::from(msg).centered().render(
            Rect::new(rect.x, rect.y + rect.height / 2, rect.width, 1),
            buf,
        );
        return;
    };
    let mut marks = Vec::new();
    if let Some(t) = &app.traced {
        for s in &t.seen {
            let (px, py) =
                preview::to_preview(s.x as u32, s.y as u32, app.width, app.height, pw, ph);
            let n = &t.tree.nodes[s.node];
            let glyph = if s.node == t.step {
                '●'
            } else {
                n.start
                    .kind
                    .name()
                    .chars()
                    .next()
                    .map_or('*', |c| c.to_ascii_uppercase())
            };
            marks.push(Mark { px, py, glyph });
        }
        if (t.tree.x, t.tree.y) != app.cursor {
            let (px, py) = preview::to_preview(t.tree.x, t.tree.y, app.width, app.height, pw, ph);
            marks.push(Mark { px, py, glyph: 'o' });
        }
    }
    let (px, py) = preview::to_preview(app.cursor.0, app.cursor.1, app.width, app.height, pw, ph);
    marks.push(Mark { px, py, glyph: 'X' });
    let th = app.theme;
    // The render's own objects, pixel for pixel (cast with it; mono asks for them, the colour
    // modes do not draw them).
    let objects = img.objects.as_deref();
    let mut cache = app.preview.quantized.borrow_mut();
    if th.mode != ColorMode::Truecolor {
        let key = QuantKey {
            image: app.preview.image_id,
            pw,
            ph,
            mode: th.mode,
            dither: th.dither,
            linux: th.linux,
        };
        if cache.as_ref().is_none_or(|q| q.key != key) {
            *cache = Some(Quantized::new(key, &img.image, th, objects));
        }
    }
    PreviewView {
        image: &img.image,
        pw,
        ph,
        theme: th,
        marks: &marks,
        colors: cache.as_ref().filter(|q| q.key.pw == pw && q.key.ph == ph),
        objects,
    }
    .render(rect, buf);
}

fn draw_preview(app: &App, p: &Panes, buf: &mut Buffer) {
    let title = format!(" {} {}x{} ", strings::PREVIEW, app.width, app.height);
    let pv = &app.preview;
    let bottom = if pv.rendering {
        let total = pv.requested.map_or(1, |(_, h)| h.max(1)) as u64;
        format!(
            " {} {}% ",
            strings::RENDERING,
            (pv.rows_done * 100 / total).min(100)
        )
    } else if let Some(img) = &pv.image {
        format!(
            " {} rays {} ms ",
            human(img.counts.total()),
            img.elapsed.as_millis()
        )
    } else {
        String::new()
    };
    block(app, title)
        .title_bottom(Line::from(bottom).right_aligned())
        .render(p.preview, buf);
    let Some((rect, pw, ph)) = preview_image_rect(app, p) else {
        return;
    };
    paint_preview(app, rect, pw, ph, buf);
}

/// How many rays of each kind the tree has, only the kinds that occur; shorter names when the
/// long ones do not fit in `width`.
fn kind_counts(app: &App, width: usize) -> String {
    let Some(t) = &app.traced else {
        return String::new();
    };
    let kinds = [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Reflected,
        RayKind::Refracted,
    ];
    let counts: Vec<(usize, RayKind)> = kinds
        .iter()
        .map(|&k| (t.tree.nodes.iter().filter(|n| n.start.kind == k).count(), k))
        .filter(|(c, _)| *c > 0)
        .collect();
    let long = counts
        .iter()
        .map(|(c, k)| format!("{c} {}", k.name()))
        .collect::<Vec<_>>()
        .join(" · ");
    if long.chars().count() + 2 <= width {
        return format!(" {long} ");
    }
    let short = counts
        .iter()
        .map(|(c, k)| format!("{c} {}", &k.name()[..4]))
        .collect::<Vec<_>>()
        .join(" ");
    format!(" {short} ")
}

/// The tree pane without a tree: how to get one, that it is on its way, or why it was refused.
fn draw_no_tree(app: &App, r: Rect, buf: &mut Buffer) {
    let (lines, title): (Vec<Line>, String) = match (app.trace.pixel, app.trace.too_large) {
        (Some((x, y)), Some(depth)) => (
            strings::tree_too_large_pane(MAX_TREE_NODES, depth)
                .into_iter()
                .enumerate()
                .map(|(i, l)| {
                    if i == 0 {
                        Line::styled(l, app.theme.warn())
                    } else {
                        Line::raw(l)
                    }
                })
                .collect(),
            format!(" {} of {x},{y} ", strings::TREE),
        ),
        (Some((x, y)), None) if app.trace.pending => (
            vec![Line::raw(strings::tracing_pixel(x, y))],
            format!(" {} of {x},{y} ", strings::TREE),
        ),
        _ => (
            strings::NO_TREE.iter().map(|s| Line::raw(*s)).collect(),
            format!(" {} ", strings::TREE),
        ),
    };
    let mut title = title;
    if app.trace.pending && app.trace.too_large.is_some() {
        title.push_str(&format!("· {} ", strings::TRACING));
    }
    Paragraph::new(lines)
        .wrap(Wrap { trim: true })
        .block(block(app, title))
        .render(r, buf);
}

/// Draws the tree pane; returns its inside and the first line shown, when there is a tree.
fn draw_tree(app: &App, r: Rect, buf: &mut Buffer) -> Option<(Rect, usize)> {
    let Some(t) = &app.traced else {
        draw_no_tree(app, r, buf);
        return None;
    };
    let mut title = format!(" {} of {},{} ", strings::TREE, t.tree.x, t.tree.y);
    if !t.tree.settings.opts.mistakes.is_empty() {
        title.push_str(&format!("· {} ", strings::WRONG));
    }
    if app.trace.pending {
        title.push_str(&format!("· {} ", strings::TRACING));
    } else if (t.tree.x, t.tree.y) != app.cursor {
        title.push_str(&format!(
            "· {} ",
            strings::cursor_moved(app.cursor.0, app.cursor.1)
        ));
    }
    let counts = kind_counts(app, r.width.saturating_sub(4) as usize);
    let b = block(app, title).title_bottom(Line::from(counts).right_aligned());
    let inner_r = inner(r);
    b.render(r, buf);
    let n = t.tree.nodes.len();
    let offset = tree_offset(t.step, n, inner_r.height as usize);
    let width = inner_r.width as usize;
    let depths: Vec<usize> = (0..n).map(|i| tree_depth(&t.tree.nodes, i)).collect();
    let unit = indent_unit(depths.iter().copied().max().unwrap_or(0), width);
    let lines: Vec<Line> = t
        .tree
        .nodes
        .iter()
        .enumerate()
        .skip(offset)
        .take(inner_r.height as usize)
        .map(|(i, node)| {
            let current = i == t.step;
            let marker = if current { "▶ " } else { "  " };
            let mut style = app.theme.kind(node.start.kind);
            if i > t.step {
                style = style.patch(app.theme.future());
            }
            let text = tree_line(
                marker,
                depths[i] * unit,
                &node.id,
                node.start.kind.name(),
                &detail::summary(&app.world, node),
                width,
            );
            if current {
                Line::styled(
                    format!("{text:<w$}", w = inner_r.width as usize),
                    app.theme.current(),
                )
            } else {
                Line::styled(text, style)
            }
        })
        .collect();
    Paragraph::new(lines).render(inner_r, buf);
    Some((inner_r, offset))
}

/// Columns of indentation per tree level: two, or one when a deep tree would spend more than a
/// quarter of the pane on it (the ids say the depth too).
pub fn indent_unit(max_depth: usize, width: usize) -> usize {
    if 2 * max_depth <= width / 4 { 2 } else { 1 }
}

/// One line of the tree pane: marker, indentation, id, then the kind and summary it is read for.
/// When the kind and the start of the summary (12 columns of it) would not fit `width`, the
/// indentation gives way first (to a quarter of the width), then the id keeps only its last
/// segments behind `…` (`0.R.T.R.L1` → `…R.L1`). A long summary alone is left for the pane to cut.
pub fn tree_line(
    marker: &str,
    indent: usize,
    id: &str,
    kind: &str,
    summary: &str,
    width: usize,
) -> String {
    let len = |s: &str| s.chars().count();
    let wanted = len(kind) + 1 + len(summary).min(12);
    let head = |indent: usize, id: &str| format!("{marker}{}{id} ", " ".repeat(indent));
    let line = |head: String| format!("{head}{kind} {summary}");
    if len(&head(indent, id)) + wanted <= width {
        return line(head(indent, id));
    }
    let indent = indent.min(width / 4);
    let segments: Vec<&str> = id.split('.').collect();
    let mut keep = segments.len();
    loop {
        let short = if keep == segments.len() {
            id.to_string()
        } else {
            format!("…{}", segments[segments.len() - keep..].join("."))
        };
        let h = head(indent, &short);
        if len(&h) + wanted <= width || keep <= 2 {
            return line(h);
        }
        keep -= 1;
    }
}

/// The term of the shading equation the lesson step points at ("diffuse"), when it names no
/// node of the tree.
fn look_term(app: &App) -> Option<&str> {
    let h = app.lesson.as_ref()?.current().highlight.as_deref()?;
    let t = app.traced.as_ref()?;
    t.tree.node(h).is_none().then_some(h)
}

/// Draws the node pane (its text wrapped: vectors do not fit narrow panes on one line), the
/// lesson's "Look at" term highlighted. Returns how far it scrolls and the wrapped row of that
/// term.
fn draw_detail(app: &App, r: Rect, buf: &mut Buffer) -> (u16, Option<u16>) {
    let Some(t) = &app.traced else {
        block(app, format!(" {} ", strings::DETAIL)).render(r, buf);
        return (0, None);
    };
    let mut lines = detail::lines(&app.world, &t.tree, t.step, &app.theme);
    let width = inner(r).width;
    let look_row = look_term(app)
        .and_then(|term| detail::find_term(&lines, term))
        .map(|k| {
            lines[k] = std::mem::take(&mut lines[k]).patch_style(app.theme.look());
            let before = Paragraph::new(lines[..k].to_vec()).wrap(Wrap { trim: false });
            before.line_count(width).min(u16::MAX as usize) as u16
        });
    let p = Paragraph::new(lines).wrap(Wrap { trim: false });
    let node = &t.tree.nodes[t.step];
    let mut title = format!(" {} {} ", strings::DETAIL, node.id);
    if !t.tree.settings.opts.mistakes.is_empty() {
        title.push_str(&format!("· {} ", strings::WRONG));
    }
    let b = block(app, title);
    let total = p.line_count(width);
    let max = total
        .saturating_sub(inner(r).height as usize)
        .min(u16::MAX as usize) as u16;
    let scroll = app.detail_scroll.min(max);
    let b = if total > inner(r).height as usize {
        b.title_bottom(
            Line::from(format!(" {}/{} PgDn/PgUp ", scroll as usize + 1, total)).right_aligned(),
        )
    } else {
        b
    };
    p.block(b).scroll((scroll, 0)).render(r, buf);
    (max, look_row.map(|row| row.min(max)))
}

fn draw_diagram(app: &App, r: Rect, buf: &mut Buffer) {
    if let Some(projection) = app.scene.projection {
        let f = app.scene.framing;
        let mut title = format!(" {}: {} ", strings::SCENE, projection.title());
        if f.zoom != 1.0 || f.pan != glam::DVec2::ZERO {
            title.push_str(&format!(
                "· zoom {} ",
                detail::num((f.zoom * 100.0).round() / 100.0)
            ));
        }
        let b = block(app, title).title_bottom(Line::from(strings::SCENE_LEGEND).right_aligned());
        let inner_r = inner(r);
        b.render(r, buf);
        SceneView {
            world: &app.world,
            tree: app.traced.as_ref().map(|t| &*t.tree),
            selected: app.traced.as_ref().map_or(usize::MAX, |t| t.step),
            projection,
            framing: f,
            braille: app.scene.braille,
            theme: app.theme,
        }
        .render(inner_r, buf);
        return;
    }
    let Some(t) = &app.traced else {
        let text = if app.trace.too_large.is_some() {
            strings::NO_DIAGRAM_TOO_LARGE
        } else {
            strings::NO_DIAGRAM
        };
        Paragraph::new(text)
            .block(block(app, format!(" {} ", strings::DIAGRAM)))
            .render(r, buf);
        return;
    };
    let node = &t.tree.nodes[t.step];
    let b = block(app, format!(" {} {} ", strings::DIAGRAM, node.id));
    let inner_r = inner(r);
    b.render(r, buf);
    match diagram::for_node(&t.tree, t.step) {
        Ok(d) => DiagramView {
            diagram: &d,
            theme: app.theme,
        }
        .render(inner_r, buf),
        Err(msg) => Paragraph::new(msg)
            .wrap(Wrap { trim: true })
            .render(inner_r, buf),
    }
}

fn draw_summary(app: &App, r: Rect, buf: &mut Buffer) {
    let Some(t) = &app.traced else {
        let (x, y) = app.cursor;
        let text = if app.trace.too_large.is_some() {
            strings::TREE_TOO_LARGE_SHORT.to_string()
        } else {
            format!("Enter traces pixel {x},{y}")
        };
        Paragraph::new(text)
            .block(block(app, format!(" {} ", strings::STEP)))
            .render(r, buf);
        return;
    };
    let node = &t.tree.nodes[t.step];
    let title = format!(" {} {}/{} ", strings::STEP, t.step + 1, t.tree.nodes.len());
    let what = if node.start.kind == RayKind::Shadow {
        "atten"
    } else {
        "color"
    };
    let lines = vec![
        Line::from(vec![
            Span::styled(
                format!("{} {}", node.id, node.start.kind.name()),
                app.theme.kind(node.start.kind),
            ),
            Span::raw(format!(" {}", detail::summary(&app.world, node))),
        ]),
        Line::raw(format!("{what} {}", detail::v3(node.color))),
        Line::raw(format!(
            "end {}",
            node.end.map_or("unfinished", |e| e.name())
        )),
    ];
    Paragraph::new(lines)
        .block(block(app, title))
        .render(r, buf);
}

/// The status bar: the pixel, then segments in priority order while they fit; the options in
/// words when there is room, as `s+ r+ f+ a+` otherwise. A message that does not fit after the
/// pixel has the bar to itself (cut to the width) until the next key clears it.
pub fn status_text(app: &App, width: usize) -> String {
    let (x, y) = app.cursor;
    let (i, j) = course_coords(app.height, x, y);
    let head = format!(" pixel {x},{y} (course {i},{j})");
    if let Some(m) = &app.message {
        let n = m.chars().count();
        if head.chars().count() + 3 + n > width {
            if n < width {
                return format!(" {m}");
            }
            let cut: String = m.chars().take(width.saturating_sub(2)).collect();
            return format!(" {cut}…");
        }
    }
    let o = &app.opts;
    let sign = |b: bool| if b { '+' } else { '-' };
    let long = format!(
        "shadows {} refl {} refr {} tshadows {}",
        on(o.shadows),
        on(o.reflections),
        on(o.refractions),
        on(o.transparent_shadows)
    );
    let short = format!(
        "s{} r{} f{} a{}",
        sign(o.shadows),
        sign(o.reflections),
        sign(o.refractions),
        sign(o.transparent_shadows)
    );
    let build = |toggles: &str| {
        let mut segments: Vec<String> = Vec::new();
        if let Some(m) = &app.message {
            segments.push(m.clone());
        }
        // First after a message, so it is the last to go on a narrow terminal.
        if !o.mistakes.is_empty() {
            segments.push(strings::wrong_on_purpose(&o.mistakes.names()));
        }
        segments.push(format!("depth {}", o.max_depth));
        segments.push(toggles.to_string());
        // Before the epsilon: it changes what clicks do.
        if !app.mouse_capture {
            segments.push("mouse off".into());
        }
        segments.push(format!("eps {}", eps_name(o.epsilon)));
        // Only when active: a branch below it is not traced, which changes the tree.
        if o.threshold > 0.0 {
            segments.push(format!("thresh {}", detail::num(o.threshold)));
        }
        if let Some(img) = &app.preview.image {
            let c = &img.counts;
            segments.push(format!(
                "{} rays {} ms",
                human(c.total()),
                img.elapsed.as_millis()
            ));
        }
        segments.push(app.theme.mode.label().to_string());
        segments
    };
    let join = |segments: Vec<String>| {
        let mut out = head.clone();
        for seg in segments {
            if out.chars().count() + 3 + seg.chars().count() <= width {
                out.push_str(" │ ");
                out.push_str(&seg);
            }
        }
        out
    };
    let full = build(&long);
    // The colour mode (last) may go; the rest decides whether the long form fits.
    let needed = head.chars().count()
        + full[..full.len() - 1]
            .iter()
            .map(|s| s.chars().count() + 3)
            .sum::<usize>();
    if needed <= width {
        join(full)
    } else {
        join(build(&short))
    }
}

/// The status bar while a prompt is open: its label, the text typed and a cursor, then why the
/// last Enter was refused, or the keys.
pub fn prompt_text(app: &App, width: usize) -> Option<String> {
    let p = app.prompt.as_ref()?;
    let label = match p.kind {
        PromptKind::Pixel => strings::PROMPT_PIXEL,
        PromptKind::ExportDir => strings::PROMPT_EXPORT,
    };
    let after = p.error.as_deref().unwrap_or(strings::PROMPT_KEYS);
    let head = format!(" {label}");
    // The end of a long path stays in view, next to the cursor.
    let room =
        width.saturating_sub(head.chars().count() + 4 + after.chars().count().min(width / 3));
    let n = p.text.chars().count();
    let shown: String = if n > room {
        let tail: String = p.text.chars().skip(n - room.saturating_sub(1)).collect();
        format!("…{tail}")
    } else {
        p.text.clone()
    };
    Some(format!("{head}{shown}█  {after}"))
}

fn draw_status(app: &App, r: Rect, buf: &mut Buffer) {
    let text =
        prompt_text(app, r.width as usize).unwrap_or_else(|| status_text(app, r.width as usize));
    buf.set_style(r, app.theme.status());
    buf.set_stringn(r.x, r.y, text, r.width as usize, app.theme.status());
}

/// The help overlay's box on a screen and its lines (more than the box shows when the screen is
/// small: they scroll), generated from the key map.
pub fn help_layout(app: &App, area: Rect) -> (Rect, Vec<Line<'static>>) {
    let mut entries: Vec<(String, &str)> = Vec::new();
    for b in keys::bindings(app.lesson.is_some()) {
        if app.follow_key && b.action == Action::ToggleRefractions {
            // A served student's `f` follows; refraction moved to Shift+F.
            entries.push(("F".into(), b.help));
            entries.push(("f".into(), strings::FOLLOW_HELP));
        } else {
            entries.push((keys::keys_label(b), b.help));
        }
    }
    let key_w = entries
        .iter()
        .map(|(k, _)| k.chars().count())
        .max()
        .unwrap_or(0);
    let entry_w = entries
        .iter()
        .map(|(_, h)| key_w + 2 + h.chars().count())
        .max()
        .unwrap_or(0);
    let avail_w = area.width.saturating_sub(2) as usize;
    let columns = if 2 * entry_w + 3 <= avail_w { 2 } else { 1 };
    let rows = entries.len().div_ceil(columns);
    let w = (columns * entry_w + (columns - 1) * 3 + 2).min(area.width as usize) as u16;
    let h = (rows + 4).min(area.height as usize) as u16;
    let r = Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    );
    let mut lines: Vec<Line<'static>> = (0..rows)
        .map(|row| {
            let mut spans = Vec::new();
            for col in 0..columns {
                if let Some((k, help)) = entries.get(col * rows + row) {
                    if col > 0 {
                        spans.push(Span::raw("   "));
                    }
                    spans.push(Span::styled(format!("{k:<key_w$}  "), app.theme.label()));
                    spans.push(Span::raw(format!("{help:<w$}", w = entry_w - key_w - 2)));
                }
            }
            Line::from(spans)
        })
        .collect();
    lines.push(Line::raw(""));
    lines.push(Line::styled(strings::HELP_FOOTER, Style::new()).centered());
    (r, lines)
}

fn draw_help(app: &App, (r, lines): (Rect, Vec<Line<'static>>), buf: &mut Buffer) {
    let mut b = block(app, format!(" {} ", strings::HELP));
    let total = lines.len();
    let max = total.saturating_sub(inner(r).height as usize) as u16;
    let scroll = app.help_scroll.min(max);
    if total > inner(r).height as usize {
        b = b.title_bottom(
            Line::from(format!(" {}/{} ↓/↑ ", scroll as usize + 1, total)).right_aligned(),
        );
    }
    Clear.render(r, buf);
    Paragraph::new(lines)
        .block(b)
        .scroll((scroll, 0))
        .render(r, buf);
}

/// The lesson pane's lines, wrapped to `width`: the lesson title, the step text, what to look
/// at, the question and (once revealed) the answer.
/// Without `title` the lesson's title is left to the pane's border (small layout).
pub fn lesson_lines(app: &App, width: usize, title: bool) -> Vec<Line<'static>> {
    let Some(ls) = &app.lesson else {
        return Vec::new();
    };
    let step = ls.current();
    let mut lines: Vec<Line<'static>> = Vec::new();
    if title {
        lines.extend(
            wrap(&ls.lesson.title, width)
                .into_iter()
                .map(|l| Line::styled(l, app.theme.title())),
        );
        lines.push(Line::raw(""));
    }
    lines.extend(paragraphs(&step.text, width).into_iter().map(Line::raw));
    if let Some(h) = &step.highlight {
        let is_node = app
            .traced
            .as_ref()
            .is_some_and(|t| t.tree.node(h).is_some());
        lines.push(Line::raw(""));
        lines.extend(
            wrap(&strings::look_at(h, is_node), width)
                .into_iter()
                .map(|l| Line::styled(l, app.theme.label())),
        );
    }
    // Settings the status bar does not show: beyond the course, or wrong on purpose.
    let o = ls.lesson.options(step);
    let mut extra = Vec::new();
    if o.fresnel != raystep::trace::Fresnel::Off {
        extra.push(format!("Fresnel {}", o.fresnel.name()));
    }
    if o.beer {
        extra.push("Beer's law".to_string());
    }
    if !extra.is_empty() {
        lines.push(Line::raw(""));
        let text = format!("{}{}", strings::ALSO_ON, extra.join(", "));
        lines.extend(wrap(&text, width).into_iter().map(Line::raw));
    }
    if !o.mistakes.is_empty() {
        lines.push(Line::raw(""));
        let (names, key) = (o.mistakes.names(), key_label(Action::ToggleMistakes));
        let (text, style) = if app.opts.mistakes.is_empty() {
            (strings::lesson_right(&names, &key), app.theme.label())
        } else {
            (strings::lesson_wrong(&names, &key), app.theme.warn())
        };
        lines.extend(
            wrap(&text, width)
                .into_iter()
                .map(|l| Line::styled(l, style)),
        );
    }
    let checked = raystep::lesson::visual_claims(step);
    if !checked.is_empty() {
        lines.push(Line::raw(""));
        for c in checked {
            lines.extend(
                wrap(&format!("{}{c}", strings::CHECKED), width)
                    .into_iter()
                    .map(Line::raw),
            );
        }
    }
    if let Some(q) = &step.question {
        lines.push(Line::raw(""));
        let q = format!("{}{}", strings::QUESTION, q.trim());
        lines.extend(
            wrap(&q, width)
                .into_iter()
                .map(|l| Line::styled(l, app.theme.label())),
        );
        let a = match (&step.answer, ls.revealed) {
            (Some(a), true) => format!("{}{}", strings::ANSWER, a.trim()),
            (None, true) => format!("{}-", strings::ANSWER),
            (_, false) => strings::answer_hidden(&key_label(Action::RevealAnswer)),
        };
        lines.extend(wrap(&a, width).into_iter().map(Line::raw));
    }
    lines
}

/// The first key bound to `action`, as the help shows it.
fn key_label(action: Action) -> String {
    BINDINGS
        .iter()
        .find(|b| b.action == action)
        .and_then(|b| b.keys.first())
        .map_or_else(String::new, |k| k.label())
}

/// Draws the lesson pane; returns how many lines it has and how many rows it shows.
fn draw_lesson(app: &App, r: Rect, compact: bool, buf: &mut Buffer) -> (usize, usize) {
    let Some(ls) = &app.lesson else {
        return (0, 0);
    };
    let inner_r = inner(r);
    let mut title = strings::lesson_title(ls.step + 1, ls.lesson.steps.len());
    if compact {
        // The lesson's title on the border: one row of text more for the step.
        title = fit_title(
            &format!("{title}: {}", ls.lesson.title),
            r.width.saturating_sub(4) as usize,
        );
    }
    let title = format!(" {title} ");
    let lines = lesson_lines(app, inner_r.width as usize, !compact);
    let total = lines.len();
    let shown = inner_r.height as usize;
    let scroll = ls.scroll.min(total.saturating_sub(shown) as u16);
    let mut b = block(app, title);
    if compact {
        b = b.title_bottom(Line::from(strings::LESSON_TAB).left_aligned());
    }
    if total > shown {
        b = b.title_bottom(
            Line::from(format!(" {}/{} PgDn/PgUp ", scroll as usize + 1, total)).right_aligned(),
        );
    }
    Paragraph::new(lines)
        .block(b)
        .scroll((scroll, 0))
        .render(r, buf);
    (total, shown)
}

/// `s` cut to `width` characters, with an ellipsis when cut.
fn fit_title(s: &str, width: usize) -> String {
    if s.chars().count() <= width {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(width.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}
