//! The SITL bridge's protocol, checked with a scripted client written from upstream's description
//! (`libraries/SITL/examples/JSON/readme.md`, `SIM_JSON.cpp`): the client builds the servo packet
//! byte by byte (`<HHI16H>` / `<HHI32H>` little-endian) and reads the answer as SITL does (the
//! text between two newlines) and as strict JSON. No ArduPilot needed.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use vd_sim::SimConfig;
use vd_sim::sitl::bridge::{BridgeEnd, BridgeOptions, BridgeReport, serve};
use vd_sim::sitl::{Session, SessionOptions, SitlPlant, SitlVehicle};

const RATE: u16 = 1200;

/// A packet as SITL builds it: magic, frame rate, frame count, then the PWM values.
fn packet(magic: u16, rate: u16, count: u32, pwm: &[u16]) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&magic.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&count.to_le_bytes());
    for p in pwm {
        b.extend_from_slice(&p.to_le_bytes());
    }
    b
}

fn servo16(count: u32, motors: u16) -> Vec<u8> {
    let mut pwm = [1500u16; 16];
    pwm[..8].fill(motors);
    packet(18458, RATE, count, &pwm)
}

struct Bridge {
    addr: SocketAddr,
    cancel: Arc<AtomicBool>,
    handle: Option<JoinHandle<BridgeReport>>,
}

impl Bridge {
    fn start(ground: bool, resend_after: Duration, max_frames: u64) -> Bridge {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = socket.local_addr().unwrap();
        let cancel = Arc::new(AtomicBool::new(false));
        let c = cancel.clone();
        let handle = std::thread::spawn(move || {
            let vehicle = SitlVehicle::new(&SimConfig::paper(), RATE, ground).unwrap();
            let options = SessionOptions {
                resend_after,
                ..SessionOptions::default()
            };
            let mut session = Session::new(vehicle, options).unwrap();
            let bounds = BridgeOptions {
                max_frames,
                idle_timeout: Duration::from_secs(20),
                connect_timeout: Duration::from_secs(20),
                ..BridgeOptions::default()
            };
            serve(&socket, &mut session, &bounds, &c, &mut |_| Ok(()), |v| {
                v.plant().time()
            })
            .unwrap()
        });
        Bridge {
            addr,
            cancel,
            handle: Some(handle),
        }
    }

    fn stop(mut self) -> BridgeReport {
        self.cancel.store(true, Ordering::Relaxed);
        self.handle.take().unwrap().join().unwrap()
    }
}

struct Client {
    socket: UdpSocket,
    to: SocketAddr,
}

impl Client {
    fn new(to: SocketAddr) -> Client {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        Client { socket, to }
    }

    fn send(&self, b: &[u8]) {
        self.socket.send_to(b, self.to).unwrap();
    }

    /// The next answer's text, or `None` if none came within the timeout.
    fn recv(&self) -> Option<String> {
        let mut buf = [0u8; 65_000];
        match self.socket.recv_from(&mut buf) {
            Ok((n, _)) => Some(String::from_utf8(buf[..n].to_vec()).unwrap()),
            Err(_) => None,
        }
    }

    fn exchange(&self, b: &[u8]) -> serde_json::Value {
        self.send(b);
        parse(&self.recv().expect("an answer"))
    }
}

/// The answer as SITL reads it: framed by newlines, no space after a colon; then strict JSON.
fn parse(text: &str) -> serde_json::Value {
    assert!(text.starts_with("\n{") && text.ends_with("}\n"), "{text:?}");
    assert_eq!(text.matches('\n').count(), 2, "{text:?}");
    assert!(!text.contains(": ") && !text.contains(' '), "{text:?}");
    serde_json::from_str(text.trim()).unwrap()
}

