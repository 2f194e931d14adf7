//! The command line as a user meets it: bad input gives one clear line naming the file,
//! exit code 2 and no output; good input gives deterministic images.

use crate::common::*;

#[test]
fn missing_obj_is_reported() {
    let text = format!("{CAMERA}[[mesh]]\nfile = \"nope.obj\"\n");
    expect_input_error("missing_obj", &text, "scene.toml", Some(9), &[]);
}

#[test]
fn malformed_toml_is_reported_with_its_line() {
    let text = format!("{CAMERA}[[mesh]\nfile = \"CornellBox-Original.obj\"\n");
    expect_input_error("malformed_toml", &text, "scene.toml", Some(8), &[]);
}

#[test]
fn unknown_key_is_an_error() {
    let text = format!("{CAMERA}colour = 3\n[[mesh]]\nfile = \"CornellBox-Original.obj\"\n");
    expect_input_error("unknown_key", &text, "scene.toml", None, &[]);
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\nscael = 2.0\n");
    expect_input_error("unknown_mesh_key", &text, "scene.toml", Some(10), &[]);
}

#[test]
fn negative_vpl_count_is_an_error() {
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = -5\n");
    expect_input_error("negative_count", &text, "scene.toml", Some(11), &[]);
}

#[test]
fn non_finite_vertex_is_reported_with_its_line() {
    let text = format!("{CAMERA}[[mesh]]\nfile = \"bad.obj\"\n");
    let test = "nonfinite_vertex";
    let d = scratch(test);
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 nan 1\nf 1 2 3\n").expect("obj");
    let scene = d.join("scene.toml");
    std::fs::write(&scene, &text).expect("scene");
    let out = d.join("out.exr");
    let res = manylight()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .arg("--backend")
        .arg("bvh")
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains("bad.obj:3:"), "no file:line in: {stderr}");
    assert!(!out.exists());
}

#[test]
fn bad_flags_are_usage_errors() {
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n");
    expect_input_error(
        "bad_vpl_file",
        &text,
        "missing.vpl",
        None,
        &["--load-vpls", "missing.vpl"],
    );
}

