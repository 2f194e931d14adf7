//! Environment light: radiance arriving from infinitely far away, from a latitude-longitude
//! map (or one constant radiance), converted to directional VPLs by importance sampling
//! (the Lightcuts paper's treatment of HDR environment maps: Walter et al. 2005, §5).
//!
//! **Mapping.** `ω` is the unit direction *towards* the environment (where light comes
//! from), `+y` up. With the map turned by `rotation` about `+y`:
//! `θ = acos(ω_y) ∈ [0, π]` (row `⌊θ/π · H⌋`, row 0 at the zenith) and
//! `φ = atan2(ω_z, ω_x) − rotation ∈ [0, 2π)` (column `⌊φ/2π · W⌋`).
//! A texel of row `y` covers the solid angle `Ω_y = (2π/W)(cos θ_y − cos θ_{y+1})`, with
//! `θ_y = π·y/H` (exact, so even a 1×1 map covers 4π).
//!
//! **Sampling.** Texels are chosen with probability ∝ `luminance · Ω_y` (the texel's
//! share of `∫L dω`), through a marginal over rows and a conditional per row, then a point
//! uniform in solid angle within the texel (`φ` uniform, `cos θ` uniform). The pdf of `ω`
//! in texel `(x, y)` is exactly `p_texel / Ω_y`.

use crate::math::{luminance, Distribution1D, Rgb};
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// A lat-long environment map with its sampling distribution.
#[derive(Clone, Debug)]
pub struct Environment {
    pub width: usize,
    pub height: usize,
    /// Radiance (W/m²/sr), row-major, row 0 at the zenith (already scaled).
    pub texels: Vec<Rgb>,
    /// Turn of the map about `+y`, radians.
    pub rotation: f32,
    /// Directional VPLs the environment becomes (`[vpl] env_count`).
    pub vpl_count: usize,
    /// Solid angle of one texel of each row.
    omega: Vec<f32>,
    rows: Distribution1D,
    columns: Vec<Distribution1D>,
}

/// `cos θ` at the top edge of row `y` of `h`.
fn edge_cos(y: usize, h: usize) -> f32 {
    (PI * y as f32 / h as f32).cos()
}

impl Environment {
    /// A map of `width × height` radiance texels (row 0 at the zenith). Texels must be
    /// finite and non-negative (the scene loader checks).
    pub fn new(
        width: usize,
        height: usize,
        texels: Vec<Rgb>,
        rotation: f32,
        vpl_count: usize,
    ) -> Self {
        debug_assert_eq!(texels.len(), width * height);
        let mut row_weights = Vec::with_capacity(height);
        let mut columns = Vec::with_capacity(height);
        let omega: Vec<f32> = (0..height)
            .map(|y| {
                (TAU / width as f32 * (edge_cos(y, height) - edge_cos(y + 1, height))).max(0.0)
            })
            .collect();
        for (y, &om) in omega.iter().enumerate() {
            let w: Vec<f64> = texels[y * width..(y + 1) * width]
                .iter()
                .map(|&l| f64::from(luminance(l).max(0.0) * om))
                .collect();
            let d = Distribution1D::new(&w);
            row_weights.push(d.total());
            columns.push(d);
        }
        Environment {
            width,
            height,
            texels,
            rotation,
            vpl_count,
            omega,
            rows: Distribution1D::new(&row_weights),
            columns,
        }
    }

    /// One constant radiance from every direction.
    pub fn constant(radiance: Rgb, vpl_count: usize) -> Self {
        Environment::new(1, 1, vec![radiance], 0.0, vpl_count)
    }

    fn texel_of(&self, w: Vec3) -> (usize, usize) {
        let theta = w.y.clamp(-1.0, 1.0).acos();
        let phi = (w.z.atan2(w.x) - self.rotation).rem_euclid(TAU);
        let x = ((phi / TAU * self.width as f32) as usize).min(self.width - 1);
        let y = ((theta / PI * self.height as f32) as usize).min(self.height - 1);
        (x, y)
    }

    /// Radiance arriving from unit direction `w` (nearest texel).
    pub fn eval(&self, w: Vec3) -> Rgb {
        let (x, y) = self.texel_of(w);
        self.texels[y * self.width + x]
    }

    /// [`Environment::sample`] with the point inside the texel taken from where `u` fell in
    /// the texel's CDF intervals, so stratified `u` give stratified directions even for a
    /// one-texel (constant) map.
    pub fn sample_stratified(&self, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
        let (y, _, ty) = self.rows.sample_remap(u[0])?;
        let (_, _, tx) = self.columns[y].sample_remap(u[1])?;
        self.sample(u, [tx, ty])
    }

    /// Solid-angle pdf of [`Environment::sample`] returning `w`.
    pub fn pdf(&self, w: Vec3) -> f32 {
        if self.rows.is_empty() {
            return 0.0;
        }
        let (x, y) = self.texel_of(w);
        if self.rows.pmf(y) <= 0.0 || self.omega[y] <= 0.0 {
            return 0.0;
        }
        let p = self.rows.pmf(y) * self.columns[y].pmf(x);
        p as f32 / self.omega[y]
    }

