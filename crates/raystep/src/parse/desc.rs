//! Phase 1 output: the scene file as written, as a tree, with the position of every keyword and
//! value. Nothing is validated or resolved here beyond the grammar: transforms are not composed,
//! materials are not inherited, names are not looked up, mesh indices are not checked, files are
//! not read. [`super::build`] turns this into a [`crate::scene::Scene`].

use std::path::PathBuf;

use glam::{DVec2, DVec3, DVec4};

use crate::scene::Span;

/// A file name as the scene file writes it: its bytes, whatever the file's encoding (on Unix a path
/// is bytes, so a Latin-1 `t\xE9.png` names the file `t\xE9.png`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FileName(pub Vec<u8>);

impl FileName {
    /// The path these bytes name (on systems whose paths are not bytes, the bytes read as UTF-8).
    pub fn to_path(&self) -> PathBuf {
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            PathBuf::from(std::ffi::OsStr::from_bytes(&self.0))
        }
        #[cfg(not(unix))]
        {
            PathBuf::from(String::from_utf8_lossy(&self.0).into_owned())
        }
    }

    /// The name for a message: control characters escaped, bytes that are not UTF-8 as `\xNN`,
    /// very long names shortened.
    pub fn shown(&self) -> String {
        super::lexer::clip_bytes(&self.0)
    }
}

impl From<&str> for FileName {
    fn from(s: &str) -> Self {
        FileName(s.as_bytes().to_vec())
    }
}

/// A value with the position of its first token.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned<T> {
    /// Where the value's first token is.
    pub span: Span,
    /// The value.
    pub value: T,
}

/// `key = value`: where the key keyword is, and the value with its own position.
#[derive(Debug, Clone, PartialEq)]
pub struct Attr<T> {
    /// Where the key keyword is.
    pub key: Span,
    /// The value, with its own position.
    pub value: Spanned<T>,
}

/// A whole file.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneDesc {
    /// The number after `SBT-raytracer`.
    pub version: Spanned<f64>,
    /// The top-level items, in file order.
    pub items: Vec<TopItem>,
}

/// One top-level item, in file order. The rare big items are boxed: a file of a million
/// primitives is a million of these.
#[derive(Debug, Clone, PartialEq)]
pub enum TopItem {
    /// `camera { ... }`.
    Camera(Box<CameraDesc>),
    /// `point_light { ... }`.
    PointLight(Box<PointLightDesc>),
    /// `directional_light { ... }`.
    DirectionalLight(Box<DirectionalLightDesc>),
    /// `ambient_light { ... }`.
    AmbientLight(Box<AmbientLightDesc>),
    /// `material = ...` / `material { ... }`: sets the current default material.
    DefaultMaterial(Box<MaterialRef>),
    /// A primitive, transform or group.
    Node(Node),
}

/// Something that can be transformed: a primitive, a transform of one child, or a group.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// A shape with its attributes.
    Primitive(Box<PrimitiveDesc>),
    /// A transform applied to one child.
    Transform(Box<TransformDesc>),
    /// `{ ... }`: children sharing the parent's transform.
    Group(GroupDesc),
}

/// A transform keyword and the node it applies to (`translate(x, y, z, child)`, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct TransformDesc {
    /// The transform keyword.
    pub span: Span,
    /// Which transform, with its numbers.
    pub kind: TransformKind,
    /// The node it transforms.
    pub child: Node,
}

/// The transforms of the format.
#[derive(Debug, Clone, PartialEq)]
pub enum TransformKind {
    /// `translate(x, y, z, X)`.
    Translate(DVec3),
    /// Axis (not yet normalized) and angle in radians.
    Rotate {
        /// The axis as written.
        axis: DVec3,
        /// The angle, in radians.
        angle: f64,
    },
    /// `scale(s, X)`.
    ScaleUniform(f64),
    /// `scale(sx, sy, sz, X)`.
    Scale(DVec3),
    /// `transform(r0, r1, r2, r3, X)`: the four rows of the matrix (boxed: four times the size
    /// of the other transforms).
    Matrix(Box<[DVec4; 4]>),
}

/// `{ ... }`: shares the parent transform. `material` inside a group sets the default material for
/// the rest of the group (a raystep extension of the 2014 grammar, where it was a parser bug).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupDesc {
    /// The `{`.
    pub span: Span,
    /// The group's items, in file order.
    pub items: Vec<GroupItem>,
}

/// One item of a group.
#[derive(Debug, Clone, PartialEq)]
pub enum GroupItem {
    /// `material = ...`: the default material for the rest of the group.
    DefaultMaterial(MaterialRef),
    /// A primitive, transform or group.
    Node(Node),
}

