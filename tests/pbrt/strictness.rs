//! What pbrt-v4 refuses is refused here too, at its file and line, and what `--lenient`
//! turns into warnings.

use super::*;

/// Loads `text` as `dir/scene.pbrt` with `--lenient`.
pub(super) fn load_lenient(dir: &Path, text: &str) -> manylight::util::error::Result<Scene> {
    let ov = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    Scene::load(&write(dir, "scene.pbrt", text), &ov)
}

/// The error of loading `text` as `dir/scene.pbrt`, which must fail.
pub(super) fn load_err(dir: &Path, text: &str) -> String {
    match load_in(dir, text) {
        Ok(_) => panic!("loaded: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
pub(super) fn lenient_turns_unknown_statements_and_parameters_into_warnings() {
    let dir = scratch("pbrt_unknown");
    let s = load_lenient(
        &dir,
        &format!(
            "{CAM}PixelFilter \"gaussian\"\nWorldBegin\nFrobnicate 1 2 \"x\"\n\
             Shape \"sphere\" \"float radius\" 1\n  \"float bogus\" 3\n\
             Shape \"blob\"\n"
        ),
    )
    .expect("scene");
    assert!(
        has_warning(&s, "scene.pbrt:5: PixelFilter"),
        "{:?}",
        s.warnings
    );
    assert!(has_warning(
        &s,
        "scene.pbrt:7: unknown directive \"Frobnicate\""
    ));
    assert!(has_warning(
        &s,
        "scene.pbrt:9: shape \"sphere\": unknown parameter \"float bogus\""
    ));
    assert!(has_warning(&s, "scene.pbrt:10: shape \"blob\" unsupported"));
    // `--strict` and `--lenient` contradict each other.
    let out = manylight()
        .args(["info", "--strict", "--lenient"])
        .arg(dir.join("scene.pbrt"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
}

#[test]
pub(super) fn misspelt_directive_is_an_error_naming_file_and_line() {
    let dir = scratch("pbrt_misspelt_directive");
    let path = write(
        &dir,
        "scene.pbrt",
        &format!("{CAM}WorldBegin\n{TRI}Shpe \"sphere\" \"float radius\" 1\n"),
    );
    let out = dir.join("x.exr");
    let run = manylight()
        .args(["render", "--vpls", "10"])
        .arg(&path)
        .arg("-o")
        .arg(&out)
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scene.pbrt:7: unknown directive \"Shpe\""),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
pub(super) fn scene_description_outside_the_world_block_is_an_error() {
    let dir = scratch("pbrt_world_block");
    for (statement, name) in [
        (TRI.to_string(), "Shape"),
        ("LightSource \"point\"\n".into(), "LightSource"),
        ("AreaLightSource \"diffuse\"\n".into(), "AreaLightSource"),
        ("Material \"diffuse\"\n".into(), "Material"),
        (
            "MakeNamedMaterial \"m\" \"string type\" \"diffuse\"\n".into(),
            "MakeNamedMaterial",
        ),
        ("NamedMaterial \"m\"\n".into(), "NamedMaterial"),
        (
            "Texture \"t\" \"spectrum\" \"constant\"\n".into(),
            "Texture",
        ),
        ("ObjectInstance \"o\"\n".into(), "ObjectInstance"),
    ] {
        let e = load_err(&dir, &format!("{CAM}{statement}WorldBegin\n{TRI}"));
        assert!(
            e.contains(&format!("scene.pbrt:5: {name} before WorldBegin")),
            "{e}"
        );
        // Without --lenient's help: a rule of the format, not an unknown name.
        let e = load_lenient(&dir, &format!("{CAM}{statement}WorldBegin\n{TRI}"))
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains("before WorldBegin"), "{e}");
    }
    let e = load_err(&dir, CAM);
    assert!(
        e.contains("scene.pbrt: the scene ends before WorldBegin"),
        "{e}"
    );
    let e = load_err(&dir, &format!("{CAM}WorldBegin\nCamera \"perspective\"\n"));
    assert!(e.contains("scene.pbrt:6: Camera after WorldBegin"), "{e}");
}

#[test]
pub(super) fn object_instance_inside_an_object_definition_is_an_error() {
    let dir = scratch("pbrt_nested_instance");
    let e = load_err(
        &dir,
        &format!(
            "{CAM}WorldBegin\nObjectBegin \"a\"\n{TRI}ObjectEnd\n\
             ObjectBegin \"b\"\nObjectInstance \"a\"\nObjectEnd\n"
        ),
    );
    assert!(
        e.contains("scene.pbrt:10: ObjectInstance inside ObjectBegin"),
        "{e}"
    );
}

#[test]
pub(super) fn misspelt_parameter_names_the_parameter_and_the_shape() {
    let dir = scratch("pbrt_misspelt_parameter");
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nShape \"plymesh\" \"string filenam\" \"q.ply\"\n"),
    );
    assert!(
        e.contains("scene.pbrt:6: shape \"plymesh\": unknown parameter \"string filenam\""),
        "{e}"
    );
    assert!(!e.contains("regular file"), "{e}");
    // Shapes, lights, materials and textures alike, on the parameter's own line.
    for (statement, what) in [
        (
            "Shape \"sphere\"\n  \"float radiuss\" 2\n",
            "shape \"sphere\": unknown parameter \"float radiuss\"",
        ),
        (
            "LightSource \"point\"\n  \"rgb i\" [1 1 1]\n",
            "LightSource \"point\": unknown parameter \"rgb i\"",
        ),
        (
            "Material \"diffuse\"\n  \"rgb reflectanse\" [1 1 1]\n",
            "material \"diffuse\": unknown parameter \"rgb reflectanse\"",
        ),
        (
            "Texture \"t\" \"spectrum\" \"constant\"\n  \"rgb valeu\" [1 1 1]\n",
            "texture \"constant\": unknown parameter \"rgb valeu\"",
        ),
        (
            "Shape \"sphere\" \"rgb radius\" [1 1 1]\n",
            "shape \"sphere\": unknown parameter \"rgb radius\"",
        ),
    ] {
        let e = load_err(&dir, &format!("{CAM}WorldBegin\n{statement}"));
        let line = if statement.contains("\n  ") { 7 } else { 6 };
        assert!(e.contains(&format!("scene.pbrt:{line}: {what}")), "{e}");
    }
}

#[test]
pub(super) fn undefined_texture_is_an_error() {
    let dir = scratch("pbrt_undefined_texture");
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nMaterial \"diffuse\" \"texture reflectance\" \"nope\"\n{TRI}"),
    );
    assert!(
        e.contains("scene.pbrt:6: reflectance: texture \"nope\" was never defined"),
        "{e}"
    );
    assert!(!e.contains("Some("), "{e}");
    // pbrt-v4 looks textures up once the scene is read: one defined after its use loads,
    // approximated.
    let s = load_in(
        &dir,
        &format!(
            "{CAM}WorldBegin\nMaterial \"diffuse\" \"texture reflectance\" \"late\"\n{TRI}\
             Texture \"late\" \"spectrum\" \"constant\" \"rgb value\" [1 0 0]\n"
        ),
    )
    .expect("scene");
    assert!(
        has_warning(
            &s,
            "scene.pbrt:6: approximated: reflectance: texture \"late\" used before"
        ),
        "{:?}",
        s.warnings
    );
}

