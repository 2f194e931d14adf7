//! The Mitsuba importer's warnings and errors: unknown elements and properties, ids, files,
//! texel bounds; and renders of imported scenes.

use super::*;

#[test]
pub(super) fn unknown_elements_and_properties_warn_with_file_and_line() {
    let body =
        "<shape type=\"rectangle\">\n<float name=\"wobble\" value=\"1\"/>\n</shape>\n<teapot/>\n\
                <shape type=\"serialized\"/>\n<emitter type=\"sky\"/>";
    let s = load("mitsuba_unknown", &scene(body));
    assert!(
        has_warning(
            &s,
            "scene.xml:7: shape \"rectangle\": unknown or unused property \"wobble\""
        ),
        "{:?}",
        s.warnings
    );
    assert!(
        has_warning(&s, "scene.xml:9: unknown element <teapot>"),
        "{:?}",
        s.warnings
    );
    assert!(
        has_warning(&s, "scene.xml:10") && has_warning(&s, "scene.xml:11"),
        "{:?}",
        s.warnings
    );
}

#[test]
pub(super) fn malformed_scenes_exit_2_naming_file_and_line() {
    let dir = scratch("mitsuba_malformed");
    for (text, line) in [
        (scene("<shape type=\"rectangle\">"), 7),
        (scene("<shape>\n</shape>"), 6),
        (scene("<shape type=\"sphere\"><float name=\"radius\" value=\"big\"/></shape>"), 6),
        (scene("<shape type=\"rectangle\"><transform name=\"to_world\"><matrix value=\"1 2\"/></transform></shape>"), 6),
        (scene("<shape type=\"rectangle\"><transform name=\"to_world\"><skew/></transform></shape>"), 6),
        (scene("<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"100\"/></emitter>"), 6),
        (scene("<integrator type=\"path\"><integer name=\"max_depth\" value=\"-7\"/></integrator>"), 6),
        ("<notascene/>".to_string(), 1),
    ] {
        let path = write(&dir, "bad.xml", &text);
        let out = manylight().arg("info").arg(&path).output().expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("bad.xml:{line}")), "{text}\n{err}");
    }
}

