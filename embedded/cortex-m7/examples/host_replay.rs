//! The scripted sequence of `vd_cortex_m7` through the host's f32 build of vd-core: the same lines
//! as the firmware prints (without the cost lines), for the bit-identity check of
//! scripts/check_firmware.py.
//!
//! `cargo run --release --manifest-path embedded/cortex-m7/Cargo.toml --example host_replay`

use std::fmt::Write as _;
use std::io::Write as _;

fn main() -> std::process::ExitCode {
    let mut out = String::new();
    if let Err(e) = vd_cortex_m7::run(&mut out, &mut vd_cortex_m7::NoMeter) {
        eprintln!("error: {e}");
        return std::process::ExitCode::FAILURE;
    }
    let _ = writeln!(out);
    match std::io::stdout().write_all(out.as_bytes()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: stdout: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
