//! One set of limits whatever the source: the command line is held to the scene file's
//! bounds, every command checks memory before it allocates, inputs that are not regular
//! files are refused, and finite input too large to render without overflow is refused at
//! load. Each failure is one line naming the file or flag, exit code 2, no panic.

use crate::common::RunOk;
use crate::common::{cornell_obj, manylight, scratch, CAMERA};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `cmd`, killing it (and failing the test) after `secs` seconds, so a command that
/// hangs on its input or allocates without end fails instead of blocking the suite.
fn run_bounded(cmd: &mut Command, secs: u64) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "still running after {secs} s; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Checks a refusal: exit code 2, no panic, exactly one error line, which contains every
/// string of `names`. Returns that line.
fn refused(what: &str, out: &Output, names: &[&str]) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{what}: exit code; stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{what}: panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.contains("note:")).collect();
    assert_eq!(lines.len(), 1, "{what}: expected one error line: {stderr}");
    for n in names {
        assert!(lines[0].contains(n), "{what}: does not name {n}: {stderr}");
    }
    lines[0].to_string()
}

/// A directory holding the Cornell box and a 16×16 scene of it with 50 VPLs.
fn cornell_scene(test: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(test);
    cornell_obj(&dir);
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n"),
    )
    .expect("write scene");
    (dir, scene)
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    run_bounded(
        manylight()
            .arg("render")
            .arg(scene)
            .arg("--out")
            .arg(out)
            .args(extra),
        60,
    )
}

#[test]
fn command_line_overrides_are_held_to_the_scene_files_limits() {
    let (dir, scene) = cornell_scene("limits_overrides");
    let out = dir.join("out.exr");
    for (flag, value, name) in [
        ("--bounces", "1000000", "--bounces must be in 0..=1000"),
        ("--width", "100000", "--width must be in 1..=65536"),
        ("--height", "0", "--height must be in 1..=65536"),
        ("--vpls", "1000000000", "--vpls must be in 0..=100000000"),
        ("--clamp", "inf", "--clamp must be finite and > 0"),
    ] {
        let res = render(&scene, &out, &[flag, value]);
        refused(flag, &res, &[name]);
        assert!(!out.exists());
    }
    // `prepare` and `pathtrace` take the same overrides and the same limits.
    let prep = dir.join("p.bin");
    let res = run_bounded(
        manylight()
            .arg("prepare")
            .arg(&scene)
            .arg("--out")
            .arg(&prep)
            .args(["--bounces", "1000000"]),
        60,
    );
    refused(
        "prepare --bounces",
        &res,
        &["--bounces must be in 0..=1000"],
    );
    let res = run_bounded(
        Command::new(env!("CARGO_BIN_EXE_pathtrace"))
            .arg(&scene)
            .arg("--out")
            .arg(&out)
            .args(["--bounces", "1000000", "--spp", "1"]),
        60,
    );
    refused(
        "pathtrace --bounces",
        &res,
        &["--bounces must be in 0..=1000"],
    );
    // The scene file's own key is refused with its line, as before.
    std::fs::write(
        &scene,
        format!(
            "{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\nmax_bounces = 1001\n"
        ),
    )
    .expect("write");
    let res = render(&scene, &out, &[]);
    refused(
        "file max_bounces",
        &res,
        &["scene.toml:11:", "vpl.max_bounces"],
    );
}

