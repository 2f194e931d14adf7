//! Shared preparation (`manylight prepare`, `render --load-prep`): the VPL set generated
//! once and reused by every task of an array job, in a small container that records what
//! it was made from, so that a preparation of another scene, seed or VPL setting is
//! refused instead of silently rendering the wrong lights.
//!
//! Layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `MLPREP\0\x02` (version 2) |
//! | 8 | `u64` [`scene_hash`] of the scene it was prepared for |
//! | 8 | `u64` seed |
//! | 8 | `u64` length `L` of the VPL file that follows |
//! | `L` | a VPL file ([`crate::light::io`], the `--save-vpls` format) |
//! | 8 | `u64` length `T` of the light-tree section (0: no trees) |
//! | 8 | `u64` FNV-1a hash of the tree section (guards against corruption) |
//! | `T` | per kind (omni, oriented, directional): `u64` root (`u64::MAX`: none), `u64` node count, nodes of 64 bytes (16 little-endian `f32`/`u32` in [`LightNode`] field order) |
//! | 8 | `u64` length `I` of the input list |
//! | `I` | the scene's input files when it was prepared: a JSON list of `{path, sha256}` (paths through [`crate::util::provenance::escape_os`]) |
//!
//! A render that loads a preparation hashes the scene's inputs again and refuses the
//! preparation when one differs (a texture or an included file edited since), naming it.
//!
//! The light trees (`prepare --light-tree`) pay for Lightcuts: on the Cornell box with
//! 10⁶ VPLs building them takes ~4.8 s against ~0.5 s for generating the VPLs. They are
//! built with the scene diagonal and seed that Lightcuts uses, so a loaded tree equals a
//! rebuilt one and the image is unchanged.

use crate::batch::part::Fnv;
use crate::light::tree::{Kind, LightNode, LightTree, LightTrees};
use crate::light::{io, LightSet};
use crate::scene::Scene;
use crate::util::error::{Error, Result};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"MLPREP\0\x02";
/// The magic of version 1, which recorded no input digests.
const MAGIC_V1: &[u8; 8] = b"MLPREP\0\x01";

/// A stable hash of what determines the VPLs and the gather points: the scene file's
/// bytes, the loaded geometry (so edited OBJ files count), the camera and the `[vpl]`
/// settings after command-line overrides. Materials and textures of referenced files are
/// covered only through the scene file (documented limitation).
pub fn scene_hash(scene: &Scene) -> u64 {
    let text = crate::util::input::read(&scene.path).unwrap_or_default();
    let mut h = Fnv::default()
        .bytes(&text)
        .str(&format!("{:?}", scene.camera))
        .str(&format!("{:?}", scene.vpl))
        .bytes(&(scene.positions().len() as u64).to_le_bytes())
        .bytes(&(scene.indices().len() as u64).to_le_bytes());
    for p in scene.positions() {
        for c in p.to_array() {
            h = h.bytes(&c.to_le_bytes());
        }
    }
    for t in scene.indices() {
        for i in t {
            h = h.bytes(&i.to_le_bytes());
        }
    }
    h.finish()
}

/// The hash of a VPL set (over its file encoding), recorded in partial images.
pub fn vpl_hash(set: &LightSet) -> u64 {
    Fnv::default().bytes(&io::encode(set)).finish()
}

/// Builds the light trees of `set` exactly as Lightcuts would for `scene`.
pub fn build_trees(scene: &Scene, set: &LightSet) -> LightTrees {
    LightTrees::build(set, scene.diagonal(), scene.vpl.seed)
}

