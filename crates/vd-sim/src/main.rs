//! `vd-sim` — the simulator's command line (issue 3 §5).
//!
//! * `vd-sim compare` — fly several controllers (default `baseline,ndo,vdo`) on one config in
//!   parallel, print a table like the paper's Table II, write one MCAP log per run;
//! * `vd-sim run --controller NAME` — fly one controller;
//! * `vd-sim preset paper` — print a built-in config as TOML.
//!
//! Exit codes: 0 success; 2 bad arguments or config (one line on stderr, nothing written);
//! 1 run-time failure (e.g. I/O while writing a log); 130 interrupted (Ctrl-C / SIGTERM — the logs
//! of the partial flights are still written, finished).

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Parser, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};
use vd_sim::config::parse_toml;
use vd_sim::mcap_log::simulate_logged;
use vd_sim::metrics::TrackingMetrics;
use vd_sim::scenario::ScenarioKind;
use vd_sim::{ControllerKind, EndReason, Flight, RunHooks, SimConfig, simulate};

/// Set by the Ctrl-C / SIGTERM handler; every running flight ends `interrupted`.
static CANCEL: AtomicBool = AtomicBool::new(false);

/// The paper's Table II (e_z over > 280 s, real flight): (scheme, RMSE m, MAE m).
const PAPER_TABLE_II: [(&str, f64, f64); 3] = [
    ("baseline", 0.7436, 0.6388),
    ("NDO-based", 0.0260, 0.0227),
    ("VDO-based", 0.0239, 0.0197),
];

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
    /// px4, ardupilot-battery, vdo-vff, vdo-torque.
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
    /// ardupilot-battery, vdo-vff, vdo-torque.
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
                ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                    let _ = e.print();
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
    };
    match result {
        Ok(code) => code,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// Writes `text` to stdout; a closed pipe is not an error worth a panic.
fn print_out(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

fn preset(name: &str) -> Result<ExitCode, Failure> {
    let config = SimConfig::preset(name).map_err(usage)?;
    print_out(&config.to_toml_string().map_err(runtime)?);
    Ok(ExitCode::SUCCESS)
}

/// The config of the arguments, overrides applied and validated, and its label for file names.
fn load_config(args: &ConfigArgs) -> Result<(SimConfig, String), Failure> {
    let (mut config, label) = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| usage(format!("cannot read config file `{}`: {e}", path.display())))?;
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

/// Makes sure `dir` exists and accepts new files (creates it if needed; leaves nothing else).
fn prepare_dir(dir: &Path, what: &str) -> Result<(), Failure> {
    let shown = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    std::fs::create_dir_all(shown)
        .map_err(|e| usage(format!("cannot create {what} `{}`: {e}", shown.display())))?;
    let probe = shown.join(format!(".vd-sim-probe-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| {
        usage(format!(
            "cannot write into {what} `{}`: {e}",
            shown.display()
        ))
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

fn install_interrupt_handler() {
    // Failure to install (e.g. a handler already set) only loses graceful interruption.
    let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::SeqCst));
}

/// Flies `controllers` in parallel (one progress bar each), writing `log_path(c)` after each.
fn fly_all(
    config: &SimConfig,
    controllers: &[ControllerKind],
    log_path: &(dyn Fn(ControllerKind) -> Option<PathBuf> + Sync),
    show_progress: bool,
) -> Result<Vec<(Flight, Option<PathBuf>)>, Failure> {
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
    let results: Vec<Result<(Flight, Option<PathBuf>), Failure>> = controllers
        .par_iter()
        .zip(bars.par_iter())
        .map(|(c, bar)| {
            let progress = |t: f64| bar.set_position(t as u64);
            let hooks = RunHooks {
                progress: Some(&progress),
                cancel: Some(&CANCEL),
                samples: None,
            };
            let path = log_path(*c);
            // with a log, it is written by a second thread while the flight is flown
            let flight = match &path {
                Some(p) => simulate_logged(config, *c, hooks, p),
                None => simulate(config, *c, hooks),
            }
            .map_err(|e| runtime(format!("{c}: {e}")))?;
            bar.set_position(flight.duration.floor() as u64);
            if flight.end_reason == EndReason::Completed {
                bar.finish_with_message(flight.end_reason.name());
            } else {
                // keep the bar where the flight ended
                bar.abandon_with_message(flight.end_reason.name());
            }
            Ok((flight, path))
        })
        .collect();
    results.into_iter().collect()
}

fn compare(args: CompareArgs) -> Result<ExitCode, Failure> {
    let (config, label) = load_config(&args.config)?;
    let controllers = parse_controllers(&args.controllers)?;
    if !args.no_log {
        prepare_dir(&args.out_dir, "output directory")?;
    }
    install_interrupt_handler();
    let out_dir = args.out_dir.clone();
    let seed = config.seed;
    let log_path = |c: ControllerKind| {
        (!args.no_log).then(|| out_dir.join(format!("{label}-{}-seed{seed}.mcap", c.name())))
    };
    let show = !args.json && std::io::stdout().is_terminal();
    let flights = fly_all(&config, &controllers, &log_path, show)?;
    if args.json {
        print_out(&json_document(&flights));
    } else {
        print_out(&table(&config, &label, &flights, true));
    }
    finish(&flights)
}

fn run(args: RunArgs) -> Result<ExitCode, Failure> {
    let (config, label) = load_config(&args.config)?;
    let controller = ControllerKind::from_name(&args.controller).map_err(usage)?;
    if let Some(path) = &args.mcap {
        if path.is_dir() || path.file_name().is_none() {
            return Err(usage(format!(
                "invalid input: `--mcap` = {} (expected a file path)",
                path.display()
            )));
        }
        prepare_dir(path.parent().unwrap_or(Path::new("")), "directory")?;
    }
    install_interrupt_handler();
    let log_path = |_| args.mcap.clone();
    let show = !args.json && std::io::stdout().is_terminal();
    let flights = fly_all(&config, &[controller], &log_path, show)?;
    if args.json {
        print_out(&json_document(&flights));
    } else {
        print_out(&table(&config, &label, &flights, false));
    }
    finish(&flights)
}

/// Exit 130 with a one-line message when interrupted, else success.
fn finish(flights: &[(Flight, Option<PathBuf>)]) -> Result<ExitCode, Failure> {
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

fn axes(m: &TrackingMetrics, f: impl Fn(&vd_sim::metrics::ErrorStats) -> f64) -> Value {
    json!({"x": f(&m.x), "y": f(&m.y), "z": f(&m.z)})
}

fn json_document(flights: &[(Flight, Option<PathBuf>)]) -> String {
    let runs: Vec<Value> = flights
        .iter()
        .map(|(f, path)| {
            let w = f.metrics_whole();
            let a = f.metrics_after_transient();
            let b = f.battery();
            json!({
                "controller": f.controller.name(),
                "duration_s": f.duration,
                "end_reason": f.end_reason.name(),
                "rmse_m": axes(&w, |s| s.rmse),
                "mae_m": axes(&w, |s| s.mae),
                "max_abs_m": axes(&w, |s| s.max),
                "rmse_3d_m": w.norm.rmse,
                "mae_3d_m": w.norm.mae,
                "lift_loss_error_n": {"rmse": w.lift_loss.rmse, "mae": w.lift_loss.mae, "max": w.lift_loss.max},
                "samples": w.samples,
                "after_transient": {
                    "from_s": a.from,
                    "samples": a.samples,
                    "rmse_m": axes(&a, |s| s.rmse),
                    "mae_m": axes(&a, |s| s.mae),
                    "rmse_3d_m": a.norm.rmse,
                    "mae_3d_m": a.norm.mae,
                    "lift_loss_error_n": {"rmse": a.lift_loss.rmse, "mae": a.lift_loss.mae, "max": a.lift_loss.max},
                },
                "battery": {
                    "v_start": b.v_start,
                    "v_end": b.v_end,
                    "soc_end": b.soc_end,
                    "temperature_end": b.temperature_end,
                    "mean_current": b.mean_current,
                },
                "seed": f.config.seed,
                "controller_faults": f.controller_faults,
                "wall_time_s": f.wall_time,
                "mcap": path.as_ref().map(|p| p.display().to_string()),
            })
        })
        .collect();
    let mut text = serde_json::to_string_pretty(&json!({ "runs": runs }))
        .unwrap_or_else(|_| "{\"runs\":[]}".into());
    text.push('\n');
    text
}

/// Relative improvement of `value` over `reference` (%).
fn improvement(reference: f64, value: f64) -> f64 {
    (reference - value) / reference * 100.0
}

/// [`improvement`] as table text, `—` when the window is empty or the reference is zero.
fn percent(reference: f64, value: f64, samples: usize) -> String {
    if samples == 0 || reference == 0.0 {
        "—".into()
    } else {
        format!("{:.2}", improvement(reference, value))
    }
}

/// A metric of window `m` as table text, `—` when the window is empty.
fn cell(m: &TrackingMetrics, value: f64) -> String {
    if m.samples == 0 {
        "—".into()
    } else {
        format!("{value:.4}")
    }
}

fn scenario_name(kind: ScenarioKind) -> &'static str {
    match kind {
        ScenarioKind::Paper => "paper",
        ScenarioKind::Hover => "hover",
        ScenarioKind::Step => "step",
        ScenarioKind::Figure8 => "figure8",
    }
}

fn table(
    config: &SimConfig,
    label: &str,
    flights: &[(Flight, Option<PathBuf>)],
    with_paper: bool,
) -> String {
    let s = &config.scenario;
    let r = &config.run;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "vd-sim — {label}: scenario {} (T = {} s), {} s, seed {}; plant {} Hz, rotational {} Hz, translational {} Hz",
        scenario_name(s.kind),
        s.period,
        s.duration,
        config.seed,
        r.plant_hz,
        r.rotational_hz,
        r.translational_hz
    );
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<12} {:<16} {:>7} | {:>8} {:>8} | {:>8} {:>8} | {:>8} {:>8} | {:>9} | {:>15} | {:>6} | {:>7}",
        "controller",
        "end",
        "flown s",
        "z RMSE",
        "z MAE",
        "z RMSE*",
        "z MAE*",
        "3D RMSE",
        "3D MAE",
        "Δf̂ err N",
        "V start→end",
        "SoC",
        "wall s"
    );
    let _ = writeln!(o, "{}", "-".repeat(139));
    for (f, _) in flights {
        let w = f.metrics_whole();
        let a = f.metrics_after_transient();
        let b = f.battery();
        let battery = |x: f64, width: usize, digits: usize| {
            if w.samples == 0 {
                format!("{:>width$}", "—")
            } else {
                format!("{x:>width$.digits$}")
            }
        };
        let _ = writeln!(
            o,
            "{:<12} {:<16} {:>7.1} | {:>8} {:>8} | {:>8} {:>8} | {:>8} {:>8} | {:>9} | {} → {} | {} | {:>7.2}",
            f.controller.name(),
            f.end_reason.name(),
            f.duration,
            cell(&w, w.z.rmse),
            cell(&w, w.z.mae),
            cell(&a, a.z.rmse),
            cell(&a, a.z.mae),
            cell(&w, w.norm.rmse),
            cell(&w, w.norm.mae),
            cell(&w, w.lift_loss.rmse),
            battery(b.v_start, 6, 2),
            battery(b.v_end, 6, 2),
            battery(b.soc_end, 6, 3),
            f.wall_time
        );
    }
    let _ = writeln!(
        o,
        "errors in m (RMSE = ‖e‖/√n, MAE = ‖e‖₁/n, whole flight); * after the transient (t ≥ {} s); Δf̂ err = RMSE of Δf̂ − Δf; SoC at the end",
        s.transient
    );
    let logs: Vec<String> = flights
        .iter()
        .filter_map(|(_, p)| p.as_ref().map(|p| p.display().to_string()))
        .collect();
    if !logs.is_empty() {
        let _ = writeln!(o, "MCAP logs: {}", logs.join(", "));
    }
    if !with_paper {
        return o;
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "Paper, Table II (e_z, real flight > 280 s):");
    for (name, rmse, mae) in PAPER_TABLE_II {
        let _ = writeln!(o, "  {name:<10} RMSE {rmse:.4} m  MAE {mae:.4} m");
    }
    let find = |k: ControllerKind| flights.iter().find(|(f, _)| f.controller == k);
    let (p_base, p_ndo, p_vdo) = (PAPER_TABLE_II[0], PAPER_TABLE_II[1], PAPER_TABLE_II[2]);
    if let Some((vdo, _)) = find(ControllerKind::Vdo) {
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "Improvement of VDO in z (positive = VDO better)   simulation, whole flight | after transient | paper"
        );
        for (kind, name, paper) in [
            (ControllerKind::Ndo, "NDO", p_ndo),
            (ControllerKind::Baseline, "baseline", p_base),
        ] {
            let Some((other, _)) = find(kind) else {
                continue;
            };
            let (vw, ow) = (vdo.metrics_whole(), other.metrics_whole());
            let (va, oa) = (
                vdo.metrics_after_transient(),
                other.metrics_after_transient(),
            );
            let (nw, na) = (vw.samples.min(ow.samples), va.samples.min(oa.samples));
            let _ = writeln!(
                o,
                "  VDO vs {name:<9} RMSE {:>7} %  MAE {:>7} %  | RMSE {:>7} %  MAE {:>7} % | RMSE {:.2} %  MAE {:.2} %",
                percent(ow.z.rmse, vw.z.rmse, nw),
                percent(ow.z.mae, vw.z.mae, nw),
                percent(oa.z.rmse, va.z.rmse, na),
                percent(oa.z.mae, va.z.mae, na),
                improvement(paper.1, p_vdo.1),
                improvement(paper.2, p_vdo.2),
            );
        }
    }
    if flights
        .windows(2)
        .any(|p| p[0].0.duration != p[1].0.duration)
    {
        let _ = writeln!(
            o,
            "  (the flights differ in length: the comparison is indicative only)"
        );
    }
    o
}
