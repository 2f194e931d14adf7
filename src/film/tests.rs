//! Unit tests of [`super`]: EXR round trips bit for bit with metadata, placed windows and
//! extra channels; bad files named; failed writes leave the old file; non-finite pixels are
//! never written; PNG and sRGB encoding; ꟻLIP and HDR-ꟻLIP against values worked by hand.

use super::openexr::{text_to_string, REC709};
use super::*;
use exr::prelude::traits::*;
use exr::prelude::{Compression, Image, MetaData, SpecificChannels, Vec2};
use std::fs;
use std::path::PathBuf;

/// A fresh, empty directory for one test, removed again by `cleanup`.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("manylight-film-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn cleanup(dir: &Path) {
    fs::remove_dir_all(dir).unwrap();
}

/// Files in `dir` other than `keep`.
fn stray_files(dir: &Path, keep: &[&str]) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

/// A film whose values exercise f32 edge cases: zero, -0, subnormals, the largest finite.
fn tricky_film() -> Film {
    let mut film = Film::new(7, 5);
    for (i, p) in film.pixels.iter_mut().enumerate() {
        let t = i as f32;
        *p = Vec3::new(t * 0.123_456_79, 1.0 / (t + 1.0), (t * 0.7).sin() * 1e4);
    }
    film.set(0, 0, Vec3::new(0.0, -0.0, f32::MIN_POSITIVE / 8.0));
    film.set(6, 4, Vec3::new(f32::MAX, f32::MIN, -f32::MAX));
    film.set(3, 2, Vec3::new(-f32::MIN_POSITIVE, 1e-30, -5.5));
    film
}

#[test]
fn exr_round_trip_is_bit_exact_with_metadata() {
    let dir = scratch("roundtrip");
    let path = dir.join("out.exr");
    let film = tricky_film();
    let metadata = vec![
        ("manylight.solver".to_string(), "lightcuts".to_string()),
        ("manylight.seed".to_string(), "42".to_string()),
        ("note".to_string(), "UTF-8 survives: é → ∑".to_string()),
        (
            "a.name.longer.than.thirty.one.bytes.is.fine".to_string(),
            String::new(),
        ),
    ];
    write_exr(&path, &film, &metadata).unwrap();

    let back = read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (7, 5));
    for (p, q) in film.pixels.iter().zip(&back.pixels) {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits)
        );
    }

    let mut expected = metadata.clone();
    expected.sort();
    assert_eq!(read_exr_metadata(&path).unwrap(), expected);

    // Standard structure, as other tools expect it.
    let meta = MetaData::read_from_file(&path, true).unwrap();
    let header = &meta.headers[0];
    assert_eq!(meta.headers.len(), 1);
    assert_eq!(header.compression, Compression::ZIP16);
    assert!(matches!(
        header.blocks,
        exr::meta::BlockDescription::ScanLines
    ));
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| text_to_string(&c.name))
        .collect();
    assert_eq!(names, ["B", "G", "R"]);
    assert!(header
        .channels
        .list
        .iter()
        .all(|c| c.sample_type == exr::prelude::SampleType::F32));
    assert_eq!(header.shared_attributes.chromaticities, Some(REC709));
    let software = header
        .own_attributes
        .software_name
        .as_ref()
        .map(text_to_string);
    assert!(software.unwrap().starts_with("manylight "));
    assert!(stray_files(&dir, &["out.exr"]).is_empty());
    cleanup(&dir);
}

#[test]
fn exr_metadata_names_are_checked() {
    let dir = scratch("badmeta");
    let path = dir.join("out.exr");
    let film = Film::new(2, 2);
    for bad in [
        vec![("owner".to_string(), "me".to_string())],
        vec![(String::new(), "x".to_string())],
        vec![("n\0ul".to_string(), "x".to_string())],
        vec![("x".repeat(256), "x".to_string())],
        vec![
            ("twice".to_string(), "1".to_string()),
            ("twice".to_string(), "2".to_string()),
        ],
    ] {
        let err = write_exr(&path, &film, &bad).unwrap_err();
        assert!(matches!(err, FilmError::Metadata { .. }), "{err}");
        assert!(err.to_string().contains("out.exr"), "{err}");
    }
    assert!(stray_files(&dir, &[]).is_empty());
    cleanup(&dir);
}

