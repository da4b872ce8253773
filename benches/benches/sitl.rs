//! The SITL bridge's cost per lockstep frame (criterion), without ArduPilot:
//!
//! * `sitl/frame_no_socket`: one frame through a session (decode the servo packet, two plant
//!   steps of 1/2400 s at `SIM_RATE_HZ` 1200 with the preset's 1 kHz plant, ground, sensors,
//!   power module, encode the state line);
//! * `sitl/udp_round_trip`: one lockstep frame over the loopback between a scripted SITL client and
//!   the bridge's `serve` loop on its own thread (send the packet, wait for the answer): the
//!   fastest lockstep the bridge allows, its inverse the frames per second.
//!
//! With the real ArduCopter, `scripts/ardupilot_sitl.py` stores `vd-sim sitl`'s report (the
//! bridge's and ArduCopter's µs per frame measured in the session); docs/ARDUPILOT_SITL.md.
//! `cargo bench -p vd-benches --bench sitl`

use std::hint::black_box;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use vd_sim::SimConfig;
use vd_sim::sitl::bridge::{BridgeOptions, serve};
use vd_sim::sitl::{ServoPacket, Session, SessionOptions, SitlVehicle};

fn packet(count: u32) -> Vec<u8> {
    let mut pwm = [0u16; 32];
    // idle on the ground: the plant, ground contact, sensors and power module all run, and a
    // bench of any length stays on the ground with a pack that lasts
    pwm[..8].fill(1000);
    ServoPacket {
        frame_rate: 1200,
        frame_count: count,
        channels: 16,
        pwm,
    }
    .encode()
}

fn frame(c: &mut Criterion) {
    let vehicle = SitlVehicle::new(&SimConfig::paper(), 1200, true).unwrap();
    let mut session = Session::new(vehicle, SessionOptions::default()).unwrap();
    let mut count = 0u32;
    let now = Instant::now();
    c.bench_function("sitl/frame_no_socket", |b| {
        b.iter(|| {
            count += 1;
            black_box(session.handle(black_box(&packet(count)), now).unwrap());
        })
    });
}

fn round_trip(c: &mut Criterion) {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap();
    let cancel = Arc::new(AtomicBool::new(false));
    let stop = cancel.clone();
    let server = std::thread::spawn(move || {
        let vehicle = SitlVehicle::new(&SimConfig::paper(), 1200, true).unwrap();
        let mut session = Session::new(vehicle, SessionOptions::default()).unwrap();
        let bounds = BridgeOptions {
            idle_timeout: Duration::from_secs(600),
            max_sim_time: 1e6,
            ..BridgeOptions::default()
        };
        serve(
            &socket,
            &mut session,
            &bounds,
            &stop,
            &mut |_| Ok(()),
            |v| v.plant().time(),
        )
        .unwrap()
    });
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut buf = [0u8; 4096];
    let mut count = 0u32;
    c.bench_function("sitl/udp_round_trip", |b| {
        b.iter(|| {
            count += 1;
            client.send_to(&packet(count), addr).unwrap();
            black_box(client.recv_from(&mut buf).unwrap());
        })
    });
    cancel.store(true, Ordering::Relaxed);
    let report = server.join().unwrap();
    eprintln!(
        "sitl/udp_round_trip: {} frames, bridge {:.1} us/frame, client {:.1} us/frame",
        report.stats.frames,
        report.bridge_us_per_frame(),
        report.peer_us_per_frame()
    );
}

criterion_group!(benches, frame, round_trip);
criterion_main!(benches);
