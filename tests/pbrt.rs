//! The pbrt-v4 importer: each directive on a tiny scene, transforms against matrices
//! worked by hand, PLY bodies of every encoding, instancing, and the warnings and errors
//! that name the file and line.

use crate::common::repo;
use crate::common::{manylight, scratch};
use glam::Vec3;
use manylight::scene::{Overrides, Scene};
use std::path::{Path, PathBuf};

/// A camera whose camera-to-world keeps pbrt's left-handed frame as a right-handed view
/// (no mirroring): world coordinates come through unchanged.
const CAM: &str =
    "Scale -1 1 1\nLookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\n\
Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8\n";

const TRI: &str =
    "Shape \"trianglemesh\" \"point3 P\" [1 0 0  0 1 0  0 0 1] \"integer indices\" [0 1 2]\n";

pub(crate) fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).expect("dir");
    }
    std::fs::write(&p, text).expect("write");
    p
}

/// Loads `text` written as `dir/name` (the extension picks the importer).
pub(crate) fn load_as(dir: &Path, name: &str, text: &str) -> manylight::util::error::Result<Scene> {
    Scene::load(&write(dir, name, text), &Overrides::default())
}

/// [`load_as`] in the scratch directory of `test`, which must load.
pub(crate) fn load_ok(test: &str, name: &str, text: &str) -> Scene {
    let dir = scratch(test);
    match load_as(&dir, name, text) {
        Ok(s) => s,
        Err(e) => panic!("{test}: {e}"),
    }
}

fn load_in(dir: &Path, text: &str) -> manylight::util::error::Result<Scene> {
    load_as(dir, "scene.pbrt", text)
}

fn load(test: &str, text: &str) -> Scene {
    load_ok(test, "scene.pbrt", text)
}

pub(crate) fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

pub(crate) fn has_warning(s: &Scene, needle: &str) -> bool {
    s.warnings.iter().any(|w| w.contains(needle))
}

#[test]
fn transforms_compose_like_hand_computed_matrices() {
    // T(1,2,3)·S(2)·Rz(90°): x → (0,1,0) → (0,2,0) → (1,4,3), and so on.
    let s = load(
        "pbrt_trs",
        &format!("{CAM}WorldBegin\nTranslate 1 2 3\nScale 2 2 2\nRotate 90 0 0 1\n{TRI}"),
    );
    let want = [
        Vec3::new(1.0, 4.0, 3.0),
        Vec3::new(-1.0, 2.0, 3.0),
        Vec3::new(1.0, 2.0, 5.0),
    ];
    for (p, w) in s.positions().iter().zip(want) {
        assert!(close(*p, w), "{p} vs {w}");
    }
    // Transform (column-major, translation last) then ConcatTransform: T(5,6,7)·S(2).
    let s = load(
        "pbrt_matrix",
        &format!(
            "{CAM}WorldBegin\nTransform [1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1]\n\
             ConcatTransform [2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1]\n{TRI}"
        ),
    );
    assert!(
        close(s.positions()[0], Vec3::new(7.0, 6.0, 7.0)),
        "{}",
        s.positions()[0]
    );
    // A named coordinate system comes back after Identity.
    let s = load(
        "pbrt_coordsys",
        &format!(
            "{CAM}WorldBegin\nTranslate 0 0 -3\nCoordinateSystem \"here\"\nIdentity\n\
             Translate 100 0 0\nCoordSysTransform \"here\"\n{TRI}"
        ),
    );
    assert!(
        close(s.positions()[0], Vec3::new(1.0, 0.0, -3.0)),
        "{}",
        s.positions()[0]
    );
}

#[test]
fn attributes_restore_transform_and_material() {
    let s = load(
        "pbrt_attributes",
        &format!(
            "{CAM}WorldBegin\nAttributeBegin\nTranslate 10 0 0\n\
             Material \"diffuse\" \"rgb reflectance\" [1 0 0]\n{TRI}AttributeEnd\n{TRI}"
        ),
    );
    assert!(close(s.positions()[0], Vec3::new(11.0, 0.0, 0.0)));
    assert!(close(s.positions()[3], Vec3::new(1.0, 0.0, 0.0)));
    let kd = |t: usize| s.materials()[s.shading()[t].material as usize].kd;
    assert_eq!(kd(0), Vec3::new(1.0, 0.0, 0.0));
    assert_eq!(kd(1), Vec3::splat(0.5), "pbrt's default material");
}

