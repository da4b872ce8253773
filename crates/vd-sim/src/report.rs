//! The comparison report: the Table II layout, the improvement percentages of VDO and the paper's
//! own numbers ([`PAPER_TABLE_II`]), as text ([`table`]) and as the JSON document of
//! `vd-sim compare --json` ([`json_document`]). `python -m vdrone paper` prints the same through
//! the binding `vdrone._vdrone.comparison_report`.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::{Value, json};

use crate::config::SimConfig;
use crate::controller::ControllerKind;
use crate::flight::Flight;
use crate::record::metrics::{ErrorStats, TrackingMetrics};

/// The paper's Table II (e_z over > 280 s, real flight): (scheme, RMSE m, MAE m).
pub const PAPER_TABLE_II: [(&str, f64, f64); 3] = [
    ("baseline", 0.7436, 0.6388),
    ("NDO-based", 0.0260, 0.0227),
    ("VDO-based", 0.0239, 0.0197),
];

/// A flight of the report and the path of its MCAP log, if one was written.
pub type ReportRun = (Flight, Option<PathBuf>);

/// Relative improvement of `value` over `reference` (%).
pub fn improvement(reference: f64, value: f64) -> f64 {
    (reference - value) / reference * 100.0
}

/// [`improvement`] as table text, `—` when the window is empty or not scored (NaN figures: too
/// short a span, `metrics::MIN_WINDOW_SPAN`) or the reference is zero.
fn percent(reference: f64, value: f64, samples: usize) -> String {
    if samples == 0 || reference == 0.0 || reference.is_nan() || value.is_nan() {
        "—".into()
    } else {
        format!("{:.2}", improvement(reference, value))
    }
}

/// A metric of window `m` as table text, `—` when the window is empty or not scored (NaN).
fn cell(m: &TrackingMetrics, value: f64) -> String {
    if m.samples == 0 || value.is_nan() {
        "—".into()
    } else {
        format!("{value:.4}")
    }
}

fn axes(m: &TrackingMetrics, f: impl Fn(&ErrorStats) -> f64) -> Value {
    json!({"x": f(&m.x), "y": f(&m.y), "z": f(&m.z)})
}

fn lift_loss(m: &TrackingMetrics) -> Value {
    json!({"rmse": m.lift_loss.rmse, "mae": m.lift_loss.mae, "max": m.lift_loss.max})
}

/// The JSON document of `vd-sim compare --json` / `run --json` (pretty-printed, newline-ended):
/// `{"runs": [...]}`, one entry per flight.
pub fn json_document(runs: &[ReportRun]) -> String {
    let runs: Vec<Value> = runs
        .iter()
        .map(|(f, path)| {
            let w = f.metrics_whole();
            let a = f.metrics_after_transient();
            let b = f.battery();
            json!({
                "controller": f.controller.name(),
                "duration_s": f.duration,
                "end_reason": f.end_reason.name(),
                "endurance_s": f.endurance(),
                "rmse_m": axes(&w, |s| s.rmse),
                "mae_m": axes(&w, |s| s.mae),
                "max_abs_m": axes(&w, |s| s.max),
                "rmse_3d_m": w.norm.rmse,
                "mae_3d_m": w.norm.mae,
                "lift_loss_error_n": lift_loss(&w),
                "samples": w.samples,
                "after_transient": {
                    "from_s": a.from,
                    "samples": a.samples,
                    "rmse_m": axes(&a, |s| s.rmse),
                    "mae_m": axes(&a, |s| s.mae),
                    "rmse_3d_m": a.norm.rmse,
                    "mae_3d_m": a.norm.mae,
                    "lift_loss_error_n": lift_loss(&a),
                },
                "battery": b,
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

/// The comparison table of `vd-sim compare` (`with_paper`: followed by the paper's Table II and
/// the improvements of VDO over NDO and baseline) / `vd-sim run` (without). `label` names the
/// config (preset name or file stem); the header shows `config`'s scenario and rates.
pub fn table(config: &SimConfig, label: &str, runs: &[ReportRun], with_paper: bool) -> String {
    let s = &config.scenario;
    let r = &config.run;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "vd-sim — {label}: scenario {} (T = {} s), {} s, seed {}; plant {} Hz, rotational {} Hz, translational {} Hz",
        s.kind.name(),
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
    for (f, _) in runs {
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
    let logs: Vec<String> = runs
        .iter()
        .filter_map(|(_, p)| p.as_ref().map(|p| p.display().to_string()))
        .collect();
    if !logs.is_empty() {
        let _ = writeln!(o, "MCAP logs: {}", logs.join(", "));
    }
    if with_paper {
        paper_comparison(&mut o, runs);
    }
    o
}

/// The paper's Table II and the improvements of VDO in z, simulation beside paper.
fn paper_comparison(o: &mut String, runs: &[ReportRun]) {
    let _ = writeln!(o);
    let _ = writeln!(o, "Paper, Table II (e_z, real flight > 280 s):");
    for (name, rmse, mae) in PAPER_TABLE_II {
        let _ = writeln!(o, "  {name:<10} RMSE {rmse:.4} m  MAE {mae:.4} m");
    }
    let find = |k: ControllerKind| runs.iter().find(|(f, _)| f.controller == k);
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
    if runs.windows(2).any(|p| p[0].0.duration != p[1].0.duration) {
        let _ = writeln!(
            o,
            "  (the flights differ in length: the comparison is indicative only)"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improvement_matches_the_papers_claim() {
        // the paper: VDO improves e_z RMSE by 8.08 % and MAE by 13.22 % over NDO
        let (ndo, vdo) = (PAPER_TABLE_II[1], PAPER_TABLE_II[2]);
        assert!((improvement(ndo.1, vdo.1) - 8.08).abs() < 0.01);
        assert!((improvement(ndo.2, vdo.2) - 13.22).abs() < 0.01);
        assert_eq!(percent(0.0, 1.0, 5), "—");
        assert_eq!(percent(2.0, 1.0, 0), "—");
        assert_eq!(percent(2.0, 1.0, 5), "50.00");
    }

    #[test]
    fn json_has_one_run_per_flight_with_the_battery_summary() {
        let mut c = SimConfig::paper();
        c.scenario.duration = 0.5;
        let f = crate::flight::simulate(&c, ControllerKind::Vdo, Default::default()).unwrap();
        let doc: Value = serde_json::from_str(&json_document(&[(f.clone(), None)])).unwrap();
        let run = &doc["runs"][0];
        assert_eq!(run["controller"], "vdo");
        assert_eq!(run["end_reason"], "completed");
        assert!(run["endurance_s"].is_null());
        assert_eq!(run["battery"]["v_end"], f.battery().v_end);
        assert_eq!(run["samples"], f.record.len());
        assert!(run["mcap"].is_null());
        let text = table(&c, "paper", &[(f, None)], true);
        assert!(text.starts_with("vd-sim — paper: scenario paper"), "{text}");
        assert!(text.contains("Paper, Table II"));
    }
}
