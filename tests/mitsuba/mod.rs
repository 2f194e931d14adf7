//! The Mitsuba (3 and 0.6) importer: each element on a tiny scene, transforms against
//! matrices worked by hand, `default`/`$name`, `ref`, `include`, both versions' spellings,
//! and the warnings and errors that name the file and line.

use crate::common::repo;
use crate::common::{manylight, scratch};
use crate::pbrt::{close, has_warning, load_as, load_ok, write};
use glam::Vec3;
use manylight::scene::{Overrides, Scene};
use std::path::Path;

pub(crate) mod checks;

/// A camera at +10 z looking at the origin, 8 × 8 pixels.
const CAM: &str = r#"<sensor type="perspective"><float name="fov" value="40"/>
<transform name="to_world"><lookat origin="0 0 10" target="0 0 0" up="0 1 0"/></transform>
<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
"#;

/// A version-3 scene of `body` (after the camera).
fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{CAM}{body}\n</scene>\n")
}

fn load_in(dir: &Path, text: &str) -> manylight::util::error::Result<Scene> {
    load_as(dir, "scene.xml", text)
}

fn load(test: &str, text: &str) -> Scene {
    load_ok(test, "scene.xml", text)
}

/// A rectangle (vertices (±1, ±1, 0), the first (−1, −1, 0)) through `ops`.
fn rect(ops: &str) -> String {
    format!("<shape type=\"rectangle\"><transform name=\"to_world\">{ops}</transform></shape>")
}

#[test]
fn transforms_compose_in_document_order_like_hand_computed_matrices() {
    // Rz(90°)·S(2)·T(1,2,3): (1, −1, 0) → (2, 1, 3) → (4, 2, 6) → (−2, 4, 6).
    let s = load(
        "mitsuba_trs",
        &scene(&rect(
            r#"<translate x="1" y="2" z="3"/><scale value="2"/><rotate z="1" angle="90"/>"#,
        )),
    );
    assert!(
        close(s.positions()[1], Vec3::new(-2.0, 4.0, 6.0)),
        "{}",
        s.positions()[1]
    );
    // A row-major matrix then a scale: 2·((1, −1, 0) + (5, 6, 7)).
    let s = load(
        "mitsuba_matrix",
        &scene(&rect(
            r#"<matrix value="1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1"/><scale x="2" y="2" z="2"/>"#,
        )),
    );
    assert!(
        close(s.positions()[1], Vec3::new(12.0, 10.0, 14.0)),
        "{}",
        s.positions()[1]
    );
    // An axis given as a value, and a 3×3 matrix.
    let s = load(
        "mitsuba_rotate_value",
        &scene(&rect(
            r#"<rotate value="0, 0, 1" angle="180"/><matrix value="1 0 0 0 1 0 0 0 3"/>"#,
        )),
    );
    assert!(
        close(s.positions()[1], Vec3::new(-1.0, 1.0, 0.0)),
        "{}",
        s.positions()[1]
    );
    // look_at from (1, 2, 3) along +z with +y up: x = up × z = +x, a pure translation.
    let s = load(
        "mitsuba_lookat",
        &scene(&rect(
            r#"<lookat origin="1, 2, 3" target="1, 2, 4" up="0, 1, 0"/>"#,
        )),
    );
    assert!(
        close(s.positions()[1], Vec3::new(2.0, 1.0, 3.0)),
        "{}",
        s.positions()[1]
    );
}

