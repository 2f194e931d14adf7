//! `render --part K/N` + `merge`: the merged image is bit-identical to a single render for
//! every solver (iterating `manylight::solver::METHODS`, so later solvers are covered);
//! merge refuses parts that do not belong together; `prepare`/`--load-prep` reuse the VPLs
//! (with the light trees, so Lightcuts' parts use the stored trees) and refuse a
//! preparation of another scene or a corrupt one.

use crate::common::*;
use crate::common::{manylight, scratch};
use indicatif::ProgressBar;
use manylight::film::region::{partition, Region};
use manylight::film::{
    read_exr, read_exr_metadata, write_exr, write_exr_image, ExrImage, Film, Window,
};
use manylight::render::RenderConfig;
use manylight::scene::{Overrides, Scene};
use manylight::solver::lightslice::LightSliceSettings;
use manylight::solver::mrcs::MrcsSettings;
use manylight::solver::{Backend, Method, Prepare, Settings};

/// The method's settings, smaller for the matrix methods.
fn small_settings(method: &'static Method) -> Box<dyn Settings> {
    match method.name {
        "mrcs" => Box::new(MrcsSettings {
            rows: 40,
            columns: 120,
            block: 97, // blocks that straddle the row bands
        }),
        "lightslice" => Box::new(LightSliceSettings {
            slices: 24,
            global_columns: 40,
            columns: 120,
            ..Default::default()
        }),
        _ => (method.defaults)(),
    }
}

#[test]
fn merged_parts_equal_the_single_render_for_every_solver() {
    let ov = Overrides {
        width: Some(23),
        height: Some(19),
        vpls: Some(400),
        ..Default::default()
    };
    let path = repo().join("scenes/cornell_mcguire/scene.toml");
    let mut scene = Scene::load(&path, &ov).expect("scene");
    // A spot light too: its direct light is added per band outside the solvers.
    scene.add_spot_light(manylight::scene::SpotLight {
        position: glam::Vec3::new(0.3, 1.8, 0.2),
        direction: glam::Vec3::new(-0.2, -1.0, -0.1).normalize(),
        intensity: manylight::math::Rgb::splat(3.0),
        cos_inner: 0.9,
        cos_outer: 0.8,
    });
    let pb = ProgressBar::hidden();
    for spp in [1, 4] {
        let mut how = Prepare::new(&scene);
        how.spp = spp;
        let i = manylight::solver::prepare(&scene, Backend::Build(fast_backend()), how)
            .expect("inputs");
        for &method in manylight::solver::METHODS {
            let settings = small_settings(method);
            let solve = |region: Option<Region>| {
                let s = manylight::solver::solve(&i, settings.as_ref(), region, &pb);
                (s.film, s.stats)
            };
            let (full, full_stats) = solve(None);
            assert!(full.mean().length() > 0.0, "{method}: black image");
            for n in [1, 3, 4] {
                let mut merged = Film::new(full.width, full.height);
                for k in 0..n {
                    let r = partition(full.width, full.height, k, n);
                    let (part, stats) = solve(Some(r));
                    assert_eq!((part.width, part.height), (r.width(), r.height()));
                    for y in 0..r.height() {
                        let dst = (r.y0 + y) * full.width;
                        merged.pixels[dst..dst + full.width]
                            .copy_from_slice(&part.pixels[y * full.width..(y + 1) * full.width]);
                    }
                    // The per-pixel images (`--aovs cut,bound`) agree over the part's rows.
                    assert_eq!(stats.images.len(), full_stats.images.len(), "{method}");
                    for ((name, a), (_, b)) in stats.images.iter().zip(&full_stats.images) {
                        let rows = r.y0 * full.width..r.y1 * full.width;
                        let bits = channel_bits;
                        assert_eq!(
                            bits(&a[rows.clone()]),
                            bits(&b[rows.clone()]),
                            "{method}, spp {spp}: {name} of part {k}/{n}"
                        );
                    }
                }
                assert_eq!(
                    bits(&merged),
                    bits(&full),
                    "{method}, spp {spp}: {n} merged parts differ from the single render"
                );
            }
        }
    }
}

