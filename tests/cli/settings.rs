//! What the command line and scene file set, and how the binary talks: spp and method, the
//! spot lights' setting, log levels, names that are not UTF-8, quiet and verbose, one-line
//! messages, the render seed.

use super::*;

/// A scene file may set `[render] spp` and `method`; the flags override them, and bad
/// values are errors at their line (or naming the flag).
#[test]
pub(super) fn scene_file_sets_spp_and_method() {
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
pub(super) fn spot_lights_have_their_own_setting() {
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
pub(super) fn log_levels_follow_quiet_verbose_and_rust_log() {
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
pub(super) fn names_that_are_not_utf8_render_merge_and_diff() {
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
pub(super) fn a_target_and_the_knob_it_chooses_are_refused_together() {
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
pub(super) fn every_subcommand_takes_quiet_and_verbose() {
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
pub(super) fn info_shows_no_debug_text() {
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
pub(super) fn messages_are_one_printable_line() {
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
pub(super) fn render_seed_varies_the_samples_and_keeps_the_vpls() {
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
