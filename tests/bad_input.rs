//! Bad input of every kind the renderer reads: one error line naming the file, exit code
//! 2, no panic and no output (the checks live in `cli::expect_input_error_with`).

use crate::common::RunOk;
use crate::common::{cornell_obj, expect_input_error_with, manylight, scratch, CAMERA};
use std::path::Path;

fn scene_text() -> String {
    format!("{CAMERA}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 50\n")
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).expect("write");
}

fn append(dir: &Path, name: &str, text: &str) {
    let mut s = std::fs::read_to_string(dir.join(name)).expect("read");
    s.push_str(text);
    write(dir, name, &s);
}

#[test]
fn malformed_mtl_names_the_mtl_file() {
    expect_input_error_with(
        "malformed_mtl",
        &|d| write(d, "CornellBox-Original.mtl", "newmtl a\nKd 0.5 zz\n"),
        &scene_text(),
        "CornellBox-Original.mtl",
        None,
        &[],
    );
}

#[test]
fn missing_mtl_is_reported() {
    expect_input_error_with(
        "missing_mtl",
        &|d| std::fs::remove_file(d.join("CornellBox-Original.mtl")).expect("rm"),
        &scene_text(),
        "CornellBox-Original.mtl",
        None,
        &[],
    );
}

#[test]
fn missing_texture_names_the_mtl_and_the_texture() {
    expect_input_error_with(
        "missing_texture",
        &|d| append(d, "CornellBox-Original.mtl", "map_Kd no_such_texture.png\n"),
        &scene_text(),
        "no_such_texture.png",
        None,
        &[],
    );
}

#[test]
fn corrupt_texture_is_reported() {
    expect_input_error_with(
        "corrupt_texture",
        &|d| {
            write(d, "tex.png", "\u{89}PNG not really");
            append(d, "CornellBox-Original.mtl", "map_Kd tex.png\n");
        },
        &scene_text(),
        "tex.png",
        None,
        &[],
    );
}

#[test]
fn non_finite_material_value_is_reported() {
    expect_input_error_with(
        "nonfinite_mtl",
        &|d| append(d, "CornellBox-Original.mtl", "newmtl x\nKd nan 1 1\n"),
        &scene_text(),
        "CornellBox-Original.mtl",
        None,
        &[],
    );
}

#[test]
fn truncated_and_malformed_obj_are_reported() {
    // A vertex cut short, as a truncated download ends.
    expect_input_error_with(
        "truncated_obj",
        &|d| write(d, "CornellBox-Original.obj", "v 0 0 0\nv 1 0 0\nv 0 1"),
        &scene_text(),
        "CornellBox-Original.obj",
        None,
        &[],
    );
    // A face pointing past the vertices.
    expect_input_error_with(
        "bad_face_obj",
        &|d| {
            write(
                d,
                "CornellBox-Original.obj",
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
            )
        },
        &scene_text(),
        "CornellBox-Original.obj",
        None,
        &[],
    );
}

#[test]
fn non_finite_and_absurd_scene_values_are_reported_with_their_line() {
    let base = scene_text();
    for (test, from, to, line) in [
        ("nan_fov", "fov_y = 19.5", "fov_y = nan", 5),
        (
            "inf_position",
            "position = [0.0, 1.0, 6.8]",
            "position = [0.0, inf, 6.8]",
            2,
        ),
        ("zero_width", "width = 16", "width = 0", 6),
        ("huge_height", "height = 16", "height = 1000000000", 7),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{test}: substitution");
        expect_input_error_with(test, &|_| {}, &text, "scene.toml", Some(line), &[]);
    }
}

#[test]
fn truncated_vpl_file_is_reported() {
    let dir = scratch("truncated_vpl_src");
    cornell_obj(&dir);
    write(&dir, "scene.toml", &scene_text());
    let vpl = dir.join("full.vpl");
    manylight()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .args(["--out", dir.join("a.exr").to_str().expect("utf-8")])
        .args(["--save-vpls", vpl.to_str().expect("utf-8")])
        .run_ok();
    let bytes = std::fs::read(&vpl).expect("vpl");
    let cut = vpl.with_file_name("cut.vpl");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let arg = cut.to_str().expect("utf-8").to_string();
    expect_input_error_with(
        "truncated_vpl",
        &|_| {},
        &scene_text(),
        "cut.vpl",
        None,
        &["--load-vpls", &arg],
    );
}

