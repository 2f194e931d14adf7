//! pbrt-v4 scenes rendered and compared: the bundled Cornell box against its OBJ twin,
//! infinite lights, camera media, two-sided emitters; and the files a scene names.

use super::strictness::{load_err, load_lenient};
use super::*;

#[test]
pub(super) fn bundled_pbrt_cornell_box_matches_its_obj_twin() {
    let ov = Overrides::default();
    let p = Scene::load(&repo().join("scenes/cornell_pbrt/scene.pbrt"), &ov).expect("pbrt");
    let o = Scene::load(&repo().join("scenes/cornell_bitterli/scene.toml"), &ov).expect("obj");
    assert!((p.area_power() - o.area_power()).abs().max_element() < 1e-4);
    assert!(p.emitters().iter().all(|e| close(e.normal, -Vec3::Y)));
    let (pc, oc) = (&p.camera, &o.camera);
    assert!(close(pc.position, oc.position) && (pc.fov_y - oc.fov_y).abs() < 1e-5);
    // Same view: the red wall (x = −1) is to the left in both.
    let dir = pc.ray(0.5, 128.0).dir;
    assert!(dir.x < 0.0 && (dir - oc.ray(0.5, 128.0).dir).length() < 1e-5);
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
}

#[test]
pub(super) fn infinite_light_image_is_resampled_from_the_equal_area_square() {
    // Bright where light-space y > 0 (the square's lower half), dark elsewhere.
    let dir = scratch("pbrt_envmap");
    let mut f = manylight::film::Film::new(8, 8);
    for y in 4..8 {
        for x in 0..8 {
            f.pixels[y * 8 + x] = Vec3::splat(2.0);
        }
    }
    crate::common::write_raw_exr(&dir.join("sky.exr"), &f);
    let s = load_in(
        &dir,
        &format!("{CAM}WorldBegin\nLightSource \"infinite\" \"string filename\" \"sky.exr\" \"float scale\" 3\n"),
    )
    .expect("scene");
    let env = s.environment().expect("environment");
    assert_eq!((env.width, env.height), (16, 8));
    assert_eq!(
        env.eval(Vec3::Y),
        Vec3::splat(6.0),
        "zenith is light-space +y"
    );
    assert_eq!(env.eval(-Vec3::Y), Vec3::ZERO);
}

#[test]
pub(super) fn the_camera_medium_becomes_the_scene_medium() {
    let s = load(
        "pbrt_medium",
        "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.1 0.1 0.1]\n\
         \"rgb sigma_s\" [0.2 0.2 0.2] \"float scale\" 2\nMediumInterface \"\" \"fog\"\n\
         Scale -1 1 1\nLookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n\
         AttributeBegin\nMediumInterface \"fog\" \"\"\nShape \"sphere\"\nAttributeEnd\n",
    );
    let m = s.medium.as_ref().expect("medium");
    assert!((m.sigma_a - 0.2).abs() < 1e-6 && (m.sigma_s - 0.4).abs() < 1e-6);
    assert!(m.region.is_none());
    assert!(has_warning(
        &s,
        "scene.pbrt:9: MediumInterface of shapes ignored"
    ));
}

