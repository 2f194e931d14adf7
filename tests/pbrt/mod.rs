//! The pbrt-v4 importer: each directive on a tiny scene, transforms against matrices
//! worked by hand, PLY bodies of every encoding, instancing, and the warnings and errors
//! that name the file and line.

use crate::common::repo;
use crate::common::{manylight, scratch};
use glam::Vec3;
use manylight::scene::{Overrides, Scene};
use std::path::{Path, PathBuf};

mod renders;
mod strictness;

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
