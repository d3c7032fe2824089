//! Phase 2: description tree to a validated [`Scene`].
//!
//! * transforms compose as `child = parent * local` (so `translate(rotate(scale(obj)))` is T·R·S);
//! * materials inherit from the current default, `reflective` defaults to `specular` (§1.8);
//! * named materials are defined and looked up in file order;
//! * meshes: faces are checked and fan-triangulated, per-vertex counts are checked, `gennormals`
//!   uses [`Mesh::generate_normals`];
//! * textures are read with the `image` crate relative to the scene's directory, bottom row first,
//!   once per file however its path is spelled, within a total budget ([`Limits::max_texels`]);
//! * objects share their materials and transforms where the file lets them (an object without a
//!   material of its own shares the default; objects under one transform share it);
//! * the camera is built per §1.9, lights per §1.10; absurd values are errors.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DMat4, DQuat, DVec2, DVec3};

use super::desc::*;
use super::error::Located;
use super::limits::{Limits, MAX_MESH_ELEMENTS, MAX_TEXELS};
use super::obj_guard::ObjGuard;
use crate::camera::Camera;
use crate::material::Texture;
use crate::material::{ColorParam, Material, ScalarParam};
use crate::mesh::Mesh;
use crate::scene::{Light, Object, Scene, Shape, Span, Transform};
use crate::text::number;

type BResult<T> = Result<T, Located>;

fn err<T>(span: Span, message: impl Into<String>) -> BResult<T> {
    Err(Located {
        span,
        message: message.into(),
    })
}

struct Builder<'a> {
    base_dir: Option<&'a Path>,
    limits: Limits,
    named: HashMap<String, Arc<Material>>,
    /// Keyed by the canonical path: every spelling of a file is one texture.
    textures: HashMap<PathBuf, Arc<Texture>>,
    /// Texels of the textures loaded so far.
    texels: u64,
    /// The transform of the last object, shared with the next one when their matrices are the
    /// same bits (consecutive objects under one transform, or untransformed ones).
    last_transform: Option<Arc<Transform>>,
    scene: Scene,
}

/// Phase 2 with the default [`Limits`]: validates the description and builds the scene.
pub fn build(desc: &SceneDesc, file_name: &str, base_dir: Option<&Path>) -> BResult<Scene> {
    build_with(desc, file_name, base_dir, &Limits::default())
}

/// [`build`] within `limits` (its object limit is the parser's: not checked again here).
pub fn build_with(
    desc: &SceneDesc,
    file_name: &str,
    base_dir: Option<&Path>,
    limits: &Limits,
) -> BResult<Scene> {
    let mut b = Builder {
        base_dir,
        limits: *limits,
        named: HashMap::new(),
        textures: HashMap::new(),
        texels: 0,
        last_transform: None,
        scene: Scene {
            name: crate::text::printable(file_name).into_owned(),
            ..Scene::default()
        },
    };
    let mut default = Arc::new(Material::default());
    for item in &desc.items {
        match item {
            TopItem::Camera(c) => b.scene.camera = camera(c)?,
            TopItem::PointLight(l) => b.scene.lights.push(point_light(l)?),
            TopItem::DirectionalLight(l) => b.scene.lights.push(directional_light(l)?),
            TopItem::AmbientLight(l) => {
                let Some(c) = &l.color else {
                    return err(l.span, "ambient_light needs 'color'");
                };
                b.scene.ambient += c.value.value;
            }
            TopItem::DefaultMaterial(m) => default = b.material(m, &default)?,
            TopItem::Node(n) => b.node(n, DMat4::IDENTITY, &default)?,
        }
    }
    Ok(b.scene)
}

// ----- camera and lights -----------------------------------------------------------------------

