//! Test support: Pearson's χ² goodness-of-fit of a direction sampler against its density,
//! as Mitsuba 3's `chi2` tests do it (Jakob et al., `mitsuba.chi2`): a histogram of samples
//! over `(cos θ, φ)` cells, expected counts from the density integrated over each cell
//! (adaptive Simpson quadrature), cells with expected counts below 5 pooled, and the
//! p-value from the χ² distribution (regularised upper incomplete gamma function).
//! Sampling failures (`None`) are one more cell, expected `N (1 − ∫ pdf)`.

use crate::math::{keyed_rng, Rng};
use glam::Vec3;
use std::f64::consts::{PI, TAU};

/// `ln Γ(x)` for `x > 0`: the recurrence `Γ(x+1) = xΓ(x)` up to `x ≥ 10`, then Stirling's
/// series to the `x⁻⁷` term (error below 10⁻¹²).
pub fn ln_gamma(mut x: f64) -> f64 {
    let mut shift = 0.0;
    while x < 10.0 {
        shift += x.ln();
        x += 1.0;
    }
    let x2 = x * x;
    let series = 1.0 / (12.0 * x) - 1.0 / (360.0 * x * x2) + 1.0 / (1260.0 * x * x2 * x2)
        - 1.0 / (1680.0 * x * x2 * x2 * x2);
    (x - 0.5) * x.ln() - x + 0.5 * (TAU).ln() + series - shift
}

/// Regularised upper incomplete gamma `Q(a, x) = Γ(a, x)/Γ(a)`: the power series of
/// `P = 1 − Q` below `x = a + 1`, Legendre's continued fraction (modified Lentz) above.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let prefactor = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut term, mut sum) = (1.0 / a, 1.0 / a);
        for n in 1..100_000 {
            term *= x / (a + n as f64);
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * prefactor).max(0.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..100_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        prefactor * h
    }
}

/// Upper tail `P(χ²_dof > stat)`.
pub fn chi2_sf(stat: f64, dof: usize) -> f64 {
    gamma_q(0.5 * dof as f64, 0.5 * stat)
}

/// The per-test threshold for an overall false-alarm rate `alpha` over `m` tests (Šidák).
pub fn sidak(alpha: f64, m: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / m as f64)
}

fn simpson_step(f: &dyn Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> (f64, f64, f64) {
    let m = 0.5 * (a + b);
    let fm = f(m);
    (m, fm, (b - a) / 6.0 * (fa + 4.0 * fm + fb))
}

#[allow(clippy::too_many_arguments)]
fn simpson_rec(
    f: &dyn Fn(f64) -> f64,
    (a, fa): (f64, f64),
    (m, fm): (f64, f64),
    (b, fb): (f64, f64),
    whole: f64,
    eps: f64,
    depth: u32,
    min_depth: u32,
) -> f64 {
    let (lm, flm, left) = simpson_step(f, a, fa, m, fm);
    let (rm, frm, right) = simpson_step(f, m, fm, b, fb);
    let delta = left + right - whole;
    if depth == 0 || (min_depth == 0 && delta.abs() <= 15.0 * eps) {
        return left + right + delta / 15.0;
    }
    let md = min_depth.saturating_sub(1);
    simpson_rec(
        f,
        (a, fa),
        (lm, flm),
        (m, fm),
        left,
        0.5 * eps,
        depth - 1,
        md,
    ) + simpson_rec(
        f,
        (m, fm),
        (rm, frm),
        (b, fb),
        right,
        0.5 * eps,
        depth - 1,
        md,
    )
}

/// Adaptive Simpson quadrature of `f` over `[a, b]` to absolute error about `eps`,
/// bisecting at least `min_depth` times (so a narrow peak is not stepped over).
pub fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, eps: f64, min_depth: u32) -> f64 {
    let (fa, fb) = (f(a), f(b));
    let (m, fm, whole) = simpson_step(f, a, fa, b, fb);
    simpson_rec(f, (a, fa), (m, fm), (b, fb), whole, eps, 16, min_depth)
}

/// The unit direction of `(cos θ, φ)`.
pub fn direction(c: f64, phi: f64) -> Vec3 {
    let s = (1.0 - c * c).max(0.0).sqrt();
    Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32)
}

/// The histogram's cells: `n_cos × n_phi` over `cos θ ∈ [cos_lo, cos_hi]`, `φ ∈ [0, 2π)`.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    pub cos_lo: f64,
    pub cos_hi: f64,
    pub n_cos: usize,
    pub n_phi: usize,
}

impl Domain {
    pub const HEMISPHERE: Domain = Domain {
        cos_lo: 0.0,
        cos_hi: 1.0,
        n_cos: 10,
        n_phi: 20,
    };
    pub const SPHERE: Domain = Domain {
        cos_lo: -1.0,
        cos_hi: 1.0,
        n_cos: 20,
        n_phi: 20,
    };

    fn cell(&self, w: Vec3) -> Option<usize> {
        let c = w.z as f64;
        if c < self.cos_lo || c > self.cos_hi {
            return None;
        }
        let t = (c - self.cos_lo) / (self.cos_hi - self.cos_lo);
        let i = ((t * self.n_cos as f64) as usize).min(self.n_cos - 1);
        let phi = (w.y as f64).atan2(w.x as f64).rem_euclid(TAU);
        let j = ((phi / TAU * self.n_phi as f64) as usize).min(self.n_phi - 1);
        Some(i * self.n_phi + j)
    }
}