#[test]
fn reading_bad_files_names_the_file() {
    let dir = scratch("badfiles");
    let missing = dir.join("missing.exr");
    let err = read_exr(&missing).unwrap_err();
    assert!(
        matches!(&err, FilmError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    );
    assert!(err.to_string().contains("missing.exr"), "{err}");
    assert!(read_exr_metadata(&missing)
        .unwrap_err()
        .to_string()
        .contains("missing.exr"));

    let garbage = dir.join("garbage.exr");
    fs::write(
        &garbage,
        b"this is not an OpenEXR file at all, just some text",
    )
    .unwrap();
    let err = read_exr(&garbage).unwrap_err();
    assert!(matches!(err, FilmError::Exr { .. }), "{err}");
    assert!(err.to_string().contains("garbage.exr"), "{err}");
    assert!(read_exr_metadata(&garbage).is_err());

    // A valid header followed by missing pixel data.
    let good = dir.join("good.exr");
    write_exr(&good, &tricky_film(), &[]).unwrap();
    let bytes = fs::read(&good).unwrap();
    let truncated = dir.join("truncated.exr");
    for cut in [bytes.len() / 2, bytes.len() - 1, 400, 12] {
        fs::write(&truncated, &bytes[..cut]).unwrap();
        let err = read_exr(&truncated).unwrap_err();
        assert!(err.to_string().contains("truncated.exr"), "{err}");
    }

    // Half-float channels are converted.
    let half = dir.join("half.exr");
    let f16 = exr::prelude::f16::from_f32;
    let channels =
        SpecificChannels::rgb(|pos: Vec2<usize>| (f16(0.5), f16(pos.x() as f32), f16(-2.0)));
    Image::from_channels((3, 2), channels)
        .write()
        .to_file(&half)
        .unwrap();
    let film = read_exr(&half).unwrap();
    assert_eq!((film.width, film.height), (3, 2));
    assert_eq!(film.get(2, 1), Vec3::new(0.5, 2.0, -2.0));

    // A luminance-only file lacks R, G and B.
    let grey = dir.join("grey.exr");
    let channels = exr::prelude::SpecificChannels::build()
        .with_channel("Y")
        .with_pixel_fn(|_pos: Vec2<usize>| (0.5_f32,));
    Image::from_channels((3, 3), channels)
        .write()
        .to_file(&grey)
        .unwrap();
    let err = read_exr(&grey).unwrap_err();
    assert!(
        matches!(&err, FilmError::MissingChannel { missing, .. } if missing == "R"),
        "{err}"
    );
    assert!(
        err.to_string().contains("grey.exr") && err.to_string().contains('Y'),
        "{err}"
    );
    cleanup(&dir);
}

#[test]
fn placed_film_with_extra_channels_round_trips() {
    let dir = scratch("layers");
    let path = dir.join("part.exr");
    let film = tricky_film();
    let n = film.pixels.len();
    let mut depth: Vec<f32> = (0..n).map(|i| i as f32 * 0.5).collect();
    depth[n - 1] = f32::INFINITY;
    let channels = vec![
        Channel {
            name: "depth.Z".into(),
            values: depth,
        },
        Channel {
            name: "albedo.R".into(),
            values: vec![0.25; n],
        },
    ];
    let image = ExrImage {
        film: &film,
        window: Some(Window {
            full: (9, 12),
            origin: (2, 7),
        }),
        channels: &channels,
    };
    write_exr_image(&path, &image, &[]).unwrap();
    let info = read_exr_info(&path).unwrap();
    assert_eq!(info.display, (9, 12));
    assert_eq!(info.data_origin, (2, 7));
    assert_eq!(info.data_size, (7, 5));
    assert_eq!(info.channels, ["B", "G", "R", "albedo.R", "depth.Z"]);
    // The R, G, B reader sees the data window alone; the layer reader every channel.
    assert_eq!(read_exr(&path).unwrap(), film);
    let (back, extra) = read_exr_layers(&path).unwrap();
    assert_eq!(back, film);
    assert_eq!(extra, [channels[1].clone(), channels[0].clone()]);
    assert_eq!(extra[1].values[n - 1], f32::INFINITY);

    let refused = |window: Option<Window>, channels: &[Channel], needle: &str| {
        let image = ExrImage {
            film: &film,
            window,
            channels,
        };
        let err = write_exr_image(&dir.join("bad.exr"), &image, &[]).unwrap_err();
        assert!(err.to_string().contains(needle), "{err}");
        assert!(!dir.join("bad.exr").exists());
    };
    let channel = |name: &str, values: Vec<f32>| Channel {
        name: name.into(),
        values,
    };
    let outside = Window {
        full: (8, 12),
        origin: (2, 7),
    };
    refused(Some(outside), &[], "does not fit in a 8x12 picture");
    refused(None, &[channel("G", vec![0.0; n])], "image channel");
    refused(
        None,
        &[channel("a.Y", vec![0.0; n - 1])],
        "34 values for 35 pixels",
    );
    let mut nan = vec![0.0; n];
    nan[3] = f32::NAN;
    refused(None, &[channel("a.Y", nan)], "1 values are NaN");
    refused(
        None,
        &[channel("a.Y", vec![0.0; n]), channel("a.Y", vec![0.0; n])],
        "given twice",
    );
    cleanup(&dir);
}

/// Writes `film` with the exr crate directly, bypassing [`write_exr`]'s refusal of NaN and
/// Inf, so that readers can be tested on such files.
fn write_raw_exr(path: &Path, film: &Film) {
    exr::prelude::write_rgb_file(path, film.width, film.height, |x, y| {
        let p = film.get(x, y);
        (p.x, p.y, p.z)
    })
    .unwrap();
}

#[test]
fn failed_writes_leave_nothing_and_keep_the_old_file() {
    use crate::output::{write_one, Kind};
    let dir = scratch("atomic");
    let path = dir.join("image.exr");

    // Failure with no previous file: nothing at all remains, even if the writer wrote a part.
    let err = write_one(&path, Kind::Exr, |w| {
        std::io::Write::write_all(w, b"partial")?;
        Err("simulated failure".into())
    })
    .unwrap_err();
    assert!(err.to_string().contains("simulated failure"), "{err}");
    assert!(err.to_string().contains("image.exr"), "{err}");
    assert!(stray_files(&dir, &[]).is_empty());

    // Failure over an existing file: the old content survives.
    fs::write(&path, b"old").unwrap();
    let _ = write_one(&path, Kind::Exr, |w| {
        std::io::Write::write_all(w, b"new but broken")?;
        Err("simulated failure".into())
    });
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert!(stray_files(&dir, &["image.exr"]).is_empty());

    // A panicking writer also cleans up.
    let panicked = std::panic::catch_unwind(|| {
        let _ = write_one(&path, Kind::Exr, |w| {
            std::io::Write::write_all(w, b"half").unwrap();
            panic!("writer panicked");
        });
    });
    assert!(panicked.is_err());
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert!(stray_files(&dir, &["image.exr"]).is_empty());

    // A failing real writer (bad film) keeps the old file too.
    let broken = Film {
        width: 4,
        height: 4,
        pixels: vec![Vec3::ZERO; 3],
    };
    assert!(write_exr(&path, &broken, &[]).is_err());
    assert_eq!(fs::read(&path).unwrap(), b"old");

    // Success replaces it.
    write_one(&path, Kind::Exr, |w| {
        std::io::Write::write_all(w, b"new").map_err(Into::into)
    })
    .unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"new");
    assert!(stray_files(&dir, &["image.exr"]).is_empty());

    assert!(write_one(Path::new("/"), Kind::Exr, |_| Ok(())).is_err());
    cleanup(&dir);
}

