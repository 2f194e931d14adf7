//! Motion blur: the shutter interval and the time-stepped vertex positions of moving
//! meshes (`[camera] shutter`, `[mesh.motion]`, see [`super::file::MotionDesc`]).
//!
//! Time inside the renderer is the shutter fraction `s ∈ [0, 1]` (0 = open). A moving
//! scene keeps its vertices at `K` time steps `s_k = k/(K−1)`; all backends interpolate
//! linearly between them ([`crate::visibility::motion`]), so a rotation is traced as `K−1`
//! chords of its arc. `Scene::positions` stays the shutter-open geometry, which VPL
//! generation uses (VPLs are deposited at shutter open: see docs/methods.md, "Motion blur").

use super::file::{Checker, MotionDesc};
use crate::util::error::Result;
use crate::visibility::TimeSteps;
use glam::{Quat, Vec3};
use std::ops::Range;
use toml::Spanned;

/// Degrees of rotation per time step when `steps` is not given.
pub const DEGREES_PER_STEP: f32 = 5.0;
/// Most time steps a scene may ask for.
pub const MAX_STEPS: usize = 129;

/// The shutter and the moving geometry of a scene with motion blur.
#[derive(Clone, Debug)]
pub struct SceneMotion {
    /// Shutter open and close (seconds, as in the scene file; informational).
    pub shutter: [f32; 2],
    /// Time steps `K ≥ 2` (the largest any mesh asked for).
    pub steps: usize,
    /// Every vertex at every step, step-major (`K × positions.len()`; step 0 = open).
    pub positions: Vec<Vec3>,
}

impl SceneMotion {
    pub fn time_steps(&self) -> TimeSteps<'_> {
        TimeSteps {
            positions: &self.positions,
            steps: self.steps,
        }
    }
}

/// One mesh's validated motion: a function of the shutter fraction.
#[derive(Clone, Copy, Debug)]
pub struct RigidMotion {
    pub translate: Vec3,
    /// Unit axis and total angle (radians).
    pub axis: Vec3,
    pub angle: f32,
    pub pivot: Option<Vec3>,
    pub steps: usize,
}

impl RigidMotion {
    /// Where the shutter-open point `p` is at fraction `s` (rotation about `pivot`).
    pub fn apply(&self, p: Vec3, pivot: Vec3, s: f32) -> Vec3 {
        let r = Quat::from_axis_angle(self.axis, self.angle * s);
        pivot + r * (p - pivot) + self.translate * s
    }
}

/// Checks one `[mesh.motion]` table.
pub fn check_motion(check: &Checker<'_>, m: &Spanned<MotionDesc>) -> Result<RigidMotion> {
    let d = m.get_ref();
    let translate = Vec3::from(d.translate.unwrap_or([0.0; 3]));
    if !translate.is_finite() {
        return Err(check.error(m, "mesh.motion.translate must be finite"));
    }
    let angle = d.rotate_angle.unwrap_or(0.0);
    if !(angle.is_finite() && angle.abs() <= 3600.0) {
        return Err(check.error(
            m,
            format!("mesh.motion.rotate_angle must be finite, within ±3600 degrees, got {angle}"),
        ));
    }
    let axis = match (d.rotate_axis, d.rotate_angle) {
        (Some(a), Some(_)) => {
            let a = Vec3::from(a);
            match a.try_normalize().filter(|_| a.is_finite()) {
                Some(a) => a,
                None => {
                    return Err(
                        check.error(m, "mesh.motion.rotate_axis must be finite and non-zero")
                    )
                }
            }
        }
        (None, Some(_)) => {
            return Err(check.error(m, "mesh.motion.rotate_angle needs rotate_axis"));
        }
        (Some(_), None) => {
            return Err(check.error(m, "mesh.motion.rotate_axis needs rotate_angle"));
        }
        (None, None) => Vec3::Y,
    };
    let pivot = d.pivot.map(Vec3::from);
    if pivot.is_some_and(|p| !p.is_finite()) {
        return Err(check.error(m, "mesh.motion.pivot must be finite"));
    }
    if d.translate.is_none() && d.rotate_angle.is_none() {
        return Err(check.error(m, "mesh.motion needs translate and/or rotate_angle"));
    }
    let default_steps = if angle == 0.0 {
        2
    } else {
        ((angle.abs() / DEGREES_PER_STEP).ceil() as usize + 1).clamp(2, MAX_STEPS)
    };
    let steps = match d.steps {
        None => default_steps,
        Some(n) if (2..=MAX_STEPS as i64).contains(&n) => n as usize,
        Some(n) => {
            return Err(check.error(
                m,
                format!("mesh.motion.steps must be in 2..={MAX_STEPS}, got {n}"),
            ))
        }
    };
    Ok(RigidMotion {
        translate,
        axis,
        angle: angle.to_radians(),
        pivot,
        steps,
    })
}

/// The time-stepped positions of `positions` with the listed meshes (vertex ranges) moving.
pub fn build(
    shutter: [f32; 2],
    positions: &[Vec3],
    moving: &[(Range<usize>, RigidMotion)],
) -> SceneMotion {
    let steps = moving.iter().map(|(_, m)| m.steps).max().unwrap_or(2);
    let n = positions.len();
    let mut out = Vec::with_capacity(steps * n);
    for k in 0..steps {
        out.extend_from_slice(positions);
        let s = k as f32 / (steps - 1) as f32;
        for (range, m) in moving {
            let pivot = m.pivot.unwrap_or_else(|| {
                let mut b = crate::math::Aabb::EMPTY;
                for &p in &positions[range.clone()] {
                    b.grow(p);
                }
                b.center()
            });
            for i in range.clone() {
                // Step 0 is the shutter-open geometry exactly.
                if k > 0 {
                    out[k * n + i] = m.apply(positions[i], pivot, s);
                }
            }
        }
    }
    SceneMotion {
        shutter,
        steps,
        positions: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_motion_ends_at_the_close_transform() {
        let m = RigidMotion {
            translate: Vec3::new(1.0, 0.0, 0.0),
            axis: Vec3::Y,
            angle: std::f32::consts::FRAC_PI_2,
            pivot: None,
            steps: 3,
        };
        let p = m.apply(Vec3::new(1.0, 0.0, 0.0), Vec3::ZERO, 1.0);
        // Rotating +x by 90° about +y gives −z; then +1 in x.
        assert!((p - Vec3::new(1.0, 0.0, -1.0)).length() < 1e-6, "{p}");
        let sm = build(
            [0.0, 1.0],
            &[Vec3::new(1.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0)],
            &[(0..1, m)],
        );
        assert_eq!(sm.steps, 3);
        // Pivot = centre of the one-vertex mesh = the vertex itself: only translation.
        assert!((sm.positions[4] - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-6);
        // The static vertex stays.
        assert_eq!(sm.positions[5], Vec3::new(3.0, 0.0, 0.0));
    }
}