#[test]
fn both_versions_spellings_load_the_same_scene() {
    let v3 = r#"<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="30"/><string name="fov_axis" value="y"/>
<transform name="to_world"><translate z="-5"/></transform>
<sampler type="independent"><integer name="sample_count" value="7"/></sampler></sensor>
<integrator type="path"><integer name="max_depth" value="5"/></integrator>
<shape type="rectangle"><transform name="to_world"><translate x="3"/></transform>
<bsdf type="roughplastic"><float name="int_ior" value="1.5"/><float name="alpha" value="0.2"/></bsdf></shape>
</scene>"#;
    let v06 = r#"<scene version="0.6.0">
<sensor type="perspective"><float name="fov" value="30"/><string name="fovAxis" value="y"/>
<transform name="toWorld"><translate z="-5"/></transform>
<sampler type="independent"><integer name="sampleCount" value="7"/></sampler></sensor>
<integrator type="path"><integer name="maxDepth" value="5"/></integrator>
<shape type="rectangle"><transform name="toWorld"><translate x="3"/></transform>
<bsdf type="roughplastic"><float name="intIOR" value="1.5"/><float name="alpha" value="0.2"/></bsdf></shape>
</scene>"#;
    let a = load("mitsuba_v3", v3);
    let b = load("mitsuba_v06", v06);
    assert_eq!(a.positions(), b.positions());
    assert!(close(a.positions()[0], Vec3::new(2.0, -1.0, 0.0)));
    assert_eq!(
        (a.spp, a.vpl.max_bounces),
        (7, 3),
        "max_depth 5 = 3 bounces after direct"
    );
    assert_eq!((b.spp, b.vpl.max_bounces), (7, 3));
    let m = |s: &Scene| s.materials()[s.shading()[0].material as usize].clone();
    let (ma, mb) = (m(&a), m(&b));
    assert!(ma.ks.x > 0.0 && ma.kd.x > 0.0 && ma.ns > 1.0);
    assert_eq!((ma.kd, ma.ks, ma.ns), (mb.kd, mb.ks, mb.ns));
    assert!((a.camera.fov_y - 30.0).abs() < 1e-4 && (b.camera.fov_y - 30.0).abs() < 1e-4);
    // Mitsuba 0.6's default conductor is copper, Mitsuba 3's a perfect mirror.
    let cond = |v: &str| {
        format!("<scene version=\"{v}\">{CAM}<shape type=\"rectangle\"><bsdf type=\"conductor\"/></shape></scene>")
    };
    let c3 = load("mitsuba_conductor3", &cond("3.0.0"));
    let c06 = load("mitsuba_conductor06", &cond("0.6.0"));
    // A smooth conductor is a mirror of its normal-incidence reflectance.
    let f0 = |s: &Scene| match s.materials()[s.shading()[0].material as usize].specular {
        Some(manylight::scene::Specular::Mirror { f0 }) => f0,
        other => panic!("not a mirror: {other:?}"),
    };
    assert!(close(f0(&c3), Vec3::ONE), "{}", f0(&c3));
    assert!(f0(&c06).x > f0(&c06).z, "copper is red: {}", f0(&c06));
}

#[test]
fn fov_axis_maps_to_the_vertical_field_of_view() {
    let tan15 = 15f32.to_radians().tan();
    // A 20 × 40 (portrait) image, fov 30 along each axis.
    for (axis, extent_over_h) in [
        ("x", 0.5f32),
        ("y", 1.0),
        ("smaller", 0.5),
        ("larger", 1.0),
        ("diagonal", (20f32.hypot(40.0)) / 40.0),
    ] {
        let text = format!(
            "<scene version=\"3.0.0\"><sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>\
             <string name=\"fov_axis\" value=\"{axis}\"/><film type=\"hdrfilm\"><integer name=\"width\" value=\"20\"/>\
             <integer name=\"height\" value=\"40\"/></film></sensor></scene>"
        );
        let s = load(&format!("mitsuba_fov_{axis}"), &text);
        let want = 2.0 * (tan15 / extent_over_h).atan().to_degrees();
        assert!(
            (s.camera.fov_y - want).abs() < 1e-3,
            "{axis}: {} vs {want}",
            s.camera.fov_y
        );
        assert_eq!((s.camera.width, s.camera.height), (20, 40));
    }
}

