//! Seeded mutation fuzzing of every parser, on stable Rust and inside the normal suite
//! (`cargo fuzz` needs nightly; its targets in `fuzz/` remain for machines that have it).
//!
//! Each test starts from valid inputs, applies a few thousand seeded mutations (bit flips,
//! byte runs inserted, deleted or duplicated, splices of another seed, numbers replaced by
//! extreme values, truncation, repeated lines, unicode) and runs the library's entry point
//! in-process under `catch_unwind`. Every case must end without a panic and within a time
//! budget, either in an input error that names the file on one line, or in a result whose
//! values are usable (finite, in range). `MANYLIGHT_FUZZ_ITERS=N` runs `N` cases per
//! parser instead, with no per-test time limit (for a longer local search).

use crate::common::repo;
use crate::common::scratch;
use manylight::batch::part;
use manylight::film::{self, region, Film};
use manylight::light::io as vpl_io;
use manylight::light::tree::LightTrees;
use manylight::light::{DirectionalVpl, LightSet, OmniVpl, OrientedVpl};
use manylight::scene::{Overrides, Scene};
use manylight::util::error::Error;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// Cases per parser in a normal run.
const DEFAULT_ITERS: usize = 2000;
/// Wall-clock limit of one parser's run in a normal run: past it the run stops early (the
/// suite must stay fast on a loaded 2-core machine); the number of cases run is printed.
const TEST_BUDGET: Duration = Duration::from_secs(8);
/// One case taking longer than this is a hang (the inputs are a few hundred bytes and load
/// in milliseconds; the margin is for a loaded shared machine).
const CASE_BUDGET: Duration = Duration::from_secs(30);

/// splitmix64: tiny, deterministic, good enough to drive mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Text that stands in for a number: overflowing, signed zero, non-finite, beyond `u64`,
/// huge counts.
const EXTREME_NUMBERS: &[&str] = &[
    "1e39",
    "-1e39",
    "1e308",
    "-0",
    "-0.0",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "18446744073709551616",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "4294967296",
    "2147483648",
    "65537",
    "100000000",
    "1e-45",
    "1e-39",
    "0",
    "-1",
    "0.0",
    "3.4028236e38",
    "99999999999999999999999999999",
    "1_000",
    "0x10",
];

/// Unicode and syntax fragments inserted at random places.
const FRAGMENTS: &[&str] = &[
    "é",
    "\u{0}",
    "\u{feff}",
    "日本語",
    "\u{10ffff}",
    "\u{202e}",
    "🦀",
    "\r\n",
    "\r",
    "\t",
    "\\",
    "\"",
    "'",
    "[",
    "]",
    "[[",
    "]]",
    "=",
    "{",
    "}",
    "#",
    ",",
    "\n",
    " ",
    "/",
    "..",
];

/// Binary words written over aligned positions of binary formats.
fn extreme_word(rng: &mut Rng) -> Vec<u8> {
    match rng.below(12) {
        0 => f32::NAN.to_le_bytes().to_vec(),
        1 => f32::INFINITY.to_le_bytes().to_vec(),
        2 => f32::NEG_INFINITY.to_le_bytes().to_vec(),
        3 => (-0.0f32).to_le_bytes().to_vec(),
        4 => f32::MAX.to_le_bytes().to_vec(),
        5 => f32::MIN_POSITIVE.to_le_bytes().to_vec(),
        6 => u32::MAX.to_le_bytes().to_vec(),
        7 => u64::MAX.to_le_bytes().to_vec(),
        8 => (1u64 << 40).to_le_bytes().to_vec(),
        9 => (i32::MAX as u32 + 1).to_le_bytes().to_vec(),
        10 => 0u64.to_le_bytes().to_vec(),
        _ => (rng.next() as u32 % 1000).to_le_bytes().to_vec(),
    }
}

/// A random byte range `start..end` of `len` bytes (at most `max` long).
fn range(rng: &mut Rng, len: usize, max: usize) -> (usize, usize) {
    let start = rng.below(len + 1);
    let end = (start + 1 + rng.below(max)).min(len);
    (start, end.max(start))
}

