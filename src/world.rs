//! A scene prepared for tracing: a BVH over every mesh's triangles and a top-level BVH over the
//! objects' world bounds. Rays enter each object through its inverse matrix (the lecture's
//! "apply M^-1 to the ray first"), are intersected in local space with a unit direction, and
//! leave with `t_world = t_local / |M^-1 d|` and the normal transformed by `M^-T`.

use glam::{DVec2, DVec3};

use crate::bvh::Bvh;
use crate::geometry::{self, Aabb, LocalHit, Ray, TriangleHit};
use crate::material::Shading;
use crate::mesh::Mesh;
use crate::scene::{Object, Scene, Shape};

/// A triangle ready for Möller-Trumbore: one vertex and two edges.
#[derive(Debug, Clone, Copy)]
struct Tri {
    a: DVec3,
    e1: DVec3,
    e2: DVec3,
}

#[derive(Debug, Clone, Default)]
struct MeshAccel {
    bvh: Bvh,
    tris: Vec<Tri>,
}

/// A closest hit in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// World-space ray parameter.
    pub t: f64,
    /// Index into `Scene::objects`.
    pub object: u32,
    pub point: DVec3,
    /// Unit geometric normal in world space (outward, or facing the ray for two-sided surfaces).
    pub geometric_normal: DVec3,
    /// Unit shading normal in world space: the geometric one, or the Phong-interpolated one on a
    /// mesh with vertex normals. The course shades, reflects, refracts and decides inside/outside
    /// with this one.
    pub normal: DVec3,
    pub uv: DVec2,
    pub triangle: Option<TriangleHit>,
}

#[derive(Debug, Clone)]
pub struct World {
    pub scene: Scene,
    top: Bvh,
    meshes: Vec<Option<MeshAccel>>,
    /// Whether any material can transmit light (decides how shadow rays are traced).
    pub has_transmissive: bool,
}

/// Local-space bounds of a primitive.
fn local_bounds(shape: &Shape) -> Aabb {
    match shape {
        Shape::Sphere => Aabb::new(DVec3::splat(-1.0), DVec3::splat(1.0)),
        Shape::Box => Aabb::new(DVec3::splat(-0.5), DVec3::splat(0.5)),
        Shape::Square => Aabb::new(DVec3::new(-0.5, -0.5, 0.0), DVec3::new(0.5, 0.5, 0.0)),
        Shape::Cylinder { .. } => Aabb::new(DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 1.0)),
        Shape::Cone { height, bottom_radius, top_radius, .. } => {
            let r = bottom_radius.max(*top_radius);
            Aabb::new(DVec3::new(-r, -r, 0.0), DVec3::new(r, r, *height))
        }
        Shape::Mesh(m) => m.positions.iter().fold(Aabb::EMPTY, |b, p| b.grow(*p)),
    }
}

fn world_bounds(o: &Object, mesh: Option<&MeshAccel>) -> Aabb {
    let local = mesh.map_or_else(|| local_bounds(&o.shape), |m| m.bvh.bounds());
    if local.is_empty() {
        return local;
    }
    let b = local.corners().iter().fold(Aabb::EMPTY, |b, c| b.grow(o.transform.point_to_world(*c)));
    // Pad by a relative hair so that rounding in the transform never culls a grazing hit.
    let pad = (b.max - b.min).max_element().max(b.max.abs().max_element()) * 1e-12;
    Aabb::new(b.min - pad, b.max + pad)
}

fn build_mesh(m: &Mesh) -> MeshAccel {
    let tris: Vec<Tri> = m
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            Tri { a, e1: b - a, e2: c - a }
        })
        .collect();
    let bounds: Vec<Aabb> = m
        .triangles
        .iter()
        .map(|t| t.iter().fold(Aabb::EMPTY, |b, &i| b.grow(m.positions[i as usize])))
        .collect();
    MeshAccel { bvh: Bvh::build(&bounds), tris }
}

impl World {
    pub fn new(scene: Scene) -> World {
        let meshes: Vec<Option<MeshAccel>> = scene
            .objects
            .iter()
            .map(|o| match &o.shape {
                Shape::Mesh(m) => Some(build_mesh(m)),
                _ => None,
            })
            .collect();
        let bounds: Vec<Aabb> =
            scene.objects.iter().zip(&meshes).map(|(o, m)| world_bounds(o, m.as_ref())).collect();
        let top = Bvh::build(&bounds);
        let has_transmissive = scene.objects.iter().any(|o| {
            !o.material.transmissive.is_zero()
                || match &o.shape {
                    Shape::Mesh(m) => m
                        .materials
                        .as_ref()
                        .is_some_and(|ms| ms.iter().any(|mm| !mm.transmissive.is_zero())),
                    _ => false,
                }
        });
        World { scene, top, meshes, has_transmissive }
    }

