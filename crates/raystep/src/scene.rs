//! The validated scene: what the parser produces and the tracer reads.
//!
//! Everything here is in `f64` (glam's `DVec3`/`DMat4`): the course's sample solution computes in
//! double precision, and pixel parity at 8 bits depends on it near silhouettes and shadow terminators.
//!
//! Objects keep their local geometry (unit sphere, unit box, ...) plus a [`Transform`]; rays enter an
//! object through its inverse matrix, as the lecture says, and normals leave it by the inverse transpose.

use std::sync::Arc;

use glam::{DMat3, DMat4, DVec3};

use crate::camera::Camera;
use crate::material::Material;
use crate::mesh::Mesh;

/// Where something came from in a scene file: 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// 1-based line.
    pub line: u32,
    /// 1-based column (in bytes).
    pub col: u32,
}

/// An affine object-to-world transform with its inverse and normal matrix cached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Maps object-local points to world points (column vectors, translation in the 4th column).
    pub world_from_object: DMat4,
    /// The inverse: maps world points into object space. Rays enter objects through this.
    pub object_from_world: DMat4,
    /// `(M3x3)^-T`: maps object-space normals to world-space normals (then normalize).
    pub normal_to_world: DMat3,
    /// True when `world_from_object` is the identity (lets the tracer skip two matrix products).
    pub is_identity: bool,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity: object space is world space.
    pub const IDENTITY: Transform = Transform {
        world_from_object: DMat4::IDENTITY,
        object_from_world: DMat4::IDENTITY,
        normal_to_world: DMat3::IDENTITY,
        is_identity: true,
    };

    /// Builds a transform from an object-to-world matrix. Returns `None` when the matrix cannot be
    /// inverted reliably (zero or near-zero determinant, or non-finite entries).
    pub fn new(world_from_object: DMat4) -> Option<Transform> {
        if !world_from_object.is_finite() {
            return None;
        }
        let m3 = DMat3::from_mat4(world_from_object);
        let det = m3.determinant();
        // Relative test: the determinant is compared with the product of the column lengths, so a
        // uniformly tiny scale (1e-6) is fine while a collapsed axis is not.
        let scale = m3.x_axis.length() * m3.y_axis.length() * m3.z_axis.length();
        if !(det.is_finite() && scale > 0.0 && det.abs() > 1e-12 * scale) {
            return None;
        }
        let object_from_world = world_from_object.inverse();
        if !object_from_world.is_finite() {
            return None;
        }
        let normal_to_world = m3.inverse().transpose();
        Some(Transform {
            world_from_object,
            object_from_world,
            normal_to_world,
            is_identity: world_from_object == DMat4::IDENTITY,
        })
    }

    /// World point to object space.
    #[inline]
    pub fn point_to_object(&self, p: DVec3) -> DVec3 {
        self.object_from_world.transform_point3(p)
    }

    /// World direction to object space (not normalized).
    #[inline]
    pub fn vector_to_object(&self, v: DVec3) -> DVec3 {
        self.object_from_world.transform_vector3(v)
    }

    /// Object point to world space.
    #[inline]
    pub fn point_to_world(&self, p: DVec3) -> DVec3 {
        self.world_from_object.transform_point3(p)
    }

    /// Object-space normal to a unit world-space normal (by `M^-T`).
    #[inline]
    pub fn normal_to_world(&self, n: DVec3) -> DVec3 {
        (self.normal_to_world * n).normalize()
    }
}

/// The closed set of primitives of the format, in their local frames (see the spec, §1.6).
#[derive(Debug, Clone)]
pub enum Shape {
    /// Unit sphere at the origin.
    Sphere,
    /// Axis-aligned cube `[-0.5, 0.5]^3`.
    Box,
    /// The square `z = 0`, `x, y in [-0.5, 0.5]`.
    Square,
    /// Radius 1 about the z axis, `z in [0, 1]`.
    Cylinder {
        /// Whether the ends are closed.
        capped: bool,
    },
    /// Along z, `z in [0, height]`, radius `bottom_radius` at z = 0 and `top_radius` at `z = height`.
    Cone {
        /// Height along z.
        height: f64,
        /// Radius at z = 0.
        bottom_radius: f64,
        /// Radius at z = height.
        top_radius: f64,
        /// Whether the ends are closed.
        capped: bool,
    },
    /// A triangle mesh (shared so that the acceleration structure can reference it).
    Mesh(Arc<Mesh>),
}

impl Shape {
    /// A short lower-case name, as the format spells it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Box => "box",
            Shape::Square => "square",
            Shape::Cylinder { .. } => "cylinder",
            Shape::Cone { .. } => "cone",
            Shape::Mesh(_) => "trimesh",
        }
    }
}

/// One placed primitive. Small (80 bytes): the transform and the material are shared, since
/// scenes of many objects have few distinct ones (every object without a material of its own
/// has the default, every untransformed object the identity).
#[derive(Debug, Clone)]
pub struct Object {
    /// The shape, in object space.
    pub shape: Shape,
    /// Its object-to-world transform (shared by a group's objects).
    pub transform: Arc<Transform>,
    /// Its material.
    pub material: Arc<Material>,
    /// Where the primitive's keyword is in the scene file.
    pub span: Span,
    /// The object's `name = "..."`, if it has a non-empty one (the course parses and ignores it;
    /// dumps show it beside the object's index).
    pub name: Option<String>,
}

/// The lights of the format. Ambient light is not a light here: all ambient lights add up into
/// [`Scene::ambient`].
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// `f(d) = min(1, 1 / (a + b d + c d^2))`; defaults a = 0, b = 0, c = 1.
    Point {
        /// Where the light is, in world space.
        position: DVec3,
        /// Its colour.
        color: DVec3,
        /// `a` of the attenuation.
        constant: f64,
        /// `b` of the attenuation.
        linear: f64,
        /// `c` of the attenuation.
        quadratic: f64,
    },
    /// Light arriving along `direction` (unit, pointing away from the light); no attenuation.
    Directional {
        /// Unit, pointing away from the light.
        direction: DVec3,
        /// Its colour.
        color: DVec3,
    },
}

impl Light {
    /// The light's colour.
    pub fn color(&self) -> DVec3 {
        match self {
            Light::Point { color, .. } | Light::Directional { color, .. } => *color,
        }
    }

    /// The light's keyword (`point_light`, `directional_light`).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Directional { .. } => "directional",
        }
    }
}

/// A whole validated scene.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The objects, in file order.
    pub objects: Vec<Object>,
    /// The point and directional lights, in file order.
    pub lights: Vec<Light>,
    /// The sum of all `ambient_light` colours (`I_a`).
    pub ambient: DVec3,
    /// Display name of the scene (file name, or `<built-in>`), control characters escaped.
    pub name: String,
    /// The files read to build the scene, as opened: the scene file, then every texture and OBJ
    /// file (each once). Empty for a scene built from text alone. Outputs must be none of them.
    pub input_files: Vec<std::path::PathBuf>,
}

impl Scene {
    /// What one of [`Scene::input_files`] is, for a message: "the scene file" or "a file the
    /// scene reads ('tex.png')".
    pub fn input_role(&self, input: &std::path::Path) -> String {
        if self.input_files.first().is_some_and(|f| f == input) {
            "the scene file".to_string()
        } else {
            format!(
                "a file the scene reads ('{}')",
                crate::text::printable_path(input)
            )
        }
    }
}
