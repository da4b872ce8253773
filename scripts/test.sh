#!/usr/bin/env bash
# The one test command of vdrone (README "Test"); .ci/run calls exactly this script.
# Runs formatting, lints, the Rust tests, the no_std proof of vd-core, the Cortex-M7 firmware in
# QEMU and the C ABI (docs/EMBEDDING.md), then builds the Python wheel
# into .venv and runs its stub check, mypy, ruff and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step's wall time goes to a table printed at the end (also when a step fails), so a slow CI
# run shows where its time went.
STEP_NAME="" STEP_START=$SECONDS TIMES=()
step_done() {
  [ -n "$STEP_NAME" ] && TIMES+=("$(printf '%6d s  %s' $((SECONDS - STEP_START)) "$STEP_NAME")")
  STEP_NAME=""
}
step() { step_done; STEP_NAME="$*" STEP_START=$SECONDS; printf '\n==> %s\n' "$*"; }
print_times() {
  step_done
  printf '\nwall time per step:\n'
  printf '%s\n' "${TIMES[@]}"
  printf '%6d s  total\n' "$SECONDS"
}

# Background jobs: the tool installs run beside the Rust steps. They mostly wait on the network,
# and at the lowest CPU priority they compute only while a step leaves a core idle (a serial
# compile, a single-threaded valgrind or QEMU run). Each job writes target/ci/NAME.log, printed
# where the run awaits it; a run that fails or is interrupted first waits for its jobs, so none
# is left writing into .venv, ~/.cargo/bin or the toolchain.
declare -A JOB_PID=()
background() { # background NAME FUNCTION
  mkdir -p target/ci
  (
    renice -n 19 -p "$BASHPID" >/dev/null 2>&1 || true
    start=$SECONDS
    "$2"
    echo "$1: done in $((SECONDS - start)) s (in the background)"
  ) > "target/ci/$1.log" 2>&1 &
  JOB_PID[$1]=$!
}
await() { # await NAME: the job's log, and the run fails if the job did
  local status=0
  wait "${JOB_PID[$1]}" || status=$?
  unset "JOB_PID[$1]"
  cat "target/ci/$1.log"
  if [ "$status" != 0 ]; then
    echo "error: the background job '$1' failed (exit $status; its log is above)" >&2
    exit 1
  fi
}
on_exit() {
  local status=$? pid
  for pid in "${JOB_PID[@]}"; do
    wait "$pid" 2>/dev/null || true
  done
  print_times
  exit "$status"
}
trap on_exit EXIT

# --no-compile: Python compiles what it imports; precompiling every installed module cost CI time
PIP_FLAGS=(-q --disable-pip-version-check --no-input --no-compile)
VPY=.venv/bin/python
python_tools() {
  set -euo pipefail
  if [ ! -x "$VPY" ]; then
    "${PYTHON:-python3}" -m venv .venv
  fi
  "$VPY" -m pip install "${PIP_FLAGS[@]}" "maturin>=1.9.4,<2" pytest pytest-xdist mypy numpy \
    matplotlib mcap mcap-ros2-support tqdm pandas hypothesis scipy pyulog pymavlink pyarrow \
    distributed
  "$VPY" -m pip install "${PIP_FLAGS[@]}" ruff || echo "note: ruff not installable; skipping it"
}

# the Rust target and QEMU (the Cortex-M7 section), the C and C++ compilers (the C ABI)
cortex_m7_tools() {
  set -euo pipefail
  if ! rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
    rustup target add thumbv7em-none-eabihf >/dev/null 2>&1 || {
      echo "error: the Rust target thumbv7em-none-eabihf is missing and 'rustup target add' failed" >&2
      exit 1
    }
  fi
  if ! command -v qemu-system-arm >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
      apt-get install -y -qq qemu-system-arm >/dev/null 2>&1 \
        || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq qemu-system-arm >/dev/null 2>&1; } || true
    fi
    command -v qemu-system-arm >/dev/null 2>&1 || {
      echo "error: qemu-system-arm is missing and could not be installed (apt-get install qemu-system-arm)" >&2
      exit 1
    }
  fi
  local tool
  for tool in cc c++; do
    command -v "$tool" >/dev/null 2>&1 || { echo "error: $tool (a C/C++ compiler) is missing" >&2; exit 1; }
  done
  qemu-system-arm --version | head -n 1
}

