//! Helpers shared by the library's integration tests.

use std::path::{Path, PathBuf};

/// Every `.ray` file under `dir`, recursively, appended to `out` (nothing for a missing folder).
pub fn ray_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            ray_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "ray") {
            out.push(p);
        }
    }
}