fn vec3(v: &serde_json::Value, key: &[&str]) -> [f64; 3] {
    let mut x = v;
    for k in key {
        x = &x[*k];
    }
    let a = x.as_array().unwrap();
    assert_eq!(a.len(), 3);
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn at_rest_on_the_ground_the_fields_and_frames() {
    let bridge = Bridge::start(true, Duration::from_millis(500), 1_000_000);
    let client = Client::new(bridge.addr);
    let g = SimConfig::paper().vehicle.gravity;
    let mut last = serde_json::Value::Null;
    for k in 0..50 {
        last = client.exchange(&servo16(k, 1000));
    }
    // lockstep: 50 frames of 1/1200 s
    let t = last["timestamp"].as_f64().unwrap();
    assert!((t - 50.0 / f64::from(RATE)).abs() < 1e-12, "{t}");
    // at rest on level ground: the accelerometer feels the ground's support, −g along z (FRD)
    let acc = vec3(&last, &["imu", "accel_body"]);
    assert!(acc[0].abs() < 1e-9 && acc[1].abs() < 1e-9, "{acc:?}");
    assert!((acc[2] + g).abs() < 1e-9, "{acc:?}");
    assert_eq!(vec3(&last, &["imu", "gyro"]), [0.0; 3]);
    assert_eq!(vec3(&last, &["position"]), [0.0; 3]);
    assert_eq!(vec3(&last, &["velocity"]), [0.0; 3]);
    let q: Vec<f64> = last["quaternion"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(q, vec![1.0, 0.0, 0.0, 0.0]);
    // the pack at rest: its open-circuit voltage (cells × full cell, minus avionics draw) and a
    // small avionics current
    let cfg = SimConfig::paper();
    let v = last["battery"]["voltage"].as_f64().unwrap();
    let i = last["battery"]["current"].as_f64().unwrap();
    let full = f64::from(cfg.battery.cells) * vd_sim::config::FULL_CELL_VOLTAGE;
    assert!(v > 0.9 * full && v <= full + 1e-9, "{v} vs {full}");
    assert!(
        i >= 0.0 && i * v < 2.0 * cfg.electrical.aux_power + 1.0,
        "{i}"
    );
    let report = bridge.stop();
    assert_eq!(report.stats.frames, 50);
    assert_eq!(report.end, BridgeEnd::Cancelled);
}

#[test]
fn the_ground_holds_until_thrust_lifts_and_a_landing_rests() {
    let bridge = Bridge::start(true, Duration::from_millis(500), 1_000_000);
    let client = Client::new(bridge.addr);
    let mut k = 0;
    let mut fly = |pwm: u16, frames: u32| {
        let mut v = serde_json::Value::Null;
        for _ in 0..frames {
            v = client.exchange(&servo16(k, pwm));
            k += 1;
        }
        v
    };
    // idle thrust, 1 s: pressed on the ground, not through it
    let v = fly(1150, 1200);
    assert_eq!(vec3(&v, &["position"]), [0.0; 3]);
    // full thrust for 1 s: lifts off, climbs (z up = negative)
    let v = fly(2000, 1200);
    let z = vec3(&v, &["position"])[2];
    assert!(z < -1.0, "{z}");
    // motors off: falls back and comes to rest at z = 0, level, no velocity
    let v = fly(1000, 6000);
    assert_eq!(vec3(&v, &["position"])[2], 0.0);
    assert_eq!(vec3(&v, &["velocity"]), [0.0; 3]);
    bridge.stop();
}

#[test]
fn repeats_resets_gaps_and_bad_packets() {
    let bridge = Bridge::start(true, Duration::from_millis(150), 1_000_000);
    let client = Client::new(bridge.addr);
    let a = client.exchange(&servo16(0, 1000));
    let b = client.exchange(&servo16(1, 1000));
    // a repeat right away (queued before the physics answered) is not answered, not stepped
    client.send(&servo16(1, 1000));
    assert!(client.recv().is_none());
    // a repeat after resend_after (SITL lost the answer) gets the same answer again, not stepped
    client.send(&servo16(1, 1000));
    let again = parse(&client.recv().unwrap());
    assert_eq!(again, b);
    // a gap of 3 frames: stepped once (one frame's time)
    let c = client.exchange(&servo16(5, 1000));
    let dt = 1.0 / f64::from(RATE);
    let tb = b["timestamp"].as_f64().unwrap();
    assert!((c["timestamp"].as_f64().unwrap() - tb - dt).abs() < 1e-12);
    // a late packet: dropped
    client.send(&servo16(4, 1000));
    assert!(client.recv().is_none());
    // bad packets: garbage, wrong magic, wrong length, frame rate 0, a 32-channel magic with 16
    // channels; none answered, the bridge goes on
    for bad in [
        vec![1, 2, 3],
        packet(1234, RATE, 6, &[1000; 16]),
        servo16(6, 1000)[..30].to_vec(),
        packet(18458, 0, 6, &[1000; 16]),
        packet(29569, RATE, 6, &[1000; 16]),
        vec![0u8; 900],
    ] {
        client.send(&bad);
        assert!(client.recv().is_none());
    }
    // a 32-channel packet is read
    let d = client.exchange(&packet(29569, RATE, 6, &[1000; 32]));
    assert!((d["timestamp"].as_f64().unwrap() - tb - 2.0 * dt).abs() < 1e-12);
    // SITL restarted: the count goes back to 0, the physics starts over
    let e = client.exchange(&servo16(0, 1000));
    assert_eq!(e["timestamp"], a["timestamp"]);
    let report = bridge.stop();
    let s = report.stats;
    assert_eq!(s.frames, 5);
    assert_eq!(s.resends, 1);
    assert_eq!(s.repeats_dropped, 1);
    assert_eq!(s.missed, 3);
    assert_eq!(s.stale, 1);
    assert_eq!(s.malformed, 6);
    assert_eq!(s.resets, 1);
}

/// The OctaQuad X mapping end to end, in the air (no ground): raising ArduCopter's right-hand
/// motors (1, 4, 6, 7: angles ±45°/135° on the right) rolls left, the front ones (1, 2, 5, 6)
/// pitches up, the CCW ones (1, 3, 5, 7) yaws right (positive), as `AP_MotorsMatrix.cpp`'s roll,
/// pitch and yaw factors say.
#[test]
fn motor_mapping_rolls_pitches_and_yaws_the_right_way() {
    // no motor mismatch: the common 1500 µs of all eight motors makes no torque at all
    let mut cfg = SimConfig::paper();
    cfg.rotors.mismatch = 0.0;
    for (motors, axis, sign) in [
        ([1, 4, 6, 7], 0, -1.0),
        ([1, 2, 5, 6], 1, 1.0),
        ([1, 3, 5, 7], 2, 1.0),
    ] {
        let mut v = SitlVehicle::new(&cfg, RATE, false).unwrap();
        let mut pwm = [1500u16; 16];
        for m in motors {
            pwm[m - 1] = 1600;
        }
        let u = vd_sim::sitl::EscMapping::default().commands(&pwm);
        for _ in 0..240 {
            v.step(&u, 1.0 / f64::from(RATE)).unwrap();
        }
        let w = v.state_line().gyro;
        assert!(w[axis] * sign > 1e-3, "motors {motors:?}: gyro {w:?}");
        for (i, x) in w.iter().enumerate() {
            if i != axis {
                assert!(
                    x.abs() < 0.2 * w[axis].abs(),
                    "motors {motors:?}: gyro {w:?}"
                );
            }
        }
    }
}