/// Byte ranges of the numbers in `b` (a digit run, with a leading sign and `.eE` inside).
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && (b[s - 1] == b'-' || b[s - 1] == b'+') {
                s -= 1;
            }
            let mut e = i;
            while e < b.len() && (b[e].is_ascii_digit() || b"._eE+-".contains(&b[e])) {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

/// Byte ranges of the lines of `b`, each with its newline.
fn lines(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < b.len() {
        out.push((s, b.len()));
    }
    out
}

/// One mutation of `data`; `others` are the seeds to splice from, `dict` the format's own
/// tokens (keys, directives), `binary` weights word overwrites over text edits.
fn mutate_once(rng: &mut Rng, data: &mut Vec<u8>, others: &[Vec<u8>], dict: &[&str], binary: bool) {
    let len = data.len();
    let choice = if binary && rng.below(3) == 0 {
        100
    } else {
        rng.below(14)
    };
    match choice {
        0 if len > 0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        1 if len > 0 => {
            let i = rng.below(len);
            data[i] = rng.next() as u8;
        }
        2 => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(8);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            data.splice(at..at, bytes);
        }
        3 if len > 0 => {
            let (s, e) = range(rng, len, 32);
            data.drain(s..e);
        }
        4 if len > 0 => {
            let (s, e) = range(rng, len, 64);
            let copy = data[s..e].to_vec();
            let at = rng.below(len + 1);
            let times = if rng.below(8) == 0 {
                1 + rng.below(50)
            } else {
                1
            };
            for _ in 0..times {
                data.splice(at..at, copy.iter().copied());
            }
        }
        5 if !others.is_empty() => {
            let other = rng.pick(others);
            let (s, e) = range(rng, other.len(), 128);
            let at = rng.below(len + 1);
            let cut = if rng.below(2) == 0 {
                (at + rng.below(64)).min(len)
            } else {
                at
            };
            data.splice(at..cut, other[s..e].iter().copied());
        }
        6..=8 => {
            let nums = numbers(data);
            if nums.is_empty() {
                return mutate_once(rng, data, others, dict, binary);
            }
            let (s, e) = *rng.pick(&nums);
            data.splice(s..e, rng.pick(EXTREME_NUMBERS).bytes());
        }
        9 => {
            let at = rng.below(len + 1);
            data.truncate(at);
        }
        10 => {
            let ls = lines(data);
            if ls.is_empty() {
                return;
            }
            let (s, e) = *rng.pick(&ls);
            let copy = data[s..e].to_vec();
            let times = if rng.below(4) == 0 {
                1 + rng.below(20)
            } else {
                1
            };
            let at = if rng.below(2) == 0 {
                e
            } else {
                rng.pick(&ls).0
            };
            for _ in 0..times {
                data.splice(at..at, copy.iter().copied());
            }
        }
        11 => {
            let at = rng.below(len + 1);
            data.splice(at..at, rng.pick(FRAGMENTS).bytes());
        }
        12 if !dict.is_empty() => {
            // A directive or key on a line of its own, or in the middle of one.
            let ls = lines(data);
            let at = if rng.below(2) == 0 && !ls.is_empty() {
                rng.pick(&ls).0
            } else {
                rng.below(len + 1)
            };
            let mut tok = rng.pick(dict).as_bytes().to_vec();
            tok.push(b'\n');
            data.splice(at..at, tok);
        }
        13 => {
            let ls = lines(data);
            if ls.len() >= 2 {
                let (a, b) = (*rng.pick(&ls), *rng.pick(&ls));
                let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
                if a.1 <= b.0 {
                    let (la, lb) = (data[a.0..a.1].to_vec(), data[b.0..b.1].to_vec());
                    data.splice(b.0..b.1, la);
                    data.splice(a.0..a.1, lb);
                }
            }
        }
        100 if len >= 4 => {
            let word = extreme_word(rng);
            let at = (rng.below(len) / 4) * 4;
            let end = (at + word.len()).min(len);
            data.splice(at..end, word[..end - at].iter().copied());
        }
        _ => {
            let at = rng.below(len + 1);
            data.splice(at..at, rng.pick(FRAGMENTS).bytes());
        }
    }
}

/// A mutated copy of one of `seeds` (one to four mutations, sometimes many more).
fn mutant(rng: &mut Rng, seeds: &[Vec<u8>], dict: &[&str], binary: bool) -> Vec<u8> {
    let mut data = rng.pick(seeds).clone();
    let n = if rng.below(10) == 0 {
        5 + rng.below(20)
    } else {
        1 + rng.below(4)
    };
    for _ in 0..n {
        mutate_once(rng, &mut data, seeds, dict, binary);
        // Keep inputs small: a parser's behaviour on huge inputs is not what this finds.
        data.truncate(1 << 16);
    }
    data
}

/// How a case ended, for the counts printed at the end.
enum Verdict {
    Accepted,
    Rejected,
}

/// What the oracle found wrong with a case that did not panic.
type Oracle = Result<Verdict, String>;

/// Cases to run: `MANYLIGHT_FUZZ_ITERS` or [`DEFAULT_ITERS`], and whether the per-test
/// budget applies (only to the default count).
fn iterations() -> (usize, bool) {
    match std::env::var("MANYLIGHT_FUZZ_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        Some(n) => (n, false),
        None => (DEFAULT_ITERS, true),
    }
}

/// Runs `run` on mutants of `seeds` (seeded by `seed`) on a worker thread while this
/// thread watches the clock, then asserts that no case panicked, hung or broke its oracle.
/// Returns the number of cases run.
fn fuzz<F>(
    name: &str,
    seed: u64,
    seeds: Vec<Vec<u8>>,
    dict: &'static [&'static str],
    binary: bool,
    run: F,
) -> usize
where
    F: Fn(&[u8]) -> Oracle + Send + 'static,
{
    let (iters, budgeted) = iterations();
    let current: Arc<Mutex<(Instant, Vec<u8>)>> =
        Arc::new(Mutex::new((Instant::now(), Vec::new())));
    let (tx, rx) = mpsc::channel();
    let cur = Arc::clone(&current);
    let start = Instant::now();
    std::thread::spawn(move || {
        let mut rng = Rng(seed);
        let (mut accepted, mut rejected, mut done) = (0usize, 0usize, 0usize);
        let mut failures: Vec<(Vec<u8>, String)> = Vec::new();
        for _ in 0..iters {
            if budgeted && start.elapsed() > TEST_BUDGET {
                break;
            }
            let input = mutant(&mut rng, &seeds, dict, binary);
            if let Ok(mut c) = cur.lock() {
                *c = (Instant::now(), input.clone());
            }
            let outcome = catch_unwind(AssertUnwindSafe(|| run(&input)));
            done += 1;
            match outcome {
                Ok(Ok(Verdict::Accepted)) => accepted += 1,
                Ok(Ok(Verdict::Rejected)) => rejected += 1,
                Ok(Err(why)) => failures.push((input, why)),
                Err(p) => {
                    let msg = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_default();
                    failures.push((input, format!("panic: {msg}")));
                }
            }
        }
        let _ = tx.send((done, accepted, rejected, failures));
    });
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok((done, accepted, rejected, failures)) => {
                println!(
                    "mutation {name}: {done} executions ({accepted} accepted, {rejected} rejected, {} failures) in {:.1} s",
                    failures.len(),
                    start.elapsed().as_secs_f64()
                );
                if let Some((input, why)) = failures.first() {
                    let saved = save_failure(name, input);
                    panic!(
                        "{name}: {} of {done} cases failed; first: {why}\ninput ({}): {:?}",
                        failures.len(),
                        saved.display(),
                        String::from_utf8_lossy(input)
                    );
                }
                return done;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let stuck = current
                    .lock()
                    .ok()
                    .filter(|c| c.0.elapsed() > CASE_BUDGET)
                    .map(|c| c.1.clone());
                if let Some(input) = stuck {
                    let saved = save_failure(name, &input);
                    panic!(
                        "{name}: a case ran longer than {CASE_BUDGET:?} (hang)\ninput ({}): {:?}",
                        saved.display(),
                        String::from_utf8_lossy(&input)
                    );
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{name}: fuzz worker died"),
        }
    }
}

