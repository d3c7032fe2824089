//! Tests of the whole reader (lexer-level tests are in `lexer.rs`). Every expected position and
//! value below was worked out by hand; positions are 1-based `line:col`, and most test scenes put
//! the interesting text on line 2, after the header line.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec2, DVec3};

use super::desc::{Node, TopItem, TransformKind};
use super::*;
use crate::material::{ColorParam, Material, ScalarParam};
use crate::scene::{Light, Object, Shape};

const H: &str = "SBT-raytracer 1.0\n";

fn scene(body: &str) -> Scene {
    let src = format!("{H}{body}");
    parse_scene(&src, "t.ray", None).unwrap_or_else(|e| panic!("unexpected error: {e}"))
}

/// (line, col, message) of the error for `H + body`.
fn error(body: &str) -> (u32, u32, String) {
    let src = format!("{H}{body}");
    let e = parse_scene(&src, "t.ray", None).expect_err("expected an error");
    assert!(!e.to_string().contains('\n'));
    assert_eq!(e.file, "t.ray");
    (e.line, e.col, e.message)
}

fn assert_err(body: &str, line: u32, col: u32, needle: &str) {
    let (l, c, m) = error(body);
    assert_eq!((l, c), (line, col), "wrong position for message: {m}");
    assert!(
        m.contains(needle),
        "message {m:?} does not contain {needle:?}"
    );
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().max_element() < 1e-12
}

fn assert_close(a: DVec3, b: DVec3) {
    assert!(close(a, b), "{a:?} != {b:?}");
}

fn konst(p: &ColorParam) -> DVec3 {
    match p {
        ColorParam::Const(c) => *c,
        ColorParam::Map(_) => panic!("unexpected texture"),
    }
}

fn kscalar(p: &ScalarParam) -> f64 {
    match p {
        ScalarParam::Const(c) => *c,
        ScalarParam::Map(_) => panic!("unexpected texture"),
    }
}

fn only_object(s: &Scene) -> &Object {
    assert_eq!(s.objects.len(), 1);
    &s.objects[0]
}

fn mesh_of(o: &Object) -> &crate::mesh::Mesh {
    match &o.shape {
        Shape::Mesh(m) => m,
        other => panic!("not a mesh: {other:?}"),
    }
}

/// A fresh directory for texture tests.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raystep-parse-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

mod errors;
mod materials;
mod meshes;
mod objects;