# gungraun's runner of the instruction-count benches: it must have the version of the gungraun
# library the benches link (Cargo.lock)
gungraun_runner() {
  set -euo pipefail
  GUNGRAUN_VERSION=$(awk '$0 == "name = \"gungraun\"" { getline; split($0, v, "\""); print v[2] }' Cargo.lock)
  if [ -z "$GUNGRAUN_VERSION" ]; then
    echo "error: Cargo.lock has no gungraun package" >&2
    exit 1
  fi
  if [ "$(gungraun-runner --version 2>/dev/null | awk '{print $NF}')" != "$GUNGRAUN_VERSION" ]; then
    # --debug: the runner only starts valgrind and reads its output files; an optimised build
    # of it took 125 s instead of 72 s on a fresh machine and ran no faster (4 s either way)
    cargo install --quiet --locked --debug gungraun-runner --version "$GUNGRAUN_VERSION"
  fi
}

# CI builds from scratch: incremental compilation would only write caches nobody reads
if [ "${CI:-}" = true ]; then
  export CARGO_INCREMENTAL=0
fi

background python-tools python_tools
background cortex-m7-tools cortex_m7_tools
background gungraun-runner gungraun_runner

step "cargo fetch"
cargo fetch

step "cargo fmt --check"
cargo fmt --all -- --check

# also the vd-core library's no-panic lints (unwrap, expect, panic!, slice indexing): its lib.rs
# denies them outside its unit tests
step "cargo clippy (workspace, all targets)"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo doc (workspace, warnings are errors: broken or ambiguous intra-doc links)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace

# also the short fuzz run: fuzz/tests/short_run.rs drives the stable fuzz driver over every
# target, 20000 inputs each, in the test profile (docs/RELIABILITY.md)
step "cargo test --workspace (with the short fuzz run)"
cargo test --workspace

step "packages: the declared rust-version covers every dependency; cargo package of the published crates (vd-core, vd-sim)"
python3 scripts/check_msrv.py
# --allow-dirty: the test command also runs in a working tree with uncommitted changes. The
# verification builds the packaged crates alone, with other features than the workspace's test
# build, so it reuses almost nothing of that build; it only compiles (nothing runs), so it gets
# Cargo's default dev profile (opt-level 0) without debug info: the fastest build of the check.
cargo package -p vd-core -p vd-sim --allow-dirty --quiet --config 'profile.dev.debug=false'

step "packages: the GPL test logs (tests/data/ardupilot-gpl) are in no crate"
if cargo package --workspace --allow-dirty --list 2>/dev/null | grep -E 'ardupilot-gpl|tests/data/'; then
  echo "error: test data (GPLv3 logs) would be published in a crate" >&2
  exit 1
fi

# ---------------------------------------------------------------------------------------------
# On the flight controller: Cortex-M7 (QEMU mps2-an500) and the C ABI (docs/EMBEDDING.md)
# ---------------------------------------------------------------------------------------------
step "Cortex-M7 tools: the Rust target thumbv7em-none-eabihf, qemu-system-arm, cc and c++ (installed in the background since the start)"
await cortex-m7-tools

# on a target without std (no host build: there std is always at hand, so it proves less)
step "no_std check: vd-core in a #![no_std] staticlib with panic = \"abort\", thumbv7em-none-eabihf (Cortex-M7)"
cargo build --release --manifest-path ci/nostd-check/Cargo.toml --target-dir target/nostd-check \
  --target thumbv7em-none-eabihf

step "vd-ffi: the C ABI as a bare-metal no_std static library (thumbv7em-none-eabihf)"
cargo build --release -p vd-ffi --lib --no-default-features --features panic-halt \
  --target thumbv7em-none-eabihf