/// Keeps a failing input for reproduction.
fn save_failure(name: &str, input: &[u8]) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mutation-{name}.fail"));
    let _ = std::fs::write(&p, input);
    p
}

/// An error is acceptable when it is one line naming a file under `dir` (every input of a
/// case lives there) and is one of the kinds `main` reports as bad input (exit code 2).
fn input_error(e: &Error, dir: &Path) -> Oracle {
    let text = e.to_string();
    if text.contains('\n') {
        return Err(format!("error spans several lines: {text:?}"));
    }
    if !matches!(e, Error::Input { .. } | Error::Film(_)) {
        return Err(format!("not an input error: {text}"));
    }
    if !text.contains(&*dir.to_string_lossy()) {
        return Err(format!("error does not name the input file: {text}"));
    }
    Ok(Verdict::Rejected)
}

/// A loaded scene is usable: every number the renderer will use is finite and in range.
fn check_scene(s: &Scene) -> Oracle {
    let fin = |v: glam::Vec3| v.is_finite();
    let c = &s.camera;
    if !(fin(c.position) && fin(c.target) && c.fov_y.is_finite() && c.width > 0 && c.height > 0) {
        return Err(format!("camera not usable: {c:?}"));
    }
    if !c.aperture.is_finite() || !c.focus_distance.is_finite() {
        return Err("camera lens not finite".into());
    }
    if let Some(i) = s.positions().iter().position(|&p| !fin(p)) {
        return Err(format!("vertex {i} not finite"));
    }
    if s.indices().len() != s.shading().len() {
        return Err("shading does not match the triangles".into());
    }
    let nv = s.positions().len() as u32;
    if s.indices().iter().flatten().any(|&i| i >= nv) {
        return Err("triangle index out of range".into());
    }
    for sh in s.shading() {
        if sh.material as usize >= s.materials().len() {
            return Err("material index out of range".into());
        }
        if !sh.uvs.iter().all(|uv| uv.is_finite())
            || !sh.normals.is_none_or(|ns| ns.iter().all(|n| fin(*n)))
        {
            return Err("shading not finite".into());
        }
    }
    for m in s.materials() {
        if !(fin(m.kd) && fin(m.ks) && fin(m.ke) && m.ns.is_finite()) {
            return Err(format!("material {} not finite", m.name));
        }
    }
    for e in s.emitters() {
        if !(fin(e.radiance) && e.area.is_finite() && fin(e.normal)) {
            return Err("emitter not finite".into());
        }
    }
    for l in s.point_lights() {
        if !(fin(l.position) && fin(l.intensity)) {
            return Err("point light not finite".into());
        }
    }
    for l in s.spot_lights() {
        let usable = fin(l.position)
            && fin(l.direction)
            && fin(l.intensity)
            && l.cos_inner.is_finite()
            && l.cos_outer.is_finite()
            && fin(l.power());
        if !usable {
            return Err("spot light not finite".into());
        }
    }
    for l in &s.directional {
        if !(fin(l.direction) && fin(l.irradiance)) {
            return Err("directional light not finite".into());
        }
    }
    if let Some(env) = &s.environment() {
        if env
            .texels
            .iter()
            .any(|t| !t.is_finite() || t.min_element() < 0.0)
            || !env.rotation.is_finite()
            || !env.integral().is_finite()
        {
            return Err("environment not finite".into());
        }
    }
    if let Some(m) = &s.medium {
        if !m.sigma_t.is_finite() {
            return Err("medium not finite".into());
        }
    }
    if let Some(m) = &s.motion() {
        if m.positions.iter().any(|&p| !fin(p)) {
            return Err("moving vertex not finite".into());
        }
    }
    if !s.positions().is_empty() && !s.diagonal().is_finite() {
        return Err(format!("scene bounds not finite: {:?}", s.bounds()));
    }
    Ok(Verdict::Accepted)
}

/// Loads a scene and judges the outcome.
fn judge_scene(r: manylight::util::error::Result<Scene>, dir: &Path) -> Oracle {
    match r {
        Ok(s) => check_scene(&s),
        Err(e) => input_error(&e, dir),
    }
}

/// Loads scene-file text `input` as the file `path` and judges the outcome. The scene file
/// is text: invalid UTF-8 is written out and refused when it is read.
fn judge_scene_text(path: &Path, input: &[u8], dir: &Path) -> Oracle {
    judge_scene_text_with(path, input, dir, &Overrides::default())
}

/// [`judge_scene_text`] under the command-line overrides `ov`.
fn judge_scene_text_with(path: &Path, input: &[u8], dir: &Path, ov: &Overrides) -> Oracle {
    let Ok(text) = std::str::from_utf8(input) else {
        std::fs::write(path, input).map_err(|e| e.to_string())?;
        return judge_scene(Scene::load(path, ov), dir);
    };
    judge_scene(Scene::load_str(path, text.to_string(), ov), dir)
}

/// A small OBJ: a floor quad, an emissive quad above it and a textured triangle, with
/// normals and texture coordinates, two groups and a material library.
const OBJ: &str = "mtllib m.mtl\n\
o floor\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\n\
vn 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
usemtl white\nf 1/1/1 2/2/1 3/3/1 4/4/1\n\
o light\nv -0.2 1.9 -0.2\nv 0.2 1.9 -0.2\nv 0.2 1.9 0.2\nv -0.2 1.9 0.2\n\
usemtl light\nf 8 7 6 5\n\
g tri\nv 0 0.5 0\nv 0.5 0.5 0\nv 0 1 0\nusemtl red\nf -3//1 -2//1 -1//1\n";

const MTL: &str = "newmtl white\nKd 0.7 0.7 0.7\nKs 0.1 0.1 0.1\nNs 10\n\
newmtl light\nKd 0 0 0\nKe 17 12 4\n\
newmtl red\nKd 0.6 0.1 0.1\nmap_Kd tex.png\n";

/// A 2×2 PNG texture.
pub(crate) fn png_bytes() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb([x as u8 * 200, y as u8 * 200, 50]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .expect("encode png");
    out.into_inner()
}

