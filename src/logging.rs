//! Messages on standard error through the `log` facade: warnings (`warn`), notes and
//! progress lines (`info`), phase timings (`debug`), and `trace` for whatever a module
//! offers. The level is `info` by default, `warn` with a command's `-q`, `debug` with
//! `-v`, `trace` with `-vv`; `RUST_LOG` (env_logger's syntax: `warn`, `manylight=debug`,
//! `manylight::scene=trace,info`, …) overrides both. Errors that end the run are printed
//! by the binary whatever the level.
//!
//! Lines read `manylight: warning: …`, `manylight: note: …` (the message carries its kind
//! for `info`), `manylight: debug: …`, so logs stay greppable as before.

use log::{Level, LevelFilter};
use std::io::Write;

/// The level chosen by the flags (before `RUST_LOG`).
pub fn level(quiet: bool, verbose: u8) -> LevelFilter {
    match (quiet, verbose) {
        (_, v) if v >= 2 => LevelFilter::Trace,
        (_, 1) => LevelFilter::Debug,
        (true, _) => LevelFilter::Warn,
        (false, _) => LevelFilter::Info,
    }
}

/// Installs the logger (once; later calls do nothing).
pub fn init(quiet: bool, verbose: u8) {
    let mut b = env_logger::Builder::new();
    b.filter_level(level(quiet, verbose))
        .target(env_logger::Target::Stderr)
        .format(|buf, record| {
            let kind = match record.level() {
                Level::Error => "error: ",
                Level::Warn => "warning: ",
                Level::Info => "",
                Level::Debug => "debug: ",
                Level::Trace => "trace: ",
            };
            writeln!(buf, "manylight: {kind}{}", record.args())
        });
    if let Ok(spec) = std::env::var("RUST_LOG") {
        b.parse_filters(&spec);
    }
    let _ = b.try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_choose_the_level() {
        assert_eq!(level(false, 0), LevelFilter::Info);
        assert_eq!(level(true, 0), LevelFilter::Warn);
        assert_eq!(level(false, 1), LevelFilter::Debug);
        assert_eq!(level(true, 2), LevelFilter::Trace);
    }
}