#[test]
fn absurd_thread_count_is_a_usage_error() {
    let (dir, scene) = cornell_scene("limits_threads");
    let out = dir.join("out.exr");
    let res = run_bounded(
        manylight()
            .args(["--threads", "100000", "render"])
            .arg(&scene)
            .arg("--out")
            .arg(&out),
        60,
    );
    refused("--threads", &res, &["--threads must be in 0..=1024"]);
    assert!(!out.exists());
    // 0 still means one worker per core.
    manylight()
        .args(["--threads", "0", "render", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .run_ok();
}

#[test]
fn error_scale_must_be_finite_and_positive() {
    let (dir, scene) = cornell_scene("limits_error_scale");
    let img = dir.join("a.exr");
    manylight()
        .args(["render", "-q"])
        .arg(&scene)
        .arg("--out")
        .arg(&img)
        .run_ok();
    let png = dir.join("err.png");
    for scale in ["nan", "-16", "0", "inf"] {
        let res = run_bounded(
            manylight()
                .arg("diff")
                .arg(&img)
                .arg(&img)
                .arg("--error-image")
                .arg(&png)
                .arg(format!("--error-scale={scale}")),
            60,
        );
        refused(scale, &res, &["--error-scale must be finite and > 0"]);
        assert!(!png.exists(), "{scale}: error image written");
    }
}

#[test]
fn merge_refuses_a_part_holding_nan() {
    let (dir, scene) = cornell_scene("limits_merge_nan");
    let parts: Vec<PathBuf> = (0..2).map(|k| dir.join(format!("part{k}.exr"))).collect();
    for (k, p) in parts.iter().enumerate() {
        manylight()
            .args(["render", "-q"])
            .arg(&scene)
            .arg("--out")
            .arg(p)
            .arg(format!("--part={k}/2"))
            .run_ok();
    }
    let mut f = manylight::film::read_exr(&parts[1]).expect("read part");
    let meta = manylight::film::read_exr_metadata(&parts[1]).expect("metadata");
    f.pixels[3].y = f32::NAN;
    f.pixels[4].x = f32::INFINITY;
    crate::common::write_raw_exr_with(&parts[1], &f, &meta);
    let out = dir.join("merged.exr");
    let res = run_bounded(
        manylight().arg("merge").args(&parts).arg("--out").arg(&out),
        60,
    );
    refused(
        "merge",
        &res,
        &["part1.exr", "2 pixels are NaN or infinite"],
    );
    assert!(!out.exists());
}

/// The Cornell box scene with `extra` appended (a light, say) and `[vpl]` last.
fn scene_with(dir: &Path, extra: &str) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n{extra}[vpl]\ncount = 50\n"),
    )
    .expect("write scene");
    scene
}

#[test]
fn huge_finite_light_is_refused_at_load() {
    let dir = scratch("limits_huge_light");
    cornell_obj(&dir);
    let out = dir.join("out.exr");
    // Line 10 is `[[light]]`.
    for (light, name) in [
        (
            "type = \"point\"\nposition = [0.0, 1.5, 0.0]\nintensity = [3e38, 1.0, 1.0]\n",
            "intensity",
        ),
        (
            "type = \"point\"\nposition = [0.0, 1e30, 0.0]\nintensity = [1.0, 1.0, 1.0]\n",
            "position",
        ),
        (
            "type = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = [1e30, 1.0, 1.0]\n",
            "irradiance",
        ),
    ] {
        let scene = scene_with(&dir, &format!("[[light]]\n{light}"));
        let res = render(&scene, &out, &[]);
        refused(light, &res, &["scene.toml:10:", name]);
        assert!(!out.exists());
    }
}

