#!/usr/bin/env bash
# The one test command of vdrone (README "Test"); .ci/run calls exactly this script.
# Runs formatting, lints, the Rust tests and the no_std proof of vd-core.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "cargo fetch"
cargo fetch

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (workspace, all targets)"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo clippy (vd-core library: no unwrap/expect/panic/indexing)"
cargo clippy -p vd-core --lib -- -D warnings -D clippy::unwrap_used -D clippy::expect_used \
  -D clippy::panic -D clippy::indexing_slicing

step "cargo test --workspace"
cargo test --workspace

step "no_std check: vd-core in a #![no_std] staticlib with panic = \"abort\" (host)"
cargo build --release --manifest-path ci/nostd-check/Cargo.toml --target-dir target/nostd-check
if rustup target add thumbv7em-none-eabihf >/dev/null 2>&1 \
  || rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
  step "no_std check: thumbv7em-none-eabihf (Cortex-M7)"
  cargo build --release --manifest-path ci/nostd-check/Cargo.toml --target-dir target/nostd-check \
    --target thumbv7em-none-eabihf
else
  echo "note: thumbv7em-none-eabihf target unavailable on this machine; host no_std check only"
fi

printf '\nall checks passed\n'
