//! Rendering one image in parts on several machines: a deterministic partition of the
//! image into row bands (`render --part K/N`), partial EXRs that record which part they
//! are and what made them, and [`merge`], which assembles the parts and refuses any that
//! do not belong together.
//!
//! A partial EXR is a standard one: its display window is the whole image and its data
//! window the part's region at its place, so OpenEXR tools show it where it belongs; the
//! `manylight.part.*` attributes say which part it is. [`merge`] also accepts the earlier
//! layout (data window = display window = the region, at the origin), placed by those
//! attributes alone. Auxiliary layers ([`crate::render::aov`]) are merged like the image.
//!
//! Why the parts are bit-identical to a single render: gather points and every solver's
//! random streams are keyed by (seed, pixel, sample) or by global indices,
//! never by the thread or the part. Each task computes the same global state as the
//! full render (the gather buffer of the whole image, the matrix methods' rows, slices and
//! clusters) and writes only the pixels of its [`Region`]; solvers may skip work whose
//! output lies wholly outside it ([`crate::solver::Frame::region`]), and whatever they
//! write outside it is cropped away, so a solver that ignores the region is still correct.

use crate::film::region::{partition, Region};
use crate::film::{self, Film};
use crate::util::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Parses `K/N` (0 ≤ K < N, as Slurm's `--array=0-(N-1)` numbers tasks) and checks that
/// every part of an image `height` rows high gets at least one row.
pub fn parse_part(text: &str, height: usize) -> Result<(usize, usize)> {
    let bad = |why: String| Error::Usage(format!("--part {text}: {why}"));
    let (k, n) = text
        .split_once('/')
        .ok_or_else(|| bad("expected K/N, e.g. 0/4".into()))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| bad(format!("`{k}` is not a part index")))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| bad(format!("`{n}` is not a part count")))?;
    if n == 0 {
        return Err(bad("N must be at least 1".into()));
    }
    if k >= n {
        return Err(bad(format!(
            "K must be in 0..{n} (parts are numbered from 0)"
        )));
    }
    if n > height {
        return Err(bad(format!(
            "{n} parts of an image {height} rows high: some parts would be empty"
        )));
    }
    Ok((k, n))
}

/// 64-bit FNV-1a: a small stable hash for the identity of inputs (not cryptographic;
/// it guards against mixing parts by mistake, not against forgery).
#[derive(Clone, Copy, Debug)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    pub fn bytes(mut self, b: &[u8]) -> Self {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }

    /// Hashes `s` with its length, so concatenations cannot collide trivially.
    pub fn str(self, s: &str) -> Self {
        self.bytes(&(s.len() as u64).to_le_bytes())
            .bytes(s.as_bytes())
    }

    pub fn finish(self) -> u64 {
        self.0
    }

    pub fn hex(self) -> String {
        format!("{:016x}", self.0)
    }
}

/// Metadata names of a partial EXR (all under 32 bytes, see [`film::write_exr`]).
pub mod keys {
    pub const REGION: &str = "manylight.part.region";
    pub const K: &str = "manylight.part.k";
    pub const N: &str = "manylight.part.n";
    pub const FULL: &str = "manylight.part.full";
    pub const SCENE_HASH: &str = "manylight.scene_hash";
    pub const VPL_HASH: &str = "manylight.vpl_hash";
    pub const CONFIG: &str = "manylight.config_hash";
    pub const METHOD: &str = "manylight.method";
    pub const SEED: &str = "manylight.seed";
    pub const RENDER_SEED: &str = "manylight.render_seed";
}

/// The names whose values must agree across the parts of one image (besides the full
/// size and `N`, which [`merge`] checks with better messages).
/// Checked in this order, so the message names the most specific difference (the scene
/// hash covers the seed and the VPL options too).
const MUST_AGREE: [&str; 6] = [
    keys::SEED,
    keys::RENDER_SEED,
    keys::METHOD,
    keys::VPL_HASH,
    keys::CONFIG,
    keys::SCENE_HASH,
];

/// The input digests ([`crate::util::provenance::INPUTS_KEY`]) are compared before
/// `MUST_AGREE[INPUTS_AFTER]`: after the seeds and the method.
const INPUTS_AFTER: usize = 3;

/// Metadata that changes from part to part (or run to run) and is left out of the merged
/// image's header.
const PER_PART: [&str; 5] = [
    keys::REGION,
    keys::K,
    keys::N,
    "manylight.time_s",
    "manylight.shadow_rays",
];

/// The metadata lines that make an EXR a partial image (part `k` of `n`).
pub fn part_metadata(
    region: Region,
    k: usize,
    n: usize,
    full: (usize, usize),
) -> Vec<(String, String)> {
    vec![
        (keys::REGION.into(), region.to_text()),
        (keys::K.into(), k.to_string()),
        (keys::N.into(), n.to_string()),
        (keys::FULL.into(), format!("{}x{}", full.0, full.1)),
    ]
}

struct Part {
    path: PathBuf,
    meta: Vec<(String, String)>,
    k: usize,
    n: usize,
    full: (usize, usize),
    region: Region,
    /// Channels besides R, G, B (auxiliary layers), sorted.
    extra: Vec<String>,
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .unwrap_or(p.as_os_str())
        .to_string_lossy()
        .into_owned()
}

