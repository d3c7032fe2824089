//! raystep: a Whitted ray tracer for the SBT-raytracer 1.0 `.ray` format of the UW CSE 457/557
//! "Trace" project, built to show *why* a pixel has its colour.
//!
//! The library owns everything that can be tested without a terminal: the scene reader
//! ([`parse`]), geometry ([`geometry`], [`mesh`], [`bvh`]), the one recursion ([`trace`]) with its
//! recorder parameter, the ray-tree record ([`tree`]), whole-image rendering ([`render`]), image
//! files ([`imageio`]), the rules for every file read or written ([`files`]), and grading:
//! where two images differ ([`compare`]), ray trees compared node by node ([`treediff`]) and a
//! student's tracer run over a folder of scenes ([`grade`]). The binary adds the command line and
//! the terminal stepper.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod builtin;
pub mod bvh;
pub mod bvh4;
pub mod camera;
pub mod compare;
pub mod cost;
pub mod epsilon;
pub mod files;
pub mod geometry;
pub mod grade;
pub mod imageio;
pub mod lesson;
pub mod material;
pub mod mesh;
pub mod node;
pub mod palette;
pub mod parse;
pub mod quantities;
pub mod render;
pub mod scene;
pub mod settings;
pub mod sketch;
pub mod summary;
pub mod text;
pub mod trace;
pub mod tree;
pub mod tree_text;
pub mod treediff;
pub mod world;

/// Test support shared by the unit tests of several modules.
#[cfg(test)]
mod test_rng {
    /// A deterministic xorshift generator of numbers in [0, 1).
    pub fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
