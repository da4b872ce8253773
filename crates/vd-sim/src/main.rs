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

use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use vd_sim::config::parse_toml;
use vd_sim::mcap_log::check_log_target;
use vd_sim::report::{self, ReportRun};
use vd_sim::scenario::ScenarioKind;
use vd_sim::{
    BatchOptions, ControllerKind, EndReason, Job, JobProgress, SimConfig, run_batch_logged,
};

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

#[derive(Args)]
struct SitlArgs {
    /// TOML config file (keys it omits take the `paper` values): plant, pack, `[sensors]` noise,
    /// `[power_sensor]`, `[faults]`, `seed`, `run.plant_hz` (the longest plant step).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// Built-in preset [default: paper].
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Seed of the motor mismatch and sensor noise, overrides `seed`.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Bus-voltage step fraction, overrides `faults.voltage_step_fraction` (e.g. 0.1 = −10 %).
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    voltage_step: Option<f64>,
    /// Physics time of the faults, overrides `faults.time` (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    fault_time: Option<f64>,
    /// UDP address to listen on (SITL sends to 127.0.0.1:9002 + 10·instance).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:9002")]
    bind: std::net::SocketAddr,
    /// SITL's frame rate `SIM_RATE_HZ` (Hz; the power module's latency is counted in its frames).
    #[arg(long, value_name = "HZ", default_value_t = 1200)]
    frame_rate: u16,
    /// Start at rest in mid-air at home with no ground (default: on the ground at home).
    #[arg(long)]
    no_ground: bool,
    /// ArduCopter's `MOT_PWM_MIN` (µs): ESC duty 0.
    #[arg(long, value_name = "US", default_value_t = 1000)]
    pwm_min: u16,
    /// ArduCopter's `MOT_PWM_MAX` (µs): ESC duty 1.
    #[arg(long, value_name = "US", default_value_t = 2000)]
    pwm_max: u16,
    /// Output channel (1-based) of ArduCopter motor 1.
    #[arg(long, value_name = "N", default_value_t = 1)]
    first_channel: usize,
    /// Stop at this physics time (s).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 3600.0,
        allow_negative_numbers = true
    )]
    max_time: f64,
    /// Stop when SITL sent nothing for this long (s, wall clock).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 5.0,
        allow_negative_numbers = true
    )]
    idle_timeout: f64,
    /// Give up when SITL sent nothing this long after the start (s, wall clock).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 600.0,
        allow_negative_numbers = true
    )]
    connect_timeout: f64,
    /// Write the session's MCAP log to FILE (finished when the session ends).
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
    /// Frames logged per second of physics time.
    #[arg(long, value_name = "HZ", default_value_t = 100)]
    log_hz: u32,
    /// Write the session report (counters, timing) as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
}

