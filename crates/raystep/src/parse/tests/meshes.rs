//! Meshes: errors, triangulation, normals, uvs and per-vertex materials.

use super::*;

// ----- meshes ------------------------------------------------------------------------------------

const TRI: &str = "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); ";

#[test]
fn mesh_errors() {
    assert_err(
        &format!("{TRI}faces = ((0,1,3)); }}"),
        2,
        56,
        "bad face in trimesh: (0, 1, 3): index 3 is out of range for 3 points",
    );
    assert_err(
        &format!("{TRI}faces = ((0,-1,2)); }}"),
        2,
        56,
        "bad face in trimesh: (0, -1, 2): negative index -1",
    );
    assert_err(
        &format!("{TRI}faces = ((0,1)); }}"),
        2,
        56,
        "faces must have at least 3 vertices, found 2",
    );
    assert_err(
        &format!("{TRI}normals = ((0,0,1)); }}"),
        2,
        47,
        "bad trimesh: wrong number of normals: 1 for 3 points",
    );
    assert_err(
        &format!("{TRI}texture_uv = ((0,0)); }}"),
        2,
        47,
        "wrong number of texture_uv entries: 1 for 3 points",
    );
    assert_err(
        &format!("{TRI}materials = ({{}}); }}"),
        2,
        47,
        "wrong number of materials: 1 for 3 points",
    );
    // Faces before points are fine, but a face is checked against the final point count.
    assert_err(
        "trimesh { faces = ((0,1,2)); }",
        2,
        20,
        "index 0 is out of range for 0 points",
    );
}

#[test]
fn fan_triangulation_and_faces_before_points() {
    let s = scene(
        "polymesh { faces = ((0,1,2,3,4), (4,3,2)); \
         points = ((0,0,0),(1,0,0),(1,1,0),(0.5,1.5,0),(0,1,0)); }",
    );
    let m = mesh_of(only_object(&s));
    assert_eq!(
        m.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 2]]
    );
    assert_eq!(m.positions.len(), 5);
    assert_eq!(m.positions[3], DVec3::new(0.5, 1.5, 0.0));
    assert!(m.normals.is_none() && m.materials.is_none() && m.uvs.is_none());
    // Indices are truncated like C's (int) cast.
    let s = scene(&format!("{TRI}faces = ((0.9, 1.5, 2.99)); }}"));
    assert_eq!(mesh_of(only_object(&s)).triangles, vec![[0, 1, 2]]);
}

#[test]
fn gennormals_uses_the_unit_face_normals_of_adjacent_faces() {
    // Face (0,1,2) has normal +z, face (0,3,1) has normal +y; vertices 0 and 1 share both.
    let s = scene(
        "trimesh { gennormals; points = ((0,0,0),(1,0,0),(0,1,0),(0,0,1)) \
         faces = ((0,1,2),(0,3,1)) }",
    );
    let m = mesh_of(only_object(&s));
    let n = m.normals.clone().unwrap();
    // Directions by hand (whether `Mesh::generate_normals` renormalizes is the mesh module's call;
    // the 2014 skeleton's average would be (0, 0.5, 0.5) for vertex 0).
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert_close(n[0].normalize(), DVec3::new(0.0, h, h));
    assert_close(n[1].normalize(), DVec3::new(0.0, h, h));
    assert_close(n[2].normalize(), DVec3::Z);
    assert_close(n[3].normalize(), DVec3::Y);
    // And exactly what the mesh module computes for the same triangles.
    let mut expected = crate::mesh::Mesh {
        positions: m.positions.clone(),
        triangles: vec![[0, 1, 2], [0, 3, 1]],
        ..Default::default()
    };
    expected.generate_normals();
    assert_eq!(m.normals, expected.normals);
    assert_eq!(m.triangles, expected.triangles);
}

#[test]
fn given_normals_and_uvs_are_stored_as_written() {
    let s = scene(&format!(
        "{TRI}normals = ((0,0,2),(0,0,1),(1,1,1)); texture_uv = ((0,0),(1,0),(0.5,1)); faces = ((0,1,2)); }}"
    ));
    let m = mesh_of(only_object(&s));
    let n = m.normals.as_ref().unwrap();
    assert_eq!(n[0], DVec3::new(0.0, 0.0, 2.0));
    assert_eq!(n[2], DVec3::ONE);
    assert_eq!(m.uvs.as_ref().unwrap()[2], DVec2::new(0.5, 1.0));
}

#[test]
fn vertex_materials_inherit_from_the_mesh_material_before_them() {
    let s = scene(&format!(
        "{TRI}material = {{ diffuse = (1,0,0); }} \
         materials = ({{ specular = (0,1,0); }}, {{ }}, {{ diffuse = (0,0,1); }}); faces = ((0,1,2)); }}"
    ));
    let o = only_object(&s);
    let mats = mesh_of(o).materials.as_ref().unwrap();
    assert_eq!(konst(&mats[0].diffuse), DVec3::X);
    assert_eq!(konst(&mats[0].specular), DVec3::Y);
    assert_eq!(konst(&mats[0].reflective), DVec3::Y);
    assert_eq!(konst(&mats[1].diffuse), DVec3::X);
    assert_eq!(konst(&mats[2].diffuse), DVec3::Z);
    assert_eq!(konst(&o.material.diffuse), DVec3::X);
    // `materials` before `material`: the vertex materials start from the default.
    let s = scene(&format!(
        "{TRI}materials = ({{}}, {{}}, {{}}); material = {{ diffuse = (1,0,0); }} }}"
    ));
    let o = only_object(&s);
    assert_eq!(
        konst(&mesh_of(o).materials.as_ref().unwrap()[0].diffuse),
        DVec3::ZERO
    );
    assert_eq!(konst(&o.material.diffuse), DVec3::X);
}
