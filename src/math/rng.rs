//! Keyed random numbers: a stream is a pure function of `(seed, domain, index)`, so every
//! pixel, sample and light path draws the same numbers whatever the thread count or block
//! split (pbrt-v4 `samplers.h` hashes the pixel and sample index likewise).

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// SplitMix64 finaliser (Steele et al. 2014): a bijective 64-bit mixer.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a seed, a domain tag and an index into one 64-bit key.
#[inline]
pub fn key(seed: u64, domain: u64, index: u64) -> u64 {
    mix64(mix64(mix64(seed ^ 0x9e37_79b9_7f4a_7c15) ^ domain) ^ index)
}

/// Domain tags, so streams of different stages never coincide.
pub mod domain {
    pub const LIGHT_PATH: u64 = 1;
    pub const CAMERA: u64 = 2;
    pub const SOLVER: u64 = 3;
    pub const TREE: u64 = 4;
    pub const MRCS: u64 = 5;
    pub const LIGHTSLICE: u64 = 6;
    pub const ENVIRONMENT: u64 = 8;
    pub const VPL_IMPORTANCE: u64 = 9;
    pub const IMPORTANCE_CACHING: u64 = 10;
    /// Multidimensional Lightcuts: gather-tree representatives.
    pub const MDLC: u64 = 11;
    /// Multidimensional Lightcuts: per-pair gather representatives.
    pub const MDLC_PAIR: u64 = 12;
    /// Volume gather points along camera rays (`[[medium]]`), index `pixel·spp + sample`.
    pub const MEDIUM_CAMERA: u64 = 21;
    /// Free flights and phase-function directions of light paths in a medium, index = path.
    pub const MEDIUM_LIGHT: u64 = 22;
    /// Shutter times of camera samples (motion blur), keyed by pixel.
    pub const MOTION_TIME: u64 = 16;
    /// Stochastic Lightcuts' light choices.
    pub const STOCHASTIC_LIGHTCUTS: u64 = 23;
    /// Branch choices of camera paths at specular surfaces.
    pub const SPECULAR: u64 = 24;
}

/// A small fast generator for one keyed stream.
pub struct Rng(SmallRng);

impl Rng {
    /// A uniform float in `[0, 1)`.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        self.0.random::<f32>()
    }

    #[inline]
    pub fn next2(&mut self) -> [f32; 2] {
        [self.next_f32(), self.next_f32()]
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0.random::<u64>()
    }
}

/// The stream for `(seed, domain, index)`.
#[inline]
pub fn keyed_rng(seed: u64, domain: u64, index: u64) -> Rng {
    Rng(SmallRng::seed_from_u64(key(seed, domain, index)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f32> = (0..8)
            .map({
                let mut r = keyed_rng(7, 1, 42);
                move |_| r.next_f32()
            })
            .collect();
        let b: Vec<f32> = (0..8)
            .map({
                let mut r = keyed_rng(7, 1, 42);
                move |_| r.next_f32()
            })
            .collect();
        let c: Vec<f32> = (0..8)
            .map({
                let mut r = keyed_rng(7, 1, 43);
                move |_| r.next_f32()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|&x| (0.0..1.0).contains(&x)));
    }
}