/// Requests that cannot fit in memory are refused before allocating, saying how much they
/// would need (the limit is fixed through `MANYLIGHT_MEMORY_LIMIT` so the test does not
/// depend on the machine).
#[test]
fn absurd_vpl_count_is_refused_before_allocating() {
    let dir = scratch("absurd_vpls");
    cornell_obj(&dir);
    write(&dir, "scene.toml", &scene_text());
    let out = dir.join("out.exr");
    let t = std::time::Instant::now();
    let res = manylight()
        .env("MANYLIGHT_MEMORY_LIMIT", (1u64 << 30).to_string())
        .arg("render")
        .arg(dir.join("scene.toml"))
        .args(["--vpls", "100000000", "--method", "lightcuts"])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("would need about") && stderr.contains("GiB"),
        "{stderr}"
    );
    assert!(stderr.contains("scene.toml"), "{stderr}");
    assert!(t.elapsed().as_secs() < 10, "refused only after working");
    assert!(!out.exists());
}

#[test]
fn unwritable_output_is_refused_before_rendering() {
    let dir = scratch("unwritable_out");
    cornell_obj(&dir);
    write(&dir, "scene.toml", &scene_text());
    write(&dir, "a_file", "not a directory");
    for out in [dir.join("a_file/out.exr"), dir.clone()] {
        let res = manylight()
            .arg("render")
            .arg(dir.join("scene.toml"))
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains("directory"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("a_file")).expect("read"),
        "not a directory"
    );
}