#[derive(Args)]
struct ConfigArgs {
    /// TOML config file (keys it omits take the `paper` values).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    config: Option<PathBuf>,
    /// Built-in preset [default: paper].
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Flight duration, overrides `scenario.duration` (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Period of the circle / figure-8, overrides `scenario.period` (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    period: Option<f64>,
    /// Scenario, overrides `scenario.kind`: paper, hover, step, figure8.
    #[arg(long, value_name = "NAME")]
    scenario: Option<String>,
    /// Seed of the motor mismatch and sensor noise, overrides `seed`.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
}

#[derive(Args)]
struct CompareArgs {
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
struct RunArgs {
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

/// A failure with its exit code and one-line message.
struct Failure {
    code: u8,
    message: String,
}

fn usage(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: one_line(e),
    }
}

fn runtime(e: impl std::fmt::Display) -> Failure {
    Failure {
        code: 1,
        message: one_line(e),
    }
}

fn one_line(e: impl std::fmt::Display) -> String {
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
        Command::Compare(args) => compare(args),
        Command::Run(args) => run(args),
        Command::Preset { name } => preset(&name),
        Command::Sitl(args) => sitl(args),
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
fn print_out(text: &str) -> Result<(), Failure> {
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

/// The text of the `--config` file `path`, by the one rule of the library and of
/// `vdrone.Config.from_file` ([`vd_sim::config::read_config_file`]: a regular file of at most
/// [`vd_sim::config::MAX_CONFIG_BYTES`] with at least one key).
fn read_config_file(path: &Path) -> Result<String, Failure> {
    vd_sim::config::read_config_file(path).map_err(usage)
}

/// The config of the arguments, overrides applied and validated, and its label for file names.
fn load_config(args: &ConfigArgs) -> Result<(SimConfig, String), Failure> {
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

/// Makes sure `dir` exists and accepts new files (creates it if needed; the probe is an
/// exclusively created temporary file, removed at once: nothing existing is opened or followed).
fn prepare_dir(dir: &Path, what: &str) -> Result<(), Failure> {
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
fn check_target(path: &Path) -> Result<(), Failure> {
    check_log_target(path).map_err(usage)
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

fn install_interrupt_handler() {
    // Failure to install (e.g. a handler already set) only loses graceful interruption.
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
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

fn compare(args: CompareArgs) -> Result<ExitCode, Failure> {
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

fn run(args: RunArgs) -> Result<ExitCode, Failure> {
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

/// A wall-clock duration argument (s): finite, in (0, 3600].
fn seconds(name: &str, s: f64) -> Result<std::time::Duration, Failure> {
    if s.is_finite() && s > 0.0 && s <= 3600.0 {
        Ok(std::time::Duration::from_secs_f64(s))
    } else {
        Err(usage(format!(
            "invalid input: `--{name}` = {s} (expected in (0, 3600] s)"
        )))
    }
}

fn sitl(args: SitlArgs) -> Result<ExitCode, Failure> {
    use vd_sim::sitl::bridge::BridgeOptions;
    use vd_sim::sitl::{EscMapping, SessionOptions, SitlOptions, run_session};
    let config_args = ConfigArgs {
        config: args.config.clone(),
        preset: args.preset.clone(),
        duration: None,
        period: None,
        scenario: None,
        seed: args.seed,
    };
    let (mut config, _) = load_config(&config_args)?;
    if let Some(f) = args.voltage_step {
        config.faults.voltage_step_fraction = f;
    }
    if let Some(t) = args.fault_time {
        config.faults.time = t;
    }
    config.validate().map_err(usage)?;
    if args.first_channel == 0 {
        return Err(usage(
            "invalid input: `--first-channel` = 0 (expected >= 1)",
        ));
    }
    let options = SitlOptions {
        bind: args.bind,
        frame_rate: args.frame_rate,
        ground: !args.no_ground,
        session: SessionOptions {
            esc: EscMapping {
                pwm_min: args.pwm_min,
                pwm_max: args.pwm_max,
                first_channel: args.first_channel - 1,
            },
            ..SessionOptions::default()
        },
        bridge: BridgeOptions {
            max_sim_time: args.max_time,
            idle_timeout: seconds("idle-timeout", args.idle_timeout)?,
            connect_timeout: seconds("connect-timeout", args.connect_timeout)?,
            ..BridgeOptions::default()
        },
        mcap: args.mcap.clone(),
        log_hz: args.log_hz,
    };
    options.validate().map_err(usage)?;
    for path in args.mcap.iter().chain(&args.report) {
        check_target(path)?;
        prepare_dir(path.parent().unwrap_or(Path::new("")), "directory")?;
    }
    install_interrupt_handler();
    let report = run_session(&config, &options, &CANCEL, |addr| {
        eprintln!("vd-sim sitl: listening on {addr} (start `arducopter --model JSON:127.0.0.1`)");
    })
    .map_err(runtime)?;
    let s = report.stats;
    let line = format!(
        "sitl: {} frames, {:.3} s physics in {:.3} s wall ({:.0} frames/s, {:.1}x real time); \
         bridge {:.1} us/frame, peer {:.1} us/frame; resends {}, repeats dropped {}, resets {}, \
         missed {}, stale {}, malformed {}; end {:?}\n",
        s.frames,
        report.sim_time,
        report.wall_time,
        report.frames_per_second(),
        report.real_time_factor(),
        report.bridge_us_per_frame(),
        report.peer_us_per_frame(),
        s.resends,
        s.repeats_dropped,
        s.resets,
        s.missed,
        s.stale,
        s.malformed,
        report.end,
    );
    print_out(&line)?;
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&report).map_err(runtime)?;
        // written beside the target and moved into place without replacing anything: the
        // report is complete or absent
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut tmp = tempfile::Builder::new()
            .prefix(".vd-sim-report-")
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|e| runtime(format!("cannot create `{}`: {e}", path.display())))?;
        tmp.write_all(text.as_bytes())
            .and_then(|()| tmp.as_file().sync_all())
            .map_err(|e| runtime(format!("cannot write `{}`: {e}", path.display())))?;
        tmp.persist_noclobber(path)
            .map_err(|e| runtime(format!("cannot create `{}`: {}", path.display(), e.error)))?;
    }
    if CANCEL.load(Ordering::SeqCst) {
        eprintln!("error: interrupted; the session log is finished");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}
