//! `render --aovs`: the auxiliary layers of one EXR against a scene worked out by hand (a
//! camera facing a plane: its normal, its material's kd, the distance along each pixel's
//! ray, and the conventions where the rays miss), read back with the exr crate rather
//! than our reader; the image itself is unchanged by them; bad lists are refused.

use crate::common::{channel_bits, RunOk};
use crate::common::{manylight, scratch};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The plane z = −2 over x ∈ [−10, 0.1], y ∈ [−10, 10], facing +z, kd below.
const KD: [f32; 3] = [0.2, 0.5, 0.8];
const PLANE_Z: f32 = -2.0;
const PLANE_X1: f32 = 0.1;
const W: usize = 5;
const H: usize = 5;
const FOV_Y: f32 = 40.0;

/// A scene directory: the camera at the origin looking down −z (fov 40°, 5×5 pixels), the
/// plane, a point light between them; returns (dir, scene path).
fn plane_scene(test: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(test);
    let obj = format!(
        "mtllib plane.mtl\nusemtl paint\nv -10 -10 {z}\nv {x1} -10 {z}\nv {x1} 10 {z}\nv -10 10 {z}\n\
         f 1 2 3\nf 1 3 4\n",
        z = PLANE_Z,
        x1 = PLANE_X1
    );
    std::fs::write(dir.join("plane.obj"), obj).expect("obj");
    let mtl = format!("newmtl paint\nKd {} {} {}\n", KD[0], KD[1], KD[2]);
    std::fs::write(dir.join("plane.mtl"), mtl).expect("mtl");
    let scene = dir.join("scene.toml");
    let text = format!(
        "[camera]\nposition = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfov_y = {FOV_Y}\n\
         width = {W}\nheight = {H}\n\n[[mesh]]\nfile = \"plane.obj\"\n\n[[light]]\n\
         type = \"point\"\nposition = [-0.5, 0.2, -1.0]\nintensity = [1.0, 1.0, 1.0]\n\n\
         [vpl]\ncount = 20\n"
    );
    std::fs::write(&scene, text).expect("scene");
    (dir, scene)
}

/// Every channel of the first layer, by name, read with the exr crate.
pub(crate) fn channels(path: &Path) -> BTreeMap<String, Vec<f32>> {
    use exr::prelude::{ReadChannels, ReadLayers};
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .expect("read EXR");
    image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| {
            let name = String::from_utf8_lossy(c.name.bytes()).into_owned();
            (name, c.sample_data.values_as_f32().collect())
        })
        .collect()
}

/// The distance from the camera to the plane along the ray through the centre of pixel
/// (x, y): the direction is (u, v, −1) with u, v the pixel centre on the image plane at
/// distance 1 (tan of half the field of view at the edges).
fn depth_by_hand(x: usize, y: usize) -> f64 {
    let half_h = (f64::from(FOV_Y) / 2.0).to_radians().tan();
    let half_w = half_h * W as f64 / H as f64;
    let u = (2.0 * (x as f64 + 0.5) / W as f64 - 1.0) * half_w;
    let v = (1.0 - 2.0 * (y as f64 + 0.5) / H as f64) * half_h;
    -f64::from(PLANE_Z) * (u * u + v * v + 1.0).sqrt()
}

/// Columns 0–2 see the plane through every pixel; the plane ends at x = 0.1, so in
/// columns 3 and 4 the centre ray misses it (at z = −2 it is at x ≥ 2·0.4·tan 20° ≈ 0.29),
/// and every ray of column 4 does (x ≥ 2·0.6·tan 20° ≈ 0.44).
fn centre_hits(x: usize) -> bool {
    x <= 2
}