/// pbrt-v4 looks material names up once the scene is read: a `NamedMaterial` before its
/// `MakeNamedMaterial` takes that material; one never made is an error at its first use;
/// a name made twice is an error (a warning with `--lenient`, the last one winning).
#[test]
pub(super) fn named_materials_resolve_after_the_whole_scene_is_read() {
    let dir = scratch("pbrt_named_late");
    let make =
        "MakeNamedMaterial \"red\" \"string type\" \"diffuse\" \"rgb reflectance\" [0.8 0.1 0.1]\n";
    let kd_of = |s: &Scene| {
        assert_eq!(s.indices().len(), 2, "triangles");
        s.shading()
            .iter()
            .map(|t| s.materials()[t.material as usize].kd)
            .collect::<Vec<_>>()
    };
    let before = load_in(
        &dir,
        &format!("{CAM}WorldBegin\n{make}NamedMaterial \"red\"\n{TRI}{TRI}"),
    )
    .expect("made first");
    let after = load_in(
        &dir,
        &format!("{CAM}WorldBegin\nNamedMaterial \"red\"\n{TRI}{make}{TRI}"),
    )
    .expect("made after its use");
    assert_eq!(kd_of(&before), kd_of(&after));
    assert!(
        close(kd_of(&after)[0], Vec3::new(0.8, 0.1, 0.1)),
        "{:?}",
        kd_of(&after)
    );
    // Made `interface` after its use: the shapes are dropped, as pbrt renders none.
    let interface = "MakeNamedMaterial \"red\" \"string type\" \"interface\"\n";
    let s = load_in(
        &dir,
        &format!("{CAM}WorldBegin\nNamedMaterial \"red\"\n{TRI}{interface}"),
    );
    assert_eq!(s.expect("interface").indices().len(), 0);
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nNamedMaterial \"nope\"\n{TRI}"),
    );
    assert!(
        e.contains("scene.pbrt:6: NamedMaterial \"nope\" was never made"),
        "{e}"
    );
    let twice = format!("{CAM}WorldBegin\n{make}{make}NamedMaterial \"red\"\n{TRI}");
    let e = load_err(&dir, &twice);
    assert!(
        e.contains("scene.pbrt:7: named material \"red\" redefined"),
        "{e}"
    );
    let s = load_lenient(&dir, &twice).expect("lenient");
    assert!(has_warning(&s, "redefined"), "{:?}", s.warnings);
}

