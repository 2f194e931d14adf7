//! `LightSource "infinite"` with an image: pbrt-v4 stores environment maps in the
//! equal-area octahedral square parameterisation ("File Format: Lights"; the mapping of
//! Clarberg, "Fast Equal-Area Mapping of the (Hemi)Sphere using SIMD", JGT 2008). The
//! renderer's environment is a latitude-longitude map with `+y` up
//! ([`crate::scene::environment`]), so the square is resampled into one, through the
//! light's transform.

use crate::math::Rgb;
use crate::scene::material::Texture;
use glam::{DMat4, DVec3};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Most lat-long rows of a resampled map (its width is twice its height).
const MAX_ROWS: usize = 1024;

/// Clarberg's equal-area mapping from the unit sphere to `[0, 1]²`.
pub fn sphere_to_square(d: DVec3) -> (f64, f64) {
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    let r = (1.0 - z).max(0.0).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    let b = if a == 0.0 { 0.0 } else { b / a };
    let mut phi = b.atan() / FRAC_PI_2;
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        std::mem::swap(&mut u, &mut v);
        u = 1.0 - u;
        v = 1.0 - v;
    }
    ((u.copysign(d.x) + 1.0) * 0.5, (v.copysign(d.y) + 1.0) * 0.5)
}

/// The lat-long texels (`2n × n`, row 0 at the zenith `+y`) of the equal-area square map
/// `image` seen through `world_from_light`, times `scale`.
pub fn resample(image: &Texture, world_from_light: DMat4, scale: Rgb) -> (usize, usize, Vec<Rgb>) {
    resample_with(image, world_from_light, scale, sphere_to_square)
}

/// The lat-long texels (`2n × n`, row 0 at the zenith `+y`) of `image`, whose texel
/// coordinates in `[0, 1]²` of a unit direction in light space are `map`'s, seen through
/// `world_from_light`, times `scale` (nearest texel).
pub fn resample_with(
    image: &Texture,
    world_from_light: DMat4,
    scale: Rgb,
    map: impl Fn(DVec3) -> (f64, f64),
) -> (usize, usize, Vec<Rgb>) {
    let light_from_world = world_from_light.inverse();
    let h = image.height.clamp(1, MAX_ROWS);
    let w = 2 * h;
    let mut texels = Vec::with_capacity(w * h);
    for row in 0..h {
        let theta = PI * (row as f64 + 0.5) / h as f64;
        for col in 0..w {
            let phi = TAU * (col as f64 + 0.5) / w as f64;
            let world = DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            let d = light_from_world
                .transform_vector3(world)
                .normalize_or_zero();
            let (u, v) = map(d);
            let x = ((u * image.width as f64) as usize).min(image.width - 1);
            let y = ((v * image.height as f64) as usize).min(image.height - 1);
            let t = image.texels[y * image.width + x] * scale;
            texels.push(if t.is_finite() {
                t.max(Rgb::ZERO)
            } else {
                Rgb::ZERO
            });
        }
    }
    (w, h, texels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_covers_the_square_and_the_poles_land_where_expected() {
        let (u, v) = sphere_to_square(DVec3::Z);
        assert!((u - 0.5).abs() < 1e-12 && (v - 0.5).abs() < 1e-12);
        let (u, v) = sphere_to_square(-DVec3::Z);
        assert!((u - 1.0).abs() < 1e-12 || u.abs() < 1e-12, "{u} {v}");
        // Equal area: a uniform grid of directions fills the quadrants evenly.
        let mut counts = [0usize; 4];
        for i in 0..100 {
            for j in 0..100 {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 100.0;
                let p = TAU * (j as f64 + 0.5) / 100.0;
                let s = (1.0 - z * z).sqrt();
                let (u, v) = sphere_to_square(DVec3::new(s * p.cos(), s * p.sin(), z));
                counts[usize::from(u > 0.5) + 2 * usize::from(v > 0.5)] += 1;
            }
        }
        assert!(counts.iter().all(|&c| c == 2500), "{counts:?}");
    }
}
