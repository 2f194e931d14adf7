//! `manylight diff` against a reference from another renderer: a reference k times the
//! image's size is box-filtered down, the block and mean-colour metrics against values
//! worked out by hand, and the side-by-side picture.

use crate::common::*;
use crate::common::{manylight, scratch};
use glam::Vec3;
use manylight::film::{write_exr, Film};
use std::path::Path;

fn film(w: usize, h: usize, f: impl Fn(usize, usize) -> Vec3) -> Film {
    let mut film = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            film.set(x, y, f(x, y));
        }
    }
    film
}

fn json(image: &Path, reference: &Path) -> (serde_json::Value, String) {
    let res = manylight()
        .arg("diff")
        .arg(image)
        .arg(reference)
        .arg("--json")
        .run_ok();
    let v = serde_json::from_slice(&res.stdout).expect("json");
    (v, String::from_utf8_lossy(&res.stderr).into_owned())
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// A reference at twice the size whose 2×2 blocks average to the image's pixels compares
/// with zero error; picking one pixel of each block instead of the mean would not.
#[test]
fn reference_of_twice_the_size_is_box_filtered() {
    let dir = scratch("diff_box_filter");
    // Multiples of 1/64 and offsets of ±1/4, ±1/8: every value and every block mean is
    // exact in f32.
    let p = |x: usize, y: usize| {
        let v = ((x + 7 * y) % 13 + 20) as f32 / 64.0;
        Vec3::new(v, 0.5 * v, 1.5 * v)
    };
    let offsets = [
        [0.25, -0.125, 0.125],
        [-0.25, 0.125, 0.25],
        [0.125, 0.125, -0.125],
        [-0.125, -0.125, -0.25],
    ];
    let image = film(6, 4, p);
    let reference = film(12, 8, |x, y| {
        p(x / 2, y / 2) + Vec3::from(offsets[(y % 2) * 2 + x % 2])
    });
    write_exr(&dir.join("image.exr"), &image, &[]).expect("write");
    write_exr(&dir.join("ref.exr"), &reference, &[]).expect("write");
    let (v, stderr) = json(&dir.join("image.exr"), &dir.join("ref.exr"));
    assert_eq!(v["reference_downsampled"].as_u64(), Some(2), "{v}");
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(6), Some(4))
    );
    for key in [
        "mean_rel_error",
        "max_rel_error",
        "rmse",
        "block8_mean_rel_error",
    ] {
        assert_eq!(v[key].as_f64(), Some(0.0), "{key}: {v}");
    }
    assert_eq!(f64s(&v["mean_rgb_rel_diff"]), [0.0; 3], "{v}");
    let notes: Vec<&str> = stderr.lines().collect();
    assert_eq!(notes.len(), 1, "{stderr}");
    assert!(
        notes[0].starts_with("manylight: note: reference ")
            && notes[0].contains("ref.exr 12x8 box-filtered 2x2 to 6x4"),
        "{stderr}"
    );
    // Same-size comparisons record no downsampling; --exact stays strict about sizes.
    let (same, stderr) = json(&dir.join("image.exr"), &dir.join("image.exr"));
    assert!(same["reference_downsampled"].is_null(), "{same}");
    assert!(stderr.is_empty(), "{stderr}");
    let res = manylight()
        .args(["diff", "--exact"])
        .arg(dir.join("image.exr"))
        .arg(dir.join("ref.exr"))
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
}

/// References of another shape are refused with exit code 2, naming both files and what
/// sizes are accepted, and write nothing.
#[test]
fn reference_of_another_ratio_is_refused() {
    let dir = scratch("diff_bad_ratio");
    write_exr(&dir.join("image.exr"), &Film::new(4, 4), &[]).expect("write");
    // 3:2 on both axes, then 3 across and 2 down.
    for (name, w, h) in [("ref32.exr", 6, 6), ("ref3x2.exr", 12, 8)] {
        write_exr(&dir.join(name), &Film::new(w, h), &[]).expect("write");
        let side = dir.join("side.png");
        let res = manylight()
            .arg("diff")
            .arg(dir.join("image.exr"))
            .arg(dir.join(name))
            .arg("--side-by-side")
            .arg(&side)
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&res.stderr);
        assert_eq!(res.status.code(), Some(2), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        for needle in [
            "image.exr",
            name,
            &format!("{w}×{h}"),
            "4×4",
            "k times",
            "8×8",
        ] {
            assert!(stderr.contains(needle), "{needle}: {stderr}");
        }
        assert!(!side.exists());
    }
    // A smaller reference keeps the plain size error.
    write_exr(&dir.join("small.exr"), &Film::new(2, 2), &[]).expect("write");
    let res = manylight()
        .arg("diff")
        .arg(dir.join("image.exr"))
        .arg(dir.join("small.exr"))
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("image is 4×4 but the reference is 2×2"),
        "{stderr}"
    );
}

