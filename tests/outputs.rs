//! What a run writes never destroys what the user has: outputs are checked against the
//! inputs and each other, only regular files are replaced, names say the format, all
//! outputs of a run are committed together, and a signal, a full disk or `kill -9` leaves
//! every previous output byte-identical with no temporaries behind.

use crate::common::RunOk;
use crate::common::{cornell_obj, manylight, scratch, CAMERA};
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A directory holding a 16² Cornell box scene with 50 VPLs; returns (dir, scene path).
fn cornell(test: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(test);
    cornell_obj(&dir);
    let scene = dir.join("scene.toml");
    let text = format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n");
    std::fs::write(&scene, text).expect("write scene");
    (dir, scene)
}

/// Every file under `dir` with its bytes, sorted by name (recursing into directories).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read dir").flatten() {
            let p = e.path();
            let ft = e.file_type().expect("file type");
            if ft.is_dir() {
                stack.push(p.clone());
                out.push((p, Vec::new()));
            } else if ft.is_file() {
                let bytes = std::fs::read(&p).expect("read");
                out.push((p, bytes));
            } else {
                out.push((p, b"(special)".to_vec()));
            }
        }
    }
    out.sort();
    out
}

/// Runs `cmd`, expects exit 2 with one error line holding every string of `names`, no panic.
fn expect_refusal(cmd: &mut Command, names: &[&str]) {
    let res = cmd.output().expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("manylight: note:"))
        .collect();
    assert_eq!(lines.len(), 1, "one error line expected: {stderr}");
    for n in names {
        assert!(lines[0].contains(n), "error does not name {n}: {stderr}");
    }
}

fn render(scene: &Path) -> Command {
    let mut c = manylight();
    c.arg("render").arg(scene).arg("--quiet");
    c
}

