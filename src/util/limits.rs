//! The limits every input is held to, whatever its source: a scene-file key and the flag
//! that overrides it share one bound, so the command line cannot ask for what the file may
//! not. Values beyond these bounds are refused at load with the file (or flag) named.
//!
//! # Why these numbers
//!
//! The renderer computes in `f32` (largest finite value `f32::MAX ≈ 3.4·10³⁸`). The bounds
//! are chosen so that no product or sum formed from finite, in-bounds input overflows:
//!
//! * [`MAX_COORDINATE`] = 10⁸ scene units for every position after placement (vertices,
//!   lights, camera, VPLs). Two points are then at most `D = 2√3·10⁸ ≈ 3.5·10⁸` apart, so a
//!   squared distance is at most `D² ≈ 1.2·10¹⁷` and the oriented-VPL geometric term's
//!   denominator `|d|⁴ ≈ 1.4·10³⁴` stays finite (it would overflow past `|x| ≈ 1.2·10⁹`).
//!   Triangle edge cross products (areas, normals) are of the same `D²` order, and the
//!   ray–triangle tests of Embree and obvhs (Möller–Trumbore determinants) multiply at most
//!   two coordinate-sized factors with unit directions. The ray offset, `10⁻⁵` of the scene
//!   diagonal ([`crate::scene::Scene::ray_epsilon`]), is then at most `3.5·10³` units and
//!   rays stay finite, which Embree asserts on.
//! * [`MAX_EMISSION`] = 10¹² per channel for what a scene emits: point and spot intensity
//!   (W/sr), directional irradiance (W/m²), area radiance (MTL `Ke`, W/m²/sr) and
//!   environment texels after `scale`. One emitting triangle of area at most `D²/2` then has
//!   power `π·L·A ≤ 1.9·10²⁹` W, and the `f32` sum over 10⁹ such triangles stays below
//!   `f32::MAX`. Real light sources are many orders below (the sun's disc is ~10⁷ W/m²/sr).
//! * [`MAX_TEXEL`] = [`MAX_EMISSION`] per channel for an image texel of a pbrt or Mitsuba
//!   scene after its `scale` (textures and environment maps). A texture scales what is
//!   emitted (an environment map, whose texels are radiance) or a reflectance, which is
//!   clamped to 1 where it is used as one, as a constant reflectance is; so no texel may
//!   exceed what may be emitted. Negative and non-finite texels are refused with it:
//!   a NaN texel would otherwise surface only as NaN pixels once the render is done.
//! * [`MAX_VPL_INTENSITY`] = 10²⁸ per channel for a VPL read from a file (`--load-vpls`,
//!   `--load-prep`): a light-tree node sums the intensities of at most [`MAX_VPLS`] = 10⁸
//!   lights, `10³⁶`, which leaves a factor 100 for the BRDF and the cosines before
//!   `f32::MAX`. Generated VPLs carry the power of an in-bounds scene split over its light
//!   paths and stay far below it.
//!
//! What these bounds cannot cap is the `1/d²` singularity of the geometric term as a VPL
//! approaches a gather point: that is what `[vpl] clamp` (`--clamp`) bounds.

/// Width and height of an image, pixels (`[camera] width/height`, `--width/--height`).
pub const MAX_IMAGE_DIM: usize = 65_536;

/// Light-path bounces (`[vpl] max_bounces`, `--bounces`).
pub const MAX_BOUNCES: u32 = 1000;

/// Target VPL count (`[vpl] count`, `--vpls`); the same bound as `[vpl] env_count`.
pub const MAX_VPLS: usize = 100_000_000;

/// Worker threads (`--threads`; 0 = one per core). Each worker has its own scratch
/// buffers and stack; far more threads than cores only costs memory.
pub const MAX_THREADS: usize = 1024;

/// Largest magnitude of any coordinate after placement, scene units (see the module doc).
pub const MAX_COORDINATE: f32 = 1e8;

/// Largest emitted value per channel of a scene's lights and emitters (see the module doc).
pub const MAX_EMISSION: f32 = 1e12;

/// Largest value per channel of an image texel after its scale (see the module doc).
pub const MAX_TEXEL: f32 = MAX_EMISSION;

/// Largest intensity or irradiance per channel of a VPL read from a file (module doc).
pub const MAX_VPL_INTENSITY: f32 = 1e28;

/// Whether every component of `p` is finite and within [`MAX_COORDINATE`].
pub fn position_ok(p: glam::Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_COORDINATE
}

/// Whether every channel of `c` is finite, `>= 0` and at most `max`.
pub fn emission_ok(c: glam::Vec3, max: f32) -> bool {
    c.is_finite() && c.min_element() >= 0.0 && c.max_element() <= max
}

/// Why a position is refused, for error messages.
pub fn position_rule() -> String {
    format!("must be finite with every coordinate within ±{MAX_COORDINATE:e}")
}

/// Why an emitted value is refused, for error messages.
pub fn emission_rule(max: f32) -> String {
    format!("must be finite, >= 0 and at most {max:e} per channel")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arithmetic the module doc relies on, checked in `f32`.
    #[test]
    fn in_bounds_extremes_do_not_overflow() {
        let d = 2.0 * 3f32.sqrt() * MAX_COORDINATE;
        let d2 = d * d;
        assert!((d2 * d2).is_finite());
        let area = 0.5 * d2;
        let power = std::f32::consts::PI * MAX_EMISSION * area;
        assert!((power * 1e9).is_finite());
        assert!((MAX_VPL_INTENSITY * MAX_VPLS as f32 * 100.0).is_finite());
        assert!((1e-5 * d).is_finite());
    }
}
