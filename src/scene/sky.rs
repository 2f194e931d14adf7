//! Analytic daylight: the Preetham, Shirley & Smits sky ("A Practical Analytic Model for
//! Daylight", SIGGRAPH 1999) and the sun as a small disc of directional lights.
//!
//! The sky's luminance `Y` and chromaticity `x, y` at a view direction with zenith angle
//! `θ` and angle `γ` to the sun follow the Perez et al. formula
//! `F(θ, γ) = (1 + A·e^{B/cos θ})(1 + C·e^{Dγ} + E·cos²γ)`, normalised at the zenith:
//! `Y = Y_z · F(θ, γ) / F(0, θ_s)`, with the paper's coefficients linear in turbidity `T`
//! and its zenith values `Y_z` (kcd/m²) and `x_z, y_z` (Appendix A.2). Below the horizon
//! the sky is black. Colours go xyY → CIE XYZ → linear sRGB (Rec. 709 primaries, D65);
//! radiance in this renderer's units is `sky_scale · Y·1000/683` (cd/m² → W/m²/sr at
//! 555 nm), so `sky_scale = 1` gives physically scaled values.
//!
//! The map is tabulated into an [`super::environment::Environment`], importance sampled
//! like any environment map. The sun is [`SUN_VPLS`] directional lights spread over a disc
//! of angular radius `0.2667° · sun_radius_scale` around the sun direction, sharing
//! `sun_irradiance · sun_scale` (W/m² on a surface facing the sun): the model's sun
//! colour and strength are not derived here, they are parameters.

use super::DirectionalSource;
use crate::math::{concentric_disk, Basis, Rgb};
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

/// Directional lights the sun disc becomes.
pub const SUN_VPLS: usize = 16;
/// Angular radius of the sun seen from the earth, radians.
pub const SUN_RADIUS: f32 = 0.2667 * PI / 180.0;

/// Perez coefficients `A..E` for one quantity, `a·T + b` each.
type Coeffs = [(f32, f32); 5];

const PEREZ_Y: Coeffs = [
    (0.1787, -1.4630),
    (-0.3554, 0.4275),
    (-0.0227, 5.3251),
    (0.1206, -2.5771),
    (-0.0670, 0.3703),
];
const PEREZ_X: Coeffs = [
    (-0.0193, -0.2592),
    (-0.0665, 0.0008),
    (-0.0004, 0.2125),
    (-0.0641, -0.8989),
    (-0.0033, 0.0452),
];
const PEREZ_YC: Coeffs = [
    (-0.0167, -0.2608),
    (-0.0950, 0.0092),
    (-0.0079, 0.2102),
    (-0.0441, -1.6537),
    (-0.0109, 0.0529),
];

/// Zenith chromaticity polynomials: rows `T², T, 1`, columns `θ_s³, θ_s², θ_s, 1`.
const ZENITH_X: [[f32; 4]; 3] = [
    [0.00166, -0.00375, 0.00209, 0.0],
    [-0.02903, 0.06377, -0.03202, 0.00394],
    [0.11693, -0.21196, 0.06052, 0.25886],
];
const ZENITH_Y: [[f32; 4]; 3] = [
    [0.00275, -0.00610, 0.00317, 0.0],
    [-0.04214, 0.08970, -0.04153, 0.00516],
    [0.15346, -0.26756, 0.06670, 0.26688],
];

fn perez(c: &[f32; 5], cos_theta: f32, gamma: f32) -> f32 {
    let [a, b, cc, d, e] = *c;
    let cg = gamma.cos();
    (1.0 + a * (b / cos_theta.max(1e-3)).exp()) * (1.0 + cc * (d * gamma).exp() + e * cg * cg)
}

fn coeffs(c: &Coeffs, t: f32) -> [f32; 5] {
    std::array::from_fn(|i| c[i].0 * t + c[i].1)
}

