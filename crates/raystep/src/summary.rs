//! What a scene contains and which effects it calls for (`raystep check`).
//!
//! "Calls for" is decided from the materials and lights, the same facts the tracer uses to skip
//! work: a reflection ray is spawned only where `kr != 0`, a refraction ray only where `kt != 0`,
//! and shadow rays only when there are lights and objects to cast shadows.

use std::collections::{BTreeMap, HashSet};
use std::sync::Arc;

use crate::material::{ColorParam, Material, ScalarParam};
use crate::scene::{Light, Scene, Shape};

/// Counts and effects of one scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Objects by kind name, sorted.
    pub objects: BTreeMap<&'static str, usize>,
    /// Objects in all.
    pub object_count: usize,
    /// Triangles of all meshes.
    pub triangles: usize,
    /// Point lights.
    pub point_lights: usize,
    /// Directional lights.
    pub directional_lights: usize,
    /// Whether any ambient light is set.
    pub has_ambient: bool,
    /// Distinct materials (by value; a texture map by its file).
    pub materials: usize,
    /// Which effects the scene calls for.
    pub effects: Effects,
}

/// The effects a scene calls for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Effects {
    /// Some light can be shadowed (there is a light and an object).
    pub shadows: bool,
    /// Some transmissive object lets shadow rays through, tinted.
    pub transparent_shadows: bool,
    /// Some material is reflective.
    pub reflection: bool,
    /// Some material is transmissive.
    pub refraction: bool,
    /// Some material is texture-mapped.
    pub textures: bool,
    /// Some mesh has per-vertex materials.
    pub per_vertex_materials: bool,
    /// Some material is emissive.
    pub emissive: bool,
}

impl Effects {
    /// Names of the effects that are on, in a fixed order.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        for (on, name) in [
            (self.shadows, "shadows"),
            (self.transparent_shadows, "transparent shadows"),
            (self.reflection, "reflection"),
            (self.refraction, "refraction"),
            (self.textures, "textures"),
            (self.per_vertex_materials, "per-vertex materials"),
            (self.emissive, "emissive surfaces"),
        ] {
            if on {
                v.push(name);
            }
        }
        v
    }
}

fn all_materials(scene: &Scene) -> Vec<&Material> {
    let mut v = Vec::new();
    for o in &scene.objects {
        v.push(&*o.material);
        if let Shape::Mesh(m) = &o.shape {
            if let Some(ms) = &m.materials {
                v.extend(ms.iter());
            }
        }
    }
    v
}

/// Equal for materials that are equal, with texture maps equal when they are one file (the reader
/// loads a file once): per parameter, a tag and the constant's bits (zero's sign dropped, since
/// `-0.0 == 0.0`) or the texture's address.
fn material_key(m: &Material) -> [u64; 32] {
    let bits = |x: f64| (x + 0.0).to_bits();
    let mut key = [0; 32];
    let colors = [
        &m.emissive,
        &m.ambient,
        &m.specular,
        &m.diffuse,
        &m.reflective,
        &m.transmissive,
    ];
    for (k, p) in colors.into_iter().enumerate() {
        key[4 * k..4 * k + 4].copy_from_slice(&match p {
            ColorParam::Const(c) => [0, bits(c.x), bits(c.y), bits(c.z)],
            ColorParam::Map(t) => [1, Arc::as_ptr(t) as u64, 0, 0],
        });
    }
    for (k, p) in [&m.shininess, &m.index].into_iter().enumerate() {
        key[24 + 4 * k..28 + 4 * k].copy_from_slice(&match p {
            ScalarParam::Const(s) => [0, bits(*s), 0, 0],
            ScalarParam::Map(t) => [1, Arc::as_ptr(t) as u64, 0, 0],
        });
    }
    key
}

/// The summary of `scene`.
pub fn summarize(scene: &Scene) -> Summary {
    let mut s = Summary {
        object_count: scene.objects.len(),
        ..Default::default()
    };
    for o in &scene.objects {
        *s.objects.entry(o.shape.kind_name()).or_default() += 1;
        if let Shape::Mesh(m) = &o.shape {
            s.triangles += m.triangles.len();
            s.effects.per_vertex_materials |= m.materials.is_some();
        }
    }
    for l in &scene.lights {
        match l {
            Light::Point { .. } => s.point_lights += 1,
            Light::Directional { .. } => s.directional_lights += 1,
        }
    }
    s.has_ambient = scene.ambient != glam::DVec3::ZERO;
    let mats = all_materials(scene);
    // Hashed, not compared pairwise: a scene may have a million materials.
    let distinct: HashSet<[u64; 32]> = mats.iter().map(|m| material_key(m)).collect();
    s.materials = distinct.len();
    let lit = !scene.lights.is_empty() && !scene.objects.is_empty();
    let transmits = mats.iter().any(|m| !m.transmissive.is_zero());
    s.effects.shadows = lit;
    s.effects.transparent_shadows = lit && transmits;
    s.effects.reflection = mats.iter().any(|m| !m.reflective.is_zero());
    s.effects.refraction = transmits;
    s.effects.textures = mats.iter().any(|m| m.uses_texture());
    s.effects.emissive = mats.iter().any(|m| !m.emissive.is_zero());
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse::parse_scene;

    fn materials(body: &str) -> usize {
        let src = format!("SBT-raytracer 1.0\n{body}");
        summarize(&parse_scene(&src, "t.ray", None).unwrap()).materials
    }

    #[test]
    fn materials_are_counted_by_value() {
        // The default, then red written twice (two blocks, one value).
        let red = "material = { diffuse = (1, 0, 0); }";
        assert_eq!(
            materials(&format!("sphere {{}}\nbox {{ {red} }}\nsquare {{ {red} }}")),
            2
        );
        // -0 is 0: a block of zeros is the default.
        assert_eq!(
            materials("sphere {}\nbox { material = { diffuse = (-0, 0, 0); } }"),
            1
        );
        // Each parameter counts, scalars too.
        assert_eq!(
            materials(
                "sphere { material = { shininess = 2; } }\nsphere { material = { index = 2; } }\n\
                 sphere { material = { ambient = (0, 0, 1); } }\nsphere { material = { emissive = (0, 0, 1); } }"
            ),
            4
        );
        // Per-vertex materials are materials of the scene.
        let mesh = "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,2));\n\
                    materials = ({ diffuse = (0,1,0); }, { diffuse = (0,1,0); }, { diffuse = (0,0,1); }); }";
        assert_eq!(materials(mesh), 3);
    }
}
