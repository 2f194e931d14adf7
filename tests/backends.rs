//! Cross-checks of the backends (every fast path has a slow twin): Embree (every batch mode),
//! the obvhs BVH and the exhaustive backend agree on occlusion and closest hits of random
//! non-grazing segments and rays; invalid rays never crash a backend and count as
//! unoccluded misses.
//!
//! Self-contained (own RNG and scene generators) so it can become `mod backends;` of a single
//! integration-test binary. The Embree cases need `cfg(embree)`, which the package build
//! script sets for every target of the package, tests included; without it they print that
//! they are skipped.

use glam::Vec3;
use manylight::visibility::{self, bvh::BvhVisibility, exhaustive::ExhaustiveVisibility};
use manylight::visibility::{Geometry, Hit, Ray, Visibility};

/// SplitMix64: tiny, deterministic, good enough for test geometry.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
    fn vec(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
}

/// A triangle soup: `n` triangles with centres in the unit cube and edges up to `size`.
struct Mesh {
    positions: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
}

impl Mesh {
    fn soup(n: usize, size: f32, seed: u64) -> Mesh {
        let mut rng = Rng(seed);
        let mut positions = Vec::with_capacity(3 * n);
        for _ in 0..n {
            let c = rng.vec(0.0, 1.0);
            for _ in 0..3 {
                positions.push(c + rng.vec(-0.5 * size, 0.5 * size));
            }
        }
        let indices = (0..n as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        Mesh { positions, indices }
    }

    fn geom(&self) -> Geometry<'_> {
        Geometry {
            positions: &self.positions,
            indices: &self.indices,
            motion: None,
        }
    }
}

/// Every backend over `geom`, labelled (Embree once per batch mode when built in).
fn backends(geom: Geometry<'_>) -> Vec<(String, Box<dyn Visibility>)> {
    let mut all: Vec<(String, Box<dyn Visibility>)> = vec![
        (
            "exhaustive".into(),
            Box::new(ExhaustiveVisibility::new(geom)),
        ),
        ("bvh".into(), Box::new(BvhVisibility::new(geom))),
    ];
    all.extend(embree_backends(geom));
    all
}

#[cfg(embree)]
fn embree_backends(geom: Geometry<'_>) -> Vec<(String, Box<dyn Visibility>)> {
    use manylight::visibility::embree::{BatchMode, EmbreeVisibility};
    BatchMode::ALL
        .iter()
        .map(|&mode| {
            let e = EmbreeVisibility::new(geom)
                .expect("embree scene")
                .with_batch_mode(mode);
            let b: Box<dyn Visibility> = Box::new(e);
            (format!("embree/{}", mode.name()), b)
        })
        .collect()
}

#[cfg(not(embree))]
fn embree_backends(_: Geometry<'_>) -> Vec<(String, Box<dyn Visibility>)> {
    eprintln!("backends: Embree not built in, Embree cross-checks skipped");
    Vec::new()
}

/// Whether the ray passes within a relative margin of a triangle's edge, or meets a triangle
/// near its ends (`tnear`, `tfar`): there the f32 backends may legitimately disagree.
fn grazing(ray: &Ray, mesh: &Mesh, margin: f64) -> bool {
    let o = ray.origin.as_dvec3();
    let d = ray.dir.as_dvec3();
    mesh.indices.iter().any(|&[a, b, c]| {
        let v0 = mesh.positions[a as usize].as_dvec3();
        let e1 = mesh.positions[b as usize].as_dvec3() - v0;
        let e2 = mesh.positions[c as usize].as_dvec3() - v0;
        let area2 = e1.cross(e2).length();
        if area2 == 0.0 {
            // Exactly degenerate: no backend can report a hit.
            return false;
        }
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        // Nearly parallel to the plane: grazing if it could touch at all.
        if det.abs() <= 1e-6 * d.length() * area2 {
            return true;
        }
        let tv = o - v0;
        let u = tv.dot(pv) / det;
        let qv = tv.cross(e1);
        let v = d.dot(qv) / det;
        let t = e2.dot(qv) / det;
        let w = 1.0 - u - v;
        let inside_expanded = u >= -margin && v >= -margin && w >= -margin;
        let near_edge = u.abs() < margin || v.abs() < margin || w.abs() < margin;
        let tn = ray.tnear as f64;
        let tf = ray.tfar as f64;
        let near_ends =
            (t - tn).abs() < margin * (1.0 + tn) || (t - tf).abs() < margin * (1.0 + tf);
        inside_expanded && t > tn - margin && t < tf + margin && (near_edge || near_ends)
    })
}

/// `n` random non-grazing segments between points of a box slightly larger than the scene.
fn segments(mesh: &Mesh, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng(seed);
    let mut rays = Vec::with_capacity(n);
    while rays.len() < n {
        let r = Ray::segment(rng.vec(-0.2, 1.2), rng.vec(-0.2, 1.2), 1e-4);
        if !grazing(&r, mesh, 1e-4) {
            rays.push(r);
        }
    }
    rays
}