fn get<'a>(meta: &'a [(String, String)], name: &str) -> Option<&'a str> {
    meta.iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

fn read_part(path: &Path) -> Result<Part> {
    let meta = film::read_exr_metadata(path)?;
    let bad = |why: String| Error::input(path, None, format!("not a partial image: {why}"));
    let field = |name: &str| {
        get(&meta, name).ok_or_else(|| {
            bad(format!(
                "no `{name}` attribute (was it rendered with --part K/N?)"
            ))
        })
    };
    let num = |name: &str| -> Result<usize> {
        let v = field(name)?;
        v.parse()
            .map_err(|_| bad(format!("`{name}` is {v:?}, not a number")))
    };
    let (k, n) = (num(keys::K)?, num(keys::N)?);
    let full_text = field(keys::FULL)?;
    let full = full_text
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?)))
        .ok_or_else(|| bad(format!("`{}` is {full_text:?}", keys::FULL)))?;
    let region_text = field(keys::REGION)?;
    let r: Vec<usize> = region_text
        .split(',')
        .map(|v| v.parse())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(format!("`{}` is {region_text:?}", keys::REGION)))?;
    let [x0, y0, x1, y1] = r[..] else {
        return Err(bad(format!("`{}` is {region_text:?}", keys::REGION)));
    };
    if n == 0 || k >= n || x0 > x1 || y0 > y1 {
        return Err(bad(format!("part {k}/{n}, region {region_text}")));
    }
    // The counts size the merge's buffers: a corrupt header must not demand terabytes.
    let (w, h) = full;
    if w == 0 || h == 0 || w.checked_mul(h).is_none_or(|p| p > film::MAX_READ_PIXELS) {
        return Err(bad(format!("`{}` is `{full_text}`", keys::FULL)));
    }
    if n > h || x1 > w || y1 > h {
        return Err(bad(format!(
            "part {k}/{n}, region {region_text} of a {w}x{h} image"
        )));
    }
    let region = Region { x0, y0, x1, y1 };
    // The data window: the region at its place in the whole image, or (the earlier
    // layout) the region alone at the origin.
    let info = film::read_exr_info(path)?;
    let size = (region.width(), region.height());
    let origin = (x0 as i64, y0 as i64);
    let placed = info.display == full && info.data_origin == origin;
    let alone = info.display == size && info.data_origin == (0, 0);
    if info.data_size != size || !(placed || alone) {
        let (ox, oy) = info.data_origin;
        let (dw, dh) = info.data_size;
        return Err(Error::input(
            path,
            None,
            format!(
                "its data window ({dw}x{dh} at {ox},{oy} of a {}x{} display window) is not \
                 its region {region_text} of a {w}x{h} image",
                info.display.0, info.display.1
            ),
        ));
    }
    let mut extra: Vec<String> = info
        .channels
        .into_iter()
        .filter(|c| !["R", "G", "B"].contains(&c.as_str()))
        .collect();
    extra.sort();
    Ok(Part {
        path: path.to_path_buf(),
        meta,
        k,
        n,
        full,
        region,
        extra,
    })
}

/// An image assembled from its parts ([`merge`]).
#[derive(Debug)]
pub struct Merged {
    pub film: Film,
    /// The auxiliary channels the parts hold, assembled alike, sorted by name.
    pub channels: Vec<film::Channel>,
    /// The metadata the parts share (without what differs from part to part).
    pub metadata: Vec<(String, String)>,
}