/// The outcome of one test.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub p_value: f64,
    pub stat: f64,
    pub dof: usize,
    /// `∫ pdf dω` over the domain, from the cell integrals.
    pub integral: f64,
    /// Fraction of samples that succeeded (and fell in the domain).
    pub success: f64,
}

/// Draws `n` samples (keyed by `seed`) and tests their histogram against `pdf`.
pub fn test(
    domain: Domain,
    n: usize,
    seed: u64,
    sample: &dyn Fn(&mut Rng) -> Option<Vec3>,
    pdf: &dyn Fn(Vec3) -> f64,
) -> Outcome {
    let cells = domain.n_cos * domain.n_phi;
    let mut observed = vec![0.0f64; cells + 1];
    let mut rng = keyed_rng(seed, 0xc412, 0);
    for _ in 0..n {
        match sample(&mut rng).and_then(|w| domain.cell(w)) {
            Some(i) => observed[i] += 1.0,
            None => observed[cells] += 1.0,
        }
    }
    let dc = (domain.cos_hi - domain.cos_lo) / domain.n_cos as f64;
    let dphi = TAU / domain.n_phi as f64;
    let mut expected = vec![0.0f64; cells + 1];
    for i in 0..domain.n_cos {
        let (c0, c1) = (
            domain.cos_lo + i as f64 * dc,
            domain.cos_lo + (i + 1) as f64 * dc,
        );
        for j in 0..domain.n_phi {
            let (p0, p1) = (j as f64 * dphi, (j + 1) as f64 * dphi);
            let inner = |c: f64| simpson(&|phi| pdf(direction(c, phi)), p0, p1, 1e-6, 4);
            // 10⁻⁷ per cell: a tenth of a sample at 10⁶ samples.
            expected[i * domain.n_phi + j] = simpson(&inner, c0, c1, 1e-7, 6);
        }
    }
    let integral: f64 = expected[..cells].iter().sum();
    for e in &mut expected[..cells] {
        *e *= n as f64;
    }
    expected[cells] = (n as f64 * (1.0 - integral)).max(0.0);
    // Pool the cells expecting fewer than 5 samples (the smallest first) into one cell.
    let mut order: Vec<usize> = (0..=cells).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    let mut kept = Vec::new();
    for &k in &order {
        if expected[k] < 5.0 || pool_e > 0.0 && pool_e < 5.0 {
            pool_o += observed[k];
            pool_e += expected[k];
        } else {
            kept.push((observed[k], expected[k]));
        }
    }
    if pool_e > 0.0 || pool_o > 0.0 {
        kept.push((pool_o, pool_e));
    }
    let mut stat = 0.0;
    for &(o, e) in &kept {
        if e <= 0.0 {
            if o > 0.0 {
                stat = f64::INFINITY;
            }
            continue;
        }
        stat += (o - e) * (o - e) / e;
    }
    let dof = kept.len().saturating_sub(1).max(1);
    Outcome {
        p_value: chi2_sf(stat, dof),
        stat,
        dof,
        integral,
        success: 1.0 - observed[cells] / n as f64,
    }
}

/// `∫ f dω` over the sphere (or `cos θ ∈ [lo, hi]`) by the midpoint rule in `(θ, φ)` with
/// `n_theta × 2 n_theta` nodes.
pub fn sphere_integral(f: &dyn Fn(Vec3) -> f64, lo: f64, hi: f64, n_theta: usize) -> f64 {
    let (t0, t1) = (hi.acos(), lo.acos());
    let dt = (t1 - t0) / n_theta as f64;
    let n_phi = 2 * n_theta;
    let dphi = TAU / n_phi as f64;
    let mut sum = 0.0;
    for i in 0..n_theta {
        let theta = t0 + (i as f64 + 0.5) * dt;
        let (s, c) = theta.sin_cos();
        let mut row = 0.0;
        for j in 0..n_phi {
            row += f(direction(c, (j as f64 + 0.5) * dphi));
        }
        sum += row * s;
    }
    sum * dt * dphi
}

#[test]
fn chi2_tail_matches_closed_forms_and_tables() {
    // Two degrees of freedom: Q = e^{−x/2}.
    for x in [0.1, 1.0, 5.0, 20.0] {
        assert!((chi2_sf(x, 2) - (-x / 2.0f64).exp()).abs() < 1e-12);
    }
    // One: Q(1/2, x/2) = erfc(√(x/2)); at x = 3.841459 it is 0.05.
    assert!((chi2_sf(3.841459, 1) - 0.05).abs() < 1e-6);
    // 99.9% quantiles from the standard tables (dof 10: 29.588, dof 100: 149.449).
    assert!((chi2_sf(29.588, 10) - 1e-3).abs() < 1e-6);
    assert!((chi2_sf(149.449, 100) - 1e-3).abs() < 1e-6);
    assert!((ln_gamma(0.5) - 0.5 * PI.ln()).abs() < 1e-12);
    assert!((ln_gamma(7.0) - 720.0f64.ln()).abs() < 1e-12);
}
