//! Runs the end-to-end stepper test `tests/tui_tmux.sh` on the binary cargo just built: the real
//! program in a real terminal (tmux). Skipped with a note when tmux is missing, unless `CI` is
//! set (CI installs tmux, so a missing one there is a failure).

use std::process::Command;

#[test]
fn stepper_end_to_end_in_tmux() {
    let have_tmux = Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_tmux {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but tmux is not installed"
        );
        eprintln!("skipped: tmux is not installed");
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/tui_tmux.sh");
    let out = Command::new("bash")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_raystep"))
        .output()
        .expect("bash runs");
    assert!(
        out.status.success(),
        "tui_tmux.sh failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