#[test]
pub(super) fn bundled_mitsuba_cornell_box_matches_its_obj_twin() {
    let ov = Overrides::default();
    let m = Scene::load(&repo().join("scenes/cornell_mitsuba/scene.xml"), &ov).expect("xml");
    let o = Scene::load(&repo().join("scenes/cornell_bitterli/scene.toml"), &ov).expect("obj");
    assert!((m.area_power() - o.area_power()).abs().max_element() < 1e-4);
    assert!(m.emitters().iter().all(|e| close(e.normal, -Vec3::Y)));
    let (mc, oc) = (&m.camera, &o.camera);
    assert!(close(mc.position, oc.position) && (mc.fov_y - oc.fov_y).abs() < 1e-5);
    assert_eq!((mc.width, mc.height, m.spp), (oc.width, oc.height, 4));
    assert_eq!(m.vpl.max_bounces, o.vpl.max_bounces);
    // Same view: the red wall (x = −1) is to the left in both.
    let dir = mc.ray(0.5, 128.0).dir;
    assert!(dir.x < 0.0 && (dir - oc.ray(0.5, 128.0).dir).length() < 1e-5);
    assert!(
        m.bounds().min.abs_diff_eq(o.bounds().min, 1e-5)
            && m.bounds().max.abs_diff_eq(o.bounds().max, 1e-5)
    );
    // The same surfaces: equal total area per reflectance.
    let area = |s: &Scene, kd: Vec3| -> f32 {
        s.indices()
            .iter()
            .zip(s.shading())
            .filter(|(_, sh)| close(s.materials()[sh.material as usize].kd, kd))
            .map(|(t, _)| {
                let [a, b, c] = t.map(|i| s.positions()[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    // (The white blocks differ: the PLY ones have no bottom faces.)
    for kd in [Vec3::new(0.63, 0.065, 0.05), Vec3::new(0.14, 0.45, 0.091)] {
        assert!(
            (area(&m, kd) - area(&o, kd)).abs() < 1e-3,
            "{kd}: {} vs {}",
            area(&m, kd),
            area(&o, kd)
        );
    }
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}

/// A little-endian RGB PFM of `texels` (`w` per row, the first row at the top).
pub(crate) fn pfm_bytes(w: usize, texels: &[[f32; 3]]) -> Vec<u8> {
    let h = texels.len() / w;
    let mut b = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for row in texels.chunks(w).rev() {
        for t in row {
            for c in t {
                b.extend(c.to_le_bytes());
            }
        }
    }
    b
}

/// The error of loading `text` as `dir/scene.xml`, which must fail.
pub(super) fn load_err(dir: &Path, text: &str) -> String {
    load_in(dir, text)
        .map(|_| ())
        .expect_err("refused")
        .to_string()
}

#[test]
pub(super) fn duplicate_ids_are_errors_naming_both_places() {
    let dir = scratch("mitsuba_duplicate_ids");
    let red = r#"<bsdf type="diffuse" id="a"><rgb name="reflectance" value="1 0 0"/></bsdf>"#;
    let e = load_err(
        &dir,
        &scene(&format!(
            "{red}\n<bsdf type=\"diffuse\" id=\"a\"/>\n<shape type=\"rectangle\"><ref id=\"a\"/></shape>"
        )),
    );
    assert!(
        e.contains("scene.xml:7:") && e.contains("\"a\"") && e.contains("line 6"),
        "{e}"
    );
    // Ids of different kinds of object, of nested objects, and alias names share one
    // namespace.
    let e = load_err(
        &dir,
        &scene(&format!(
            "{red}\n<shape type=\"rectangle\"><bsdf type=\"diffuse\" id=\"a\"/></shape>"
        )),
    );
    assert!(e.contains("scene.xml:7:") && e.contains("line 6"), "{e}");
    let e = load_err(
        &dir,
        &scene(&format!(
            "{red}\n<emitter type=\"point\" id=\"b\"/>\n<alias id=\"a\" as=\"b\"/>"
        )),
    );
    assert!(e.contains("scene.xml:8:") && e.contains("line 7"), "{e}");
    // The first one in an included file: named with its file.
    write(
        &dir,
        "part.xml",
        &format!("<scene version=\"3.0.0\">\n{red}\n</scene>"),
    );
    let e = load_err(
        &dir,
        &scene(&format!("<include filename=\"part.xml\"/>\n{red}")),
    );
    assert!(
        e.contains("scene.xml:7:") && e.contains("part.xml:2"),
        "{e}"
    );
    // One id used once, and referred to twice, is fine.
    load_in(
        &dir,
        &scene(&format!(
            "{red}\n<shape type=\"rectangle\"><ref id=\"a\"/></shape>\n<shape type=\"cube\"><ref id=\"a\"/></shape>"
        )),
    )
    .expect("one id");
}

#[test]
pub(super) fn mesh_files_that_are_not_meshes_of_their_type_are_errors_at_the_shape() {
    let dir = scratch("mitsuba_not_meshes");
    write(&dir, "notes.txt", "a text\nwith no geometry\n");
    write(
        &dir,
        "points.obj",
        "# vertices only\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
    );
    let shape = |ty: &str, file: &str| {
        scene(&format!(
            "<shape type=\"{ty}\"><string name=\"filename\" value=\"{file}\"/></shape>"
        ))
    };
    // The scene itself, and other text, as an OBJ.
    for file in ["scene.xml", "notes.txt"] {
        let e = load_err(&dir, &shape("obj", file));
        assert!(
            e.contains("scene.xml:6:")
                && e.contains(&format!("mesh file \"{file}\""))
                && e.contains("not an OBJ file"),
            "{e}"
        );
    }
    // The same as PLY.
    for file in ["scene.xml", "notes.txt", "points.obj"] {
        let e = load_err(&dir, &shape("ply", file));
        assert!(
            e.contains("scene.xml:6:")
                && e.contains(&format!("mesh file \"{file}\""))
                && e.contains("not a PLY file"),
            "{e}"
        );
    }
    // A real OBJ without faces: a warning, nothing rendered.
    let s = load_in(&dir, &shape("obj", "points.obj")).expect("points");
    assert!(s.indices().is_empty());
    assert!(
        has_warning(&s, "scene.xml:6:") && has_warning(&s, "\"points.obj\" has no faces"),
        "{:?}",
        s.warnings
    );
}

#[test]
pub(super) fn shape_and_texture_files_are_named_as_the_scene_wrote_them() {
    let dir = scratch("mitsuba_files_as_written");
    std::fs::create_dir_all(dir.join("sub")).expect("dir");
    let e = load_err(
        &dir,
        &scene("<shape type=\"obj\"><string name=\"filename\" value=\"sub\"/></shape>"),
    );
    assert!(
        e.contains("scene.xml:6: shape \"obj\": mesh file \"sub\": not a regular file"),
        "{e}"
    );
    let e = load_err(&dir, &scene("<shape type=\"ply\"/>"));
    assert!(
        e.contains("scene.xml:6:") && e.contains("needs a filename"),
        "{e}"
    );
    let tex = r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="sub"/></texture></bsdf></shape>"#;
    let s = load_in(&dir, &scene(tex)).expect("a warning");
    assert!(
        has_warning(
            &s,
            "scene.xml:6: texture \"bitmap\": filename \"sub\": not a regular file"
        ),
        "{:?}",
        s.warnings
    );
    let env = r#"<emitter type="envmap"><string name="filename" value="nope.exr"/></emitter>"#;
    let s = load_in(&dir, &scene(env)).expect("a warning");
    assert!(
        has_warning(
            &s,
            "scene.xml:6: emitter \"envmap\": filename \"nope.exr\":"
        ),
        "{:?}",
        s.warnings
    );
    for w in &s.warnings {
        assert!(!w.contains("Some(") && !w.contains("None"), "{w}");
    }
}

#[test]
pub(super) fn texels_out_of_bounds_are_refused_at_load_naming_the_file_and_line() {
    let dir = scratch("mitsuba_texel_bounds");
    let good = [0.5f32; 3];
    for (name, bad) in [
        ("big.pfm", [1e30f32, 1e30, 1e30]),
        ("nan.pfm", [f32::NAN, 0.5, 0.5]),
        ("neg.pfm", [-0.5, 0.5, 0.5]),
    ] {
        std::fs::write(dir.join(name), pfm_bytes(2, &[good, bad, good, good])).expect("pfm");
        let bitmap = format!(
            r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="{name}"/></texture></bsdf></shape>"#
        );
        let envmap =
            format!(r#"<emitter type="envmap"><string name="filename" value="{name}"/></emitter>"#);
        for body in [bitmap, envmap] {
            // An error, not a warning with a constant, and before anything renders.
            let e = load_err(&dir, &scene(&body));
            assert!(
                e.contains("scene.xml:6:") && e.contains(name) && e.contains("texel (1, 0)"),
                "{e}"
            );
        }
    }
    // In bounds, but not once scaled.
    std::fs::write(dir.join("bright.pfm"), pfm_bytes(1, &[[1e8; 3]])).expect("pfm");
    let e = load_err(
        &dir,
        &scene(
            r#"<emitter type="envmap"><string name="filename" value="bright.pfm"/><float name="scale" value="1e6"/></emitter>"#,
        ),
    );
    assert!(
        e.contains("scene.xml:6:") && e.contains("bright.pfm") && e.contains("times scale"),
        "{e}"
    );
    let s = load_in(
        &dir,
        &scene(r#"<emitter type="envmap"><string name="filename" value="bright.pfm"/><float name="scale" value="2"/></emitter>"#),
    )
    .expect("in bounds");
    assert!(s.environment().is_some());
}

#[test]
pub(super) fn radiance_hdr_images_keep_their_values_above_one() {
    let dir = scratch("mitsuba_hdr_values");
    // Two RGBE texels of 4 (mantissa 128, exponent 131: 128 · 2^(131−136)), flat.
    let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n".to_vec();
    b.extend([128, 128, 128, 131, 128, 128, 128, 131]);
    std::fs::write(dir.join("sky.hdr"), b).expect("hdr");
    let s = load_in(
        &dir,
        &scene(r#"<emitter type="envmap"><string name="filename" value="sky.hdr"/></emitter>"#),
    )
    .expect("scene");
    let env = s.environment().expect("environment");
    let max = env
        .texels
        .iter()
        .map(|t| t.max_element())
        .fold(0.0, f32::max);
    assert!((max - 4.0).abs() < 1e-3, "texel {max}");
}
