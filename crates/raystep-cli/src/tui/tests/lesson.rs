//! Lesson mode: steps set the pixel, the options and the selected node; the lesson pane.

use super::*;

/// The stepper as `raystep lesson NAME` opens it, at a terminal size, renders settled.
pub(super) fn lesson_app(name: &str, size: (u16, u16)) -> App {
    let l = raystep::lesson::find(name).expect("lesson exists");
    let world = raystep::lesson::load_world(&l).expect("lesson scene loads");
    let first = &l.steps[0];
    let config = crate::tui::StepConfig {
        scene_label: format!("{} (lesson)", world.scene.name),
        world,
        pixel: Some(l.pixel(first)),
        width: l.width,
        opts: l.options(first),
        display: crate::tui::Display {
            color: ColorChoice::Truecolor,
            ..Default::default()
        },
        lesson: Some(l),
    };
    let mut a = crate::tui::app_for(config, |_| None);
    update(&mut a, Msg::Resize(size.0, size.1));
    redraw(&mut a);
    settle(&mut a);
    a
}

fn lesson_step(a: &App) -> usize {
    a.lesson.as_ref().expect("lesson mode").step
}

fn traced_pixel(a: &App) -> (u32, u32) {
    let t = a.traced.as_ref().expect("traced");
    (t.tree.x, t.tree.y)
}

fn lesson_text(a: &App) -> String {
    ui::lesson_lines(a, 200, true)
        .iter()
        .map(|l| l.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn lesson_steps_set_the_pixel_the_toggles_and_the_selected_node() {
    let mut a = lesson_app("shadows", (80, 24));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(a.side, Side::Lesson);
    assert_eq!(traced_pixel(&a), l.pixel(&l.steps[0]));
    assert_eq!(a.cursor, l.pixel(&l.steps[0]));
    assert_eq!(current_id(&a), "0.L1", "step 1 highlights its shadow ray");
    assert!(a.opts.transparent_shadows);

    // Step 2: another pixel, same options (no new render), the highlighted node selected.
    type_keys(&mut a, "N");
    assert_eq!(lesson_step(&a), 1);
    assert_eq!(traced_pixel(&a), (123, 75));
    assert_eq!(a.cursor, (123, 75));
    assert_eq!(current_id(&a), "0.L1");
    assert!(settle(&mut a).is_empty(), "same options: no re-render");

    // Step 3: transparent shadows off, as the `a` toggle would: a render and a re-trace.
    type_keys(&mut a, ">");
    assert_eq!(lesson_step(&a), 2);
    assert!(!a.opts.transparent_shadows);
    assert_eq!(a.opts, l.options(&l.steps[2]));
    let effects = settle(&mut a);
    assert!(
        effects.iter().any(
            |e| matches!(e, Effect::Render { settings, .. } if !settings.opts.transparent_shadows)
        ),
        "{effects:?}"
    );
    assert_eq!(current_id(&a), "0.L1");

    // Back: the settings of step 2 again.
    type_keys(&mut a, "P");
    assert_eq!(lesson_step(&a), 1);
    assert!(a.opts.transparent_shadows);
    type_keys(&mut a, "<");
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(traced_pixel(&a), l.pixel(&l.steps[0]));
}

#[test]
fn lesson_depth_settings_retrace_and_select_the_deep_node() {
    let mut a = lesson_app("terminating", (120, 40));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    assert_eq!(a.opts.max_depth, 1);
    assert_eq!(current_id(&a), "0.R");
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, 2);
    assert_eq!(current_id(&a), "0.R.R");
    let t = a.traced.as_ref().unwrap();
    assert_eq!(
        raystep::tree::to_text(&a.world, &t.tree),
        raystep::tree::to_text(&a.world, &l.trace_step(&a.world, &l.steps[1])),
        "the stepper's tree is the one the lesson's claims are checked on"
    );
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, l.depth);
    assert_eq!(current_id(&a), "0.R.R.R");
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, 5);
    assert_eq!(current_id(&a), "0.R.R.R.R");
    type_keys(&mut a, "N");
    assert_eq!((a.opts.max_depth, a.opts.threshold), (10, 0.8));
    assert_eq!(current_id(&a), "0.R.R");
    type_keys(&mut a, "P");
    assert_eq!(a.opts.max_depth, 5);
    assert_eq!(a.opts.threshold, l.options(&l.steps[0]).threshold);
}