/// Two 8×8 blocks: noise that cancels within a block, a bright pixel and a uniform 5% dip.
#[test]
fn block_error_and_mean_colour_difference_by_hand() {
    let dir = scratch("diff_blocks");
    // Reference: left block (0.5, 0.25, 0.25), RGB sum 1 per pixel; right block (1, 2, 1),
    // sum 4.
    let left = Vec3::new(0.5, 0.25, 0.25);
    let right = Vec3::new(1.0, 2.0, 1.0);
    let reference = film(16, 8, |x, _| if x < 8 { left } else { right });
    let image = film(16, 8, |x, y| {
        if x < 8 {
            // A ±0.1 checker on red (sums to 0 over the block) and +6.4 blue on one pixel.
            let checker = if (x + y) % 2 == 0 { 0.1 } else { -0.1 };
            let spike = if (x, y) == (3, 5) { 6.4 } else { 0.0 };
            left + Vec3::new(checker, 0.0, spike)
        } else {
            0.95 * right
        }
    });
    write_exr(&dir.join("image.exr"), &image, &[]).expect("write");
    write_exr(&dir.join("ref.exr"), &reference, &[]).expect("write");
    let (v, _) = json(&dir.join("image.exr"), &dir.join("ref.exr"));
    // Left block: |64 + 6.4 − 64| / 64 = 0.1; right: 0.05 · 256 / 256 = 0.05.
    let block = v["block8_mean_rel_error"].as_f64().expect("block error");
    assert!((block - 0.075).abs() < 1e-6, "{block}");
    // Reference means (0.75, 1.125, 0.625); image means: red (0.5 + 0.95) / 2 = 0.725,
    // green (0.25 + 1.9) / 2 = 1.075, blue (0.35 + 0.95) / 2 = 0.65.
    let expected = [-0.025 / 0.75, -0.05 / 1.125, 0.025 / 0.625];
    let got = f64s(&v["mean_rgb_rel_diff"]);
    for c in 0..3 {
        assert!(
            (got[c] - expected[c]).abs() < 1e-6,
            "{got:?} vs {expected:?}"
        );
    }
    assert!(v["reference_downsampled"].is_null(), "{v}");
    let res = manylight()
        .arg("diff")
        .arg(dir.join("image.exr"))
        .arg(dir.join("ref.exr"))
        .run_ok();
    let text = String::from_utf8_lossy(&res.stdout);
    for line in [
        "mean_rgb_rel_diff: -3.3333% -4.4444% +4.0000%",
        "block8_mean_rel_error: 0.075000",
        "reference_downsampled: no",
        "mean_rgb_b: 7.500000e-1 1.125000e0 6.250000e-1",
    ] {
        assert!(text.lines().any(|l| l == line), "{line}: {text}");
    }
}

/// `--side-by-side`: reference (box-filtered) | image | error, each at the image's size,
/// tone-mapped like `render --png`, the error coloured like `--error-image`.
#[test]
fn side_by_side_png_has_three_panels() {
    let dir = scratch("diff_side_by_side");
    // Reference 0.25 grey with a black pixel at (1, 0); the image has 0.75 at (0, 0), a
    // relative error of 3 · 0.5 / 0.75 = 2, red after × 16.
    let small = film(5, 3, |x, y| match (x, y) {
        (1, 0) => Vec3::ZERO,
        _ => Vec3::splat(0.25),
    });
    let mut image = small.clone();
    image.set(0, 0, Vec3::splat(0.75));
    let reference = film(10, 6, |x, y| small.get(x / 2, y / 2));
    write_exr(&dir.join("image.exr"), &image, &[]).expect("write");
    write_exr(&dir.join("ref.exr"), &reference, &[]).expect("write");
    let side = |exposure: &str| {
        let out = dir.join(format!("side{exposure}.png"));
        manylight()
            .arg("diff")
            .arg(dir.join("image.exr"))
            .arg(dir.join("ref.exr"))
            .args(["--exposure", exposure, "--side-by-side"])
            .arg(&out)
            .run_ok();
        image::open(&out).expect("png").to_rgb8()
    };
    let png = side("0");
    assert_eq!(png.dimensions(), (15, 3));
    // sRGB of 0.25: 1.055 · 0.25^(1/2.4) − 0.055 = 0.5371 → code 137.
    let px = |x: u32, y: u32| png.get_pixel(x, y).0;
    assert_eq!(px(0, 0), [137; 3], "reference panel");
    assert_eq!(px(1, 0), [0; 3], "reference panel");
    assert_eq!(px(5, 0), [225; 3], "image panel: sRGB of 0.75");
    assert_eq!(px(7, 2), [137; 3], "image panel");
    assert_eq!(px(10, 0), [255, 0, 0], "error panel");
    assert_eq!(px(11, 0), [0; 3], "error panel");
    assert_eq!(px(14, 2), [0; 3], "error panel");
    // Two stops brighter: 0.25 · 4 = 1.
    let bright = side("2");
    assert_eq!(bright.get_pixel(2, 1).0, [255; 3]);
    assert_eq!(bright.get_pixel(12, 1).0, [0; 3]);
    // --exposure only means something with --side-by-side.
    let res = manylight()
        .arg("diff")
        .arg(dir.join("image.exr"))
        .arg(dir.join("ref.exr"))
        .args(["--exposure", "1"])
        .output()
        .expect("run");
    assert_eq!(res.status.code(), Some(2));
}

