//! Time-sampled (moving) geometry shared by all backends, so they agree ray for ray.
//!
//! A moving scene stores its vertex positions at `K ≥ 2` equally spaced time steps
//! `s_k = k/(K−1)` of the shutter interval. A ray at time `s ∈ [0, 1]` sees every vertex
//! linearly interpolated between the two steps around `s` — exactly the rule Embree 3
//! applies to a geometry with `rtcSetGeometryTimeStepCount(K)` (Embree 3 API manual,
//! "Motion Blur"), so the obvhs and exhaustive backends and [`crate::scene::Scene`]'s
//! surface reconstruction use this same interpolation. Translations are exact with two
//! steps; rotations are approximated by `K` steps (chords of the arc).

use glam::Vec3;

/// Vertex positions at `steps` time steps, step-major: step `k` is
/// `positions[k·n..(k+1)·n]` for `n` vertices.
#[derive(Clone, Copy, Debug)]
pub struct TimeSteps<'a> {
    pub positions: &'a [Vec3],
    /// Number of time steps `K ≥ 2`.
    pub steps: usize,
}

/// The step interval of time `s`: `(k, f)` with the position `(1−f)·P_k + f·P_{k+1}`.
/// Times outside `[0, 1]` are clamped (rays validate their time before this is reached).
#[inline]
pub fn interval(steps: usize, s: f32) -> (usize, f32) {
    let segs = (steps - 1) as f32;
    let x = (s.clamp(0.0, 1.0)) * segs;
    let k = (x.floor() as usize).min(steps - 2);
    (k, x - k as f32)
}

impl TimeSteps<'_> {
    /// Vertices per step.
    #[inline]
    pub fn vertices(&self) -> usize {
        self.positions.len() / self.steps
    }

    /// Vertex `i` at step `k`.
    #[inline]
    pub fn at_step(&self, k: usize, i: u32) -> Vec3 {
        self.positions[k * self.vertices() + i as usize]
    }

    /// Vertex `i` at time `s`, interpolated like Embree.
    #[inline]
    pub fn at(&self, i: u32, s: f32) -> Vec3 {
        let (k, f) = interval(self.steps, s);
        let (a, b) = (self.at_step(k, i), self.at_step(k + 1, i));
        a * (1.0 - f) + b * f
    }

    /// Whether vertex `i` is the same at every step (static).
    pub fn is_static(&self, i: u32) -> bool {
        let p0 = self.at_step(0, i);
        (1..self.steps).all(|k| self.at_step(k, i) == p0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_covers_the_steps() {
        assert_eq!(interval(2, 0.0), (0, 0.0));
        assert_eq!(interval(2, 1.0), (0, 1.0));
        assert_eq!(interval(5, 1.0), (3, 1.0));
        let (k, f) = interval(5, 0.6);
        assert_eq!(k, 2);
        assert!((f - 0.4).abs() < 1e-6);
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y * 2.0, Vec3::X];
        let ts = TimeSteps {
            positions: &p,
            steps: 2,
        };
        assert_eq!(ts.vertices(), 2);
        assert_eq!(ts.at(0, 0.25), Vec3::Y * 0.5);
        assert!(!ts.is_static(0));
        assert!(ts.is_static(1));
    }
}
