//! Running the `manylight` binary: the command, success with its stderr shown on
//! failure, scratch directories, and the check of a refused input (exit 2, one line
//! naming the file, no panic, no output).

use super::cornell_obj;
use std::path::{Path, PathBuf};
/// Runs a command that must succeed, failing the test with its stderr otherwise.
pub trait RunOk {
    fn run_ok(&mut self) -> std::process::Output;
}

impl RunOk for std::process::Command {
    fn run_ok(&mut self) -> std::process::Output {
        let res = self.output().expect("run");
        assert!(
            res.status.success(),
            "{}",
            String::from_utf8_lossy(&res.stderr)
        );
        res
    }
}

/// The `manylight` binary of this build, as a command to run.
pub fn manylight() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_manylight"))
}

/// A fresh directory under the target dir for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Runs `render` on `scene_text` and checks the failure: exit 2, one line naming
/// `names_file` (and `line` when given), no panic, no output file.
pub fn expect_input_error(
    test: &str,
    scene_text: &str,
    names_file: &str,
    line: Option<usize>,
    extra: &[&str],
) {
    expect_input_error_with(test, &|_| {}, scene_text, names_file, line, extra);
}

/// [`expect_input_error`] after `setup` has changed the scene directory (it holds the
/// Cornell box OBJ/MTL when `setup` runs).
pub fn expect_input_error_with(
    test: &str,
    setup: &dyn Fn(&Path),
    scene_text: &str,
    names_file: &str,
    line: Option<usize>,
    extra: &[&str],
) {
    let dir = scratch(test);
    cornell_obj(&dir);
    setup(&dir);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text).expect("write scene");
    let out = dir.join("out.exr");
    let res = manylight()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(
        res.status.code(),
        Some(2),
        "{test}: exit code; stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{test}: panicked: {stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| !l.starts_with("manylight: note:"))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "{test}: expected one error line, got: {stderr}"
    );
    assert!(
        lines[0].contains(names_file),
        "{test}: error does not name {names_file}: {stderr}"
    );
    if let Some(l) = line {
        assert!(
            lines[0].contains(&format!("{names_file}:{l}:")),
            "{test}: error does not give line {l}: {stderr}"
        );
    }
    assert!(!out.exists(), "{test}: output written despite the error");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{test}: temporary files left behind");
}