#[test]
fn reverse_orientation_decides_the_emitting_side() {
    // Winding normal of this quad is +y.
    let light = "AreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n\
                 Shape \"trianglemesh\" \"point3 P\" [0 0 0  0 0 1  1 0 1  1 0 0] \"integer indices\" [0 1 2 0 2 3]\n";
    let s = load("pbrt_front", &format!("{CAM}WorldBegin\n{light}"));
    assert_eq!(s.emitters().len(), 2);
    assert!(s.emitters().iter().all(|e| close(e.normal, Vec3::Y)));
    let s = load(
        "pbrt_reverse",
        &format!("{CAM}WorldBegin\nReverseOrientation\n{light}"),
    );
    assert!(s.emitters().iter().all(|e| close(e.normal, -Vec3::Y)));
    // Normals given: they decide, whatever the winding.
    let s = load(
        "pbrt_by_normals",
        &format!(
            "{CAM}WorldBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n\
             Shape \"trianglemesh\" \"point3 P\" [0 0 0  0 0 1  1 0 1] \"integer indices\" [0 1 2]\n\
             \"normal N\" [0 -1 0 0 -1 0 0 -1 0]\n"
        ),
    );
    assert!(close(s.emitters()[0].normal, -Vec3::Y));
}

#[test]
fn object_instances_are_flattened() {
    let s = load(
        "pbrt_instances",
        &format!(
            "{CAM}WorldBegin\nObjectBegin \"tri\"\nTranslate 0 1 0\n{TRI}ObjectEnd\n\
             AttributeBegin\nTranslate 5 0 0\nObjectInstance \"tri\"\nAttributeEnd\n\
             ObjectInstance \"tri\"\n"
        ),
    );
    assert_eq!(s.indices().len(), 2);
    assert!(
        close(s.positions()[0], Vec3::new(6.0, 1.0, 0.0)),
        "{}",
        s.positions()[0]
    );
    assert!(
        close(s.positions()[3], Vec3::new(1.0, 1.0, 0.0)),
        "{}",
        s.positions()[3]
    );
}

#[test]
fn options_map_to_camera_spp_and_bounces() {
    let text = "Scale -1 1 1\nLookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 30\n\
                Film \"rgb\" \"integer xresolution\" 20 \"integer yresolution\" 40\n\
                Sampler \"halton\" \"integer pixelsamples\" 8\nIntegrator \"path\" \"integer maxdepth\" 3\nWorldBegin\n";
    let s = load("pbrt_options", text);
    assert_eq!(
        (s.camera.width, s.camera.height, s.spp, s.vpl.max_bounces),
        (20, 40, 8, 2)
    );
    // fov spans the shorter (horizontal) axis of a portrait image.
    let want = 2.0 * ((15f32).to_radians().tan() * 2.0).atan().to_degrees();
    assert!(
        (s.camera.fov_y - want).abs() < 1e-3,
        "{} vs {want}",
        s.camera.fov_y
    );
    let dir = scratch("pbrt_options_flags");
    let ov = Overrides {
        width: Some(10),
        height: Some(10),
        spp: Some(2),
        bounces: Some(7),
        ..Overrides::default()
    };
    let s = Scene::load(&write(&dir, "scene.pbrt", text), &ov).expect("scene");
    assert_eq!((s.camera.width, s.spp, s.vpl.max_bounces), (10, 2, 7));
    assert!(
        (s.camera.fov_y - 30.0).abs() < 1e-4,
        "square: fov is vertical"
    );
}

