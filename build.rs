//! Turns what `embree-sys` found into `cfg(embree)`, and records the build's git commit
//! (`MANYLIGHT_COMMIT`, "unknown" outside a git checkout). Never fails the build: without
//! Embree the crate builds with the pure-Rust backend only (embree-sys already printed a
//! warning saying what to install).
fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .is_some_and(|o| !o.stdout.is_empty());
    let suffix = if dirty { "-modified" } else { "" };
    println!("cargo::rustc-env=MANYLIGHT_COMMIT={commit}{suffix}");
    println!("cargo::rerun-if-changed=.git/HEAD");
    println!("cargo::rerun-if-changed=.git/index");
    println!("cargo::rustc-check-cfg=cfg(embree)");
    println!("cargo::rerun-if-env-changed=DEP_EMBREE3_FOUND");
    let feature_on = std::env::var_os("CARGO_FEATURE_EMBREE").is_some();
    let found = std::env::var("DEP_EMBREE3_FOUND")
        .map(|v| v == "1")
        .unwrap_or(false);
    if feature_on && found {
        println!("cargo::rustc-cfg=embree");
    }
}