#[test]
fn nonfinite_pixels_are_never_written() {
    let dir = scratch("nonfinite");
    let path = dir.join("out.exr");
    fs::write(&path, b"old").unwrap();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut film = Film::new(3, 2);
        film.set(1, 1, Vec3::new(0.5, bad, 0.0));
        let err = write_exr(&path, &film, &[]).unwrap_err();
        assert!(err.to_string().contains("NaN or infinite"), "{err}");
        assert!(write_png(&dir.join("out.png"), &film, 0.0).is_err());
    }
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert!(stray_files(&dir, &["out.exr"]).is_empty());
    // Files holding them (written by other tools) are still read, bit for bit.
    let mut film = Film::new(2, 1);
    film.set(0, 0, Vec3::new(f32::NAN, f32::INFINITY, f32::NEG_INFINITY));
    write_raw_exr(&path, &film);
    let back = read_exr(&path).unwrap();
    assert_eq!(back.count_nonfinite(), 1);
    assert!(back.get(0, 0).x.is_nan() && back.get(0, 0).y == f32::INFINITY);
    cleanup(&dir);
}

#[test]
fn png_is_8_bit_rgb_with_srgb_encoding() {
    let dir = scratch("png");
    let path = dir.join("out.png");
    let mut film = Film::new(5, 3);
    film.set(0, 0, Vec3::new(0.25, 0.09, 0.0));
    film.set(4, 2, Vec3::new(10.0, -1.0, 0.0));
    write_png(&path, &film, 1.0).unwrap();

    let img = image::open(&path).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgb8);
    let img = img.to_rgb8();
    assert_eq!(img.dimensions(), (5, 3));
    // 0.25 · 2 = 0.5 → sRGB 0.7354 → 188; 0.18 → 0.4614 → 118.
    assert_eq!(img.get_pixel(0, 0).0, [188, 118, 0]);
    assert_eq!(img.get_pixel(4, 2).0, [255, 0, 0]);
    assert_eq!(img.get_pixel(1, 1).0, [0, 0, 0]);
    assert!(stray_files(&dir, &["out.png"]).is_empty());
    cleanup(&dir);
}

