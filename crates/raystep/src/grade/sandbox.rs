//! Keeping a student's program to its own directory with Landlock, the Linux security module an
//! unprivileged process can use to restrict itself (and, through `exec`, the program it becomes).
//!
//! `raystep grade` does not confine itself: it starts `raystep` again as a small launcher
//! (`raystep __grade-sandbox`), which calls [`confine_writes`] and then replaces itself with the
//! student's program. So no code runs between `fork` and `exec` (no `pre_exec`, no `unsafe`), and
//! what is confined is exactly the student's program and everything it starts.
//!
//! The rules: read and execute everywhere; create, write, remove, rename and truncate only under
//! the run's own directory (plus writing `/dev/null`). With Landlock ABI 6 or later the program
//! also cannot send signals to processes outside the sandbox (it cannot kill the grader) nor reach
//! abstract Unix sockets outside it. Reading stays open: a tracer has to read the scene, its
//! textures and its own libraries, and reading a reference image is not a way to change it.
//! Network access is not restricted.
//!
//! [`probe`] checks that the rules hold on this kernel by trying them: a file in the allowed
//! directory must be writable and one beside it must not be.

use std::path::Path;

/// How far the rules were enforced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Confinement {
    /// Every rule is enforced.
    Full,
    /// Landlock is there but lacks some of the rights asked for (an older kernel); the file
    /// rules it knows are enforced.
    Partial,
    /// Not confined: the reason (no Landlock in this kernel, or not on Linux).
    None(String),
}

/// Restricts this process (and whatever it executes) to writing under `dir` only.
#[cfg(target_os = "linux")]
pub fn confine_writes(dir: &Path) -> Result<Confinement, String> {
    use landlock::{
        ABI, Access, AccessFs, LandlockStatus, PathBeneath, PathFd, Ruleset, RulesetAttr,
        RulesetCreatedAttr, RulesetStatus, Scope,
    };
    let abi = ABI::V6;
    let fail = |what: &str, e: &dyn std::fmt::Display| format!("{what}: {e}");
    let status = Ruleset::default()
        .handle_access(AccessFs::from_all(abi))
        .map_err(|e| fail("cannot set up Landlock", &e))?
        .scope(Scope::from_all(abi))
        .map_err(|e| fail("cannot set up Landlock", &e))?
        .create()
        .map_err(|e| fail("cannot create a Landlock ruleset", &e))?
        .add_rule(PathBeneath::new(
            PathFd::new("/").map_err(|e| fail("cannot open /", &e))?,
            AccessFs::from_read(abi),
        ))
        .map_err(|e| fail("cannot allow reading", &e))?
        .add_rule(PathBeneath::new(
            PathFd::new(dir).map_err(|e| fail("cannot open the run's directory", &e))?,
            AccessFs::from_all(abi),
        ))
        .map_err(|e| fail("cannot allow writing in the run's directory", &e))?
        .add_rule(PathBeneath::new(
            PathFd::new("/dev/null").map_err(|e| fail("cannot open /dev/null", &e))?,
            AccessFs::from_file(abi),
        ))
        .map_err(|e| fail("cannot allow /dev/null", &e))?
        .restrict_self()
        .map_err(|e| fail("cannot enforce the Landlock rules", &e))?;
    Ok(match status.ruleset {
        RulesetStatus::FullyEnforced => Confinement::Full,
        RulesetStatus::PartiallyEnforced => Confinement::Partial,
        RulesetStatus::NotEnforced => Confinement::None(match status.landlock {
            LandlockStatus::NotEnabled => "Landlock is built into this kernel but not enabled (add landlock to the lsm= boot parameter)".into(),
            LandlockStatus::NotImplemented => "this kernel has no Landlock (Linux 5.13 or later with CONFIG_SECURITY_LANDLOCK)".into(),
            _ => "Landlock did not enforce the rules".into(),
        }),
    })
}

/// Not on Linux: nothing can be confined.
#[cfg(not(target_os = "linux"))]
pub fn confine_writes(_dir: &Path) -> Result<Confinement, String> {
    Ok(Confinement::None("Landlock is a Linux feature".into()))
}

/// Confines this process to writing under `scratch/inside` and checks that it holds: a file can
/// be written there and not beside it. `scratch` must be an empty directory. Ends with the process
/// confined, so it is for a process that exits afterwards (the launcher's `--probe`).
pub fn probe(scratch: &Path) -> Result<Confinement, String> {
    let inside = scratch.join("inside");
    std::fs::create_dir(&inside).map_err(|e| format!("cannot create a directory: {e}"))?;
    let c = confine_writes(&inside)?;
    if let Confinement::None(_) = c {
        return Ok(c);
    }
    std::fs::write(inside.join("allowed"), b"x")
        .map_err(|e| format!("confined too far: cannot write in the allowed directory: {e}"))?;
    match std::fs::write(scratch.join("forbidden"), b"x") {
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => Ok(c),
        Err(e) => Err(format!(
            "writing outside the allowed directory failed, but not as refused: {e}"
        )),
        Ok(()) => Err(
            "Landlock said the rules are enforced, yet a file outside the allowed directory was written"
                .into(),
        ),
    }
}
