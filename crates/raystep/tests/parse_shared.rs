//! Reads the shared sample scenes (`../shared/reference` and `../shared/corpus` beside the
//! repository) when they are present, and checks the verdicts of `corpus/INDEX.tsv`. Skipped with a
//! note when the folder is absent. The scene files are read in place, never copied.

use crate::helpers::ray_files;
use std::path::{Path, PathBuf};

use raystep::parse::load_scene;

fn shared_dir() -> Option<PathBuf> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("../shared");
    if dir.join("reference").is_dir() {
        Some(dir)
    } else {
        None
    }
}

#[test]
fn every_reference_scene_parses() {
    let Some(shared) = shared_dir() else {
        println!("note: ../shared/reference not found; skipping the shared-scene test");
        return;
    };
    let mut files = Vec::new();
    ray_files(&shared.join("reference"), &mut files);
    files.sort();
    assert!(
        files.len() >= 27,
        "expected at least 27 reference scenes, found {}",
        files.len()
    );
    let mut failures = Vec::new();
    for f in &files {
        match load_scene(f) {
            Ok(scene) => assert!(
                !scene.objects.is_empty() || !scene.lights.is_empty(),
                "{} parsed to an empty scene",
                f.display()
            ),
            Err(e) => failures.push(e.to_string()),
        }
    }
    assert!(
        failures.is_empty(),
        "reference scenes failed:\n{}",
        failures.join("\n")
    );
}

#[test]
fn corpus_verdicts_match_the_index() {
    let Some(shared) = shared_dir() else {
        println!("note: ../shared/corpus not found; skipping the corpus test");
        return;
    };
    let corpus = shared.join("corpus");
    let Ok(index) = std::fs::read_to_string(corpus.join("INDEX.tsv")) else {
        println!("note: corpus/INDEX.tsv not found; skipping");
        return;
    };
    let mut checked = 0;
    let mut failures = Vec::new();
    for line in index.lines().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (Some(file), Some(expected)) = (cols.first(), cols.last()) else {
            continue;
        };
        if cols.len() < 2 {
            continue;
        }
        let result = load_scene(&corpus.join(file));
        checked += 1;
        if let Some(kws) = expected.strip_prefix("extension:") {
            let kws: Vec<&str> = kws.split_whitespace().collect();
            // raystep supports `objfile` (docs/extensions.md): the corpus does not ship the OBJ
            // files, so such a scene must fail on the missing model, at the keyword.
            if kws == ["objfile"] {
                match result {
                    Ok(_) => {
                        failures.push(format!("{file}: parsed although its OBJ file is missing"))
                    }
                    Err(e) if e.to_string().contains("cannot load OBJ file") => {}
                    Err(e) => {
                        failures.push(format!("{file}: wrong error for a missing OBJ file: {e}"))
                    }
                }
                continue;
            }
            match result {
                Ok(_) => failures.push(format!("{file}: parsed, but uses extensions {kws:?}")),
                Err(e) => {
                    let msg = e.to_string();
                    if !msg.contains("unsupported extension")
                        || !kws.iter().any(|k| msg.contains(&format!("'{k}'")))
                    {
                        failures.push(format!("{file}: wrong error for extensions {kws:?}: {msg}"));
                    }
                }
            }
        } else if let Some(missing) = expected.split("texture file not included:").nth(1) {
            let names: Vec<&str> = missing.split(',').map(str::trim).collect();
            match result {
                Ok(_) => failures.push(format!(
                    "{file}: parsed although texture {names:?} is missing"
                )),
                Err(e) => {
                    let msg = e.to_string();
                    if !names.iter().any(|n| msg.contains(n))
                        || !msg.contains("cannot load texture")
                    {
                        failures.push(format!(
                            "{file}: error does not name the texture {names:?}: {msg}"
                        ));
                    }
                }
            }
        } else if expected.starts_with("parses") {
            if let Err(e) = result {
                failures.push(format!("{file}: should parse: {e}"));
            }
        } else {
            failures.push(format!("{file}: unknown verdict '{expected}'"));
        }
    }
    assert!(checked > 0, "INDEX.tsv lists no scenes");
    assert!(
        failures.is_empty(),
        "corpus mismatches:\n{}",
        failures.join("\n")
    );
}
