//! The command line as a user meets it: bad input gives one clear line naming the file,
//! exit code 2 and no output; good input gives deterministic images.

use crate::common::*;

mod settings;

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
