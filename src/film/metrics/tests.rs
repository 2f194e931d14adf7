//! Unit tests of [`super`]: every metric against images worked by hand (identical, a
//! uniform 1% scale, a 2×2 case, black references, non-finite pixels), partial edge
//! blocks, box downsampling of a larger reference and the false-colour error picture.

use super::*;

fn film(w: usize, h: usize, px: &[[f32; 3]]) -> Film {
    Film::from_pixels(w, h, px.iter().map(|&p| Vec3::from(p)).collect()).unwrap()
}

fn close(x: f64, y: f64, tol: f64) -> bool {
    (x - y).abs() <= tol * y.abs().max(1e-30)
}

fn gradient(w: usize, h: usize) -> Film {
    let mut f = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let v = 0.1 + (x + 3 * y) as f32 / (w * h) as f32;
            f.set(x, y, Vec3::new(v, 0.5 * v, 2.0 * v));
        }
    }
    f
}

#[test]
fn identical_images_give_zero() {
    let b = gradient(17, 9);
    let m = diff(&b, &b).unwrap();
    assert_eq!(m.mean_rel_error, 0.0);
    assert_eq!(m.rel_rmse, 0.0);
    assert_eq!(m.rmse, 0.0);
    assert_eq!(m.p99_rel_error, 0.0);
    assert_eq!(m.max_rel_error, 0.0);
    assert_eq!(m.frac_above_2pct, 0.0);
    assert_eq!(m.rel_mse, 0.0);
    assert!((m.ssim - 1.0).abs() < 1e-12, "{}", m.ssim);
    assert_eq!(m.mean_rgb_a, m.mean_rgb_b);
    assert_eq!((m.nonfinite_a, m.nonfinite_b), (0, 0));
}

#[test]
fn uniform_one_percent_scale() {
    let b = gradient(32, 16);
    let mut a = b.clone();
    a.pixels.iter_mut().for_each(|p| *p *= 1.01);
    let m = diff(&a, &b).unwrap();
    // f32 rounding of 1.01·v is ~1e-7 relative to v, so 1e-4 relative to 0.01.
    assert!(close(m.mean_rel_error, 0.01, 1e-4), "{}", m.mean_rel_error);
    assert!(close(m.max_rel_error, 0.01, 1e-4));
    assert!(close(m.p99_rel_error, 0.01, 1e-4));
    assert!(close(m.rel_rmse, 0.01, 1e-4));
    assert!(close(m.rel_mse, 1e-4, 2e-4));
    assert_eq!(m.frac_above_2pct, 0.0);
    assert!(m.ssim < 1.0 && m.ssim > 0.99, "{}", m.ssim);
}

#[test]
fn hand_computed_2x2() {
    // Reference: white, black, red 2, grey 0.5. Test: exact, dim red on black, red 1,
    // blue channel doubled.
    let b = film(
        2,
        2,
        &[
            [1.0, 1.0, 1.0],
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.5, 0.5, 0.5],
        ],
    );
    let a = film(
        2,
        2,
        &[
            [1.0, 1.0, 1.0],
            [0.25, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 0.5, 1.0],
        ],
    );
    let m = diff(&a, &b).unwrap();
    // s(b) = 3, 0, 2, 1.5 → mean 1.625 → guard 0.01625.
    let guard = 0.01625;
    assert!(close(m.guard, guard, 1e-12));
    let e = [0.0, 0.25 / guard, 1.0 / 2.0, 0.5 / 1.5];
    assert!(close(m.mean_rel_error, e.iter().sum::<f64>() / 4.0, 1e-12));
    let e2 = e.iter().map(|v| v * v).sum::<f64>() / 4.0;
    assert!(close(m.rel_mse, e2, 1e-12), "{} vs {e2}", m.rel_mse);
    assert!(close(m.max_rel_error, 0.25 / guard, 1e-12));
    // ⌈0.99·4⌉ = 4th smallest = the maximum.
    assert!(close(m.p99_rel_error, 0.25 / guard, 1e-12));
    assert_eq!(m.frac_above_2pct, 0.75);
    // ‖a−b‖² = 0, 1/16, 1, 1/4; ‖b‖² = 3, 0, 4, 3/4.
    let sq_diff = 1.0 / 16.0 + 1.0 + 0.25;
    assert!(close(m.rmse, (sq_diff / 12.0f64).sqrt(), 1e-12));
    assert!(close(m.rel_rmse, (sq_diff / 7.75f64).sqrt(), 1e-12));
    assert!(close(m.mean_rgb_b[0], 3.5 / 4.0, 1e-12));
    assert!(close(m.mean_rgb_a[2], 2.0 / 4.0, 1e-12));
}