#[test]
fn outputs_that_are_inputs_are_refused_and_the_inputs_survive() {
    let (dir, scene) = cornell("out_clobber");
    render(&scene)
        .args(["--out", "first.exr", "--save-vpls", "lights.vpl"])
        .current_dir(&dir)
        .run_ok();
    std::fs::hard_link(&scene, dir.join("scene-link.exr")).expect("hard link");
    std::os::unix::fs::symlink(
        dir.join("CornellBox-Original.obj"),
        dir.join("obj-link.png"),
    )
    .expect("symlink");
    std::os::unix::fs::symlink(dir.join("CornellBox-Original.mtl"), dir.join("mtl.json"))
        .expect("symlink");
    let before = snapshot(&dir);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--out", "scene-link.exr"],
            vec!["scene-link.exr", "scene.toml"],
        ),
        (
            vec!["--out", "x.exr", "--png=obj-link.png"],
            vec!["obj-link.png", "CornellBox-Original.obj"],
        ),
        (
            vec!["--out", "x.exr", "--stats", "mtl.json"],
            vec!["mtl.json", "CornellBox-Original.mtl"],
        ),
        (
            vec![
                "--out",
                "x.exr",
                "--load-vpls",
                "lights.vpl",
                "--save-vpls",
                "lights.vpl",
            ],
            vec!["lights.vpl"],
        ),
        (
            vec![
                "--out",
                "x.exr",
                "--load-vpls",
                "lights.vpl",
                "--save-vpls",
                "./sub/../lights.vpl",
            ],
            vec!["lights.vpl"],
        ),
        // Two outputs of one run naming one file.
        (
            vec![
                "--out",
                "x.exr",
                "--png=x.png",
                "--cut-image",
                "x.png",
                "--method",
                "lightcuts",
            ],
            vec!["x.png", "another output"],
        ),
        (
            vec![
                "--out",
                "x.exr",
                "--bound-image",
                "x.exr",
                "--method",
                "lightcuts",
            ],
            vec!["x.exr", "another output"],
        ),
    ];
    for (args, names) in &cases {
        expect_refusal(render(&scene).args(args).current_dir(&dir), names);
        assert_eq!(snapshot(&dir), before, "{args:?} changed the directory");
    }
    // merge --out one of its parts, and diff --error-image one of its inputs.
    let parts: Vec<String> = (0..2).map(|k| format!("part{k}.exr")).collect();
    for (k, p) in parts.iter().enumerate() {
        render(&scene)
            .args(["--out", p, "--part", &format!("{k}/2")])
            .current_dir(&dir)
            .run_ok();
    }
    std::fs::hard_link(dir.join("part0.exr"), dir.join("part0-link.exr")).expect("link");
    let before = snapshot(&dir);
    expect_refusal(
        manylight()
            .args(["merge", "part0.exr", "part1.exr", "--out", "part1.exr"])
            .current_dir(&dir),
        &["part1.exr", "input"],
    );
    expect_refusal(
        manylight()
            .args(["merge", "part0.exr", "part1.exr", "--out", "part0-link.exr"])
            .current_dir(&dir),
        &["part0-link.exr", "part0.exr"],
    );
    std::os::unix::fs::symlink(dir.join("first.exr"), dir.join("first-link.png")).expect("link");
    expect_refusal(
        manylight()
            .args([
                "diff",
                "first.exr",
                "first.exr",
                "--error-image",
                "first-link.png",
            ])
            .current_dir(&dir),
        &["first-link.png", "first.exr"],
    );
    std::fs::remove_file(dir.join("first-link.png")).expect("rm");
    assert_eq!(snapshot(&dir), before);
    // prepare --out and pathtrace --out onto the scene (through a link).
    expect_refusal(
        manylight()
            .args([
                "prepare",
                "scene.toml",
                "--out",
                "scene-link.exr",
                "--quiet",
            ])
            .current_dir(&dir),
        &["scene-link.exr", "says .exr"],
    );
    expect_refusal(
        Command::new(env!("CARGO_BIN_EXE_pathtrace"))
            .args(["scene.toml", "--spp", "1", "--out", "scene-link.exr"])
            .current_dir(&dir),
        &["scene-link.exr", "scene.toml"],
    );
    // Two flags naming one file, spelled alike: the refusal says which two.
    expect_refusal(
        render(&scene)
            .args(["--method", "lightcuts", "--out", "same.exr"])
            .args(["--bound-image", "same.exr"])
            .current_dir(&dir),
        &[
            "same.exr: --bound-image is the same file as",
            "--out same.exr",
        ],
    );
    expect_refusal(
        manylight()
            .args(["diff", "first.exr", "first.exr", "--error-image", "e.png"])
            .args(["--side-by-side", "./e.png"])
            .current_dir(&dir),
        &["--side-by-side", "--error-image e.png"],
    );
    assert_eq!(snapshot(&dir), before);
}

