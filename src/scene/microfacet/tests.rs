//! Unit tests of the microfacet BSDFs: Fresnel closed forms, the distribution's
//! normalisation, χ² goodness-of-fit of every sampler against its pdf, pdf normalisation by
//! quadrature, sample/eval/pdf consistency, white-furnace albedos and reciprocity.

use super::chi2::{self, Domain};
use super::*;
use crate::math::{keyed_rng, uniform_sphere, Rng};
use rayon::prelude::*;

/// χ² configurations over all the tests below (for the Šidák correction).
const CHI2_TESTS: usize = 40;
const CHI2_SAMPLES: usize = 1_000_000;

fn threshold() -> f64 {
    chi2::sidak(1e-4, CHI2_TESTS)
}

/// A unit direction at `cos θ = c`, azimuth `phi`.
fn dir(c: f32, phi: f32) -> Vec3 {
    chi2::direction(c as f64, phi as f64)
}

fn gold() -> (Rgb, Rgb) {
    (Rgb::new(0.143, 0.374, 1.442), Rgb::new(3.983, 2.385, 1.603))
}

fn conductor(ax: f32, ay: f32) -> RoughConductor {
    let (eta, k) = gold();
    RoughConductor {
        distribution: TrowbridgeReitz::new(ax, ay),
        eta,
        k,
    }
}

/// A conductor whose Fresnel term is 1 everywhere (`η = 0`: `|r| = 1` for any real `k`).
fn white_conductor(alpha: f32) -> RoughConductor {
    RoughConductor {
        distribution: TrowbridgeReitz::isotropic(alpha),
        eta: Rgb::ZERO,
        k: Rgb::ONE,
    }
}

fn dielectric(ax: f32, ay: f32, eta: f32) -> RoughDielectric {
    RoughDielectric::new(TrowbridgeReitz::new(ax, ay), eta)
}

/// A BSDF as the tests see it.
trait Lobes: Sync {
    fn f(&self, wo: Vec3, wi: Vec3) -> Rgb;
    fn draw(&self, wo: Vec3, rng: &mut Rng) -> Option<Sample>;
    fn density(&self, wo: Vec3, wi: Vec3) -> f32;
}

macro_rules! lobes {
    ($t:ty) => {
        impl Lobes for $t {
            fn f(&self, wo: Vec3, wi: Vec3) -> Rgb {
                self.eval(wo, wi)
            }
            fn draw(&self, wo: Vec3, rng: &mut Rng) -> Option<Sample> {
                let uc = rng.next_f32();
                self.sample(wo, uc, rng.next2())
            }
            fn density(&self, wo: Vec3, wi: Vec3) -> f32 {
                self.pdf(wo, wi)
            }
        }
    };
}
lobes!(RoughConductor);
lobes!(RoughDielectric);
lobes!(CoatedDiffuse);

/// Runs the χ² test of one configuration (delta samples count as failures: the pdf does
/// not cover them) and asserts it passes.
fn check_chi2(name: &str, b: &dyn Lobes, wo: Vec3, domain: Domain, seed: u64) -> f64 {
    let out = chi2::test(
        domain,
        CHI2_SAMPLES,
        seed,
        &|rng| {
            b.draw(wo, rng)
                .filter(|s| !s.specular && s.f.max_element() > 0.0)
                .map(|s| s.wi)
        },
        &|w| b.density(wo, w) as f64,
    );
    println!(
        "chi2 {name} wo.z={:.2}: p = {:.3e}, stat {:.1}, dof {}, ∫pdf {:.5}, sampled {:.5}",
        wo.z, out.p_value, out.stat, out.dof, out.integral, out.success
    );
    assert!(
        out.p_value > threshold(),
        "{name} wo={wo}: χ² p-value {:.3e} (stat {}, dof {})",
        out.p_value,
        out.stat,
        out.dof
    );
    assert!(
        out.integral <= 1.0 + 1e-3,
        "{name}: ∫pdf = {}",
        out.integral
    );
    out.p_value
}

const ELEVATIONS: [f32; 3] = [0.95, 0.5, 0.15];

