//! `manylight bench`: the benchmark suite, one Markdown report of figures. Prints; never
//! fails on timing.
//!
//! ```text
//! manylight bench [--quick] [--out DIR]     # DIR/bench.md, DIR/<scene>/results.csv + plot
//! ```
//!
//! Sections (each a table; [`visibility`], [`accuracy`], [`threads`], [`target`], [`scaling`],
//! [`equal_time`]; `--section NAME` runs some of them):
//!
//! 1. **Visibility throughput**: the brute-force solver's shadow rays replayed raw through
//!    each backend's `occluded_batch`, the same rays inside the solver, and the rate
//!    Lightcuts achieves on its own rays.
//! 2. **Error against time**: a [`crate::sweep`] per scene (brute force over the VPL
//!    fraction, Lightcuts over `--error`) and each Lightcuts point's speedup over brute
//!    force at equal error.
//! 3. **Threads**: 1 against 2 worker threads, and whether the images are bit-identical.
//! 4. **Target error**: every method with `--target-error 0.01`, the pilot's estimate
//!    and interval against the achieved error.
//! 5. **Scaling** with the VPL count (10⁴ → 10⁶; 10³ → 10⁵ with `--quick`), with the peak
//!    resident memory of each row.
//! 6. **Equal time** against path tracing on the breakfast room and Sponza: every method
//!    and the path tracer at 5, 15 and 45 s, against one high-spp path-traced reference.
//!    About half an hour, so it runs only when named (`--section equal-time`).
//!
//! Scenes: the bundled Cornell boxes, plus `../shared/scenes/breakfast_room` and
//! `../shared/scenes/sponza_dabrovic` next to the checkout when present (a note says
//! when they are skipped). Timings on a shared machine vary by ±20%; compare ratios within
//! one report.

pub mod accuracy;
pub mod equal_time;
pub mod scaling;
pub mod target;
pub mod threads;
pub mod visibility;

use crate::scene::{Overrides, Scene};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use crate::math::median;

/// `../shared/scenes/NAME` next to the checkout.
fn shared_scene(name: &str, file: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/scenes")
        .join(name)
        .join(file);
    p.is_file().then(|| p.canonicalize().ok()).flatten()
}

/// Writes a scene file for the breakfast room (sun as a directional light) next to the
/// OBJ in a temporary directory; `None` when the shared scene is absent.
pub fn breakfast_room(dir: &Path) -> Option<PathBuf> {
    let obj = shared_scene("breakfast_room", "breakfast_room.obj")?;
    let text = format!(
        "# The Breakfast Room by Wig42 (CC-BY 3.0), via Benedikt Bitterli's resources.\n\
         [camera]\nposition = [-0.587317, 2.7623, 9.71429]\ntarget = [-0.5742590, 2.6984370, 8.7164168]\n\
         up = [0.000835626, 0.997958672, -0.063857579]\nfov_y = 35.98\nwidth = 1280\nheight = 720\n\
         [[mesh]]\nfile = {:?}\n\
         [[light]]\ntype = \"directional\"\ndirection = [-0.88698, -0.288862, -0.360313]\nirradiance = [20.0, 19.0, 17.0]\n\
         [vpl]\ncount = 1000\nmax_bounces = 3\nseed = 1\n",
        obj.display().to_string()
    );
    let p = dir.join("breakfast_room.toml");
    std::fs::write(&p, text).ok()?;
    Some(p)
}

/// Writes a scene file for Dabrovic's Sponza (camera and light from its `scene.json`: the
/// small emissive sphere at (0, 17, 0), radius 0.1, radiance 16000, becomes a point light
/// of intensity `L·π·r²` ≈ 502.65 W/sr); `None` when absent. Used from `../shared` only
/// (its licence is unclear).
pub fn sponza(dir: &Path) -> Option<PathBuf> {
    let obj = shared_scene("sponza_dabrovic", "sponza.obj")?;
    let intensity = 16000.0 * std::f64::consts::PI * 0.1 * 0.1;
    let text = format!(
        "# Sponza by Marko Dabrovic, from ../shared (licence unclear: never copied here).\n\
         [camera]\nposition = [2.25067, 8.24132, -0.0492483]\ntarget = [3.150365198142504, 7.804802329784188, -0.0501831950102739]\n\
         up = [0.4365135527377091, 0.8996929566021244, -0.0029158389583741973]\nfov_y = 64.595766268803\nwidth = 1280\nheight = 720\n\
         [[mesh]]\nfile = {:?}\n\
         [[light]]\ntype = \"point\"\nposition = [0.0, 17.0, 0.0]\nintensity = [{intensity}, {intensity}, {intensity}]\n\
         [vpl]\ncount = 1000\nmax_bounces = 3\nseed = 1\n",
        obj.display().to_string()
    );
    let p = dir.join("sponza.toml");
    std::fs::write(&p, text).ok()?;
    Some(p)
}

