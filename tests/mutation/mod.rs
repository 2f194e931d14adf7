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

mod files;
mod importers;
mod regressions;
mod scenes;

pub(crate) use scenes::png_bytes;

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