#[test]
fn existing_output_survives_a_failed_render() {
    let dir = scratch("keep_output");
    let out = dir.join("out.exr");
    std::fs::write(&out, b"precious").expect("write");
    let res = manylight()
        .arg("render")
        .arg(dir.join("absent.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    assert_eq!(std::fs::read(&out).expect("read"), b"precious");
}

/// The same seed gives bit-identical pixels with 1 and 2 threads; VPLs saved and loaded
/// give the same image again.
#[test]
fn deterministic_across_threads_and_vpl_files() {
    let dir = scratch("determinism");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let common = [
        "--width",
        "40",
        "--height",
        "32",
        "--vpls",
        "400",
        "--bounces",
        "3",
        "--spp",
        "2",
        "-q",
    ];
    let run = |threads: &str, out: &str, extra: &[&str]| {
        manylight()
            .args(["--threads", threads, "render"])
            .arg(&scene)
            .arg("--out")
            .arg(dir.join(out))
            .args(common)
            .args(extra)
            .run_ok();
        manylight::film::read_exr(&dir.join(out)).expect("read")
    };
    let vpls = dir.join("lights.vpl");
    let vpls = vpls.to_string_lossy();
    let ((a, _), _) = cli_same_on_one_and_two_threads("brute force", |t| {
        let out = format!("{t}.exr");
        let save = if t == "1" {
            vec!["--save-vpls", &vpls]
        } else {
            vec![]
        };
        (run(t, &out, &save), ())
    });
    let bits = crate::common::bits;
    assert_eq!(a.width, 40);
    // Loaded VPLs with another seed: the lights stay, the camera jitter (spp 2) follows
    // the new seed, and the result is again independent of the thread count.
    let ((c, _), _) = cli_same_on_one_and_two_threads("loaded VPLs, seed 99", |t| {
        let out = format!("seed99_{t}.exr");
        (run(t, &out, &["--load-vpls", &vpls, "--seed", "99"]), ())
    });
    assert_ne!(
        bits(&a),
        bits(&c),
        "--seed did not change the camera jitter"
    );
    let e = run("2", "e.exr", &["--load-vpls", &vpls]);
    assert_eq!(bits(&a), bits(&e), "loaded VPLs give another image");
}

#[test]
fn info_and_diff_run() {
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let res = manylight().arg("info").arg(&scene).output().expect("run");
    assert!(res.status.success());
    let text = String::from_utf8_lossy(&res.stdout);
    assert!(text.contains("triangles: 36"), "{text}");
    assert!(text.contains("area emitters: 2"), "{text}");
    let r = data("cornell_mcguire_direct_256.exr");
    let res = manylight()
        .arg("diff")
        .arg(&r)
        .arg(&r)
        .arg("--json")
        .output()
        .expect("run");
    assert!(res.status.success());
    let v: serde_json::Value = serde_json::from_slice(&res.stdout).expect("json");
    assert_eq!(v["mean_rel_error"].as_f64(), Some(0.0));
    let flip = manylight::film::flip::AVAILABLE.then_some(0.0);
    assert_eq!(v["flip"].as_f64(), flip, "{v}");
    assert_eq!(v["hdr_flip"].as_f64(), flip, "{v}");
}

/// `diff` prints ꟻLIP and HDR-ꟻLIP as text: a noisier image scores higher.
#[test]
fn diff_prints_flip_and_hdr_flip() {
    use glam::Vec3;
    use manylight::film::{write_exr, Film};
    let dir = scratch("diff_flip");
    let mut b = Film::new(24, 16);
    for (i, p) in b.pixels.iter_mut().enumerate() {
        *p = Vec3::new(0.2 + (i % 24) as f32 / 24.0, 0.3, 0.1);
    }
    b.pixels[3] = Vec3::splat(1.0e5);
    let noisy = |amp: f32| {
        let mut a = b.clone();
        for (i, p) in a.pixels.iter_mut().enumerate() {
            *p *= 1.0 + amp * if (i * 7919) % 3 == 0 { 1.0 } else { -0.5 };
        }
        a
    };
    write_exr(&dir.join("b.exr"), &b, &[]).expect("write");
    write_exr(&dir.join("low.exr"), &noisy(0.05), &[]).expect("write");
    write_exr(&dir.join("high.exr"), &noisy(0.4), &[]).expect("write");
    let text = |name: &str| {
        let res = manylight()
            .arg("diff")
            .arg(dir.join(name))
            .arg(dir.join("b.exr"))
            .output()
            .expect("run");
        assert!(
            res.status.success(),
            "{}",
            String::from_utf8_lossy(&res.stderr)
        );
        String::from_utf8_lossy(&res.stdout).into_owned()
    };
    let value = |text: &str, key: &str| -> Option<f64> {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{key}: ")))
            .unwrap_or_else(|| panic!("no {key} in {text}"));
        line[key.len() + 2..].parse().ok()
    };
    let (low, high) = (text("low.exr"), text("high.exr"));
    if !manylight::film::flip::AVAILABLE {
        assert!(low.contains("hdr_flip: unavailable"), "{low}");
        return;
    }
    for key in ["flip", "hdr_flip"] {
        let (l, h) = (value(&low, key), value(&high, key));
        let (Some(l), Some(h)) = (l, h) else {
            panic!("{key}: {low}");
        };
        assert!(0.0 < l && l < h && h <= 1.0, "{key}: {l} vs {h}");
    }
}

/// Lightcuts: bit-identical for 1 and 2 threads; the cut and bound images are written.
#[test]
fn lightcuts_is_deterministic_and_writes_its_images() {
    let dir = scratch("lightcuts_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let run = |threads: &str, out: &str| {
        manylight()
            .args(["--threads", threads, "render"])
            .arg(&scene)
            .args([
                "--method",
                "lightcuts",
                "--width",
                "48",
                "--height",
                "40",
                "--vpls",
                "3000",
                "-q",
            ])
            .arg("--out")
            .arg(dir.join(out))
            .arg("--cut-image")
            .arg(dir.join(format!("{out}.cut.png")))
            .arg("--bound-image")
            .arg(dir.join(format!("{out}.bound.exr")))
            .arg("--stats")
            .arg(dir.join(format!("{out}.json")))
            .run_ok();
        manylight::film::read_exr(&dir.join(out)).expect("read")
    };
    let ((a, _), _) = cli_same_on_one_and_two_threads("lightcuts", |t| {
        let out = if t == "1" { "a.exr" } else { "b.exr" };
        (run(t, out), ())
    });
    assert_eq!(a.count_nonfinite(), 0);
    let cut = image::open(dir.join("a.exr.cut.png"))
        .expect("cut image")
        .to_rgb8();
    assert_eq!(cut.dimensions(), (48, 40));
    let bound = manylight::film::read_exr(&dir.join("a.exr.bound.exr")).expect("bound image");
    assert!(bound.pixels.iter().all(|p| p.is_finite() && p.x >= 0.0));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("a.exr.json")).expect("stats"))
            .expect("json");
    let cut = stats["avg_cut_size"].as_f64().expect("avg_cut_size");
    assert!((1.0..=1000.0).contains(&cut), "avg cut {cut}");
    assert!(stats["tree_build_s"].as_f64().is_some());
    assert!(stats["max_cut_size_hit"]
        .as_f64()
        .is_some_and(|f| (0.0..=1.0).contains(&f)));
}

