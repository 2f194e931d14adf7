//! `manylight`: parse → dispatch to the command ([`manylight::app`]) → print the error →
//! exit code (0 success, 2 bad input or usage, 1 anything else; 128+n on signal n).

use clap::error::ErrorKind;
use clap::{CommandFactory, Parser};
use manylight::app;
use manylight::cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    // Ctrl-C, SIGTERM and SIGHUP remove this run's temporary files and leave every
    // previous output as it was.
    if let Err(e) = manylight::output::install_signal_cleanup("manylight") {
        eprintln!("manylight: warning: cannot watch for signals: {e}");
    }
    let mut cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help`, `--version`, and help for a bare `manylight`, are printed as clap has them.
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        // Any other flag error is one line, like every other usage error, with a pointer
        // to the help of the subcommand it was given to (clap's usage block would bury it).
        Err(e) => {
            let text = e.to_string();
            let mut lines = text.lines();
            let mut first = lines.next().unwrap_or_default().to_string();
            // "the following required arguments were not provided:" lists them below.
            if first.ends_with(':') {
                let listed: Vec<&str> = lines
                    .take_while(|l| !l.trim().is_empty())
                    .map(str::trim)
                    .collect();
                first = format!("{} {}", first, listed.join(", "));
            }
            let cmd = Cli::command();
            // Arguments are read as `OsString`: a file name need not be UTF-8.
            let sub = std::env::args_os().skip(1).find_map(|a| {
                let a = a.to_str()?;
                cmd.get_subcommands()
                    .find(|s| s.get_name() == a || s.get_all_aliases().any(|n| n == a))
                    .map(|s| s.get_name().to_string())
            });
            let help = sub.map_or("manylight --help".to_string(), |s| {
                format!("manylight {s} --help")
            });
            eprintln!(
                "manylight: error: {} (see '{help}')",
                manylight::util::logging::one_line(first.strip_prefix("error: ").unwrap_or(&first))
            );
            return ExitCode::from(2);
        }
    };
    cli.propagate_quiet();
    manylight::util::logging::init(cli.quiet, cli.verbose);
    match cli.threads {
        Some(n) => {
            if let Err(e) = manylight::util::pool::init(n) {
                eprintln!(
                    "manylight: {}",
                    manylight::util::logging::one_line(&e.to_string())
                );
                return ExitCode::from(2);
            }
        }
        // The default pool: all cores (an error here leaves rayon's own default).
        None => {
            let _ = manylight::util::pool::init(0);
        }
    }
    let res = match cli.command {
        Command::Render(args) => app::render::run(&args),
        Command::Sweep(args) => app::sweep::run(&args),
        Command::Bench {
            quick,
            out,
            section,
        } => {
            let opts = manylight::bench::Options {
                quick,
                out,
                sections: section,
            };
            manylight::bench::run(&opts, |section| {
                app::emit(format_args!("{section}"), false);
            })
            .map(|_| ())
        }
        Command::Prepare(args) => app::prepare::run(&args),
        Command::Merge { parts, out, png } => app::merge::run(&parts, &out, png.as_deref()),
        Command::Info {
            scene,
            strict,
            lenient,
        } => app::info::run(&scene, strict, lenient),
        Command::Diff {
            image,
            reference,
            exact: true,
            ..
        } => app::diff::run_exact(&image, &reference),
        Command::Diff {
            image,
            reference,
            json,
            error_image,
            error_scale,
            side_by_side,
            exposure,
            ..
        } => app::diff::run(&app::diff::Options {
            image: &image,
            reference: &reference,
            json,
            error_image: error_image.as_deref(),
            error_scale,
            side_by_side: side_by_side.as_deref(),
            exposure,
        }),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "manylight: error: {}",
                manylight::util::logging::one_line(&e.to_string())
            );
            ExitCode::from(app::exit_code(&e))
        }
    }
}
