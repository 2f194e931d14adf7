//! Effects are simulated only where the scene asks for them: a thin lens focuses its rays
//! on the plane in focus, and the stats list exactly the effects a render simulated.

use crate::common::*;
use crate::common::{cornell_obj, manylight, scratch, CAMERA};
use glam::Vec3;

/// Every lens ray through a pixel meets the pinhole ray on the plane in focus, and leaves
/// from within the aperture.
#[test]
fn thin_lens_rays_meet_on_the_focus_plane() {
    let cam =
        camera(Vec3::new(0.0, 1.0, 5.0), Vec3::new(0.0, 1.0, 0.0), 32, 24).with_lens(0.2, 3.0);
    let forward = Vec3::new(0.0, 0.0, -1.0);
    for (px, py) in [(0.5, 0.5), (16.0, 12.0), (31.5, 3.25)] {
        let pin = cam.ray(px, py);
        let t = 3.0 / pin.dir.dot(forward);
        let focus = pin.origin + pin.dir * t;
        for k in 0..16 {
            let u = [(k % 4) as f32 / 4.0 + 0.1, (k / 4) as f32 / 4.0 + 0.1];
            let r = cam.ray_lens(px, py, u);
            assert!(
                (r.origin - cam.position).length() <= 0.2 + 1e-6,
                "origin outside the lens"
            );
            let s = (3.0 - (r.origin - cam.position).dot(forward)) / r.dir.dot(forward);
            let hit = r.origin + r.dir * s;
            assert!(
                (hit - focus).length() < 1e-4,
                "pixel ({px}, {py}): {hit} vs {focus}"
            );
        }
    }
    // Without an aperture the lens ray is the pinhole ray.
    let pin = camera(Vec3::new(0.0, 1.0, 5.0), Vec3::new(0.0, 1.0, 0.0), 32, 24);
    let (a, b) = (pin.ray(3.0, 4.0), pin.ray_lens(3.0, 4.0, [0.9, 0.1]));
    assert_eq!((a.origin, a.dir), (b.origin, b.dir));
}

fn stats_of(dir: &std::path::Path, extra_camera: &str, extra_flags: &[&str]) -> serde_json::Value {
    let text = format!(
        "{CAMERA}{extra_camera}[[mesh]]\nfile = \"CornellBox-Original.obj\"\n[vpl]\ncount = 200\n"
    );
    std::fs::write(dir.join("scene.toml"), text).expect("scene");
    let stats = dir.join("stats.json");
    manylight()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .arg("--out")
        .arg(dir.join("out.exr"))
        .arg("--stats")
        .arg(&stats)
        .args(extra_flags)
        .run_ok();
    serde_json::from_str(&std::fs::read_to_string(stats).expect("stats")).expect("json")
}

#[test]
fn stats_list_only_the_effects_simulated() {
    let dir = scratch("effects");
    cornell_obj(&dir);
    let plain = stats_of(&dir, "", &[]);
    assert_eq!(plain["effects"], serde_json::json!([]));
    assert_eq!(plain["gather_points"]["per_pixel"], 1.0);
    // A plain scene draws no lens, time or volume samples.
    for kind in ["lens_samples", "time_samples", "volume"] {
        assert_eq!(plain["gather_points"][kind], 0, "{kind}");
    }
    let all = stats_of(
        &dir,
        "aperture = 0.05\nfocus_distance = 6.0\n",
        &["--spp", "4"],
    );
    assert_eq!(
        all["effects"],
        serde_json::json!(["antialiasing", "depth_of_field"])
    );
    // Four camera samples per pixel; a few at the box's open front see nothing.
    let per_pixel = all["gather_points"]["per_pixel"].as_f64().expect("number");
    assert!((3.9..=4.0).contains(&per_pixel), "{per_pixel}");
    let lens = all["gather_points"]["lens_samples_per_pixel"]
        .as_f64()
        .expect("number");
    assert_eq!(lens, per_pixel, "every gather point went through the lens");
    assert_eq!(all["gather_points"]["time_samples"], 0);
    // A bad aperture is an input error with its line.
    let text = format!("{CAMERA}aperture = -1.0\n[[mesh]]\nfile = \"CornellBox-Original.obj\"\n");
    std::fs::write(dir.join("bad.toml"), text).expect("scene");
    let res = manylight()
        .arg("render")
        .arg(dir.join("bad.toml"))
        .arg("--out")
        .arg(dir.join("bad.exr"))
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&res.stderr).contains("bad.toml:8"));
}