#[test]
pub(super) fn byte_order_marks_are_skipped() {
    let dir = scratch("pbrt_bom");
    write(&dir, "geometry.pbrt", &format!("\u{feff}{TRI}"));
    let s = load_in(
        &dir,
        &format!("\u{feff}{CAM}WorldBegin\nInclude \"geometry.pbrt\"\n"),
    )
    .expect("scene");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.indices().len(), 1);
    assert!(close(s.camera.position, Vec3::new(0.0, 0.0, 10.0)));
}

#[test]
pub(super) fn including_a_text_file_is_refused_with_a_short_escaped_excerpt() {
    let dir = scratch("pbrt_include_text");
    let secret = format!(
        "confidential\x1b[2J{} and more\nsecond private line\nthird\nfourth\n",
        "x".repeat(500)
    );
    write(&dir, "notes.txt", &secret);
    let path = write(
        &dir,
        "scene.pbrt",
        &format!("{CAM}WorldBegin\nInclude \"notes.txt\"\n"),
    );
    for lenient in [false, true] {
        let mut cmd = manylight();
        cmd.arg("info").arg(&path);
        if lenient {
            cmd.arg("--lenient");
        }
        let out = cmd.output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{err}");
        assert!(lines[0].contains("notes.txt:"), "{err}");
        assert!(!err.contains('\x1b'), "{err}");
        assert!(!err.contains(&"x".repeat(60)), "{err}");
        assert!(!err.contains("private"), "{err}");
        assert!(lines[0].len() < 400, "{err}");
    }
}

#[test]
pub(super) fn truncated_ply_names_the_scene_statement_and_the_ply() {
    let dir = scratch("pbrt_truncated_ply");
    std::fs::write(
        dir.join("cut.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
          property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
          0 0 0\n1 0 0\n",
    )
    .expect("ply");
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nShape \"plymesh\" \"string filename\" \"cut.ply\"\n"),
    );
    assert!(
        e.contains("scene.pbrt:6: mesh: ") && e.contains("cut.ply:"),
        "{e}"
    );
    // The Mitsuba importer's PLY shapes, read now (flipped) or after parsing.
    for extra in ["<boolean name=\"flip_normals\" value=\"true\"/>", ""] {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n\
             <shape type=\"ply\">\n<string name=\"filename\" value=\"cut.ply\"/>{extra}</shape>\n</scene>\n"
        );
        let e = load_as(&dir, "scene.xml", &xml)
            .err()
            .expect("refused")
            .to_string();
        assert!(
            e.contains("scene.xml:3: mesh: ") && e.contains("cut.ply:"),
            "{e}"
        );
    }
}

#[test]
pub(super) fn malformed_scenes_exit_2_naming_file_and_line() {
    let dir = scratch("pbrt_malformed");
    for (text, line) in [
        (format!("{CAM}WorldBegin\nNamedMaterial \"never\"\n"), 6),
        (format!("{CAM}WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 9]\n"), 6),
        (format!("{CAM}WorldBegin\nAttributeEnd\n"), 6),
        (format!("{CAM}WorldBegin\n\"float x\" 1\n"), 6),
        (format!("{CAM}WorldBegin\nShape \"sphere\" \"float radius\" [ 1\n"), 6),
    ] {
        let path = write(&dir, "bad.pbrt", &text);
        let out = manylight().arg("info").arg(&path).output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("bad.pbrt:{line}")), "{text}\n{err}");
    }
}

#[test]
pub(super) fn includes_are_relative_to_the_including_file() {
    let dir = scratch("pbrt_include");
    write(&dir, "parts/geometry.pbrt", "Include \"more.pbrt\"\n");
    write(&dir, "parts/more.pbrt", TRI);
    let s = load_in(
        &dir,
        &format!("{CAM}WorldBegin\nInclude \"parts/geometry.pbrt\"\n"),
    )
    .expect("scene");
    assert_eq!(s.indices().len(), 1);
    assert!(s.inputs().iter().any(|p| p.ends_with("parts/more.pbrt")));
}
