//! Spectra of the pbrt-v4 format as linear sRGB: `rgb` values pass through, `blackbody`
//! temperatures and sampled `spectrum` pairs are integrated against the CIE 1931 colour
//! matching functions, and the named spectra of metals and glasses come from a small
//! table of RGB-band values.
//!
//! Deviation: the renderer is RGB, so every spectrum collapses to three numbers; pbrt-v4
//! renders spectrally.

use crate::math::Rgb;

/// One lobe of the piecewise Gaussian fits of Wyman, Sloan and Shirley, "Simple Analytic
/// Approximations to the CIE XYZ Color Matching Functions" (JCGT 2013), eq. 2.
fn g(x: f64, mu: f64, s1: f64, s2: f64) -> f64 {
    let t = (x - mu) / if x < mu { s1 } else { s2 };
    (-0.5 * t * t).exp()
}

/// CIE 1931 x̄, ȳ, z̄ at wavelength `l` (nm), the multi-lobe fit of the same paper.
pub fn cmf(l: f64) -> [f64; 3] {
    let x = 1.056 * g(l, 599.8, 37.9, 31.0) + 0.362 * g(l, 442.0, 16.0, 26.7)
        - 0.065 * g(l, 501.1, 20.4, 26.2);
    let y = 0.821 * g(l, 568.8, 46.9, 40.5) + 0.286 * g(l, 530.9, 16.3, 31.1);
    let z = 1.217 * g(l, 437.0, 11.8, 36.0) + 0.681 * g(l, 459.0, 26.0, 13.8);
    [x, y, z]
}

/// CIE XYZ to linear sRGB (D65 white; IEC 61966-2-1).
pub fn xyz_to_rgb([x, y, z]: [f64; 3]) -> Rgb {
    Rgb::new(
        (3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z) as f32,
        (-0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z) as f32,
        (0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z) as f32,
    )
}

/// XYZ of a spectrum `s(λ)` over 360–830 nm, 1 nm steps.
fn integrate(s: impl Fn(f64) -> f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for l in 360..=830 {
        let l = f64::from(l);
        let v = s(l);
        let c = cmf(l);
        for k in 0..3 {
            xyz[k] += v * c[k];
        }
    }
    xyz
}

/// A blackbody emitter at `kelvin` as RGB of unit luminance (pbrt-v4 normalises light
/// spectra to a luminance of 1 before `scale`, "File Format: Lights"). Planck's law.
pub fn blackbody(kelvin: f64) -> Option<Rgb> {
    if !(kelvin.is_finite() && kelvin > 0.0) {
        return None;
    }
    let (h, c, kb) = (6.626_070_15e-34, 2.997_924_58e8, 1.380_649e-23);
    let planck = |l_nm: f64| {
        let l = l_nm * 1e-9;
        2.0 * h * c * c / (l.powi(5) * ((h * c / (l * kb * kelvin)).exp() - 1.0))
    };
    let xyz = integrate(planck);
    if !(xyz[1].is_finite() && xyz[1] > 0.0) {
        return None;
    }
    let rgb = xyz_to_rgb(xyz.map(|v| v / xyz[1]));
    Some(rgb.max(Rgb::ZERO))
}

/// A sampled spectrum given as `(λ nm, value)` pairs, linearly interpolated (constant
/// beyond its ends), as RGB relative to a constant spectrum of 1 (whose luminance is 1).
pub fn sampled(pairs: &[f64]) -> Option<Rgb> {
    if pairs.len() < 2 || pairs.len() % 2 != 0 || !pairs.iter().all(|v| v.is_finite()) {
        return None;
    }
    let pts: Vec<(f64, f64)> = pairs.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    if pts.windows(2).any(|w| w[1].0 <= w[0].0) {
        return None;
    }
    let eval = |l: f64| {
        let k = pts.partition_point(|p| p.0 < l);
        match (k.checked_sub(1).and_then(|i| pts.get(i)), pts.get(k)) {
            (Some(a), Some(b)) => a.1 + (b.1 - a.1) * (l - a.0) / (b.0 - a.0),
            (None, Some(b)) => b.1,
            (Some(a), None) => a.1,
            (None, None) => 0.0,
        }
    };
    let norm = integrate(|_| 1.0)[1];
    Some(xyz_to_rgb(integrate(eval).map(|v| v / norm)))
}