#[test]
fn plain_lookat_is_mirrored_as_pbrt_renders_it() {
    // pbrt's camera +x is up × view: with this LookAt a triangle at world +x is seen on
    // the image's left.
    let s = load(
        "pbrt_mirror",
        &format!(
            "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\n\
             Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8\nWorldBegin\n\
             Translate 2 0 0\n{TRI}"
        ),
    );
    // The world coordinate system is the (mirrored) world the shapes are placed in.
    let t = load(
        "pbrt_mirror_world",
        &format!(
            "LookAt 0 0 10  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\nWorldBegin\n\
             Translate 7 7 7\nCoordSysTransform \"world\"\nTranslate 2 0 0\n{TRI}"
        ),
    );
    assert_eq!(s.positions(), t.positions());
    let c = &s.camera;
    let centre = (s.positions()[0] + s.positions()[1] + s.positions()[2]) / 3.0;
    let to = (centre - c.position).normalize();
    let left = c.ray(0.5, 4.0).dir;
    let right = c.ray(7.5, 4.0).dir;
    assert!(
        left.dot(to) > right.dot(to),
        "the triangle must be on the left"
    );
}

#[test]
fn materials_map_onto_lambert_and_phong_with_warnings() {
    let s = load(
        "pbrt_materials",
        &format!(
            "{CAM}WorldBegin\n\
             MakeNamedMaterial \"al\" \"string type\" \"conductor\" \"spectrum eta\" \"metal-Al-eta\"\n\
               \"spectrum k\" \"metal-Al-k\" \"float roughness\" 0.01\n\
             MakeNamedMaterial \"coat\" \"string type\" \"coateddiffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n\
             MakeNamedMaterial \"glass\" \"string type\" \"dielectric\"\n\
             MakeNamedMaterial \"hair\" \"string type\" \"hair\"\n\
             MakeNamedMaterial \"mirror\" \"string type\" \"conductor\" \"rgb reflectance\" [0.9 0.8 0.7]\n\
             MakeNamedMaterial \"pane\" \"string type\" \"thindielectric\" \"float eta\" 1.33\n\
             NamedMaterial \"al\"\n{TRI}NamedMaterial \"coat\"\n{TRI}NamedMaterial \"glass\"\n{TRI}\
             NamedMaterial \"hair\"\n{TRI}NamedMaterial \"mirror\"\n{TRI}NamedMaterial \"pane\"\n{TRI}"
        ),
    );
    let m = |t: usize| &s.materials()[s.shading()[t].material as usize];
    // Aluminium's normal-incidence reflectance from its RGB eta and k.
    let f0 = |n: f32, k: f32| ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
    assert!(
        (m(0).ks.x - f0(1.65746, 9.223869)).abs() < 1e-4,
        "{}",
        m(0).ks
    );
    assert_eq!(m(0).kd, Vec3::ZERO);
    // roughness 0.01 remapped: α = 0.1, Blinn exponent 198, Phong about a quarter.
    assert!((m(0).ns - 49.5).abs() < 0.1, "{}", m(0).ns);
    // A grey substrate under a glass coat (η 1.5), through Egan & Hilgeman's fit (1979) of
    // the coat's internal diffuse reflectance: the coat reflects F̄ = 1 − η²(1 − F̄ᵢ) and the
    // substrate's light escapes after internal reflections, (1 − F̄)·ρ(1 − F̄ᵢ)/(1 − ρF̄ᵢ).
    let fi = -1.440 / 2.25 + 0.710 / 1.5 + 0.668 + 0.0636 * 1.5;
    let f = 1.0 - 2.25 * (1.0 - fi);
    let kd = (1.0 - f) * 0.5 * (1.0 - fi) / (1.0 - 0.5 * fi);
    assert!(
        (m(1).ks.x - f).abs() < 2e-3 && (m(1).kd.x - kd).abs() < 2e-3,
        "coat {} (fit {f}), substrate {} (fit {kd})",
        m(1).ks,
        m(1).kd
    );
    // Smooth dielectrics and conductors are specular surfaces paths pass through.
    use manylight::scene::Specular;
    assert_eq!((m(2).kd, m(2).ks), (Vec3::ZERO, Vec3::ZERO));
    assert_eq!(
        m(2).specular,
        Some(Specular::Glass {
            eta: 1.5,
            thin: false
        })
    );
    assert_eq!(m(3).kd, Vec3::splat(0.5));
    assert_eq!(
        m(4).specular,
        Some(Specular::Mirror {
            f0: Vec3::new(0.9, 0.8, 0.7)
        })
    );
    assert_eq!((m(4).kd, m(4).ks), (Vec3::ZERO, Vec3::ZERO));
    assert_eq!(
        m(5).specular,
        Some(Specular::Glass {
            eta: 1.33,
            thin: true
        })
    );
    assert_eq!(m(0).specular, None);
    assert!(has_warning(
        &s,
        "scene.pbrt:11: approximated: smooth conductor as a mirror"
    ));
    assert!(has_warning(&s, "\"hair\" unsupported"));
    let summary = s.warnings.last().expect("summary");
    assert!(
        summary.contains("approximations:") && summary.contains("coateddiffuse"),
        "{summary}"
    );
}