/// A `twosided` area light emits `L` from both faces: the camera sees it from behind, its
/// power doubles (so `power` sets half the radiance), and it lights the floor below and the
/// ceiling above alike, where a one-sided light leaves the ceiling dark.
#[test]
pub(super) fn two_sided_area_lights_emit_from_both_faces() {
    // `view` is a LookAt's eye and up vector (it looks at the origin).
    let scene = |test: &str, two: bool, view: (&str, &str), extra: &str| {
        let (from, up) = view;
        load(
            test,
            &format!(
                "LookAt {from}  0 0 0  {up}\nCamera \"perspective\" \"float fov\" 60\n\
                 Film \"rgb\" \"integer xresolution\" 16 \"integer yresolution\" 16\nWorldBegin\n\
                 AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [2 2 2] \"bool twosided\" {two}{extra}\n\
                 Material \"diffuse\" \"rgb reflectance\" [0 0 0]\n\
                 Shape \"trianglemesh\" \"point3 P\" [-0.5 -0.5 0  0.5 -0.5 0  0.5 0.5 0  -0.5 0.5 0]\n\
                 \"integer indices\" [0 1 2 0 2 3]\nAttributeEnd\n\
                 Material \"diffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n\
                 Shape \"trianglemesh\" \"point3 P\" [-3 -3 -1  3 -3 -1  3 3 -1  -3 3 -1]\n\
                 \"integer indices\" [0 1 2 0 2 3]\n\
                 Shape \"trianglemesh\" \"point3 P\" [-3 -3 1  -3 3 1  3 3 1  3 -3 1]\n\
                 \"integer indices\" [0 1 2 0 2 3]\n"
            ),
        )
    };
    // Seen from behind (the light's winding normal is +z; the camera is below it).
    for two in [true, false] {
        let p = crate::common::Prepared::new(scene(
            "pbrt_two_sided_back",
            two,
            ("0 0 -0.9", "0 1 0"),
            "",
        ));
        let g = p.inputs(1);
        let centre = g.gather.emitted[8 * 16 + 8];
        assert_eq!(
            centre,
            Vec3::splat(if two { 2.0 } else { 0.0 }),
            "two-sided {two}"
        );
    }
    let s = scene(
        "pbrt_two_sided_power",
        true,
        ("5 0 0", "0 0 1"),
        " \"float power\" 10",
    );
    let l = s.materials().iter().map(|m| m.ke.x).fold(0.0, f32::max);
    assert!(
        (l - 10.0 / (2.0 * std::f32::consts::PI)).abs() < 1e-4,
        "{l}"
    );
    assert!((s.emitters().iter().map(|e| e.power().x).sum::<f32>() - 10.0).abs() < 1e-3);
    // Side view: the ceiling fills the upper half of the image, the floor the lower half.
    let halves = |two: bool| {
        let mut s = scene("pbrt_two_sided_side", two, ("2.9 0 0", "0 0 1"), "");
        s.vpl.count = 20_000;
        s.vpl.max_bounces = 0;
        let p = crate::common::Prepared::new(s);
        let f = p.exact(&p.inputs(1));
        let mean = |rows: std::ops::Range<usize>| {
            let n = rows.len() * 16;
            rows.flat_map(|y| (0..16).map(move |x| y * 16 + x))
                .map(|i| f.pixels[i].x as f64)
                .sum::<f64>()
                / n as f64
        };
        (mean(0..7), mean(9..16))
    };
    let (ceiling, floor) = halves(true);
    let (ceiling1, dark) = halves(false);
    assert!(
        floor > 1e-3 && (ceiling / floor - 1.0).abs() < 0.03,
        "{ceiling} {floor}"
    );
    // One-sided, it faces the ceiling (its winding normal is +z) as brightly.
    assert!(
        (ceiling1 / ceiling - 1.0).abs() < 0.03,
        "{ceiling1} {ceiling}"
    );
    assert_eq!(dark, 0.0);
}

/// A file the scene names that cannot be decoded is still one of its inputs: a render
/// whose output would overwrite it is refused, naming both, and the file is unchanged.
#[test]
pub(super) fn undecodable_files_the_scene_names_are_inputs_an_output_may_not_overwrite() {
    let dir = scratch("pbrt_undecodable_inputs");
    std::fs::write(dir.join("bad.png"), "not an image\n").expect("write");
    std::fs::write(dir.join("env.exr"), "not an image either\n").expect("write");
    let cases = [
        (
            "tx.pbrt",
            "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"bad.png\"\n\
             Material \"diffuse\" \"texture reflectance\" \"t\"\n",
            "bad.png",
            "--png",
        ),
        (
            "env.pbrt",
            "LightSource \"infinite\" \"string filename\" \"env.exr\"\n",
            "env.exr",
            "--out",
        ),
    ];
    for (name, body, victim, flag) in cases {
        let scene = write(&dir, name, &format!("{CAM}WorldBegin\n{body}{TRI}"));
        let before = std::fs::read(dir.join(victim)).expect("read");
        let mut cmd = manylight();
        cmd.arg("render").arg(&scene);
        if flag == "--png" {
            cmd.arg("--out").arg(dir.join("o.exr"));
        }
        let out = cmd
            .arg(flag)
            .arg(dir.join(victim))
            .args(["--width", "8", "--height", "8", "--vpls", "50", "-q"])
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(victim), "{name}: {err}");
        assert_eq!(
            std::fs::read(dir.join(victim)).expect("read"),
            before,
            "{name}"
        );
    }
}