#[test]
fn only_regular_files_are_replaced_and_dash_is_standard_output() {
    let (dir, scene) = cornell("out_special");
    std::fs::create_dir(dir.join("adir.exr")).expect("mkdir");
    let fifo = dir.join("pipe.json");
    Command::new("mkfifo").arg(&fifo).run_ok();
    let null_before = std::fs::metadata("/dev/null").expect("stat /dev/null");
    for (args, names) in [
        (vec!["--out", "adir.exr"], vec!["adir.exr", "directory"]),
        (
            vec!["--out", "x.exr", "--stats", "pipe.json"],
            vec!["pipe.json", "FIFO"],
        ),
        (
            vec!["--out", "x.exr", "--save-vpls", "/dev/zero"],
            vec!["/dev/zero", "character device"],
        ),
        (vec!["--out", "/dev/zero"], vec!["/dev/zero"]),
    ] {
        expect_refusal(render(&scene).args(&args).current_dir(&dir), &names);
    }
    assert!(!dir.join("x.exr").exists());
    // The null device discards: every output may go there (directly or through a link),
    // at once, and it stays the device it was; nothing is created beside it.
    std::os::unix::fs::symlink("/dev/null", dir.join("null-link.exr")).expect("symlink");
    let before = snapshot(&dir);
    render(&scene)
        .args(["--out", "/dev/null", "--png", "--stats", "/dev/null"])
        .args(["--save-vpls", "/dev/null", "--method", "lightcuts"])
        .args(["--cut-image", "/dev/null"])
        .current_dir(&dir)
        .run_ok();
    render(&scene)
        .args(["--out", "null-link.exr", "--png", "/dev/null"])
        .current_dir(&dir)
        .run_ok();
    let null_after = std::fs::metadata("/dev/null").expect("stat /dev/null");
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    assert!(null_after.file_type().is_char_device());
    assert_eq!(null_before.ino(), null_after.ino());
    assert_eq!(null_before.rdev(), null_after.rdev());
    assert!(!Path::new("/dev/null.png").exists());
    assert_eq!(snapshot(&dir), before, "files created beside the outputs");
    // `--stats -` prints the JSON on standard output.
    let res = render(&scene)
        .args(["--out", "x.exr", "--stats", "-"])
        .current_dir(&dir)
        .run_ok();
    let stats: serde_json::Value =
        serde_json::from_slice(&res.stdout).expect("stats JSON on stdout");
    assert_eq!(stats["width"], 16);
    assert!(!dir.join("-").exists());
}

#[test]
fn output_names_must_say_their_format() {
    let (dir, scene) = cornell("out_kinds");
    for (args, name) in [
        (vec!["--out", "x.png"], "x.png"),
        (vec!["--out", "x"], "x"),
        (vec!["--out", "x.exr", "--png=out.exr"], "out.exr"),
        (vec!["--out", "x.exr", "--stats", "out.exr"], "out.exr"),
        (vec!["--out", "x.exr", "--save-vpls", "v.png"], "v.png"),
        (
            vec![
                "--out",
                "x.exr",
                "--method",
                "lightcuts",
                "--cut-image",
                "c.exr",
            ],
            "c.exr",
        ),
        (
            vec![
                "--out",
                "x.exr",
                "--method",
                "lightcuts",
                "--bound-image",
                "b.png",
            ],
            "b.png",
        ),
    ] {
        expect_refusal(render(&scene).args(&args).current_dir(&dir), &[name]);
    }
    expect_refusal(
        manylight()
            .args(["prepare", "scene.toml", "--out", "p.json"])
            .current_dir(&dir),
        &["p.json"],
    );
    let listing: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(listing.len(), 3, "nothing written: {listing:?}");
    // Upper-case extensions are the same format.
    render(&scene)
        .args(["--out", "X.EXR"])
        .current_dir(&dir)
        .run_ok();
    assert!(dir.join("X.EXR").is_file());
}

/// A tmpfs of `size` mounted at `at` (root only); `None` (with a message) elsewhere.
fn tmpfs(at: &Path, size: &str) -> Option<Mount> {
    std::fs::create_dir_all(at).expect("mount point");
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(at)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipped: mounting a tmpfs needs root (disk-full test)");
        return None;
    }
    Some(Mount(at.to_path_buf()))
}

struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_leaves_every_previous_output_as_it_was() {
    let (dir, scene) = cornell("out_disk_full");
    let Some(_mount) = tmpfs(&dir.join("full"), "64k") else {
        return;
    };
    // Previous outputs: the image and PNG on the roomy disk, the stats on the small one.
    render(&scene)
        .args(["--out", "out.exr", "--png", "--stats", "full/stats.json"])
        .current_dir(&dir)
        .run_ok();
    // Fill the small disk so that only the stats file cannot be written.
    let filler = dir.join("full/filler");
    let _ = std::fs::write(&filler, vec![0u8; 256 << 10]);
    let before = snapshot(&dir);
    let res = render(&scene)
        .args([
            "--out",
            "out.exr",
            "--png",
            "--stats",
            "full/stats.json",
            "--seed",
            "9",
        ])
        .args(["--save-vpls", "new/dir/lights.vpl"])
        .current_dir(&dir)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(
        !res.status.success(),
        "a full disk must fail the run: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("full/stats.json"),
        "names the final path: {stderr}"
    );
    assert!(!stderr.contains(".tmp"), "never the temporary: {stderr}");
    assert_eq!(
        snapshot(&dir),
        before,
        "previous outputs changed or temporaries left"
    );
    assert!(
        !dir.join("new").exists(),
        "no directory made by a failed run"
    );
}