#[test]
fn lesson_answer_is_hidden_until_revealed() {
    let mut a = lesson_app("tir", (80, 24));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    let (q, ans) = (
        l.steps[1].question.clone().unwrap(),
        l.steps[1].answer.clone().unwrap(),
    );
    assert!(l.steps[0].question.is_none());
    type_keys(&mut a, "A");
    assert_eq!(a.message.as_deref(), Some(crate::tui::strings::NO_QUESTION));
    type_keys(&mut a, "N");
    assert_eq!(current_id(&a), "0.T");
    let text = lesson_text(&a);
    assert!(text.contains(q.trim()), "{text}");
    assert!(!text.contains(ans.trim()), "{text}");
    assert!(text.contains("press A for the answer"), "{text}");
    type_keys(&mut a, "A");
    let text = lesson_text(&a);
    assert!(text.contains(ans.trim()), "{text}");
    let pane = screen(&a);
    let first_words: String = ans.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
    assert!(
        pane.contains(&first_words),
        "revealing scrolls the answer into view:\n{pane}"
    );
    type_keys(&mut a, "A");
    assert!(!lesson_text(&a).contains(ans.trim()), "A hides it again");
    type_keys(&mut a, "A");
    // A new step starts hidden, and so does coming back.
    type_keys(&mut a, "NP");
    assert_eq!(lesson_step(&a), 1);
    assert!(!lesson_text(&a).contains(ans.trim()));
}

#[test]
fn lesson_stepping_stops_at_the_first_and_last_step() {
    let mut a = lesson_app("tir", (80, 24));
    let n = a.lesson.as_ref().unwrap().lesson.steps.len();
    type_keys(&mut a, "P");
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(
        a.message.as_deref(),
        Some(crate::tui::strings::LESSON_FIRST)
    );
    for _ in 0..n + 3 {
        type_keys(&mut a, "N");
    }
    assert_eq!(lesson_step(&a), n - 1);
    assert_eq!(a.message.as_deref(), Some(crate::tui::strings::LESSON_LAST));
    assert_eq!(current_id(&a), "0.T", "the last step's node stays selected");
    // The ordinary stepper keys still work inside a lesson.
    press(&mut a, KeyCode::Home);
    assert_eq!(current_id(&a), "0");
}

#[test]
fn lesson_keys_exist_only_in_lesson_mode() {
    let mut plain = app();
    let before = plain.cursor;
    assert!(!update(
        &mut plain,
        key_event(KeyCode::Char('N'), KeyModifiers::SHIFT)
    ));
    assert!(!update(
        &mut plain,
        key_event(KeyCode::Char('A'), KeyModifiers::SHIFT)
    ));
    assert_eq!(plain.cursor, before);
    assert!(!keys::hint_line(200, false).contains("lesson"));
    let hint = keys::hint_line(200, true);
    assert!(
        hint.contains("N/P lesson") && hint.contains("A answer"),
        "{hint}"
    );

    let mut a = lesson_app("tir", (80, 24));
    assert!(screen(&a).contains("N/P lesson"));
    type_keys(&mut a, "?");
    let s = screen(&a);
    for b in BINDINGS.iter().filter(|b| b.lesson) {
        assert!(s.contains(b.help), "lesson help lists '{}'", b.help);
    }
}

#[test]
fn tab_cycles_lesson_detail_diagram_in_the_small_layout() {
    let mut a = lesson_app("tir", (80, 24));
    let p = panes(&a);
    assert!(p.lesson.is_some() && p.detail.is_none() && p.diagram.is_none());
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Detail);
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Diagram);
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Lesson);
    update(&mut a, Msg::Resize(120, 40));
    redraw(&mut a);
    let p = panes(&a);
    assert!(p.lesson.is_some() && p.detail.is_some() && p.diagram.is_some());
}

#[test]
fn lesson_mode_draws_at_every_size() {
    let mut a = lesson_app("acne", (60, 16));
    for (w, h) in [
        (60, 16),
        (79, 23),
        (80, 24),
        (110, 32),
        (120, 40),
        (300, 100),
    ] {
        update(&mut a, Msg::Resize(w, h));
        redraw(&mut a);
        settle(&mut a);
        let s = screen(&a);
        assert!(s.contains("Lesson · step"), "{w}x{h}:\n{s}");
        type_keys(&mut a, "?");
        let _ = screen(&a);
        type_keys(&mut a, "?NA\t");
        let _ = screen(&a);
        press(&mut a, KeyCode::PageDown);
        let _ = screen(&a);
        type_keys(&mut a, "\t\tP");
    }
}

#[test]
fn pgdn_scrolls_the_lesson_pane_in_the_small_layout() {
    // At the smallest size the stepper draws, a step's text no longer fits.
    let mut a = lesson_app("tir", (60, 16));
    press(&mut a, KeyCode::PageDown);
    let s = a.lesson.as_ref().unwrap().scroll;
    assert!(s > 0, "the first step's text is longer than the pane");
    for _ in 0..50 {
        press(&mut a, KeyCode::PageDown);
    }
    let max = a.lesson.as_ref().unwrap().scroll;
    let inner = inner(panes(&a).lesson.unwrap());
    let n = ui::lesson_lines(&a, inner.width as usize, false).len();
    assert_eq!(
        max as usize,
        n - inner.height as usize,
        "clamped at the end"
    );
    assert_eq!(a.detail_scroll, 0);
    type_keys(&mut a, "N");
    assert_eq!(
        a.lesson.as_ref().unwrap().scroll,
        0,
        "a new step starts at the top"
    );
}

