//! Regenerates `include/vdrone.h` with cbindgen (the version pinned in Cargo.toml) from `src/`
//! (lib.rs and the modules it declares) and `cbindgen.toml`:
//! `cargo run -p vd-ffi --example write_header`.
//! `tests/header.rs` fails while the committed header differs from this generation.

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml"))?;
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()?;
    let path = crate_dir.join("include").join("vdrone.h");
    bindings.write_to_file(&path);
    println!("wrote {}", path.display());
    Ok(())
}
