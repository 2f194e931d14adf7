//! `--save-vpls` / `--load-vpls`: a small binary file so that different methods, backends
//! and runs use identical lights.
//!
//! Layout (all little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `MLVPL\0\0\x01` (format version 1) |
//! | 8 | `u64` number of light paths that made the set |
//! | 8 × 3 | `u64` counts: omni, oriented, directional |
//! | 24 each | omni: position xyz, intensity rgb (`f32`, W/sr) |
//! | 36 each | oriented: position xyz, normal xyz, intensity rgb (`f32`, W/sr) |
//! | 24 each | directional: direction xyz (of travel), irradiance rgb (`f32`, W/m²) |

use super::{DirectionalVpl, LightSet, OmniVpl, OrientedVpl};
use crate::util::error::{Error, Result};
use glam::Vec3;
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"MLVPL\0\0\x01";

/// Stages the set at `path` in `out` (see [`crate::output`]).
pub fn stage(out: &mut crate::output::Outputs, path: &Path, set: &LightSet) -> Result<()> {
    let bytes = encode(set);
    out.stage(path, |w| w.write_all(&bytes).map_err(Into::into))?;
    Ok(())
}

/// [`stage`] as a run of its own: one output, committed at once.
pub fn save(path: &Path, set: &LightSet) -> Result<()> {
    let mut out = crate::output::Outputs::new();
    out.declare(path, crate::output::Kind::Vpl)?;
    stage(&mut out, path, set)?;
    out.commit()?;
    Ok(())
}

/// The bytes of the file [`save`] writes (the layout above).
pub fn encode(set: &LightSet) -> Vec<u8> {
    let mut out = Vec::with_capacity(
        40 + 24 * set.omni.len() + 36 * set.oriented.len() + 24 * set.directional.len(),
    );
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&set.paths.to_le_bytes());
    for n in [set.omni.len(), set.oriented.len(), set.directional.len()] {
        out.extend_from_slice(&(n as u64).to_le_bytes());
    }
    let mut v3 = |v: Vec3| {
        for c in v.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    };
    for l in &set.omni {
        v3(l.position);
        v3(l.intensity);
    }
    for l in &set.oriented {
        v3(l.position);
        v3(l.normal);
        v3(l.intensity);
    }
    for l in &set.directional {
        v3(l.direction);
        v3(l.irradiance);
    }
    out
}

/// Reads a set written by [`save`]; a short, corrupt or non-finite file is an input error.
pub fn load(path: &Path) -> Result<LightSet> {
    let bytes = crate::util::input::read(path)?;
    decode(&bytes, path)
}

/// Decodes the bytes of a VPL file (`path` names it in errors); the fuzz target's entry.
pub fn decode(bytes: &[u8], path: &Path) -> Result<LightSet> {
    let bad = |msg: &str| Error::input(path, None, format!("not a valid VPL file: {msg}"));
    if bytes.len() < 40 || &bytes[..8] != MAGIC {
        return Err(bad(
            "wrong magic or too short (expected a file written by --save-vpls)",
        ));
    }
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
    let paths = u64_at(8);
    let (no, nr, nd) = (u64_at(16), u64_at(24), u64_at(32));
    let need = no
        .checked_mul(24)
        .and_then(|a| nr.checked_mul(36).and_then(|b| a.checked_add(b)))
        .and_then(|a| nd.checked_mul(24).and_then(|b| a.checked_add(b)))
        .and_then(|a| a.checked_add(40));
    if need != Some(bytes.len() as u64) {
        return Err(bad("its length does not match the counts in its header"));
    }
    let mut off = 40usize;
    let mut v3 = || {
        let mut c = [0f32; 3];
        for x in &mut c {
            *x = f32::from_le_bytes(bytes[off..off + 4].try_into().unwrap_or([0; 4]));
            off += 4;
        }
        Vec3::from(c)
    };
    let mut set = LightSet {
        paths,
        ..Default::default()
    };
    for _ in 0..no {
        set.omni.push(OmniVpl {
            position: v3(),
            intensity: v3(),
        });
    }
    for _ in 0..nr {
        set.oriented.push(OrientedVpl {
            position: v3(),
            normal: v3(),
            intensity: v3(),
        });
    }
    for _ in 0..nd {
        set.directional.push(DirectionalVpl {
            direction: v3(),
            irradiance: v3(),
        });
    }
    let finite = set
        .omni
        .iter()
        .all(|l| l.position.is_finite() && l.intensity.is_finite())
        && set
            .oriented
            .iter()
            .all(|l| l.position.is_finite() && l.normal.is_finite() && l.intensity.is_finite())
        && set
            .directional
            .iter()
            .all(|l| l.direction.is_finite() && l.irradiance.is_finite());
    if !finite {
        return Err(bad("it holds non-finite values"));
    }
    let unit = |v: Vec3| (v.length_squared() - 1.0).abs() < 1e-3;
    if !(set.oriented.iter().all(|l| unit(l.normal))
        && set.directional.iter().all(|l| unit(l.direction)))
    {
        return Err(bad("a normal or direction is not of unit length"));
    }
    let non_negative = |c: Vec3| c.min_element() >= 0.0;
    if !(set.omni.iter().all(|l| non_negative(l.intensity))
        && set.oriented.iter().all(|l| non_negative(l.intensity))
        && set.directional.iter().all(|l| non_negative(l.irradiance)))
    {
        return Err(bad("an intensity is negative"));
    }
    // Finite values beyond these bounds overflow the renderer's sums and squared
    // distances ([`crate::util::limits`]); the first offending light is named.
    use crate::util::limits::{emission_ok, emission_rule, position_ok, position_rule};
    let max = crate::util::limits::MAX_VPL_INTENSITY;
    let lights = set
        .omni
        .iter()
        .map(|l| ("omni", l.position, l.intensity))
        .chain(
            set.oriented
                .iter()
                .map(|l| ("oriented", l.position, l.intensity)),
        )
        .chain(
            set.directional
                .iter()
                .map(|l| ("directional", Vec3::ZERO, l.irradiance)),
        );
    for (i, (kind, p, c)) in lights.enumerate() {
        if !position_ok(p) {
            return Err(bad(&format!(
                "light {i} ({kind}): position {:?} {}",
                p.to_array(),
                position_rule()
            )));
        }
        if !emission_ok(c, max) {
            return Err(bad(&format!(
                "light {i} ({kind}): intensity {:?} {}",
                c.to_array(),
                emission_rule(max)
            )));
        }
    }
    Ok(set)
}