fn zenith_chroma(m: &[[f32; 4]; 3], t: f32, ts: f32) -> f32 {
    let tv = [t * t, t, 1.0];
    let sv = [ts * ts * ts, ts * ts, ts, 1.0];
    (0..3)
        .map(|i| tv[i] * (0..4).map(|j| m[i][j] * sv[j]).sum::<f32>())
        .sum()
}

/// CIE xyY → linear sRGB (Rec. 709, D65).
pub fn xyy_to_rgb(x: f32, y: f32, lum: f32) -> Rgb {
    if y <= 0.0 {
        return Rgb::ZERO;
    }
    let (cx, cy, cz) = (x * lum / y, lum, (1.0 - x - y) * lum / y);
    Rgb::new(
        3.2406 * cx - 1.5372 * cy - 0.4986 * cz,
        -0.9689 * cx + 1.8758 * cy + 0.0415 * cz,
        0.0557 * cx - 0.2040 * cy + 1.0570 * cz,
    )
    .max(Rgb::ZERO)
}

/// The Preetham sky for a sun in direction `sun` (unit, towards the sun, `+y` up).
#[derive(Clone, Debug)]
pub struct Sky {
    sun: Vec3,
    theta_s: f32,
    cy: [f32; 5],
    cx: [f32; 5],
    cyc: [f32; 5],
    /// Zenith values divided by `F(0, θ_s)`.
    zy: f32,
    zx: f32,
    zyc: f32,
}