#[test]
fn srgb_helpers_round_trip_every_code() {
    for v in 0..=255u8 {
        assert_eq!(quantize(linear_to_srgb(srgb_to_linear(v))), v);
    }
    assert_eq!(srgb_to_linear(0), 0.0);
    assert_eq!(srgb_to_linear(255), 1.0);
    assert_eq!(linear_to_srgb(f32::NAN), 0.0);
    assert_eq!(linear_to_srgb(-3.0), 0.0);
    assert_eq!(linear_to_srgb(7.0), 1.0);
    // The two branches meet: continuity at the breakpoint.
    assert!((linear_to_srgb(0.003_130_8) - linear_to_srgb(0.003_130_9)).abs() < 1e-5);
}

#[test]
fn film_basics() {
    let mut film = Film::new(3, 2);
    film.set(2, 1, Vec3::new(6.0, 0.0, 3.0));
    assert_eq!(film.get(2, 1), film.pixels[5]);
    assert_eq!(film.mean(), DVec3::new(1.0, 0.0, 0.5));
    assert_eq!(Film::new(0, 0).mean(), DVec3::ZERO);
    assert!(Film::from_pixels(2, 2, vec![Vec3::ZERO; 3]).is_none());
    film.set(0, 0, Vec3::splat(f32::NAN));
    assert_eq!(film.count_nonfinite(), 1);
}

#[test]
fn reference_renders_load() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    for name in [
        "cornell_mcguire_direct_256.exr",
        "cornell_mcguire_gi_256.exr",
        "cornell_bitterli_gi_256.exr",
    ] {
        let film = read_exr(&data.join(name)).unwrap();
        assert_eq!((film.width, film.height), (256, 256), "{name}");
        assert_eq!(film.count_nonfinite(), 0, "{name}");
        let mean = film.mean();
        assert!(
            mean.is_finite() && mean.min_element() > 0.0,
            "{name}: {mean}"
        );
        eprintln!(
            "{name}: mean RGB = {:.6} {:.6} {:.6}",
            mean.x, mean.y, mean.z
        );
    }
}