/// `n` random non-grazing rays with `tfar = ∞`, non-normalised directions (length 0.1–10).
fn infinite_rays(mesh: &Mesh, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng(seed);
    let mut rays = Vec::with_capacity(n);
    while rays.len() < n {
        let dir = rng.vec(-1.0, 1.0).normalize_or_zero() * rng.range(0.1, 10.0);
        if dir == Vec3::ZERO {
            continue;
        }
        let r = Ray {
            origin: rng.vec(-0.2, 1.2),
            tnear: 0.0,
            dir,
            tfar: f32::INFINITY,
            time: 0.0,
        };
        if !grazing(&r, mesh, 1e-4) {
            rays.push(r);
        }
    }
    rays
}

fn occlusion(vis: &dyn Visibility, rays: &[Ray]) -> Vec<bool> {
    let mut out = vec![false; rays.len()];
    vis.occluded_batch(rays, &mut out);
    out
}

fn hits_close(a: &Hit, b: &Hit) -> bool {
    let tol = 1e-4 * (1.0 + a.t.abs());
    (a.t - b.t).abs() <= tol
        && (a.prim == b.prim || (a.t - b.t).abs() <= 1e-6 * (1.0 + a.t.abs()))
        && (a.prim != b.prim || ((a.u - b.u).abs() < 1e-3 && (a.v - b.v).abs() < 1e-3))
}

/// Asserts every backend matches the exhaustive one on occlusion and closest hit of `rays`.
fn assert_agree(mesh: &Mesh, rays: &[Ray]) {
    let all = backends(mesh.geom());
    let (_, reference) = &all[0];
    let occ_ref = occlusion(reference.as_ref(), rays);
    let hit_ref: Vec<Option<Hit>> = rays.iter().map(|r| reference.intersect(r)).collect();
    let n_occ = occ_ref.iter().filter(|&&o| o).count();
    assert!(
        n_occ > rays.len() / 10 && n_occ < rays.len() * 9 / 10,
        "test scene too empty or too full: {n_occ} of {} occluded",
        rays.len()
    );
    for (name, vis) in &all[1..] {
        let occ = occlusion(vis.as_ref(), rays);
        let bad: Vec<usize> = (0..rays.len()).filter(|&i| occ[i] != occ_ref[i]).collect();
        assert!(
            bad.is_empty(),
            "{name}: {} occlusion mismatches, first ray {:?} (brute {})",
            bad.len(),
            rays[bad[0]],
            occ_ref[bad[0]]
        );
        for (i, r) in rays.iter().enumerate() {
            let h = vis.intersect(r);
            match (&hit_ref[i], &h) {
                (None, None) => {}
                (Some(a), Some(b)) if hits_close(a, b) => {}
                _ => panic!(
                    "{name}: closest hit of ray {i} {r:?}: {h:?}, brute {:?}",
                    hit_ref[i]
                ),
            }
            // Occlusion and closest hit are consistent.
            assert_eq!(h.is_some(), occ[i], "{name}: ray {i} occluded vs intersect");
        }
    }
}

#[test]
fn embree_cfg_matches_library() {
    assert_eq!(cfg!(embree), visibility::embree_available());
    if !visibility::embree_available() {
        eprintln!(
            "embree_cfg_matches_library: Embree not built in ({})",
            visibility::EMBREE_ADVICE
        );
    }
}

#[test]
fn segments_agree() {
    let mesh = Mesh::soup(300, 0.25, 1);
    let rays = segments(&mesh, 12_000, 2);
    assert_agree(&mesh, &rays);
}

#[test]
fn infinite_rays_agree() {
    let mesh = Mesh::soup(300, 0.25, 3);
    let rays = infinite_rays(&mesh, 10_000, 4);
    assert_agree(&mesh, &rays);
}