#[test]
fn embree_request_without_embree_gives_advice() {
    if manylight::visibility::embree_available() {
        eprintln!(
            "note: built with Embree; the missing-Embree message is checked by builds without it"
        );
        return;
    }
    let dir = scratch("no_embree");
    let res = manylight()
        .arg("render")
        .arg(repo().join("scenes/cornell_mcguire/scene.toml"))
        .args(["--backend", "embree", "--out"])
        .arg(dir.join("x.exr"))
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&res.stderr).contains("libembree-dev"));
}

#[test]
fn diff_rejects_nan_and_size_mismatch() {
    use glam::Vec3;
    use manylight::film::{write_exr, Film};
    let dir = scratch("diff_bad");
    let mut nan = Film::new(4, 4);
    nan.pixels[5] = Vec3::new(f32::NAN, 0.0, 0.0);
    crate::common::write_raw_exr(&dir.join("nan.exr"), &nan);
    write_exr(&dir.join("ok.exr"), &Film::new(4, 4), &[]).expect("write");
    write_exr(&dir.join("big.exr"), &Film::new(8, 4), &[]).expect("write");
    let res = manylight()
        .arg("diff")
        .arg(dir.join("nan.exr"))
        .arg(dir.join("ok.exr"))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert!(err.contains("nan.exr") && err.contains("NaN"), "{err}");
    let res = manylight()
        .arg("diff")
        .arg(dir.join("big.exr"))
        .arg(dir.join("ok.exr"))
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&res.stderr).contains("8×4"),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
}

/// A flag clap cannot parse is one line with a pointer to the subcommand's help (exit 2),
/// not clap's usage block; `--help` and `--version` still print and exit 0.
#[test]
fn flag_errors_are_one_line_with_a_hint() {
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    for (args, needle) in [
        (vec!["render", "--no-such-flag"], "--no-such-flag"),
        (vec!["render", "SCENE", "--method", "nosuch"], "nosuch"),
        (vec!["render", "SCENE", "--width", "wide"], "wide"),
        (vec!["nosuchcommand"], "nosuchcommand"),
    ] {
        let args: Vec<std::ffi::OsString> = args
            .iter()
            .map(|a| {
                if *a == "SCENE" {
                    scene.clone().into_os_string()
                } else {
                    a.into()
                }
            })
            .collect();
        let res = manylight().args(&args).output().expect("run");
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("manylight: error: ") && err.contains(needle),
            "{args:?}: {err}"
        );
        assert!(
            !err.contains("error: error") && !err.contains("Usage"),
            "{args:?}: {err}"
        );
        let hint = if args[0] == "render" {
            "(see 'manylight render --help')"
        } else {
            "(see 'manylight --help')"
        };
        assert!(err.contains(hint), "{args:?}: {err}");
    }
    for flag in ["--help", "--version"] {
        let res = manylight().arg(flag).output().expect("run");
        assert_eq!(res.status.code(), Some(0), "{flag}");
        assert!(!res.stdout.is_empty(), "{flag}");
    }
    let res = manylight()
        .args(["render", "--help"])
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&res.stdout).contains("--method"));
}