#[test]
fn huge_obj_vertices_and_mtl_emission_are_refused_at_load() {
    let dir = scratch("limits_huge_obj");
    cornell_obj(&dir);
    let out = dir.join("out.exr");
    std::fs::write(
        dir.join("big.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv -1e38 0 1e38\nf 1 2 3\nf 1 2 4\n",
    )
    .expect("write obj");
    let scene = scene_with(&dir, "[[mesh]]\nfile = \"big.obj\"\n");
    let res = render(&scene, &out, &[]);
    refused("obj", &res, &["big.obj:4:", "vertex position"]);
    // In range on disk, out of range once scaled.
    std::fs::write(
        dir.join("big.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1e7 0\nf 1 2 3\n",
    )
    .expect("write obj");
    let scene = scene_with(&dir, "[[mesh]]\nfile = \"big.obj\"\nscale = 1e3\n");
    let res = render(&scene, &out, &[]);
    refused("scaled obj", &res, &["big.obj:3:", "after scale/translate"]);
    // An MTL emission that overflows the emitters' power.
    let mtl = dir.join("CornellBox-Original.mtl");
    let text = std::fs::read_to_string(&mtl).expect("mtl");
    std::fs::write(&mtl, text.replace("Ke 17 12 4", "Ke 3e38 12 4")).expect("write mtl");
    assert!(std::fs::read_to_string(&mtl).expect("mtl").contains("3e38"));
    let res = render(&scene_with(&dir, ""), &out, &[]);
    refused("mtl", &res, &["CornellBox-Original.mtl", "Ke"]);
    assert!(!out.exists());
}

#[test]
fn huge_vpl_and_prep_files_are_refused_at_load() {
    use manylight::light::{LightSet, OmniVpl};
    let (dir, scene) = cornell_scene("limits_huge_vpls");
    let out = dir.join("out.exr");
    let huge = LightSet {
        omni: vec![OmniVpl {
            position: glam::Vec3::new(0.0, 1.5, 0.0),
            intensity: glam::Vec3::new(3.4e38, 1.0, 1.0),
        }],
        ..Default::default()
    };
    let vpls = dir.join("huge.vpl");
    manylight::light::io::save(&vpls, &huge).expect("save");
    let res = render(
        &scene,
        &out,
        &["--load-vpls", vpls.to_str().expect("utf-8")],
    );
    refused("vpl file", &res, &["huge.vpl", "intensity"]);
    // The same lights inside a preparation made for this scene.
    let loaded = manylight::scene::Scene::load(&scene, &Default::default()).expect("scene");
    let prep = dir.join("huge.prep");
    manylight::batch::prep::save(&prep, &loaded, &huge, None).expect("save prep");
    let res = render(
        &scene,
        &out,
        &["--load-prep", prep.to_str().expect("utf-8")],
    );
    refused("prep file", &res, &["huge.prep", "intensity"]);
    assert!(!out.exists());
}

#[test]
fn huge_environment_texel_is_refused_at_load() {
    let dir = scratch("limits_huge_env");
    cornell_obj(&dir);
    let mut env = manylight::film::Film::new(8, 4);
    env.pixels.fill(glam::Vec3::splat(0.5));
    env.pixels[5] = glam::Vec3::new(1e30, 1.0, 1.0);
    manylight::film::write_exr(&dir.join("env.exr"), &env, &[]).expect("write env");
    let scene = scene_with(
        &dir,
        "[[light]]\ntype = \"environment\"\nfile = \"env.exr\"\n",
    );
    let out = dir.join("out.exr");
    let res = render(&scene, &out, &[]);
    refused("env", &res, &["env.exr", "texel (5, 0)"]);
    assert!(!out.exists());
}

/// Writes an all-black 8-bit RGB PNG of `w × h` pixels row by row (one row in memory; the
/// file is small however large the image it declares).
fn black_png(path: &Path, w: u32, h: u32) {
    use std::io::Write;
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("create png"));
    let mut enc = png::Encoder::new(file, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::High);
    let mut writer = enc.write_header().expect("png header");
    let mut stream = writer.stream_writer().expect("png stream");
    let row = vec![0u8; 3 * w as usize];
    for _ in 0..h {
        stream.write_all(&row).expect("png row");
    }
    stream.finish().expect("png finish");
}

const GIB: &str = "1073741824";

#[test]
fn huge_texture_is_refused_from_its_header() {
    let dir = scratch("limits_huge_texture");
    cornell_obj(&dir);
    let png_path = dir.join("wood.png");
    black_png(&png_path, 13_000, 13_000);
    let on_disk = std::fs::metadata(&png_path).expect("png").len();
    assert!(on_disk < 1 << 20, "{on_disk} bytes on disk");
    // The back wall gets the texture.
    let mtl = dir.join("CornellBox-Original.mtl");
    let text = std::fs::read_to_string(&mtl).expect("mtl");
    let (head, tail) = text.split_at(text.find("newmtl backWall").expect("back wall"));
    std::fs::write(
        &mtl,
        format!("{head}{}", tail.replacen('\n', "\nmap_Kd wood.png\n", 1)),
    )
    .expect("write mtl");
    let scene = scene_with(&dir, "");
    let out = dir.join("out.exr");
    for args in [
        vec![
            "render".into(),
            scene.display().to_string(),
            "--out".into(),
            out.display().to_string(),
        ],
        vec!["info".into(), scene.display().to_string()],
    ] {
        let res = run_bounded(
            manylight().env("MANYLIGHT_MEMORY_LIMIT", GIB).args(&args),
            30,
        );
        let line = refused(
            &args[0],
            &res,
            &[
                "wood.png",
                "would need about",
                "largest first: texture wood.png",
            ],
        );
        eprintln!("{line}");
    }
    assert!(!out.exists());
}

#[test]
fn every_command_checks_memory_before_allocating() {
    let (dir, scene) = cornell_scene("limits_memory_commands");
    let s = scene.display().to_string();
    let out = dir.join("out.exr").display().to_string();
    let prep = dir.join("p.bin").display().to_string();
    let sweep = dir.join("sweep").display().to_string();
    for (what, cmd, largest) in [
        (
            "prepare",
            vec![
                "prepare",
                &s,
                "--out",
                &prep,
                "--vpls",
                "50000000",
                "--light-tree",
            ],
            "light trees",
        ),
        (
            "sweep",
            vec!["sweep", &s, "--out", &sweep, "--vpls", "50000000"],
            "light tree",
        ),
    ] {
        let res = run_bounded(
            manylight().env("MANYLIGHT_MEMORY_LIMIT", GIB).args(&cmd),
            30,
        );
        refused(
            what,
            &res,
            &[
                "scene.toml",
                "would need about",
                &format!("largest first: {largest}"),
            ],
        );
    }
    let res = run_bounded(
        Command::new(env!("CARGO_BIN_EXE_pathtrace"))
            .env("MANYLIGHT_MEMORY_LIMIT", GIB)
            .args([
                &s, "--out", &out, "--width", "65536", "--height", "65536", "--spp", "1",
            ]),
        30,
    );
    refused("pathtrace", &res, &["scene.toml", "largest first: images"]);
    // Images are estimated from their headers.
    manylight()
        .args(["render", "-q", &s, "--out", &out])
        .run_ok();
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "1000")
            .args(["diff", &out, &out]),
        30,
    );
    refused(
        "diff",
        &res,
        &[
            "out.exr",
            "this comparison would need about",
            "image out.exr",
        ],
    );
    // A mesh is sized from its file before it is parsed.
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "1000")
            .args(["info", &s]),
        30,
    );
    refused(
        "info",
        &res,
        &[
            "CornellBox-Original.obj",
            "largest first: mesh CornellBox-Original.obj",
        ],
    );
    assert!(!Path::new(&prep).exists());
}

