//! The pack protector in a flight: the flight ends `battery-cutoff` at the step the filtered
//! loaded cell voltage (an independent replay of the filter, written here) first falls below
//! 3.0 V — after the instantaneous voltage did — and its endurance is that time.

use vd_sim::scenario::StartMode;
use vd_sim::{ControllerKind, EndReason, SimConfig, Simulation, StepOutcome};

#[test]
fn a_low_pack_is_cut_off_on_the_filtered_voltage() {
    let mut c = SimConfig::paper();
    c.scenario.start = StartMode::Rest;
    c.scenario.kind = vd_sim::scenario::ScenarioKind::Hover;
    c.scenario.duration = 120.0;
    c.battery.soc0 = 0.14;
    c.run.record = vd_sim::RecordMode::Metrics;
    let mut sim = Simulation::new(&c, ControllerKind::Vdo).unwrap();
    let dt = 1.0 / f64::from(c.run.plant_hz);
    let tau = c.battery.cutoff_filter_s;
    let (mut filtered, mut steps) = (None::<f64>, 0u64);
    let (mut first_below, mut replay_trip) = (None::<u64>, None::<u64>);
    let reason = loop {
        let flown = sim.duration();
        let outcome = sim.step().unwrap();
        if sim.duration() > flown && outcome != StepOutcome::Ended(EndReason::PowerLimit) {
            let out = *sim.protector_output().unwrap();
            steps += 1;
            // PX4's AlphaFilter, α = dt / (τ + dt), the first sample setting the state
            let f = match filtered {
                None => out.cell_voltage,
                Some(f) => f + dt / (tau + dt) * (out.cell_voltage - f),
            };
            filtered = Some(f);
            assert!(
                (out.filtered_cell_voltage - f).abs() <= 1e-12,
                "step {steps}"
            );
            if out.cell_voltage < 3.0 && first_below.is_none() {
                first_below = Some(steps);
            }
            if f < 3.0 && replay_trip.is_none() {
                replay_trip = Some(steps);
            }
        }
        if let StepOutcome::Ended(r) = outcome {
            break r;
        }
    };
    assert_eq!(reason, EndReason::BatteryCutoff);
    assert_eq!(
        replay_trip,
        Some(steps),
        "the flight ends at the replay's crossing"
    );
    let below = first_below.expect("the instantaneous voltage fell below 3.0 V");
    // the filter delays the cut-off by at least a fraction of its time constant
    assert!(steps > below, "instantaneous {below}, filtered {steps}");
    let flight = sim.finish();
    assert!((flight.duration - steps as f64 * dt).abs() < 1e-9);
    assert_eq!(flight.endurance(), Some(flight.duration));
    let doc: serde_json::Value =
        serde_json::from_str(&vd_sim::report::json_document(&[(flight.clone(), None)])).unwrap();
    assert_eq!(doc["runs"][0]["endurance_s"], flight.duration);
    println!(
        "cut off at {} s; the loaded cell voltage first below 3.0 V at {} s",
        flight.duration,
        below as f64 * dt
    );
}