#[test]
fn textures_load_scale_or_fall_back_with_a_warning() {
    let dir = scratch("pbrt_textures");
    image::RgbImage::from_pixel(2, 2, image::Rgb([255, 255, 255]))
        .save(dir.join("white.png"))
        .expect("png");
    let s = load_in(
        &dir,
        &format!(
            "{CAM}WorldBegin\nTexture \"w\" \"spectrum\" \"imagemap\" \"string filename\" \"white.png\"\n\
             Texture \"half\" \"spectrum\" \"scale\" \"texture tex\" \"w\" \"float scale\" 0.5\n\
             Texture \"gone\" \"spectrum\" \"imagemap\" \"string filename\" \"missing.tga\"\n\
             Material \"diffuse\" \"texture reflectance\" \"half\"\n{TRI}\
             Material \"diffuse\" \"texture reflectance\" \"gone\"\n{TRI}"
        ),
    )
    .expect("scene");
    let m0 = &s.materials()[s.shading()[0].material as usize];
    let tex = &s.textures()[m0.kd_texture.expect("textured") as usize];
    assert!(tex.texels.iter().all(|t| close(*t, Vec3::splat(0.5))));
    let m1 = &s.materials()[s.shading()[1].material as usize];
    assert_eq!((m1.kd_texture, m1.kd), (None, Vec3::splat(0.5)));
    assert!(has_warning(&s, "scene.pbrt:8:") && has_warning(&s, "missing.tga"));
    // With --strict it is an error naming the statement and the file.
    let out = manylight()
        .args(["info", "--strict"])
        .arg(dir.join("scene.pbrt"))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scene.pbrt:8") && err.contains("missing.tga"),
        "{err}"
    );
    // A render goes on without it, and the absent file is not among the hashed inputs.
    let scene = dir.join("scene.pbrt");
    let out = manylight()
        .arg("render")
        .arg(&scene)
        .args(["-q", "--vpls", "100", "-o"])
        .arg(dir.join("out.exr"))
        .arg("--stats")
        .arg(dir.join("out.json"))
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stats = std::fs::read_to_string(dir.join("out.json")).expect("stats");
    assert!(
        stats.contains("white.png") && !stats.contains("missing.tga"),
        "{stats}"
    );
}

#[test]
fn lights_take_scale_power_and_blackbody() {
    let s = load(
        "pbrt_lights",
        &format!(
            "{CAM}WorldBegin\n\
             LightSource \"point\" \"point3 from\" [1 2 3] \"rgb I\" [1 1 1] \"float power\" 100\n\
             AttributeBegin\nTranslate 0 5 0\nLightSource \"spot\" \"point3 to\" [0 -1 0] \"float coneangle\" 40 \"float conedelta\" 10 \"float scale\" 2\nAttributeEnd\n\
             LightSource \"distant\" \"point3 from\" [0 1 0] \"point3 to\" [0 0 0] \"blackbody L\" 6500\n\
             LightSource \"infinite\" \"rgb L\" [0.5 0.5 0.5]\n"
        ),
    );
    let p = &s.point_lights()[0];
    assert!(close(p.position, Vec3::new(1.0, 2.0, 3.0)));
    let y = manylight::math::luminance(p.intensity);
    assert!(
        (y - 100.0 / (4.0 * std::f32::consts::PI)).abs() < 1e-3,
        "{y}"
    );
    let sp = &s.spot_lights()[0];
    assert!(close(sp.position, Vec3::new(0.0, 5.0, 0.0)) && close(sp.direction, -Vec3::Y));
    assert!((sp.cos_outer - 40f32.to_radians().cos()).abs() < 1e-6);
    assert!((sp.cos_inner - 30f32.to_radians().cos()).abs() < 1e-6);
    assert_eq!(sp.intensity, Vec3::splat(2.0));
    let d = &s.directional[0];
    assert!(close(d.direction, -Vec3::Y), "travels from `from` to `to`");
    assert!((manylight::math::luminance(d.irradiance) - 1.0).abs() < 0.02);
    assert!(s.environment().is_some());
}

