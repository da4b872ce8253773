//! vd-core's integration tests (closed loops, observers against their error dynamics, the upstream replays, the fuzz regressions).
//!
//! One test binary: each file of `tests/` is a module of it (one link instead of one per file;
//! run one file with `cargo test -p vd-core --test integration <file>::`).

mod cascade;
mod fuzz_regressions;
mod observers;
mod upstream_replays;
