//! `vd-sim compare` and `vd-sim run`: fly controllers through the batch runner, print the
//! table or JSON document, write the MCAP logs.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

use clap::Args;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use vd_sim::config::parse_toml;
use vd_sim::report::{self, ReportRun};
use vd_sim::scenario::ScenarioKind;
use vd_sim::{
    BatchOptions, ControllerKind, EndReason, Job, JobProgress, SimConfig, run_batch_logged,
};

use crate::{
    CANCEL, Failure, check_target, install_interrupt_handler, one_line, prepare_dir, print_out,
    runtime, usage,
};

#[derive(Args)]
pub(crate) struct ConfigArgs {
    /// TOML config file (keys it omits take the `paper` values).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub(crate) config: Option<PathBuf>,
    /// Built-in preset [default: paper].
    #[arg(long, value_name = "NAME")]
    pub(crate) preset: Option<String>,
    /// Flight duration, overrides `scenario.duration` (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub(crate) duration: Option<f64>,
    /// Period of the circle / figure-8, overrides `scenario.period` (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub(crate) period: Option<f64>,
    /// Scenario, overrides `scenario.kind`: paper, hover, step, figure8.
    #[arg(long, value_name = "NAME")]
    pub(crate) scenario: Option<String>,
    /// Seed of the motor mismatch and sensor noise, overrides `seed`.
    #[arg(long, value_name = "N")]
    pub(crate) seed: Option<u64>,
}

#[derive(Args)]
pub(crate) struct CompareArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Controllers, comma separated: baseline, ndo, vdo, vdo-literal, pid, px4-battery, px4-hover,
    /// px4, ardupilot-battery, ardupilot, vdo-vff, vdo-torque, vdrone.
    #[arg(long, value_name = "LIST", default_value = "baseline,ndo,vdo")]
    controllers: String,
    /// Directory of the MCAP logs (one per run, `<preset>-<controller>-seed<N>.mcap`).
    #[arg(long, value_name = "DIR", default_value = "runs")]
    out_dir: PathBuf,
    /// Do not write MCAP logs.
    #[arg(long)]
    no_log: bool,
    /// Print only a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Controller: baseline, ndo, vdo, vdo-literal, pid, px4-battery, px4-hover, px4,
    /// ardupilot-battery, ardupilot, vdo-vff, vdo-torque, vdrone.
    #[arg(long, value_name = "NAME")]
    controller: String,
    /// Write the flight's MCAP log to FILE.
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
    /// Print only a JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// The text of the `--config` file `path`, by the one rule of the library and of
/// `vdrone.Config.from_file` ([`vd_sim::config::read_config_file`]: a regular file of at most
/// [`vd_sim::config::MAX_CONFIG_BYTES`] with at least one key).
fn read_config_file(path: &Path) -> Result<String, Failure> {
    vd_sim::config::read_config_file(path).map_err(usage)
}

/// The config of the arguments, overrides applied and validated, and its label for file names.
pub(crate) fn load_config(args: &ConfigArgs) -> Result<(SimConfig, String), Failure> {
    let (mut config, label) = match &args.config {
        Some(path) => {
            let text = read_config_file(path)?;
            let config: SimConfig =
                parse_toml(&text).map_err(|e| usage(format!("{}: {e}", path.display())))?;
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "config".into());
            (config, stem)
        }
        None => {
            let name = args.preset.as_deref().unwrap_or("paper");
            (SimConfig::preset(name).map_err(usage)?, name.to_string())
        }
    };
    if let Some(d) = args.duration {
        config.scenario.duration = d;
    }
    if let Some(p) = args.period {
        config.scenario.period = p;
    }
    if let Some(s) = &args.scenario {
        config.scenario.kind = ScenarioKind::from_name(s).map_err(usage)?;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    config.validate().map_err(usage)?;
    config.check_hover().map_err(usage)?;
    let label = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok((config, label))
}

fn parse_controllers(list: &str) -> Result<Vec<ControllerKind>, Failure> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim) {
        let kind = ControllerKind::from_name(name).map_err(usage)?;
        if out.contains(&kind) {
            return Err(usage(format!(
                "invalid input: `controllers` = {list} (controller `{name}` given twice)"
            )));
        }
        out.push(kind);
    }
    Ok(out)
}

/// A logged flight needs its samples: `run.record = "metrics"` with a log is refused (exit 2,
/// before the output directory is created), as the batch runner would refuse every job.
fn check_logged_record(config: &SimConfig) -> Result<(), Failure> {
    if config.run.record == vd_sim::RecordMode::Metrics {
        return Err(usage(
            "invalid config: `run.record` = \"metrics\" (expected \"full\" when flights are \
             logged: a log needs the samples; pass --no-log, or no --mcap)",
        ));
    }
    Ok(())
}

/// What a batch of flights gave: the flights flown (with their log path, `None` if not logged or
/// if the log failed) and one message per failure (a flight that failed, a log not written).
struct Flown {
    runs: Vec<ReportRun>,
    failures: Vec<String>,
}