fn encode_trees(trees: &LightTrees) -> Vec<u8> {
    let mut out = Vec::new();
    for t in [&trees.omni, &trees.oriented, &trees.directional] {
        out.extend_from_slice(&t.root.map_or(u64::MAX, u64::from).to_le_bytes());
        out.extend_from_slice(&(t.nodes.len() as u64).to_le_bytes());
        for n in &t.nodes {
            for v in [n.min, n.max, n.axis] {
                for c in v.to_array() {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
            out.extend_from_slice(&n.cone_angle.to_le_bytes());
            for c in n.intensity.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
            for i in [n.rep, n.left, n.right] {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
    }
    out
}

/// Decodes the tree section; every index is checked (children before their parent,
/// representatives inside the light arrays), so traversal cannot go out of bounds or loop,
/// and every number is finite (intensities and cone angles in range).
fn decode_trees(b: &[u8], set: &LightSet, path: &Path) -> Result<LightTrees> {
    let bad = |m: String| Error::input(path, None, format!("corrupt light trees: {m}"));
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8]> {
        let s = b.get(at..at + n).ok_or_else(|| bad("truncated".into()))?;
        at += n;
        Ok(s)
    };
    let word = |s: &[u8], i: usize| [s[4 * i], s[4 * i + 1], s[4 * i + 2], s[4 * i + 3]];
    let mut trees = Vec::with_capacity(3);
    for (kind, lights) in [
        (Kind::Omni, set.omni.len()),
        (Kind::Oriented, set.oriented.len()),
        (Kind::Directional, set.directional.len()),
    ] {
        let u = |s: &[u8]| u64::from_le_bytes(s.try_into().unwrap_or([0; 8]));
        let root = u(take(8)?);
        let count = u(take(8)?);
        if count > 2 * lights as u64 {
            return Err(bad(format!("{count} nodes for {lights} lights")));
        }
        let mut nodes = Vec::with_capacity(count as usize);
        for i in 0..count as usize {
            let s = take(64)?;
            let f = |k: usize| f32::from_le_bytes(word(s, k));
            let v = |k: usize| glam::Vec3::new(f(k), f(k + 1), f(k + 2));
            let w = |k: usize| u32::from_le_bytes(word(s, k));
            let n = LightNode {
                min: v(0),
                max: v(3),
                axis: v(6),
                cone_angle: f(9),
                intensity: v(10),
                rep: w(13),
                left: w(14),
                right: w(15),
            };
            let children_ok = n.is_leaf() || ((n.left as usize) < i && (n.right as usize) < i);
            // A node's intensity sums at most `MAX_VPLS` lights of the bounded intensity, and
            // its box holds in-bounds positions ([`crate::util::limits`]).
            let max = crate::util::limits::MAX_VPL_INTENSITY * crate::util::limits::MAX_VPLS as f32;
            let values_ok = crate::util::limits::position_ok(n.min)
                && crate::util::limits::position_ok(n.max)
                && n.axis.is_finite()
                && n.cone_angle.is_finite()
                && crate::util::limits::emission_ok(n.intensity, max);
            if !values_ok {
                return Err(bad(format!(
                    "node {i} holds non-finite or out-of-range values"
                )));
            }
            if !children_ok || n.rep as usize >= lights {
                return Err(bad(format!("node {i} has out-of-range indices")));
            }
            // The traversal compares and divides by these: a NaN bound or intensity would
            // turn into NaN pixels or a refinement order that never settles.
            let usable = n.min.is_finite()
                && n.max.is_finite()
                && n.axis.is_finite()
                && (0.0..=std::f32::consts::PI).contains(&n.cone_angle)
                && n.intensity.is_finite()
                && n.intensity.min_element() >= 0.0;
            if !usable {
                return Err(bad(format!("node {i} holds non-finite or negative values")));
            }
            nodes.push(n);
        }
        let root = match root {
            u64::MAX => None,
            r if r < count => Some(r as u32),
            r => return Err(bad(format!("root {r} of {count} nodes"))),
        };
        if root.is_none() != (lights == 0) {
            return Err(bad("tree does not match the VPL set".into()));
        }
        trees.push(LightTree { kind, nodes, root });
    }
    let mut it = trees.into_iter();
    match (it.next(), it.next(), it.next()) {
        (Some(omni), Some(oriented), Some(directional)) => Ok(LightTrees {
            omni,
            oriented,
            directional,
        }),
        _ => Err(bad("missing trees".into())),
    }
}

/// [`stage`] as a run of its own: one output, committed at once.
pub fn save(path: &Path, scene: &Scene, set: &LightSet, trees: Option<&LightTrees>) -> Result<()> {
    let mut out = crate::output::Outputs::new();
    out.declare(path, crate::output::Kind::Prep)?;
    stage(&mut out, path, scene, set, trees)?;
    out.commit()?;
    Ok(())
}

/// Stages the preparation of `scene` at `path` in `out`, with the light trees when given.
pub fn stage(
    out: &mut crate::output::Outputs,
    path: &Path,
    scene: &Scene,
    set: &LightSet,
    trees: Option<&LightTrees>,
) -> Result<()> {
    let vpls = io::encode(set);
    let tree_bytes = trees.map(encode_trees).unwrap_or_default();
    let paths: Vec<&Path> = scene.inputs().iter().map(PathBuf::as_path).collect();
    let inputs =
        crate::util::provenance::inputs_json(&crate::util::provenance::hash_inputs(&paths)?);
    let mut bytes = Vec::with_capacity(48 + vpls.len() + tree_bytes.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&scene_hash(scene).to_le_bytes());
    bytes.extend_from_slice(&scene.vpl.seed.to_le_bytes());
    bytes.extend_from_slice(&(vpls.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&vpls);
    bytes.extend_from_slice(&(tree_bytes.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&Fnv::default().bytes(&tree_bytes).finish().to_le_bytes());
    bytes.extend_from_slice(&tree_bytes);
    bytes.extend_from_slice(&(inputs.len() as u64).to_le_bytes());
    bytes.extend_from_slice(inputs.as_bytes());
    out.stage(path, |w| {
        std::io::Write::write_all(w, &bytes).map_err(Into::into)
    })?;
    Ok(())
}

/// The length of a preparation's VPL section from its header, bounded by the file's
/// length; `None` when the file cannot be read (the loader then reports why).
pub fn vpl_bytes(path: &Path) -> Option<u64> {
    use std::io::Read;
    let (mut f, len) = crate::util::input::open(path).ok()?;
    let mut head = [0u8; 32];
    f.read_exact(&mut head).ok()?;
    let n = u64::from_le_bytes(head[24..32].try_into().ok()?);
    Some(n.min(len))
}

/// Reads a preparation and checks it was made for `scene` (same [`scene_hash`], seed);
/// returns the VPLs and, when stored, their light trees.
pub fn load(path: &Path, scene: &Scene) -> Result<(LightSet, Option<LightTrees>)> {
    let bytes = crate::util::input::read(path)?;
    let bad = |m: String| Error::input(path, None, m);
    if bytes.len() >= 8 && &bytes[..8] == MAGIC_V1 {
        return Err(bad(
            "a preparation of an earlier version, which did not record its inputs; run `manylight prepare` again"
                .into(),
        ));
    }
    if bytes.len() < 32 || &bytes[..8] != MAGIC {
        return Err(bad(
            "not a preparation (expected a file written by `manylight prepare`)".into(),
        ));
    }
    let u64_at = |o: usize| -> Option<u64> {
        Some(u64::from_le_bytes(bytes.get(o..o + 8)?.try_into().ok()?))
    };
    let (hash, seed, len) = (
        u64_at(8).unwrap_or(0),
        u64_at(16).unwrap_or(0),
        u64_at(24).unwrap_or(0),
    );
    if seed != scene.vpl.seed {
        return Err(bad(format!(
            "prepared with seed {seed}, but this render uses seed {}",
            scene.vpl.seed
        )));
    }
    let want = scene_hash(scene);
    if hash != want {
        return Err(bad(format!(
            "prepared for another scene or VPL setting (scene hash {hash:016x}, this render's {want:016x}); run `manylight prepare` again with the same scene and options"
        )));
    }
    let truncated = || bad("truncated or corrupt preparation".into());
    let vpl_end = usize::try_from(len)
        .ok()
        .and_then(|l| l.checked_add(32))
        .filter(|&e| e <= bytes.len())
        .ok_or_else(truncated)?;
    let set = io::decode(&bytes[32..vpl_end], path)?;
    let tree_len = u64_at(vpl_end).ok_or_else(truncated)?;
    let tree_hash = u64_at(vpl_end + 8).ok_or_else(truncated)?;
    let tree_end = usize::try_from(tree_len)
        .ok()
        .and_then(|l| l.checked_add(vpl_end + 16))
        .filter(|&e| e <= bytes.len())
        .ok_or_else(truncated)?;
    let tree_bytes = &bytes[vpl_end + 16..tree_end];
    if Fnv::default().bytes(tree_bytes).finish() != tree_hash {
        return Err(truncated());
    }
    let input_len = u64_at(tree_end).ok_or_else(truncated)?;
    let recorded = &bytes[tree_end + 8..];
    if input_len != recorded.len() as u64 {
        return Err(truncated());
    }
    let recorded = std::str::from_utf8(recorded)
        .ok()
        .and_then(crate::util::provenance::parse_inputs_json)
        .ok_or_else(truncated)?;
    let paths: Vec<&Path> = scene.inputs().iter().map(PathBuf::as_path).collect();
    let now = crate::util::provenance::hash_inputs(&paths)?;
    let now: Vec<(String, String)> = now
        .iter()
        .map(|i| {
            (
                crate::util::provenance::escape_path(&i.path),
                i.sha256.clone(),
            )
        })
        .collect();
    if let Some(why) =
        crate::util::provenance::inputs_differ(&recorded, &now, "when prepared", "now")
    {
        return Err(bad(format!(
            "prepared from other inputs: {why}; run `manylight prepare` again"
        )));
    }
    let trees = if tree_bytes.is_empty() {
        None
    } else {
        Some(decode_trees(tree_bytes, &set, path)?)
    };
    Ok((set, trees))
}