#[test]
fn inputs_that_are_not_regular_files_are_refused() {
    let (dir, scene) = cornell_scene("limits_not_regular");
    let s = scene.display().to_string();
    let out = dir.join("out.exr").display().to_string();
    let fifo = dir.join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    let f = fifo.display().to_string();
    let d = dir.display().to_string();
    manylight()
        .args(["render", "-q", &s, "--out", &out])
        .run_ok();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["render", &s, "--out", &out, "--load-vpls", "/dev/zero"],
            "/dev/zero",
        ),
        (
            vec!["render", &s, "--out", &out, "--load-prep", "/dev/zero"],
            "/dev/zero",
        ),
        (vec!["render", &s, "--out", &out, "--load-vpls", &f], &f),
        (vec!["info", "/dev/zero"], "/dev/zero"),
        (vec!["info", &f], &f),
        (vec!["info", &d], &d),
        (vec!["render", &f, "--out", &out], &f),
        (vec!["diff", "/dev/zero", &out], "/dev/zero"),
        (vec!["diff", &out, &f], &f),
    ];
    for (args, path) in cases {
        let res = run_bounded(manylight().args(&args), 30);
        refused(
            &args.join(" "),
            &res,
            &[&format!("{path}: not a regular file")],
        );
    }
    // A mesh and an MTL library that are FIFOs: named as the scene and the OBJ wrote them.
    let scene2 = scene_with(&dir, "[[mesh]]\nfile = \"fifo\"\n");
    let res = run_bounded(manylight().arg("info").arg(&scene2), 30);
    refused(
        "obj fifo",
        &res,
        &["scene.toml:", "mesh file \"fifo\": not a regular file"],
    );
    std::fs::remove_file(dir.join("CornellBox-Original.mtl")).expect("rm");
    let made = Command::new("mkfifo")
        .arg(dir.join("CornellBox-Original.mtl"))
        .status();
    assert!(made.expect("mkfifo").success());
    let res = run_bounded(manylight().args(["info", &s]), 30);
    refused(
        "mtl fifo",
        &res,
        &[
            "CornellBox-Original.obj:",
            "mtllib \"CornellBox-Original.mtl\": not a regular file",
        ],
    );
}

