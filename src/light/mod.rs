//! Virtual point lights: the three kinds of the Lightcuts paper (Walter et al. 2005, §3),
//! each in its own contiguous array so hot loops never branch on kind.
//!
//! Contribution of one light to a surface point `x` with unit normal `n`, BRDF `f` and
//! visibility `V` (all RGB, W/m²/sr of outgoing radiance):
//!
//! * omni at `y`, intensity `I` (W/sr): `f · I · max(0, n·ω) / d² · V`, `ω = (y−x)/d`;
//! * oriented at `y` with normal `n_y`, intensity `I` (W/sr along `n_y`, cosine falloff):
//!   `f · I · max(0, −n_y·ω) · max(0, n·ω) / d² · V`;
//! * directional with direction of travel `δ`, irradiance `E` (W/m²):
//!   `f · E · max(0, −n·δ) · V`.

pub mod clamp;
// Emitters described by the scene; re-exported where the lights are made from them.
pub use crate::scene::{environment, sky};
pub mod generate;
pub mod importance;
pub mod io;
pub mod shading;
pub mod spot;
pub mod tree;

use crate::math::Rgb;
use glam::Vec3;

pub use generate::{generate, generate_paths, GenerateStats};

/// An isotropic point light (from a scene point light).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OmniVpl {
    pub position: Vec3,
    /// W/sr.
    pub intensity: Rgb,
}

/// A cosine-weighted point light on a surface (area-light samples and indirect VPLs).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientedVpl {
    pub position: Vec3,
    /// Unit normal of the emitting side.
    pub normal: Vec3,
    /// W/sr along `normal`; total emitted power is `π·intensity`.
    pub intensity: Rgb,
}

/// Light arriving from infinitely far along `direction` (unit, direction of travel).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalVpl {
    pub direction: Vec3,
    /// W/m² on a surface facing the light.
    pub irradiance: Rgb,
}

const _: () = assert!(std::mem::size_of::<OmniVpl>() == 24);
const _: () = assert!(std::mem::size_of::<OrientedVpl>() == 36);
const _: () = assert!(std::mem::size_of::<DirectionalVpl>() == 24);

/// All the point lights of a render.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightSet {
    pub omni: Vec<OmniVpl>,
    pub oriented: Vec<OrientedVpl>,
    pub directional: Vec<DirectionalVpl>,
    /// Light paths traced to make this set (0 when loaded from a file that did not say).
    pub paths: u64,
}

impl LightSet {
    pub fn len(&self) -> usize {
        self.omni.len() + self.oriented.len() + self.directional.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total power (W) of the omni and oriented lights, accumulated in f64:
    /// `4π·I` per omni light, `π·I` per oriented light. Directional lights have no finite
    /// power and are left out.
    pub fn finite_power(&self) -> glam::DVec3 {
        let omni: glam::DVec3 = self.omni.iter().map(|l| l.intensity.as_dvec3()).sum();
        let oriented: glam::DVec3 = self.oriented.iter().map(|l| l.intensity.as_dvec3()).sum();
        omni * (4.0 * std::f64::consts::PI) + oriented * std::f64::consts::PI
    }
}
