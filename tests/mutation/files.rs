//! Mutations of the files the renderer writes and reads back: VPL files, preparations, EXR
//! images, merged parts and environment maps.

use super::scenes::{scene_dir, OBJ_SCENE};
use super::*;

/// A small VPL set of every kind.
pub(super) fn light_set() -> LightSet {
    let v = glam::Vec3::new;
    LightSet {
        omni: vec![
            OmniVpl {
                position: v(0.0, 1.0, 0.0),
                intensity: v(1.0, 2.0, 3.0),
            },
            OmniVpl {
                position: v(0.5, 1.0, -0.5),
                intensity: v(0.5, 0.0, 0.1),
            },
        ],
        oriented: vec![
            OrientedVpl {
                position: v(0.0, 0.0, 0.0),
                normal: v(0.0, 1.0, 0.0),
                intensity: v(0.2, 0.2, 0.2),
            },
            OrientedVpl {
                position: v(1.0, 0.5, 0.0),
                normal: v(-1.0, 0.0, 0.0),
                intensity: v(0.1, 0.3, 0.2),
            },
            OrientedVpl {
                position: v(-1.0, 0.5, 0.0),
                normal: v(1.0, 0.0, 0.0),
                intensity: v(0.3, 0.1, 0.2),
            },
        ],
        directional: vec![DirectionalVpl {
            direction: v(0.0, -1.0, 0.0),
            irradiance: v(1.0, 1.0, 1.0),
        }],
        paths: 7,
    }
}

/// A decoded VPL set is usable: finite, unit normals, non-negative, and builds trees.
pub(super) fn check_set(set: &LightSet) -> Oracle {
    let ok = set.omni.iter().all(|l| {
        l.position.is_finite() && l.intensity.is_finite() && l.intensity.min_element() >= 0.0
    }) && set.oriented.iter().all(|l| {
        l.position.is_finite()
            && l.intensity.is_finite()
            && l.intensity.min_element() >= 0.0
            && (l.normal.length() - 1.0).abs() < 1e-2
    }) && set.directional.iter().all(|l| {
        l.irradiance.is_finite()
            && l.irradiance.min_element() >= 0.0
            && (l.direction.length() - 1.0).abs() < 1e-2
    });
    if !ok {
        return Err("decoded VPL set holds unusable values".into());
    }
    Ok(Verdict::Accepted)
}

#[test]
pub(super) fn vpl_file_mutations() {
    let mut seeds = vec![
        vpl_io::encode(&light_set()),
        vpl_io::encode(&LightSet::default()),
    ];
    if let Ok(b) = std::fs::read(repo().join("fuzz/corpus/vpl_file/small.vpl")) {
        seeds.push(b);
    }
    for s in &seeds {
        assert!(vpl_io::decode(s, Path::new("seed.vpl")).is_ok());
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("fuzz.vpl");
    fuzz(
        "vpl",
        5,
        seeds,
        &[],
        true,
        move |input| match vpl_io::decode(input, &path) {
            Ok(set) => {
                check_set(&set)?;
                let trees = LightTrees::build(&set, 1.0, 1);
                if trees.omni.nodes.len() != (2 * set.omni.len()).saturating_sub(1) {
                    return Err("light tree of the wrong size".into());
                }
                Ok(Verdict::Accepted)
            }
            Err(e) => input_error(&e, &dir),
        },
    );
}

/// Every node of loaded light trees holds usable numbers (the traversal divides by and
/// compares them).
pub(super) fn check_trees(t: &LightTrees) -> Oracle {
    for tree in [&t.omni, &t.oriented, &t.directional] {
        for n in &tree.nodes {
            if !(n.min.is_finite()
                && n.max.is_finite()
                && n.axis.is_finite()
                && n.cone_angle.is_finite()
                && n.intensity.is_finite()
                && n.intensity.min_element() >= 0.0)
            {
                return Err(format!("light-tree node not finite: {n:?}"));
            }
        }
    }
    Ok(Verdict::Accepted)
}

/// Rewrites the header fields that guard a preparation against the wrong scene or a
/// corrupted tree section, so that mutations also reach the decoder behind them.
/// The length in bytes of a valid preparation's closing input section (its `u64` length
/// and the list it counts).
pub(super) fn prep_input_section(prep: &[u8]) -> usize {
    let u64_at = |o: usize| {
        prep.get(o..o + 8)
            .and_then(|b| b.try_into().ok())
            .map_or(0, u64::from_le_bytes) as usize
    };
    let vpl_end = 32 + u64_at(24);
    let tree_end = vpl_end + 16 + u64_at(vpl_end);
    8 + u64_at(tree_end)
}

pub(super) fn fix_prep(b: &mut [u8], original: &[u8]) {
    if b.len() < 32 || original.len() < 24 {
        return;
    }
    b[..24].copy_from_slice(&original[..24]);
    let len = u64::from_le_bytes(b[24..32].try_into().unwrap_or([0; 8]));
    let Some(vpl_end) = usize::try_from(len).ok().and_then(|l| l.checked_add(32)) else {
        return;
    };
    // The input list ends the file: as long as the original's (its `u64` length and text).
    let tail = prep_input_section(original);
    if vpl_end + 16 + tail > b.len() {
        return;
    }
    let tree_end = b.len() - tail;
    b[tree_end..].copy_from_slice(&original[original.len() - tail..]);
    let tree_len = (tree_end - vpl_end - 16) as u64;
    let hash = part::Fnv::default()
        .bytes(&b[vpl_end + 16..tree_end])
        .finish();
    b[vpl_end..vpl_end + 8].copy_from_slice(&tree_len.to_le_bytes());
    b[vpl_end + 8..vpl_end + 16].copy_from_slice(&hash.to_le_bytes());
}

/// A scene directory `name` with [`light_set`] saved as a preparation with its light trees
/// (`p.prep`): the directory, the scene, the set and the file.
pub(super) fn saved_prep(name: &str) -> (PathBuf, Scene, LightSet, PathBuf) {
    let dir = scene_dir(name);
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, OBJ_SCENE).expect("scene");
    let scene = Scene::load(&scene_path, &Overrides::default()).expect("scene");
    let set = light_set();
    let trees = manylight::batch::prep::build_trees(&scene, &set);
    let path = dir.join("p.prep");
    manylight::batch::prep::save(&path, &scene, &set, Some(&trees)).expect("save");
    (dir, scene, set, path)
}

