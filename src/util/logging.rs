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

/// Longest message printed whole; a longer one keeps its start and end around a count of
/// what was left out (a 100 kB key quoted by a parser must not fill a batch log).
pub const MAX_MESSAGE_CHARS: usize = 2000;

/// `text` as one printable line: newlines, tabs and other control characters, and the
/// bidirectional-override characters that reorder what a terminal shows, become escapes
/// (`\n`, `\u{1b}`, `\u{202e}`); a message longer than [`MAX_MESSAGE_CHARS`] is shortened in
/// its middle. Every message on standard error goes through here, so a file name or a
/// scene value can neither split a message into lines nor drive the terminal.
pub fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(MAX_MESSAGE_CHARS + 64));
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control()
                || ('\u{202a}'..='\u{202e}').contains(&c)
                || ('\u{2066}'..='\u{2069}').contains(&c) =>
            {
                out.push_str(&format!("\\u{{{:x}}}", c as u32));
            }
            c => out.push(c),
        }
    }
    let n = out.chars().count();
    if n <= MAX_MESSAGE_CHARS {
        return out;
    }
    let keep = MAX_MESSAGE_CHARS / 2;
    let head: String = out.chars().take(keep).collect();
    let tail: String = out.chars().skip(n - keep).collect();
    format!("{head}… ({} characters left out) …{tail}", n - 2 * keep)
}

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
            writeln!(
                buf,
                "manylight: {kind}{}",
                one_line(&record.args().to_string())
            )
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
    fn messages_are_one_printable_line_of_bounded_length() {
        assert_eq!(
            one_line("a\nb\tc\u{1b}[31md\u{202e}e"),
            "a\\nb\\tc\\u{1b}[31md\\u{202e}e"
        );
        assert_eq!(one_line("plain: ünïcode ✓"), "plain: ünïcode ✓");
        let long = "k".repeat(100_000);
        let short = one_line(&long);
        assert!(
            short.chars().count() < MAX_MESSAGE_CHARS + 64,
            "{}",
            short.len()
        );
        assert!(short.contains("98000 characters left out"), "{short}");
    }

    #[test]
    fn flags_choose_the_level() {
        assert_eq!(level(false, 0), LevelFilter::Info);
        assert_eq!(level(true, 0), LevelFilter::Warn);
        assert_eq!(level(false, 1), LevelFilter::Debug);
        assert_eq!(level(true, 2), LevelFilter::Trace);
    }
}