/// Flags read the same way everywhere: `--png FILE` and `--png=FILE`, `pathtrace --png`,
/// a one-line `merge` summary, and `render --help` grouped under headings.
#[test]
fn cli_forms_are_consistent() {
    let dir = scratch("cli_forms");
    cornell_obj(&dir);
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n");
    std::fs::write(dir.join("scene.toml"), text).expect("scene");
    let render = |extra: &[&str]| {
        manylight()
            .args(["render", "scene.toml", "-q", "-o", "a.exr"])
            .args(extra)
            .current_dir(&dir)
            .run_ok();
    };
    render(&["--png", "spaced.png"]);
    render(&["--png=equals.png"]);
    render(&["--png"]);
    for png in ["spaced.png", "equals.png", "a.png"] {
        let img = image::open(dir.join(png)).expect(png);
        assert_eq!((img.width(), img.height()), (16, 16), "{png}");
    }
    for k in 0..2 {
        manylight()
            .args(["render", "scene.toml", "-q", "--part", &format!("{k}/2")])
            .args(["-o", &format!("p{k}.exr")])
            .current_dir(&dir)
            .run_ok();
    }
    let res = manylight()
        .args(["merge", "p0.exr", "p1.exr", "-o", "m.exr"])
        .current_dir(&dir)
        .run_ok();
    let summary = String::from_utf8_lossy(&res.stderr);
    assert_eq!(summary.lines().count(), 1, "{summary}");
    assert!(
        summary.contains("2 parts") && summary.contains("16x16"),
        "{summary}"
    );
    std::process::Command::new(env!("CARGO_BIN_EXE_pathtrace"))
        .args(["scene.toml", "--spp", "1", "--width", "8", "--height", "8"])
        .args(["-o", "pt.exr", "--png"])
        .current_dir(&dir)
        .run_ok();
    let img = image::open(dir.join("pt.png")).expect("pathtrace PNG");
    assert_eq!((img.width(), img.height()), (8, 8));
    let help = manylight().args(["render", "--help"]).run_ok();
    let help = String::from_utf8_lossy(&help.stdout);
    let headings: Vec<&str> = help
        .lines()
        .filter(|l| l.ends_with(':') && !l.starts_with(' '))
        .collect();
    for h in [
        "Scene (overrides the scene file):",
        "Lightcuts and Multidimensional Lightcuts:",
        "Lightcuts:",
        "MRCS and LightSlice:",
        "MRCS:",
        "LightSlice:",
        "Importance caching:",
    ] {
        assert!(headings.contains(&h), "{h} not in {headings:?}");
    }
    // General options stay under "Options", not under the last heading before them.
    let options = help.find("Options:").expect("Options");
    let scene = help.find("Scene (overrides").expect("Scene heading");
    for flag in ["--spp", "--quiet", "--part", "--save-vpls"] {
        let at = help
            .find(&format!("{flag} "))
            .or_else(|| help.find(flag))
            .expect(flag);
        assert!(options < at && at < scene, "{flag} is not under Options");
    }
}

