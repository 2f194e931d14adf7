//! The commands behind `manylight`'s subcommands: each turns parsed arguments
//! ([`crate::cli`]) into a validated configuration, runs the library and reports. The
//! binary only parses, dispatches and maps errors to exit codes.

/// Writes to standard output without a newline; see [`emit`].
macro_rules! out {
    ($($t:tt)*) => { $crate::app::emit(format_args!($($t)*), false) };
}

/// Writes a line to standard output; see [`emit`].
macro_rules! outln {
    ($($t:tt)*) => { $crate::app::emit(format_args!($($t)*), true) };
}

pub mod diff;
pub mod info;
pub mod merge;
pub mod prepare;
pub mod render;
pub mod sweep;

use crate::cli::BackendArg;
use crate::film;
use crate::util::error::{Error, Result};
use crate::util::memory;
use crate::visibility::{self, BackendKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Standard output that never panics: a reader that went away (`| head`) ends the process
/// quietly with the shell's code for SIGPIPE (141); any other failure (a full disk under
/// `> file`) is reported and ends it with exit code 1, so results are never lost silently.
pub fn emit(args: std::fmt::Arguments<'_>, newline: bool) {
    use std::io::Write;
    let mut s = std::io::stdout().lock();
    let r = s
        .write_fmt(args)
        .and_then(|()| if newline { s.write_all(b"\n") } else { Ok(()) })
        .and_then(|()| s.flush());
    if let Err(e) = r {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("manylight: error: standard output: {e}");
        std::process::exit(1);
    }
}

/// The exit code of an error: 2 for bad input or usage, 1 for anything else (a failed
/// write, images that differ).
pub fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Input { .. } | Error::Usage(_) | Error::Film(_) | Error::Backend(_) => 2,
        Error::Io { .. } | Error::Differ(_) => 1,
    }
}

pub fn backend_kind(arg: Option<BackendArg>, quiet: bool) -> Result<BackendKind> {
    Ok(match arg {
        Some(BackendArg::Embree) if !visibility::embree_available() => {
            return Err(visibility::BackendError::EmbreeUnavailable.into())
        }
        Some(BackendArg::Embree) => BackendKind::Embree,
        Some(BackendArg::Bvh) => BackendKind::Bvh,
        Some(BackendArg::Exhaustive) => BackendKind::Exhaustive,
        None => {
            let k = BackendKind::default_available();
            if k != BackendKind::Embree && !quiet {
                log::info!("note: {}", visibility::EMBREE_ADVICE);
            }
            k
        }
    })
}

/// A progress bar on a terminal; when standard error is a file or a pipe (a batch job's
/// log), plain lines at a steady interval instead ([`log_progress`]); nothing when quiet.
pub fn progress_bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    if !std::io::stderr().is_terminal() {
        let pb = ProgressBar::hidden();
        pb.set_length(len);
        log_progress(&pb, progress_interval());
        return pb;
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} {msg} [{bar:40}] {percent}% {elapsed_precise} eta {eta}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb
}

/// Seconds between progress lines in a log: `MANYLIGHT_PROGRESS_SECONDS` (0.1 to 3600),
/// else 10.
pub fn progress_interval() -> std::time::Duration {
    let s = std::env::var("MANYLIGHT_PROGRESS_SECONDS")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| (0.1..=3600.0).contains(v))
        .unwrap_or(10.0);
    std::time::Duration::from_secs_f64(s)
}

/// Prints `manylight: progress: MESSAGE: P% (done/total), elapsed, eta` on standard error
/// every `every` until `pb` is finished (a background thread; the first line after one
/// interval, so short runs print none).
pub fn log_progress(pb: &ProgressBar, every: std::time::Duration) {
    let pb = pb.clone();
    let spawned = std::thread::Builder::new()
        .name("progress".into())
        .spawn(move || {
            let step = std::time::Duration::from_millis(100).min(every);
            let mut next = std::time::Instant::now() + every;
            let rays0 = crate::visibility::shadow_rays_traced();
            while !pb.is_finished() {
                std::thread::sleep(step);
                if std::time::Instant::now() < next || pb.is_finished() {
                    continue;
                }
                next += every;
                let (pos, len) = (pb.position(), pb.length().unwrap_or(0).max(1));
                let eta = if pos > 0 {
                    format!("eta {:.0} s", pb.eta().as_secs_f64())
                } else {
                    "eta unknown".into()
                };
                let elapsed = pb.elapsed().as_secs_f64();
                let rays = crate::visibility::shadow_rays_traced().saturating_sub(rays0);
                log::info!(
                    "progress: {}: {:.1}% ({pos}/{len}), {:.2} Mrays/s, {:.0} s elapsed, {eta}",
                    pb.message(),
                    100.0 * pos as f64 / len as f64,
                    rays as f64 / elapsed.max(1e-9) / 1e6,
                    elapsed,
                );
            }
        });
    if let Err(e) = spawned {
        log::warn!("no progress lines: {e}");
    }
}

/// The `--stats` file, or `None` for none or `-` (standard output).
pub fn stats_file(stats: &Option<PathBuf>) -> Option<&PathBuf> {
    stats.as_ref().filter(|p| p.as_os_str() != "-")
}

/// The last component of `p`, for naming a part of an estimate.
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .unwrap_or(p.as_os_str())
        .to_string_lossy()
        .into_owned()
}

/// Checks, from their headers, that the two images of a comparison fit in memory with
/// `per_pixel` bytes of working buffers over the first.
pub fn check_images(a: &Path, b: &Path, per_pixel: u64) -> Result<()> {
    let mut e = memory::Estimate::default();
    for (i, p) in [a, b].into_iter().enumerate() {
        let (w, h) = film::exr_dimensions(p)?;
        let px = (w as u64).saturating_mul(h as u64);
        e.add(format!("image {}", file_name(p)), px.saturating_mul(12));
        if i == 0 {
            e.add("error metrics", px.saturating_mul(per_pixel));
        }
    }
    memory::check_for(&e, "this comparison", a)
}
