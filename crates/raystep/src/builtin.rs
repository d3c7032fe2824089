//! Scenes embedded in the binary.

use crate::parse::{SceneError, parse_scene};
use crate::scene::Scene;

/// The default scene: Whitted's 1980 picture, a glass and a mirror sphere over a checkerboard.
pub const WHITTED: &str = include_str!("../../../scenes/whitted.ray");

/// The name under which the built-in scene is shown.
pub const WHITTED_NAME: &str = "whitted.ray (built-in)";

/// Parses the built-in default scene.
pub fn whitted() -> Result<Scene, SceneError> {
    parse_scene(WHITTED, WHITTED_NAME, None)
}