#[test]
pub(super) fn prep_file_mutations() {
    let (dir, scene, set, path) = saved_prep("mutation_prep");
    let with_trees = std::fs::read(&path).expect("read");
    manylight::batch::prep::save(&path, &scene, &set, None).expect("save");
    let without = std::fs::read(&path).expect("read");
    assert!(manylight::batch::prep::load(&path, &scene).is_ok());
    let original = with_trees.clone();
    fuzz(
        "prep",
        6,
        vec![with_trees, without],
        &[],
        true,
        move |input| {
            let mut b = input.to_vec();
            // Half the cases keep the guards valid, so that the tree decoder is reached.
            if b.len() % 2 == 0 {
                fix_prep(&mut b, &original);
            }
            std::fs::write(&path, &b).map_err(|e| e.to_string())?;
            match manylight::batch::prep::load(&path, &scene) {
                Ok((set, trees)) => {
                    check_set(&set)?;
                    match trees {
                        Some(t) => check_trees(&t),
                        None => Ok(Verdict::Accepted),
                    }
                }
                Err(e) => input_error(&e, &dir),
            }
        },
    );
}

/// A small image with distinct pixels.
pub(super) fn film(w: usize, h: usize) -> Film {
    let px = (0..w * h)
        .map(|i| glam::Vec3::new(i as f32, 0.5, (i % 3) as f32))
        .collect();
    Film::from_pixels(w, h, px).expect("film")
}

pub(super) fn exr_bytes(dir: &Path, name: &str, f: &Film, meta: &[(String, String)]) -> Vec<u8> {
    let p = dir.join(name);
    film::write_exr(&p, f, meta).expect("write exr");
    std::fs::read(&p).expect("read exr")
}

/// A film read back is well formed.
pub(super) fn check_film(f: &Film) -> Oracle {
    f.check_shape()?;
    Ok(Verdict::Accepted)
}

#[test]
pub(super) fn exr_mutations() {
    let dir = scratch("mutation_exr");
    let meta = vec![("manylight.note".to_string(), "x".to_string())];
    let seeds = vec![
        exr_bytes(&dir, "a.exr", &film(5, 3), &meta),
        exr_bytes(&dir, "b.exr", &film(1, 1), &[]),
    ];
    let path = dir.join("in.exr");
    fuzz("exr", 7, seeds, &[], true, move |input| {
        std::fs::write(&path, input).map_err(|e| e.to_string())?;
        match film::read_exr(&path) {
            Ok(f) => check_film(&f),
            Err(e) => input_error(&Error::Film(e), &dir),
        }
    });
}

/// The metadata of part `k` of 2 of an 8×6 render.
pub(super) fn part_meta(k: usize) -> Vec<(String, String)> {
    let mut m = part::part_metadata(region::partition(8, 6, k, 2), k, 2, (8, 6));
    for (name, value) in [
        (part::keys::SCENE_HASH, "00ff"),
        (part::keys::VPL_HASH, "1234"),
        (part::keys::CONFIG, "abcd"),
        (part::keys::METHOD, "lightcuts"),
        (part::keys::SEED, "1"),
    ] {
        m.push((name.to_string(), value.to_string()));
    }
    m
}