fn camera(c: &CameraDesc) -> BResult<Camera> {
    let eye = c.position.as_ref().map_or(DVec3::ZERO, |a| a.value.value);
    let aspect = match &c.aspectratio {
        Some(a) if a.value.value <= 0.0 => {
            return err(
                a.value.span,
                format!(
                    "aspectratio must be positive, found {}",
                    number(a.value.value)
                ),
            );
        }
        Some(a) => a.value.value,
        None => 1.0,
    };
    let normalized_height = match &c.fov {
        Some(f) if !(f.value.value > 0.0 && f.value.value < 180.0) => {
            return err(
                f.value.span,
                format!(
                    "fov must be between 0 and 180 degrees, found {}",
                    number(f.value.value)
                ),
            );
        }
        Some(f) => 2.0 * (f.value.value.to_radians() / 2.0).tan(),
        None => 1.0,
    };
    let (look, up, at) = match (&c.viewdir, &c.updir, &c.look_at) {
        (Some(_), _, Some(l)) => {
            return err(
                l.key,
                "camera has both 'look_at' and 'viewdir'; use one of them",
            );
        }
        (Some(v), Some(u), None) => (v.value.value, u.value.value, v.key),
        (Some(v), None, None) => return err(v.key, "camera 'viewdir' needs 'updir' too"),
        (None, Some(u), None) => {
            return err(u.key, "camera 'updir' needs 'viewdir' (or 'look_at') too");
        }
        (None, up, Some(l)) => {
            let dir = l.value.value - eye;
            if dir.length_squared() == 0.0 || !dir.is_finite() {
                return err(l.key, "camera cannot look at its own position");
            }
            let up = match up {
                Some(u) => u.value.value,
                None if dir.normalize().cross(DVec3::Y).length() < 1e-12 => DVec3::X,
                None => DVec3::Y,
            };
            (dir, up, l.key)
        }
        (None, None, None) => match &c.quaternian {
            Some(q) => {
                let v = q.value.value; // (r, i, j, k) = (w, x, y, z)
                let quat = DQuat::from_xyzw(v.y, v.z, v.w, v.x);
                let len = quat.length();
                if len == 0.0 {
                    return err(q.value.span, "camera quaternian is zero");
                }
                if !len.is_finite() {
                    return err(q.value.span, "camera quaternian is too large to normalize");
                }
                let r = quat / len;
                (r * DVec3::NEG_Z, r * DVec3::Y, q.key)
            }
            None => (DVec3::NEG_Z, DVec3::Y, c.span),
        },
    };
    Camera::new(eye, look, up, aspect, normalized_height)
        .filter(|cam| cam.u.is_finite() && cam.v.is_finite() && cam.look.is_finite())
        .ok_or_else(|| Located {
            span: at,
            message: "camera view direction and up direction are zero or parallel".into(),
        })
}

fn need<'d, T>(a: &'d Option<Attr<T>>, span: Span, light: &str, key: &str) -> BResult<&'d T> {
    match a {
        Some(a) => Ok(&a.value.value),
        None => err(span, format!("{light} needs '{key}'")),
    }
}

fn point_light(l: &PointLightDesc) -> BResult<Light> {
    let scalar = |a: &Option<Attr<f64>>, d: f64| a.as_ref().map_or(d, |a| a.value.value);
    Ok(Light::Point {
        position: *need(&l.position, l.span, "point_light", "position")?,
        color: *need(&l.color, l.span, "point_light", "color")?,
        constant: scalar(&l.constant, 0.0),
        linear: scalar(&l.linear, 0.0),
        quadratic: scalar(&l.quadratic, 1.0),
    })
}

fn directional_light(l: &DirectionalLightDesc) -> BResult<Light> {
    let d = *need(&l.direction, l.span, "directional_light", "direction")?;
    let color = *need(&l.color, l.span, "directional_light", "color")?;
    let Some(direction) = d.try_normalize() else {
        let span = l.direction.as_ref().map_or(l.span, |a| a.value.span);
        return err(span, "directional_light direction is zero");
    };
    Ok(Light::Directional { direction, color })
}

// ----- materials and textures -----------------------------------------------------------------