pub use crate::util::memory::{current_rss, peak_rss, reset_peak_rss};

/// The 1-, 5- and 15-minute load averages (`/proc/loadavg`), or `n/a`: on a shared
/// machine they say how much to trust the timings.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "n/a".into())
}

/// CPU seconds (user + system) this process has used, from `/proc/self/stat` (fields 14
/// and 15, in the fixed USER_HZ = 100 ticks of the procfs ABI); `None` without procfs.
pub fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is parenthesised and may hold spaces: split after it.
    let rest = &s[s.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3, so fields 14 and 15 are at 11 and 12.
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Bytes as MiB text, or `n/a`.
pub fn mib(bytes: Option<u64>) -> String {
    bytes.map_or("n/a".into(), |b| {
        format!("{:.0}", b as f64 / (1024.0 * 1024.0))
    })
}

/// A section of the report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Section {
    /// Visibility throughput, raw and in the solvers.
    Visibility,
    /// Error against time and speedup at equal error.
    Accuracy,
    /// Scaling with the VPL count, peak memory.
    Scaling,
    /// 1 against all worker threads.
    Threads,
    /// Requested against achieved error with `--target-error`.
    Target,
    /// Equal time against path tracing (only when named: about half an hour).
    EqualTime,
}

/// What to run.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Small images, fewer lights, one repetition: about a minute.
    pub quick: bool,
    /// Where to write `bench.md` and per-scene sweep results (nothing when `None`).
    pub out: Option<PathBuf>,
    /// Sections to run; all when empty.
    pub sections: Vec<Section>,
}

impl Options {
    fn wants(&self, s: Section) -> bool {
        (self.sections.is_empty() && s != Section::EqualTime) || self.sections.contains(&s)
    }
}

/// A benchmark scene with the sizes it is run at.
pub struct BenchScene {
    pub name: &'static str,
    pub scene: Scene,
}

/// Loads the bundled scenes and the shared ones that are present at `width`-ish sizes
/// (`cornell` is the Cornell boxes' square size, `wide` the 16:9 width of the others);
/// notes about skipped scenes are appended to `notes`.
pub fn scenes(tmp: &Path, cornell: usize, wide: usize, notes: &mut String) -> Vec<BenchScene> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut add =
        |name: &'static str, path: Option<PathBuf>, w: usize, h: usize, notes: &mut String| {
            let Some(path) = path else {
                let _ = writeln!(notes, "- {name}: not found in ../shared/scenes; skipped");
                return;
            };
            let ov = Overrides {
                width: Some(w),
                height: Some(h),
                bounces: Some(4),
                ..Default::default()
            };
            match Scene::load(&path, &ov) {
                Ok(scene) => out.push(BenchScene { name, scene }),
                Err(e) => {
                    let _ = writeln!(notes, "- {name}: cannot load: {e}; skipped");
                }
            }
        };
    add(
        "cornell_mcguire",
        Some(root.join("scenes/cornell_mcguire/scene.toml")),
        cornell,
        cornell,
        notes,
    );
    add(
        "cornell_bitterli",
        Some(root.join("scenes/cornell_bitterli/scene.toml")),
        cornell,
        cornell,
        notes,
    );
    add(
        "breakfast_room",
        breakfast_room(tmp),
        wide,
        wide * 9 / 16,
        notes,
    );
    add("sponza", sponza(tmp), wide, wide * 9 / 16, notes);
    out
}

/// A Markdown table under construction.
pub struct Table {
    text: String,
}

impl Table {
    pub fn new(header: &[&str]) -> Table {
        let mut text = format!("| {} |\n|", header.join(" | "));
        for _ in header {
            text.push_str("---|");
        }
        text.push('\n');
        Table { text }
    }

    pub fn row(&mut self, cells: &[String]) {
        let _ = writeln!(self.text, "| {} |", cells.join(" | "));
    }