/// Mutates the text of the metadata: values get the text mutations (numbers become
/// extreme), keys are dropped or given twice.
pub(super) fn mutate_meta(rng: &mut Rng, meta: &mut Vec<(String, String)>) {
    let i = rng.below(meta.len());
    match rng.below(6) {
        0 => {
            meta.remove(i);
        }
        1 => {
            let (k, v) = meta[i].clone();
            let j = rng.below(meta.len());
            meta[j] = (k, v);
        }
        _ => {
            let mut v = meta[i].1.clone().into_bytes();
            for _ in 0..1 + rng.below(3) {
                mutate_once(rng, &mut v, &[], &[], false);
            }
            meta[i].1 = String::from_utf8_lossy(&v).into_owned();
        }
    }
    meta.sort();
    meta.dedup_by(|a, b| a.0 == b.0);
}

#[test]
pub(super) fn merge_mutations() {
    let dir = scratch("mutation_merge");
    let full = film(8, 6);
    let parts: Vec<(Film, Vec<(String, String)>)> = (0..2)
        .map(|k| {
            (
                region::crop(&full, region::partition(8, 6, k, 2)),
                part_meta(k),
            )
        })
        .collect();
    let paths: Vec<PathBuf> = (0..2).map(|k| dir.join(format!("p{k}.exr"))).collect();
    let bytes: Vec<Vec<u8>> = parts
        .iter()
        .enumerate()
        .map(|(k, (f, m))| exr_bytes(&dir, &format!("p{k}.exr"), f, m))
        .collect();
    let merged = part::merge(&paths).expect("merge");
    assert_eq!(merged.film, full);
    // The fuzz input picks the mode: byte mutations of one part's file, or mutations of
    // the metadata it records (which the bytes rarely reach intact).
    let seeds = bytes.clone();
    fuzz("merge", 8, seeds, &[], true, move |input| {
        let mut rng = Rng(input
            .iter()
            .fold(0u64, |h, &b| h.wrapping_mul(31) ^ u64::from(b)));
        let victim = rng.below(2);
        for (k, b) in bytes.iter().enumerate() {
            std::fs::write(&paths[k], b).map_err(|e| e.to_string())?;
        }
        if rng.below(2) == 0 {
            std::fs::write(&paths[victim], input).map_err(|e| e.to_string())?;
        } else {
            let (f, m) = &parts[victim];
            let mut m = m.clone();
            for _ in 0..1 + rng.below(3) {
                mutate_meta(&mut rng, &mut m);
            }
            if film::write_exr(&paths[victim], f, &m).is_err() {
                return Ok(Verdict::Rejected);
            }
        }
        let order: Vec<PathBuf> = if rng.below(4) == 0 {
            vec![paths[victim].clone()]
        } else {
            paths.clone()
        };
        match part::merge(&order) {
            Ok(m) => check_film(&m.film),
            Err(Error::Usage(m)) if m.contains(&*dir.to_string_lossy()) && !m.contains('\n') => {
                Ok(Verdict::Rejected)
            }
            Err(e) => input_error(&e, &dir),
        }
    });
}

/// A scene lit by the environment map `env.<ext>`.
pub(super) fn env_scene(ext: &str) -> String {
    format!(
        "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\nfov_y = 40\n\
         width = 8\nheight = 8\n\n[[light]]\ntype = \"environment\"\nfile = \"env.{ext}\"\n\
         scale = 2.0\n\n[vpl]\nenv_count = 8\n"
    )
}

pub(super) fn hdr_bytes(w: u32, h: u32) -> Vec<u8> {
    let px: Vec<image::Rgb<f32>> = (0..w * h)
        .map(|i| image::Rgb([i as f32 * 0.1, 1.0, 0.25]))
        .collect();
    let mut out = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut out)
        .encode(&px, w as usize, h as usize)
        .expect("encode hdr");
    out
}

/// Fuzzes the environment map `env.<ext>` of a scene, starting from `seeds`.
pub(super) fn fuzz_environment_map(ext: &str, seeds: Vec<Vec<u8>>, seed: u64) {
    let dir = scratch(&format!("mutation_env_{ext}"));
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, env_scene(ext)).expect("scene");
    let map = dir.join(format!("env.{ext}"));
    std::fs::write(&map, &seeds[0]).expect("env");
    let r = Scene::load(&scene, &Overrides::default());
    assert!(r.is_ok(), "{ext}: {:?}", r.err().map(|e| e.to_string()));
    fuzz(
        &format!("env_{ext}"),
        seed,
        seeds,
        &[],
        true,
        move |input| {
            std::fs::write(&map, input).map_err(|e| e.to_string())?;
            judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
        },
    );
}

#[test]
pub(super) fn exr_environment_map_mutations() {
    let dir = scratch("mutation_env_seed_exr");
    let seeds = vec![
        exr_bytes(&dir, "a.exr", &film(6, 3), &[]),
        exr_bytes(&dir, "b.exr", &film(1, 1), &[]),
    ];
    fuzz_environment_map("exr", seeds, 9);
}

#[test]
pub(super) fn hdr_environment_map_mutations() {
    fuzz_environment_map("hdr", vec![hdr_bytes(6, 3), hdr_bytes(1, 2)], 10);
}

// Regression cases: the smallest form of each input the fuzzing above found mishandled.