#[test]
fn conductor_sampling_fits_its_pdf() {
    let mut cases = Vec::new();
    for (ax, ay) in [
        (0.05, 0.05),
        (0.3, 0.3),
        (0.8, 0.8),
        (0.05, 0.4),
        (0.6, 0.15),
    ] {
        for c in ELEVATIONS {
            cases.push((conductor(ax, ay), dir(c, 0.7), Domain::HEMISPHERE));
        }
    }
    // Seen from below, the mirrored lobe.
    let below = Domain {
        cos_lo: -1.0,
        cos_hi: 0.0,
        ..Domain::HEMISPHERE
    };
    cases.push((conductor(0.3, 0.1), dir(-0.6, 2.0), below));
    cases.par_iter().enumerate().for_each(|(i, (b, wo, d))| {
        let name = format!(
            "conductor α=({}, {})",
            b.distribution.alpha_x, b.distribution.alpha_y
        );
        check_chi2(&name, b, *wo, *d, i as u64);
    });
}

#[test]
fn dielectric_sampling_fits_its_pdf_on_both_sides() {
    let mut cases = Vec::new();
    for (ax, ay) in [(0.05, 0.05), (0.3, 0.3), (0.8, 0.8), (0.1, 0.5)] {
        for c in [0.9, 0.3, -0.9, -0.3] {
            cases.push((dielectric(ax, ay, 1.5), dir(c, 0.4)));
        }
    }
    // An index below 1 (a bubble): total internal reflection from outside.
    cases.push((dielectric(0.3, 0.3, 1.0 / 1.5), dir(0.5, 1.0)));
    cases.push((dielectric(0.3, 0.3, 1.0 / 1.5), dir(-0.5, 1.0)));
    cases.par_iter().enumerate().for_each(|(i, (b, wo))| {
        let name = format!(
            "dielectric η={:.3} α=({}, {})",
            b.eta, b.distribution.alpha_x, b.distribution.alpha_y
        );
        check_chi2(&name, b, *wo, Domain::SPHERE, 100 + i as u64);
    });
}

#[test]
fn coated_sampling_fits_its_pdf() {
    let kd = Rgb::new(0.8, 0.4, 0.1);
    let cases = [
        (
            CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.3), 1.5, kd),
            0.8,
        ),
        (
            CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.05), 1.5, kd),
            0.3,
        ),
        (
            CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.0), 1.5, kd),
            0.6,
        ),
    ];
    cases.par_iter().enumerate().for_each(|(i, (b, c))| {
        let name = format!("coated α={}", b.distribution.alpha_x);
        check_chi2(&name, b, dir(*c, 0.3), Domain::HEMISPHERE, 200 + i as u64);
    });
}

/// A broken sampler fails: the test has power. Sampling `α = 0.3` while the pdf says
/// `α = 0.33` must be rejected.
#[test]
fn chi2_rejects_a_slightly_wrong_sampler() {
    let (drawn, stated) = (conductor(0.3, 0.3), conductor(0.33, 0.33));
    let wo = dir(0.5, 0.7);
    let out = chi2::test(
        Domain::HEMISPHERE,
        CHI2_SAMPLES,
        7,
        &|rng| drawn.draw(wo, rng).map(|s| s.wi),
        &|w| stated.pdf(wo, w) as f64,
    );
    println!("wrong sampler: p = {:.3e}", out.p_value);
    assert!(out.p_value < threshold(), "{}", out.p_value);
}