#[test]
fn a_step_pointing_at_a_term_selects_the_primary_ray_again() {
    // The shading lesson: step 3 points at the term f_dist (node 0's); the student steps on to
    // the shadow ray 0.L1; back on step 2 ("Look at: diffuse") the selection returns to node 0,
    // whose detail has the diffuse term.
    let mut a = lesson_app("shading-equation", (80, 24));
    type_keys(&mut a, "NN");
    assert_eq!(current_id(&a), "0");
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.L1");
    type_keys(&mut a, "P");
    assert_eq!(lesson_step(&a), 1);
    assert_eq!(current_id(&a), "0");
}

#[test]
fn look_at_a_term_scrolls_the_node_pane_to_it_and_highlights_it() {
    let mut a = lesson_app("shading-equation", (120, 40));
    type_keys(&mut a, "N");
    let term = "diffuse";
    assert_eq!(
        a.lesson.as_ref().unwrap().current().highlight.as_deref(),
        Some(term)
    );
    let p = panes(&a);
    let detail = inner(p.detail.unwrap());
    assert!(a.detail_scroll > 0, "scrolled down to the light's terms");
    // The line is on screen, underlined.
    let mut buf = Buffer::empty(Rect::new(0, 0, 120, 40));
    ui::draw(&a, buf.area, &mut buf);
    let row = (detail.y..detail.bottom()).find(|&y| {
        (detail.x..detail.right())
            .map(|x| buf[(x, y)].symbol().to_string())
            .collect::<String>()
            .starts_with(term)
    });
    let row = row.expect("the diffuse line is in the node pane");
    assert!(
        buf[(detail.x, row)]
            .modifier
            .contains(ratatui::style::Modifier::UNDERLINED)
    );
}

#[test]
fn every_step_reads_whole_at_80x24_and_120x40() {
    // The student reads the step, not a scroll bar: every step of every lesson, its question
    // included (answer hidden), fits its pane at the target sizes.
    let mut over = Vec::new();
    for n in 0..raystep::lesson::all().expect("lessons parse").len() {
        for size in [(80, 24), (120, 40)] {
            let mut a = lesson_app(&(n + 1).to_string(), size);
            let steps = a.lesson.as_ref().unwrap().lesson.steps.len();
            for k in 0..steps {
                redraw(&mut a);
                let (total, shown) = a.view.lesson_extent.expect("lesson pane drawn");
                if total > shown {
                    over.push(format!(
                        "lesson {} step {} at {size:?}: {total} lines in {shown} rows",
                        n + 1,
                        k + 1
                    ));
                }
                type_keys(&mut a, "N");
            }
        }
    }
    assert!(over.is_empty(), "{}", over.join("\n"));
}

#[test]
fn w_shows_the_right_picture_beside_the_wrong_one() {
    let mut a = lesson_app("shadows", (80, 24));
    type_keys(&mut a, "W");
    assert_eq!(a.message.as_deref(), Some(crate::tui::strings::NO_MISTAKE));
    assert!(a.opts.mistakes.is_empty());
    type_keys(&mut a, "NNN");
    settle(&mut a);
    let wrong = a.opts.mistakes;
    assert!(!wrong.is_empty(), "step 4 makes its mistake");
    assert!(
        lesson_text(&a).contains("WRONG ON PURPOSE: no-glass-attenuation (W: the right picture)")
    );
    let shadow = |a: &App| a.traced.as_ref().unwrap().tree.node("0.L1").unwrap().color;
    let wrong_shadow = shadow(&a);

    type_keys(&mut a, "W");
    let effects = settle(&mut a);
    assert!(a.opts.mistakes.is_empty());
    assert!(
        effects.iter().any(
            |e| matches!(e, Effect::Render { settings, .. } if settings.opts.mistakes.is_empty())
        ),
        "the right picture is rendered: {effects:?}"
    );
    assert!(
        a.traced
            .as_ref()
            .unwrap()
            .tree
            .settings
            .opts
            .mistakes
            .is_empty()
    );
    // Through the glass the right shadow ray is filtered (kt x kt), the wrong one is not.
    assert!(
        shadow(&a).x < 0.75 && wrong_shadow.x == 1.0,
        "{:?} {:?}",
        shadow(&a),
        wrong_shadow
    );
    let text = lesson_text(&a);
    assert!(
        text.contains("Now the right algorithm, without no-glass-attenuation"),
        "{text}"
    );
    // Only the step's own text says WRONG now: not the tree, the status bar or the pane's line.
    assert_eq!(screen(&a).matches("WRONG").count(), 1, "{}", screen(&a));

    type_keys(&mut a, "W");
    settle(&mut a);
    assert_eq!(a.opts.mistakes, wrong, "W again: the mistake again");
    assert!(screen(&a).matches("WRONG").count() >= 3, "{}", screen(&a));
    // Another step starts from its own settings.
    type_keys(&mut a, "WP");
    assert!(a.opts.mistakes.is_empty());
    type_keys(&mut a, "N");
    assert_eq!(a.opts.mistakes, wrong);
}
