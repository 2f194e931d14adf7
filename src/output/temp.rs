//! The temporary files behind [`super::Outputs`]: unnamed (`O_TMPFILE`) where Linux allows,
//! else hidden names registered for removal; naming a staged temporary in its target's
//! directory; the lock a commit and the signal handler share; the signal handler itself.

use std::ffi::OsString;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

/// A temporary file in the anchor directory: unnamed (Linux `O_TMPFILE`) or a hidden
/// file removed unless committed.
pub(super) struct Temp {
    pub(super) file: fs::File,
    pub(super) named: Option<PathBuf>,
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A hidden temporary name, short whatever the target's (a name near the 255-byte limit
/// must not fail at commit).
fn temp_name() -> OsString {
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    OsString::from(format!(".manylight-{}-{n}.tmp", std::process::id()))
}

/// A new temporary file in `dir`: unnamed where the system allows (`None`), else a hidden
/// file registered for removal on a signal (`Some(path)`).
pub(super) fn create_temp(dir: &Path) -> io::Result<(fs::File, Option<PathBuf>)> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{Mode, OFlags};
        match rustix::fs::openat(
            rustix::fs::CWD,
            dir,
            OFlags::TMPFILE | OFlags::RDWR | OFlags::CLOEXEC,
            Mode::from_raw_mode(0o666),
        ) {
            Ok(fd) => return Ok((fs::File::from(fd), None)),
            // File systems without O_TMPFILE fall back to a named temporary.
            Err(e) if e == rustix::io::Errno::OPNOTSUPP || e == rustix::io::Errno::ISDIR => {}
            Err(e) => return Err(e.into()),
        }
    }
    let path = dir.join(temp_name());
    register_named(&path);
    match fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&path)
    {
        Ok(f) => Ok((f, Some(path))),
        Err(e) => {
            forget_named(&path);
            Err(e)
        }
    }
}

/// Gives a staged temporary a hidden name in `dir` (the target's directory), ready to be
/// renamed onto `target`.
pub(super) fn name_temp(temp: Temp, dir: &Path) -> io::Result<PathBuf> {
    if let Some(p) = temp.named {
        if p.parent() == Some(dir) {
            return Ok(p);
        }
        let to = dir.join(temp_name());
        register_named(&to);
        return match fs::rename(&p, &to) {
            Ok(()) => {
                forget_named(&p);
                Ok(to)
            }
            // The file keeps its old name: remove it, or it would outlive the run.
            Err(e) => {
                forget_named(&to);
                let _ = fs::remove_file(&p);
                forget_named(&p);
                Err(e)
            }
        };
    }
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let to = dir.join(temp_name());
        register_named(&to);
        let fd_path = format!("/proc/self/fd/{}", temp.file.as_raw_fd());
        let r = rustix::fs::linkat(
            rustix::fs::CWD,
            fd_path.as_str(),
            rustix::fs::CWD,
            &to,
            rustix::fs::AtFlags::SYMLINK_FOLLOW,
        );
        drop(temp.file);
        match r {
            Ok(()) => Ok(to),
            Err(e) => {
                forget_named(&to);
                Err(e.into())
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        drop(temp.file);
        Err(io::Error::other("unnamed temporaries need Linux"))
    }
}

pub(super) fn remove_temp(temp: Temp) {
    drop(temp.file);
    if let Some(p) = temp.named {
        let _ = fs::remove_file(&p);
        forget_named(&p);
    }
}

/// Creates `dir` and its missing parents, recording the ones it made (outermost first).
pub(super) fn create_dirs(dir: &Path, created: &mut Vec<PathBuf>) -> io::Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if let Some(parent) = dir.parent() {
        create_dirs(parent, created)?;
    }
    match fs::create_dir(dir) {
        Ok(()) => {
            created.push(dir.to_path_buf());
            Ok(())
        }
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(e),
    }
}

pub(super) fn remove_created(created: &[PathBuf]) {
    for d in created.iter().rev() {
        let _ = fs::remove_dir(d);
    }
}

/// Named temporaries alive in this process, removed by the signal handler.
static NAMED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Held while a commit renames its files, and by the signal handler before it exits.
static COMMIT: Mutex<()> = Mutex::new(());

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub(super) fn commit_lock() -> MutexGuard<'static, ()> {
    lock(&COMMIT)
}

fn register_named(p: &Path) {
    lock(&NAMED).push(p.to_path_buf());
}

pub(super) fn forget_named(p: &Path) {
    let mut v = lock(&NAMED);
    if let Some(i) = v.iter().position(|q| q == p) {
        v.swap_remove(i);
    }
}

/// Ends the process on SIGINT, SIGTERM or SIGHUP with exit code 128 + the signal number,
/// once no commit is renaming files and after removing every named temporary (unnamed
/// ones vanish with the process). Call once, early in `main`.
pub fn install_signal_cleanup(program: &'static str) -> io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let _commit = commit_lock();
                for p in lock(&NAMED).drain(..) {
                    let _ = fs::remove_file(p);
                }
                let name = match sig {
                    SIGINT => "SIGINT",
                    SIGTERM => "SIGTERM",
                    _ => "SIGHUP",
                };
                eprintln!(
                    "{program}: interrupted by {name}; outputs not yet committed were discarded"
                );
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

/// Test hook: with `MANYLIGHT_TEST_STAGE_DELAY_MS` set, each staged output is announced on
/// standard error and held that long before the next step, so that tests can signal or
/// kill the process while its temporaries exist.
pub(super) fn test_delay(path: &Path) {
    if let Some(ms) = std::env::var("MANYLIGHT_TEST_STAGE_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        eprintln!("manylight: test: staged {}", path.display());
        std::thread::sleep(std::time::Duration::from_millis(ms.min(60_000)));
    }
}
