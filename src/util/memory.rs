//! Memory estimates checked before anything large is allocated, by every command: a
//! request that cannot fit (10⁹ VPLs, a 65536² image, a 13000² texture) is refused up front
//! with the amount it would need and its largest part, instead of the machine swapping or
//! the kernel killing the process half-way.
//!
//! One [`Estimate`] grows through a run: loading a scene adds each texture's and
//! environment map's decoded size (checked before it is decoded, from the file's header)
//! and the geometry ([`crate::scene::Scene::memory`]); each command then adds what it
//! allocates (VPLs, light trees, gather points, images, matrices) and checks the total.
//! The budget is the smaller of `MemAvailable` and the room left in the process's cgroup.

use crate::util::error::{Error, Result};
use std::mem::size_of;

/// Bytes a run needs, by named part ("texture wood.png", "VPLs", …).
#[derive(Clone, Debug, Default)]
pub struct Estimate {
    pub parts: Vec<(String, u64)>,
}

impl Estimate {
    pub fn total(&self) -> u64 {
        self.parts.iter().fold(0u64, |a, p| a.saturating_add(p.1))
    }

    /// Adds a part of `bytes` (parts of zero bytes are left out).
    pub fn add(&mut self, name: impl Into<String>, bytes: u64) {
        if bytes > 0 {
            self.parts.push((name.into(), bytes));
        }
    }

    /// This estimate with `other`'s parts added.
    pub fn with(mut self, other: Estimate) -> Estimate {
        self.parts.extend(other.parts);
        self
    }

    /// Checks that a part of `kept + transient` bytes still fits (`transient`: buffers
    /// freed once it is built, such as a decoded image before conversion), then adds it
    /// with the `kept` bytes only. A refusal names `path`.
    pub fn reserve(
        &mut self,
        name: impl Into<String>,
        kept: u64,
        transient: u64,
        path: &std::path::Path,
    ) -> Result<()> {
        let name = name.into();
        let mut peak = self.clone();
        peak.add(name.clone(), kept.saturating_add(transient));
        check_for(&peak, "loading it", path)?;
        self.add(name, kept);
        Ok(())
    }
}

/// `n` items of `T`, saturating.
pub fn bytes<T>(n: u64) -> u64 {
    n.saturating_mul(size_of::<T>() as u64)
}

/// A film, its per-pixel statistics images and the copy written out, over `pixels`.
pub fn images_bytes(pixels: u64) -> u64 {
    pixels.saturating_mul(3 * 12 + 8)
}

/// `MemAvailable` from `/proc/meminfo`, when the system tells.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Room left under the memory limits of the process's cgroup and its ancestors (the
/// smallest `limit − usage`), when one is set: cgroup v2 `memory.max`/`memory.current`,
/// or v1 `memory.limit_in_bytes`/`memory.usage_in_bytes`. `MemAvailable` does not see
/// these limits, and a container killed by its cgroup dies as surely as by the kernel.
pub fn cgroup_room() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    cgroup_room_under(&text, std::path::Path::new("/sys/fs/cgroup"))
}

/// [`cgroup_room`] for the `/proc/self/cgroup` text `cgroups` over the hierarchy mounted
/// at `mount`.
fn cgroup_room_under(cgroups: &str, mount: &std::path::Path) -> Option<u64> {
    let mut room: Option<u64> = None;
    for line in cgroups.lines() {
        let mut f = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) = (f.next(), f.next(), f.next()) else {
            continue;
        };
        let (root, files) = if controllers.is_empty() {
            (mount.to_path_buf(), ("memory.max", "memory.current"))
        } else if controllers.split(',').any(|c| c == "memory") {
            (
                mount.join("memory"),
                ("memory.limit_in_bytes", "memory.usage_in_bytes"),
            )
        } else {
            continue;
        };
        // From the process's own group up to the root of the hierarchy that is mounted
        // (inside a container that root is the container's group).
        let mut dir = root.join(path.trim_start_matches('/'));
        loop {
            let read = |name: &str| -> Option<u64> {
                std::fs::read_to_string(dir.join(name))
                    .ok()?
                    .trim()
                    .parse()
                    .ok()
            };
            // "max" (v2) does not parse; v1 writes unlimited as a number near 2⁶³.
            if let Some(limit) = read(files.0).filter(|&l| l < 1 << 60) {
                let left = limit.saturating_sub(read(files.1).unwrap_or(0));
                room = Some(room.map_or(left, |r| r.min(left)));
            }
            if dir == root || !dir.pop() {
                break;
            }
        }
    }
    room
}

/// The budget: `MANYLIGHT_MEMORY_LIMIT` bytes when set (tests fix it so they do not
/// depend on the machine), else the smaller of [`available`] and [`cgroup_room`]. Read
/// once per process, before the run's own allocations lower what the system reports.
pub fn limit() -> Option<u64> {
    static LIMIT: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *LIMIT.get_or_init(|| {
        if let Some(v) = std::env::var("MANYLIGHT_MEMORY_LIMIT")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            return Some(v);
        }
        match (available(), cgroup_room()) {
            (Some(a), Some(c)) => Some(a.min(c)),
            (a, c) => a.or(c),
        }
    })
}

