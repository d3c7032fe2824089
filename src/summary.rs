//! What a scene contains and which effects it calls for (`raystep check`).
//!
//! "Calls for" is decided from the materials and lights, the same facts the tracer uses to skip
//! work: a reflection ray is spawned only where `kr != 0`, a refraction ray only where `kt != 0`,
//! and shadow rays only when there are lights and objects to cast shadows.

use std::collections::BTreeMap;

use crate::material::Material;
use crate::scene::{Light, Scene, Shape};

/// Counts and effects of one scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Objects by kind name, sorted.
    pub objects: BTreeMap<&'static str, usize>,
    pub object_count: usize,
    pub triangles: usize,
    pub point_lights: usize,
    pub directional_lights: usize,
    pub has_ambient: bool,
    /// Distinct materials (by value).
    pub materials: usize,
    pub effects: Effects,
}

/// The effects a scene calls for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Effects {
    pub shadows: bool,
    pub transparent_shadows: bool,
    pub reflection: bool,
    pub refraction: bool,
    pub textures: bool,
    pub per_vertex_materials: bool,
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
        v.push(&o.material);
        if let Shape::Mesh(m) = &o.shape {
            if let Some(ms) = &m.materials {
                v.extend(ms.iter());
            }
        }
    }
    v
}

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
    let mut distinct: Vec<&Material> = Vec::new();
    for m in &mats {
        if !distinct.contains(m) {
            distinct.push(m);
        }
    }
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
