//! Requested against achieved error: every method with `--target-error` on every scene,
//! against brute force over the same VPLs and gather points ([`crate::render::target`]).
//!
//! Per (scene, method): the knob the pilot chose, the pilot's estimate and its 95%
//! interval, the full image's achieved mean relative error, whether it lies in the
//! interval (to 10⁻⁵, the float rounding of two exact sums taken in different orders), and the time.

use super::{BenchScene, Options, Table};
use crate::film::metrics;
use crate::render::{self, RenderConfig};
use crate::scene::Scene;
use crate::solver::{Settings, METHODS};
use crate::visibility::BackendKind;
use indicatif::ProgressBar;

/// The requested mean relative error.
pub const TARGET: f64 = 0.01;

/// `settings` at 1 spp on `backend`, for `target` when given.
fn config(
    scene: &Scene,
    settings: Box<dyn Settings>,
    backend: BackendKind,
    target: Option<f64>,
) -> RenderConfig {
    let mut c = RenderConfig::new(scene, settings, backend);
    c.inputs.spp = 1;
    c.target_error = target;
    c
}
/// The section's Markdown.
pub fn section(
    scenes: &[BenchScene],
    opts: &Options,
    backend: BackendKind,
) -> crate::util::error::Result<String> {
    let vpls = if opts.quick { 2000 } else { 5000 };
    let hidden = ProgressBar::hidden();
    let mut t = Table::new(&[
        "scene",
        "size",
        "method",
        "knob = value",
        "pilot estimate [95% CI]",
        "achieved",
        "in CI",
        "time (s)",
    ]);
    let (mut inside, mut pairs) = (0, 0);
    // `--quick`: the first scene only (a pilot per knob value makes this the costliest
    // section).
    let take = if opts.quick { 1 } else { scenes.len() };
    for s in scenes.iter().take(take) {
        let mut scene = s.scene.clone();
        scene.vpl.count = vpls;
        let brute = (crate::solver::brute::METHOD.defaults)();
        let reference = render::render(&scene, &config(&scene, brute, backend, None), &hidden)?;
        for m in METHODS.iter().filter(|m| m.name != "brute") {
            let out = render::render(
                &scene,
                &config(&scene, (m.defaults)(), backend, Some(TARGET)),
                &hidden,
            )?;
            let Some(p) = &out.pilot else { continue };
            let achieved = metrics::diff(&out.film, &reference.film)
                .map_err(|e| crate::util::error::Error::Usage(e.to_string()))?
                .mean_rel_error;
            let ok = p.ci95[0] - 1e-5 <= achieved && achieved <= p.ci95[1] + 1e-5;
            pairs += 1;
            inside += usize::from(ok);
            let knob = match (p.knob, p.value) {
                (Some(k), Some(v)) if v.fract() == 0.0 => format!("{k} = {v}"),
                (Some(k), Some(v)) => format!("{k} = {v:.4}"),
                _ => "exact".into(),
            };
            t.row(&[
                s.name.into(),
                format!("{}×{}", scene.camera.width, scene.camera.height),
                m.name.into(),
                knob,
                format!(
                    "{:.2}% [{:.2}, {:.2}]",
                    100.0 * p.estimated_error,
                    100.0 * p.ci95[0],
                    100.0 * p.ci95[1]
                ),
                format!("{:.2}%", 100.0 * achieved),
                if ok { "yes" } else { "no" }.into(),
                format!("{:.2}", out.time.total),
            ]);
        }
    }
    Ok(format!(
        "### Requested against achieved error\n\n`--target-error {TARGET}`, {vpls} VPLs, 1 spp, backend {backend}; \
         achieved: mean relative error of the full image against brute force over the same VPLs. \
         {inside} of {pairs} pairs lie in the pilot's interval.\n\n{}\n",
        t.finish()
    ))
}