/// A scene file may set `[render] spp` and `method`; the flags override them, and bad
/// values are errors at their line (or naming the flag).
#[test]
fn scene_file_sets_spp_and_method() {
    let dir = scratch("render_table");
    cornell_obj(&dir);
    let base = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n");
    let stats = |text: &str, extra: &[&str]| -> serde_json::Value {
        std::fs::write(dir.join("scene.toml"), text).expect("scene");
        let res = manylight()
            .args(["render", "scene.toml", "-q", "-o", "a.exr", "--stats", "-"])
            .args(extra)
            .current_dir(&dir)
            .run_ok();
        serde_json::from_slice(&res.stdout).expect("stats")
    };
    let set = format!("{base}[render]\nspp = 2\nmethod = \"lightcuts\"\n");
    let s = stats(&set, &[]);
    assert_eq!(
        (s["spp"].as_u64(), s["method"].as_str()),
        (Some(2), Some("lightcuts"))
    );
    let s = stats(&set, &["--spp", "1", "--method", "brute"]);
    assert_eq!(
        (s["spp"].as_u64(), s["method"].as_str()),
        (Some(1), Some("brute"))
    );
    let s = stats(&base, &[]);
    assert_eq!(
        (s["spp"].as_u64(), s["method"].as_str()),
        (Some(1), Some("brute"))
    );
    for (text, extra, needle) in [
        (
            format!("{base}[render]\nmethod = \"nope\"\n"),
            vec![],
            "scene.toml:13",
        ),
        (
            format!("{base}[render]\nspp = 0\n"),
            vec![],
            "scene.toml:13",
        ),
        (format!("{base}[render]\nspeed = 3\n"), vec![], "speed"),
        (base.clone(), vec!["--spp", "0"], "--spp"),
        (base.clone(), vec!["--spp", "100000000"], "--spp"),
    ] {
        std::fs::write(dir.join("scene.toml"), &text).expect("scene");
        let res = manylight()
            .args(["render", "scene.toml", "-q", "-o", "b.exr"])
            .args(&extra)
            .current_dir(&dir)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{needle} not in {err}");
    }
}

/// The spot lights' direct light is a stage of its own: a method's knob (`--error` of
/// another method) leaves it alone, and `--spot-error` sets it (0 = every spot).
#[test]
fn spot_lights_have_their_own_setting() {
    let dir = scratch("spot_setting");
    cornell_obj(&dir);
    let mut text =
        format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 200\n");
    for i in 0..40 {
        let (x, z) = ((i % 8) as f32 * 0.2 - 0.7, (i / 8) as f32 * 0.3 - 0.6);
        text.push_str(&format!(
            "[[light]]\ntype = \"spot\"\nposition = [{x}, 1.9, {z}]\ndirection = [0.0, -1.0, 0.1]\nintensity = [0.05, 0.05, 0.05]\ncone_angle = 40.0\n"
        ));
    }
    std::fs::write(dir.join("scene.toml"), text).expect("scene");
    let render = |out: &str, extra: &[&str]| -> serde_json::Value {
        let res = manylight()
            .args(["render", "scene.toml", "-q", "-o", out, "--stats", "-"])
            .args(extra)
            .current_dir(&dir)
            .run_ok();
        serde_json::from_slice(&res.stdout).expect("stats")
    };
    // A method's knob leaves the spot stage alone, and another method's knob is refused.
    let default = render("lc_d.exr", &["--method", "lightcuts"]);
    let coarse = render("lc_e.exr", &["--method", "lightcuts", "--error", "0.3"]);
    let avg = |s: &serde_json::Value| s["spot_avg_cut"].as_f64().expect("spot_avg_cut");
    assert_eq!(avg(&default), avg(&coarse), "--error changed the spot cut");
    let res = manylight()
        .args([
            "render",
            "scene.toml",
            "-q",
            "-o",
            "m.exr",
            "--method",
            "mrcs",
        ])
        .args(["--error", "0.3"])
        .current_dir(&dir)
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(err.contains("--error") && err.contains("mrcs"), "{err}");
    let cut = render("lc.exr", &["--method", "lightcuts", "--spot-error", "0.3"]);
    let exact = render("lc0.exr", &["--method", "lightcuts", "--spot-error", "0"]);
    assert_eq!(avg(&exact), 40.0, "every spot at every point");
    assert!(avg(&cut) < 40.0, "a cut: {}", avg(&cut));
    let res = manylight()
        .args([
            "render",
            "scene.toml",
            "-q",
            "-o",
            "bad.exr",
            "--spot-error=-1",
        ])
        .current_dir(&dir)
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&res.stderr).contains("--spot-error"));
}