    /// Triangles in all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().flatten().map(|m| m.tris.len()).sum()
    }

    /// Bytes used by the acceleration structures (BVHs and prepared triangles).
    pub fn accel_bytes(&self) -> usize {
        self.top.memory_bytes()
            + self
                .meshes
                .iter()
                .flatten()
                .map(|m| m.bvh.memory_bytes() + m.tris.len() * std::mem::size_of::<Tri>())
                .sum::<usize>()
    }

    /// Intersects one object; `t_min` is in the object's local units (the course's convention),
    /// `t_max` in world units. Returns the world `t`, the local hit and the ray's local scale.
    #[inline]
    fn intersect_object(&self, index: u32, ray: &Ray, t_min: f64, t_max: f64) -> Option<(f64, LocalHit, Option<TriangleHit>)> {
        let obj = &self.scene.objects[index as usize];
        let (o, d, len) = if obj.transform.is_identity {
            (ray.origin, ray.dir, 1.0)
        } else {
            let o = obj.transform.point_to_object(ray.origin);
            let d = obj.transform.vector_to_object(ray.dir);
            let len = d.length();
            if !(len > 0.0 && len.is_finite()) {
                return None;
            }
            (o, d / len, len)
        };
        let t_max_local = t_max * len;
        let (hit, tri) = match &obj.shape {
            Shape::Sphere => (geometry::intersect_sphere(o, d, t_min)?, None),
            Shape::Box => (geometry::intersect_box(o, d, t_min)?, None),
            Shape::Square => (geometry::intersect_square(o, d, t_min)?, None),
            Shape::Cylinder { capped } => (geometry::intersect_cylinder(o, d, t_min, *capped)?, None),
            Shape::Cone { height, bottom_radius, top_radius, capped } => (
                geometry::intersect_cone(o, d, t_min, *height, *bottom_radius, *top_radius, *capped)?,
                None,
            ),
            Shape::Mesh(mesh) => {
                let acc = self.meshes[index as usize].as_ref()?;
                let mut best: Option<(f64, u32, f64, f64)> = None;
                acc.bvh.closest(o, d, t_max_local, |p, tmax| {
                    let tr = &acc.tris[p as usize];
                    let (t, b, g) = geometry::intersect_triangle(o, d, tr.a, tr.e1, tr.e2, t_min, tmax)?;
                    if best.is_none_or(|bb| t < bb.0) {
                        best = Some((t, p, b, g));
                    }
                    Some(t)
                });
                let (t, p, beta, gamma) = best?;
                let bary = [1.0 - beta - gamma, beta, gamma];
                let tri = &acc.tris[p as usize];
                let idx = mesh.triangles[p as usize];
                let normal = match &mesh.normals {
                    Some(ns) => {
                        let n = ns[idx[0] as usize] * bary[0] + ns[idx[1] as usize] * bary[1] + ns[idx[2] as usize] * bary[2];
                        if n.length_squared() > 0.0 { n } else { tri.e1.cross(tri.e2) }
                    }
                    None => tri.e1.cross(tri.e2),
                };
                let uv = match &mesh.uvs {
                    Some(uvs) => uvs[idx[0] as usize] * bary[0] + uvs[idx[1] as usize] * bary[1] + uvs[idx[2] as usize] * bary[2],
                    None => DVec2::new(beta, gamma),
                };
                (LocalHit { t, normal, uv }, Some(TriangleHit { triangle: p, bary }))
            }
        };
        let t = hit.t / len;
        (t < t_max && t.is_finite()).then_some((t, hit, tri))
    }

    /// Completes a local hit into a world-space [`Hit`].
    fn finish(&self, index: u32, ray: &Ray, t: f64, local: LocalHit, tri: Option<TriangleHit>) -> Hit {
        let obj = &self.scene.objects[index as usize];
        let to_world = |n: DVec3| {
            let w = if obj.transform.is_identity { n } else { obj.transform.normal_to_world * n };
            w.try_normalize().unwrap_or(DVec3::Z)
        };
        let normal = to_world(local.normal);
        let geometric_normal = match (&obj.shape, tri) {
            (Shape::Mesh(_), Some(th)) => {
                let acc = self.meshes[index as usize].as_ref().expect("mesh has accel");
                let tr = &acc.tris[th.triangle as usize];
                to_world(tr.e1.cross(tr.e2))
            }
            _ => normal,
        };
        Hit {
            t,
            object: index,
            point: ray.at(t),
            geometric_normal,
            normal,
            uv: local.uv,
            triangle: tri,
        }
    }

    /// The closest hit with local `t > t_min` and world `t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let mut best: Option<(u32, f64, LocalHit, Option<TriangleHit>)> = None;
        self.top.closest(ray.origin, ray.dir, t_max, |i, tmax| {
            let (t, h, tri) = self.intersect_object(i, ray, t_min, tmax)?;
            if best.as_ref().is_none_or(|b| t < b.1) {
                best = Some((i, t, h, tri));
            }
            Some(t)
        });
        let (i, t, h, tri) = best?;
        Some(self.finish(i, ray, t, h, tri))
    }

    /// Whether anything lies on the ray within local `t > t_min` and world `t < t_max` (any hit;
    /// for shadow rays in scenes where nothing transmits).
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<u32> {
        let mut found = None;
        self.top.any(ray.origin, ray.dir, t_max, |i| {
            if self.intersect_object(i, ray, t_min, t_max).is_some() {
                found = Some(i);
                true
            } else {
                false
            }
        });
        found
    }

    /// The material of a hit, evaluated: textures at the hit's uv, per-vertex materials blended by
    /// the barycentric weights.
    pub fn shading(&self, hit: &Hit) -> Shading {
        let obj = &self.scene.objects[hit.object as usize];
        if let (Shape::Mesh(m), Some(th)) = (&obj.shape, hit.triangle) {
            if let Some(ms) = &m.materials {
                let idx = m.triangles[th.triangle as usize];
                let s = idx.map(|i| ms[i as usize].eval(hit.uv));
                return Shading::blend([&s[0], &s[1], &s[2]], th.bary);
            }
        }
        obj.material.eval(hit.uv)
    }
}
