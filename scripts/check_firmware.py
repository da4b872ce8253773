#!/usr/bin/env python3
"""Run the Cortex-M7 firmware in QEMU and check it against the host and the committed baselines.

The firmware (embedded/cortex-m7, built for thumbv7em-none-eabihf) runs the scripted closed-loop
sequence of the f32 cascade on QEMU's `mps2-an500` (a Cortex-M7) and prints every tick's outputs
as hex bit patterns, then each tick's cost in instructions (SysTick under `-icount`, see
embedded/cortex-m7/src/main.rs). This script

* runs it (`qemu-system-arm`, bounded by a timeout) and requires a clean exit;
* **bit-identity**: compares its output lines with the same sequence run on the host
  (`--host`, the output of the `host_replay` example) and, with `--c`, with the C example
  (examples/c/cascade.c through vd-ffi): every line must match bit for bit;
* **cost**: compares the per-tick instruction counts with `cortex_m7.instructions` of
  benches/instructions.json (the +5 % rule of scripts/check_instructions.py) and prints them in
  microseconds at the STM32F7's 216 MHz, at the stated cycles-per-instruction assumption;
* **footprint**: sums the ELF sections of the firmware and of the tick-only binary (`--tick-path`)
  and compares them, and `size_of::<CascadeController<f32>>()` on the target, with the committed
  limits `cortex_m7.footprint`.

Writes what it measured to target/cortex_m7.json. Exit 1 on any mismatch, regression or limit
exceeded; exit 2 with one line if a tool is missing.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import shutil
import struct
import subprocess
import sys

from check_instructions import compare, measured_entries

ROOT = pathlib.Path(__file__).resolve().parent.parent
BASELINE = ROOT / "benches" / "instructions.json"
MEASURED = ROOT / "target" / "cortex_m7.json"

QEMU = "qemu-system-arm"
QEMU_ARGS = [
    "-machine", "mps2-an500", "-cpu", "cortex-m7", "-nographic", "-monitor", "none",
    "-serial", "none", "-semihosting-config", "enable=on,target=native",
    # 2^10 ns of virtual time per instruction: the firmware's ICOUNT_SHIFT
    "-icount", "shift=10,align=off,sleep=off",
]  # fmt: skip
TIMEOUT_S = 120
CLOCK_HZ = 216e6
BUDGET_S = {"rotational": 0.002, "translational": 0.010}

SUMMARY = re.compile(
    r"^cortex-m7: (\w+)_tick_f32 steady median (\d+) \(min (\d+), max (\d+)\) "
    r"worst (\d+) at k = (\d+) rejected (\d+)$"
)


def run_firmware(elf: pathlib.Path) -> str:
    """The firmware's semihosting output; raises on a failed or hung run."""
    try:
        proc = subprocess.run(
            [QEMU, *QEMU_ARGS, "-kernel", str(elf)],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        raise RuntimeError(f"the firmware did not finish within {TIMEOUT_S} s") from e
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr)[-1500:]
        raise RuntimeError(f"the firmware exited with {proc.returncode}: {tail}")
    return proc.stdout


def tick_lines(text: str) -> list[str]:
    """The per-tick output lines (`T …` and `R …`)."""
    return [line.rstrip() for line in text.splitlines() if line[:2] in ("T ", "R ")]


def ulp_distance(a: str, b: str) -> int:
    """Distance in units in the last place between two f32 bit patterns (hex)."""

    def ordered(h: str) -> int:
        bits = int(h, 16)
        return bits if bits < 0x80000000 else 0x80000000 - bits

    return abs(ordered(a) - ordered(b))


def compare_lines(name: str, reference: list[str], other: list[str]) -> bool:
    """Prints the bit-identity verdict of `other` against `reference`; `True` if identical."""
    if reference == other:
        rot = sum(1 for line in reference if line.startswith("R "))
        print(
            f"bit-identity: {name}: {len(reference)} lines ({rot} rotational, "
            f"{len(reference) - rot} translational ticks) identical to the host f32 run"
        )
        return True
    if len(reference) != len(other):
        print(f"bit-identity: {name}: {len(other)} lines, host {len(reference)}", file=sys.stderr)
    worst, first = 0, None
    for ref, got in zip(reference, other, strict=False):
        if ref == got:
            continue
        first = first or (ref, got)
        for a, b in zip(ref.split()[2:], got.split()[2:], strict=False):
            if len(a) == 8 and len(b) == 8:
                worst = max(worst, ulp_distance(a, b))
    if first is not None:
        print(
            f"bit-identity: {name}: FAILED, first difference\n  host: {first[0]}\n  "
            f"{name}: {first[1]}\n  largest difference {worst} ulp",
            file=sys.stderr,
        )
    return False