/// The command line end to end: prepare, three parts with --load-prep, merge, diff --exact
/// against a single render; then the refusals (exit 2, one line, no output).
#[test]
fn cli_parts_prepare_merge_and_refusals() {
    let d = scratch("tiles_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let scene = scene.to_str().expect("utf-8 path");
    let base = ["--width", "20", "--height", "12", "--vpls", "300", "-q"];
    let run = |args: &[&str]| run_in(&d, args, &[]);
    let ok = |args: &[&str]| {
        let (code, err) = run(args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
    };
    let refused = |args: &[&str], needle: &str| {
        let (code, err) = run(args);
        assert_eq!(code, Some(2), "{args:?} should fail: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    };
    let with = |extra: &[&'static str]| -> Vec<&str> {
        let mut v = vec!["render", scene];
        v.extend_from_slice(&base);
        v.extend_from_slice(extra);
        v
    };
    let mut prep = vec!["prepare", scene, "--light-tree", "-o", "prep.bin"];
    prep.extend_from_slice(&base);
    ok(&prep);
    // Cuts, not the exact sum small light sets get by default.
    ok(&with(&[
        "--method",
        "lightcuts",
        "--exact-below",
        "0",
        "-o",
        "full.exr",
    ]));
    for (k, out) in [("0/3", "p0.exr"), ("1/3", "p1.exr"), ("2/3", "p2.exr")] {
        ok(&with(&[
            "--method",
            "lightcuts",
            "--exact-below",
            "0",
            "--load-prep",
            "prep.bin",
            "--part",
            k,
            "-o",
            out,
        ]));
    }
    ok(&["merge", "p2.exr", "p0.exr", "p1.exr", "-o", "merged.exr"]);
    ok(&["diff", "--exact", "merged.exr", "full.exr"]);
    // Parts written before they were placed in the whole image (data window = display
    // window = the band, at the origin) still merge.
    let p1 = d.join("p1.exr");
    let (band, meta) = (
        read_exr(&p1).expect("p1"),
        read_exr_metadata(&p1).expect("meta"),
    );
    write_exr(&d.join("old1.exr"), &band, &meta).expect("write");
    ok(&[
        "merge",
        "p0.exr",
        "old1.exr",
        "p2.exr",
        "-o",
        "merged_old.exr",
    ]);
    ok(&["diff", "--exact", "merged_old.exr", "full.exr"]);
    // A band placed at another row of the whole image is not its part.
    let misplaced = ExrImage {
        film: &band,
        window: Some(Window {
            full: (20, 12),
            origin: (0, 0),
        }),
        channels: &[],
    };
    write_exr_image(&d.join("moved1.exr"), &misplaced, &meta).expect("write");
    refused(
        &["merge", "p0.exr", "moved1.exr", "p2.exr", "-o", "bad.exr"],
        "data window (20x4 at 0,0 of a 20x12 display window) is not its region 0,4,20,8",
    );

    // Refusals.
    refused(
        &["merge", "p0.exr", "p1.exr", "-o", "bad.exr"],
        "missing part 2/3",
    );
    refused(
        &[
            "merge", "p0.exr", "p1.exr", "p1.exr", "p2.exr", "-o", "bad.exr",
        ],
        "overlaps",
    );
    refused(
        &["merge", "full.exr", "-o", "bad.exr"],
        "not a partial image",
    );
    ok(&with(&[
        "--method", "brute", "--part", "1/3", "-o", "b1.exr",
    ]));
    refused(
        &["merge", "p0.exr", "b1.exr", "p2.exr", "-o", "bad.exr"],
        "manylight.method",
    );
    ok(&with(&[
        "--method",
        "lightcuts",
        "--seed",
        "7",
        "--part",
        "1/3",
        "-o",
        "s1.exr",
    ]));
    refused(
        &["merge", "p0.exr", "s1.exr", "p2.exr", "-o", "bad.exr"],
        "manylight.seed",
    );
    refused(
        &with(&["--part", "3/3", "-o", "bad.exr"]),
        "K must be in 0..3",
    );
    refused(
        &with(&["--seed", "7", "--load-prep", "prep.bin", "-o", "bad.exr"]),
        "seed",
    );
    refused(
        &with(&["--bounces", "0", "--load-prep", "prep.bin", "-o", "bad.exr"]),
        "another scene",
    );
    refused(
        &with(&["--load-prep", "full.exr", "-o", "bad.exr"]),
        "not a preparation",
    );
    // Images that differ are an answer, not an error: exit 1.
    let (code, err) = run(&["diff", "--exact", "b1.exr", "p1.exr"]);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("pixel data differ") && err.contains("b1.exr"),
        "{err}"
    );
    refused(&["diff", "--exact", "b1.exr", "missing.exr"], "missing.exr");
    let bytes = std::fs::read(d.join("prep.bin")).expect("prep");
    std::fs::write(d.join("cut.bin"), &bytes[..bytes.len() - 10]).expect("write");
    refused(
        &with(&["--load-prep", "cut.bin", "-o", "bad.exr"]),
        "truncated or corrupt",
    );
    assert!(!d.join("bad.exr").exists());
}

/// `estimate::measure` runs for every solver (its solve of no pixels included) on a part,
/// and its figures hold together: the band lies in the part, the memory is the render's
/// own estimate, and the time is at least the stages it measured.
#[test]
fn estimate_measures_a_part_for_every_solver() {
    let ov = Overrides {
        width: Some(24),
        height: Some(40),
        vpls: Some(300),
        ..Default::default()
    };
    let scene = Scene::load(&repo().join("scenes/cornell_mcguire/scene.toml"), &ov).expect("scene");
    for &method in manylight::solver::METHODS {
        let mut cfg = RenderConfig::new(&scene, small_settings(method), fast_backend());
        cfg.inputs.spp = 1;
        cfg.region = Some(partition(24, 40, 1, 2));
        let e = manylight::render::estimate::measure(&scene, &cfg, 0.25).expect(method.name);
        // Rows 20..40: 16 rows from row 20 (row 16, the multiple of 16 below the middle,
        // lies outside the part).
        assert_eq!(e.pilot.rows, [20, 36], "{}", method.name);
        assert_eq!((e.pixels, e.pilot.pixels), (24 * 20, 24 * 16));
        assert_eq!(
            e.memory_bytes,
            cfg.memory_estimate(&scene).total(),
            "{}",
            method.name
        );
        let p = &e.pilot;
        assert!(
            e.seconds >= 0.25 + p.set_up_s + p.global_s && e.seconds.is_finite(),
            "{}: {e:?}",
            method.name
        );
    }
}

/// `render --estimate` on a task's own command line writes the JSON and nothing else.
#[test]
fn cli_estimate_writes_only_its_file() {
    let d = scratch("estimate_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let scene = scene.to_str().expect("utf-8 path");
    let base = ["--width", "20", "--height", "12", "--vpls", "300", "-q"];
    let mut prep = vec!["prepare", scene, "-o", "prep.bin"];
    prep.extend_from_slice(&base);
    let status = manylight()
        .args(&prep)
        .current_dir(&d)
        .status()
        .expect("run");
    assert!(status.success());
    let mut args = vec!["render", scene, "--load-prep", "prep.bin", "--part", "1/2"];
    args.extend_from_slice(&base);
    args.extend_from_slice(&["--png", "--stats", "p1.json", "-o", "p1.exr"]);
    args.extend_from_slice(&["--estimate", "estimate.json"]);
    let out = manylight()
        .args(&args)
        .current_dir(&d)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["p1.exr", "p1.png", "p1.json"] {
        assert!(!d.join(f).exists(), "{f} written by --estimate");
    }
    let text = std::fs::read_to_string(d.join("estimate.json")).expect("estimate");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(v["part"], "1/2");
    assert_eq!(v["pixels"], 20 * 6);
    // The part has fewer than 16 rows: the pilot is the part itself.
    assert_eq!(v["pilot"]["rows"], serde_json::json!([6, 12]));
    assert!(v["memory_bytes"].as_u64().is_some_and(|b| b > 0), "{text}");
    assert!(v["seconds"].as_f64().is_some_and(|s| s > 0.0), "{text}");
    // The figures a batch script reads with sed: one per line at the top level.
    for key in ["memory_bytes", "peak_rss_bytes", "seconds"] {
        let n = text
            .lines()
            .filter(|l| l.starts_with(&format!("  \"{key}\": ")))
            .count();
        assert_eq!(n, 1, "{key} in {text}");
    }
}

/// A part's EXR is a standard one, read back with the exr crate's header reader: the
/// display window is the whole image, the data window the part's band at its rows. Parts
/// with auxiliary layers merge into the single render's file, every channel bit for bit;
/// a part without them does not belong.
#[test]
fn parts_are_placed_in_the_whole_image_and_merge_with_their_layers() {
    use exr::prelude::Vec2;
    let d = scratch("tiles_layers");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let (w, h, n) = (20usize, 13usize, 3usize);
    let render = |extra: &[&str], out: &str| {
        manylight()
            .arg("render")
            .arg(&scene)
            .args(["--width", "20", "--height", "13", "--vpls", "300", "-q"])
            .args(["--method", "lightcuts", "--exact-below", "0"])
            .args(extra)
            .args(["-o", out])
            .current_dir(&d)
            .run_ok();
    };
    let aovs = ["--aovs", "cut,bound,albedo,normal,depth"];
    render(&aovs, "full.exr");
    let mut parts = Vec::new();
    for k in 0..n {
        let out = format!("p{k}.exr");
        let part = format!("{k}/{n}");
        render(&[&aovs[..], &["--part", &part]].concat(), &out);
        let meta = exr::meta::MetaData::read_from_file(d.join(&out), false).expect("header");
        let header = &meta.headers[0];
        let r = partition(w, h, k, n);
        let display = header.shared_attributes.display_window;
        assert_eq!(
            (display.position, display.size),
            (Vec2(0, 0), Vec2(w, h)),
            "{out}: display window"
        );
        assert_eq!(
            (header.own_attributes.layer_position, header.layer_size),
            (Vec2(0, r.y0 as i32), Vec2(w, r.height())),
            "{out}: data window"
        );
        parts.push(out);
    }
    let mut merge = vec!["merge".to_string()];
    merge.extend(parts.iter().rev().cloned());
    merge.extend(["-o".into(), "merged.exr".into()]);
    manylight().args(&merge).current_dir(&d).run_ok();
    let meta = exr::meta::MetaData::read_from_file(d.join("merged.exr"), false).expect("header");
    let header = &meta.headers[0];
    assert_eq!(header.shared_attributes.display_window.size, Vec2(w, h));
    assert_eq!(
        (header.own_attributes.layer_position, header.layer_size),
        (Vec2(0, 0), Vec2(w, h))
    );
    let (merged, full) = (
        crate::aovs::channels(&d.join("merged.exr")),
        crate::aovs::channels(&d.join("full.exr")),
    );
    assert_eq!(merged.len(), 12, "{:?}", merged.keys());
    assert_eq!(
        merged.keys().collect::<Vec<_>>(),
        full.keys().collect::<Vec<_>>()
    );
    for (name, values) in &full {
        let bits = channel_bits;
        assert_eq!(bits(&merged[name]), bits(values), "channel {name}");
    }
    assert!(full["depth.Z"].iter().all(|&z| z > 0.0));

    render(&["--part", "1/3"], "plain1.exr");
    let res = manylight()
        .args(["merge", "p0.exr", "plain1.exr", "p2.exr", "-o", "bad.exr"])
        .current_dir(&d)
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert!(
        err.contains("plain1.exr") && err.contains("its extra channels are none, not albedo.B"),
        "{err}"
    );
    assert!(!d.join("bad.exr").exists());
}

/// Parts rendered before and after an input changed never merge, and a preparation made
/// before it is refused: an edit that leaves the VPLs and the scene file as they were (a
/// comment in the MTL file) still changes an input's digest, and both refusals name that
/// file. Editing a material the same way is refused too.
#[test]
fn parts_and_preparations_of_edited_inputs_are_refused() {
    let d = scratch("parts_edited_inputs");
    cornell_obj_and_scene(&d);
    let run = |args: &[&str]| {
        run_in(
            &d,
            args,
            &["--width", "16", "--height", "8", "--vpls", "200", "-q"],
        )
    };
    let ok = |args: &[&str]| {
        let (code, err) = run(args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
    };
    let refused = |args: &[&str], needles: &[&str]| {
        let (code, err) = run(args);
        assert_eq!(code, Some(2), "{args:?} should fail: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
    };
    let merge = |a: &str, b: &str| run_in(&d, &["merge", a, b, "-o", "merged.exr"], &[]);
    ok(&["prepare", "scene.toml", "-o", "prep.bin"]);
    ok(&["render", "scene.toml", "--part", "0/2", "-o", "p0.exr"]);
    ok(&[
        "render",
        "scene.toml",
        "--load-prep",
        "prep.bin",
        "--part",
        "0/2",
        "-o",
        "q0.exr",
    ]);
    let mtl = d.join("CornellBox-Original.mtl");
    let text = std::fs::read_to_string(&mtl).expect("mtl");
    std::fs::write(&mtl, format!("{text}\n# edited\n")).expect("edit");
    refused(
        &[
            "render",
            "scene.toml",
            "--load-prep",
            "prep.bin",
            "-o",
            "bad.exr",
        ],
        &["prep.bin", "CornellBox-Original.mtl", "differs", "prepare"],
    );
    ok(&["render", "scene.toml", "--part", "1/2", "-o", "p1.exr"]);
    let (code, err) = merge("p0.exr", "p1.exr");
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    for n in ["p1.exr", "p0.exr", "CornellBox-Original.mtl", "differs"] {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    // A material edited between the parts.
    std::fs::write(&mtl, text.replacen("Kd", "Kd 0.5 0.5 0.5\n#", 1)).expect("edit");
    ok(&["render", "scene.toml", "--part", "1/2", "-o", "r1.exr"]);
    let (code, err) = merge("p0.exr", "r1.exr");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("CornellBox-Original.mtl"), "{err}");
    // Unedited again: the parts merge.
    std::fs::write(&mtl, &text).expect("restore");
    ok(&["render", "scene.toml", "--part", "1/2", "-o", "s1.exr"]);
    let (code, err) = merge("p0.exr", "s1.exr");
    assert_eq!(code, Some(0), "{err}");
    assert!(!d.join("bad.exr").exists());
}

/// Runs `manylight ARGS EXTRA` in `dir`: its exit code and standard error.
fn run_in(dir: &std::path::Path, args: &[&str], extra: &[&str]) -> (Option<i32>, String) {
    let out = manylight()
        .args(args)
        .args(extra)
        .current_dir(dir)
        .output()
        .expect("run manylight");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The Cornell box OBJ/MTL and its scene file, copied into `dir`.
fn cornell_obj_and_scene(dir: &std::path::Path) {
    for f in [
        "CornellBox-Original.obj",
        "CornellBox-Original.mtl",
        "scene.toml",
    ] {
        std::fs::copy(repo().join("scenes/cornell_mcguire").join(f), dir.join(f)).expect("copy");
    }
}