/// Every metric is a finite number, also against an all-black reference and for values
/// near the largest `f32`: the text report says no `NaN` or `inf`, and the JSON has a
/// number (never `null`) wherever a metric is defined.
#[test]
fn metrics_are_finite_for_black_references_and_huge_values() {
    let dir = scratch("diff_finite");
    let big = f32::MAX / 2.0;
    let max = f32::MAX;
    let cases: [(&str, Film, Film); 8] = [
        (
            "max vs -max",
            film(9, 7, |_, _| Vec3::splat(max)),
            film(9, 7, |_, _| Vec3::splat(-max)),
        ),
        (
            "max vs black",
            film(9, 7, |x, _| Vec3::new(max, 0.0, x as f32)),
            film(9, 7, |_, _| Vec3::ZERO),
        ),
        (
            "black vs max",
            film(9, 7, |_, _| Vec3::ZERO),
            film(9, 7, |x, _| {
                Vec3::new(max, max, if x > 3 { max } else { 1.0 })
            }),
        ),
        (
            "black vs black",
            film(9, 7, |_, _| Vec3::ZERO),
            film(9, 7, |_, _| Vec3::ZERO),
        ),
        (
            "lit vs black",
            film(9, 7, |x, y| Vec3::splat((x + y) as f32)),
            film(9, 7, |_, _| Vec3::ZERO),
        ),
        (
            "huge vs huge",
            film(9, 7, |x, _| Vec3::splat(big * (1.0 - x as f32 / 20.0))),
            film(9, 7, |_, _| Vec3::splat(big)),
        ),
        (
            "huge vs black",
            film(9, 7, |_, _| Vec3::splat(big)),
            film(9, 7, |_, _| Vec3::ZERO),
        ),
        (
            "tiny vs huge",
            film(9, 7, |_, _| Vec3::splat(1e-30)),
            film(9, 7, |x, y| {
                Vec3::splat(if (x + y) % 2 == 0 { big } else { 0.0 })
            }),
        ),
    ];
    for (i, (what, a, b)) in cases.iter().enumerate() {
        let (pa, pb) = (dir.join(format!("a{i}.exr")), dir.join(format!("b{i}.exr")));
        write_exr(&pa, a, &[]).expect("write");
        write_exr(&pb, b, &[]).expect("write");
        let text = manylight().arg("diff").arg(&pa).arg(&pb).run_ok();
        let text = String::from_utf8_lossy(&text.stdout).to_lowercase();
        assert!(
            !text.contains("nan") && !text.contains("inf"),
            "{what}: non-finite metric in\n{text}"
        );
        let (v, _) = json(&pa, &pb);
        // A black reference scales the errors by the image's own mean brightness.
        let mean = v["mean_rel_error"].as_f64().unwrap_or(f64::NAN);
        match *what {
            "black vs black" => assert_eq!(mean, 0.0, "{what}"),
            "lit vs black" => assert!((mean - 100.0).abs() < 1e-9, "{what}: {mean}"),
            _ => {}
        }
        let obj = v.as_object().expect("object");
        for (key, value) in obj {
            let numbers: Vec<&serde_json::Value> = match value {
                serde_json::Value::Array(a) => a.iter().collect(),
                v => vec![v],
            };
            for n in numbers {
                let optional = key == "reference_downsampled"
                    || (!manylight::film::flip::AVAILABLE && key.ends_with("flip"));
                let defined = !(n.is_null() && optional);
                if defined {
                    let x = n.as_f64().unwrap_or(f64::NAN);
                    assert!(x.is_finite(), "{what}: {key} = {n}");
                }
            }
        }
    }
}