#[test]
fn fresnel_matches_closed_forms() {
    // Conductors at normal incidence: ((n−1)² + k²)/((n+1)² + k²).
    for (n, k) in [(0.2f32, 3.6f32), (1.5, 0.0), (2.9, 3.0), (0.05, 0.5)] {
        let want = ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        let got = fresnel_conductor_channel(1.0, n, k);
        assert!((got - want).abs() < 1e-5, "{n} {k}: {got} vs {want}");
        // Grazing: 1.
        assert!((fresnel_conductor_channel(0.0, n, k) - 1.0).abs() < 1e-5);
        assert!(fresnel_conductor_channel(1e-3, n, k) > 0.99 || k == 0.0);
    }
    // No absorption: the dielectric's value at every angle.
    for c in [0.05f32, 0.3, 0.7, 1.0] {
        let (a, b) = (
            fresnel_conductor_channel(c, 1.5, 0.0),
            fresnel_dielectric(c, 1.5),
        );
        assert!((a - b).abs() < 1e-5, "{c}: {a} vs {b}");
    }
    // η = 0: a perfect reflector at every angle (the furnace tests rely on it).
    for c in [0.0f32, 0.2, 0.9, 1.0] {
        assert!((fresnel_conductor_channel(c, 0.0, 1.0) - 1.0).abs() < 1e-5);
    }
    // Dielectric: normal incidence ((η−1)/(η+1))² from either side.
    assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
    assert!((fresnel_dielectric(-1.0, 1.5) - 0.04).abs() < 1e-6);
    assert!((fresnel_dielectric(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
    assert!(fresnel_dielectric(1e-4, 1.5) > 0.999);
    // Total internal reflection beyond the critical angle, from inside (cos < 0) or with
    // η < 1 from outside; not just before it.
    let crit = (1.0f32 / 1.5).asin();
    for d in [0.01f32, 0.3] {
        assert_eq!(fresnel_dielectric(-(crit + d).cos(), 1.5), 1.0);
        assert_eq!(fresnel_dielectric((crit + d).cos(), 1.0 / 1.5), 1.0);
        assert!(fresnel_dielectric(-(crit - d).cos(), 1.5) < 1.0);
    }
    // Reversibility: F(θ_i, η) = F(θ_t, 1/η).
    for c in [0.2f32, 0.5, 0.9] {
        let st = (1.0 - c * c).sqrt() / 1.5;
        let ct = (1.0 - st * st).sqrt();
        assert!((fresnel_dielectric(c, 1.5) - fresnel_dielectric(-ct, 1.5)).abs() < 1e-6);
    }
    assert_eq!(roughness_to_alpha(0.25), 0.5);
    assert!(TrowbridgeReitz::isotropic(roughness_to_alpha(5e-7)).effectively_smooth());
}

#[test]
fn distribution_and_visible_normals_are_normalised() {
    for (ax, ay) in [(0.1, 0.1), (0.5, 0.5), (1.0, 1.0), (0.1, 0.6)] {
        let d = TrowbridgeReitz::new(ax, ay);
        // ∫ D cos θ_m dω_m = 1 (projected microfacet area).
        let area = chi2::sphere_integral(&|m| (d.d(m) * m.z) as f64, 0.0, 1.0, 1500);
        assert!((area - 1.0).abs() < 2e-3, "α=({ax},{ay}): {area}");
        for w in [dir(0.9, 0.3), dir(0.2, 1.3), dir(-0.5, 2.0)] {
            // Over the normals facing `w` (or, below the surface, its mirror image).
            let facing = |m: Vec3| m.dot(w) * w.z.signum() > 0.0;
            let vis = chi2::sphere_integral(
                &|m| {
                    if facing(m) {
                        d.d_visible(w, m) as f64
                    } else {
                        0.0
                    }
                },
                0.0,
                1.0,
                1500,
            );
            assert!((vis - 1.0).abs() < 2e-3, "α=({ax},{ay}) w={w}: {vis}");
        }
    }
}

/// `∫ pdf dω` by quadrature is at most 1 and equals the fraction of samples that succeed.
#[test]
fn pdfs_integrate_to_the_sampled_fraction() {
    let cases: Vec<(String, Box<dyn Lobes>, Vec3)> = vec![
        (
            "conductor 0.3".into(),
            Box::new(conductor(0.3, 0.3)),
            dir(0.8, 0.2),
        ),
        (
            "conductor 0.8 grazing".into(),
            Box::new(conductor(0.8, 0.8)),
            dir(0.15, 0.2),
        ),
        (
            "conductor aniso".into(),
            Box::new(conductor(0.1, 0.5)),
            dir(0.5, 1.0),
        ),
        (
            "dielectric 0.3 outside".into(),
            Box::new(dielectric(0.3, 0.3, 1.5)),
            dir(0.7, 0.1),
        ),
        (
            "dielectric 0.8 inside".into(),
            Box::new(dielectric(0.8, 0.8, 1.5)),
            dir(-0.3, 0.1),
        ),
        (
            "dielectric 0.1 inside TIR".into(),
            Box::new(dielectric(0.1, 0.1, 1.5)),
            dir(-0.5, 0.1),
        ),
        (
            "coated 0.3".into(),
            Box::new(CoatedDiffuse::new(
                TrowbridgeReitz::isotropic(0.3),
                1.5,
                Rgb::splat(0.5),
            )),
            dir(0.6, 0.1),
        ),
    ];
    cases.par_iter().for_each(|(name, b, wo)| {
        let integral = chi2::sphere_integral(&|w| b.density(*wo, w) as f64, -1.0, 1.0, 1500);
        let mut rng = keyed_rng(3, 4, 5);
        let n = 400_000;
        let ok = (0..n).filter(|_| b.draw(*wo, &mut rng).is_some()).count() as f64 / n as f64;
        println!("∫pdf {name}: {integral:.5}, sampled fraction {ok:.5}");
        assert!(integral <= 1.0 + 2e-3, "{name}: {integral}");
        assert!(
            (integral - ok).abs() < 4e-3,
            "{name}: ∫pdf {integral} vs {ok}"
        );
    });
}

/// The `f` and `pdf` a sample reports are what `eval` and `pdf` give for its direction.
#[test]
fn samples_agree_with_eval_and_pdf() {
    let cases: Vec<Box<dyn Lobes>> = vec![
        Box::new(conductor(0.05, 0.05)),
        Box::new(conductor(0.3, 0.7)),
        Box::new(dielectric(0.05, 0.05, 1.5)),
        Box::new(dielectric(0.4, 0.2, 1.5)),
        Box::new(dielectric(0.3, 0.3, 1.0 / 1.33)),
        Box::new(CoatedDiffuse::new(
            TrowbridgeReitz::isotropic(0.2),
            1.5,
            Rgb::splat(0.7),
        )),
    ];
    let mut rng = keyed_rng(9, 9, 9);
    let mut worst = 0.0f32;
    for b in &cases {
        for _ in 0..100_000 {
            let wo = uniform_sphere(rng.next2());
            let Some(s) = b.draw(wo, &mut rng) else {
                continue;
            };
            let (f, pdf) = (b.f(wo, s.wi), b.density(wo, s.wi));
            let rel = |a: f32, b: f32| (a - b).abs() / a.abs().max(b.abs()).max(1e-30);
            let e = rel(f.x, s.f.x).max(rel(f.z, s.f.z)).max(rel(pdf, s.pdf));
            worst = worst.max(e);
            assert!(
                e < 2e-3,
                "wo={wo} wi={}: f {f} vs {}, pdf {pdf} vs {}",
                s.wi,
                s.f,
                s.pdf
            );
        }
    }
    println!("worst relative sample/eval mismatch: {worst:.2e}");
}

/// Albedo `∫ f |cos θ_i| dω_i` by importance sampling (`mean of f cos/pdf`).
fn albedo(b: &dyn Lobes, wo: Vec3, n: usize, seed: u64) -> Rgb {
    let mut rng = keyed_rng(seed, 1, 2);
    let sum = (0..n)
        .filter_map(|_| b.draw(wo, &mut rng))
        .fold(Rgb::ZERO, |a, s| a + s.weight());
    sum / n as f32
}

/// Albedo by quadrature over the sphere (independent of the sampler).
fn albedo_quadrature(b: &dyn Lobes, wo: Vec3) -> f64 {
    chi2::sphere_integral(&|w| (b.f(wo, w).x * w.z.abs()) as f64, -1.0, 1.0, 2000)
}

#[test]
fn white_furnace_conductor() {
    let wo_normal = Vec3::Z;
    for (alpha, c) in [
        (0.05, 1.0),
        (0.05, 0.5),
        (0.05, 0.2),
        (0.3, 0.5),
        (1.0, 1.0),
        (1.0, 0.2),
    ] {
        let b = white_conductor(alpha);
        let wo = if c == 1.0 { wo_normal } else { dir(c, 0.5) };
        let a = albedo(&b, wo, 1_000_000, 1).x;
        let q = albedo_quadrature(&b, wo);
        println!("furnace conductor α={alpha} cos θ_o={c}: sampled {a:.5}, quadrature {q:.5}");
        assert!(a <= 1.0 + 1e-4 && q <= 1.0 + 2e-3, "{a} {q}");
        assert!((a as f64 - q).abs() < 5e-3, "sampled {a} vs quadrature {q}");
        // Nearly smooth: within 1% of 1 away from grazing (at `cos θ_o = 0.2` masking
        // still takes a few per cent).
        if alpha == 0.05 && c >= 0.5 {
            assert!(a > 0.99, "α=0.05: {a}");
        }
    }
    // The single-scattering energy loss at α = 1, in closed form: there `D = 1/π`, a
    // normal-incidence ray reflects above the horizon off normals within 45° of the pole,
    // and with `Λ(ω_i) = (sec 2θ_m − 1)/2` the albedo is
    // `2 ∫₀^{π/4} sin θ cos 2θ / cos θ dθ = 1 − ln 2 ≈ 0.3069`.
    let b = white_conductor(1.0);
    let exact = 1.0 - 2.0f64.ln();
    let a = albedo(&b, Vec3::Z, 1_000_000, 2).x as f64;
    let q = albedo_quadrature(&b, Vec3::Z);
    println!("α=1 normal incidence: sampled {a:.5}, quadrature {q:.5}, 1 − ln 2 = {exact:.5}");
    assert!(
        (a - exact).abs() < 2e-3 && (q - exact).abs() < 5e-4,
        "{a} {q}"
    );
}

#[test]
fn white_furnace_dielectric() {
    for (alpha, c) in [
        (0.05, 0.9),
        (0.05, 0.4),
        (0.05, -0.9),
        (0.05, -0.4),
        (0.5, 0.7),
        (0.5, -0.7),
    ] {
        let mut b = dielectric(alpha, alpha, 1.5);
        b.transport = Transport::Flux;
        let wo = dir(c, 0.3);
        let a = albedo(&b, wo, 1_000_000, 3).x;
        let q = albedo_quadrature(&b, wo);
        println!("furnace dielectric α={alpha} cos θ_o={c}: sampled {a:.5}, quadrature {q:.5}");
        assert!(a <= 1.0 + 1e-3 && q <= 1.0 + 3e-3, "{a} {q}");
        assert!((a as f64 - q).abs() < 5e-3, "sampled {a} vs quadrature {q}");
        if alpha == 0.05 {
            assert!(a > 0.985, "α=0.05: {a}");
        }
        // Radiance transport: the transmitted part scaled by 1/η'² (weights of samples
        // that cross, by the side they come from).
        b.transport = Transport::Radiance;
        let r = albedo(&b, wo, 200_000, 4).x;
        if c > 0.0 {
            assert!(r < a, "entering glass compresses radiance: {r} vs {a}");
        } else {
            assert!(r > a, "leaving glass expands radiance: {r} vs {a}");
        }
    }
    // Smooth: R + T = 1 exactly, as a delta lobe.
    let mut b = dielectric(0.0, 0.0, 1.5);
    b.transport = Transport::Flux;
    for c in [0.9, 0.3, -0.9, -0.3] {
        let a = albedo(&b, dir(c, 0.1), 100_000, 5).x;
        assert!((a - 1.0).abs() < 1e-5, "{c}: {a}");
    }
}

#[test]
fn smooth_surfaces_are_delta_lobes() {
    let (eta, k) = gold();
    let m = RoughConductor {
        distribution: TrowbridgeReitz::isotropic(5e-4),
        eta,
        k,
    };
    let wo = dir(0.6, 0.4);
    let s = m.sample(wo, 0.5, [0.3, 0.3]).unwrap();
    assert!(s.specular && (s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
    assert!((s.weight() - fresnel_conductor(0.6, eta, k)).length() < 1e-5);
    assert_eq!((m.eval(wo, s.wi), m.pdf(wo, s.wi)), (Rgb::ZERO, 0.0));
    let g = RoughDielectric::new(TrowbridgeReitz::isotropic(0.0), 1.5);
    let r = fresnel_dielectric(0.6, 1.5);
    let refl = g.sample(wo, 0.5 * r, [0.5, 0.5]).unwrap();
    let refr = g.sample(wo, 0.5 + 0.5 * r, [0.5, 0.5]).unwrap();
    assert!(refl.specular && refr.specular && refr.wi.z < 0.0);
    assert!((refl.weight().x - 1.0).abs() < 1e-5 && (refr.weight().x * 2.25 - 1.0).abs() < 1e-5);
    // Snell: sin θ_t = sin θ_i / η, azimuth reversed.
    let sin_i = (1.0 - 0.36f32).sqrt();
    assert!((refr.wi.truncate().length() - sin_i / 1.5).abs() < 1e-5);
    assert!(refr.wi.truncate().dot(wo.truncate()) < 0.0);
    assert_eq!((g.eval(wo, refr.wi), g.pdf(wo, refr.wi)), (Rgb::ZERO, 0.0));
}

#[test]
fn reciprocity() {
    let mut rng = keyed_rng(11, 12, 13);
    let c = conductor(0.3, 0.6);
    let g = dielectric(0.4, 0.2, 1.5);
    let coat = CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.25), 1.5, Rgb::splat(0.6));
    let rel = |a: f32, b: f32| (a - b).abs() / a.abs().max(b.abs()).max(1e-20);
    for _ in 0..100_000 {
        let (wo, wi) = (uniform_sphere(rng.next2()), uniform_sphere(rng.next2()));
        let cases = [
            (c.eval(wo, wi).z, c.eval(wi, wo).z),
            (coat.eval(wo, wi).z, coat.eval(wi, wo).z),
        ];
        for (a, b) in cases {
            assert!(rel(a, b) < 1e-3, "{wo} {wi}: {a} vs {b}");
        }
        // The dielectric: reflection is reciprocal; radiance transmission obeys the
        // generalised form f(ω_o, ω_i)/η_o² = f(ω_i, ω_o)/η_i² (Veach 1997, §5.2),
        // with η of the side each direction lies on.
        // Within 3° of grazing the f32 Fresnel term near its critical angle is too
        // ill-conditioned for a relative comparison.
        if wo.z.abs() < 0.05 || wi.z.abs() < 0.05 {
            continue;
        }
        let side = |w: Vec3| if w.z > 0.0 { 1.0 } else { 1.5f32 };
        let (a, b) = (g.eval(wo, wi).x, g.eval(wi, wo).x);
        let (a, b) = (a * side(wi).powi(2), b * side(wo).powi(2));
        // The absolute slack covers the lobe's far tail, where the f32 denominator
        // `(ω_i·ω_m + ω_o·ω_m/η')²` cancels.
        assert!(
            (a - b).abs() <= 2e-3 * a.max(b) + 1e-5,
            "{wo} {wi}: {a} vs {b}"
        );
    }
}

#[test]
fn coated_energy() {
    let smooth = CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.0), 1.5, Rgb::ONE);
    // η²(1 − F_int) = 1 − F_ext, against the directly integrated internal average.
    let f_ext = super::coated::diffuse_fresnel(1.5);
    let f_int_direct = super::coated::diffuse_fresnel(1.0 / 1.5);
    assert!((smooth.internal_reflectance() - f_int_direct).abs() < 2e-3);
    assert!((2.25 * (1.0 - smooth.internal_reflectance()) - (1.0 - f_ext)).abs() < 1e-5);
    println!(
        "F_ext(1.5) = {f_ext:.5}, F_int = {:.5}",
        smooth.internal_reflectance()
    );
    for c in [0.95, 0.5, 0.1] {
        let wo = dir(c, 0.2);
        let a = albedo(&smooth, wo, 400_000, 6).x;
        println!("coated smooth ρ_d=1 cos θ_o={c}: albedo {a:.5}");
        assert!((a - 1.0).abs() < 5e-3, "{c}: {a}");
        for alpha in [0.1, 0.5] {
            let rough = CoatedDiffuse::new(TrowbridgeReitz::isotropic(alpha), 1.5, Rgb::ONE);
            let a = albedo(&rough, wo, 400_000, 7).x;
            let q = albedo_quadrature(&rough, wo);
            println!("coated α={alpha} ρ_d=1 cos θ_o={c}: sampled {a:.5}, quadrature {q:.5}");
            assert!((a as f64 - q).abs() < 5e-3 && a < 1.01, "{a} {q}");
        }
    }
    // The coat dims the substrate: a black-coated surface reflects only its coat.
    let black = CoatedDiffuse::new(TrowbridgeReitz::isotropic(0.0), 1.5, Rgb::ZERO);
    let a = albedo(&black, dir(0.5, 0.0), 10_000, 8).x;
    assert!((a - fresnel_dielectric(0.5, 1.5)).abs() < 1e-5, "{a}");
}