/// A smooth HDR test scene: a colour gradient with a few very bright "light" pixels.
fn bright_scene(w: usize, h: usize) -> Film {
    let mut f = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let u = x as f32 / w as f32;
            let v = y as f32 / h as f32;
            f.set(x, y, Vec3::new(0.05 + u, 0.1 + 0.5 * v, 0.2 * (u + v)));
        }
    }
    for x in w / 4..w / 2 {
        f.set(x, 1, Vec3::splat(5.0e4));
    }
    f
}

/// `film` plus uniform noise of relative `amplitude`, from a fixed hash per pixel and channel.
fn noisy(film: &Film, amplitude: f32) -> Film {
    let mut out = film.clone();
    for (i, p) in out.pixels.iter_mut().enumerate() {
        let n = |c: u32| {
            let k = (i as u32).wrapping_mul(0x9E37_79B9) ^ c.wrapping_mul(0x85EB_CA6B);
            let k = (k ^ (k >> 15)).wrapping_mul(0x2C1B_3C6D);
            (k ^ (k >> 12)) as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        *p *= Vec3::new(
            1.0 + amplitude * n(0),
            1.0 + amplitude * n(1),
            1.0 + amplitude * n(2),
        );
    }
    out
}

#[test]
fn aces_tone_map_by_hand() {
    // Narkowicz's fit at 0.6·x: t(1) = (0.9036 + 0.018) / (0.8748 + 0.354 + 0.14).
    assert!((flip::aces(1.0) - 0.9216 / 1.3688).abs() < 1e-12);
    assert_eq!(flip::aces(0.0), 0.0);
    assert_eq!(flip::aces(-3.0), 0.0);
    assert_eq!(flip::aces(f64::NAN), 0.0);
    assert_eq!(flip::aces(f64::INFINITY), 1.0);
    assert!(flip::aces(1e30) <= 1.0);
    // t⁻¹(0.85): root of 0.16002 x² − 0.2829 x − 0.119 = 0, x ≈ 2.118872.
    let x0 = flip::aces_inverse(flip::TARGET);
    assert!((x0 - 2.118_872_3).abs() < 1e-6, "{x0}");
    assert!((flip::aces(x0) - 0.85).abs() < 1e-12);
    // Monotone on a wide range.
    let xs: Vec<f64> = (0..200).map(|i| 1e-4 * 1.1f64.powi(i)).collect();
    assert!(xs.windows(2).all(|w| flip::aces(w[0]) <= flip::aces(w[1])));
}

#[test]
fn hdr_flip_exposures_by_hand() {
    // Luminances 1, 1, 1, 4, 4 (grey pixels: Y equals the value). Y_max = 4, median = 1.
    let grey = Vec3::splat;
    let f = grey_ramp();
    let x0 = flip::aces_inverse(flip::TARGET);
    let (start, stop) = flip::exposure_range(&f);
    assert!((start - (x0 / 4.0).log2()).abs() < 1e-6, "{start}");
    assert!((stop - x0.log2()).abs() < 1e-6, "{stop}");
    // Two stops apart: max(2, ⌈2⌉) = 2 exposures, the range's ends.
    let e = flip::exposures(&f);
    assert_eq!(e.len(), 2);
    assert!((e[0] - start).abs() < 1e-12 && (e[1] - stop).abs() < 1e-12);
    // 5.5 stops (Y_max = 2^5.5 · Y_med): ⌈5.5⌉ = 6 exposures, evenly spaced.
    let big = 2f32.powf(5.5);
    let f = Film::from_pixels(3, 1, vec![grey(1.0), grey(1.0), grey(big)]).unwrap();
    let e = flip::exposures(&f);
    assert_eq!(e.len(), 6);
    let step = e[1] - e[0];
    assert!((step - 1.1).abs() < 1e-5, "{step}");
    // All-black reference: exposure 0 twice. Mostly black: the median of the lit pixels.
    assert_eq!(flip::exposures(&Film::new(3, 3)), vec![0.0, 0.0]);
    let mut dark = Film::new(4, 4);
    dark.set(0, 0, grey(2.0));
    let (start, stop) = flip::exposure_range(&dark);
    assert!(start.is_finite() && stop.is_finite() && (stop - start).abs() < 1e-12);
    // Non-finite reference pixels are left out.
    let mut odd = grey_ramp();
    odd.pixels.push(Vec3::new(f32::INFINITY, 0.0, 0.0));
    odd.width = 6;
    assert_eq!(
        flip::exposure_range(&odd),
        flip::exposure_range(&grey_ramp())
    );
}

/// Five grey pixels of luminance 1, 4, 1, 4, 1.
fn grey_ramp() -> Film {
    Film::from_pixels(5, 1, [1.0, 4.0, 1.0, 4.0, 1.0].map(Vec3::splat).to_vec()).unwrap()
}

#[test]
fn flip_of_identical_images_is_zero() {
    let b = bright_scene(40, 24);
    let m = metrics::diff(&b, &b).unwrap();
    if !flip::AVAILABLE {
        assert_eq!((m.flip, m.hdr_flip), (None, None));
        assert!(m.to_text().contains("flip: unavailable"));
        return;
    }
    assert_eq!(m.flip, Some(0.0));
    assert_eq!(m.hdr_flip, Some(0.0));
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["hdr_flip"].as_f64(), Some(0.0));
}