/// Flies `controllers` in parallel through the batch runner (one progress bar each), writing
/// `log_path(c)` while each flies. A failed flight or log does not discard the others.
fn fly_all(
    config: &SimConfig,
    controllers: &[ControllerKind],
    log_path: &dyn Fn(ControllerKind) -> Option<PathBuf>,
    show_progress: bool,
) -> Result<Flown, Failure> {
    let multi = MultiProgress::with_draw_target(if show_progress {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let style = ProgressStyle::with_template(
        "{prefix:>12} [{bar:40.cyan/blue}] {pos:>4}/{len} s  {elapsed_precise}  eta {eta}  {msg}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    let total = config.scenario.duration.ceil() as u64;
    let bars: Vec<ProgressBar> = controllers
        .iter()
        .map(|c| {
            multi.add(
                ProgressBar::new(total)
                    .with_style(style.clone())
                    .with_prefix(c.name()),
            )
        })
        .collect();
    let jobs: Vec<Job> = controllers
        .iter()
        .map(|&c| Job {
            log: log_path(c),
            ..Job::new(config.clone(), c)
        })
        .collect();
    let progress = |p: JobProgress| {
        if let Some(bar) = bars.get(p.index) {
            bar.set_position(if p.done { p.time.floor() } else { p.time } as u64);
        }
    };
    let options = BatchOptions {
        workers: None,
        cancel: Some(&CANCEL),
        progress: Some(&progress),
    };
    let results = run_batch_logged(&jobs, &options).map_err(runtime)?;
    let mut flown = Flown {
        runs: Vec::with_capacity(jobs.len()),
        failures: Vec::new(),
    };
    for ((job, bar), result) in jobs.into_iter().zip(&bars).zip(results) {
        let c = job.controller;
        let (flight, logged) = match result {
            Ok(done) => done,
            Err(e) => {
                bar.abandon_with_message("failed");
                flown.failures.push(one_line(format!("{c}: {e}")));
                continue;
            }
        };
        if flight.end_reason == EndReason::Completed {
            bar.finish_with_message(flight.end_reason.name());
        } else {
            // keep the bar where the flight ended
            bar.abandon_with_message(flight.end_reason.name());
        }
        let log = match logged {
            Ok(()) => job.log,
            Err(e) => {
                flown
                    .failures
                    .push(one_line(format!("{c}: log not written: {e}")));
                None
            }
        };
        flown.runs.push((flight, log));
    }
    Ok(flown)
}

pub(crate) fn compare(args: CompareArgs) -> Result<ExitCode, Failure> {
    let (config, label) = load_config(&args.config)?;
    let controllers = parse_controllers(&args.controllers)?;
    let out_dir = args.out_dir.clone();
    let seed = config.seed;
    let log_path = |c: ControllerKind| {
        (!args.no_log).then(|| out_dir.join(format!("{label}-{}-seed{seed}.mcap", c.name())))
    };
    if !args.no_log {
        check_logged_record(&config)?;
        for path in controllers.iter().filter_map(|&c| log_path(c)) {
            check_target(&path)?;
        }
        prepare_dir(&args.out_dir, "output directory")?;
    }
    install_interrupt_handler();
    let show = !args.json && std::io::stdout().is_terminal();
    let flown = fly_all(&config, &controllers, &log_path, show)?;
    report_and_finish(&config, &label, &flown, args.json, true)
}

pub(crate) fn run(args: RunArgs) -> Result<ExitCode, Failure> {
    let (config, label) = load_config(&args.config)?;
    let controller = ControllerKind::from_name(&args.controller).map_err(usage)?;
    if let Some(path) = &args.mcap {
        check_logged_record(&config)?;
        check_target(path)?;
        prepare_dir(path.parent().unwrap_or(Path::new("")), "directory")?;
    }
    install_interrupt_handler();
    let log_path = |_| args.mcap.clone();
    let show = !args.json && std::io::stdout().is_terminal();
    let flown = fly_all(&config, &[controller], &log_path, show)?;
    report_and_finish(&config, &label, &flown, args.json, false)
}

/// Prints the table (or JSON document) of what was flown, then names every failure on stderr
/// (exit 1), or reports an interruption (exit 130), or succeeds.
fn report_and_finish(
    config: &SimConfig,
    label: &str,
    flown: &Flown,
    json: bool,
    comparison: bool,
) -> Result<ExitCode, Failure> {
    if json {
        print_out(&report::json_document(&flown.runs))?;
    } else if !flown.runs.is_empty() {
        print_out(&report::table(config, label, &flown.runs, comparison))?;
    }
    if !flown.failures.is_empty() {
        for f in &flown.failures {
            eprintln!("error: {f}");
        }
        return Err(runtime(format!(
            "{} failure(s), named above",
            flown.failures.len()
        )));
    }
    finish(&flown.runs)
}

/// Exit 130 with a one-line message when interrupted, else success.
fn finish(flights: &[ReportRun]) -> Result<ExitCode, Failure> {
    if CANCEL.load(Ordering::SeqCst)
        || flights
            .iter()
            .any(|(f, _)| f.end_reason == EndReason::Interrupted)
    {
        let logs = flights.iter().filter(|(_, p)| p.is_some()).count();
        let early = flights
            .iter()
            .filter(|(f, _)| f.end_reason != EndReason::Completed)
            .count();
        eprintln!(
            "error: interrupted; {early} of {} flight(s) ended early, {logs} finished log(s) written",
            flights.len()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}
