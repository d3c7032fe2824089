//! One description of a ray-tree node: every quantity the recursion recorded for it, with the
//! names the readers need (object and light kinds, shadow ray ids) resolved once (by the tree
//! module's `describe`). The JSON dump is its serde form (field names are the `raystep-raytree/1`
//! schema's); the text and DOT dumps and the stepper's detail pane walk it. A new quantity is
//! added here and in `describe`, then to each walker.

use glam::DVec3;
use serde::{Serialize, Serializer};

use crate::trace::{EndReason, RayKind};

/// A vector, serialized as `[x, y, z]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3(pub DVec3);

impl Serialize for V3 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.to_array().serialize(s)
    }
}

fn kind_name<S: Serializer>(k: &RayKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(k.name())
}

fn end_name<S: Serializer>(e: &Option<EndReason>, s: S) -> Result<S::Ok, S::Error> {
    e.map(EndReason::name).serialize(s)
}

/// One ray of a pixel's tree, as every dump shows it.
#[derive(Debug, Clone, Serialize)]
pub struct NodeView<'t> {
    /// The node's path id (`0`, `0.R`, `0.T.L1`, ...).
    pub id: &'t str,
    /// Primary, shadow, reflected or refracted.
    #[serde(serialize_with = "kind_name")]
    pub kind: RayKind,
    /// The ray's recursion depth (a shadow ray has its hit's).
    pub depth: u32,
    /// For a shadow ray: its light, 1-based.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub light: Option<usize>,
    /// For a shadow ray: its light's kind (`point`, `directional`).
    #[serde(skip)]
    pub light_kind: Option<&'static str>,
    /// The point the ray was spawned from.
    pub origin: V3,
    /// The origin actually used, if the epsilon policy moved it.
    pub offset_origin: Option<V3>,
    /// The ray's `t_min`.
    pub epsilon: f64,
    /// The ray's unit direction.
    pub direction: V3,
    /// A primary ray: where it crosses the image plane (lecture: `A = pixelToWorld(i, j)`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image_plane: Option<ImagePlaneView>,
    /// The surfaces a shadow ray crossed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub crossings: Vec<CrossingView>,
    /// The closest hit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hit: Option<HitView<'t>>,
    /// The local terms.
    #[serde(flatten)]
    pub local: Option<LocalView>,
    /// Each light's term, in light order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub lights: Vec<LightView<'t>>,
    /// The reflection step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflect: Option<ReflectView>,
    /// The refraction step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refract: Option<RefractView>,
    /// Beer's law only: what the medium absorbed on the way to the hit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub absorption: Option<AbsorptionView>,
    /// The ray's colour (a shadow ray's: its attenuation).
    pub color: V3,
    /// Why the ray ended (`None`: the recording stopped first).
    #[serde(serialize_with = "end_name")]
    pub end: Option<EndReason>,
}

/// One surface a shadow ray crossed.
#[derive(Debug, Clone, Serialize)]
pub struct CrossingView {
    /// The object's index.
    pub object: u32,
    /// The object's kind.
    pub object_kind: Option<&'static str>,
    /// Distance from the shadow ray's origin.
    pub t: f64,
    /// Where it crossed.
    pub point: V3,
    /// What the crossing let through.
    pub kt: V3,
}

/// A ray's closest hit.
#[derive(Debug, Clone, Serialize)]
pub struct HitView<'t> {
    /// World-space ray parameter.
    pub t: f64,
    /// The object's index.
    pub object: u32,
    /// The object's kind.
    pub object_kind: Option<&'static str>,
    /// The object's name in the scene, if it has one.
    pub object_name: Option<&'t str>,
    /// The hit point.
    pub point: V3,
    /// The geometric normal (outward).
    pub geometric_normal: V3,
    /// The shading normal, turned to face the ray.
    pub shading_normal: V3,
    /// The ray leaves the object (its normal was flipped).
    pub leaving: bool,
    /// Texture coordinates.
    pub uv: [f64; 2],
    /// On a mesh: the triangle and the barycentric weights.
    pub triangle: Option<TriangleView>,
    /// The material at the hit, evaluated.
    pub material: MaterialView,
    /// The ray and the hit in the object's own space (`M^-1`).
    pub object_space: Option<ObjectSpaceView>,
    /// A sphere's hit: the quadratic `a t^2 + b t + c = 0` in the sphere's own space.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quadratic: Option<QuadraticView>,
}