#[test]
fn all_black_reference_stays_finite() {
    let b = Film::new(4, 3);
    let same = diff(&b, &b).unwrap();
    assert_eq!(same.mean_rel_error, 0.0);
    assert_eq!(same.rel_rmse, 0.0);
    assert!(same.guard > 0.0);

    let mut a = Film::new(4, 3);
    a.set(1, 1, Vec3::splat(0.5));
    let m = diff(&a, &b).unwrap();
    assert!(m.ssim < 1.0, "{}", m.ssim);
    for v in [
        m.mean_rel_error,
        m.rel_mse,
        m.rel_rmse,
        m.rmse,
        m.p99_rel_error,
        m.max_rel_error,
    ] {
        assert!(v.is_finite() && v > 0.0, "{v}");
    }
    // The guard comes from the image: 1% of its mean brightness 1.5/12.
    assert!(close(m.guard, 0.01 * 1.5 / 12.0, 1e-15), "{}", m.guard);
    assert!(close(m.mean_rel_error, 100.0, 1e-9), "{}", m.mean_rel_error);
}

#[test]
fn nonfinite_pixels_count_as_full_error() {
    let b = gradient(10, 10);
    let mut a = b.clone();
    a.set(3, 4, Vec3::new(f32::NAN, 0.0, 0.0));
    a.set(5, 5, Vec3::new(0.0, f32::INFINITY, 0.0));
    let m = diff(&a, &b).unwrap();
    assert_eq!((m.nonfinite_a, m.nonfinite_b), (2, 0));
    assert!(close(m.mean_rel_error, 0.02, 1e-12));
    assert!(close(m.rel_mse, 0.02, 1e-12));
    assert!(m.ssim < 1.0);
    assert_eq!(m.max_rel_error, 1.0);
    assert_eq!(m.rmse, 0.0);
    assert!(m.mean_rgb_a.iter().all(|v| v.is_finite()));
    let m = diff(&b, &a).unwrap();
    assert_eq!((m.nonfinite_a, m.nonfinite_b), (0, 2));
    assert!(m.guard.is_finite());
}

#[test]
fn size_mismatch_is_an_error() {
    let err = diff(&Film::new(2, 3), &Film::new(3, 2)).unwrap_err();
    assert!(err.to_string().contains("2×3"), "{err}");
    let broken = Film {
        width: 2,
        height: 2,
        pixels: vec![Vec3::ZERO; 3],
    };
    assert!(diff(&broken, &Film::new(2, 2)).is_err());
}

#[test]
fn text_report_has_one_metric_per_line() {
    let b = gradient(4, 4);
    let text = diff(&b, &b).unwrap().to_text();
    assert_eq!(text.lines().count(), 19);
    assert!(text.lines().all(|l| l.contains(": ")));
    assert!(text.contains("mean_rel_error: 0.000000"));
}

#[test]
fn blocks_include_the_partial_edge_blocks() {
    // 9×1: a full block of 8 pixels and a partial block of 1.
    let b = film(9, 1, &[[1.0, 0.5, 0.5]; 9]);
    let mut a = b.clone();
    // Full block: +0.8 on one pixel over a sum of 16 → 0.05; partial block: ×1.5 → 0.5.
    a.set(3, 0, Vec3::new(1.8, 0.5, 0.5));
    a.set(8, 0, Vec3::new(1.5, 0.75, 0.75));
    let m = diff(&a, &b).unwrap();
    assert!(
        close(m.block8_mean_rel_error, (0.05 + 0.5) / 2.0, 1e-6),
        "{}",
        m.block8_mean_rel_error
    );
    // Errors of opposite sign inside a block cancel.
    let mut c = b.clone();
    c.set(0, 0, Vec3::new(1.25, 0.5, 0.5));
    c.set(1, 0, Vec3::new(0.75, 0.5, 0.5));
    assert_eq!(diff(&c, &b).unwrap().block8_mean_rel_error, 0.0);
    // A non-finite pixel makes its block score 1.
    c.set(8, 0, Vec3::new(f32::NAN, 0.0, 0.0));
    assert_eq!(diff(&c, &b).unwrap().block8_mean_rel_error, 0.5);
}

