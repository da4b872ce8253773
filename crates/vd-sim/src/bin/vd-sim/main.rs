//! `vd-sim` — the simulator's command line.
//!
//! * `vd-sim compare` — fly several controllers (default `baseline,ndo,vdo`) on one config in
//!   parallel, print a table like the paper's Table II, write one MCAP log per run;
//! * `vd-sim run --controller NAME` — fly one controller;
//! * `vd-sim preset paper` — print a built-in config as TOML;
//! * `vd-sim sitl` — serve the plant to ArduPilot SITL (`arducopter --model JSON`) over UDP in
//!   lockstep until SITL stops (docs/ARDUPILOT_SITL.md).
//!
//! Exit codes: 0 success; 2 bad arguments or config (one line on stderr, nothing written);
//! 1 run-time failure (e.g. I/O while writing a log); 130 interrupted (Ctrl-C / SIGTERM — the logs
//! of the partial flights are still written, finished).

mod flights;
mod sitl;

use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};
use vd_sim::SimConfig;
use vd_sim::mcap_log::check_log_target;

use flights::{CompareArgs, RunArgs};
use sitl::SitlArgs;

/// Set by the Ctrl-C / SIGTERM handler; every running flight ends `interrupted`.
static CANCEL: AtomicBool = AtomicBool::new(false);

#[derive(Parser)]
#[command(
    name = "vd-sim",
    version,
    about = "Simulate the vdrone controllers on a coaxial octocopter with a sagging battery",
    long_about = None,
    propagate_version = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly several controllers on the same config in parallel and compare them (paper Table II).
    Compare(CompareArgs),
    /// Fly one controller and print a summary.
    Run(RunArgs),
    /// Print a built-in config preset as TOML, ready to edit and pass to --config.
    Preset {
        /// Preset name.
        #[arg(default_value = "paper")]
        name: String,
    },
    /// Serve the plant to ArduPilot SITL (`arducopter --model JSON`) over UDP, in lockstep.
    Sitl(SitlArgs),
}

/// A failure with its exit code and one-line message.
pub(crate) struct Failure {
    code: u8,
    message: String,
}

pub(crate) fn usage(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: one_line(e),
    }
}

pub(crate) fn runtime(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: one_line(e),
    }
}

pub(crate) fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            return match e.kind() {
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    ExitCode::SUCCESS
                }
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
                | ErrorKind::MissingSubcommand => {
                    eprintln!(
                        "error: a subcommand is required (compare, run, preset or sitl; see `vd-sim --help`)"
                    );
                    ExitCode::from(2)
                }
                _ => {
                    // The message proper: the lines before the first blank one (usage and
                    // tips follow it), joined into one line.
                    let text = e.render().to_string();
                    let line = text
                        .lines()
                        .map(str::trim)
                        .take_while(|l| !l.is_empty())
                        .collect::<Vec<_>>()
                        .join(" ");
                    if line.is_empty() {
                        eprintln!("error: invalid arguments");
                    } else {
                        eprintln!("{line}");
                    }
                    ExitCode::from(2)
                }
            };
        }
    };
    let result = match cli.command {
        Command::Compare(args) => flights::compare(args),
        Command::Run(args) => flights::run(args),
        Command::Preset { name } => preset(&name),
        Command::Sitl(args) => sitl::sitl(args),
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// Writes `text` to stdout and flushes it; a failed write (a full disk, a closed pipe) is a
/// run-time failure (exit 1, one line), never a silent success.
pub(crate) fn print_out(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| runtime(format!("cannot write to standard output: {e}")))
}

fn preset(name: &str) -> Result<ExitCode, Failure> {
    let config = SimConfig::preset(name).map_err(usage)?;
    print_out(&config.to_toml_string().map_err(runtime)?)?;
    Ok(ExitCode::SUCCESS)
}

/// Makes sure `dir` exists and accepts new files (creates it if needed; the probe is an
/// exclusively created temporary file, removed at once: nothing existing is opened or followed).
pub(crate) fn prepare_dir(dir: &Path, what: &str) -> Result<(), Failure> {
    let shown = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    std::fs::create_dir_all(shown)
        .map_err(|e| usage(format!("cannot create {what} `{}`: {e}", shown.display())))?;
    tempfile::Builder::new()
        .prefix(".vd-sim-probe-")
        .tempfile_in(shown)
        .map_err(|e| {
            usage(format!(
                "cannot write into {what} `{}`: {e}",
                shown.display()
            ))
        })?;
    Ok(())
}

/// Refuses (exit 2, before anything is flown or created) a log path where something exists:
/// vdrone never replaces a file, a symlink, a FIFO or a device ([`check_log_target`]).
pub(crate) fn check_target(path: &Path) -> Result<(), Failure> {
    check_log_target(path).map_err(usage)
}

pub(crate) fn install_interrupt_handler() {
    // Failure to install (e.g. a handler already set) only loses graceful interruption.
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
}
