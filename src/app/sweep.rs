//! `manylight sweep SCENE --methods … --out DIR`: the command-line side of
//! [`crate::sweep`]. Validates the methods, `--values`, `--repeat` and a given
//! `--reference` (its size and finite pixels) before anything renders, declares every
//! output (`results.csv`, `error_vs_time.png`, the reference, `--images`), runs the sweep
//! and commits them together.

use super::{backend_kind, progress_bar};
use crate::cli::SweepArgs;
use crate::film;
use crate::output::{Kind, Outputs};
use crate::scene::Scene;
use crate::solver::{Backend, Method, Prepare, VplSource};
use crate::util::error::{Error, Result};
use std::path::PathBuf;

/// `lightcuts=0.01,0.02` → (method, values).
fn parse_values(text: &str) -> Result<(&'static Method, Vec<f64>)> {
    let bad = |why: String| Error::Usage(format!("--values {text}: {why}"));
    let (name, list) = text
        .split_once('=')
        .ok_or_else(|| bad("expected METHOD=V,V,...".into()))?;
    let method = crate::solver::method(name.trim()).ok_or_else(|| {
        bad(format!(
            "unknown method `{name}` (known: {})",
            crate::solver::TABLE.names().join(", ")
        ))
    })?;
    let values = list
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("`{v}` is not a number")))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((method, values))
}

