//! Stochastic Lightcuts against brute force on identical VPLs and gather points: unbiased
//! (the mean of independent renders converges to the exact sum), error falling as 1/√spp.

use crate::common::*;
use manylight::film::{metrics, Film};
use manylight::solver::stochastic_lightcuts::StochasticSettings;
use manylight::solver::Inputs;

fn render(p: &Prepared, g: &Inputs<'_>, sample_seed: u64) -> Film {
    let s = StochasticSettings {
        sample_seed,
        ..Default::default()
    };
    let f = p.solve(g, &s);
    assert_eq!(f.count_nonfinite(), 0);
    assert!(f.pixels.iter().all(|p| p.min_element() >= 0.0), "negative");
    f
}

/// 16 independent 1-spp renders: their mean image equals brute force's within the
/// standard error of that mean (per channel of the image mean), and averaging them cuts
/// the per-pixel error about 4× (as unbiased estimates must; a biased one would stall).
#[test]
fn mean_of_independent_renders_is_brute_force() {
    let p = Prepared::cornell(24, 1500);
    let g = p.inputs(1);
    let exact = p.exact(&g);
    let renders: Vec<Film> = (0..16).map(|s| render(&p, &g, s)).collect();
    let want = exact.mean();
    for c in 0..3 {
        let v: Vec<f64> = renders.iter().map(|f| f.mean()[c]).collect();
        let m = v.iter().sum::<f64>() / 16.0;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 15.0;
        let se = (var / 16.0).sqrt();
        eprintln!(
            "channel {c}: mean {m:.6} ± {se:.2e}, brute force {:.6}",
            want[c]
        );
        assert!(se > 0.0, "renders with different seeds must differ");
        assert!(
            (m - want[c]).abs() <= 4.0 * se + 1e-9,
            "channel {c}: {m} vs {}",
            want[c]
        );
    }
    let mut avg = Film::new(exact.width, exact.height);
    for f in &renders {
        for (a, p) in avg.pixels.iter_mut().zip(&f.pixels) {
            *a += *p / 16.0;
        }
    }
    let one = metrics::diff(&renders[0], &exact)
        .expect("size")
        .mean_rel_error;
    let sixteen = metrics::diff(&avg, &exact).expect("size").mean_rel_error;
    eprintln!("mean relative error: one render {one:.4}, mean of 16 {sixteen:.4}");
    assert!(sixteen < 0.35 * one, "{sixteen} vs {one}");
}

/// The error against brute force on the same gather points falls as 1/√spp: each 4×
/// more samples per pixel halves the mean relative error.
#[test]
fn error_falls_as_one_over_root_spp() {
    let p = Prepared::cornell(24, 1500);
    let errors: Vec<f64> = [1, 4, 16]
        .iter()
        .map(|&spp| {
            let g = p.inputs(spp);
            let f = render(&p, &g, 0);
            metrics::diff(&f, &p.exact(&g))
                .expect("size")
                .mean_rel_error
        })
        .collect();
    eprintln!("mean relative error at 1, 4, 16 spp: {errors:?}");
    for w in errors.windows(2) {
        let r = w[1] / w[0];
        assert!((0.35..0.7).contains(&r), "{errors:?}: ratio {r}");
    }
}