impl Builder<'_> {
    fn material(&mut self, m: &MaterialRef, parent: &Material) -> BResult<Arc<Material>> {
        let block = match m {
            MaterialRef::Named(n) => {
                return self.named.get(&n.value).cloned().ok_or_else(|| Located {
                    span: n.span,
                    message: format!("unknown material '{}'", super::lexer::clip(&n.value)),
                });
            }
            MaterialRef::Block(b) => b,
        };
        let mut mat = parent.clone();
        let mut reflective_set = false;
        for p in &block.params {
            let span = p.value.span;
            if p.key.is_scalar() {
                let v = match &p.value.value {
                    MaterialValue::Scalar(s) => ScalarParam::Const(*s),
                    MaterialValue::Map(f) => ScalarParam::Map(self.texture(f, span)?),
                    MaterialValue::Color(_) => {
                        return err(span, format!("'{}' takes a number", p.key.keyword()));
                    }
                };
                match p.key {
                    MaterialKey::Shininess => mat.shininess = v,
                    _ => mat.index = v,
                }
                continue;
            }
            let v = match &p.value.value {
                MaterialValue::Color(c) => ColorParam::Const(*c),
                MaterialValue::Map(f) => ColorParam::Map(self.texture(f, span)?),
                MaterialValue::Scalar(_) => {
                    return err(
                        span,
                        format!("'{}' takes a colour (r, g, b)", p.key.keyword()),
                    );
                }
            };
            match p.key {
                MaterialKey::Emissive => mat.emissive = v,
                MaterialKey::Ambient => mat.ambient = v,
                MaterialKey::Diffuse => mat.diffuse = v,
                MaterialKey::Transmissive => mat.transmissive = v,
                MaterialKey::Reflective => {
                    mat.reflective = v;
                    reflective_set = true;
                }
                _ => {
                    // `reflective` defaults to `specular` unless set earlier in this block.
                    if !reflective_set {
                        mat.reflective = v.clone();
                    }
                    mat.specular = v;
                }
            }
        }
        let mat = Arc::new(mat);
        if let Some(name) = &block.name {
            // `name = "";` (common in exported files) names nothing.
            if !name.value.is_empty() {
                if self.named.contains_key(&name.value) {
                    return err(
                        name.span,
                        format!(
                            "redefinition of material '{}'",
                            super::lexer::clip(&name.value)
                        ),
                    );
                }
                self.named.insert(name.value.clone(), mat.clone());
            }
        }
        Ok(mat)
    }

    /// Adds a file the scene reads to [`Scene::input_files`] (once).
    fn record_input(&mut self, path: &Path) {
        if !self.scene.input_files.iter().any(|p| p == path) {
            self.scene.input_files.push(path.to_path_buf());
        }
    }

    fn texture(&mut self, file: &FileName, span: Span) -> BResult<Arc<Texture>> {
        let shown = file.shown();
        let Some(base) = self.base_dir else {
            return err(
                span,
                format!("cannot load texture '{shown}': textures need a scene file on disk"),
            );
        };
        let path = base.join(file.to_path());
        let fail = |reason: String| Located {
            span,
            message: format!("cannot load texture '{shown}': {reason}"),
        };
        // `t.png`, `./t.png`, `sub/../t.png` and the absolute path are one file, decoded once.
        let path = std::fs::canonicalize(&path).map_err(|e| fail(e.to_string()))?;
        if let Some(t) = self.textures.get(&path) {
            return Ok(t.clone());
        }
        regular_file(&path).map_err(fail)?;
        self.record_input(&path);
        let decoder = image::ImageReader::open(&path)
            .map_err(|e| fail(e.to_string()))?
            .with_guessed_format()
            .map_err(|e| fail(e.to_string()))?
            .into_decoder()
            .map_err(|e| fail(e.to_string()))?;
        // The size is in the header: refuse a huge image before decoding it.
        let (width, height) = image::ImageDecoder::dimensions(&decoder);
        let texels = u64::from(width) * u64::from(height);
        if texels > MAX_TEXELS {
            return Err(fail(format!(
                "{width}x{height} is too large (at most {MAX_TEXELS} texels, e.g. 8192x8192)"
            )));
        }
        let budget = self.limits.max_texels;
        if texels > budget.saturating_sub(self.texels) {
            return Err(fail(format!(
                "{width}x{height} would exceed the scene's texture budget (at most {budget} texels in all textures; {} already loaded)",
                self.texels
            )));
        }
        let img = image::DynamicImage::from_decoder(decoder).map_err(|e| fail(e.to_string()))?;
        // The file's 8-bit RGB, kept as bytes (an RGB8 image is not even copied), bottom row first.
        let rgb = img.into_rgb8();
        let (width, height) = rgb.dimensions();
        let mut bytes = rgb.into_raw();
        flip_rows(&mut bytes, 3 * width as usize);
        let t = Texture::from_rgb8(crate::text::printable_bytes(&file.0), width, height, bytes)
            .ok_or_else(|| fail("the image is empty".into()))?;
        self.texels += texels;
        let t = Arc::new(t);
        self.textures.insert(path, t.clone());
        Ok(t)
    }

    // ----- geometry ---------------------------------------------------------------------------

    fn node(&mut self, n: &Node, parent: DMat4, default: &Arc<Material>) -> BResult<()> {
        match n {
            Node::Primitive(p) => self.primitive(p, parent, default),
            Node::Transform(t) => {
                let local = match &t.kind {
                    TransformKind::Translate(v) => DMat4::from_translation(*v),
                    TransformKind::Rotate { axis, angle } => {
                        let Some(a) = axis.try_normalize() else {
                            return err(t.span, "rotation axis is zero");
                        };
                        DMat4::from_axis_angle(a, *angle)
                    }
                    TransformKind::ScaleUniform(s) => DMat4::from_scale(DVec3::splat(*s)),
                    TransformKind::Scale(v) => DMat4::from_scale(*v),
                    TransformKind::Matrix(rows) => {
                        DMat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose()
                    }
                };
                let world = parent * local;
                if Transform::new(world).is_none() {
                    return err(t.span, refusal(world));
                }
                self.node(&t.child, world, default)
            }
            Node::Group(g) => {
                let mut d = default.clone();
                for item in &g.items {
                    match item {
                        GroupItem::DefaultMaterial(m) => d = self.material(m, &d)?,
                        GroupItem::Node(n) => self.node(n, parent, &d)?,
                    }
                }
                Ok(())
            }
        }
    }

    fn primitive(
        &mut self,
        p: &PrimitiveDesc,
        world: DMat4,
        default: &Arc<Material>,
    ) -> BResult<()> {
        let transform = match &self.last_transform {
            Some(t) if same_bits(&t.world_from_object, &world) => t.clone(),
            _ => {
                let Some(t) = Transform::new(world) else {
                    return err(p.span, refusal(world));
                };
                let t = Arc::new(t);
                self.last_transform = Some(t.clone());
                t
            }
        };
        let mut resolved = Vec::with_capacity(p.materials.len());
        for m in &p.materials {
            resolved.push(self.material(&m.value.value, default)?);
        }
        let material = resolved.last().cloned().unwrap_or_else(|| default.clone());
        let shape = match &p.shape {
            ShapeDesc::Sphere => Shape::Sphere,
            ShapeDesc::Box => Shape::Box,
            ShapeDesc::Square => Shape::Square,
            ShapeDesc::Cylinder { capped } => Shape::Cylinder {
                capped: flag(capped, true),
            },
            ShapeDesc::Cone(c) => {
                let ConeDesc {
                    height,
                    bottom_radius,
                    top_radius,
                    capped,
                } = &**c;
                let h = height.as_ref().map_or(1.0, |a| a.value.value);
                if h <= 0.0 {
                    let span = height.as_ref().map_or(p.span, |a| a.value.span);
                    return err(
                        span,
                        format!("cone height must be positive, found {}", number(h)),
                    );
                }
                let radius = |a: &Option<Attr<f64>>, d: f64| {
                    a.as_ref().map_or(d, |a| a.value.value).abs().max(1e-4)
                };
                Shape::Cone {
                    height: h,
                    bottom_radius: radius(bottom_radius, 1.0),
                    top_radius: radius(top_radius, 0.0),
                    capped: flag(capped, true),
                }
            }
            ShapeDesc::Trimesh(m) => {
                let parent = match m.materials.as_ref().and_then(|v| v.parent) {
                    Some(i) => resolved.get(i).unwrap_or(default).clone(),
                    None => default.clone(),
                };
                Shape::Mesh(Arc::new(self.mesh(m, p.span, &parent)?))
            }
        };
        self.scene.objects.push(Object {
            shape,
            transform,
            material,
            span: p.span,
            name: p
                .name
                .as_ref()
                .map(|a| a.value.value.clone())
                .filter(|n| !n.is_empty()),
        });
        Ok(())
    }

    fn mesh(&mut self, m: &TrimeshDesc, span: Span, parent: &Material) -> BResult<Mesh> {
        if let Some(of) = &m.objfile {
            return self.obj_mesh(m, of, parent);
        }
        let positions = m
            .points
            .as_ref()
            .map_or_else(Vec::new, |a| a.value.value.clone());
        let n = positions.len();
        if n > MAX_MESH_ELEMENTS {
            let at = m.points.as_ref().map_or(span, |a| a.key);
            return err(
                at,
                format!("trimesh has too many points ({n}; at most {MAX_MESH_ELEMENTS})"),
            );
        }
        let count_check = |key: Span, what: &str, count: usize| -> BResult<()> {
            if count != n {
                return err(
                    key,
                    format!("bad trimesh: wrong number of {what}: {count} for {n} points"),
                );
            }
            Ok(())
        };
        let mut triangles = Vec::new();
        if let Some(faces) = &m.faces {
            let faces = &faces.value.value;
            triangles.reserve(faces.len().min(MAX_MESH_ELEMENTS));
            let mut ints = Vec::new();
            for face in faces.iter() {
                let idx = face.value;
                let shown = || {
                    let list: Vec<String> = idx.iter().take(8).map(|&v| number(v)).collect();
                    let more = if idx.len() > 8 { ", ..." } else { "" };
                    format!("({}{more})", list.join(", "))
                };
                if idx.len() < 3 {
                    return err(
                        face.span,
                        format!(
                            "faces must have at least 3 vertices, found {} in {}",
                            idx.len(),
                            shown()
                        ),
                    );
                }
                ints.clear();
                for &v in idx {
                    let i = v.trunc();
                    if i < 0.0 {
                        return err(
                            face.span,
                            format!(
                                "bad face in trimesh: {}: negative index {}",
                                shown(),
                                number(v)
                            ),
                        );
                    }
                    if i >= n as f64 {
                        return err(
                            face.span,
                            format!(
                                "bad face in trimesh: {}: index {} is out of range for {n} points",
                                shown(),
                                number(v)
                            ),
                        );
                    }
                    ints.push(i as u32);
                }
                for k in 1..ints.len() - 1 {
                    triangles.push([ints[0], ints[k], ints[k + 1]]);
                }
                if triangles.len() > MAX_MESH_ELEMENTS {
                    return err(
                        face.span,
                        format!("trimesh has too many triangles (at most {MAX_MESH_ELEMENTS})"),
                    );
                }
            }
        }
        let normals = match &m.normals {
            Some(a) => {
                count_check(a.key, "normals", a.value.value.len())?;
                Some(a.value.value.clone())
            }
            None => None,
        };
        let uvs: Option<Vec<DVec2>> = match &m.texture_uv {
            Some(a) => {
                count_check(a.key, "texture_uv entries", a.value.value.len())?;
                Some(a.value.value.clone())
            }
            None => None,
        };
        let materials = self.vertex_materials(m, n, parent)?;
        let mut mesh = Mesh {
            positions,
            normals,
            materials,
            uvs,
            triangles,
        };
        if m.gennormals.is_some() {
            mesh.generate_normals();
        }
        Ok(mesh)
    }

    /// `materials = (...)`: one per vertex, each inheriting from `parent`.
    fn vertex_materials(
        &mut self,
        m: &TrimeshDesc,
        n: usize,
        parent: &Material,
    ) -> BResult<Option<Vec<Material>>> {
        let Some(v) = &m.materials else {
            return Ok(None);
        };
        if v.list.value.len() != n {
            return err(
                v.key,
                format!(
                    "bad trimesh: wrong number of materials: {} for {n} points",
                    v.list.value.len()
                ),
            );
        }
        let mut out = Vec::with_capacity(n);
        for r in &v.list.value {
            out.push(Arc::unwrap_or_clone(self.material(r, parent)?));
        }
        Ok(Some(out))
    }

    /// A trimesh whose points, faces, normals and texture coordinates come from `objfile`: every
    /// object and group of the OBJ file merged into one mesh, polygons triangulated, one index per
    /// vertex (tobj's `single_index`). OBJ materials (`mtllib`) are ignored: the trimesh's
    /// `material` applies. Errors point at the `objfile` keyword.
    fn obj_mesh(
        &mut self,
        m: &TrimeshDesc,
        of: &Attr<FileName>,
        parent: &Material,
    ) -> BResult<Mesh> {
        let shown = of.value.value.shown();
        let given = [
            ("points", m.points.is_some()),
            ("faces", m.faces.is_some()),
            ("normals", m.normals.is_some()),
            ("texture_uv", m.texture_uv.is_some()),
        ];
        if let Some((word, _)) = given.iter().find(|(_, g)| *g) {
            return err(
                of.key,
                format!("'objfile' cannot be combined with '{word}' in the same trimesh"),
            );
        }
        let Some(base) = self.base_dir else {
            return err(
                of.key,
                format!("cannot load OBJ file '{shown}': objfile needs a scene file on disk"),
            );
        };
        let path = base.join(of.value.value.to_path());
        let fail = |reason: String| Located {
            span: of.key,
            message: format!("cannot load OBJ file '{shown}': {reason}"),
        };
        regular_file(&path).map_err(fail)?;
        self.record_input(&path);
        let file = std::fs::File::open(&path).map_err(|e| fail(e.to_string()))?;
        // The OBJ reader holds a whole line and every element before it returns: its memory is
        // bounded by the file's size, checked first, and by the guard's limits as it reads.
        let size = file.metadata().map_err(|e| fail(e.to_string()))?.len();
        let max = self.limits.max_obj_bytes;
        if size > max {
            return Err(fail(format!(
                "the file is too large ({size} bytes; at most {max})"
            )));
        }
        let mut guard = ObjGuard::new(std::io::BufReader::new(file), &self.limits);
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        };
        // OBJ materials are ignored, so the files `mtllib` names are not even opened.
        let loaded =
            tobj::load_obj_buf(&mut guard, &opts, |_| Err(tobj::LoadError::OpenFileFailed));
        let (models, _materials) = loaded.map_err(|e| match guard.refusal() {
            Some(why) => Located {
                span: of.key,
                message: format!("OBJ file '{shown}' is too large: {why}"),
            },
            None => fail(e.to_string()),
        })?;
        let total: usize = models.iter().map(|md| md.mesh.positions.len() / 3).sum();
        let faces: usize = models.iter().map(|md| md.mesh.indices.len() / 3).sum();
        if total > MAX_MESH_ELEMENTS || faces > MAX_MESH_ELEMENTS {
            return err(
                of.key,
                format!(
                    "OBJ file '{shown}' is too large ({total} points, {faces} triangles; at most {MAX_MESH_ELEMENTS} each)"
                ),
            );
        }
        let has_normals = models.iter().any(|md| !md.mesh.normals.is_empty());
        let has_uvs = models.iter().any(|md| !md.mesh.texcoords.is_empty());
        let mut positions = Vec::with_capacity(total);
        let mut normals = Vec::with_capacity(if has_normals { total } else { 0 });
        let mut uvs = Vec::with_capacity(if has_uvs { total } else { 0 });
        let mut triangles = Vec::with_capacity(faces);
        for md in &models {
            let mesh = &md.mesh;
            let base_index = positions.len();
            let count = mesh.positions.len() / 3;
            positions.extend(
                mesh.positions
                    .chunks_exact(3)
                    .map(|p| DVec3::new(p[0], p[1], p[2])),
            );
            if has_normals {
                // A model without normals gets zero normals: the tracer falls back to the face's.
                if mesh.normals.len() == 3 * count {
                    normals.extend(
                        mesh.normals
                            .chunks_exact(3)
                            .map(|n| DVec3::new(n[0], n[1], n[2])),
                    );
                } else {
                    normals.extend(std::iter::repeat_n(DVec3::ZERO, count));
                }
            }
            if has_uvs {
                if mesh.texcoords.len() == 2 * count {
                    uvs.extend(
                        mesh.texcoords
                            .chunks_exact(2)
                            .map(|t| DVec2::new(t[0], t[1])),
                    );
                } else {
                    uvs.extend(std::iter::repeat_n(DVec2::ZERO, count));
                }
            }
            for t in mesh.indices.chunks_exact(3) {
                if t.iter().any(|&i| i as usize >= count) {
                    return err(
                        of.key,
                        format!(
                            "bad face in OBJ file '{shown}': index out of range for {count} points"
                        ),
                    );
                }
                triangles.push([t[0], t[1], t[2]].map(|i| (i as usize + base_index) as u32));
            }
        }
        if positions.iter().any(|p| !p.is_finite()) {
            return err(
                of.key,
                format!("OBJ file '{shown}' has a non-finite coordinate"),
            );
        }
        let n = positions.len();
        let materials = self.vertex_materials(m, n, parent)?;
        let mut mesh = Mesh {
            positions,
            normals: has_normals.then_some(normals),
            materials,
            uvs: has_uvs.then_some(uvs),
            triangles,
        };
        if m.gennormals.is_some() {
            mesh.generate_normals();
        }
        Ok(mesh)
    }
}