/// Reads the partial images `parts`, checks that they are exactly the `N` parts of one
/// render (same scene, seed, method, settings and VPL set, every input file with the same
/// SHA-256 digest; each part's region the one
/// [`partition`] gives it; no part twice, none missing) and returns the assembled film
/// with its auxiliary channels (every part must hold the same ones) and the metadata the
/// parts share. Errors name the offending file.
pub fn merge(parts: &[PathBuf]) -> Result<Merged> {
    let first = parts
        .first()
        .ok_or_else(|| Error::Usage("merge: no parts given".into()))?;
    let parts = parts
        .iter()
        .map(|p| read_part(p))
        .collect::<Result<Vec<_>>>()?;
    let p0 = &parts[0];
    for p in &parts[1..] {
        let clash = |what: String| {
            Error::input(
                &p.path,
                None,
                format!("does not belong with {}: {what}", first.display()),
            )
        };
        if (p.n, p.full) != (p0.n, p0.full) {
            return Err(clash(format!(
                "part of {} of a {}x{} image, not of {} of {}x{}",
                p.n, p.full.0, p.full.1, p0.n, p0.full.0, p0.full.1
            )));
        }
        let inputs = |p: &Part| {
            get(&p.meta, crate::util::provenance::INPUTS_KEY)
                .and_then(crate::util::provenance::parse_inputs_json)
                .unwrap_or_default()
        };
        for (i, name) in MUST_AGREE.into_iter().enumerate() {
            // After the seed and the method, the inputs: an edited texture, mesh or
            // included file causes the differences of the hashes that follow.
            if i == INPUTS_AFTER {
                if let Some(why) = crate::util::provenance::inputs_differ(
                    &inputs(p),
                    &inputs(p0),
                    &format!("by {}", file_name(&p.path)),
                    &format!("by {}", file_name(&p0.path)),
                ) {
                    return Err(clash(why));
                }
            }
            let (a, b) = (get(&p.meta, name), get(&p0.meta, name));
            if a != b {
                // Values are shown escaped: they may hold any text, newlines included.
                let show = |v: Option<&str>| v.map_or("missing".to_string(), |v| format!("{v:?}"));
                return Err(clash(format!(
                    "different {name} ({} vs {})",
                    show(a),
                    show(b)
                )));
            }
        }
        if p.extra != p0.extra {
            let show = |c: &[String]| {
                if c.is_empty() {
                    "none".to_string()
                } else {
                    c.join(", ")
                }
            };
            return Err(clash(format!(
                "its extra channels are {}, not {}",
                show(&p.extra),
                show(&p0.extra)
            )));
        }
    }
    let (n, (w, h)) = (p0.n, p0.full);
    let mut seen: Vec<Option<&Path>> = vec![None; n];
    for p in &parts {
        let want = partition(w, h, p.k, n);
        if p.region != want {
            return Err(Error::input(
                &p.path,
                None,
                format!(
                    "part {}/{n} covers {} but that part of a {w}x{h} image is {}",
                    p.k,
                    p.region.to_text(),
                    want.to_text()
                ),
            ));
        }
        if let Some(other) = seen[p.k] {
            return Err(Error::input(
                &p.path,
                None,
                format!("overlaps {}: both are part {}/{n}", other.display(), p.k),
            ));
        }
        seen[p.k] = Some(&p.path);
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(k, _)| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::Usage(format!(
            "merge: missing part{} {} of {}",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            first.display()
        )));
    }
    let mut out = Film::new(w, h);
    let mut channels: Vec<film::Channel> = p0
        .extra
        .iter()
        .map(|name| film::Channel {
            name: name.clone(),
            values: vec![0.0; w * h],
        })
        .collect();
    for p in &parts {
        let (f, mut extra) = film::read_exr_layers(&p.path)?;
        // A NaN or infinite pixel of one part would pass silently into the merged image.
        let bad = f.count_nonfinite();
        if bad > 0 {
            return Err(Error::input(
                &p.path,
                None,
                format!("{bad} pixels are NaN or infinite; refusing to merge"),
            ));
        }
        // Auxiliary channels may hold infinities (depth where nothing is hit), not NaN.
        extra.sort_by(|a, b| a.name.cmp(&b.name));
        if !extra.iter().map(|c| &c.name).eq(p.extra.iter()) {
            return Err(Error::input(&p.path, None, "changed while it was merged"));
        }
        for c in &extra {
            let bad = c.values.iter().filter(|v| v.is_nan()).count();
            if bad > 0 {
                return Err(Error::input(
                    &p.path,
                    None,
                    format!(
                        "{bad} values of channel `{}` are NaN; refusing to merge",
                        c.name
                    ),
                ));
            }
        }
        let r = p.region;
        if (f.width, f.height) != (r.width(), r.height()) {
            return Err(Error::input(
                &p.path,
                None,
                format!(
                    "pixels are {}x{}, but its region {} is {}x{}",
                    f.width,
                    f.height,
                    r.to_text(),
                    r.width(),
                    r.height()
                ),
            ));
        }
        for y in 0..r.height() {
            let dst = (r.y0 + y) * w + r.x0;
            let src = y * f.width..(y + 1) * f.width;
            out.pixels[dst..dst + r.width()].copy_from_slice(&f.pixels[src.clone()]);
            // The header listed these channels, and read_exr_layers checked their sizes.
            for (to, from) in channels.iter_mut().zip(&extra) {
                to.values[dst..dst + r.width()].copy_from_slice(&from.values[src.clone()]);
            }
        }
    }
    let metadata = p0
        .meta
        .iter()
        .filter(|(k, _)| !PER_PART.contains(&k.as_str()))
        .cloned()
        .collect();
    Ok(Merged {
        film: out,
        channels,
        metadata,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_covers_each_row_once() {
        for (h, n) in [(1, 1), (7, 3), (64, 4), (10, 10), (5, 2)] {
            let mut rows = vec![0; h];
            for k in 0..n {
                let r = partition(9, h, k, n);
                assert_eq!((r.x0, r.x1), (0, 9));
                assert!(r.height() >= 1, "h {h} n {n} k {k}");
                for c in &mut rows[r.y0..r.y1] {
                    *c += 1;
                }
            }
            assert!(rows.iter().all(|&c| c == 1), "h {h} n {n}: {rows:?}");
        }
    }

    #[test]
    fn parse_part_refuses_bad_values() {
        assert_eq!(parse_part("3/4", 16).ok(), Some((3, 4)));
        for bad in ["4/4", "1", "a/4", "0/0", "-1/4", "0/17"] {
            assert!(parse_part(bad, 16).is_err(), "{bad}");
        }
    }
}