#[test]
fn environment_map_is_sized_from_its_header() {
    let dir = scratch("limits_env_memory");
    cornell_obj(&dir);
    let mut env = manylight::film::Film::new(64, 32);
    env.pixels.fill(glam::Vec3::splat(0.5));
    manylight::film::write_exr(&dir.join("sky.exr"), &env, &[]).expect("write env");
    let scene = scene_with(
        &dir,
        "[[light]]\ntype = \"environment\"\nfile = \"sky.exr\"\n",
    );
    // 64×32 texels of 20 B kept (texels and sampling tables) is 40 KiB.
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "20000")
            .arg("info")
            .arg(&scene),
        30,
    );
    refused(
        "env",
        &res,
        &["sky.exr", "largest first: environment map sky.exr 40.0 KiB"],
    );
}

/// A pbrt file's text and its parameter lists are checked against memory before they are
/// read: a file of 1.8 MB whose one triangle comes with 300 000 unused vertices (7.2 MB of
/// numbers once read) is refused under a 4 MB budget, and one larger than the budget is
/// refused before it is read.
#[test]
fn pbrt_text_and_tokens_are_checked_before_they_are_read() {
    let dir = scratch("limits_pbrt_tokens");
    let mut text = String::from(
        "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n\
         Shape \"trianglemesh\" \"integer indices\" [0 1 2] \"point3 P\" [\n",
    );
    for _ in 0..300_000 / 4 {
        text.push_str("0 1 0 1 0 0 0 0 1 1 1 1\n");
    }
    text.push_str("]\n");
    let scene = dir.join("tokens.pbrt");
    std::fs::write(&scene, &text).expect("write");
    assert!(text.len() < 2 << 20, "{} bytes", text.len());
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "4000000")
            .arg("info")
            .arg(&scene),
        30,
    );
    refused(
        "tokens",
        &res,
        &[
            "tokens.pbrt",
            "would need about",
            "largest first: parameter values up to \"point3 P\"",
        ],
    );
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "1000000")
            .arg("info")
            .arg(&scene),
        30,
    );
    refused(
        "text",
        &res,
        &["tokens.pbrt", "largest first: pbrt file tokens.pbrt"],
    );
    // With room for it, the same file loads.
    let res = run_bounded(
        manylight()
            .env("MANYLIGHT_MEMORY_LIMIT", "100000000")
            .arg("info")
            .arg(&scene),
        30,
    );
    assert_eq!(
        res.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
}

/// Shapes are checked against memory as they are added, before what they take is
/// allocated: 20 000 spheres (one shared tessellation, 8 GiB of triangles once placed)
/// and 3 000 000 instances of an object are refused under a 200 MB budget at the
/// statement that exceeds it, within an address space of 1 GB and 500 MB (the process
/// would abort on allocation if the shapes were allocated first).
#[test]
fn pbrt_shapes_and_instances_are_checked_before_they_are_allocated() {
    let dir = scratch("limits_pbrt_shapes");
    let head = "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n";
    let spheres = format!(
        "{head}{}",
        "Shape \"sphere\" \"float radius\" 0.5\n".repeat(20_000)
    );
    let instances = format!(
        "{head}ObjectBegin \"a\"\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \
         \"integer indices\" [0 1 2]\nObjectEnd\n{}",
        "ObjectInstance \"a\"\n".repeat(3_000_000)
    );
    for (name, text, kib) in [
        ("spheres.pbrt", spheres, 1_000_000),
        ("instances.pbrt", instances, 500_000),
    ] {
        let scene = dir.join(name);
        std::fs::write(&scene, text).expect("write");
        let res = run_bounded(
            Command::new("sh")
                .arg("-c")
                .arg(format!("ulimit -v {kib} && exec \"$0\" info \"$1\""))
                .arg(env!("CARGO_BIN_EXE_manylight"))
                .arg(&scene)
                .env("MANYLIGHT_MEMORY_LIMIT", "200000000"),
            30,
        );
        refused(
            name,
            &res,
            &[name, "shapes and the geometry they will place"],
        );
    }
}
