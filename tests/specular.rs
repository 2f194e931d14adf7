//! Specular chains: camera rays through glass and off mirrors against closed forms and
//! mirrored geometry, light paths through glass against the Fresnel transmittance.

use crate::common::scratch;
use crate::common::Prepared;
use crate::pbrt::write;
use glam::Vec3;
use manylight::scene::{Overrides, Scene};

const FILM: &str = "Film \"rgb\" \"integer xresolution\" 24 \"integer yresolution\" 24\n";

/// A quad at height `z` spanning ±`h`, its pbrt normal `+z` (`up`) or `−z`.
fn quad(z: f32, h: f32, up: bool) -> String {
    let idx = if up { "0 1 2 0 2 3" } else { "0 2 1 0 3 2" };
    format!(
        "Shape \"trianglemesh\" \"point3 P\" [-{h} -{h} {z}  {h} -{h} {z}  {h} {h} {z}  -{h} {h} {z}] \
         \"integer indices\" [{idx}]\n"
    )
}

fn load(test: &str, text: &str, ov: &Overrides) -> Scene {
    let path = write(&scratch(test), "scene.pbrt", text);
    match Scene::load(&path, ov) {
        Ok(s) => s,
        Err(e) => panic!("{test}: {e}"),
    }
}

/// Unpolarised Fresnel reflectance from air into index `eta` at incidence `cos_i`
/// (written out here, independently of the renderer's).
fn fresnel(cos_i: f64, eta: f64) -> f64 {
    let sin_t = (1.0 - cos_i * cos_i).sqrt() / eta;
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// An emitter of radiance 1 seen through a sheet of glass at near-normal incidence: a thin
/// pane and a solid slab (two interfaces, inter-reflections between them) both pass
/// `(1 − R)/(1 + R)` of it, `R` the single-interface Fresnel reflectance (the geometric
/// series `T²(1 + R² + R⁴ + …)`; the slab's `1/η²` entering and `η²` leaving cancel).
/// An emitter at the bottom of the glass (`immersed`) is seen with `(1 − R)/η²`: radiance
/// crossing into a denser medium is compressed into a smaller solid angle.
#[test]
fn emission_through_a_pane_and_a_slab_follows_fresnel() {
    for (name, glass) in [
        (
            "specular_immersed",
            format!(
                "Material \"dielectric\" \"float eta\" 1.5\n{}",
                quad(0.0, 50.0, true)
            ),
        ),
        (
            "specular_pane",
            format!(
                "Material \"thindielectric\" \"float eta\" 1.5\n{}",
                quad(0.0, 50.0, true)
            ),
        ),
        (
            "specular_slab",
            format!(
                "Material \"dielectric\" \"float eta\" 1.5\n{}{}",
                quad(0.0, 50.0, true),
                quad(-1.0, 50.0, false)
            ),
        ),
    ] {
        let text = format!(
            "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 20\n{FILM}\
             WorldBegin\n{glass}AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n\
             Material \"diffuse\" \"rgb reflectance\" [0 0 0]\n{}AttributeEnd\n",
            quad(-5.0, 50.0, true)
        );
        let p = Prepared::new(load(name, &text, &Overrides::default()));
        let g = p.inputs(1);
        let cam = &p.scene.camera;
        let (mut sum, mut expected) = (0.0f64, 0.0f64);
        for y in 0..cam.height {
            for x in 0..cam.width {
                let cos = cam.ray(x as f32 + 0.5, y as f32 + 0.5).dir.z.abs() as f64;
                let r = fresnel(cos, 1.5);
                let want = if name == "specular_immersed" {
                    (1.0 - r) / 2.25
                } else {
                    (1.0 - r) / (1.0 + r)
                };
                let got = g.gather.emitted[y * cam.width + x];
                if name != "specular_slab" {
                    // One branch each way, no choice: exact per pixel.
                    assert!(
                        (got - Vec3::splat(want as f32)).abs().max_element() < 1e-4,
                        "{name} ({x}, {y}): {got} against {want}"
                    );
                }
                sum += got.x as f64;
                expected += want;
            }
        }
        // The slab's inter-reflections past the split interfaces are chosen at random;
        // they carry about T²R² ≈ 0.15% of the light.
        let rel = sum / expected - 1.0;
        assert!(rel.abs() < 5e-4, "{name}: mean off by {rel:e}");
    }
}

/// A mirror (`f0` = 1, so Fresnel is 1 at every angle) shows the lit plane behind the
/// camera exactly as a camera sees the plane and light reflected through the mirror's
/// plane with the mirror removed (direct light only: light reflected by the mirror onto the
/// plane is a caustic, which VPLs do not show).
#[test]
fn a_mirror_shows_the_mirrored_scene() {
    let head = format!(
        "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 30\n{FILM}WorldBegin\n"
    );
    let plane = |z: f32, up: bool| {
        format!(
            "AttributeBegin\nMaterial \"diffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n{}AttributeEnd\n",
            quad(z, 20.0, up)
        )
    };
    let light = |z: f32| {
        format!("LightSource \"point\" \"point3 from\" [1 0.5 {z}] \"rgb I\" [10 10 10]\n")
    };
    let mirrored = format!(
        "{head}AttributeBegin\nMaterial \"conductor\" \"rgb reflectance\" [1 1 1]\n{}AttributeEnd\n{}{}",
        quad(0.0, 60.0, true),
        plane(10.0, false),
        light(7.0)
    );
    let direct = format!("{head}{}{}", plane(-10.0, true), light(-7.0));
    let ov = Overrides {
        bounces: Some(0),
        ..Default::default()
    };
    let a = Prepared::new(load("specular_mirror", &mirrored, &ov));
    let b = Prepared::new(load("specular_direct", &direct, &ov));
    let (ga, gb) = (a.inputs(1), b.inputs(1));
    let (fa, fb) = (a.exact(&ga), b.exact(&gb));
    let mean = fb.pixels.iter().map(|p| p.x as f64).sum::<f64>() / fb.pixels.len() as f64;
    assert!(mean > 1e-3, "the plane is lit: {mean}");
    for (i, (pa, pb)) in fa.pixels.iter().zip(&fb.pixels).enumerate() {
        assert!(
            (*pa - *pb).abs().max_element() <= 1e-3 * pb.max_element().max(1e-3),
            "pixel {i}: {pa} through the mirror, {pb} direct"
        );
    }
}

/// Light paths from a distant light pass a thin pane above the floor: the floor's VPLs
/// carry `(1 − R)/(1 + R)` of the power they carry without the pane, and the pane itself
/// holds none.
#[test]
fn light_paths_pass_through_glass() {
    let text = |pane: bool| {
        format!(
            "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 30\n{FILM}WorldBegin\n\
             LightSource \"distant\" \"point3 from\" [0 0 10] \"point3 to\" [0 0 0] \"rgb L\" [1 1 1]\n\
             {}AttributeBegin\nMaterial \"diffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n{}AttributeEnd\n",
            if pane {
                format!("AttributeBegin\nMaterial \"thindielectric\"\n{}AttributeEnd\n", quad(1.0, 10.0, true))
            } else {
                String::new()
            },
            quad(0.0, 10.0, true)
        )
    };
    let ov = Overrides {
        vpls: Some(20_000),
        bounces: Some(1),
        ..Default::default()
    };
    let floor_power = |test: &str, pane: bool| {
        let scene = load(test, &text(pane), &ov);
        let vis = manylight::visibility::build(crate::common::fast_backend(), scene.geometry())
            .expect("backend");
        let (set, _) = manylight::light::generate_paths(&scene, vis.as_ref(), 20_000);
        assert!(
            set.oriented.iter().all(|v| v.position.z.abs() < 1e-3),
            "{test}: a VPL off the floor"
        );
        set.oriented
            .iter()
            .map(|v| v.intensity.x as f64)
            .sum::<f64>()
            / set.paths as f64
    };
    let (with, without) = (
        floor_power("specular_vpl_pane", true),
        floor_power("specular_vpl_open", false),
    );
    let r = fresnel(1.0, 1.5);
    let want = (1.0 - r) / (1.0 + r);
    // Binomial noise of 20,000 paths: about 0.2% here.
    assert!(
        (with / without - want).abs() < 0.01,
        "{with} / {without} = {} against {want}",
        with / without
    );
}