/// Parameter lists pbrt-v4 accepts load: every parameter it defines that the importer
/// reads or approximates is consumed, however many of them are given, and a constant
/// `float` stands where pbrt-v4 takes a float texture.
#[test]
pub(super) fn every_parameter_pbrt_v4_defines_is_consumed() {
    let dir = scratch("pbrt_all_parameters");
    for body in [
        "Shape \"sphere\" \"float radius\" 0.5 \"float zmin\" -0.5 \"float zmax\" 0.5\n",
        "Shape \"sphere\" \"float zmin\" -0.5 \"float zmax\" 0.5 \"float phimax\" 180\n",
        "Material \"diffuse\" \"float displacement\" 0.1\nShape \"sphere\"\n",
        "Material \"conductor\" \"rgb reflectance\" [0.9 0.8 0.7] \"spectrum eta\" \"metal-Au-eta\" \
         \"spectrum k\" \"metal-Au-k\" \"float roughness\" 0.1\nShape \"sphere\"\n",
        "Material \"conductor\" \"float vroughness\" 0.2\nShape \"sphere\"\n",
    ] {
        let s = load_in(&dir, &format!("{CAM}WorldBegin\n{body}"));
        assert!(s.is_ok(), "{body}: {}", s.err().map_or(String::new(), |e| e.to_string()));
    }
    let film = CAM.replace(
        "\"integer yresolution\" 8",
        "\"integer yresolution\" 8 \"float cropwindow\" [0 1 0 1] \"integer pixelbounds\" [0 8 0 8]",
    );
    let s = load_in(&dir, &format!("{film}WorldBegin\n{TRI}"));
    assert!(
        s.is_ok(),
        "{}",
        s.err().map_or(String::new(), |e| e.to_string())
    );
}

/// A parameter given twice is refused as pbrt-v4 refuses it, in those words, at its line.
#[test]
pub(super) fn a_parameter_given_twice_is_an_error_saying_so() {
    let dir = scratch("pbrt_parameter_twice");
    let e = load_err(
        &dir,
        &format!(
            "{CAM}WorldBegin\nMaterial \"diffuse\" \"rgb reflectance\" [1 0 0]\n\
             \"rgb reflectance\" [0 1 0]\n{TRI}"
        ),
    );
    assert!(
        e.contains("scene.pbrt:7") && e.contains("\"rgb reflectance\" given twice"),
        "{e}"
    );
}

/// What pbrt-v4 refuses is refused at its file and line: an unclosed `AttributeBegin`,
/// a texture or object defined twice, `WorldEnd` (not a pbrt-v4 directive), undefined
/// textures wherever they are named, a texture of the wrong namespace, a texture that
/// names itself, and a non-square environment image.
#[test]
pub(super) fn what_pbrt_v4_refuses_is_refused_at_its_line() {
    let dir = scratch("pbrt_v4_refusals");
    let mut f = manylight::film::Film::new(8, 4);
    f.pixels.iter_mut().for_each(|p| *p = Vec3::ONE);
    crate::common::write_raw_exr(&dir.join("wide.exr"), &f);
    let g = "Texture \"g\" \"float\" \"constant\" \"float value\" 0.5\n";
    let c = "Texture \"c\" \"spectrum\" \"constant\" \"rgb value\" [1 0 0]\n";
    for (body, line, words) in [
        (format!("AttributeBegin\n{TRI}"), 6, "missing AttributeEnd"),
        (format!("{c}{c}"), 7, "Redefining texture \"c\""),
        (
            "ObjectBegin \"a\"\nObjectEnd\nObjectBegin \"a\"\nObjectEnd\n".to_string(),
            8,
            "redefining the object \"a\"",
        ),
        (
            format!("{TRI}WorldEnd\n"),
            7,
            "unknown directive \"WorldEnd\"",
        ),
        (
            format!("Material \"diffuse\" \"texture displacement\" \"nope\"\n{TRI}"),
            6,
            "texture \"nope\" was never defined",
        ),
        (
            "Shape \"sphere\" \"texture alpha\" \"nope\"\n".to_string(),
            6,
            "texture \"nope\" was never defined",
        ),
        (
            format!("{g}Material \"diffuse\" \"texture reflectance\" \"g\"\n"),
            7,
            "texture \"g\" is a float texture, where a spectrum texture is needed",
        ),
        (
            format!("{c}Material \"conductor\" \"texture roughness\" \"c\"\n"),
            7,
            "texture \"c\" is a spectrum texture, where a float texture is needed",
        ),
        (
            "Texture \"s\" \"spectrum\" \"scale\" \"texture tex\" \"s\"\n".to_string(),
            6,
            "texture \"s\" is not defined",
        ),
        (
            "LightSource \"infinite\" \"string filename\" \"wide.exr\"\n".to_string(),
            6,
            "non-square",
        ),
    ] {
        let e = load_err(&dir, &format!("{CAM}WorldBegin\n{body}"));
        assert!(
            e.contains(&format!("scene.pbrt:{line}")) && e.contains(words),
            "{body}\n{e}"
        );
    }
    let s = load_lenient(&dir, &format!("{CAM}WorldBegin\n{TRI}WorldEnd\n")).expect("lenient");
    assert!(has_warning(&s, "WorldEnd"), "{:?}", s.warnings);
}

