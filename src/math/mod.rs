//! Small math toolbox: colours, frames, bounds, sampling warps with their pdfs, keyed RNG.

mod bounds;
mod distribution;
mod rng;
mod sampling;

pub use bounds::Aabb;
pub use distribution::Distribution1D;
pub use rng::{domain, key, keyed_rng, Rng};
pub use sampling::*;

use glam::Vec3;

/// Linear RGB radiometric quantity (radiance, intensity, flux…; the unit is the caller's).
pub type Rgb = Vec3;

/// Rec. 709 luminance of a linear RGB value.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// An orthonormal basis around a unit normal; `to_world` maps local `z` to `n`.
#[derive(Clone, Copy, Debug)]
pub struct Basis {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Basis {
    /// Builds a frame from a unit normal (Duff et al. 2017, "Building an Orthonormal Basis,
    /// Revisited", JCGT 6(1)); continuous except at `n.z = -1`'s sign switch.
    #[inline]
    pub fn from_normal(n: Vec3) -> Basis {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Basis { s, t, n }
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
}

/// Median of a sample (the upper one of an even count, NaN-safe ordering); NaN when empty.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        let mut rng = keyed_rng(1, 2, 3);
        for _ in 0..10_000 {
            let n = uniform_sphere(rng.next2());
            let f = Basis::from_normal(n);
            assert!((f.s.length() - 1.0).abs() < 1e-4);
            assert!((f.t.length() - 1.0).abs() < 1e-4);
            assert!(
                f.s.dot(f.t).abs() < 1e-4 && f.s.dot(n).abs() < 1e-4 && f.t.dot(n).abs() < 1e-4
            );
            let v = uniform_sphere(rng.next2());
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-4);
        }
    }
}
