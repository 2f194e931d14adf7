//! Importance caching (Georgiev et al. 2012) against brute force on identical VPLs:
//! unbiasedness over many seeds (with records, without usable records, and the
//! sample-by-power baseline), exactness for two like lights with fully occluded records and for as many samples as lights,
//! determinism across thread counts, stats and bad flags.

use crate::common::*;
use crate::matrix::{assert_unbiased, brute, occluded_box, run, setup};
use glam::Vec3;
use manylight::light::{LightSet, OmniVpl};
use manylight::math::Rgb;
use manylight::solver::importance_cache::{IcSettings, ImportanceCaching};
use manylight::visibility;

fn ic(records: usize, samples: usize, neighbours: usize, power: bool) -> ImportanceCaching {
    ImportanceCaching {
        settings: IcSettings {
            records,
            samples,
            neighbours,
            sample_by_power: power,
            ..Default::default()
        },
    }
}

/// Records on a quarter of the gather points, 2 samples each: over 200 seeds the mean
/// converges to brute force within the measured standard error.
#[test]
fn importance_caching_is_unbiased() {
    let p = setup(occluded_box(12, 12));
    let s = p.inputs(1);
    assert!(s.lights.len() > 100);
    assert_unbiased(&s, &ic(36, 2, 3, false), 200);
}

/// One record for the whole image: almost every gather point has no usable record and
/// samples uniformly; still unbiased. The power baseline likewise.
#[test]
fn no_record_nearby_and_power_baseline_are_unbiased() {
    let p = setup(occluded_box(10, 10));
    let s = p.inputs(1);
    assert_unbiased(&s, &ic(1, 2, 1, false), 150);
    assert_unbiased(&s, &ic(36, 2, 3, true), 150);
}

/// A floor half in the shadow of a wall, lit by two coincident point lights of half the
/// intensity (one light alone would be summed exactly, as every method with at least
/// as many samples as lights): records in the shadow see no light at all (empty full
/// distribution). Every distribution treats the two lights alike, so each draw has
/// probability 1/2 and weight 2·f/2: the image equals brute force with one sample.
#[test]
fn all_occluded_records_are_exact_with_two_like_lights() {
    let mut b = SceneBuilder::new();
    let m = b.material(Rgb::splat(0.5), Rgb::ZERO);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    b.quad(
        p(-2., 0., -2.),
        p(-2., 0., 2.),
        p(2., 0., 2.),
        p(2., 0., -2.),
        m,
    );
    // A low wall at x = 0.3: the light at x = 1 leaves the floor for -0.4 < x < 0.3 and
    // the wall's camera side in shadow.
    b.quad(
        p(0.3, 0.0, -3.),
        p(0.3, 0.5, -3.),
        p(0.3, 0.5, 3.),
        p(0.3, 0.0, 3.),
        m,
    );
    let scene = b.build(
        camera(Vec3::new(0.0, 3.0, 3.0), Vec3::ZERO, 16, 12),
        vpl(0, 0, 1),
    );
    let vis = visibility::build(fast_backend(), scene.geometry()).expect("backend");
    let lights = LightSet {
        omni: vec![
            OmniVpl {
                position: Vec3::new(1.0, 1.0, 0.0),
                intensity: Rgb::splat(0.5),
            };
            2
        ],
        ..Default::default()
    };
    let s = inputs(&scene, vis.as_ref(), lights, 1, 1);
    let reference = brute(&s);
    let (f, stats) = run(&s, &ic(64, 1, 4, false), 5);
    assert!(stats.extra["records_all_occluded"].as_u64() > Some(0));
    assert!(reference.pixels.contains(&Rgb::ZERO));
    assert!(reference.mean().x > 0.0);
    for (a, b) in f.pixels.iter().zip(&reference.pixels) {
        assert!(
            (*a - *b).abs().max_element() <= 1e-4 * b.max_element() + 1e-9,
            "{a} vs {b}"
        );
    }
}

/// Bit-identical images for 1 and 2 threads; stats name records, samples, phases and
/// cache memory.
#[test]
fn importance_caching_is_deterministic_and_reports_stats() {
    let dir = scratch("ic_cli");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    let run = |threads: &str| {
        let out = dir.join(format!("ic_{threads}.exr"));
        let stats = dir.join(format!("ic_{threads}.json"));
        manylight()
            .args(["--threads", threads, "render"])
            .arg(&scene)
            .args([
                "--method",
                "importance-caching",
                "--width",
                "24",
                "--height",
                "16",
            ])
            .args(["--vpls", "1000", "--records", "50", "--samples", "4", "-q"])
            .arg("--out")
            .arg(&out)
            .arg("--stats")
            .arg(&stats)
            .run_ok();
        let f = manylight::film::read_exr(&out).expect("read");
        let j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&stats).expect("stats")).expect("json");
        (f, j)
    };
    let ((a, ja), _) = cli_same_on_one_and_two_threads("importance caching", run);
    assert_eq!(a.count_nonfinite(), 0);
    assert!(a.mean().x > 0.0);
    let x = ja.get("extra").unwrap_or(&ja);
    assert_eq!(x["records"].as_u64(), Some(50), "{ja}");
    assert_eq!(x["samples_per_gather_point"].as_u64(), Some(4));
    assert!(x["cache_bytes"].as_u64() > Some(0));
    for phase in ["record_phase", "render_phase"] {
        assert!(x[phase]["time_s"].as_f64().is_some(), "{phase}");
        assert!(x[phase]["shadow_rays"].as_u64() > Some(0), "{phase}");
    }
}

/// Bad importance-caching flags are usage errors: exit code 2, no panic, no output.
#[test]
fn bad_importance_caching_flags_are_usage_errors() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ic_flags");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch");
    let scene = repo().join("scenes/cornell_mcguire/scene.toml");
    for (method, flags) in [
        ("importance-caching", &["--records", "0"][..]),
        ("importance-caching", &["--samples", "0"][..]),
        ("importance-caching", &["--samples", "-1"][..]),
        ("importance-caching", &["--ic-neighbours", "0"][..]),
        ("brute", &["--sample-by-power"][..]),
    ] {
        let out = dir.join("x.exr");
        let res = manylight()
            .arg("render")
            .arg(&scene)
            .args(["--method", method, "--width", "8", "--height", "8"])
            .args(flags)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("run");
        assert_eq!(res.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&res.stderr);
        assert!(!err.contains("panicked"), "{flags:?}: {err}");
        assert!(!out.exists(), "{flags:?}: output written");
    }
}

/// With at least as many samples as lights the gather points take the exact sum.
#[test]
fn as_many_samples_as_lights_is_the_exact_sum() {
    let p = setup(occluded_box(8, 8));
    let s = p.inputs(1);
    let n = s.lights.len();
    let reference = brute(&s);
    let (f, stats) = run(&s, &ic(16, n, 4, false), 3);
    assert_eq!(stats.extra["exact_sum"], serde_json::json!(true));
    assert_eq!(f.pixels, reference.pixels);
    let (_, stats) = run(&s, &ic(16, n - 1, 4, false), 3);
    assert!(stats.extra.get("exact_sum").is_none());
}