#[test]
fn spheres_disks_and_bilinear_patches_become_triangles() {
    let s = load(
        "pbrt_shapes",
        &format!(
            "{CAM}WorldBegin\nShape \"sphere\" \"float radius\" 2\n\
             AttributeBegin\nTranslate 0 0 5\nShape \"disk\" \"float radius\" 1\nAttributeEnd\n\
             Shape \"bilinearmesh\" \"point3 P\" [0 0 9  1 0 9  0 1 9  1 1 9]\n"
        ),
    );
    let (mut sphere, mut disk, mut patch) = (0, 0, 0);
    for t in 0..s.indices().len() as u32 {
        let [a, b, c] = s.triangle(t);
        match a.z {
            z if z >= 8.9 => patch += 1,
            z if (z - 5.0).abs() < 1e-6 && (b.z - 5.0).abs() < 1e-6 && (c.z - 5.0).abs() < 1e-6 => {
                disk += 1
            }
            _ => {
                sphere += 1;
                assert!([a, b, c].iter().all(|p| (p.length() - 2.0).abs() < 1e-4));
                // The radius is in the transform of a shared unit sphere: the winding and
                // the shading normals still face outward, and the normals are unit.
                let n = (b - a).cross(c - a);
                if n.length() > 1e-6 {
                    assert!(n.dot(a + b + c) > 0.0, "triangle {t} faces inward");
                }
                let ns = s.shading()[t as usize].normals.expect("sphere normals");
                for (p, n) in [a, b, c].iter().zip(ns) {
                    assert!(
                        (n.length() - 1.0).abs() < 1e-4 && close(n, *p / 2.0),
                        "{n} at {p}"
                    );
                }
            }
        }
        if (a.z - 5.0).abs() < 1e-6 {
            assert!((b - a).cross(c - a).z > 0.0, "disk faces +z");
            assert!([a, b, c].iter().all(|p| p.truncate().length() < 1.0 + 1e-5));
        }
    }
    assert_eq!(patch, 2);
    assert!(disk >= 16 && sphere >= 64, "{disk} {sphere}");
}

/// A unit quad as a PLY of `format` with normals and uvs.
fn ply_quad(format: &str) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
         property float s\nproperty float t\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    let verts = [
        [0f32, 0.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0, 1.0, 1.0],
        [0.0, 1.0, 0.0, 0.0, 1.0],
    ];
    for v in verts {
        let vals = [v[0], v[1], v[2], 0.0, 0.0, 1.0, v[3], v[4]];
        match format {
            "ascii" => b.extend(format!("{}\n", vals.map(|x| x.to_string()).join(" ")).bytes()),
            "binary_little_endian" => vals.iter().for_each(|x| b.extend(x.to_le_bytes())),
            _ => vals.iter().for_each(|x| b.extend(x.to_be_bytes())),
        }
    }
    match format {
        "ascii" => b.extend(b"4 0 1 2 3\n"),
        "binary_little_endian" => {
            b.push(4);
            (0i32..4).for_each(|i| b.extend(i.to_le_bytes()));
        }
        _ => {
            b.push(4);
            (0i32..4).for_each(|i| b.extend(i.to_be_bytes()));
        }
    }
    b
}

