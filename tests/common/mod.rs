//! Helpers shared by the integration tests, one module per kind: scenes built in code
//! ([`scenes`]), in-process renders ([`solve`]), the command line ([`cli`]), images and
//! their bits ([`images`]), thread-count determinism ([`threads`]); and the backends this
//! build can test.

pub mod cli;
pub mod images;
pub mod scenes;
pub mod solve;
pub mod threads;

pub use cli::*;
pub use images::*;
pub use scenes::*;
pub use solve::*;
pub use threads::*;

use manylight::visibility::{embree_available, BackendKind};
use std::path::PathBuf;

pub use manylight::solver::brute::METHOD as BRUTE;
pub use manylight::solver::lightcuts::METHOD as LIGHTCUTS;
pub use manylight::solver::lightslice::METHOD as LIGHTSLICE;
pub use manylight::solver::mdlc::METHOD as MDLC;
pub use manylight::solver::mrcs::METHOD as MRCS;

/// The backends this build can test (Embree only when built with it).
pub fn backends() -> Vec<BackendKind> {
    let mut v = vec![BackendKind::Bvh, BackendKind::Exhaustive];
    if embree_available() {
        v.insert(0, BackendKind::Embree);
    } else {
        eprintln!("note: built without Embree; Embree cases skipped");
    }
    v
}

/// The fastest backend of this build.
pub fn fast_backend() -> BackendKind {
    BackendKind::default_available()
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn data(name: &str) -> PathBuf {
    repo().join("tests/data").join(name)
}