#[test]
fn flip_grows_with_noise_and_stays_in_unit_range() {
    if !flip::AVAILABLE {
        return;
    }
    let b = bright_scene(48, 32);
    let score = |amp: f32| flip::scores(&noisy(&b, amp), &b).unwrap();
    let (lo, hi) = (score(0.03), score(0.3));
    for s in [lo, hi] {
        // ꟻLIP's per-pixel error lies in [0, 1] (Andersson et al. 2020), so does its mean.
        for v in [s.flip, s.hdr_flip] {
            assert!(v.is_finite() && (0.0..=1.0).contains(&v), "{s:?}");
        }
    }
    assert!(lo.flip > 0.0 && lo.hdr_flip > 0.0, "{lo:?}");
    assert!(hi.flip > lo.flip, "{lo:?} vs {hi:?}");
    assert!(hi.hdr_flip > lo.hdr_flip, "{lo:?} vs {hi:?}");
    // Black against white: a large error, still at most 1.
    let black = Film::new(16, 16);
    let mut white = Film::new(16, 16);
    white.pixels.fill(Vec3::ONE);
    let bw = flip::scores(&black, &white).unwrap();
    assert!(bw.flip > 0.5 && bw.flip <= 1.0, "{bw:?}");
    assert!(bw.hdr_flip > 0.5 && bw.hdr_flip <= 1.0, "{bw:?}");
}

#[test]
fn hdr_flip_is_finite_with_very_bright_pixels() {
    if !flip::AVAILABLE {
        return;
    }
    let mut b = bright_scene(32, 32);
    b.set(5, 20, Vec3::new(3.0e8, 1.0e8, 2.0e7));
    let mut a = noisy(&b, 0.1);
    a.set(30, 30, Vec3::splat(1.0e9));
    let n = flip::exposures(&b).len();
    assert!((2..=flip::MAX_EXPOSURES).contains(&n), "{n}");
    let s = flip::scores(&a, &b).unwrap();
    assert!(
        s.hdr_flip.is_finite() && s.hdr_flip > 0.0 && s.hdr_flip <= 1.0,
        "{s:?}"
    );
    assert!(
        s.flip.is_finite() && s.flip >= 0.0 && s.flip <= 1.0,
        "{s:?}"
    );
}

#[test]
fn flip_counts_nonfinite_pixels_as_full_error() {
    if !flip::AVAILABLE {
        return;
    }
    let b = bright_scene(20, 20);
    let mut a = b.clone();
    a.set(3, 4, Vec3::new(f32::NAN, 0.0, 0.0));
    a.set(10, 10, Vec3::new(0.0, f32::INFINITY, 0.0));
    let s = flip::scores(&a, &b).unwrap();
    let floor = 2.0 / 400.0;
    assert!(s.flip >= floor && s.hdr_flip >= floor, "{s:?}");
    assert!(s.flip <= 1.0 && s.hdr_flip <= 1.0, "{s:?}");
    // The same, with the broken pixels in the reference.
    let s = flip::scores(&b, &a).unwrap();
    assert!(s.flip >= floor && s.hdr_flip.is_finite(), "{s:?}");
}