#[test]
fn mean_rgb_rel_diff_is_zero_for_a_black_channel() {
    let b = film(2, 1, &[[1.0, 0.0, 2.0], [3.0, 0.0, 2.0]]);
    let a = film(2, 1, &[[1.0, 0.5, 1.0], [2.0, 0.5, 1.0]]);
    let m = diff(&a, &b).unwrap();
    assert!(close(m.mean_rgb_rel_diff[0], -0.25, 1e-12));
    assert_eq!(m.mean_rgb_rel_diff[1], 0.0);
    assert!(close(m.mean_rgb_rel_diff[2], -0.5, 1e-12));
    assert!(m
        .to_text()
        .contains("mean_rgb_rel_diff: -25.0000% +0.0000% -50.0000%"));
}

#[test]
fn downsample_factor_accepts_one_integer_factor() {
    assert_eq!(downsample_factor((4, 3), (4, 3)), Ok(None));
    assert_eq!(downsample_factor((320, 180), (1280, 720)), Ok(Some(4)));
    assert_eq!(downsample_factor((4, 3), (8, 6)), Ok(Some(2)));
    for big in [(6, 6), (12, 8), (8, 4), (4, 8), (7, 6)] {
        let err = downsample_factor((4, 4), big).unwrap_err();
        assert!(matches!(err, DiffError::NotAMultiple { .. }), "{big:?}");
        assert!(err.to_string().contains("8×8, 12×12"), "{err}");
    }
    for other in [(2, 2), (8, 2), (2, 8)] {
        let err = downsample_factor((4, 4), other).unwrap_err();
        assert!(matches!(err, DiffError::SizeMismatch { .. }), "{other:?}");
    }
    assert!(downsample_factor((0, 4), (8, 8)).is_err());
}

#[test]
fn box_downsample_takes_block_means() {
    let big = film(
        4,
        2,
        &[
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 4.0, 0.0],
            [0.0, 0.0, 8.0],
            [3.0, 0.0, 0.0],
            [6.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ],
    );
    let small = big.box_downsample(2).unwrap();
    assert_eq!((small.width, small.height), (2, 1));
    assert_eq!(
        small.pixels,
        vec![Vec3::new(3.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 2.0)]
    );
    assert_eq!(big.box_downsample(1).as_ref(), Some(&big));
    assert!(big.box_downsample(3).is_none() && big.box_downsample(0).is_none());
    let (m, fitted) = diff_downsampling(&small, big).unwrap();
    assert_eq!(fitted, small);
    assert_eq!(m.reference_downsampled, Some(2));
    assert_eq!(m.mean_rel_error, 0.0);
    assert!(m.to_text().contains("reference_downsampled: 2x2"));
}

#[test]
fn colour_map_endpoints() {
    assert_eq!(error_colour(0.0), [0, 0, 0]);
    assert_eq!(error_colour(0.25), [0, 0, 255]);
    assert_eq!(error_colour(0.5), [0, 255, 0]);
    assert_eq!(error_colour(0.75), [255, 255, 0]);
    assert_eq!(error_colour(1.0), [255, 0, 0]);
    assert_eq!(error_colour(7.0), [255, 0, 0]);
    assert_eq!(error_colour(f64::NAN.max(0.0)), [0, 0, 0]);
}

#[test]
fn error_png_has_image_size() {
    let dir = std::env::temp_dir().join(format!("manylight-errpng-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("err.png");
    let b = gradient(5, 3);
    let mut a = b.clone();
    a.set(0, 0, Vec3::splat(f32::NAN));
    let write = |a: &Film, b: &Film| {
        let mut out = crate::output::Outputs::new();
        out.declare(&path, crate::output::Kind::Png)?;
        stage_error_png(&mut out, &path, a, b, 10.0)?;
        out.commit()
    };
    write(&a, &b).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (5, 3));
    assert_eq!(img.get_pixel(0, 0).0, [255, 255, 255]);
    assert_eq!(img.get_pixel(1, 0).0, [0, 0, 0]);
    assert!(write(&a, &Film::new(3, 5)).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