/// Starts a render whose staged outputs are each held 3 s, waits until the first one is
/// staged, and returns the child.
fn render_in_write_window(dir: &Path, scene: &Path) -> std::process::Child {
    let mut child = manylight()
        .arg("render")
        .arg(scene)
        .args([
            "--out",
            "out.exr",
            "--png",
            "--stats",
            "stats.json",
            "--seed",
            "5",
        ])
        .current_dir(dir)
        .env("MANYLIGHT_TEST_STAGE_DELAY_MS", "3000")
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let stderr = child.stderr.take().expect("stderr");
    let mut lines = std::io::BufReader::new(stderr).lines();
    loop {
        match lines.next() {
            Some(Ok(l)) if l.contains("test: staged") => break,
            Some(_) => {}
            None => panic!("render ended before staging"),
        }
    }
    // Keep draining so the child never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    child
}

#[test]
fn signals_and_kill_in_the_write_window_keep_previous_outputs() {
    use std::os::unix::process::ExitStatusExt;
    let (dir, scene) = cornell("out_signals");
    render(&scene)
        .args(["--out", "out.exr", "--png", "--stats", "stats.json"])
        .current_dir(&dir)
        .run_ok();
    let before = snapshot(&dir);
    for (signal, number) in [("INT", 2), ("TERM", 15), ("HUP", 1), ("KILL", 9)] {
        let mut child = render_in_write_window(&dir, &scene);
        Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .run_ok();
        let status = child.wait().expect("wait");
        if number == 9 {
            assert_eq!(status.signal(), Some(9), "{status:?}");
        } else {
            assert_eq!(status.code(), Some(128 + number), "SIG{signal}: {status:?}");
        }
        assert_eq!(
            snapshot(&dir),
            before,
            "SIG{signal}: outputs changed or temporaries left"
        );
    }
    // Left alone, the same run commits all three outputs.
    let mut child = render_in_write_window(&dir, &scene);
    assert!(child.wait().expect("wait").success());
    let after = snapshot(&dir);
    assert_eq!(after.len(), before.len(), "no temporaries after a commit");
    assert_ne!(
        after, before,
        "the new seed's outputs replaced the old ones"
    );
}

#[test]
fn a_signal_during_the_render_ends_it_with_the_signal_s_code() {
    let (dir, scene) = cornell("out_signal_render");
    let mut child = render(&scene)
        .args([
            "--out", "out.exr", "--width", "256", "--height", "256", "--spp", "16",
        ])
        .current_dir(&dir)
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(500));
    Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .run_ok();
    assert_eq!(child.wait().expect("wait").code(), Some(143));
    let listing: Vec<_> = std::fs::read_dir(&dir).expect("dir").flatten().collect();
    assert_eq!(listing.len(), 3, "only the scene files remain");
}

/// Standard output that cannot be written is an error, not a panic: a full device is
/// reported (exit 1) and a reader that went away ends the run quietly.
#[test]
fn standard_output_failures_are_reported_not_panics() {
    let (dir, scene) = cornell("out_stdout");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    let res = manylight()
        .arg("info")
        .arg(&scene)
        .stdout(full)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("standard output"), "{stderr}");
    // A reader that closes at once.
    let mut child = render(&scene)
        .args(["--out", "x.exr", "--stats", "-"])
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let res = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(matches!(res.status.code(), Some(0) | Some(141)), "{stderr}");
    assert!(
        dir.join("x.exr").is_file(),
        "the image is written before the stats are printed"
    );
}