/// A primitive: its shape, name and materials.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimitiveDesc {
    /// The primitive keyword (`sphere`, `trimesh`, ...).
    pub span: Span,
    /// The shape and its own attributes.
    pub shape: ShapeDesc,
    /// `name = ...`: parsed and otherwise ignored, as in the course.
    pub name: Option<Attr<String>>,
    /// Every `material = ...` attribute, in order; the last one is the object's material. Each is
    /// resolved against the default material handed down to the primitive.
    pub materials: Vec<Attr<MaterialRef>>,
}

/// The shapes of the format, with the attributes that only they take.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeDesc {
    /// `sphere`: the unit sphere.
    Sphere,
    /// `box`: the unit cube centred on the origin.
    Box,
    /// `square`: the unit square in the xy plane.
    Square,
    /// `cylinder`: the unit cylinder along z.
    Cylinder {
        /// `capped = true/false` (capped by default).
        capped: Option<Attr<bool>>,
    },
    /// Boxed, as the trimesh: the common shapes stay small.
    Cone(Box<ConeDesc>),
    /// `trimesh` / `polymesh`.
    Trimesh(Box<TrimeshDesc>),
}

/// `cone` attributes (each optional; the build supplies the course's defaults).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConeDesc {
    /// `height = ...`.
    pub height: Option<Attr<f64>>,
    /// `bottom_radius = ...`.
    pub bottom_radius: Option<Attr<f64>>,
    /// `top_radius = ...`.
    pub top_radius: Option<Attr<f64>>,
    /// `capped = ...`.
    pub capped: Option<Attr<bool>>,
}

/// `trimesh` / `polymesh` attributes (the last of each kind wins).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrimeshDesc {
    /// `points = (...)`: the vertices.
    pub points: Option<Attr<Vec<DVec3>>>,
    /// `normals = (...)`: one per vertex.
    pub normals: Option<Attr<Vec<DVec3>>>,
    /// Each face is a list of scalar indices (validated later), with the position of its `(`.
    pub faces: Option<Attr<FaceList>>,
    /// `materials = (...)`: one per vertex.
    pub materials: Option<VertexMaterials>,
    /// `texture_uv = (...)`: one per vertex.
    pub texture_uv: Option<Attr<Vec<DVec2>>>,
    /// The `gennormals` keyword.
    pub gennormals: Option<Span>,
    /// `objfile = "file.obj";` (a raystep extension): points, faces, normals and texture
    /// coordinates read from a Wavefront OBJ file, relative to the scene's directory.
    pub objfile: Option<Attr<FileName>>,
}

/// The faces of a `faces = (...)` list, stored flat (one allocation for the whole list, not one per
/// face: a big mesh has millions of faces).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaceList {
    /// The indices of every face, face after face, as written (scalars, validated later).
    indices: Vec<f64>,
    /// Per face: the position of its `(` and where its indices end in `indices`.
    faces: Vec<(Span, usize)>,
}

impl FaceList {
    /// The number of faces.
    pub fn len(&self) -> usize {
        self.faces.len()
    }

    /// Whether there is no face.
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// Every face: its indices, with the position of its `(`.
    pub fn iter(&self) -> impl Iterator<Item = Spanned<&[f64]>> + '_ {
        let mut start = 0;
        self.faces.iter().map(move |&(span, end)| {
            let value = self.indices.get(start..end).unwrap_or_default();
            start = end;
            Spanned { span, value }
        })
    }

    /// Adds an index to the face being read.
    pub fn push_index(&mut self, v: f64) {
        self.indices.push(v);
    }

    /// Ends the face being read (the indices pushed since the last face), whose `(` is at `span`.
    pub fn close_face(&mut self, span: Span) {
        self.faces.push((span, self.indices.len()));
    }

    /// Forgets the indices pushed since the last face.
    pub fn drop_open_face(&mut self) {
        let end = self.faces.last().map_or(0, |&(_, end)| end);
        self.indices.truncate(end);
    }
}

/// `materials = ( m0, m1, ... )`: per-vertex materials.
#[derive(Debug, Clone, PartialEq)]
pub struct VertexMaterials {
    /// The `materials` keyword and the `(` of the list.
    pub key: Span,
    /// The materials, with the position of the list.
    pub list: Spanned<Vec<MaterialRef>>,
    /// Which of [`PrimitiveDesc::materials`] was in effect when this list was read (each vertex
    /// material inherits from it); `None` = the default material.
    pub parent: Option<usize>,
}

/// A material value: a block or a reference to a named material.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialRef {
    /// `{ ... }`: a material written out.
    Block(MaterialDesc),
    /// A name defined by an earlier `material { name ...; }`.
    Named(Spanned<String>),
}