    /// A direction towards the environment from `u` (texel choice) and `jitter` (point in
    /// the texel), with its radiance and solid-angle pdf; `None` for a black map.
    pub fn sample(&self, u: [f32; 2], jitter: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
        let (y, py) = self.rows.sample(u[0])?;
        let (x, px) = self.columns[y].sample(u[1])?;
        let (c0, c1) = (edge_cos(y, self.height), edge_cos(y + 1, self.height));
        let ct = c0 + (c1 - c0) * jitter[1];
        let st = (1.0 - ct * ct).max(0.0).sqrt();
        let phi = TAU * (x as f32 + jitter[0]) / self.width as f32 + self.rotation;
        let w = Vec3::new(st * phi.cos(), ct, st * phi.sin());
        if self.omega[y] <= 0.0 {
            return None;
        }
        let pdf = (py * px) as f32 / self.omega[y];
        Some((w, self.texels[y * self.width + x], pdf))
    }

    /// `∫ L dω` over the sphere, per channel (W/m² through a surface facing every way).
    pub fn integral(&self) -> Rgb {
        let mut sum = Rgb::ZERO;
        for y in 0..self.height {
            for x in 0..self.width {
                sum += self.texels[y * self.width + x] * self.omega[y];
            }
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::keyed_rng;

    fn test_map() -> Environment {
        let (w, h) = (16, 8);
        let texels = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                Rgb::splat(
                    0.1 + ((x * 7 + y * 3) % 5) as f32 + if (x, y) == (3, 2) { 50.0 } else { 0.0 },
                )
            })
            .collect();
        Environment::new(w, h, texels, 0.7, 64)
    }

    /// Frequency test: texel hit counts match `pdf × texel solid angle × n`
    /// (χ² over the texels, well under its 99.9% quantile).
    #[test]
    fn sampling_matches_pdf() {
        let env = test_map();
        let n = 400_000;
        let mut counts = vec![0u64; env.width * env.height];
        let mut rng = keyed_rng(1, 99, 0);
        for _ in 0..n {
            let (w, _, pdf) = env.sample(rng.next2(), rng.next2()).expect("sample");
            assert!(
                (pdf / env.pdf(w) - 1.0).abs() < 1e-3,
                "pdf {pdf} vs {}",
                env.pdf(w)
            );
            let (x, y) = env.texel_of(w);
            counts[y * env.width + x] += 1;
        }
        let mut chi2 = 0.0;
        for y in 0..env.height {
            let dw = env.omega[y];
            for x in 0..env.width {
                // pdf at the texel's centre direction.
                let theta = PI * (y as f32 + 0.5) / env.height as f32;
                let phi = TAU * (x as f32 + 0.5) / env.width as f32 + env.rotation;
                let c = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                let expected = f64::from(env.pdf(c) * dw) * n as f64;
                let o = counts[y * env.width + x] as f64;
                chi2 += (o - expected).powi(2) / expected;
            }
        }
        // 127 degrees of freedom: the 99.9% quantile is about 181.
        assert!(chi2 < 181.0, "chi2 = {chi2}");
    }

    /// The pdf integrates to 1 over the sphere, and `E[L/pdf] = ∫L dω`.
    #[test]
    fn pdf_normalised_and_estimator_unbiased() {
        let env = test_map();
        let mut rng = keyed_rng(2, 99, 0);
        let n = 200_000;
        let (mut integral, mut est) = (0.0f64, Rgb::ZERO.as_dvec3());
        for _ in 0..n {
            let w = crate::math::uniform_sphere(rng.next2());
            integral += f64::from(env.pdf(w)) * 4.0 * std::f64::consts::PI / n as f64;
            let (_, l, pdf) = env.sample(rng.next2(), rng.next2()).expect("sample");
            est += (l / pdf).as_dvec3() / n as f64;
        }
        assert!((integral - 1.0).abs() < 0.01, "∫pdf = {integral}");
        let want = env.integral().as_dvec3();
        assert!(
            ((est - want).abs() / want).max_element() < 1e-3,
            "{est} vs {want}"
        );
    }

    #[test]
    fn constant_map_is_uniform_and_rotation_turns_the_map() {
        let env = Environment::constant(Rgb::ONE, 1);
        let p = env.pdf(Vec3::Y.lerp(Vec3::X, 0.3).normalize());
        assert!((p * 4.0 * PI - 1.0).abs() < 1e-5, "pdf {p}");
        assert!((env.integral().x / (4.0 * PI) - 1.0).abs() < 1e-5);
        let a = test_map();
        let mut b = test_map();
        b.rotation += 0.5;
        let w = Vec3::new(0.3, 0.2, -0.9).normalize();
        let turned = glam::Quat::from_rotation_y(-0.5) * w;
        assert_eq!(a.eval(w), b.eval(turned));
    }
}
