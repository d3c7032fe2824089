//! The named quantities of a node a `value` or `quadratic` claim compares.

use super::*;

/// The quantities a `quadratic` claim may compare.
pub const QUADRATIC: &[&str] = &["a", "b", "c", "disc", "root0", "root1"];

/// The quantities a `value` claim may compare (a light's term takes a suffix: `ndotl.L1`).
pub const QUANTITIES: &[&str] = &[
    "t",
    "crossing_t",
    "cos_i",
    "sin2_t",
    "theta_i",
    "theta_t",
    "ndotl",
    "fdist",
    "ambient",
    "color",
    "kr",
    "kt",
    "fresnel",
    "absorbed",
    "depth",
    "nodes",
    "u",
    "v",
    "ng_x",
    "ng_y",
    "ng_z",
    "ngdotl",
    "alpha",
    "beta",
    "gamma",
    "a",
    "b",
    "c",
    "disc",
    "root0",
    "root1",
    "image_x",
    "image_y",
];

/// A number the tree records for node `id`: hit `t`; the smallest `t` at which a shadow ray
/// crosses a surface (`crossing_t`); the refraction's `cos_i`, `sin2_t` and Snell's angles
/// `theta_i`, `theta_t` in degrees (`theta_t` is 90 on TIR); light j's `ndotl.Lj` and `fdist.Lj`;
/// and the largest channel of the `ambient` term, the node's `color` (a shadow ray's
/// attenuation), `kr`, `kt`, the Fresnel reflectance `fresnel` and Beer's `absorbed` factor.
/// `depth` is the ray's depth, `nodes` the number of rays in the whole tree (any id), `u` and `v`
/// the hit's texture coordinates and `ng_x`, `ng_y`, `ng_z` its geometric normal's components,
/// `ngdotl.Lj` that normal's N.L (the flat face's, where `ndotl` is the shading normal's) and
/// `alpha`, `beta`, `gamma` a triangle hit's barycentric coordinates.
/// The lecture's quantities ([`crate::quantities`]): a sphere hit's quadratic `a`, `b`, `c`,
/// `disc` and roots `root0 <= root1`; a primary ray's image-plane `image_x`, `image_y`.
pub fn quantity(world: &World, tree: &PixelTree, id: &str, q: &str) -> Result<f64, String> {
    if q == "nodes" {
        return Ok(tree.nodes.len() as f64);
    }
    let n = tree.node(id).ok_or_else(|| format!("no node {id}"))?;
    let missing = || format!("{id} has no {q}");
    let (name, light) = match q.split_once('.') {
        Some((name, l)) => (
            name,
            Some(
                l.trim_start_matches('L')
                    .parse::<usize>()
                    .ok()
                    .filter(|&j| j >= 1)
                    .ok_or_else(|| format!("'{q}': expected QUANTITY.Lj"))?
                    - 1,
            ),
        ),
        None => (q, None),
    };
    let term = || {
        let j = light.unwrap_or(0);
        n.lights
            .iter()
            .find(|(t, _)| t.light == j)
            .map(|(t, _)| *t)
            .ok_or_else(missing)
    };
    Ok(match name {
        "t" => n.hit.ok_or_else(missing)?.hit.t,
        "crossing_t" => n
            .crossings
            .iter()
            .map(|c| c.t)
            .reduce(f64::min)
            .ok_or_else(missing)?,
        "cos_i" => n.refract.ok_or_else(missing)?.cos_i,
        "sin2_t" => n.refract.ok_or_else(missing)?.sin2_t,
        "theta_i" => n
            .refract
            .ok_or_else(missing)?
            .cos_i
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees(),
        "theta_t" => n
            .refract
            .ok_or_else(missing)?
            .sin2_t
            .clamp(0.0, 1.0)
            .sqrt()
            .asin()
            .to_degrees(),
        "ndotl" => term()?.n_dot_l,
        "fdist" => term()?.distance_attenuation,
        "ambient" => n.local.ok_or_else(missing)?.1.max_element(),
        "color" => n.color.max_element(),
        "kr" => n.reflect.ok_or_else(missing)?.kr.max_element(),
        "kt" => n.refract.ok_or_else(missing)?.kt.max_element(),
        "fresnel" => n
            .refract
            .and_then(|r| r.fresnel)
            .or_else(|| n.reflect.and_then(|r| r.fresnel))
            .ok_or_else(missing)?,
        "absorbed" => n.absorption.ok_or_else(missing)?.factor.max_element(),
        "depth" => f64::from(n.start.depth),
        "u" => n.hit.ok_or_else(missing)?.hit.uv.x,
        "v" => n.hit.ok_or_else(missing)?.hit.uv.y,
        "ng_x" => n.hit.ok_or_else(missing)?.hit.geometric_normal.x,
        "ng_y" => n.hit.ok_or_else(missing)?.hit.geometric_normal.y,
        "ng_z" => n.hit.ok_or_else(missing)?.hit.geometric_normal.z,
        // The flat face's own N.L, beside the shading normal's `ndotl`.
        "ngdotl" => n
            .hit
            .ok_or_else(missing)?
            .hit
            .geometric_normal
            .dot(term()?.l),
        "alpha" | "beta" | "gamma" => {
            let b = n
                .hit
                .ok_or_else(missing)?
                .hit
                .triangle
                .ok_or_else(missing)?
                .bary;
            b[match name {
                "alpha" => 0,
                "beta" => 1,
                _ => 2,
            }]
        }
        "a" | "b" | "c" | "disc" | "root0" | "root1" => {
            let qd = crate::quantities::of_node(world, tree, n)
                .quadratic
                .ok_or_else(missing)?;
            match name {
                "a" => qd.a,
                "b" => qd.b,
                "c" => qd.c,
                "disc" => qd.discriminant,
                "root0" => qd.roots.ok_or_else(missing)?.0,
                _ => qd.roots.ok_or_else(missing)?.1,
            }
        }
        "image_x" | "image_y" => {
            let ip = crate::quantities::of_node(world, tree, n)
                .image_plane
                .ok_or_else(missing)?;
            if name == "image_x" { ip.x } else { ip.y }
        }
        _ => return Err(format!("unknown quantity '{q}'")),
    })
}
