#!/usr/bin/env python3
"""Check the workspace's declared `rust-version` against what the published crates need.

The crates declare one `rust-version` (the workspace's). This script fails if any crate that
vd-core or vd-sim pull in as a normal or build dependency (transitively, all features on)
declares a higher one: the declared minimum must be at least what the dependencies demand. The
other half of the check is clippy's `incompatible_msrv` lint (on by default, and the test
command denies warnings), which rejects uses of standard-library APIs newer than the declared
version. What neither can see, language features newer than the declared version, is caught only
by building with that compiler; the tested compiler is the one `rustc --version` prints in CI.

Usage: python3 scripts/check_msrv.py  (from the repository; runs `cargo metadata`).
"""

from __future__ import annotations

import json
import subprocess
import sys

PUBLISHED = ("vd-core", "vd-sim")


def version(text: str) -> tuple[int, ...]:
    """`"1.89"` or `"1.89.0"` as a comparable tuple."""
    parts = [int(p) for p in text.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


def main() -> int:
    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--all-features", "--locked"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    roots = [i for i in meta["workspace_members"] if packages[i]["name"] in PUBLISHED]
    declared = {packages[i]["name"]: packages[i]["rust_version"] for i in roots}
    if None in declared.values() or len(set(declared.values())) != 1:
        print(f"error: the published crates must declare one rust-version, got {declared}")
        return 1
    msrv = version(next(iter(declared.values())))
    seen: set[str] = set()
    stack = list(roots)
    needs: list[tuple[tuple[int, ...], str]] = []
    while stack:
        node = nodes[stack.pop()]
        for dep in node["deps"]:
            kinds = {k["kind"] for k in dep["dep_kinds"]}
            if kinds <= {"dev"} or dep["pkg"] in seen:
                continue
            seen.add(dep["pkg"])
            stack.append(dep["pkg"])
            pkg = packages[dep["pkg"]]
            if pkg["rust_version"]:
                needs.append((version(pkg["rust_version"]), f"{pkg['name']} {pkg['version']}"))
    top = max(needs, default=((0, 0, 0), "nothing"))
    shown = ".".join(map(str, msrv))
    if top[0] > msrv:
        print(f"error: rust-version {shown} is below what {top[1]} needs "
              f"({'.'.join(map(str, top[0]))}); raise it in Cargo.toml")
        return 1
    print(f"rust-version {shown}: >= every dependency of {', '.join(PUBLISHED)} "
          f"(highest: {top[1]} needs {'.'.join(map(str, top[0]))}; {len(seen)} crates)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
