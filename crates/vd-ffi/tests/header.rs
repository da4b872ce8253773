//! The committed `include/vdrone.h` is exactly what cbindgen generates from the sources now
//! (regenerate: `cargo run -p vd-ffi --example write_header`).

use std::path::Path;

#[test]
fn committed_header_is_current() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .unwrap();
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let committed = std::fs::read(crate_dir.join("include").join("vdrone.h")).unwrap();
    let fresh = String::from_utf8(fresh).unwrap();
    let committed = String::from_utf8(committed).unwrap();
    if fresh != committed {
        let first = fresh
            .lines()
            .zip(committed.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(fresh.lines().count().min(committed.lines().count()));
        panic!(
            "crates/vd-ffi/include/vdrone.h is stale (first difference at line {}): run \
             `cargo run -p vd-ffi --example write_header` and commit it",
            first + 1
        );
    }
}