#[test]
fn ply_meshes_of_every_encoding_load_with_quads_split() {
    let dir = scratch("pbrt_ply");
    let mut text = format!("{CAM}WorldBegin\n");
    for (k, f) in ["ascii", "binary_little_endian", "binary_big_endian"]
        .iter()
        .enumerate()
    {
        std::fs::write(dir.join(format!("q{k}.ply")), ply_quad(f)).expect("ply");
        text += &format!("AttributeBegin\nTranslate 0 0 {k}\nShape \"plymesh\" \"string filename\" \"q{k}.ply\"\nAttributeEnd\n");
    }
    let s = load_in(&dir, &text).expect("scene");
    assert_eq!(s.indices().len(), 6);
    for k in 0..3 {
        let t = 2 * k;
        let [a, b, c] = s.triangle(t as u32);
        assert!(close(a, Vec3::new(0.0, 0.0, k as f32)) && close(b, Vec3::new(1.0, 0.0, k as f32)));
        assert!(close(c, Vec3::new(1.0, 1.0, k as f32)));
        let sh = &s.shading()[t];
        assert_eq!(sh.uvs[2], glam::Vec2::new(1.0, 1.0));
        assert!(sh.normals.is_some_and(|n| close(n[0], Vec3::Z)));
    }
    assert!(s
        .mesh_files()
        .iter()
        .all(|(p, _)| p.extension().is_some_and(|e| e == "ply")));
    assert_eq!(
        s.vertex_source(5).map(|(p, i)| (p.ends_with("q1.ply"), i)),
        Some((true, 1))
    );
}

#[test]
fn missing_ply_names_the_mesh_and_the_statement() {
    let dir = scratch("pbrt_missing_ply");
    let e = load_in(
        &dir,
        &format!("{CAM}WorldBegin\n\nShape \"plymesh\" \"string filename\" \"nope.ply\"\n"),
    )
    .err()
    .expect("error")
    .to_string();
    assert!(e.contains("scene.pbrt:7") && e.contains("nope.ply"), "{e}");
    // A broken PLY names the PLY itself.
    std::fs::write(
        dir.join("bad.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 9\n",
    )
    .expect("ply");
    let e = load_in(
        &dir,
        &format!("{CAM}WorldBegin\nShape \"plymesh\" \"string filename\" \"bad.ply\"\n"),
    )
    .err()
    .expect("error")
    .to_string();
    assert!(e.contains("bad.ply"), "{e}");
}

/// Loads `text` as `dir/scene.pbrt` with `--lenient`.
fn load_lenient(dir: &Path, text: &str) -> manylight::util::error::Result<Scene> {
    let ov = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    Scene::load(&write(dir, "scene.pbrt", text), &ov)
}

/// The error of loading `text` as `dir/scene.pbrt`, which must fail.
fn load_err(dir: &Path, text: &str) -> String {
    match load_in(dir, text) {
        Ok(_) => panic!("loaded: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn lenient_turns_unknown_statements_and_parameters_into_warnings() {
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
fn misspelt_directive_is_an_error_naming_file_and_line() {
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
fn scene_description_outside_the_world_block_is_an_error() {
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
fn object_instance_inside_an_object_definition_is_an_error() {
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
fn misspelt_parameter_names_the_parameter_and_the_shape() {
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
fn undefined_texture_is_an_error() {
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
fn named_materials_resolve_after_the_whole_scene_is_read() {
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
fn byte_order_marks_are_skipped() {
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
fn including_a_text_file_is_refused_with_a_short_escaped_excerpt() {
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
fn truncated_ply_names_the_scene_statement_and_the_ply() {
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
fn malformed_scenes_exit_2_naming_file_and_line() {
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
fn includes_are_relative_to_the_including_file() {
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

#[test]
fn bundled_pbrt_cornell_box_matches_its_obj_twin() {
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
fn infinite_light_image_is_resampled_from_the_equal_area_square() {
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
fn the_camera_medium_becomes_the_scene_medium() {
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
fn two_sided_area_lights_emit_from_both_faces() {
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
fn undecodable_files_the_scene_names_are_inputs_an_output_may_not_overwrite() {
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
fn every_parameter_pbrt_v4_defines_is_consumed() {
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
fn a_parameter_given_twice_is_an_error_saying_so() {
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
fn what_pbrt_v4_refuses_is_refused_at_its_line() {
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
fn texel_bounds_hold_after_invert_and_scale() {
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
fn include_errors_name_the_include_statement() {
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