/// Reverses the order of the `row`-byte rows of `bytes`, in place.
fn flip_rows(bytes: &mut [u8], row: usize) {
    if row == 0 {
        return;
    }
    let rows = bytes.len() / row;
    for y in 0..rows / 2 {
        let (top, bottom) = bytes.split_at_mut((rows - 1 - y) * row);
        top[y * row..(y + 1) * row].swap_with_slice(&mut bottom[..row]);
    }
}

/// Whether two matrices are the same bits (`0.0 == -0.0`, but they can give different inverses).
fn same_bits(a: &DMat4, b: &DMat4) -> bool {
    a.to_cols_array().map(f64::to_bits) == b.to_cols_array().map(f64::to_bits)
}

/// Why [`Transform::new`] refused `m`: singular, or so large that its determinant overflows
/// (`scale(1e200, ...)` is not singular, but cannot be inverted in `f64` either).
fn refusal(m: DMat4) -> &'static str {
    if !m.is_finite() || !glam::DMat3::from_mat4(m).determinant().is_finite() {
        "transform is too large to invert (its determinant overflows)"
    } else {
        "transform is singular"
    }
}

/// `Ok` for an existing regular file (symbolic links followed), else the reason. Opening a FIFO
/// can block forever and reading a device may never end, so neither is opened.
fn regular_file(path: &Path) -> Result<(), String> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) if m.is_dir() => Err("is a directory".into()),
        Ok(_) => Err("not a regular file".into()),
        Err(e) => Err(e.to_string()),
    }
}

fn flag(a: &Option<Attr<bool>>, default: bool) -> bool {
    a.as_ref().map_or(default, |a| a.value.value)
}
