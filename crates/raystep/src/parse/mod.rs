//! The scene reader: `.ray` files (SBT-raytracer 1.0, spec `trace-format.md` §1) to a validated
//! [`Scene`].
//!
//! Two phases:
//! 1. [`parse_description`]: text → tokens ([`lexer`]) → a description tree ([`desc::SceneDesc`])
//!    that keeps the position of every keyword and value ([`parser`]). The parser asks the lexer
//!    for one token at a time (and reads plainly written trimesh lists straight from the text),
//!    but errors are those of tokenizing the whole file first: a lexical error anywhere wins over
//!    a grammar error;
//! 2. [`parse_scene`] / [`load_scene`]: the description → a [`Scene`] ([`build`]): transforms
//!    composed, materials inherited and looked up, meshes checked and triangulated, textures read,
//!    camera and lights built.
//!
//! Every error is a [`SceneError`] whose `Display` is one line, `FILE:LINE:COL: message`. The
//! reader never panics on any input.
//!
//! The grammar is the union of the course's dialects (see [`parser`]). Words of other courses'
//! extensions (`spot_light`, `area_light`, `csg`, ...; the table is [`keywords::EXTENSIONS`]) are
//! reported as unsupported extensions.
//!
//! # Where raystep differs from the 2014 reader, and why
//!
//! * **Malformed numbers are errors.** A scalar lexeme that `f64::from_str` rejects (`1-2`, `-`,
//!   `1e`) is `malformed number '1-2'` instead of C `atof`'s silent prefix; one that overflows
//!   (`1e999`) is `number '1e999' is out of range`. A typo should not move an object.
//! * **Named materials work**: `material = foo;` consumes the name (2014 forgot to), an unknown
//!   name is an error, both `name foo;` and `name = "foo";` define, and `name = "";` (common in
//!   exported files) defines nothing rather than colliding with the next `""`.
//! * **`material` inside a `{ group }`** sets the default for the rest of that group only (2014:
//!   always an error, from a missing `break`).
//! * **`;` is optional everywhere**, including after trimesh lists and `gennormals` (2014 required
//!   it there), and stray `;` are skipped inside blocks and groups and before a transform's `)`.
//! * **Texture paths** of `shininess`/`index` maps are relative to the scene's directory like the
//!   colour maps (2014 forgot to prefix the base path for them).
//! * **Camera:** `look_at` without `position` aims from the default eye (2014 used `look_at −
//!   (1,0,0)`); `look_at` together with `viewdir` is an error (ambiguous); each `camera` block
//!   starts from the defaults and the last block wins.
//! * **`gennormals`** replaces given `normals` (their count is still checked).
//! * **Validation the course left undefined is an error with a location:** negative face indices,
//!   singular or non-finite transforms, zero rotation axes, zero light directions and
//!   quaternions, `fov` outside (0, 180), `aspectratio <= 0`, cone `height <= 0`, nesting deeper
//!   than [`parser::MAX_NESTING`], meshes larger than [`limits::MAX_MESH_ELEMENTS`], more objects than
//!   [`Limits::max_objects`] (refused by the parser, before their descriptions are stored),
//!   textures larger than [`limits::MAX_TEXELS`] or past the scene's texture budget, `objfile`s past
//!   the limits of [`Limits`] (see `obj_guard.rs`).
//! * The version message says "only able to parse v1.1 and below" (2014: "parser").
//!
//! # Extension: `objfile`
//!
//! A `trimesh`/`polymesh` may take its geometry from a Wavefront OBJ file instead of `points` and
//! `faces` (docs/extensions.md):
//!
//! ```text
//! polymesh { objfile = "models/bunny.obj"; material = { diffuse = (0.8, 0.8, 0.8); } }
//! ```
//!
//! The path is relative to the scene file's directory. The file is read with the `tobj` crate in
//! `f64`: polygons triangulated, one index per vertex, every object and group merged into one
//! mesh, `vn` normals and `vt` texture coordinates kept when present, OBJ materials ignored.
//! `objfile` cannot be combined with `points`, `faces`, `normals` or `texture_uv`; `materials`
//! (one per OBJ vertex) and `gennormals` work as for any trimesh. Errors (missing file, bad
//! indices) are reported at the `objfile` keyword.

pub mod build;
pub mod desc;
mod error;
pub mod keywords;
pub mod lexer;
pub mod limits;
mod obj_guard;
pub mod parser;

use std::path::Path;

pub use error::{Located, SceneError};
pub use limits::Limits;

use crate::files::{MAX_INPUT_BYTES, read_input};
use crate::scene::Scene;

/// Reads and builds the scene file at `path`. Textures are read relative to the file's directory.
/// The scene's name and error locations use `path` as given.
///
/// The file must be a regular file (a FIFO or a device is refused without being read) of at most
/// [`MAX_INPUT_BYTES`]. Its bytes are read as they are: quoted file names keep them (see
/// [`lexer`]), so old files with Latin-1 comments or file names work.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let file = crate::text::printable_path(path);
    let bytes = read_input(path, MAX_INPUT_BYTES).map_err(|reason| SceneError {
        file: file.clone(),
        line: 0,
        col: 0,
        message: format!("cannot read: {reason}"),
    })?;
    let base = path.parent().unwrap_or(Path::new(""));
    let mut scene = parse_scene(&bytes, &file, Some(base))?;
    scene.input_files.insert(0, path.to_path_buf());
    Ok(scene)
}

/// Builds a scene from text (or the bytes of a file). `file_name` is used in messages and as
/// [`Scene::name`]; textures are read relative to `base_dir`, and with `base_dir = None` any
/// `map(...)` is an error.
pub fn parse_scene<S: AsRef<[u8]> + ?Sized>(
    src: &S,
    file_name: &str,
    base_dir: Option<&Path>,
) -> Result<Scene, SceneError> {
    parse_scene_with(src, file_name, base_dir, &Limits::default())
}

/// [`parse_scene`] within `limits` instead of the default ones.
pub fn parse_scene_with<S: AsRef<[u8]> + ?Sized>(
    src: &S,
    file_name: &str,
    base_dir: Option<&Path>,
    limits: &Limits,
) -> Result<Scene, SceneError> {
    let desc = parser::Parser::new(src)
        .with_max_objects(limits.max_objects)
        .parse_file()
        .map_err(|e| e.in_file(file_name))?;
    build::build_with(&desc, file_name, base_dir, limits).map_err(|e| e.in_file(file_name))
}

/// Phase 1 only: the description tree of `src`, without validation beyond the grammar (and
/// without the object limit).
pub fn parse_description<S: AsRef<[u8]> + ?Sized>(
    src: &S,
    file_name: &str,
) -> Result<desc::SceneDesc, SceneError> {
    parser::Parser::new(src)
        .parse_file()
        .map_err(|e| e.in_file(file_name))
}

#[cfg(test)]
mod tests;
