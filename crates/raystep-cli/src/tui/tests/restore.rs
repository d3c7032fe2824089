//! Restoring the terminal.

#[test]
fn restoring_leaves_the_alternate_screen_turns_mouse_reporting_off_and_shows_the_cursor() {
    let mut out = Vec::new();
    crate::tui::term::restore_screen(&mut out);
    let s = String::from_utf8(out).unwrap();
    // xterm's sequences, written out by hand: 1049 the alternate screen, 1000/1002/1003 mouse
    // reporting (1006, 1015 its encodings), 25 the cursor; `l` resets, `h` sets.
    let at = |seq: &str| s.find(seq).unwrap_or_else(|| panic!("no {seq:?} in {s:?}"));
    let leave = at("\x1b[?1049l");
    for m in ["\x1b[?1000l", "\x1b[?1002l", "\x1b[?1003l", "\x1b[?1006l"] {
        at(m);
    }
    let show = s.rfind("\x1b[?25h").expect("the cursor is shown");
    assert!(
        leave < show,
        "the cursor is shown on the main screen: {s:?}"
    );
}

#[test]
fn a_panic_restores_the_terminal_before_its_message() {
    const CHILD: &str = "RAYSTEP_TEST_PANIC_CHILD";
    if std::env::var_os(CHILD).is_some() {
        crate::tui::term::install_panic_hook();
        panic!("the stepper panicked");
    }
    // Run this test again in a child process that panics, its stdout and stderr into one file so
    // that their order is kept.
    let dir = std::env::temp_dir().join(format!("raystep-panic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("out");
    let f = std::fs::File::create(&log).unwrap();
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "tui::tests::restore::a_panic_restores_the_terminal_before_its_message",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD, "1")
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .status()
        .unwrap();
    assert!(!status.success());
    let s = String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned();
    std::fs::remove_dir_all(&dir).ok();
    let message = s.find("the stepper panicked").expect("the panic message");
    for seq in ["\x1b[?1049l", "\x1b[?1000l", "\x1b[?25h"] {
        let at = s.find(seq).unwrap_or_else(|| panic!("no {seq:?} in {s:?}"));
        assert!(at < message, "{seq:?} after the message: {s:?}");
    }
}
