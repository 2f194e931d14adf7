//! `manylight sweep` and `manylight diff` outputs as a user reads them: the CSV's rows and
//! columns, a PNG that opens, a given reference giving the same numbers as the rendered
//! one, the error image's colours, and clear errors for bad input.

use crate::common::*;
use manylight::film::{metrics, write_exr, Film};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn cornell() -> PathBuf {
    repo().join("scenes/cornell_mcguire/scene.toml")
}

/// `sweep` on the Cornell box at 32², 2,000 VPLs, with extra flags.
fn sweep(out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    manylight()
        .arg("sweep")
        .arg(cornell())
        .args(["--vpls", "2000", "--width", "32", "--height", "32", "-q"])
        .arg("--out")
        .arg(out)
        .args(extra)
        .envs(env.iter().copied())
        .output()
        .expect("run")
}

/// The CSV as one map per row, keyed by the header.
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("results.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "row {l}");
            header
                .iter()
                .cloned()
                .zip(cells.into_iter().map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

fn check_png(path: &Path) {
    let img = image::open(path).expect("plot opens as an image");
    let (w, h) = manylight::sweep::plot::SIZE;
    assert_eq!((img.width(), img.height()), (w, h));
    // Something was drawn: not a blank canvas.
    let rgb = img.to_rgb8();
    let non_white = rgb.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        non_white > 1000,
        "plot looks empty ({non_white} pixels drawn)"
    );
}

#[test]
fn sweep_writes_csv_plot_and_reference() {
    let dir = scratch("sweep_cornell");
    let res = sweep(&dir, &[], &[]);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let rows = read_csv(&dir.join("results.csv"));
    let key = |r: &HashMap<String, String>| (r["method"].clone(), r["parameter"].clone());
    let keys: Vec<(String, String)> = rows.iter().map(key).collect();
    let expected: Vec<(String, String)> = [
        ("brute", "0.015625"),
        ("brute", "0.0625"),
        ("brute", "0.25"),
        ("brute", "1"),
        ("lightcuts", "0.1"),
        ("lightcuts", "0.05"),
        ("lightcuts", "0.02"),
        ("lightcuts", "0.01"),
        ("lightcuts", "0.005"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(keys, expected);
    for r in &rows {
        assert!(num(r, "time_s") > 0.0);
        assert!(num(r, "shadow_rays") > 0.0);
        let s = num(r, "ssim");
        assert!(s > 0.0 && s <= 1.0 + 1e-12, "ssim {s}");
        if manylight::film::flip::AVAILABLE {
            for k in ["flip", "hdr_flip"] {
                let v = num(r, k);
                assert!((0.0..=1.0).contains(&v), "{k} {v}");
            }
        } else {
            assert_eq!((r["flip"].as_str(), r["hdr_flip"].as_str()), ("", ""));
        }
    }
    // Brute force over all VPLs is the reference: zero error, SSIM 1.
    let full = &rows[3];
    assert_eq!(num(full, "mean_rel_error"), 0.0);
    assert_eq!(num(full, "max_rel_error"), 0.0);
    assert!((num(full, "ssim") - 1.0).abs() < 1e-8);
    if manylight::film::flip::AVAILABLE {
        assert_eq!(num(full, "hdr_flip"), 0.0);
        assert_eq!(num(full, "flip"), 0.0);
        // Fewer lights: more noise, larger HDR-ꟻLIP.
        assert!(num(&rows[0], "hdr_flip") > num(&rows[2], "hdr_flip"));
    }
    assert_eq!(num(full, "vpls"), 2001.0, "{full:?}");
    // Fewer lights and looser thresholds cost accuracy.
    assert!(num(&rows[0], "mean_rel_error") > num(&rows[2], "mean_rel_error"));
    assert!(num(&rows[0], "vpls") < num(&rows[2], "vpls"));
    assert!(num(&rows[4], "mean_rel_error") > num(&rows[8], "mean_rel_error"));
    assert!(num(&rows[4], "shadow_rays") < num(&rows[8], "shadow_rays"));
    // The reference is on the front; a front exists.
    assert_eq!(full["pareto"], "true");
    check_png(&dir.join("error_vs_time.png"));
    let reference = manylight::film::read_exr(&dir.join("reference.exr")).expect("reference");
    assert_eq!((reference.width, reference.height), (32, 32));
    let leftovers = std::fs::read_dir(&dir)
        .expect("dir")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .count();
    assert_eq!(leftovers, 0, "temporary files left behind");
}

/// A given reference gives the same numbers as the rendered one (same VPLs, deterministic
/// solver); the plot is still a PNG without a font.
#[test]
fn sweep_with_given_reference_matches() {
    let dir = scratch("sweep_given_ref");
    let first = dir.join("first");
    let res = sweep(
        &first,
        &["--methods", "brute", "--values", "brute=1", "--images"],
        &[],
    );
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(first.join("brute_1.exr").is_file());
    let second = dir.join("second");
    let reference = first.join("reference.exr");
    let res = sweep(
        &second,
        &[
            "--methods",
            "lightcuts,brute",
            "--values",
            "lightcuts=0.02",
            "--values",
            "brute=0.25,1",
            "--reference",
            reference.to_str().expect("utf-8 path"),
        ],
        &[("MANYLIGHT_FONT", "none")],
    );
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(
        !second.join("reference.exr").exists(),
        "given reference is not rewritten"
    );
    let rows = read_csv(&second.join("results.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0]["method"], "lightcuts");
    // Brute force over all VPLs, rendered again, equals the given reference exactly.
    assert_eq!(num(&rows[2], "mean_rel_error"), 0.0, "{:?}", rows[2]);
    assert!(num(&rows[1], "mean_rel_error") > 0.0);
    // And Lightcuts measured against it as in a sweep that renders the reference.
    let third = dir.join("third");
    let res = sweep(
        &third,
        &["--methods", "lightcuts", "--values", "lightcuts=0.02"],
        &[],
    );
    assert!(res.status.success());
    let own = read_csv(&third.join("results.csv"));
    for k in [
        "mean_rel_error",
        "rel_mse",
        "p99_rel_error",
        "ssim",
        "shadow_rays",
    ] {
        assert_eq!(rows[0][k], own[0][k], "{k}");
    }
    check_png(&second.join("error_vs_time.png"));
}

/// `--metric hdr-flip` ranks by HDR-ꟻLIP; without the `flip` feature it is refused.
#[test]
fn sweep_by_hdr_flip() {
    let dir = scratch("sweep_hdr_flip");
    let res = sweep(
        &dir,
        &[
            "--methods",
            "brute,lightcuts",
            "--values",
            "brute=0.0625,1",
            "--values",
            "lightcuts=0.02",
            "--metric",
            "hdr-flip",
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&res.stderr);
    if !manylight::film::flip::AVAILABLE {
        assert_eq!(res.status.code(), Some(2), "{err}");
        assert!(err.contains("unavailable"), "{err}");
        return;
    }
    assert!(res.status.success(), "{err}");
    let rows = read_csv(&dir.join("results.csv"));
    assert_eq!(rows.len(), 3);
    // The reference run has HDR-ꟻLIP 0 and is on the front by it.
    assert_eq!(num(&rows[1], "hdr_flip"), 0.0);
    assert_eq!(rows[1]["pareto"], "true");
    assert!(num(&rows[0], "hdr_flip") > 0.0);
    check_png(&dir.join("error_vs_time.png"));
}

/// Bad sweep input: exit 2, one line naming what is wrong, no results written.
#[test]
fn sweep_rejects_bad_input() {
    let dir = scratch("sweep_bad");
    let mut nan = Film::new(32, 32);
    nan.pixels[7].x = f32::NAN;
    crate::common::write_raw_exr(&dir.join("nan.exr"), &nan);
    write_exr(&dir.join("small.exr"), &Film::new(16, 16), &[]).expect("write");
    let nan_path = dir.join("nan.exr");
    let small_path = dir.join("small.exr");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--values", "lightcuts=-0.5"], "must be finite and > 0"),
        (vec!["--values", "lightcuts=abc"], "not a number"),
        (vec!["--values", "nosuch=1"], "unknown method"),
        (
            vec!["--methods", "brute", "--values", "lightcuts=0.1"],
            "not in --methods",
        ),
        (vec!["--values", "brute=2"], "in (0, 1]"),
        (vec!["--repeat", "0"], "--repeat"),
        // The knob a sweep varies cannot also be given.
        (
            vec!["--methods", "lightcuts", "--error", "0.05"],
            "--error is the knob the sweep varies for lightcuts",
        ),
        (
            vec!["--reference", nan_path.to_str().expect("utf-8")],
            "nan.exr",
        ),
        (
            vec!["--reference", small_path.to_str().expect("utf-8")],
            "16×16",
        ),
    ];
    for (i, (args, needle)) in cases.iter().enumerate() {
        let out = dir.join(format!("out{i}"));
        let res = sweep(&out, args, &[]);
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| !l.starts_with("manylight: note:"))
            .collect();
        assert_eq!(lines.len(), 1, "{args:?}: {err}");
        assert!(
            lines[0].contains(needle),
            "{args:?}: `{needle}` not in {err}"
        );
        assert!(!out.join("results.csv").exists(), "{args:?}");
    }
}

/// `diff --error-image`: each pixel's colour is the colour map at `e_p × scale`, with `e_p`
/// computed by hand; `--json` reports the new metrics.
#[test]
fn diff_error_image_and_metrics_by_hand() {
    let dir = scratch("diff_error_image");
    // Reference: grey 0.5 everywhere except one black pixel. Image: +1%, +5%, exact, and
    // 0.01 on the black pixel (guard = 1% of the mean Σ|b|).
    let mut b = Film::new(4, 1);
    let mut a = Film::new(4, 1);
    for x in 0..3 {
        b.set(x, 0, glam::Vec3::splat(0.5));
    }
    a.set(0, 0, glam::Vec3::splat(0.505));
    a.set(1, 0, glam::Vec3::splat(0.525));
    a.set(2, 0, glam::Vec3::splat(0.5));
    a.set(3, 0, glam::Vec3::new(0.01, 0.0, 0.0));
    write_exr(&dir.join("a.exr"), &a, &[]).expect("write");
    write_exr(&dir.join("b.exr"), &b, &[]).expect("write");
    let png = dir.join("err.png");
    let res = manylight()
        .arg("diff")
        .arg(dir.join("a.exr"))
        .arg(dir.join("b.exr"))
        .arg("--json")
        .arg("--error-image")
        .arg(&png)
        .args(["--error-scale", "10"])
        .run_ok();
    let guard = 0.01 * (3.0 * 1.5) / 4.0;
    let e = [0.01, 0.05, 0.0, 0.01 / guard];
    let v: serde_json::Value = serde_json::from_slice(&res.stdout).expect("json");
    let get = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-5 * y.abs().max(1e-9);
    assert!(close(get("mean_rel_error"), e.iter().sum::<f64>() / 4.0));
    assert!(close(
        get("rel_mse"),
        e.iter().map(|x| x * x).sum::<f64>() / 4.0
    ));
    assert!(close(get("frac_above_2pct"), 0.5));
    let ssim = get("ssim");
    assert!(ssim < 1.0 && ssim > 0.0, "{ssim}");
    if manylight::film::flip::AVAILABLE {
        for k in ["flip", "hdr_flip"] {
            let f = get(k);
            assert!(f > 0.0 && f <= 1.0, "{k} {f}");
        }
    } else {
        assert!(v["flip"].is_null() && v["hdr_flip"].is_null(), "{v}");
    }
    let img = image::open(&png).expect("error image").to_rgb8();
    assert_eq!(img.dimensions(), (4, 1));
    for (x, &ex) in e.iter().enumerate() {
        let want = metrics::error_colour(ex * 10.0);
        let got = img.get_pixel(x as u32, 0).0;
        // f32 rounding of the inputs can move a channel by one code.
        let off = (0..3).map(|c| got[c].abs_diff(want[c])).max().unwrap_or(0);
        assert!(off <= 1, "pixel {x}: {got:?} vs {want:?}");
    }
    assert_eq!(
        img.get_pixel(3, 0).0,
        [255, 0, 0],
        "saturates at scale × e ≥ 1"
    );
}
