//! The provenance of a render: every input's SHA-256 in the stats JSON and the EXR header
//! equals what `sha256sum` prints for the file; version, commit, command line, host,
//! threads, times and peak memory are recorded.

use crate::common::*;
use crate::common::{manylight, scratch};
use std::process::Command;

fn sha256sum(path: &std::path::Path) -> String {
    let out = Command::new("sha256sum")
        .arg(path)
        .output()
        .expect("sha256sum");
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .next()
        .expect("digest")
        .to_string()
}

#[test]
fn recorded_input_digests_are_sha256sums() {
    let dir = scratch("provenance");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let small = ["--width", "16", "--height", "16", "--vpls", "200", "-q"];
    let vpls = dir.join("lights.vpl");
    manylight()
        .arg("render")
        .arg(&scene)
        .args(small)
        .arg("-o")
        .arg(dir.join("a.exr"))
        .arg("--save-vpls")
        .arg(&vpls)
        .run_ok();
    let out = dir.join("b.exr");
    let res = manylight()
        .args(["--threads", "2", "render"])
        .arg(&scene)
        .args(small)
        .arg("--load-vpls")
        .arg(&vpls)
        .arg("-o")
        .arg(&out)
        .args(["--stats", "-"])
        .run_ok();
    let stats: serde_json::Value = serde_json::from_slice(&res.stdout).expect("json");
    assert_eq!(stats["schema_version"], 2);
    let p = &stats["provenance"];
    let inputs = p["inputs"].as_array().expect("inputs");
    // The scene file, its OBJ and MTL, and the VPL file.
    assert!(inputs.len() >= 4, "{inputs:?}");
    let mut saw_vpls = false;
    for i in inputs {
        let path = std::path::PathBuf::from(i["path"].as_str().expect("path"));
        assert_eq!(
            i["sha256"].as_str(),
            Some(sha256sum(&path).as_str()),
            "{path:?}"
        );
        let len = std::fs::metadata(&path).expect("input").len();
        assert_eq!(i["bytes"].as_u64(), Some(len));
        saw_vpls |= path == vpls;
    }
    assert!(saw_vpls, "the loaded VPL file is an input");
    assert_eq!(p["threads"], 2);
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert!(p["commit"].as_str().is_some_and(|c| !c.is_empty()));
    assert!(p["command_line"]
        .as_array()
        .is_some_and(|a| a.iter().any(|x| x == "--load-vpls")));
    for k in ["start", "end"] {
        let t = p[k].as_str().expect(k);
        assert!(
            t.len() == 20 && t.ends_with('Z') && t.as_bytes()[10] == b'T',
            "{t}"
        );
    }
    assert!(p["start"].as_str() <= p["end"].as_str());
    // The EXR header carries the same digests.
    let meta = manylight::film::read_exr_metadata(&out).expect("metadata");
    let get = |k: &str| meta.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    let listed: serde_json::Value =
        serde_json::from_str(&get("manylight.inputs").expect("inputs attribute")).expect("json");
    for i in listed.as_array().expect("list") {
        let path = std::path::PathBuf::from(i["path"].as_str().expect("path"));
        assert_eq!(i["sha256"].as_str(), Some(sha256sum(&path).as_str()));
    }
    assert_eq!(
        get("manylight.version").as_deref(),
        Some(env!("CARGO_PKG_VERSION"))
    );
}

/// With standard error redirected (a batch log), a render prints plain progress lines at
/// the interval asked for; `-q` prints none.
#[test]
fn logs_show_progress_lines() {
    let dir = scratch("progress_lines");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let run = |quiet: bool| {
        let mut c = manylight();
        c.env("MANYLIGHT_PROGRESS_SECONDS", "0.1")
            .args(["render"])
            .arg(&scene)
            .args(["--method", "brute", "--width", "64", "--height", "64"])
            .args(["--vpls", "4000", "-o"])
            .arg(dir.join("a.exr"));
        if quiet {
            c.arg("-q");
        }
        let res = c.run_ok();
        String::from_utf8_lossy(&res.stderr).into_owned()
    };
    let log = run(false);
    let lines: Vec<&str> = log
        .lines()
        .filter(|l| l.starts_with("manylight: progress: "))
        .collect();
    assert!(lines.len() >= 2, "{log}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("% (") && l.contains("Mrays/s") && l.contains("eta")),
        "{log}"
    );
    assert!(!run(true).contains("progress"));
}

/// A part already rendered from the same inputs and request is skipped; a changed input
/// or `--force` renders it again.
#[test]
fn finished_parts_are_skipped() {
    let dir = scratch("resume_parts");
    let src = repo().join("scenes/cornell_mcguire");
    for f in [
        "scene.toml",
        "CornellBox-Original.obj",
        "CornellBox-Original.mtl",
    ] {
        std::fs::copy(src.join(f), dir.join(f)).expect("copy");
    }
    let run = |extra: &[&str]| {
        let res = manylight()
            .args(["render", "scene.toml", "--width", "16", "--height", "16"])
            .args(["--vpls", "300", "--part", "1/2", "-o", "p.exr"])
            .args(extra)
            .current_dir(&dir)
            .run_ok();
        String::from_utf8_lossy(&res.stderr).into_owned()
    };
    assert!(!run(&[]).contains("up to date"));
    let before = std::fs::metadata(dir.join("p.exr"))
        .expect("part")
        .modified()
        .ok();
    assert!(run(&[]).contains("part 1/2 is up to date"));
    assert_eq!(
        std::fs::metadata(dir.join("p.exr"))
            .expect("part")
            .modified()
            .ok(),
        before
    );
    assert!(!run(&["--force"]).contains("up to date"));
    assert!(
        !run(&["--seed", "5"]).contains("up to date"),
        "another request"
    );
    let mut text = std::fs::read_to_string(dir.join("scene.toml")).expect("scene");
    text.push_str("\n# an edit\n");
    std::fs::write(dir.join("scene.toml"), text).expect("edit");
    assert!(
        !run(&["--seed", "5"]).contains("up to date"),
        "an input changed"
    );
    assert!(run(&["--seed", "5"]).contains("up to date"));
}