/// Where a primary ray crosses the image plane.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ImagePlaneView {
    /// The course's `x = i / W`, `y = j / H` of the pixel's sample.
    pub x: f64,
    /// `j / H` (see `x`).
    pub y: f64,
    /// The point `A = P + look + (x - 0.5) u + (y - 0.5) v`.
    pub point: V3,
}

/// A ray and its hit in the hit object's own space.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ObjectSpaceView {
    /// `M^-1 P`.
    pub origin: V3,
    /// `M^-1 d`, not normalized.
    pub direction: V3,
    /// `M^-1 Q`.
    pub point: V3,
    /// The outward normal there, `M^T N` normalized.
    pub normal: V3,
}

/// The ray-sphere quadratic.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct QuadraticView {
    /// `d.d`.
    pub a: f64,
    /// `2 P.d`.
    pub b: f64,
    /// `P.P - 1`.
    pub c: f64,
    /// The discriminant `b^2 - 4 a c`.
    pub disc: f64,
    /// Both roots, smaller first (world distances), unless the discriminant is negative.
    pub roots: Option<[f64; 2]>,
}

/// The triangle of a mesh hit.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TriangleView {
    /// The triangle's index.
    pub index: u32,
    /// The weights of its vertices a, b, c.
    pub bary: [f64; 3],
}

/// A material, evaluated at a hit.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MaterialView {
    /// Emissive.
    pub ke: V3,
    /// Ambient.
    pub ka: V3,
    /// Diffuse.
    pub kd: V3,
    /// Specular.
    pub ks: V3,
    /// Reflective.
    pub kr: V3,
    /// Transmissive.
    pub kt: V3,
    /// The specular exponent.
    pub shininess: f64,
    /// The refractive index.
    pub index: f64,
}

/// The local terms of the shading equation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LocalView {
    /// `ke`.
    pub emissive: V3,
    /// `ka I_a`, times kt when seen from inside.
    pub ambient: V3,
}

/// One light's term at a hit.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct LightView<'t> {
    /// The light, 1-based.
    pub light: usize,
    /// The light's kind.
    #[serde(skip)]
    pub kind: &'static str,
    /// Unit direction to the light.
    pub L: V3,
    /// `N . L`.
    pub N_dot_L: f64,
    /// The half vector.
    pub H: V3,
    /// `N . H`.
    pub N_dot_H: f64,
    /// Distance to a point light.
    pub distance: Option<f64>,
    /// The distance attenuation.
    pub distance_attenuation: f64,
    /// The shadow ray's attenuation.
    pub shadow_attenuation: V3,
    /// `kd max(N.L, 0)`.
    pub diffuse: V3,
    /// `ks max(N.H, 0)^n`.
    pub specular: V3,
    /// What the light adds.
    pub contribution: V3,
    /// No shadow ray: the term is zero anyway.
    pub behind: bool,
    /// The shadow ray's node id, if one was cast.
    pub shadow_ray: Option<&'t str>,
}

/// The reflection step.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReflectView {
    /// The reflected ray's weight.
    pub kr: V3,
    /// The reflected direction.
    pub R: V3,
    /// With Fresnel on: the interface's reflectance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub F: Option<f64>,
}

/// The refraction step.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RefractView {
    /// The refracted ray's weight.
    pub kt: V3,
    /// Index on the incoming side.
    pub n_i: f64,
    /// Index on the far side.
    pub n_t: f64,
    /// Cosine of the incidence angle.
    pub cos_i: f64,
    /// `sin^2` of the transmission angle (above 1: TIR).
    pub sin2_t: f64,
    /// Total internal reflection.
    pub tir: bool,
    /// The refracted direction, unless TIR.
    pub T: Option<V3>,
    /// Snell's incidence angle, in degrees.
    pub theta_i: f64,
    /// Snell's transmission angle, in degrees (`None` on TIR).
    pub theta_t: Option<f64>,
    /// With Fresnel on: the interface's reflectance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub F: Option<f64>,
}

/// Beer's law absorption on the way to a hit.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AbsorptionView {
    /// The distance travelled inside.
    pub distance: f64,
    /// What was left of the light.
    pub factor: V3,
}

/// An object as `kind#index`, e.g. `sphere#2` (`?#index` for an index the scene lacks).
fn labelled(kind: Option<&str>, object: u32) -> String {
    format!("{}#{object}", kind.unwrap_or("?"))
}

impl CrossingView {
    /// The crossed object as `kind#index`.
    pub fn label(&self) -> String {
        labelled(self.object_kind, self.object)
    }
}

impl HitView<'_> {
    /// The object hit as `kind#index`.
    pub fn label(&self) -> String {
        labelled(self.object_kind, self.object)
    }
}