step "Cortex-M7 firmware (embedded/cortex-m7): fmt, clippy, build (with the tick-path no-panic link proof), host replay"
FW=(--manifest-path embedded/cortex-m7/Cargo.toml --target-dir target/cortex-m7)
cargo fmt --manifest-path embedded/cortex-m7/Cargo.toml -- --check
cargo clippy --release "${FW[@]}" --target thumbv7em-none-eabihf --bins -- -D warnings
cargo clippy --release "${FW[@]}" --examples -- -D warnings
# links the `tick-path` binary too: it fails if a panic is reachable from either tick
cargo build --release "${FW[@]}" --target thumbv7em-none-eabihf
cargo run --release --quiet "${FW[@]}" --example host_replay > target/cortex-m7/host_replay.txt

step "C ABI: the C example (examples/c) against libvd_ffi.a, vdrone.h in C++17"
cargo build --release -p vd-ffi --lib
mkdir -p target/c
cc -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -pedantic -I crates/vd-ffi/include \
  examples/c/cascade.c target/release/libvd_ffi.a -lm -lpthread -ldl -o target/c/cascade
target/c/cascade > target/c/cascade.txt
c++ -std=c++17 -fsyntax-only -Wall -Wextra -Werror -pedantic -I crates/vd-ffi/include \
  examples/c/header_check.cpp

step "Cortex-M7 in QEMU: bit-identity with the host f32 run and the C example, instructions per tick, footprint"
python3 scripts/check_firmware.py \
  --elf target/cortex-m7/thumbv7em-none-eabihf/release/vd-cortex-m7 \
  --tick-path target/cortex-m7/thumbv7em-none-eabihf/release/tick-path \
  --host target/cortex-m7/host_replay.txt --c target/c/cascade.txt

step "instruction counts of the control ticks (callgrind via gungraun) against benches/instructions.json"
if ! command -v valgrind >/dev/null 2>&1; then
  echo "error: valgrind is required for the instruction-count check" >&2
  exit 1
fi
await gungraun-runner
# -p vd-sim: the bench and the vd-sim binary below resolve the same features (one release build)
cargo bench -p vd-benches -p vd-sim --bench instructions > target/instructions.txt
python3 scripts/check_instructions.py < target/instructions.txt

step "instruction counts of whole 10 s flights (callgrind, the whole vd-sim process, without and with its MCAP log) against benches/instructions.json"
# the bench's packages, targets and profile: its artifacts are reused, only the binary is linked
cargo build --profile bench -p vd-benches -p vd-sim --bench instructions --bin vd-sim
python3 scripts/check_instructions.py --flights target/release/vd-sim

# ---------------------------------------------------------------------------------------------
# Python: build the wheel into a venv (.venv) and test it as a user sees it
# ---------------------------------------------------------------------------------------------
step "python: venv .venv with the build and test tools (installed in the background since the start)"
await python-tools

# vd-py depends on vd-sim without its default features: this build is also the proof that vd-sim
# as a library compiles without its CLI dependencies (clap, indicatif, ctrlc)
step "python: pip install . (builds the vdrone wheel with maturin)"
"$VPY" -m pip install "${PIP_FLAGS[@]}" --no-build-isolation --no-deps --force-reinstall .

step "python: the GPL test logs are not in the wheel (its installed file list)"
if "$VPY" -m pip show -f vdrone | grep -E 'ardupilot-gpl|tests/data|\.log$|COPYING'; then
  echo "error: test data (GPLv3 logs) is in the wheel" >&2
  exit 1
fi

step "python: stubtest of vdrone._vdrone against python/vdrone/_vdrone.pyi"
"$VPY" -m mypy.stubtest vdrone._vdrone

step "python: mypy --strict python/vdrone scripts"
"$VPY" -m mypy python/vdrone scripts

if "$VPY" -m ruff --version >/dev/null 2>&1; then
  step "python: ruff check python tests scripts"
  "$VPY" -m ruff check python tests scripts
fi

step "python: pytest (warnings are errors), one worker per core (pytest-xdist)"
# the CLI signal test drives the binary `cargo test` built above
VD_SIM="$PWD/target/debug/vd-sim" "$VPY" -m pytest -q -n auto tests

printf '\nall checks passed\n'
