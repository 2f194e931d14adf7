//! Spot lights seen from a receiver. Their direct light is a stage of every render
//! (the spot cut of the solvers' cut kit); their indirect light reaches the solvers as VPLs.

use super::OmniVpl;
use crate::scene::SpotLight;
use glam::Vec3;

/// The omni light a spot light is towards receiver `x`.
#[inline]
pub fn towards(s: &SpotLight, x: Vec3) -> OmniVpl {
    let d = (x - s.position).normalize_or_zero();
    OmniVpl {
        position: s.position,
        intensity: s.intensity * s.falloff(s.direction.dot(d)),
    }
}