#[test]
fn layers_of_a_camera_facing_a_plane_are_known() {
    let (dir, scene) = plane_scene("aovs_plane");
    let render = |out: &str, extra: &[&str]| {
        manylight()
            .args([
                "render",
                "-q",
                "--method",
                "lightcuts",
                "--exact-below",
                "0",
            ])
            .arg(&scene)
            .args(["-o", out])
            .args(extra)
            .current_dir(&dir)
            .run_ok();
        channels(&dir.join(out))
    };
    let plain = render("plain.exr", &[]);
    let c = render(
        "aovs.exr",
        &[
            "--aovs",
            "depth,normal,albedo,cut,bound",
            "--bound-image",
            "bound.exr",
            "--stats",
            "stats.json",
        ],
    );
    let names: Vec<&str> = c.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "B", "G", "R", "albedo.B", "albedo.G", "albedo.R", "bound.Y", "cut.Y", "depth.Z",
            "normal.X", "normal.Y", "normal.Z"
        ]
    );
    // The image is the default layer, untouched by the extra ones.
    for ch in ["R", "G", "B"] {
        let bits = channel_bits;
        assert_eq!(bits(&c[ch]), bits(&plain[ch]), "{ch}");
    }
    assert!(plain["R"].iter().any(|&v| v > 0.0), "black image");
    let at = |name: &str, x: usize, y: usize| c[name][y * W + x];
    for y in 0..H {
        for x in 0..W {
            let p = format!("pixel ({x}, {y})");
            let (d, n) = (
                at("depth.Z", x, y),
                [
                    at("normal.X", x, y),
                    at("normal.Y", x, y),
                    at("normal.Z", x, y),
                ],
            );
            let albedo = [
                at("albedo.R", x, y),
                at("albedo.G", x, y),
                at("albedo.B", x, y),
            ];
            let (cut, bound) = (at("cut.Y", x, y), at("bound.Y", x, y));
            if centre_hits(x) {
                let want = depth_by_hand(x, y);
                assert!(
                    (f64::from(d) - want).abs() <= 1e-5 * want,
                    "{p}: depth {d}, by hand {want}"
                );
                assert_eq!(n, [0.0, 0.0, 1.0], "{p}: normal");
                assert_eq!(albedo, KD, "{p}: albedo");
                assert!(cut >= 1.0, "{p}: cut {cut}");
                assert!(bound.is_finite() && bound >= 0.0, "{p}: bound {bound}");
            } else {
                assert_eq!(d, f32::INFINITY, "{p}: a miss is at infinity");
                assert_eq!(n, [0.0; 3], "{p}: normal of a miss");
                assert_eq!(albedo, [0.0; 3], "{p}: albedo of a miss");
                assert_eq!((cut, bound), (0.0, 0.0), "{p}: no gather point, no cut");
            }
        }
    }
    // One gather point per hit pixel: the mean cut is the solver's counted mean, and the
    // bound layer is what --bound-image writes.
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("stats.json")).expect("stats"))
            .expect("json");
    let hits: Vec<usize> = (0..W * H).filter(|i| centre_hits(i % W)).collect();
    let mean_cut = hits.iter().map(|&i| f64::from(c["cut.Y"][i])).sum::<f64>() / hits.len() as f64;
    let counted = stats["avg_cut_size"].as_f64().expect("avg_cut_size");
    assert!((mean_cut - counted).abs() < 1e-9, "{mean_cut} vs {counted}");
    assert_eq!(channels(&dir.join("bound.exr"))["R"], c["bound.Y"]);
    assert!(c["bound.Y"].iter().any(|&b| b > 0.0), "no bound anywhere");
    // The centre pixel looks straight down the axis: the distance is the plane's.
    assert!((at("depth.Z", 2, 2) - 2.0).abs() < 1e-6);
    // Off-axis the distance along the ray exceeds the planar depth (not written as Z).
    assert!(at("depth.Z", 0, 0) > 2.1);

    // Anti-aliased: albedo and normal average the samples (interior columns see only the
    // plane, column 4 only misses); depth stays the centre ray's.
    let c4 = render("spp4.exr", &["--spp", "4", "--aovs", "albedo,normal,depth"]);
    for y in 0..H {
        for (x, seen) in [(0, 1.0), (1, 1.0), (4, 0.0)] {
            let i = y * W + x;
            for (k, ch) in ["albedo.R", "albedo.G", "albedo.B"].iter().enumerate() {
                let v = c4[*ch][i];
                assert!((v - KD[k] * seen).abs() < 1e-6, "({x}, {y}) {ch} {v}");
            }
            let n = [c4["normal.X"][i], c4["normal.Y"][i], c4["normal.Z"][i]];
            assert_eq!(n, [0.0, 0.0, seen], "({x}, {y}) normal");
        }
    }
    assert_eq!(
        c4["depth.Z"], c["depth.Z"],
        "depth is the centre ray's at any spp"
    );
}

#[test]
fn bad_aov_lists_are_refused() {
    let (dir, scene) = plane_scene("aovs_refused");
    for (args, needles) in [
        (
            vec!["--aovs", "albedo,speed"],
            vec![
                "unknown layer `speed`",
                "valid: cut, bound, albedo, normal, depth",
            ],
        ),
        (vec!["--aovs", ""], vec!["empty name", "valid:"]),
        (
            vec!["--method", "brute", "--aovs", "cut"],
            vec!["--aovs cut", "no cuts", "lightcuts or mdlc"],
        ),
        (
            vec!["--method", "mrcs", "--aovs", "normal,bound"],
            vec!["--aovs bound", "lightcuts or mdlc"],
        ),
    ] {
        let res = manylight()
            .args(["render", "-q"])
            .arg(&scene)
            .args(["-o", "bad.exr"])
            .args(&args)
            .current_dir(&dir)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
        assert!(!err.contains("panicked"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
    }
    assert!(!dir.join("bad.exr").exists());
}
