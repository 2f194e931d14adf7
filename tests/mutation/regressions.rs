//! Regression cases: the smallest form of each input the fuzzing found mishandled.

use super::files::{env_scene, film as test_film, fix_prep, part_meta, saved_prep};
use super::scenes::{scene_dir, OBJ, OBJ_SCENE};
use super::*;

/// Asserts that `r` is an input error on one line naming `file` (and `needle`).
pub(super) fn assert_names<T>(r: manylight::util::error::Result<T>, file: &str, needle: &str) {
    match r {
        Ok(_) => panic!("accepted; expected an error naming {file}"),
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.contains(file) && text.contains(needle) && !text.contains('\n'),
                "{text}"
            );
        }
    }
}

/// A partial image claiming a trillion parts made `merge` allocate a table of that size
/// (the process aborted); a metadata value with a newline made a two-line error.
#[test]
pub(super) fn merge_refuses_absurd_part_counts_on_one_line() {
    let dir = scratch("mutation_merge_regression");
    let full = test_film(8, 6);
    let paths: Vec<PathBuf> = (0..2).map(|k| dir.join(format!("p{k}.exr"))).collect();
    let write = |k: usize, m: &[(String, String)]| {
        let f = region::crop(&full, region::partition(8, 6, k, 2));
        film::write_exr(&paths[k], &f, m).expect("write");
    };
    let set = |m: &mut Vec<(String, String)>, key: &str, v: &str| {
        if let Some(e) = m.iter_mut().find(|e| e.0 == key) {
            e.1 = v.to_string();
        }
    };
    write(1, &part_meta(1));
    let mut m = part_meta(0);
    set(&mut m, part::keys::N, "1000000000000");
    write(0, &m);
    assert_names(part::merge(&paths), "p0.exr", "not a partial image");
    let mut m = part_meta(0);
    set(&mut m, part::keys::FULL, "4294967296x4294967296");
    write(0, &m);
    assert_names(part::merge(&paths), "p0.exr", "not a partial image");
    let mut m = part_meta(0);
    set(&mut m, part::keys::CONFIG, "ab\ncd");
    write(0, &m);
    assert_names(part::merge(&paths), "p1.exr", "\\n");
}

/// `Kd` with one value made tobj panic (it unwraps a three-element conversion).
#[test]
pub(super) fn mtl_colour_with_too_few_values_is_an_error() {
    let dir = scene_dir("mutation_mtl_regression");
    std::fs::write(dir.join("scene.toml"), OBJ_SCENE).expect("scene");
    std::fs::write(dir.join("m.mtl"), "newmtl white\nKd 0.63\n").expect("mtl");
    assert_names(
        Scene::load(&dir.join("scene.toml"), &Overrides::default()),
        "m.mtl:2",
        "three values",
    );
}

/// A vertex of 1e29 (finite) made the scene's diagonal, and with it every ray offset,
/// infinite; a point light far out did the same.
#[test]
pub(super) fn huge_coordinates_are_refused() {
    let dir = scene_dir("mutation_coords_regression");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    std::fs::write(dir.join("m.obj"), OBJ.replace("v 1 0 1", "v 1 1e29 1")).expect("obj");
    assert_names(Scene::load(&scene, &Overrides::default()), "m.obj", "1e8");
    std::fs::write(dir.join("m.obj"), OBJ).expect("obj");
    let text = format!(
        "{OBJ_SCENE}[[light]]\ntype = \"point\"\nposition = [0.0, 3e38, 0.0]\nintensity = [1.0, 1.0, 1.0]\n"
    );
    assert_names(
        Scene::load_str(&scene, text, &Overrides::default()),
        "scene.toml:",
        "point light",
    );
}

/// Finite texels times `scale` overflowed to infinite radiance.
#[test]
pub(super) fn environment_map_overflowing_its_scale_is_refused() {
    let dir = scratch("mutation_env_regression");
    let mut f = test_film(2, 1);
    f.pixels[0] = glam::Vec3::splat(3e38);
    film::write_exr(&dir.join("env.exr"), &f, &[]).expect("write");
    std::fs::write(dir.join("scene.toml"), env_scene("exr")).expect("scene");
    assert_names(
        Scene::load(&dir.join("scene.toml"), &Overrides::default()),
        "env.exr",
        "at most 1e12",
    );
}

/// A preparation whose light-tree node holds NaN (with its section hash made to match)
/// was accepted and handed to Lightcuts.
#[test]
pub(super) fn prep_with_non_finite_tree_node_is_refused() {
    let (_, scene, _, path) = saved_prep("mutation_prep_regression");
    let mut b = std::fs::read(&path).expect("read");
    let original = b.clone();
    // The first omni node's intensity (floats 10..13 of the node after two u64 headers).
    let vpl_len = u64::from_le_bytes(b[24..32].try_into().expect("len")) as usize;
    let node = 32 + vpl_len + 16 + 16;
    b[node + 44..node + 48].copy_from_slice(&f32::NAN.to_le_bytes());
    fix_prep(&mut b, &original);
    std::fs::write(&path, &b).expect("write");
    assert_names(
        manylight::batch::prep::load(&path, &scene),
        "p.prep",
        "node 0",
    );
}

/// A 600-byte EXR (found by `exr_mutations`) whose header claims millions of pixels made
/// the reader allocate and clear gigabytes before finding the data missing (seconds a file).
#[test]
pub(super) fn exr_header_claiming_more_pixels_than_its_file_can_hold_is_refused() {
    let path = repo().join("tests/data/corrupt_huge_window.exr");
    let t = Instant::now();
    let r = film::read_exr(&path);
    let elapsed = t.elapsed();
    assert!(
        r.as_ref()
            .err()
            .is_some_and(|e| e.to_string().contains("corrupt_huge_window.exr")),
        "{:?}",
        r.map(|f| (f.width, f.height))
    );
    assert!(elapsed < Duration::from_millis(500), "{elapsed:?}");
}