/// `{ param; param; ... }`, parameters kept in file order (order matters for `reflective`).
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialDesc {
    /// The `{`.
    pub span: Span,
    /// `name foo;` or `name = "foo";`: defines a named material.
    pub name: Option<Spanned<String>>,
    /// The parameters, in file order.
    pub params: Vec<MaterialParam>,
}

/// The parameters of a material block, one per keyword.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MaterialKey {
    /// `emissive`.
    Emissive,
    /// `ambient`.
    Ambient,
    /// `specular`.
    Specular,
    /// `diffuse`.
    Diffuse,
    /// `reflective`.
    Reflective,
    /// `transmissive`.
    Transmissive,
    /// `shininess`.
    Shininess,
    /// `index`: the index of refraction.
    Index,
}

impl MaterialKey {
    /// Every key, in the order of the format's keyword list.
    pub const ALL: [MaterialKey; 8] = [
        MaterialKey::Emissive,
        MaterialKey::Ambient,
        MaterialKey::Specular,
        MaterialKey::Diffuse,
        MaterialKey::Reflective,
        MaterialKey::Transmissive,
        MaterialKey::Shininess,
        MaterialKey::Index,
    ];

    /// The keyword as written in a scene file.
    pub fn keyword(self) -> &'static str {
        match self {
            MaterialKey::Emissive => "emissive",
            MaterialKey::Ambient => "ambient",
            MaterialKey::Specular => "specular",
            MaterialKey::Diffuse => "diffuse",
            MaterialKey::Reflective => "reflective",
            MaterialKey::Transmissive => "transmissive",
            MaterialKey::Shininess => "shininess",
            MaterialKey::Index => "index",
        }
    }

    /// `shininess` and `index` take scalars; the others take colours.
    pub fn is_scalar(self) -> bool {
        matches!(self, MaterialKey::Shininess | MaterialKey::Index)
    }
}

/// `key = value;` inside a material block.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialParam {
    /// Which parameter.
    pub key: MaterialKey,
    /// Where its keyword is.
    pub key_span: Span,
    /// The value, with its position.
    pub value: Spanned<MaterialValue>,
}

/// What a material parameter is set to.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialValue {
    /// A colour `(r, g, b)`.
    Color(DVec3),
    /// A number.
    Scalar(f64),
    /// `map("file")`: the span of the `Spanned` is the `map` keyword.
    Map(FileName),
}

/// `camera { ... }` attributes (each optional).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraDesc {
    /// The `camera` keyword.
    pub span: Span,
    /// `position = (...)`: the eye.
    pub position: Option<Attr<DVec3>>,
    /// `viewdir = (...)`.
    pub viewdir: Option<Attr<DVec3>>,
    /// `updir = (...)`.
    pub updir: Option<Attr<DVec3>>,
    /// `look_at = (...)`: sets the view direction towards a point.
    pub look_at: Option<Attr<DVec3>>,
    /// `fov = ...`: vertical field of view in degrees.
    pub fov: Option<Attr<f64>>,
    /// `aspectratio = ...`: width over height.
    pub aspectratio: Option<Attr<f64>>,
    /// `(r, i, j, k)` = `(w, x, y, z)`, not normalized yet.
    pub quaternian: Option<Attr<DVec4>>,
}

/// `point_light { ... }` attributes.
#[derive(Debug, Clone, PartialEq)]
pub struct PointLightDesc {
    /// The `point_light` keyword.
    pub span: Span,
    /// `position = (...)`.
    pub position: Option<Attr<DVec3>>,
    /// `color = (...)`.
    pub color: Option<Attr<DVec3>>,
    /// `constant_attenuation_coeff = ...`.
    pub constant: Option<Attr<f64>>,
    /// `linear_attenuation_coeff = ...`.
    pub linear: Option<Attr<f64>>,
    /// `quadratic_attenuation_coeff = ...`.
    pub quadratic: Option<Attr<f64>>,
}

/// `directional_light { ... }` attributes.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionalLightDesc {
    /// The `directional_light` keyword.
    pub span: Span,
    /// `direction = (...)`: where the light travels.
    pub direction: Option<Attr<DVec3>>,
    /// `color = (...)`.
    pub color: Option<Attr<DVec3>>,
}

/// `ambient_light { ... }` attributes.
#[derive(Debug, Clone, PartialEq)]
pub struct AmbientLightDesc {
    /// The `ambient_light` keyword.
    pub span: Span,
    /// `color = (...)`.
    pub color: Option<Attr<DVec3>>,
}
