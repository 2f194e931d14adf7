//! The global rayon worker pool, built once per process (`--threads`) before any
//! parallel work. Images do not depend on its size: random streams are keyed by seed,
//! pixel and index, never by the thread ([`crate::math::key`]).

use crate::util::limits::MAX_THREADS;

/// Builds the global pool with `threads` workers (0 = one per core), refusing more than
/// [`MAX_THREADS`]: rayon starts every worker at once, so an absurd count would exhaust
/// the process's threads or memory before any work begins.
pub fn init(threads: usize) -> Result<(), String> {
    if threads > MAX_THREADS {
        return Err(format!(
            "--threads must be in 0..={MAX_THREADS} (0 = one per core), got {threads}"
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))
}