/// A scene using every key the scene file has.
const SCENE_FULL: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
up = [0.0, 1.0, 0.0]\nfov_y = 19.5\nwidth = 16\nheight = 12\naperture = 0.01\n\
focus_distance = 6.0\nshutter = [0.0, 0.02]\n\n\
[[mesh]]\nfile = \"m.obj\"\nscale = 1.0\ntranslate = [0.0, 0.0, 0.0]\n\n\
[[mesh]]\nfile = \"m.obj\"\nscale = [1.0, 2.0, 1.0]\n\
[mesh.motion]\ntranslate = [0.0, 0.0, 0.25]\nrotate_axis = [0.0, 1.0, 0.0]\n\
rotate_angle = 30.0\npivot = [0.0, 0.0, 0.0]\nsteps = 4\n\n\
[[light]]\ntype = \"point\"\nposition = [0.0, 1.5, 0.0]\nintensity = [1.0, 1.0, 1.0]\n\n\
[[light]]\ntype = \"spot\"\nposition = [0.0, 1.5, 0.0]\ndirection = [0.0, -1.0, 0.0]\n\
intensity = [2.0, 2.0, 2.0]\ncone_angle = 40.0\nfalloff_start = 20.0\n\n\
[[light]]\ntype = \"directional\"\ndirection = [0.0, -1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n\n\
[[light]]\ntype = \"environment\"\nradiance = [0.1, 0.2, 0.3]\nscale = 2.0\nrotation = 10.0\n\n\
[[medium]]\nsigma_a = 0.05\nsigma_s = 0.15\nbox = [[-1.0, 0.0, -1.0], [1.0, 2.0, 1.0]]\nsamples = 4\n\n\
[vpl]\ncount = 100\nmax_bounces = 2\nclamp = 20.0\nenv_count = 16\ndistribution = \"importance\"\nseed = 1\n";

const SCENE_SKY: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
fov_y = 40\nwidth = 8\nheight = 8\n\n[[mesh]]\nfile = \"m.obj\"\n\n\
[[light]]\ntype = \"sun_sky\"\nsun_direction = [0.3, 1.0, 0.2]\nturbidity = 3.0\n\
sky_scale = 1.0\nsun_scale = 1.0\nsun_irradiance = [100.0, 90.0, 80.0]\nsun_radius_scale = 2.0\n\n\
[vpl]\ncount = 10\nmax_bounces = 0\nseed = 7\n";

const SCENE_KEYS: &[&str] = &[
    "[camera]",
    "[[mesh]]",
    "[[light]]",
    "[[medium]]",
    "[vpl]",
    "[mesh.motion]",
    "type = \"spot\"",
    "type = \"environment\"",
    "type = \"sun_sky\"",
    "type = \"point\"",
    "file = \"m.obj\"",
    "file = \"m.mtl\"",
    "file = \"env.exr\"",
    "file = \"\"",
    "file = \".\"",
    "scale = [0.0, 1.0, 1.0]",
    "scale = -1e-38",
    "width = 65536",
    "height = 65536",
    "count = 18446744073709551615",
    "steps = 129",
    "rotate_angle = 1e30",
    "position = [1e38, 1e38, 1e38]",
    "intensity = [3e38, 3e38, 3e38]",
    "translate = [3e38, 0.0, 0.0]",
    "cone_angle = 180.0",
    "bogus = 1",
    "shutter = [0.0, 1e-45]",
];

