//! vd-ffi's integration tests: the C ABI as C calls it, and the committed header.
//!
//! One test binary: each file of `tests/` is a module of it (one link instead of one per file;
//! run one file with `cargo test -p vd-ffi --test integration <file>::`).

mod abi;
mod header;
