//! The library's integration tests, one binary (`cargo test -p raystep`). Scenes and lessons are
//! read from the workspace root; `../shared` beside it is used when present.
//!
//! - `accuracy_effects`, `accuracy_props`: Fresnel, Beer's law and antialiasing against hand values
//!   and seeded properties
//! - `render_analytic`, `tree_snapshots`, `tree_matches_render`: renders and ray trees of analytic
//!   scenes, the tree's colour equal to the rendered pixel
//! - `stability_geometry`, `stability_scale`, `stability_fuzz_corpus`: acne, scale and the fuzz corpus
//! - `mistakes`: each teaching switch makes its mistake and only that one; `quantities`: the
//!   lecture's quantities in the dumps agree with the geometry
//! - `scenes`, `lessons`, `parse_shared`, `parse_nopanic`, `objfile`, `imageio_roundtrip`: every
//!   shipped scene and lesson, the shared corpus, the reader's limits, image files

mod helpers;

mod accuracy_effects;
mod accuracy_props;
mod imageio_roundtrip;
mod lessons;
mod mistakes;
mod objfile;
mod parse_nopanic;
mod parse_shared;
mod quantities;
mod render_analytic;
mod scenes;
mod stability_fuzz_corpus;
mod stability_geometry;
mod stability_scale;
mod tree_matches_render;
mod tree_snapshots;