#[test]
fn the_camera_looks_as_mitsuba_does_and_film_sampler_integrator_are_defaults() {
    // A rectangle at world +x is seen on the image's right (Mitsuba's camera +x is left).
    let s = load(
        "mitsuba_view",
        &scene(&rect(r#"<scale value="0.3"/><translate x="2"/>"#)),
    );
    let c = &s.camera;
    let to = (Vec3::new(2.0, 0.0, 0.0) - c.position).normalize();
    assert!(c.ray(7.5, 4.0).dir.dot(to) > c.ray(0.5, 4.0).dir.dot(to));
    assert!(close(c.position, Vec3::new(0.0, 0.0, 10.0)));
    // Mitsuba's defaults: 4 spp, max_depth −1 (the renderer's limit), 768 × 576.
    let s = load(
        "mitsuba_defaults",
        "<scene version=\"3.0.0\"><sensor type=\"perspective\"/></scene>",
    );
    assert_eq!((s.spp, s.camera.width, s.camera.height), (4, 768, 576));
    assert_eq!(s.vpl.max_bounces, manylight::util::limits::MAX_BOUNCES);
    let want = 2.0 * ((18f32 / 50.0).atan() * 1.0).to_degrees();
    let want_y = 2.0
        * ((want / 2.0).to_radians().tan() * 576.0 / 768.0)
            .atan()
            .to_degrees();
    assert!(
        (s.camera.fov_y - want_y).abs() < 1e-3,
        "50 mm lens: {}",
        s.camera.fov_y
    );
}

#[test]
fn defaults_substitute_and_undefined_names_are_errors_with_the_line() {
    let text = r#"<scene version="3.0.0">
<default name="w" value="12"/>
<default name="axis" value="x"/>
<default name="w" value="99"/>
<sensor type="perspective"><string name="fov_axis" value="$axis"/><film type="hdrfilm">
<integer name="width" value="$w"/><integer name="height" value="${w}"/></film></sensor>
</scene>"#;
    // `${w}` is not Mitsuba syntax: `$` followed by no name.
    let dir = scratch("mitsuba_defaults_subst");
    let e = load_in(&dir, text)
        .map(|_| ())
        .expect_err("${w}")
        .to_string();
    assert!(e.contains("scene.xml:6"), "{e}");
    let s = load("mitsuba_defaults_ok", &text.replace("${w}", "$w"));
    assert_eq!(
        (s.camera.width, s.camera.height),
        (12, 12),
        "the first default wins"
    );
    let e = load_in(
        &dir,
        &scene("<shape type=\"sphere\"><float name=\"radius\" value=\"$r\"/></shape>"),
    )
    .map(|_| ())
    .expect_err("undefined")
    .to_string();
    assert!(e.contains("scene.xml:6") && e.contains("$r"), "{e}");
}

#[test]
fn refs_name_bsdfs_and_textures_and_aliases_and_missing_ids_are_errors() {
    let dir = scratch("mitsuba_refs");
    std::fs::write(dir.join("tex.png"), crate::mutation::png_bytes()).expect("png");
    let body = r#"<texture type="bitmap" id="t"><string name="filename" value="tex.png"/></texture>
<bsdf type="diffuse" id="red"><rgb name="reflectance" value="1, 0, 0"/></bsdf>
<bsdf type="diffuse" id="textured"><ref name="reflectance" id="t"/></bsdf>
<alias id="red" as="also_red"/>
<shape type="rectangle"><ref name="bsdf" id="also_red"/></shape>
<shape type="rectangle"><ref id="textured"/></shape>
<shape type="rectangle"/>"#;
    let s = load_in(&dir, &scene(body)).expect("scene");
    let m = |t: usize| s.materials()[s.shading()[t].material as usize].clone();
    assert_eq!(m(0).kd, Vec3::new(1.0, 0.0, 0.0));
    assert!(m(2).kd_texture.is_some());
    assert_eq!(m(4).kd, Vec3::splat(0.5), "the default bsdf");
    let e = load_in(
        &dir,
        &scene("<shape type=\"rectangle\">\n<ref id=\"nothing\"/></shape>"),
    )
    .map(|_| ())
    .expect_err("missing ref")
    .to_string();
    assert!(e.contains("scene.xml:7") && e.contains("nothing"), "{e}");
    // A missing image: a warning and a constant.
    let s = load_in(
        &dir,
        &scene(r#"<shape type="rectangle"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="gone.png"/></texture></bsdf></shape>"#),
    )
    .expect("scene");
    assert!(
        has_warning(&s, "scene.xml:6") && has_warning(&s, "constant 0.5"),
        "{:?}",
        s.warnings
    );
}

#[test]
fn includes_are_relative_to_the_including_file() {
    let dir = scratch("mitsuba_include");
    write(
        &dir,
        "parts/a.xml",
        "<scene version=\"3.0.0\"><include filename=\"b.xml\"/></scene>",
    );
    write(
        &dir,
        "parts/b.xml",
        "<scene version=\"3.0.0\"><bsdf type=\"diffuse\" id=\"g\"><rgb name=\"reflectance\" value=\"0 1 0\"/></bsdf></scene>",
    );
    let s = load_in(
        &dir,
        &scene("<include filename=\"parts/a.xml\"/><shape type=\"cube\"><ref id=\"g\"/></shape>"),
    )
    .expect("scene");
    assert_eq!(s.indices().len(), 12);
    assert_eq!(s.materials()[s.shading()[0].material as usize].kd, Vec3::Y);
    assert!(s.inputs().iter().any(|p| p.ends_with("parts/b.xml")));
    let e = load_in(&dir, &scene("<include filename=\"none.xml\"/>"))
        .map(|_| ())
        .expect_err("missing");
    assert!(e.to_string().contains("scene.xml:6"), "{e}");
    // A file including itself stops with an error, not a stack overflow.
    write(
        &dir,
        "loop.xml",
        "<scene version=\"3.0.0\"><include filename=\"loop.xml\"/></scene>",
    );
    let e = load_in(&dir, &scene("<include filename=\"loop.xml\"/>"))
        .map(|_| ())
        .expect_err("cycle");
    assert!(e.to_string().contains("cycle"), "{e}");
}

#[test]
fn shapes_tessellate_and_flip_normals_turns_the_emitting_side() {
    let dir = scratch("mitsuba_shapes");
    write(&dir, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write(
        &dir,
        "tri.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    let body = r#"<shape type="cube"/>
<shape type="sphere"><point name="center" x="5" y="0" z="0"/><float name="radius" value="0.5"/></shape>
<shape type="disk"/>
<shape type="obj"><string name="filename" value="tri.obj"/></shape>
<shape type="ply"><string name="filename" value="tri.ply"/></shape>"#;
    let s = load_in(&dir, &scene(body)).expect("scene");
    assert!(s
        .positions()
        .iter()
        .any(|p| close(*p, Vec3::new(5.5, 0.0, 0.0))));
    assert!(
        s.positions()
            .iter()
            .any(|p| close(*p, Vec3::new(1.0, 1.0, 1.0))),
        "cube corner"
    );
    assert!(
        s.inputs().iter().any(|p| p.ends_with("tri.ply"))
            && s.inputs().iter().any(|p| p.ends_with("tri.obj"))
    );
    let area = r#"<emitter type="area"><rgb name="radiance" value="1 1 1"/></emitter>"#;
    for (flip, want) in [("false", Vec3::Z), ("true", -Vec3::Z)] {
        for ty in ["rectangle", "obj"] {
            let shape = format!(
                "<shape type=\"{ty}\"><string name=\"filename\" value=\"tri.obj\"/>\
                 <boolean name=\"flip_normals\" value=\"{flip}\"/>{area}</shape>"
            );
            let s = load_in(&dir, &scene(&shape)).expect("scene");
            assert!(
                s.emitters().iter().all(|e| close(e.normal, want)),
                "{ty} flip {flip}"
            );
        }
    }
    // A mirroring to_world: the rectangle keeps its object normal carried over (−z),
    // the mesh its world-space winding (+z).
    for (ty, want) in [("rectangle", -Vec3::Z), ("obj", Vec3::Z)] {
        let shape = format!(
            "<shape type=\"{ty}\"><string name=\"filename\" value=\"tri.obj\"/>\
             <transform name=\"to_world\"><scale z=\"-1\"/></transform>{area}</shape>"
        );
        let s = load_in(&dir, &scene(&shape)).expect("scene");
        assert!(
            s.emitters().iter().all(|e| close(e.normal, want)),
            "{ty} mirrored"
        );
    }
    // A missing mesh names the file and the XML line.
    let e = load_in(
        &dir,
        &scene("<shape type=\"obj\">\n<string name=\"filename\" value=\"gone.obj\"/></shape>"),
    )
    .map(|_| ())
    .expect_err("missing")
    .to_string();
    assert!(e.contains("scene.xml:6") && e.contains("gone.obj"), "{e}");
}

/// A white plastic (the breakfast room's chairs: `roughplastic`, diffuse 1, η 1.5,
/// `nonlinear`) reflects all the light it gets, a share `F̄` (the coat's diffuse Fresnel
/// reflectance, about 0.092) glossily: as Lambert albedo 1 (the coat dropped) it is about
/// 10% too bright under diffuse light. Without `nonlinear` the substrate keeps its colour.
#[test]
fn white_plastic_conserves_energy_and_loses_the_coats_share_to_the_gloss() {
    let plastic = |nonlinear: bool, d: f32| {
        format!(
            r#"<shape type="rectangle"><bsdf type="twosided"><bsdf type="roughplastic">
<float name="alpha" value="0.1"/><string name="distribution" value="beckmann"/>
<float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/>
<boolean name="nonlinear" value="{nonlinear}"/><rgb name="diffuse_reflectance" value="{d}"/>
</bsdf></bsdf></shape>"#
        )
    };
    let body = plastic(true, 1.0) + &plastic(false, 0.5) + &plastic(true, 0.5);
    let s = load("mitsuba_white_plastic", &scene(&body));
    let m = |t: usize| s.materials()[s.shading()[t].material as usize].clone();
    // Egan & Hilgeman's fit (1979) of the internal diffuse reflectance of η = 1.5, and
    // the external one by reciprocity, F̄ = 1 − η²(1 − F̄ᵢ).
    let fi = -1.440 / 2.25 + 0.710 / 1.5 + 0.668 + 0.0636 * 1.5;
    let f = 1.0 - 2.25 * (1.0 - fi);
    let white = m(0);
    assert!((white.ks.x - f).abs() < 2e-3, "coat {} vs {f}", white.ks);
    assert!(
        (white.kd.x + white.ks.x - 1.0).abs() < 1e-4,
        "white: {} + {}",
        white.kd,
        white.ks
    );
    assert!(
        (m(2).kd.x - (1.0 - f) * 0.5).abs() < 2e-3,
        "linear: {}",
        m(2).kd
    );
    let nl = (1.0 - f) * 0.5 * (1.0 - fi) / (1.0 - 0.5 * fi);
    assert!(
        (m(4).kd.x - nl).abs() < 2e-3,
        "nonlinear: {} vs {nl}",
        m(4).kd
    );
    assert!(m(4).kd.x < m(2).kd.x, "internal reflections darken");
}

#[test]
fn bsdfs_map_onto_lambert_and_phong_with_warnings() {
    let body = r##"<shape type="rectangle"><bsdf type="twosided"><bsdf type="diffuse"><srgb name="reflectance" value="#808080"/></bsdf></bsdf></shape>
<shape type="rectangle"><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.5"/></bsdf></shape>
<shape type="rectangle"><bsdf type="roughconductor"><string name="material" value="Au"/><float name="alpha" value="0.3"/></bsdf></shape>
<shape type="rectangle"><bsdf type="dielectric"><string name="int_ior" value="water"/></bsdf></shape>
<shape type="rectangle"><bsdf type="thindielectric"/></shape>
<shape type="rectangle"><bsdf type="null"/></shape>
<shape type="rectangle"><bsdf type="principled"/></shape>"##;
    let s = load("mitsuba_bsdfs", &scene(body));
    let m = |t: usize| s.materials()[s.shading()[t].material as usize].clone();
    assert!(
        (m(0).kd.x - 0.2158).abs() < 1e-3,
        "sRGB #80 decoded: {}",
        m(0).kd
    );
    assert!(
        m(2).kd.x > 0.3 && m(2).ks.x > 0.0,
        "plastic: Lambert + coat"
    );
    assert!(m(4).kd == Vec3::ZERO && m(4).ks.z < m(4).ks.x, "gold");
    assert!(m(4).ns > 1.0 && m(4).ns < 100.0, "rough: {}", m(4).ns);
    // Water relative to air: smooth glass of that index; the thin sheet of bk7.
    use manylight::scene::Specular;
    match m(6).specular {
        Some(Specular::Glass { eta, thin: false }) => {
            assert!((eta - 1.333 / 1.000_277).abs() < 1e-4, "{eta}")
        }
        other => panic!("water: {other:?}"),
    }
    assert!(matches!(
        m(8).specular,
        Some(Specular::Glass { thin: true, .. })
    ));
    assert_eq!(
        s.indices().len(),
        12,
        "null is not rendered: {}",
        s.indices().len()
    );
    assert!(has_warning(&s, "one-sided bsdf rendered two-sided"));
    assert!(has_warning(&s, "\"principled\" unsupported"));
}

#[test]
fn emitters_become_point_spot_directional_and_environment_lights() {
    let body = r#"<emitter type="point"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="4, 5, 6"/></emitter>
<emitter type="point"><transform name="to_world"><translate x="-1"/></transform></emitter>
<emitter type="spot"><float name="cutoff_angle" value="40"/><float name="beam_width" value="30"/>
<transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 0" up="1, 0, 0"/></transform></emitter>
<emitter type="directional"><vector name="direction" x="0" y="-1" z="0"/><spectrum name="irradiance" value="2"/></emitter>
<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
<shape type="rectangle"/>"#;
    let s = load("mitsuba_emitters", &scene(body));
    assert!(close(
        s.point_lights()[0].position,
        Vec3::new(1.0, 2.0, 3.0)
    ));
    assert_eq!(s.point_lights()[0].intensity, Vec3::new(4.0, 5.0, 6.0));
    assert!(close(
        s.point_lights()[1].position,
        Vec3::new(-1.0, 0.0, 0.0)
    ));
    let sp = &s.spot_lights()[0];
    assert!(close(sp.position, Vec3::new(0.0, 5.0, 0.0)) && close(sp.direction, -Vec3::Y));
    assert!((sp.cos_outer - 40f32.to_radians().cos()).abs() < 1e-6);
    assert!((sp.cos_inner - 30f32.to_radians().cos()).abs() < 1e-6);
    assert!(close(s.directional[0].direction, -Vec3::Y));
    assert_eq!(s.directional[0].irradiance, Vec3::splat(2.0));
    assert!(s.environment().is_some());
    // An envmap whose file is missing: a warning and a constant environment.
    let s = load(
        "mitsuba_envmap_missing",
        &scene(
            r#"<emitter type="envmap"><string name="filename" value="sky.exr"/><float name="scale" value="0.5"/></emitter>"#,
        ),
    );
    assert!(
        has_warning(&s, "scene.xml:6") && s.environment().is_some(),
        "{:?}",
        s.warnings
    );
}
