//! `vd-sim sitl`: serve the plant to ArduPilot SITL over UDP in lockstep (docs/ARDUPILOT_SITL.md).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

use clap::Args;

use crate::flights::{ConfigArgs, load_config};
use crate::{
    CANCEL, Failure, check_target, install_interrupt_handler, prepare_dir, print_out, runtime,
    usage,
};

#[derive(Args)]
pub(crate) struct SitlArgs {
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

pub(crate) fn sitl(args: SitlArgs) -> Result<ExitCode, Failure> {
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
