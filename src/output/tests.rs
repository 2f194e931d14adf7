//! Unit tests of [`super::Outputs`]: outputs that are inputs or each other are refused,
//! names must say the format, only regular files are replaced, a failed stage leaves
//! every previous output and nothing else, a commit replaces all outputs at once.

use super::*;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("manylight-output-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn text(
    s: &'static str,
) -> impl FnOnce(&mut io::BufWriter<&mut fs::File>) -> Result<(), WriteError> {
    move |w| io::Write::write_all(w, s.as_bytes()).map_err(WriteError::from)
}

fn listing(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(d)
        .expect("read dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_failed_stage_keeps_every_previous_output_and_leaves_nothing() {
    let d = scratch("failed");
    fs::write(d.join("a.json"), "old a").expect("write");
    let mut out = Outputs::new();
    out.declare(&d.join("a.json"), Kind::Json)
        .expect("declare a");
    out.declare(&d.join("new/b.csv"), Kind::Csv)
        .expect("declare b");
    out.stage(&d.join("a.json"), text("new a"))
        .expect("stage a");
    let err = out
        .stage(&d.join("new/b.csv"), |_| Err("disk on fire".into()))
        .expect_err("failing writer");
    assert!(err.to_string().contains("new/b.csv"), "{err}");
    assert!(!err.to_string().contains(".tmp"), "{err}");
    drop(out);
    assert_eq!(fs::read_to_string(d.join("a.json")).expect("read"), "old a");
    assert_eq!(
        listing(&d),
        vec!["a.json".to_string()],
        "no temporaries, no new directory"
    );
}

#[test]
fn commit_replaces_all_and_creates_directories_only_then() {
    let d = scratch("commit");
    fs::write(d.join("a.json"), "old a").expect("write");
    let mut out = Outputs::new();
    out.declare(&d.join("a.json"), Kind::Json)
        .expect("declare a");
    out.declare(&d.join("x/y/b.csv"), Kind::Csv)
        .expect("declare b");
    out.stage(&d.join("a.json"), text("new a"))
        .expect("stage a");
    out.stage(&d.join("x/y/b.csv"), text("b")).expect("stage b");
    assert!(!d.join("x").exists(), "directories appear only at commit");
    out.commit().expect("commit");
    assert_eq!(fs::read_to_string(d.join("a.json")).expect("read"), "new a");
    assert_eq!(fs::read_to_string(d.join("x/y/b.csv")).expect("read"), "b");
    assert_eq!(listing(&d), vec!["a.json".to_string(), "x".to_string()]);
}

#[test]
fn outputs_that_are_inputs_or_each_other_are_refused() {
    let d = scratch("clash");
    let input = d.join("scene.toml");
    fs::write(&input, "x").expect("write");
    fs::hard_link(&input, d.join("hard.json")).expect("hard link");
    std::os::unix::fs::symlink(&input, d.join("soft.json")).expect("symlink");
    let mut out = Outputs::new();
    out.input(&input).expect("input");
    for name in ["hard.json", "soft.json", "./sub/../hard.json"] {
        let err = out.declare(&d.join(name), Kind::Json).expect_err(name);
        assert!(err.to_string().contains("scene.toml"), "{err}");
    }
    out.declare(&d.join("a.json"), Kind::Json).expect("a");
    let err = out
        .declare(&d.join("sub/../a.json"), Kind::Json)
        .expect_err("twice");
    assert!(err.to_string().contains("another output"), "{err}");
    // An output declared first, then read as an input.
    assert!(
        out.input(&d.join("a.json")).is_ok(),
        "a.json does not exist yet"
    );
    fs::write(d.join("a.json"), "y").expect("write");
    let mut out = Outputs::new();
    out.declare(&d.join("a.json"), Kind::Json).expect("a");
    assert!(out.input(&d.join("a.json")).is_err());
}

#[test]
fn names_must_say_the_format_and_only_regular_files_are_replaced() {
    let d = scratch("kinds");
    let mut out = Outputs::new();
    for (name, kind) in [
        ("x.png", Kind::Exr),
        ("x", Kind::Exr),
        ("x.exr", Kind::Png),
        ("x.exr", Kind::Json),
        ("x.exr", Kind::Vpl),
        ("x.toml", Kind::Prep),
    ] {
        assert!(
            out.declare(&d.join(name), kind).is_err(),
            "{name} as {kind:?}"
        );
    }
    out.declare(&d.join("X.EXR"), Kind::Exr)
        .expect("upper-case extension");
    out.declare(&d.join("lights.vpl"), Kind::Vpl).expect("vpl");
    fs::create_dir(d.join("dir.exr")).expect("mkdir");
    assert!(out.declare(&d.join("dir.exr"), Kind::Exr).is_err());
    let err = out
        .declare(Path::new("/dev/zero"), Kind::Vpl)
        .expect_err("device");
    assert!(err.to_string().contains("character device"), "{err}");
    std::os::unix::fs::symlink(d.join("nothing"), d.join("dangling.exr")).expect("symlink");
    assert!(out.declare(&d.join("dangling.exr"), Kind::Exr).is_err());
    fs::write(d.join("file"), "").expect("write");
    assert!(out.declare(&d.join("file/x.exr"), Kind::Exr).is_err());
}

#[test]
fn a_name_at_the_length_limit_commits() {
    let d = scratch("long");
    let name = format!("{}.json", "n".repeat(250));
    write_one(&d.join(&name), Kind::Json, text("x")).expect("255-byte name");
    assert_eq!(listing(&d), vec![name]);
}

#[test]
fn a_symbolic_link_to_a_file_is_followed_and_kept() {
    let d = scratch("follow");
    fs::write(d.join("real.json"), "old").expect("write");
    std::os::unix::fs::symlink(d.join("real.json"), d.join("link.json")).expect("symlink");
    write_one(&d.join("link.json"), Kind::Json, text("new")).expect("write through link");
    assert!(fs::symlink_metadata(d.join("link.json"))
        .expect("meta")
        .file_type()
        .is_symlink());
    assert_eq!(
        fs::read_to_string(d.join("real.json")).expect("read"),
        "new"
    );
}
