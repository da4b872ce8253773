//! Flies each controller through a shortened paper scenario and prints the metrics.
//! `cargo run --release -p vd-sim --example quick -- 60`
fn main() -> Result<(), vd_sim::SimError> {
    let duration: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let mut config = vd_sim::SimConfig::paper();
    config.scenario.duration = duration;
    let flights = vd_sim::compare(&config, &vd_sim::ControllerKind::ALL, Default::default())?;
    for f in &flights {
        let m = f.metrics_whole();
        let a = f.metrics_after_transient();
        let b = f.battery();
        println!(
            "{:12} {:10} {:6.1}s  z rmse {:.4} mae {:.4} | after transient z rmse {:.4} mae {:.4} | Δf̂ err rmse {:.3} N | V {:.2}->{:.2} soc {:.3} | wall {:.2}s",
            f.controller.name(),
            f.end_reason.name(),
            f.duration,
            m.z.rmse,
            m.z.mae,
            a.z.rmse,
            a.z.mae,
            a.lift_loss.rmse,
            b.v_start,
            b.v_end,
            b.soc_end,
            f.wall_time
        );
    }
    Ok(())
}
