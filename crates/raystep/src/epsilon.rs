//! The epsilon policy: how a ray spawned at a surface avoids finding that surface again.
//!
//! Every secondary ray (reflected, refracted, shadow, and a shadow ray continued past a glass
//! surface) is made by [`EpsilonPolicy::spawn`], which owns the three decisions pbrt's `SpawnRay`
//! owns: the lower bound `t_min` on the ray parameter, whether the origin moves off the surface,
//! and to which side (the side the direction leaves by, from the sign of `d . N`).

use glam::DVec3;

use crate::geometry::Ray;

/// The course's `RAY_EPSILON`: spawned rays accept hits with `t > 1e-5`, in the local units of the
/// object tested (the intersection routines apply it where the sample solution does).
pub const COURSE_EPSILON: f64 = 1e-5;

/// Relative offset of the `Auto` policy: far above the rounding error of a hit point (a few ulps,
/// ~1e-16 relative to the largest coordinate in play), far below the feature sizes of a scene
/// translated far from the origin (`tests/stability_scale.rs` measures why 1e-13).
pub const AUTO_OFFSET: f64 = 1e-13;

/// How spawned rays avoid finding their own surface again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EpsilonPolicy {
    /// The course's fixed `t > 1e-5` (local units), origin exactly at the hit point.
    Course,
    /// `t > 0`: no protection, to show shadow acne.
    Zero,
    /// A fixed `t > value` (local units).
    Fixed(f64),
    /// Origin offset along the normal by `AUTO_OFFSET * max(|Q|_inf, 1e-300)`, then `t > 0`.
    Auto,
}

impl EpsilonPolicy {
    /// The lower bound on `t` for rays traced under this policy.
    #[inline]
    pub fn t_min(self) -> f64 {
        match self {
            EpsilonPolicy::Course => COURSE_EPSILON,
            EpsilonPolicy::Zero | EpsilonPolicy::Auto => 0.0,
            EpsilonPolicy::Fixed(v) => v,
        }
    }

    /// The policy's name as the command line spells it (`course`, `zero`, `auto` or the number).
    pub fn name(self) -> String {
        match self {
            EpsilonPolicy::Course => "course".into(),
            EpsilonPolicy::Zero => "zero".into(),
            EpsilonPolicy::Auto => "auto".into(),
            EpsilonPolicy::Fixed(v) => format!("{v}"),
        }
    }

    /// A ray from the eye (or any point off every surface): never moved.
    #[inline]
    pub fn unmoved(self, origin: DVec3, dir: DVec3) -> SpawnedRay {
        SpawnedRay {
            ray: Ray::new(origin, dir),
            t_min: self.t_min(),
            moved_from: None,
        }
    }

    /// A ray leaving the surface point `q` (normal `n`, either orientation) along `dir`. Under
    /// `Auto` the origin moves off the surface to the side `dir` leaves by.
    #[inline]
    pub fn spawn(self, q: DVec3, n: DVec3, dir: DVec3) -> SpawnedRay {
        let origin = match self {
            EpsilonPolicy::Auto => {
                let side = if dir.dot(n) > 0.0 { 1.0 } else { -1.0 };
                let scale = q.abs().max_element().max(1e-300);
                q + side * AUTO_OFFSET * scale * n
            }
            _ => return self.unmoved(q, dir),
        };
        SpawnedRay {
            ray: Ray::new(origin, dir),
            t_min: self.t_min(),
            moved_from: Some(q),
        }
    }
}

/// A ray ready to trace, with its `t_min`, and where it was spawned if the policy moved it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpawnedRay {
    /// The ray traced.
    pub ray: Ray,
    /// Hits count only beyond this `t` (local units).
    pub t_min: f64,
    /// The point the ray was spawned from, when its origin was moved off it.
    pub moved_from: Option<DVec3>,
}

impl SpawnedRay {
    /// The point the ray was spawned from (the hit point, or the eye).
    #[inline]
    pub fn from(&self) -> DVec3 {
        self.moved_from.unwrap_or(self.ray.origin)
    }

    /// The origin actually used, if the policy moved it.
    #[inline]
    pub fn offset(&self) -> Option<DVec3> {
        self.moved_from.map(|_| self.ray.origin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_policies() {
        assert_eq!(EpsilonPolicy::Course.t_min(), 1e-5);
        assert_eq!(EpsilonPolicy::Zero.t_min(), 0.0);
        assert_eq!(EpsilonPolicy::Fixed(0.5).t_min(), 0.5);
        assert_eq!(EpsilonPolicy::Auto.t_min(), 0.0);
    }

    #[test]
    fn auto_moves_the_origin_to_the_side_the_ray_leaves_by() {
        let q = DVec3::new(0.0, 0.0, 1e6);
        let n = DVec3::Z;
        let out = EpsilonPolicy::Auto.spawn(q, n, DVec3::new(1.0, 0.0, 1.0).normalize());
        let into = EpsilonPolicy::Auto.spawn(q, n, DVec3::new(1.0, 0.0, -1.0).normalize());
        // 1e-13 relative to the largest coordinate, 1e6: 1e-7 along the normal.
        assert!(
            (out.ray.origin.z - q.z - 1e-7).abs() < 1e-9,
            "{}",
            out.ray.origin
        );
        assert!(
            (into.ray.origin.z - q.z + 1e-7).abs() < 1e-9,
            "{}",
            into.ray.origin
        );
        assert_eq!(out.offset(), Some(out.ray.origin));
        assert_eq!((out.from(), out.t_min, into.t_min), (q, 0.0, 0.0));
        // The course never moves an origin; its bound is 1e-5.
        let course = EpsilonPolicy::Course.spawn(q, n, DVec3::Z);
        assert_eq!(
            (course.ray.origin, course.offset(), course.t_min),
            (q, None, 1e-5)
        );
        assert_eq!(course.from(), q);
    }
}