/// The Cornell box and the corpus of the `cargo fuzz` target, plus the scenes above.
fn scene_seeds() -> Vec<Vec<u8>> {
    let mut seeds = vec![
        SCENE_FULL.as_bytes().to_vec(),
        SCENE_SKY.as_bytes().to_vec(),
    ];
    let cornell = std::fs::read_to_string(repo().join("scenes/cornell_mcguire/scene.toml"))
        .expect("cornell scene");
    seeds.push(
        cornell
            .replace("CornellBox-Original.obj", "m.obj")
            .replace("count = 10000", "count = 50")
            .into_bytes(),
    );
    if let Ok(dir) = std::fs::read_dir(repo().join("fuzz/corpus/scene_file")) {
        let mut files: Vec<PathBuf> = dir.filter_map(|e| Some(e.ok()?.path())).collect();
        files.sort();
        for f in files {
            if let Ok(t) = std::fs::read_to_string(&f) {
                // Meshes of the corpus point elsewhere; here they are the small OBJ.
                let t: String = t
                    .lines()
                    .map(|l| {
                        if l.starts_with("file") {
                            "file = \"m.obj\""
                        } else {
                            l
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("\n");
                seeds.push(t.into_bytes());
            }
        }
    }
    seeds
}

/// A scene directory: the small OBJ, its MTL and texture, and a scene file.
fn scene_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("m.obj"), OBJ).expect("obj");
    std::fs::write(dir.join("m.mtl"), MTL).expect("mtl");
    std::fs::write(dir.join("tex.png"), png_bytes()).expect("png");
    dir
}

#[test]
fn scene_file_mutations() {
    let dir = scene_dir("mutation_scene");
    let seeds = scene_seeds();
    for s in &seeds {
        let text = String::from_utf8_lossy(s).into_owned();
        let r = Scene::load_str(&dir.join("scene.toml"), text, &Overrides::default());
        assert!(
            r.is_ok(),
            "seed does not load: {:?}",
            r.err().map(|e| e.to_string())
        );
    }
    let path = dir.join("scene.toml");
    fuzz("scene_toml", 1, seeds, SCENE_KEYS, false, move |input| {
        judge_scene_text(&path, input, &dir)
    });
}

const OBJ_KEYS: &[&str] = &[
    "v 0 0 0",
    "v nan 0 0",
    "v 1e38 1e38 1e38",
    "vn 0 0 0",
    "vn nan 1 0",
    "vt nan 0",
    "vt 1e39 -1e39",
    "f 1 2 3",
    "f 1 2",
    "f 1 1 1",
    "f -1 -2 -3",
    "f 0 0 0",
    "f 1/1/1 2/2/2 3/3/3 4/4/4 5/5/5 6/6/6",
    "f 18446744073709551616 1 2",
    "f -18446744073709551616 1 2",
    "f 4294967295 1 2",
    "f 1//99 2//99 3//99",
    "f 1/99 2/99 3/99",
    "usemtl light",
    "usemtl missing",
    "usemtl",
    "mtllib m.mtl",
    "mtllib missing.mtl",
    "mtllib ../m.mtl",
    "mtllib",
    "o x",
    "g",
    "s 1",
    "l 1 2",
    "p 1",
];

/// A scene that loads `m.obj` (placed with a scale, so normals are transformed too).
const OBJ_SCENE: &str = "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\n\
fov_y = 40\nwidth = 8\nheight = 8\n\n[[mesh]]\nfile = \"m.obj\"\nscale = [1.0, 2.0, -1.0]\n\
translate = [0.0, 1.0, 0.0]\n";

#[test]
fn obj_mutations() {
    let dir = scene_dir("mutation_obj");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    let cornell = std::fs::read(repo().join("scenes/cornell_mcguire/CornellBox-Original.obj"))
        .expect("cornell obj");
    let cornell = String::from_utf8_lossy(&cornell).replace("CornellBox-Original.mtl", "m.mtl");
    let seeds = vec![OBJ.as_bytes().to_vec(), cornell.into_bytes()];
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let obj = dir.join("m.obj");
    fuzz("obj", 2, seeds, OBJ_KEYS, false, move |input| {
        std::fs::write(&obj, input).map_err(|e| e.to_string())?;
        judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
    });
}

const MTL_KEYS: &[&str] = &[
    "newmtl white",
    "newmtl light",
    "newmtl",
    "Kd 1e39 0 0",
    "Kd nan nan nan",
    "Kd -1 0 0",
    "Kd 1",
    "Ke inf 1 1",
    "Ke 3e38 3e38 3e38",
    "Ks 0.5 0.5",
    "Ns nan",
    "Ns -1",
    "Ns 1e39",
    "map_Kd tex.png",
    "map_Kd m.obj",
    "map_Kd missing.png",
    "map_Kd",
    "map_Ke tex.png",
    "map_Ke  ",
    "map_Ke ../tex.png",
    "d 0.5",
    "illum 2",
];

#[test]
fn mtl_mutations() {
    let dir = scene_dir("mutation_mtl");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    let cornell = std::fs::read(repo().join("scenes/cornell_mcguire/CornellBox-Original.mtl"))
        .expect("cornell mtl");
    let seeds = vec![MTL.as_bytes().to_vec(), cornell];
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let mtl = dir.join("m.mtl");
    fuzz("mtl", 3, seeds, MTL_KEYS, false, move |input| {
        std::fs::write(&mtl, input).map_err(|e| e.to_string())?;
        judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
    });
}

/// A texture (PNG decoder) and the textured emitter's sampling table.
#[test]
fn texture_mutations() {
    let dir = scene_dir("mutation_texture");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, OBJ_SCENE).expect("scene");
    std::fs::write(
        dir.join("m.mtl"),
        MTL.replace("Ke 17 12 4", "Ke 17 12 4\nmap_Ke tex.png"),
    )
    .expect("mtl");
    assert!(Scene::load(&scene, &Overrides::default()).is_ok());
    let tex = dir.join("tex.png");
    fuzz(
        "png_texture",
        4,
        vec![png_bytes()],
        &[],
        true,
        move |input| {
            std::fs::write(&tex, input).map_err(|e| e.to_string())?;
            judge_scene(Scene::load(&scene, &Overrides::default()), &dir)
        },
    );
}