#[test]
fn truncated_exr_is_reported_by_diff() {
    let dir = scratch("truncated_exr");
    cornell_obj(&dir);
    write(&dir, "scene.toml", &scene_text());
    let good = dir.join("good.exr");
    let res = manylight()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .arg("--out")
        .arg(&good)
        .output()
        .expect("run");
    assert!(res.status.success());
    let bytes = std::fs::read(&good).expect("exr");
    let bad = dir.join("bad.exr");
    std::fs::write(&bad, &bytes[..bytes.len() / 2]).expect("write");
    let res = manylight()
        .arg("diff")
        .arg(&bad)
        .arg(&good)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.exr"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

/// A long render interrupted with SIGINT leaves an existing output untouched and no
/// temporary files (outputs are written to a temporary file and renamed at the end).
#[test]
fn interrupted_render_loses_nothing() {
    let dir = scratch("sigint");
    cornell_obj(&dir);
    write(&dir, "scene.toml", &scene_text());
    let out = dir.join("out.exr");
    std::fs::write(&out, b"an earlier render").expect("write");
    // Big enough to take many seconds: 256² pixels × 200k VPLs by brute force.
    let mut child = manylight()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .args([
            "--width",
            "256",
            "--height",
            "256",
            "--vpls",
            "200000",
            "--threads",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .arg("--png")
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let status = child.wait().expect("wait");
    assert!(!status.success(), "the render finished before the signal");
    assert_eq!(std::fs::read(&out).expect("read"), b"an earlier render");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains("tmp") && !n.ends_with(".png")),
        "left behind: {names:?}"
    );
}

/// A VPL file whose header and length agree but whose values make no sense: a zero
/// normal (its cluster cone would be NaN) and a negative intensity are refused.
#[test]
fn vpl_file_with_invalid_values_is_refused() {
    let record = |normal: [f32; 3], intensity: f32| {
        let mut b = b"MLVPL\0\0\x01".to_vec();
        for n in [1u64, 0, 1, 0] {
            b.extend(n.to_le_bytes());
        }
        for v in [0.0, 1.0, 0.0]
            .into_iter()
            .chain(normal)
            .chain([intensity; 3])
        {
            b.extend(f32::to_le_bytes(v));
        }
        b
    };
    for (test, bytes) in [
        ("vpl_zero_normal", record([0.0; 3], 1.0)),
        ("vpl_negative", record([0.0, 1.0, 0.0], -1.0)),
    ] {
        let dir = scratch(&format!("{test}_src"));
        let path = dir.join("bad.vpl");
        std::fs::write(&path, bytes).expect("write");
        let arg = path.to_str().expect("utf-8").to_string();
        expect_input_error_with(
            test,
            &|_| {},
            &scene_text(),
            "bad.vpl",
            None,
            &["--load-vpls", &arg],
        );
    }
}

/// An unknown key inside an array-of-tables entry (`[[light]]`, `[[mesh]]`, `[[medium]]`,
/// `[mesh.motion]`) is reported at the key's own line, not at the table's header.
#[test]
fn unknown_key_in_a_table_array_names_its_own_line() {
    use manylight::scene::{Overrides, Scene};
    let dir = scratch("unknown_key_lines");
    cornell_obj(&dir);
    let scene = dir.join("scene.toml");
    let mesh = "[[mesh]]\nfile = \"CornellBox-Original.obj\"\n";
    let light = "[[light]]\ntype = \"point\"\nposition = [0.0, 1.5, 0.0]\n";
    // The camera takes lines 1-7; each case's unknown key sits at `line`.
    let cases = [
        (format!("{CAMERA}{mesh}{light}intensity = [1.0, 1.0, 1.0]\ncolour = 3\n"), "colour", 14),
        (format!("{CAMERA}{light}intensity = [1.0, 1.0, 1.0]\n\n[[light]]\ntype = \"spot\"\nposition = [0.0, 1.5, 0.0]\ndirection = [0.0, -1.0, 0.0]\n  \"wattage\" = 3\nintensity = [1.0, 1.0, 1.0]\n"), "wattage", 17),
        (format!("{CAMERA}{mesh}scale = 2.0\nrotate = 3\n"), "rotate", 11),
        (format!("{CAMERA}[[medium]]\nsigma_a = 0.1\nsigma_s = 0.1\ndensity = 1\n"), "density", 11),
        (format!("{CAMERA}shutter = [0.0, 1.0]\n{mesh}[mesh.motion]\ntranslate = [0.0, 0.0, 1.0]\nspeed = 3\n"), "speed", 13),
    ];
    for (text, key, line) in cases {
        let err = match Scene::load_str(&scene, text.clone(), &Overrides::default()) {
            Ok(_) => panic!("{key}: accepted:\n{text}"),
            Err(e) => e.to_string(),
        };
        assert!(
            err.contains(&format!("scene.toml:{line}:")) && err.contains(key),
            "{key}: expected line {line}: {err}\n{text}"
        );
    }
}

/// The error of loading `scene.toml` of `text` in `dir`, which must fail.
fn load_error(dir: &Path, text: &str) -> String {
    write(dir, "scene.toml", text);
    manylight::scene::Scene::load(&dir.join("scene.toml"), &Default::default())
        .map(|_| ())
        .expect_err("refused")
        .to_string()
}

fn mesh_scene(file: &str) -> String {
    format!("{CAMERA}[[mesh]]\nfile = \"{file}\"\n[vpl]\ncount = 50\n")
}

#[test]
fn mesh_and_mtllib_paths_that_are_not_files_are_named_as_written() {
    expect_input_error_with(
        "mesh_is_a_directory",
        &|_| {},
        &mesh_scene("."),
        "scene.toml",
        Some(9),
        &[],
    );
    let dir = scratch("mesh_paths_as_written");
    cornell_obj(&dir);
    let e = load_error(&dir, &mesh_scene("."));
    assert!(
        e.ends_with("scene.toml:9: mesh file \".\": not a regular file"),
        "{e}"
    );
    let e = load_error(&dir, &mesh_scene("gone.obj"));
    assert!(
        e.ends_with("scene.toml:9: mesh file \"gone.obj\": not found"),
        "{e}"
    );
    // An `mtllib` naming a directory: the OBJ and its line, the library as written.
    std::fs::create_dir_all(dir.join("lib")).expect("dir");
    write(
        &dir,
        "m.obj",
        "# a triangle\nmtllib lib\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let e = load_error(&dir, &mesh_scene("m.obj"));
    assert!(
        e.ends_with("m.obj:2: mtllib \"lib\": not a regular file"),
        "{e}"
    );
    write(
        &dir,
        "m.obj",
        "mtllib none.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let e = load_error(&dir, &mesh_scene("m.obj"));
    assert!(
        e.contains("m.obj:1: mtllib \"none.mtl\": cannot read") && !e.contains("Some("),
        "{e}"
    );
}

#[test]
fn mesh_files_that_are_not_obj_are_refused_and_faceless_obj_warned() {
    let dir = scratch("mesh_not_obj");
    cornell_obj(&dir);
    // The scene itself, empty text and prose: not OBJ files.
    write(&dir, "empty.obj", "");
    write(&dir, "prose.obj", "This is not\na mesh.\n# nor is this\n");
    for file in ["scene.toml", "empty.obj", "prose.obj"] {
        let e = load_error(&dir, &mesh_scene(file));
        assert!(
            e.contains(&format!(
                "scene.toml:9: mesh file \"{file}\": not an OBJ file"
            )),
            "{e}"
        );
    }
    // What is wrong inside an OBJ names the scene line that loads it, then the OBJ.
    write(&dir, "nan.obj", "v 0 0 0\nv 1 0 0\nv 0 1 nan\nf 1 2 3\n");
    write(&dir, "index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    for (file, what) in [
        ("nan.obj", "must be finite"),
        ("index.obj", "out of bounds"),
    ] {
        let e = load_error(&dir, &mesh_scene(file));
        assert!(
            e.contains(&format!("scene.toml:9: mesh file \"{file}\": "))
                && e.matches(file).count() == 2
                && e.contains(what),
            "{e}"
        );
        let xml = format!(
            "<scene version=\"3.0.0\">\n<shape type=\"obj\">\n\
             <string name=\"filename\" value=\"{file}\"/>\n</shape>\n</scene>\n"
        );
        write(&dir, "scene.xml", &xml);
        let e = manylight::scene::Scene::load(&dir.join("scene.xml"), &Default::default())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains(&format!(
                "scene.xml:2: shape \"obj\": mesh file \"{file}\": "
            )) && e.matches(file).count() == 2
                && e.contains(what),
            "{e}"
        );
    }
    // A real OBJ with vertices and a line but no face: loaded, with a warning.
    write(&dir, "wire.obj", "o wire\nv 0 0 0\nv 1 0 0\nl 1 2\n");
    write(&dir, "scene.toml", &mesh_scene("wire.obj"));
    let s = manylight::scene::Scene::load(&dir.join("scene.toml"), &Default::default())
        .expect("a faceless OBJ loads");
    assert!(s.indices().is_empty());
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("scene.toml:9: mesh file \"wire.obj\" has no faces")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn pbrt_image_textures_are_bounded_after_scale_at_load() {
    let dir = scratch("pbrt_texel_bounds");
    let head = "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\n\
                Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8\nWorldBegin\n";
    let quad = "Shape \"trianglemesh\" \"point3 P\" [-1 -1 0 1 -1 0 1 1 0 -1 1 0] \
                \"integer indices\" [0 1 2 0 2 3] \"point2 uv\" [0 0 1 0 1 1 0 1]\n";
    let scene = |tex: &str| {
        format!(
            "{head}Texture \"t\" \"spectrum\" \"imagemap\" {tex}\n\
             Material \"diffuse\" \"texture reflectance\" \"t\"\n{quad}"
        )
    };
    let good = [0.5f32; 3];
    let pfm = crate::mitsuba::checks::pfm_bytes;
    std::fs::write(dir.join("ok.pfm"), pfm(2, &[good; 4])).expect("pfm");
    std::fs::write(dir.join("big.pfm"), pfm(2, &[good, good, [1e30; 3], good])).expect("pfm");
    std::fs::write(dir.join("inf.pfm"), pfm(1, &[[f32::INFINITY, 0.0, 0.0]])).expect("pfm");
    std::fs::write(dir.join("two.pfm"), pfm(2, &[[2.0, 0.5, 0.5]; 4])).expect("pfm");
    let load = |text: &str| {
        std::fs::write(dir.join("scene.pbrt"), text).expect("write");
        manylight::scene::Scene::load(&dir.join("scene.pbrt"), &Default::default())
    };
    for (tex, file, texel) in [
        ("\"string filename\" \"big.pfm\"", "big.pfm", "texel (0, 1)"),
        ("\"string filename\" \"inf.pfm\"", "inf.pfm", "texel (0, 0)"),
        (
            "\"string filename\" \"ok.pfm\" \"float scale\" [1e30]",
            "ok.pfm",
            "times scale 1e30",
        ),
    ] {
        let e = load(&scene(tex)).map(|_| ()).expect_err(tex).to_string();
        assert!(
            e.contains("scene.pbrt:5:") && e.contains(file) && e.contains(texel),
            "{e}"
        );
    }
    // Within bounds but above 1: clamped to 1 as a reflectance, as constants are.
    let s = load(&scene("\"string filename\" \"two.pfm\"")).expect("in bounds");
    let id = s.materials()[s.shading()[0].material as usize]
        .kd_texture
        .expect("texture");
    let max = s.textures()[id as usize]
        .texels
        .iter()
        .map(|t| t.max_element())
        .fold(0.0, f32::max);
    assert_eq!(max, 1.0);
}

/// A camera that cannot look anywhere names the line of its target.
#[test]
fn degenerate_camera_names_its_line() {
    let scene = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 6.8]\nfov_y = 19.5\n\
                 width = 8\nheight = 8\n[[mesh]]\nfile = \"CornellBox-Original.obj\"\n";
    crate::common::expect_input_error("camera_degenerate", scene, "scene.toml", Some(3), &[]);
}

/// An OBJ that starts with a UTF-8 byte-order mark loads like one without it.
#[test]
fn obj_byte_order_mark_is_skipped() {
    let dir = scratch("obj_bom");
    write(
        &dir,
        "bom.obj",
        "\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    write(&dir, "scene.toml", &mesh_scene("bom.obj"));
    let s = manylight::scene::Scene::load(&dir.join("scene.toml"), &Default::default())
        .expect("an OBJ with a BOM loads");
    assert_eq!(s.indices().len(), 1);
}