/// pbrt-v4's named spectra for conductors (`metal-<X>-eta`, `metal-<X>-k`), glasses
/// (`glass-<X>`, index of refraction) and two illuminants (`stdillum-D65`, `stdillum-A`), as RGB-band averages of the measured optical
/// constants (metals: Palik, "Handbook of Optical Constants of Solids", 1985; glasses: the
/// Schott catalogue's n_d).
pub fn named(name: &str) -> Option<Rgb> {
    let v = |a: f32, b: f32, c: f32| Some(Rgb::new(a, b, c));
    match name {
        "metal-Cu-eta" => v(0.200_438, 0.924_033, 1.102_212),
        "metal-Cu-k" => v(3.912_949, 2.452_848, 2.142_188),
        "metal-Au-eta" => v(0.143_119, 0.374_957, 1.442_479),
        "metal-Au-k" => v(3.983_16, 2.385_721, 1.603_215),
        "metal-Ag-eta" => v(0.155_265, 0.116_723, 0.138_342),
        "metal-Ag-k" => v(4.828_181, 3.122_249, 2.146_961),
        "metal-Al-eta" => v(1.657_46, 0.880_369, 0.521_229),
        "metal-Al-k" => v(9.223_869, 6.269_523, 4.837_001),
        "metal-CuZn-eta" => v(0.444, 0.527, 1.094),
        "metal-CuZn-k" => v(3.695, 2.765, 1.829),
        "glass-BK7" => v(1.5168, 1.5168, 1.5168),
        "glass-BAF10" => v(1.670, 1.670, 1.670),
        "glass-FK51A" => v(1.4866, 1.4866, 1.4866),
        "glass-LASF9" => v(1.850, 1.850, 1.850),
        // Illuminants at unit luminance: D65 is the sRGB white; A is Planckian at 2856 K.
        "stdillum-D65" => v(1.0, 1.0, 1.0),
        "stdillum-A" => blackbody(2856.0),
        _ => None,
    }
}

/// Normal-incidence Fresnel reflectance of a conductor with complex index `eta + i·k`
/// (from air): `((η−1)² + k²) / ((η+1)² + k²)`; `k = 0` gives a dielectric's.
pub fn fresnel_f0(eta: Rgb, k: Rgb) -> Rgb {
    let one = Rgb::ONE;
    let num = (eta - one) * (eta - one) + k * k;
    let den = (eta + one) * (eta + one) + k * k;
    (num / den.max(Rgb::splat(1e-12))).clamp(Rgb::ZERO, one)
}

/// Diffuse Fresnel reflectance of a smooth dielectric interface of relative index
/// `eta ≥ 1`, lit from the rarer side: the cosine-weighted hemispherical mean
/// `F̄ = 2∫₀¹ F(μ) μ dμ` of the unpolarised Fresnel reflectance `F` (about 0.092 for
/// glass, η = 1.5). Its counterpart from the denser side follows by reciprocity as
/// `1 − (1 − F̄)/η²` (about 0.596). Midpoint rule over 1024 steps of `μ` (error below 10⁻⁶).
pub fn diffuse_fresnel(eta: f32) -> f32 {
    let eta = f64::from(eta.max(1.0));
    const STEPS: usize = 1024;
    let mut sum = 0.0;
    for i in 0..STEPS {
        let mu = (i as f64 + 0.5) / STEPS as f64;
        let sin_t = (1.0 - mu * mu).max(0.0).sqrt() / eta;
        let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
        let rs = (mu - eta * cos_t) / (mu + eta * cos_t);
        let rp = (eta * mu - cos_t) / (eta * mu + cos_t);
        sum += 2.0 * mu * 0.5 * (rs * rs + rp * rp);
    }
    (sum / STEPS as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diffuse_fresnel_matches_the_egan_hilgeman_fit_and_reciprocity() {
        // Egan & Hilgeman's fit (1979) of the internal diffuse reflectance,
        // -1.440/η² + 0.710/η + 0.668 + 0.0636η, an independent closed form.
        for eta in [1.33f32, 1.5, 2.0] {
            let internal = 1.0 - (1.0 - diffuse_fresnel(eta)) / (eta * eta);
            let fit = -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
            assert!(
                (internal - fit).abs() < 0.002,
                "η {eta}: {internal} vs {fit}"
            );
        }
        // No interface reflects nothing; glass more than water.
        assert!(diffuse_fresnel(1.0) < 1e-6);
        assert!(diffuse_fresnel(1.5) > diffuse_fresnel(1.33));
    }

    #[test]
    fn blackbody_is_reddish_when_cool_and_bluish_when_hot() {
        let warm = blackbody(2700.0).expect("2700 K");
        let cool = blackbody(10000.0).expect("10000 K");
        assert!(warm.x > warm.z && cool.z > cool.x, "{warm} {cool}");
        // Unit luminance.
        let y = crate::math::luminance(blackbody(6500.0).expect("6500 K"));
        assert!((y - 1.0).abs() < 0.02, "{y}");
        assert!(blackbody(-1.0).is_none());
    }

    #[test]
    fn flat_spectrum_is_near_white_and_fresnel_matches_glass() {
        let c = sampled(&[300.0, 0.5, 900.0, 0.5]).expect("flat");
        assert!((c - Rgb::splat(0.5)).abs().max_element() < 0.12, "{c}");
        let f = fresnel_f0(Rgb::splat(1.5), Rgb::ZERO);
        assert!((f.x - 0.04).abs() < 1e-6);
        assert!(sampled(&[500.0, 1.0, 400.0, 1.0]).is_none());
    }
}