def elf_sections(path: pathlib.Path) -> dict[str, int]:
    """Section name -> size of an ELF32 little-endian file (only allocated sections)."""
    data = path.read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        raise ValueError(f"{path}: not a 32-bit little-endian ELF")
    (shoff,) = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x2E)
    headers = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx][4]
    sections = {}
    for name_off, _type, flags, _addr, _off, size, *_ in headers:
        if flags & 0x2:  # SHF_ALLOC
            end = data.index(b"\0", strtab + name_off)
            sections[data[strtab + name_off : end].decode()] = size
    return sections


def footprint(path: pathlib.Path) -> dict[str, int]:
    """text (vector table + code), rodata, data (initialised RAM, also stored in flash), bss."""
    s = elf_sections(path)
    return {
        "text": s.get(".vector_table", 0) + s.get(".text", 0),
        "rodata": s.get(".rodata", 0),
        "data": s.get(".data", 0),
        "bss": s.get(".bss", 0) + s.get(".uninit", 0),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", type=pathlib.Path, required=True, help="the firmware ELF")
    ap.add_argument("--tick-path", type=pathlib.Path, help="the tick-only ELF (footprint)")
    ap.add_argument("--host", type=pathlib.Path, required=True, help="host_replay output")
    ap.add_argument("--c", type=pathlib.Path, help="output of the C example")
    ap.add_argument("--cpi", type=float, default=1.0, help="cycles per instruction assumed")
    opts = ap.parse_args()
    if shutil.which(QEMU) is None:
        print(f"error: {QEMU} is missing (apt-get install qemu-system-arm)", file=sys.stderr)
        return 2
    config = json.loads(BASELINE.read_text())["cortex_m7"]
    ok = True

    output = run_firmware(opts.elf)
    for line in output.splitlines():
        if line.startswith("calibration:"):
            print(f"cortex-m7 {line}")
    host = tick_lines(opts.host.read_text())
    ok &= compare_lines("cortex-m7", host, tick_lines(output))
    if opts.c is not None:
        ok &= compare_lines("C example", host, tick_lines(opts.c.read_text()))

    measured: dict[str, int] = {}
    for line in output.splitlines():
        m = SUMMARY.match(line)
        if m is None:
            continue
        kind = m.group(1)
        median, lo, hi, worst, worst_k, rejected = (int(g) for g in m.groups()[1:])
        measured[f"{kind}_tick_f32_steady"] = median
        measured[f"{kind}_tick_f32_worst"] = worst
        if rejected:
            print(f"cortex-m7: {kind}: {rejected} ticks rejected", file=sys.stderr)
            ok = False
        for label, n in (("steady", median), ("worst", worst)):
            t = n * opts.cpi / CLOCK_HZ
            print(
                f"cortex-m7: {kind:13} {label:6} {n:6d} instructions = {t * 1e6:6.1f} µs at "
                f"216 MHz, CPI {opts.cpi:g} ({t / BUDGET_S[kind]:.2%} of the "
                f"{BUDGET_S[kind] * 1e3:g} ms tick)"
                + (f"; steady window {lo}..{hi}" if label == "steady" else f" (tick k = {worst_k})")
            )
    ok &= compare(config["instructions"], measured, float(config["tolerance"]))

    sizes: dict[str, int] = {}
    m = re.search(r"^cortex-m7: size_of CascadeController<f32> (\d+)$", output, re.MULTILINE)
    if m:
        sizes["controller_state"] = int(m.group(1))
    for prefix, elf in (("firmware", opts.elf), ("tick_path", opts.tick_path)):
        if elf is not None:
            sizes.update({f"{prefix}_{k}": v for k, v in footprint(elf).items()})
    limits: dict[str, int] = config["footprint"]
    missing: list[str] = []
    for name, limit, got in measured_entries("footprint", limits, sizes, missing):
        status = "ok" if got <= limit else "OVER THE LIMIT"
        ok &= got <= limit
        print(f"footprint: {name:24} {got:8d} bytes (limit {limit:8d}) {status}")
    ok &= not missing

    MEASURED.parent.mkdir(exist_ok=True)
    MEASURED.write_text(json.dumps({"instructions": measured, "footprint": sizes}, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