/// Messages go through the log levels: the summary is an `info` line (hidden by `-q`),
/// warnings stay with `-q`, `-v` adds the phase timings, and `RUST_LOG` overrides the flags.
#[test]
fn log_levels_follow_quiet_verbose_and_rust_log() {
    let dir = scratch("log_levels");
    // A pbrt scene with an ignored statement: one warning on every load.
    std::fs::write(
        dir.join("s.pbrt"),
        "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\"\nFilm \"rgb\" \"integer xresolution\" 8 \
         \"integer yresolution\" 8\nPixelFilter \"box\"\nWorldBegin\n\
         LightSource \"point\" \"point3 from\" [0 0 2] \"rgb I\" [1 1 1]\n\
         Shape \"trianglemesh\" \"point3 P\" [-1 -1 0 1 -1 0 0 1 0] \"integer indices\" [0 1 2]\n",
    )
    .expect("scene");
    let run = |flags: &[&str], rust_log: Option<&str>| {
        let mut c = manylight();
        c.current_dir(&dir)
            .args(["render", "s.pbrt", "-o", "o.exr", "--backend", "bvh"])
            .args(flags)
            .env_remove("RUST_LOG");
        if let Some(v) = rust_log {
            c.env("RUST_LOG", v);
        }
        let out = c.output().expect("run");
        assert!(out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let summary = |e: &str| e.lines().any(|l| l.starts_with("manylight: brute 8x8"));
    let warning = |e: &str| e.contains("manylight: warning:") && e.contains("PixelFilter");
    let timings = |e: &str| e.contains("manylight: debug: timings:");
    let plain = run(&[], None);
    assert!(
        summary(&plain) && warning(&plain) && !timings(&plain),
        "{plain}"
    );
    let quiet = run(&["-q"], None);
    assert!(!summary(&quiet) && warning(&quiet), "{quiet}");
    let verbose = run(&["-v"], None);
    assert!(summary(&verbose) && timings(&verbose), "{verbose}");
    let env = run(&["-v"], Some("error"));
    assert!(!summary(&env) && !warning(&env) && !timings(&env), "{env}");
}

/// File names need not be UTF-8: a scene, its outputs, parts and diff inputs named with a
/// byte that is not UTF-8 render, merge, diff and show `info` without a panic, and the
/// stats and EXR metadata record the names losslessly (`\xFF` for the byte).
#[test]
fn names_that_are_not_utf8_render_merge_and_diff() {
    use std::ffi::OsStr;
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch("not_utf8");
    cornell_obj(&dir);
    let name = |s: &[u8]| OsStr::from_bytes(s).to_os_string();
    let scene = name(b"sc\xffene.toml");
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n");
    std::fs::write(dir.join(&scene), text).expect("scene");
    let run = |args: &[&OsStr]| {
        let out = manylight()
            .args(args)
            .current_dir(&dir)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        out
    };
    let s = OsStr::new;
    let (full, stats) = (name(b"f\xff.exr"), name(b"st\xff.json"));
    run(&[
        s("render"),
        &scene,
        s("-q"),
        s("-o"),
        &full,
        s("--stats"),
        &stats,
    ]);
    let (p0, p1, merged) = (name(b"p\xff0.exr"), name(b"p\xff1.exr"), name(b"m\xff.exr"));
    for (k, p) in [("0/2", &p0), ("1/2", &p1)] {
        run(&[s("render"), &scene, s("-q"), s("--part"), s(k), s("-o"), p]);
    }
    run(&[s("merge"), &p0, &p1, s("-o"), &merged]);
    run(&[s("diff"), s("--exact"), &merged, &full]);
    run(&[s("diff"), &merged, &full]);
    let info = run(&[s("info"), &scene]);
    assert!(String::from_utf8_lossy(&info.stdout).contains("triangles"));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(&stats)).expect("stats")).expect("json");
    let line = json["provenance"]["command_line"].to_string();
    assert!(
        line.contains(r"sc\\xFFene.toml") && line.contains(r"st\\xFF.json"),
        "{line}"
    );
    assert_eq!(json["scene"], r"sc\xFFene.toml");
    let meta = manylight::film::read_exr_metadata(&dir.join(&full)).expect("metadata");
    let inputs = meta
        .iter()
        .find(|(k, _)| k == "manylight.inputs")
        .map(|(_, v)| v.clone())
        .expect("inputs attribute");
    assert!(inputs.contains(r"sc\\xFFene.toml"), "{inputs}");
}