/// The texel bounds hold for a texture's final texels, after the `scale` class: each is
/// refused at the statement, naming the image. `invert` clamps at zero as pbrt-v4 does.
#[test]
pub(super) fn texel_bounds_hold_after_invert_and_scale() {
    let dir = scratch("pbrt_final_texels");
    let mut f = manylight::film::Film::new(2, 2);
    f.pixels.iter_mut().for_each(|p| *p = Vec3::splat(5.0));
    crate::common::write_raw_exr(&dir.join("five.exr"), &f);
    f.pixels.iter_mut().for_each(|p| *p = Vec3::splat(1e11));
    crate::common::write_raw_exr(&dir.join("big.exr"), &f);
    let image = |name: &str, file: &str, extra: &str| {
        format!(
            "Texture \"{name}\" \"spectrum\" \"imagemap\" \"string filename\" \"{file}\"{extra}\n"
        )
    };
    let scale = |by: &str| {
        format!("Texture \"s\" \"spectrum\" \"scale\" \"texture tex\" \"i\" \"float scale\" {by}\n")
    };
    let inverted = load_in(
        &dir,
        &format!(
            "{CAM}WorldBegin\n{}Material \"diffuse\" \"texture reflectance\" \"i\"\n{TRI}",
            image("i", "five.exr", " \"bool invert\" true")
        ),
    )
    .expect("invert clamps");
    let kd = inverted.materials()[inverted.shading()[0].material as usize].kd_texture;
    let t = &inverted.textures()[kd.expect("textured") as usize];
    assert!(
        t.texels.iter().all(|c| *c == Vec3::ZERO),
        "{:?}",
        &t.texels[..1]
    );
    for (body, line, file, how) in [
        (
            format!("{}{}", image("i", "five.exr", ""), scale("-1")),
            7,
            "five.exr",
            "after scale",
        ),
        (
            format!("{}{}", image("i", "big.exr", ""), scale("1e3")),
            7,
            "big.exr",
            "after scale",
        ),
    ] {
        let e = load_err(
            &dir,
            &format!(
                "{CAM}WorldBegin\n{body}Material \"diffuse\" \"texture reflectance\" \"i\"\n{TRI}"
            ),
        );
        assert!(
            e.contains(&format!("scene.pbrt:{line}")) && e.contains(file) && e.contains(how),
            "{body}\n{e}"
        );
    }
}

/// A file an `Include` names that cannot be read as pbrt text, or an include cycle, is an
/// error at the `Include` statement's line; an unclosed `ObjectBegin` at its own.
#[test]
pub(super) fn include_errors_name_the_include_statement() {
    let dir = scratch("pbrt_include_errors");
    std::fs::write(dir.join("bin.inc"), [0xffu8, 0xfe, 0x00, 0x81]).expect("binary");
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nInclude \"bin.inc\"\n{TRI}"),
    );
    assert!(
        e.contains("scene.pbrt:6: Include: ") && e.contains("bin.inc"),
        "{e}"
    );
    let e = load_err(&dir, &format!("{CAM}WorldBegin\nObjectBegin \"o\"\n{TRI}"));
    assert!(
        e.contains("scene.pbrt:6: ObjectBegin without ObjectEnd"),
        "{e}"
    );
    write(&dir, "loop.pbrt", "Include \"loop.pbrt\"\n");
    let e = load_err(
        &dir,
        &format!("{CAM}WorldBegin\nInclude \"loop.pbrt\"\n{TRI}"),
    );
    assert!(e.contains("loop.pbrt:1: Include nested deeper"), "{e}");
}