impl Sky {
    /// `turbidity` in `[1.7, 10]` (the model's fitted range; clamped to it).
    pub fn new(sun: Vec3, turbidity: f32) -> Sky {
        let t = turbidity.clamp(1.7, 10.0);
        let sun = sun.normalize_or(Vec3::Y);
        let theta_s = sun.y.clamp(-1.0, 1.0).acos().min(FRAC_PI_2);
        let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
        let y_z = ((4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192).max(0.0);
        let x_z = zenith_chroma(&ZENITH_X, t, theta_s);
        let yc_z = zenith_chroma(&ZENITH_Y, t, theta_s);
        let (cy, cx, cyc) = (
            coeffs(&PEREZ_Y, t),
            coeffs(&PEREZ_X, t),
            coeffs(&PEREZ_YC, t),
        );
        Sky {
            sun,
            theta_s,
            zy: y_z / perez(&cy, 1.0, theta_s),
            zx: x_z / perez(&cx, 1.0, theta_s),
            zyc: yc_z / perez(&cyc, 1.0, theta_s),
            cy,
            cx,
            cyc,
        }
    }

    /// Zenith angle of the sun, radians.
    pub fn sun_zenith(&self) -> f32 {
        self.theta_s
    }

    /// `(x, y, Y)` towards unit direction `w` (`Y` in kcd/m²); `None` below the horizon.
    pub fn xyy(&self, w: Vec3) -> Option<(f32, f32, f32)> {
        if w.y <= 0.0 {
            return None;
        }
        let gamma = w.dot(self.sun).clamp(-1.0, 1.0).acos();
        Some((
            self.zx * perez(&self.cx, w.y, gamma),
            self.zyc * perez(&self.cyc, w.y, gamma),
            self.zy * perez(&self.cy, w.y, gamma),
        ))
    }

    /// Radiance (W/m²/sr, before `sky_scale`) towards `w`.
    pub fn radiance(&self, w: Vec3) -> Rgb {
        self.xyy(w).map_or(Rgb::ZERO, |(x, y, lum)| {
            xyy_to_rgb(x, y, lum * 1000.0 / 683.0)
        })
    }

    /// The sky as `width × height` lat-long texels (row 0 at the zenith), each the
    /// radiance at the texel's centre direction.
    pub fn tabulate(&self, width: usize, height: usize) -> Vec<Rgb> {
        let mut out = Vec::with_capacity(width * height);
        for y in 0..height {
            let theta = PI * (y as f32 + 0.5) / height as f32;
            for x in 0..width {
                let phi = 2.0 * PI * (x as f32 + 0.5) / width as f32;
                let w = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                out.push(self.radiance(w));
            }
        }
        out
    }
}

/// The sun disc as [`SUN_VPLS`] directional lights around `sun` (towards the sun) of
/// angular radius `radius`, sharing `irradiance`.
pub fn sun_sources(sun: Vec3, radius: f32, irradiance: Rgb) -> Vec<DirectionalSource> {
    let frame = Basis::from_normal(sun.normalize_or(Vec3::Y));
    let r = radius.tan();
    (0..SUN_VPLS)
        .map(|k| {
            // Stratified over the disc: k-th of a 4×4 grid, cell centres.
            let g = 4;
            let u = [
                ((k % g) as f32 + 0.5) / g as f32,
                ((k / g) as f32 + 0.5) / g as f32,
            ];
            let d = concentric_disk(u) * r;
            let towards = (frame.n + frame.s * d.x + frame.t * d.y).normalize();
            DirectionalSource {
                direction: -towards,
                irradiance: irradiance / SUN_VPLS as f32,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
        let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
        Vec3::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin())
    }

    /// At the zenith the model returns its zenith values exactly.
    #[test]
    fn zenith_matches_the_zenith_formulas() {
        let (t, ts) = (3.0f32, 40f32.to_radians());
        let sky = Sky::new(dir(40.0, 0.0), t);
        let (x, y, lum) = sky.xyy(Vec3::Y).expect("above the horizon");
        let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * ts);
        let y_z = (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192;
        assert!((lum / y_z - 1.0).abs() < 1e-4, "{lum} vs {y_z}");
        assert!((x - zenith_chroma(&ZENITH_X, t, ts)).abs() < 1e-5);
        assert!((y - zenith_chroma(&ZENITH_Y, t, ts)).abs() < 1e-5);
        // A clear-sky zenith is bluish white: chromaticity near D65's (0.313, 0.329).
        assert!(
            (0.24..0.34).contains(&x) && (0.25..0.36).contains(&y),
            "({x}, {y})"
        );
    }

    /// Brighter towards the sun than away from it, symmetric about the sun's azimuth,
    /// black below the horizon, and a hazier sky is less blue.
    #[test]
    fn shape_of_the_sky() {
        let sky = Sky::new(dir(50.0, 30.0), 3.0);
        let near = sky.radiance(dir(45.0, 30.0));
        let away = sky.radiance(dir(45.0, 210.0));
        assert!(near.y > 2.0 * away.y, "{near} vs {away}");
        let (a, b) = (
            sky.radiance(dir(60.0, 30.0 + 40.0)),
            sky.radiance(dir(60.0, 30.0 - 40.0)),
        );
        assert!(
            ((a - b).abs() / a.max(b)).max_element() < 1e-3,
            "{a} vs {b}"
        );
        assert_eq!(sky.radiance(dir(100.0, 0.0)), Rgb::ZERO);
        let clear = Sky::new(dir(50.0, 30.0), 2.0).radiance(dir(85.0, 120.0));
        let hazy = Sky::new(dir(50.0, 30.0), 8.0).radiance(dir(85.0, 120.0));
        assert!(hazy.z / hazy.x < clear.z / clear.x, "{hazy} vs {clear}");
    }

    #[test]
    fn sun_disc_shares_the_irradiance_within_its_radius() {
        let sun = dir(30.0, 10.0);
        let v = sun_sources(sun, 3.0 * SUN_RADIUS, Rgb::splat(160.0));
        assert_eq!(v.len(), SUN_VPLS);
        let total: Rgb = v.iter().map(|l| l.irradiance).sum();
        assert!((total - Rgb::splat(160.0)).abs().max_element() < 1e-3);
        for l in &v {
            let ang = (-l.direction).dot(sun).clamp(-1.0, 1.0).acos();
            assert!(ang <= 3.0 * SUN_RADIUS * 1.001, "{ang}");
        }
    }
}
