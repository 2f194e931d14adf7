//! Unit tests of the sample layout ([`super::compatible`], the blocks): creases, depth
//! steps (a thin one between parallel planes included), other glossy lobes and distance
//! break compatibility; a block's children tile it.

use super::*;
use crate::math::Rgb;
use crate::scene::Bsdf;

fn gp(position: Vec3, normal: Vec3, ks: f32) -> GatherPoint {
    GatherPoint {
        position,
        normal,
        ng: normal,
        wo: normal,
        bsdf: Bsdf {
            kd: Rgb::splat(0.5),
            ks: Rgb::splat(ks),
            ns: 10.0,
        },
        weight: 1.0,
        time: 0.0,
    }
}

#[test]
fn compatibility_rejects_creases_steps_lobes_and_distance() {
    let a = gp(Vec3::ZERO, Vec3::Y, 0.0);
    let same = gp(Vec3::new(0.1, 0.0, 0.0), Vec3::Y, 0.0);
    assert!(compatible(&a, &same, 1.0) && compatible(&same, &a, 1.0));
    assert!(compatible(&a, &a, 0.0), "a point is compatible with itself");
    // 45° crease (a wall meeting the floor at 90° likewise).
    let crease = gp(
        Vec3::new(0.1, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0).normalize(),
        0.0,
    );
    assert!(!compatible(&a, &crease, 1.0));
    // A step in depth: parallel planes 0.1 apart, 0.1 sideways.
    let step = gp(Vec3::new(0.1, 0.1, 0.0), Vec3::Y, 0.0);
    assert!(!compatible(&a, &step, 1.0));
    // Another glossy lobe.
    let glossy = gp(Vec3::new(0.1, 0.0, 0.0), Vec3::Y, 0.3);
    assert!(!compatible(&a, &glossy, 1.0));
    // Beyond the reach.
    assert!(!compatible(&a, &same, 0.05));
}

/// A surface 1 cm below a parallel one, 1 m away (the light panel under the Cornell
/// box's ceiling) is a step, though its offset is a sine of only 0.01; two facets
/// meeting at a 10° bend are not, whatever the distance.
#[test]
fn compatibility_rejects_a_thin_step_between_parallel_planes() {
    let down = Vec3::NEG_Y;
    let ceiling = gp(Vec3::new(0.0, 1.99, 0.0), down, 0.0);
    let far = gp(Vec3::new(0.0, 1.99, -1.0), down, 0.0);
    let panel = gp(Vec3::new(0.0, 1.98, -1.0), down, 0.0);
    assert!(compatible(&ceiling, &far, 2.0));
    assert!(!compatible(&ceiling, &panel, 2.0) && !compatible(&panel, &ceiling, 2.0));
    // Facets through the origin, bent by 10° about the z axis.
    let t = 10f32.to_radians();
    let n2 = Vec3::new(-t.sin(), t.cos(), 0.0);
    let flat = gp(Vec3::new(-0.5, 0.0, 0.3), Vec3::Y, 0.0);
    let bent = gp(Vec3::new(t.cos(), t.sin(), 0.0) * 0.5, n2, 0.0);
    assert!(compatible(&flat, &bent, 2.0) && compatible(&bent, &flat, 2.0));
}

#[test]
fn block_children_tile_the_parent() {
    for b in [
        Block {
            x0: 0,
            y0: 0,
            x1: 8,
            y1: 8,
        },
        Block {
            x0: 3,
            y0: 5,
            x1: 8,
            y1: 6,
        },
        Block {
            x0: 16,
            y0: 8,
            x1: 23,
            y1: 13,
        },
    ] {
        let mut count = vec![0u32; 64 * 64];
        for c in b.children() {
            assert!(c.x1 > c.x0 && c.y1 > c.y0);
            for y in c.y0..c.y1 {
                for x in c.x0..c.x1 {
                    count[(y * 64 + x) as usize] += 1;
                }
            }
        }
        for y in 0..64 {
            for x in 0..64 {
                let inside = (b.x0..b.x1).contains(&x) && (b.y0..b.y1).contains(&y);
                assert_eq!(count[(y * 64 + x) as usize], u32::from(inside), "{b:?}");
            }
        }
    }
}
