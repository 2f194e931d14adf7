//! Determinism across thread counts: the same work on one and on two worker threads,
//! in process and through the command line, must give bit-identical results.

use super::bits;
/// Runs `f` on a fresh rayon pool of `threads` workers.
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

/// Runs `f` on one and on two worker threads, asserts both give the same result (compare
/// bit patterns, not floats, where bit identity is meant) and returns it.
pub fn same_on_one_and_two_threads<T: PartialEq + std::fmt::Debug + Send>(
    what: &str,
    f: impl Fn() -> T + Send + Sync,
) -> T {
    let one = on_threads(1, &f);
    let two = on_threads(2, &f);
    assert!(one == two, "{what}: 1 and 2 threads differ");
    one
}

/// Runs `render` (a command-line render given its `--threads` value, returning the image
/// and anything else it read) with 1 and with 2 threads, asserts the images are bit for
/// bit the same and returns both results, the 1-thread one first.
pub fn cli_same_on_one_and_two_threads<T>(
    what: &str,
    render: impl Fn(&str) -> (manylight::film::Film, T),
) -> ((manylight::film::Film, T), (manylight::film::Film, T)) {
    let one = render("1");
    let two = render("2");
    assert_eq!(bits(&one.0), bits(&two.0), "{what}: 1 vs 2 threads differ");
    (one, two)
}