/// A small VPL set of every kind.
fn light_set() -> LightSet {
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
fn check_set(set: &LightSet) -> Oracle {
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
fn vpl_file_mutations() {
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
fn check_trees(t: &LightTrees) -> Oracle {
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
fn prep_input_section(prep: &[u8]) -> usize {
    let u64_at = |o: usize| {
        prep.get(o..o + 8)
            .and_then(|b| b.try_into().ok())
            .map_or(0, u64::from_le_bytes) as usize
    };
    let vpl_end = 32 + u64_at(24);
    let tree_end = vpl_end + 16 + u64_at(vpl_end);
    8 + u64_at(tree_end)
}

fn fix_prep(b: &mut [u8], original: &[u8]) {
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

#[test]
fn prep_file_mutations() {
    let dir = scene_dir("mutation_prep");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, OBJ_SCENE).expect("scene");
    let scene = Scene::load(&scene_path, &Overrides::default()).expect("scene");
    let set = light_set();
    let trees = manylight::batch::prep::build_trees(&scene, &set);
    let path = dir.join("p.prep");
    manylight::batch::prep::save(&path, &scene, &set, Some(&trees)).expect("save");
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
fn film(w: usize, h: usize) -> Film {
    let px = (0..w * h)
        .map(|i| glam::Vec3::new(i as f32, 0.5, (i % 3) as f32))
        .collect();
    Film::from_pixels(w, h, px).expect("film")
}

fn exr_bytes(dir: &Path, name: &str, f: &Film, meta: &[(String, String)]) -> Vec<u8> {
    let p = dir.join(name);
    film::write_exr(&p, f, meta).expect("write exr");
    std::fs::read(&p).expect("read exr")
}

/// A film read back is well formed.
fn check_film(f: &Film) -> Oracle {
    f.check_shape()?;
    Ok(Verdict::Accepted)
}

#[test]
fn exr_mutations() {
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
fn part_meta(k: usize) -> Vec<(String, String)> {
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
fn mutate_meta(rng: &mut Rng, meta: &mut Vec<(String, String)>) {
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
fn merge_mutations() {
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
fn env_scene(ext: &str) -> String {
    format!(
        "[camera]\nposition = [0.0, 1.0, 6.8]\ntarget = [0.0, 1.0, 0.0]\nfov_y = 40\n\
         width = 8\nheight = 8\n\n[[light]]\ntype = \"environment\"\nfile = \"env.{ext}\"\n\
         scale = 2.0\n\n[vpl]\nenv_count = 8\n"
    )
}

fn hdr_bytes(w: u32, h: u32) -> Vec<u8> {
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
fn fuzz_environment_map(ext: &str, seeds: Vec<Vec<u8>>, seed: u64) {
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
fn exr_environment_map_mutations() {
    let dir = scratch("mutation_env_seed_exr");
    let seeds = vec![
        exr_bytes(&dir, "a.exr", &film(6, 3), &[]),
        exr_bytes(&dir, "b.exr", &film(1, 1), &[]),
    ];
    fuzz_environment_map("exr", seeds, 9);
}

#[test]
fn hdr_environment_map_mutations() {
    fuzz_environment_map("hdr", vec![hdr_bytes(6, 3), hdr_bytes(1, 2)], 10);
}

// Regression cases: the smallest form of each input the fuzzing above found mishandled.

/// Asserts that `r` is an input error on one line naming `file` (and `needle`).
fn assert_names<T>(r: manylight::util::error::Result<T>, file: &str, needle: &str) {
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
fn merge_refuses_absurd_part_counts_on_one_line() {
    let dir = scratch("mutation_merge_regression");
    let full = film(8, 6);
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
fn mtl_colour_with_too_few_values_is_an_error() {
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
fn huge_coordinates_are_refused() {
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
fn environment_map_overflowing_its_scale_is_refused() {
    let dir = scratch("mutation_env_regression");
    let mut f = film(2, 1);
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
fn prep_with_non_finite_tree_node_is_refused() {
    let dir = scene_dir("mutation_prep_regression");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, OBJ_SCENE).expect("scene");
    let scene = Scene::load(&scene_path, &Overrides::default()).expect("scene");
    let set = light_set();
    let trees = manylight::batch::prep::build_trees(&scene, &set);
    let path = dir.join("p.prep");
    manylight::batch::prep::save(&path, &scene, &set, Some(&trees)).expect("save");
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
fn exr_header_claiming_more_pixels_than_its_file_can_hold_is_refused() {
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

const PBRT_KEYS: &[&str] = &[
    "WorldBegin",
    "AttributeBegin",
    "AttributeEnd",
    "ReverseOrientation",
    "ObjectBegin \"o\"",
    "ObjectEnd",
    "ObjectInstance \"o\"",
    "Include \"scene.pbrt\"",
    "Include \"missing.pbrt\"",
    "Translate 1e38 1e38 1e38",
    "Scale 0 0 0",
    "Scale -1 1 1",
    "Rotate 90 0 0 0",
    "Transform [ 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 ]",
    "LookAt 0 0 0 0 0 0 0 1 0",
    "CoordSysTransform \"camera\"",
    "Camera \"perspective\" \"float fov\" [ 179.9 ]",
    "Film \"rgb\" \"integer xresolution\" [ 0 ]",
    "Sampler \"sobol\" \"integer pixelsamples\" [ -1 ]",
    "Integrator \"path\" \"integer maxdepth\" [ 0 ]",
    "Shape \"sphere\" \"float radius\" [ 1e30 ]",
    "Shape \"disk\" \"float innerradius\" [ 2 ]",
    "Shape \"plymesh\" \"string filename\" \"short_box.ply\"",
    "Shape \"plymesh\" \"string filename\" \"missing.ply\"",
    "Shape \"trianglemesh\" \"point3 P\" [ 0 0 0 1 0 0 ] \"integer indices\" [ 0 1 2 ]",
    "Shape \"bilinearmesh\" \"point3 P\" [ 0 0 0 1 0 0 0 1 0 1 1 0 ]",
    "AreaLightSource \"diffuse\" \"rgb L\" [ 1e39 1 1 ] \"float power\" [ 1e30 ]",
    "LightSource \"point\" \"blackbody I\" [ -5 ]",
    "LightSource \"spot\" \"float coneangle\" [ 0 ]",
    "LightSource \"distant\" \"point3 to\" [ 0 0 0 ]",
    "LightSource \"infinite\" \"rgb L\" [ 1 1 1 ]",
    "Material \"conductor\" \"spectrum eta\" \"metal-Au-eta\"",
    "Material \"interface\"",
    "MakeNamedMaterial \"m\" \"string type\" \"dielectric\"",
    "NamedMaterial \"m\"",
    "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.png\"",
    "Texture \"t\" \"spectrum\" \"scale\" \"texture tex\" \"t\"",
    "\"spectrum reflectance\" [ 400 1 300 2 ]",
    "\"bool twosided\" true",
    // Misspelt and misplaced statements: errors by default, warnings with --lenient.
    "Shpe \"sphere\"",
    "Materail \"diffuse\"",
    "\"float radiuss\" [ 1 ]",
    "\"string filenam\" \"short_box.ply\"",
    "\"texture reflectance\" \"undefined\"",
    "Shape \"blob\"",
    "Camera \"perspective\"",
    "ObjectBegin \"p\" ObjectInstance \"o\" ObjectEnd",
    "\u{feff}",
    "[",
    "]",
    "\"",
    "#",
];

/// A pbrt scene using every kind of statement the importer maps (besides the bundled box).
const PBRT_SCENE: &str = "Scale -1 1 1\nLookAt 0 1 6.8  0 1 0  0 1 0\n\
Camera \"perspective\" \"float fov\" [ 30 ] \"float lensradius\" 0.01\n\
Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 6 ]\n\
Sampler \"sobol\" \"integer pixelsamples\" 2\nIntegrator \"path\" \"integer maxdepth\" 3\n\
WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.png\"\n\
Texture \"h\" \"spectrum\" \"scale\" \"texture tex\" \"t\" \"float scale\" 0.5\n\
MakeNamedMaterial \"m\" \"string type\" \"coateddiffuse\" \"texture reflectance\" \"h\"\n\
LightSource \"spot\" \"point3 from\" [0 1.9 0] \"point3 to\" [0 0 0] \"blackbody I\" 3000 \"float power\" 10\n\
LightSource \"point\" \"point3 from\" [0 1 0] \"rgb I\" [1 1 1]\n\
LightSource \"distant\" \"point3 from\" [0 1 1] \"point3 to\" [0 0 0]\n\
LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\n\
ObjectBegin \"o\"\nNamedMaterial \"m\"\nShape \"sphere\" \"float radius\" 0.2\nObjectEnd\n\
AttributeBegin\nTranslate 0.5 0.3 0\nObjectInstance \"o\"\nAttributeEnd\n\
AttributeBegin\nReverseOrientation\nAreaLightSource \"diffuse\" \"rgb L\" [4 4 4] \"float power\" 5\n\
Material \"diffuse\" \"rgb reflectance\" [0 0 0]\nTranslate 0 1.9 0\nRotate 90 1 0 0\n\
Shape \"disk\" \"float radius\" 0.2\nAttributeEnd\n\
Material \"conductor\" \"spectrum eta\" \"metal-Cu-eta\" \"spectrum k\" \"metal-Cu-k\" \"float roughness\" 0.1\n\
Shape \"bilinearmesh\" \"point3 P\" [-1 0 -1  1 0 -1  -1 0 1  1 0 1]\n\
Shape \"plymesh\" \"string filename\" \"tall_box.ply\"\n";

/// A directory with the bundled pbrt Cornell box, its PLY blocks and a texture.
fn pbrt_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    for f in ["scene.pbrt", "short_box.ply", "tall_box.ply"] {
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), dir.join(f)).expect("copy");
    }
    std::fs::write(dir.join("tex.png"), png_bytes()).expect("png");
    dir
}

/// Fuzzes the scene importer of `dir/file`: the bundled scene and `scene` are the seeds
/// (both must load). The mutants are read from a copy, `dir/mutant`, so that an include of
/// `file` reads the original.
fn fuzz_importer(
    name: &str,
    seed: u64,
    dir: PathBuf,
    (file, mutant): (&str, &str),
    scene: &str,
    keys: &'static [&'static str],
) {
    let path = dir.join(file);
    let bundled = std::fs::read(&path).expect("scene");
    let seeds = vec![bundled, scene.as_bytes().to_vec()];
    for s in &seeds {
        let text = String::from_utf8_lossy(s).into_owned();
        let r = Scene::load_str(&path, text, &Overrides::default());
        assert!(
            r.is_ok(),
            "seed does not load: {:?}",
            r.err().map(|e| e.to_string())
        );
    }
    let mutant = dir.join(mutant);
    fuzz(name, seed, seeds, keys, false, move |input| {
        judge_scene_text(&mutant, input, &dir)
    });
}

/// The pbrt importer under `--lenient`, where unknown names are skipped instead of refused.
#[test]
fn pbrt_lenient_mutations() {
    let dir = pbrt_dir("mutation_pbrt_lenient");
    let path = dir.join("mutant.pbrt");
    let ov = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    let seeds = vec![PBRT_SCENE.as_bytes().to_vec()];
    fuzz("pbrt-lenient", 23, seeds, PBRT_KEYS, false, move |input| {
        judge_scene_text_with(&path, input, &dir, &ov)
    });
}

/// Every directive and every parameter name of [`PBRT_SCENE`] misspelt in turn: by default
/// an input error naming the file and the line, never a panic; with `--lenient` a scene
/// that loads (the statement skipped with a warning) or an input error.
#[test]
fn pbrt_misspellings_are_input_errors_naming_the_line() {
    let dir = pbrt_dir("mutation_pbrt_misspelt");
    let path = dir.join("misspelt.pbrt");
    let lenient = Overrides {
        lenient: true,
        ..Overrides::default()
    };
    let mut cases = 0;
    for (k, line) in PBRT_SCENE.lines().enumerate() {
        // The ends of the directive (the line's first word) and of each quoted
        // "type name", where a letter is added.
        let mut ends = vec![line.find(' ').unwrap_or(line.len())];
        let mut quotes = line.match_indices('"').map(|(i, _)| i);
        while let (Some(a), Some(b)) = (quotes.next(), quotes.next()) {
            if line[a + 1..b].contains(' ') {
                ends.push(b);
            }
        }
        for b in ends {
            let misspelt = format!("{}q{}", &line[..b], &line[b..]);
            let text: String = PBRT_SCENE
                .lines()
                .enumerate()
                .map(|(j, l)| if j == k { misspelt.clone() } else { l.to_string() } + "\n")
                .collect();
            let r = catch_unwind(AssertUnwindSafe(|| {
                Scene::load_str(&path, text.clone(), &Overrides::default())
            }));
            let err = match r {
                Ok(Err(e)) => e,
                Ok(Ok(_)) => panic!("misspelt line {} loaded: {misspelt}", k + 1),
                Err(_) => panic!("misspelt line {} panicked: {misspelt}", k + 1),
            };
            assert!(matches!(err, Error::Input { .. }), "{err}");
            let msg = err.to_string();
            assert!(
                msg.contains(&format!("misspelt.pbrt:{}", k + 1)),
                "line {}: {misspelt}: {msg}",
                k + 1
            );
            let r = catch_unwind(AssertUnwindSafe(|| {
                judge_scene(Scene::load_str(&path, text, &lenient), &dir)
            }));
            match r {
                Ok(Ok(_)) => {}
                Ok(Err(why)) => panic!("lenient, line {}: {misspelt}: {why}", k + 1),
                Err(_) => panic!("lenient, line {}: {misspelt}: panicked", k + 1),
            }
            cases += 1;
        }
    }
    assert!(cases > 40, "{cases} cases");
}

#[test]
fn pbrt_mutations() {
    let dir = pbrt_dir("mutation_pbrt");
    fuzz_importer(
        "pbrt",
        21,
        dir,
        ("scene.pbrt", "mutant.pbrt"),
        PBRT_SCENE,
        PBRT_KEYS,
    );
}

const MITSUBA_KEYS: &[&str] = &[
    "<default name=\"n\" value=\"1\"/>",
    "$n",
    "$missing",
    "<include filename=\"scene.xml\"/>",
    "<include filename=\"missing.xml\"/>",
    "<ref id=\"white\"/>",
    "<ref id=\"none\"/>",
    "<alias id=\"white\" as=\"w\"/>",
    "<translate x=\"1e38\" y=\"1e38\"/>",
    "<scale value=\"0\"/>",
    "<scale x=\"-1\"/>",
    "<rotate x=\"0\" angle=\"90\"/>",
    "<matrix value=\"0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\"/>",
    "<lookat origin=\"0 0 0\" target=\"0 0 0\"/>",
    "<float name=\"fov\" value=\"179.9\"/>",
    "<string name=\"fov_axis\" value=\"diagonal\"/>",
    "<integer name=\"width\" value=\"0\"/>",
    "<integer name=\"sample_count\" value=\"-1\"/>",
    "<integer name=\"max_depth\" value=\"0\"/>",
    "<shape type=\"sphere\"><float name=\"radius\" value=\"1e30\"/></shape>",
    "<shape type=\"ply\"><string name=\"filename\" value=\"../cornell_pbrt/tall_box.ply\"/></shape>",
    "<shape type=\"obj\"><string name=\"filename\" value=\"missing.obj\"/></shape>",
    "<boolean name=\"flip_normals\" value=\"true\"/>",
    "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1e39 1 1\"/></emitter>",
    "<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"0\"/></emitter>",
    "<emitter type=\"directional\"><vector name=\"direction\" x=\"0\"/></emitter>",
    "<emitter type=\"envmap\"><string name=\"filename\" value=\"tex.png\"/></emitter>",
    "<emitter type=\"constant\"/>",
    "<bsdf type=\"roughconductor\"><string name=\"material\" value=\"Au\"/></bsdf>",
    "<bsdf type=\"twosided\"></bsdf>",
    "<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"tex.png\"/></texture>",
    "<spectrum name=\"reflectance\" value=\"400:1, 300:2\"/>",
    "<srgb name=\"reflectance\" value=\"#zz\"/>",
    "<!DOCTYPE scene [<!ENTITY a \"aaaa\">]>",
    "&a;",
    "<",
    ">",
    "\"",
    "/>",
];

/// A Mitsuba 3 scene using every kind of element the importer maps (besides the bundled
/// box, which is in 0.6 spelling).
const MITSUBA_SCENE: &str = r#"<scene version="3.0.0">
<default name="spp" value="2"/>
<integrator type="path"><integer name="max_depth" value="4"/></integrator>
<sensor type="thinlens"><float name="fov" value="30"/><string name="fov_axis" value="smaller"/>
<float name="aperture_radius" value="0.01"/><float name="focus_distance" value="6"/>
<transform name="to_world"><lookat origin="0, 1, 6.8" target="0, 1, 0" up="0, 1, 0"/></transform>
<sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
<film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
<texture type="bitmap" id="t"><string name="filename" value="tex.png"/></texture>
<bsdf type="roughplastic" id="p"><ref name="diffuse_reflectance" id="t"/><float name="alpha" value="0.2"/></bsdf>
<emitter type="spot"><transform name="to_world"><lookat origin="0, 1.9, 0" target="0, 0, 0" up="1, 0, 0"/></transform>
<rgb name="intensity" value="3"/><float name="cutoff_angle" value="30"/></emitter>
<emitter type="point"><point name="position" x="0" y="1" z="0"/></emitter>
<emitter type="directional"><vector name="direction" x="0" y="-1" z="-1"/></emitter>
<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
<shape type="sphere"><point name="center" x="0.5" y="0.3" z="0"/><float name="radius" value="0.2"/><ref id="p"/></shape>
<shape type="disk"><transform name="to_world"><scale value="0.2"/><rotate x="1" angle="90"/><translate y="1.9"/></transform>
<bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf><emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>
<shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/></transform>
<bsdf type="roughconductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/><float name="alpha" value="0.1"/></bsdf></shape>
<shape type="cube"><transform name="to_world"><scale value="0.3"/></transform><bsdf type="dielectric"/></shape>
<shape type="ply"><string name="filename" value="tall_box.ply"/><boolean name="flip_normals" value="true"/></shape>
</scene>
"#;

/// A directory with the bundled Mitsuba Cornell box (its PLY blocks beside it, as the
/// scene's `../cornell_pbrt/` paths expect) and a texture.
fn mitsuba_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    let (xml, ply) = (dir.join("cornell_mitsuba"), dir.join("cornell_pbrt"));
    std::fs::create_dir_all(&xml).expect("dir");
    std::fs::create_dir_all(&ply).expect("dir");
    for f in ["scene.xml", "materials.xml"] {
        std::fs::copy(repo().join("scenes/cornell_mitsuba").join(f), xml.join(f)).expect("copy");
    }
    for f in ["short_box.ply", "tall_box.ply"] {
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), ply.join(f)).expect("copy");
        std::fs::copy(repo().join("scenes/cornell_pbrt").join(f), xml.join(f)).expect("copy");
    }
    std::fs::write(xml.join("tex.png"), png_bytes()).expect("png");
    xml
}

#[test]
fn mitsuba_mutations() {
    let dir = mitsuba_dir("mutation_mitsuba");
    fuzz_importer(
        "mitsuba",
        23,
        dir,
        ("scene.xml", "mutant.xml"),
        MITSUBA_SCENE,
        MITSUBA_KEYS,
    );
}

#[test]
fn ply_mutations() {
    let dir = pbrt_dir("mutation_ply");
    let scene = dir.join("scene.pbrt");
    let text = std::fs::read_to_string(&scene).expect("scene");
    let seeds = vec![
        std::fs::read(dir.join("short_box.ply")).expect("ascii ply"),
        std::fs::read(dir.join("tall_box.ply")).expect("binary ply"),
        String::from_utf8_lossy(&std::fs::read(dir.join("tall_box.ply")).expect("ply"))
            .replace("little", "big")
            .into_bytes(),
    ];
    let ply = dir.join("tall_box.ply");
    assert!(Scene::load_str(&scene, text.clone(), &Overrides::default()).is_ok());
    fuzz(
        "ply",
        22,
        seeds,
        &[
            "element vertex 4294967295",
            "property list uchar int vertex_indices",
            "property double nx",
            "format ascii 1.0",
            "end_header",
        ],
        true,
        move |input| {
            std::fs::write(&ply, input).map_err(|e| e.to_string())?;
            judge_scene(
                Scene::load_str(&scene, text.clone(), &Overrides::default()),
                &dir,
            )
        },
    );
}