/// Formats bytes in GiB, MiB or KiB.
pub fn human(b: u64) -> String {
    let gib = b as f64 / (1u64 << 30) as f64;
    if gib >= 1.0 {
        format!("{gib:.1} GiB")
    } else if b < 1 << 20 {
        format!("{:.1} KiB", b as f64 / 1024.0)
    } else {
        format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64)
    }
}

/// Refuses `e` when it exceeds `limit`: the message gives the total and the parts from the
/// largest down (those of at least 1% of the total). `what` is the subject ("this render").
pub fn check_against(e: &Estimate, limit: u64, what: &str) -> std::result::Result<(), String> {
    let total = e.total();
    if total <= limit {
        return Ok(());
    }
    let mut parts: Vec<&(String, u64)> = e.parts.iter().filter(|p| p.1 >= total / 100).collect();
    parts.sort_by_key(|p| std::cmp::Reverse(p.1));
    let parts: Vec<String> = parts
        .iter()
        .map(|(name, b)| format!("{name} {}", human(*b)))
        .collect();
    Err(format!(
        "{what} would need about {} of memory (largest first: {}) but {} is available; {}",
        human(total),
        parts.join(", "),
        human(limit),
        advice(what)
    ))
}

/// What a user can do about a refusal of `what`.
fn advice(what: &str) -> &'static str {
    match what {
        // The scene's own files, before anything of a render exists.
        "loading it" => "its meshes and images need more memory than this machine has free",
        "this merge" | "this comparison" => {
            "the images need more memory than this machine has free"
        }
        _ => "lower the VPL count, the image size or spp, or use smaller images",
    }
}

/// [`check_against`] the process's [`limit`] (no limit known: accepted), as a usage error.
pub fn check(e: &Estimate, what: &str) -> Result<()> {
    match limit() {
        Some(l) => check_against(e, l, what).map_err(Error::Usage),
        None => Ok(()),
    }
}

/// [`check`] as an input error naming `path` (the file whose content asks for it).
pub fn check_for(e: &Estimate, what: &str, path: &std::path::Path) -> Result<()> {
    check(e, what).map_err(|err| match err {
        Error::Usage(m) => Error::input(path, None, m),
        other => other,
    })
}

/// A `/proc/self/status` field in bytes (its values are in kB).
fn status_bytes(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Peak resident set size of this process in bytes (`VmHWM` of `/proc/self/status`),
/// `None` where there is no procfs.
pub fn peak_rss() -> Option<u64> {
    status_bytes("VmHWM:")
}

/// Current resident set size in bytes (`VmRSS`).
pub fn current_rss() -> Option<u64> {
    status_bytes("VmRSS:")
}

/// Resets the peak resident set size to the current one (Linux ≥ 4.0: writing `5` to
/// `/proc/self/clear_refs`), so the next [`peak_rss`] is the peak of what follows; whether
/// it worked.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusal_names_the_largest_part_first() {
        let mut e = Estimate::default();
        e.add("VPLs", 1 << 30);
        e.add("texture wood.png", 5 << 30);
        e.add("images", 2 << 30);
        // Parts under 1% of the total are left out of the message.
        e.add("camera", 1 << 20);
        let m = check_against(&e, 1 << 30, "loading it").expect_err("refused");
        assert!(
            m.contains(
                "about 8.0 GiB of memory (largest first: texture wood.png 5.0 GiB, images 2.0 GiB, VPLs 1.0 GiB)"
            ),
            "{m}"
        );
        assert!(check_against(&e, 9 << 30, "it").is_ok());
    }

    /// A v2 group under a parent that limits memory, and a v1 memory group.
    #[test]
    fn cgroup_room_is_the_tightest_limit_up_the_tree() {
        let root = std::env::temp_dir().join(format!("manylight-cgroup-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let job = root.join("batch/job");
        std::fs::create_dir_all(&job).expect("dirs");
        let write = |p: std::path::PathBuf, v: &str| std::fs::write(p, v).expect("write");
        write(job.join("memory.max"), "max\n");
        write(job.join("memory.current"), "100\n");
        write(root.join("batch/memory.max"), "5000\n");
        write(root.join("batch/memory.current"), "1000\n");
        assert_eq!(cgroup_room_under("0::/batch/job\n", &root), Some(4000));
        assert_eq!(cgroup_room_under("0::/\n", &root), None);
        let v1 = root.join("memory/slurm");
        std::fs::create_dir_all(&v1).expect("dirs");
        write(v1.join("memory.limit_in_bytes"), "8000\n");
        write(v1.join("memory.usage_in_bytes"), "500\n");
        write(
            root.join("memory/memory.limit_in_bytes"),
            "9223372036854771712\n",
        );
        assert_eq!(
            cgroup_room_under("4:memory:/slurm\n1:cpu:/\n", &root),
            Some(7500)
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