    pub fn finish(self) -> String {
        self.text
    }
}

/// Runs the whole suite; `emit` receives each finished section (Markdown) as it is done.
/// Returns the whole report.
pub fn run(opts: &Options, mut emit: impl FnMut(&str)) -> crate::util::error::Result<String> {
    let tmp = std::env::temp_dir().join(format!("manylight-bench-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&tmp);
    let mut report = String::new();
    let mut push = |s: String, report: &mut String| {
        emit(&s);
        report.push_str(&s);
    };
    let backend = crate::visibility::BackendKind::default_available();
    let mut notes = String::new();
    let head = format!(
        "## manylight bench{}\n\n{} worker threads ({} cores), default backend {backend}, `manylight {}`; load average at the start {}.\n\n",
        if opts.quick { " --quick" } else { "" },
        rayon::current_num_threads(),
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        env!("CARGO_PKG_VERSION"),
        load_average(),
    );
    push(head, &mut report);
    let (vis_c, vis_w) = if opts.quick { (48, 96) } else { (96, 160) };
    // Loaded here once for the notes about absent scenes.
    let scenes_v = scenes(&tmp, vis_c, vis_w, &mut notes);
    if !notes.is_empty() {
        push(format!("Scenes:\n{notes}\n"), &mut report);
    }
    if opts.wants(Section::Visibility) {
        push(visibility::section(&scenes_v, opts), &mut report);
    }
    drop(scenes_v);

    let (acc_c, acc_w) = if opts.quick { (48, 96) } else { (128, 192) };
    let mut ignore = String::new();
    if opts.wants(Section::Accuracy) || opts.wants(Section::Threads) {
        let scenes_a = scenes(&tmp, acc_c, acc_w, &mut ignore);
        if opts.wants(Section::Accuracy) {
            push(accuracy::section(&scenes_a, opts, backend)?, &mut report);
        }
        if opts.wants(Section::Threads) {
            push(threads::section(&scenes_a, opts, backend), &mut report);
        }
    }
    if opts.wants(Section::Target) {
        let (tc, tw) = if opts.quick { (32, 64) } else { (96, 128) };
        let scenes_t = scenes(&tmp, tc, tw, &mut ignore);
        push(target::section(&scenes_t, opts, backend)?, &mut report);
    }
    if opts.wants(Section::Scaling) {
        // The Cornell box at 256², the size of the 2013 C++ Lightcuts measurement that
        // these results compare against (the tree build weighs more on smaller images).
        let (sc_c, sc_w) = if opts.quick { (64, 96) } else { (256, 192) };
        let scenes_s = scenes(&tmp, sc_c, sc_w, &mut ignore);
        push(scaling::section(&scenes_s, opts, backend), &mut report);
    }
    if opts.wants(Section::EqualTime) {
        push(equal_time::section(&tmp, opts, backend)?, &mut report);
    }
    push(
        format!(
            "Peak resident memory of the whole run: {} MiB. Load average at the end: {}.\n",
            mib(peak_rss()),
            load_average()
        ),
        &mut report,
    );
    let _ = std::fs::remove_dir_all(&tmp);
    if let Some(dir) = &opts.out {
        let text = report.clone();
        crate::output::write_one(&dir.join("bench.md"), crate::output::Kind::Markdown, |w| {
            std::io::Write::write_all(w, text.as_bytes()).map_err(Into::into)
        })?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_figures_are_plausible() {
        if !Path::new("/proc/self/status").is_file() {
            return;
        }
        // RSS first: it can only grow before the peak is read.
        let now = current_rss().expect("VmRSS");
        let peak = peak_rss().expect("VmHWM");
        assert!(now > 0 && peak >= now, "peak {peak} now {now}");
        // Touch 64 MiB; the peak must see it.
        let v = vec![1u8; 64 << 20];
        std::hint::black_box(&v);
        assert!(peak_rss().expect("VmHWM") >= now + (60 << 20));
        assert_eq!(mib(Some(3 << 20)), "3");
        assert_eq!(mib(None), "n/a");
    }

    #[test]
    fn table_is_markdown() {
        let mut t = Table::new(&["a", "b"]);
        t.row(&["1".into(), "2".into()]);
        assert_eq!(t.finish(), "| a | b |\n|---|---|\n| 1 | 2 |\n");
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
    }
}