pub fn run(a: &SweepArgs) -> Result<()> {
    if a.methods.is_empty() {
        return Err(Error::Usage("--methods is empty".into()));
    }
    if a.repeat == 0 {
        return Err(Error::Usage("--repeat must be at least 1".into()));
    }
    if !a.metric.available() {
        let name = clap::ValueEnum::to_possible_value(&a.metric).map_or_else(
            || a.metric.label().to_string(),
            |v| v.get_name().to_string(),
        );
        return Err(Error::Usage(format!(
            "--metric {name}: ꟻLIP is {}",
            film::flip::UNAVAILABLE
        )));
    }
    a.method_flags.check(&a.methods).map_err(Error::Usage)?;
    // Every run sets its method's knob: a value given for it would be dropped.
    for m in &a.methods {
        let knob = m.knob.as_ref();
        if let Some(flag) = knob
            .iter()
            .flat_map(|k| k.flags)
            .find(|f| a.method_flags.given(f))
        {
            return Err(Error::Usage(format!(
                "--{flag} is the knob the sweep varies for {m}; choose its values with --values {m}=V,V,..."
            )));
        }
    }
    let settings = a
        .methods
        .iter()
        .map(|&m| a.method_flags.own_settings(m))
        .collect::<std::result::Result<Vec<_>, String>>()
        .map_err(Error::Usage)?;
    let values = a
        .values
        .iter()
        .map(|v| parse_values(v))
        .collect::<Result<Vec<_>>>()?;
    for (m, _) in &values {
        if !a.methods.contains(m) {
            return Err(Error::Usage(format!(
                "--values names {m}, which is not in --methods"
            )));
        }
    }
    let runs = crate::sweep::plan(&a.methods, &values).map_err(Error::Usage)?;
    let backend = backend_kind(a.backend, a.quiet)?;
    let mut ov = a.scene_overrides.overrides();
    ov.spp = a.spp;
    let scene = Scene::load(&a.scene, &ov)?;
    let spp = scene.spp;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut files = Outputs::new();
    files.inputs(scene.inputs().iter().map(PathBuf::as_path))?;
    files.inputs(a.reference.iter().chain(&a.load_vpls).map(PathBuf::as_path))?;
    let (csv, png) = (a.out.join("results.csv"), a.out.join("error_vs_time.png"));
    files.declare(&csv, Kind::Csv)?;
    files.declare(&png, Kind::Png)?;
    let reference_out = a.out.join("reference.exr");
    if a.reference.is_none() {
        files.declare(&reference_out, Kind::Exr)?;
    }
    if a.images {
        for r in &runs {
            files.declare(
                &crate::sweep::image_path(&a.out, r.method, r.value),
                Kind::Exr,
            )?;
        }
    }
    let reference = match &a.reference {
        None => None,
        Some(p) => {
            let f = film::read_exr(p)?;
            let bad = f.count_nonfinite();
            if bad > 0 {
                return Err(Error::input(
                    p,
                    None,
                    format!("{bad} pixels are NaN or infinite; cannot be a reference"),
                ));
            }
            if (f.width, f.height) != (w, h) {
                return Err(Error::input(
                    p,
                    None,
                    format!(
                        "reference is {}×{} but the sweep renders {w}×{h} (set --width/--height)",
                        f.width, f.height
                    ),
                ));
            }
            Some(f)
        }
    };
    // The costliest method's render, plus the reference and one run's image held beside it.
    let mut how = Prepare::new(&scene);
    how.vpls = a
        .load_vpls
        .clone()
        .map_or(VplSource::Generate, VplSource::File);
    how.methods = settings.clone();
    how.extra_memory = vec![(
        "reference and run images",
        (w as u64 * h as u64).saturating_mul(2 * 12),
    )];
    let inputs = crate::solver::prepare(&scene, Backend::Build(backend), how)?;
    let (lights, vis) = (&inputs.lights, inputs.vis());
    let shared = crate::sweep::Shared {
        inputs: &inputs,
        settings: &settings,
    };
    let len = crate::sweep::progress_len(w * h, &runs, reference.is_some(), a.repeat);
    let pb = progress_bar(len, a.quiet);
    let meta = |what: String| {
        vec![
            ("manylight.sweep".to_string(), what),
            (
                "manylight.scene".to_string(),
                crate::util::provenance::escape_path(&a.scene),
            ),
            ("manylight.seed".to_string(), scene.vpl.seed.to_string()),
            ("manylight.render_seed".to_string(), scene.seed.to_string()),
            ("manylight.vpls".to_string(), lights.len().to_string()),
            ("manylight.backend".to_string(), vis.name().to_string()),
        ]
    };
    let out = crate::sweep::execute(
        &shared,
        &runs,
        reference,
        a.repeat,
        a.metric,
        &pb,
        |r, f| {
            if a.images {
                film::stage_exr(
                    &mut files,
                    &crate::sweep::image_path(&a.out, r.method, r.value),
                    f,
                    &meta(format!("{} {}", r.method, r.value_text())),
                )?;
            }
            Ok(())
        },
    )?;
    pb.finish_and_clear();
    if out.rendered_reference {
        film::stage_exr(
            &mut files,
            &reference_out,
            &out.reference,
            &meta("reference: brute force, all VPLs".into()),
        )?;
    }
    crate::sweep::stage_csv(&mut files, &csv, &out.results)?;
    let series: Vec<crate::sweep::plot::Series> = a
        .methods
        .iter()
        .map(|&m| crate::sweep::plot::Series {
            label: match &m.knob {
                Some(k) => format!("{m} (over {})", k.name),
                None => m.to_string(),
            },
            points: out
                .results
                .iter()
                .filter(|r| r.method == m)
                .map(|r| (r.time_s, a.metric.of(&r.metrics), r.pareto, r.value_text()))
                .collect(),
        })
        .collect();
    let title = format!(
        "{}: {w}x{h}, {} spp, {} VPLs, {}, {} threads",
        a.scene
            .parent()
            .and_then(|p| p.file_name())
            .unwrap_or(a.scene.as_os_str())
            .to_string_lossy(),
        spp,
        lights.len(),
        vis.name(),
        rayon::current_num_threads()
    );
    let labelled =
        crate::sweep::plot::error_vs_time_png(&mut files, &png, &title, a.metric.label(), &series)?;
    files.commit()?;
    if !a.quiet {
        if !labelled {
            log::info!(
                "note: no font found (set MANYLIGHT_FONT or install fonts-dejavu-core); the plot has no text"
            );
        }
        outln!(
            "{:<10} {:<13} {:>9} {:>10} {:>13} {:>10} {:>10} {:>8} {:>9} {:>6}",
            "method",
            "parameter",
            "value",
            "time s",
            "shadow rays",
            "mean err",
            "p99 err",
            "SSIM",
            "HDR-ꟻLIP",
            "pareto"
        );
        for r in &out.results {
            outln!(
                "{:<10} {:<13} {:>9} {:>10.3} {:>13} {:>9.3}% {:>9.3}% {:>8.5} {:>9} {:>6}",
                r.method.name,
                r.parameter_name,
                r.value_text(),
                r.time_s,
                r.shadow_rays,
                100.0 * r.metrics.mean_rel_error,
                100.0 * r.metrics.p99_rel_error,
                r.metrics.ssim,
                r.metrics
                    .hdr_flip
                    .map_or_else(|| "n/a".into(), |v| format!("{v:.5}")),
                if r.pareto { "*" } else { "" }
            );
        }
        log::info!("wrote {} and {}", csv.display(), png.display());
    }
    Ok(())
}