#[test]
fn directional_rays_over_a_quad() {
    // A 2×2 quad at y = 1; rays from below towards a "sun" (tfar = ∞) are occluded when they
    // pass through it, rays pointing away are not.
    let mesh = Mesh {
        positions: vec![
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
    };
    let sun = Vec3::new(0.1, 1.0, 0.2);
    let up = Ray {
        origin: Vec3::new(0.3, 0.0, -0.4),
        tnear: 1e-4,
        dir: sun * 3.0,
        tfar: f32::INFINITY,
        time: 0.0,
    };
    let down = Ray { dir: -sun, ..up };
    let beside = Ray {
        origin: Vec3::new(5.0, 0.0, 0.0),
        ..up
    };
    for (name, vis) in backends(mesh.geom()) {
        assert_eq!(
            occlusion(vis.as_ref(), &[up, down, beside]),
            [true, false, false],
            "{name}"
        );
        let h = vis
            .intersect(&up)
            .unwrap_or_else(|| panic!("{name}: no hit"));
        assert!((h.t - 1.0 / 3.0).abs() < 1e-6, "{name}: t = {}", h.t);
        assert!((up.at(h.t).y - 1.0).abs() < 1e-6, "{name}");
    }
}

#[test]
fn invalid_rays_are_unoccluded_misses() {
    let mesh = Mesh::soup(300, 0.25, 5);
    let good = segments(&mesh, 64, 6);
    let base = good[0];
    let nan = f32::NAN;
    let inf = f32::INFINITY;
    let invalid = [
        Ray {
            origin: Vec3::new(nan, 0.5, 0.5),
            ..base
        },
        Ray {
            origin: Vec3::new(inf, 0.5, 0.5),
            ..base
        },
        Ray {
            origin: Vec3::new(0.5, -inf, 0.5),
            ..base
        },
        Ray {
            dir: Vec3::new(nan, 1.0, 0.0),
            ..base
        },
        Ray {
            dir: Vec3::new(0.0, inf, 0.0),
            ..base
        },
        Ray {
            dir: Vec3::ZERO,
            ..base
        },
        Ray {
            tnear: -1e-3,
            ..base
        },
        Ray { tnear: nan, ..base },
        Ray { tfar: nan, ..base },
        Ray {
            tnear: 0.6,
            tfar: 0.5,
            ..base
        },
        Ray { tfar: -inf, ..base },
        Ray { time: nan, ..base },
        Ray { time: 1.5, ..base },
        Ray { time: -0.1, ..base },
    ];
    for r in &invalid {
        assert!(!r.is_valid(), "{r:?} should be invalid");
    }
    // Interleave invalid and valid rays so packets mix active and inactive lanes.
    let mut rays = Vec::new();
    for (i, g) in good.iter().enumerate() {
        rays.push(*g);
        rays.push(invalid[i % invalid.len()]);
    }
    // Valid by the contract but beyond Embree's FLT_LARGE: must not crash either.
    let huge = Ray {
        origin: Vec3::new(1e30, 0.0, 0.0),
        ..base
    };
    let all = backends(mesh.geom());
    let occ_ref = occlusion(all[0].1.as_ref(), &good);
    for (name, vis) in &all {
        let occ = occlusion(vis.as_ref(), &rays);
        for (i, r) in rays.iter().enumerate() {
            if i % 2 == 1 {
                assert!(!occ[i], "{name}: invalid ray {r:?} reported occluded");
                assert!(vis.intersect(r).is_none(), "{name}: invalid ray {r:?} hit");
            } else {
                assert_eq!(
                    occ[i],
                    occ_ref[i / 2],
                    "{name}: valid ray {i} next to invalid ones"
                );
            }
        }
        assert!(!vis.occluded(&huge), "{name}: far-away ray occluded");
        let _ = vis.intersect(&huge);
        let mut none: [bool; 0] = [];
        vis.occluded_batch(&[], &mut none);
    }
}

#[test]
fn degenerate_triangles_and_empty_scene() {
    // Zero-area triangles (repeated vertex, collinear) mixed into a soup: every backend builds
    // and still agrees with brute force.
    let mut mesh = Mesh::soup(300, 0.25, 7);
    let n = mesh.positions.len() as u32;
    mesh.positions.push(Vec3::new(0.5, 0.5, 0.5));
    mesh.positions.push(Vec3::new(0.6, 0.6, 0.6));
    mesh.positions.push(Vec3::new(0.7, 0.7, 0.7));
    mesh.indices
        .extend([[n, n, n], [n, n + 1, n + 2], [n, n + 1, n + 1], [0, 0, 1]]);
    let rays = segments(&mesh, 10_000, 8);
    assert_agree(&mesh, &rays);

    let empty = Mesh {
        positions: Vec::new(),
        indices: Vec::new(),
    };
    for (name, vis) in backends(empty.geom()) {
        assert_eq!(
            occlusion(vis.as_ref(), &rays[..100]),
            vec![false; 100],
            "{name}"
        );
        assert!(vis.intersect(&rays[0]).is_none(), "{name}");
    }
}

#[test]
fn build_dispatches_every_available_kind() {
    let mesh = Mesh::soup(50, 0.25, 9);
    for kind in [
        visibility::BackendKind::Exhaustive,
        visibility::BackendKind::Bvh,
        visibility::BackendKind::Embree,
    ] {
        match visibility::build(kind, mesh.geom()) {
            Ok(v) => assert_eq!(v.name(), kind.name()),
            Err(e) => {
                assert_eq!(kind, visibility::BackendKind::Embree, "{kind}: {e}");
                assert!(!visibility::embree_available());
            }
        }
    }
}
