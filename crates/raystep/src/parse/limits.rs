//! What a scene may make the reader allocate: the fixed per-item limits and the adjustable
//! [`Limits`] (tests pass small ones).

/// Largest mesh accepted (points, and triangles after fan triangulation).
pub const MAX_MESH_ELEMENTS: usize = 1 << 26;

/// The most texels a texture may have (8192x8192, 192 MiB as the 3 bytes per texel it is kept in).
pub const MAX_TEXELS: u64 = 1 << 26;

/// What a scene may make the reader allocate, beyond the fixed per-item limits. [`Limits::default`]
/// is what `raystep` uses; tests pass small ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Objects (primitives) in the scene, counted by the parser.
    pub max_objects: usize,
    /// Texels of all textures together (each file counted once).
    pub max_texels: u64,
    /// Size of an `objfile`.
    pub max_obj_bytes: u64,
    /// Length of one line of an `objfile`.
    pub max_obj_line: usize,
    /// Vertices (`v`, `vt`, `vn` each), faces (`f`, `l`) and triangles of an `objfile`: counted as
    /// its lines are read, before the OBJ reader stores more.
    pub max_obj_elements: usize,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_objects: 1 << 21,
            max_texels: 4 * MAX_TEXELS,
            max_obj_bytes: 1 << 31,
            max_obj_line: 1 << 20,
            max_obj_elements: MAX_MESH_ELEMENTS,
        }
    }
}