/// A knob and a target for it cannot both hold: `--target-error` with the method's own
/// knob flag is refused, naming both (each method with a knob flag, from the table).
#[test]
fn a_target_and_the_knob_it_chooses_are_refused_together() {
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let mut checked = 0;
    for m in manylight::solver::METHODS {
        let Some(knob) = m.knob else { continue };
        for flag in knob.flags {
            let value = if *flag == "error" { "0.02" } else { "4" };
            let res = manylight()
                .arg("render")
                .arg(&scene)
                .args(["--method", m.name, "--target-error", "0.01"])
                .args([format!("--{flag}"), value.to_string()])
                .args(["-o", "/dev/null"])
                .output()
                .expect("run");
            let err = String::from_utf8_lossy(&res.stderr);
            assert_eq!(res.status.code(), Some(2), "{} --{flag}: {err}", m.name);
            assert_eq!(err.trim().lines().count(), 1, "{err}");
            assert!(
                err.contains("--target-error") && err.contains(&format!("--{flag}")),
                "{err}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 5, "only {checked} knob flags");
}

/// `-q` and `-v` are global: every subcommand takes them, before or after its name, and
/// the two together are refused.
#[test]
fn every_subcommand_takes_quiet_and_verbose() {
    let dir = scratch("global_quiet");
    cornell_obj(&dir);
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 20\n");
    std::fs::write(dir.join("scene.toml"), text).expect("scene");
    let run = |args: &[&str]| {
        manylight()
            .args(args)
            .current_dir(&dir)
            .output()
            .expect("run")
    };
    for k in 0..2 {
        let part = format!("{k}/2");
        let out = format!("p{k}.exr");
        let res = run(&["render", "scene.toml", "--part", &part, "-o", &out, "-q"]);
        assert!(res.status.success() && res.stderr.is_empty());
    }
    for flag in ["-q", "-v", "--quiet", "--verbose"] {
        for args in [
            vec!["merge", "p0.exr", "p1.exr", "-o", "m.exr", flag],
            vec![flag, "merge", "p0.exr", "p1.exr", "-o", "m.exr"],
            vec!["diff", "m.exr", "p0.exr", flag],
            vec!["info", "scene.toml", flag],
            vec!["prepare", "scene.toml", "-o", "prep.bin", flag],
        ] {
            let res = run(&args);
            let err = String::from_utf8_lossy(&res.stderr);
            // diff of a whole image against a part: a clear size error, not a flag error.
            let expected = if args.contains(&"diff") { 2 } else { 0 };
            assert_eq!(res.status.code(), Some(expected), "{args:?}: {err}");
            assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
            if flag.contains('q') && expected == 0 {
                assert!(err.is_empty(), "{args:?}: quiet, yet: {err}");
            }
        }
    }
    let res = run(&["merge", "p0.exr", "p1.exr", "-o", "m.exr", "-q", "-v"]);
    assert_eq!(res.status.code(), Some(2));
}

/// `info` speaks plainly: no Rust debug text (`None`, `Some(…)`, `Vec3(…)`) for any bundled
/// scene.
#[test]
fn info_shows_no_debug_text() {
    let mut seen = 0;
    for entry in std::fs::read_dir(repo().join("scenes"))
        .expect("scenes")
        .flatten()
    {
        for name in ["scene.toml", "scene.pbrt", "scene.xml"] {
            let scene = entry.path().join(name);
            if !scene.is_file() {
                continue;
            }
            let res = manylight().arg("info").arg(&scene).run_ok();
            let text = String::from_utf8_lossy(&res.stdout);
            for debug in ["None", "Some(", "Vec3(", "Rgb("] {
                assert!(
                    !text.contains(debug),
                    "{}: {debug} in\n{text}",
                    scene.display()
                );
            }
            seen += 1;
        }
    }
    assert!(seen >= 5, "only {seen} bundled scenes");
}

/// Every message is one printable line: a newline, a terminal escape or a bidirectional
/// override in a name the user wrote is escaped, a 100,000-character value is shortened,
/// and `pathtrace` reports a bad flag in one line and takes `-q`/`-v` too.
#[test]
fn messages_are_one_printable_line() {
    let dir = scratch("one_line_messages");
    let cases = [
        format!("{CAMERA}[[mesh]]\nfile = \"a\\nb\\u202e\\u001b[31m.obj\"\n"),
        format!("{CAMERA}[render]\nmethod = \"\"\"secret\nline\nthree\"\"\"\n"),
        format!("{CAMERA}{} = 1\n", "k".repeat(100_000)),
    ];
    for (i, text) in cases.iter().enumerate() {
        let scene = dir.join(format!("s{i}.toml"));
        std::fs::write(&scene, text).expect("scene");
        let res = manylight()
            .arg("render")
            .arg(&scene)
            .args(["-o", "/dev/null"])
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "case {i}: {err}");
        assert_eq!(err.lines().count(), 1, "case {i}: {err}");
        assert!(
            !err.contains('\u{1b}') && !err.contains('\u{202e}'),
            "{err}"
        );
        assert!(err.len() < 3000, "case {i}: {} bytes", err.len());
    }
    let pathtrace = || std::process::Command::new(env!("CARGO_BIN_EXE_pathtrace"));
    let res = pathtrace().arg("--bogus").output().expect("run");
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--bogus") && err.contains("pathtrace --help"),
        "{err}"
    );
    cornell_obj(&dir);
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n");
    std::fs::write(dir.join("scene.toml"), text).expect("scene");
    let res = pathtrace()
        .args(["scene.toml", "--spp", "1", "-o", "pt.exr", "-q"])
        .current_dir(&dir)
        .run_ok();
    assert!(
        res.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
}

/// The render seed moves the camera jitter and the solvers' sampling but not the VPLs;
/// `[render] seed` and `--render-seed` are the same setting, and a bad value names its
/// line.
#[test]
fn render_seed_varies_the_samples_and_keeps_the_vpls() {
    let dir = scratch("render_seed");
    cornell_obj(&dir);
    let scene = |extra: &str| {
        let text = format!(
            "{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 300\n[render]\nspp = 2\n{extra}"
        );
        let name = format!("scene{}.toml", extra.len());
        std::fs::write(dir.join(&name), text).expect("write");
        dir.join(name)
    };
    let render = |scene: &std::path::Path, out: &str, extra: &[&str]| {
        let stats = manylight()
            .arg("render")
            .arg(scene)
            .args(["--method", "mrcs", "-q", "--stats", "-", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .run_ok();
        let stats: serde_json::Value = serde_json::from_slice(&stats.stdout).expect("json");
        let meta = manylight::film::read_exr_metadata(&dir.join(out)).expect("meta");
        let vpl_hash = meta
            .iter()
            .find(|(k, _)| k == "manylight.vpl_hash")
            .map(|(_, v)| v.clone())
            .expect("vpl hash");
        let film = manylight::film::read_exr(&dir.join(out)).expect("read");
        (stats, vpl_hash, bits(&film))
    };
    let plain = scene("");
    let (s0, v0, a) = render(&plain, "a.exr", &[]);
    let (s1, v1, b) = render(&plain, "b.exr", &["--render-seed", "5"]);
    assert_eq!(
        (s0["seed"].as_u64(), s0["render_seed"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(
        (s1["seed"].as_u64(), s1["render_seed"].as_u64()),
        (Some(1), Some(5))
    );
    assert_eq!(v0, v1, "the render seed changed the VPLs");
    assert_ne!(a, b, "the render seed changed nothing");
    let (s2, _, c) = render(&scene("seed = 5\n"), "c.exr", &[]);
    assert_eq!(s2["render_seed"].as_u64(), Some(5));
    assert_eq!(b, c, "[render] seed differs from --render-seed");
    // --seed alone moves both.
    let (s3, v3, _) = render(&plain, "d.exr", &["--seed", "7"]);
    assert_eq!(
        (s3["seed"].as_u64(), s3["render_seed"].as_u64()),
        (Some(7), Some(7))
    );
    assert_ne!(v3, v0);
    let res = manylight()
        .arg("render")
        .arg(scene("seed = -1\n"))
        .arg("-o")
        .arg(dir.join("e.exr"))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert!(err.contains(":14:") && err.contains("render.seed"), "{err}");
}
