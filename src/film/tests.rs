use super::*;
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
