"""Sweeps: many metrics-only flights streamed as rows, optionally into a resumable Parquet table.

:func:`sweep` flies every config (by default with ``record="metrics"``: no sample is kept, the
metrics are accumulated in Rust while flying), in chunks: locally (each chunk on all the cores,
rayon) or on any :class:`concurrent.futures.Executor` (Dask's ``Client.get_executor()``, a
``ProcessPoolExecutor``), one task per chunk. It yields one flat row per flight as the chunks
finish and, with ``parquet=DIR``, writes each finished chunk as one Parquet file of the table
``DIR`` (read it with ``pyarrow.parquet.read_table(DIR)`` or ``pandas.read_parquet(DIR)``).

A row: ``key`` (the flight's identity: a hash of its normalised config and controller, plus the
occurrence number of a repeated config), ``job`` (its index in ``configs``), the config keys that
vary across the sweep as ``config.<dotted key>`` columns (numbers as float64, lists as JSON text),
the flight summary (:meth:`vdrone.Flight.summary`: ``controller``, ``end_reason``, ``duration``,
``controller_faults``, ``seed`` and ``whole.*``, ``after_transient.*``, ``battery.*`` metrics;
NaN for an empty window, whose ``samples`` is 0, and for one spanning less than 0.1 s),
``commit`` (the git commit the wheel was built from, ``vdrone._vdrone.GIT_COMMIT``) and
``version``.

Resuming: run the same sweep with the same ``parquet`` directory again; rows whose ``key`` is in
the table already are skipped (not flown, not yielded). Each part file is written under a hidden
temporary name and linked to its final name only when complete (:mod:`vdrone._files`), so an
interrupted sweep leaves a readable table of the chunks that finished. An empty ``parquet`` path,
or a part that is not a regular, readable Parquet file, is an :class:`~vdrone.InputError` naming
the table (before anything is flown).

Memory: the sweep keeps each config only as its differences from the first one (the varied
keys), the keys of the table and at most ``max_pending`` chunks of rows; flights keep no samples.
Pass ``configs`` as a generator so that the caller does not hold them all either. Peak RSS:
docs/SCALING.md.
"""

from __future__ import annotations

import hashlib
import json
import numbers
import os
import stat
import uuid
from collections.abc import Callable, Generator, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from pathlib import Path
from typing import Any

from . import _vdrone
from ._files import NewFiles, check_dir
from ._optional import require
from .config import Config
from .flight import (
    RECORD_MODES,
    Flight,
    _check_executor,
    _chunk_size,
    _jobs,
)

__all__ = ["PART_PREFIX", "read_keys", "sweep"]

#: Name prefix of the Parquet files of a sweep table.
PART_PREFIX = "part-"

# (job index, key, the config as its differences from the sweep's first config, controller)
_Job = tuple[int, str, dict[str, Any], str]

_MISSING = "\0missing"  # a key of the first config that this one does not have


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(value, Mapping):
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    out[prefix[:-1]] = value
    return out


def _column_value(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, numbers.Real):
        return float(v)
    return json.dumps(v, sort_keys=True)


def _sweep_chunk(raw: list[tuple[str, str, str | None]]) -> list[dict[str, Any]]:
    """Fly one chunk (an executor task, on all the cores of its worker) and return one summary
    row per flight (no arrays: a row is a few hundred bytes to send back)."""
    return [Flight(d).summary() for d in _vdrone.simulate_many(raw, None, None)]


def _parts(directory: Path) -> list[Path]:
    """The part files of the table ``directory``, each checked to be a regular file (a FIFO, a
    symlink or a directory named like a part is an :class:`~vdrone.InputError` naming the table:
    never opened, never waited on)."""
    parts = sorted(directory.glob(f"{PART_PREFIX}*.parquet"))
    for part in parts:
        mode = part.lstat().st_mode
        if not stat.S_ISREG(mode):
            raise _vdrone.InputError(
                f"`parquet` = {str(directory)!r}: {part.name} is not a regular file (a sweep "
                "table holds only the Parquet files a sweep wrote); move it away")
    return parts


def _read_part(directory: Path, part: Path, read: Callable[[Path], Any]) -> Any:
    """``read(part)``, with any failure of pyarrow one :class:`~vdrone.InputError` naming the
    table and the part."""
    try:
        return read(part)
    except (OSError, ValueError, KeyError) as e:  # ArrowInvalid is a ValueError
        raise _vdrone.InputError(
            f"`parquet` = {str(directory)!r}: {part.name} is not a readable part of a sweep "
            f"table ({type(e).__name__}: {e}); move it away or use a new directory") from None


def read_keys(parquet: str | os.PathLike[str]) -> set[str]:
    """The ``key`` of every row of the sweep table ``parquet`` (a directory; empty if missing).
    A part that is not a readable Parquet file with a ``key`` column is an
    :class:`~vdrone.InputError` naming the table."""
    path = _table_path(parquet)
    if not path.exists():
        return set()
    require("pyarrow", "sweep", "a Parquet sweep table")
    import pyarrow.parquet as pq

    keys: set[str] = set()
    for part in _parts(path):
        keys.update(_read_part(path, part, lambda p: pq.read_table(
            p, columns=["key"]).column("key").to_pylist()))
    return keys


def _table_path(parquet: Any) -> Path:
    """``parquet`` as a path: not empty (an empty path would be the working directory)."""
    if not isinstance(parquet, str | os.PathLike):
        raise TypeError(f"`parquet` must be a directory path, got {type(parquet).__name__}")
    text = os.fspath(parquet)
    if not isinstance(text, str) or text.strip() == "":
        raise _vdrone.InputError(
            f"`parquet` = {text!r}: an empty path (expected the directory of a sweep table)")
    return Path(text)


def _table_dir(parquet: str | os.PathLike[str]) -> Path:
    path = _table_path(parquet)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise _vdrone.InputError(
            f"`parquet` = {str(path)!r}: not a directory (a sweep table is a directory of "
            "Parquet files; give a new or an existing sweep directory)")
    if not path.exists():
        check_dir(path, "parquet")
        path.mkdir()
    return path


def _write_part(directory: Path, rows: list[dict[str, Any]], names: list[str]) -> Path:
    """Write ``rows`` as one new Parquet file of the table (hidden temp file, then linked to a new
    name: never replaces a file)."""
    require("pyarrow", "sweep", "a Parquet sweep table")
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows, schema=_schema(rows[0], names))
    final = directory / f"{PART_PREFIX}{uuid.uuid4().hex}.parquet"
    with NewFiles() as files:
        files.write_with(final, lambda f: pq.write_table(table, f), "parquet")
        files.commit()
    return final


def _schema(row: Mapping[str, Any], names: list[str]) -> Any:
    require("pyarrow", "sweep", "a Parquet sweep table")
    import pyarrow as pa

    def kind(name: str, v: Any) -> Any:
        if name == "seed":
            return pa.uint64()
        if name in ("job", "controller_faults") or name.endswith("samples"):
            return pa.int64()
        if isinstance(v, str):
            return pa.string()
        if isinstance(v, bool):
            return pa.bool_()
        return pa.float64()

    return pa.schema([(n, kind(n, row.get(n))) for n in names])


def _check_columns(directory: Path, names: list[str]) -> None:
    parts = _parts(directory)
    if not parts:
        return
    require("pyarrow", "sweep", "a Parquet sweep table")
    import pyarrow.parquet as pq

    have = _read_part(directory, parts[0], lambda p: pq.read_schema(p).names)
    if have != names:
        raise _vdrone.InputError(
            f"`parquet` = {str(directory)!r} holds a sweep with other columns "
            f"({len(have)} against {len(names)}; first difference: "
            f"{next((a, b) for a, b in zip([*have, None], [*names, None], strict=False) if a != b)}"
            "); use a new directory")


def _prepare_jobs(
    configs: Iterable[Any], controller: str, record: Any, record_hz: Any, columns: Any
) -> tuple[list[_Job], list[str], dict[str, Any], dict[str, Any]]:
    jobs: list[_Job] = []
    seen: dict[str, int] = {}
    base: dict[str, Any] | None = None
    base_tree: dict[str, Any] = {}
    varied: set[str] = set()
    for i, (cfg, name) in enumerate(_jobs(configs, controller, record, record_hz)):
        tree = cfg.to_dict()
        flat = _flatten(tree)
        if base is None:
            base, base_tree = flat, tree
        diff = {k: v for k, v in flat.items() if base.get(k, _MISSING) != v}
        diff.update({k: _MISSING for k in base.keys() - flat.keys()})
        if columns is None:
            varied.update(diff)
        digest = hashlib.sha256(
            (json.dumps(tree, sort_keys=True) + "\0" + name).encode()).hexdigest()[:20]
        n = seen.get(digest, 0)
        seen[digest] = n + 1
        # only the differences are kept: memory per job is that of the varied keys
        jobs.append((i, f"{digest}#{n}", diff, name))
    if columns is not None:
        if isinstance(columns, str) or not all(isinstance(c, str) for c in columns):
            raise TypeError("`columns` must be a list of dotted config keys")
        if base is not None:
            missing = [c for c in columns if c not in base]
            if missing:
                raise _vdrone.InputError(f"`columns`: no such config key {missing[0]!r}")
        keys = list(columns)
    else:
        keys = sorted(varied - {"seed"})
    return jobs, keys, base or {}, base_tree


def sweep(
    configs: Iterable[Any],
    *,
    controller: str = "vdo",
    record: str = "metrics",
    record_hz: int | None = None,
    parquet: str | os.PathLike[str] | None = None,
    executor: Executor | None = None,
    chunk_size: int | None = None,
    max_pending: int | None = None,
    columns: list[str] | None = None,
) -> Generator[dict[str, Any], None, None]:
    """Fly every config and yield one flat row per flight as the chunks finish (see the module
    doc for the row and the table).

    ``configs``: config-likes (flown with ``controller``) or ``(config, controller)`` pairs.
    ``record``: ``"metrics"`` (default: no sample kept) or ``"full"``. ``parquet``: a directory
    to write the table to and resume from. ``executor``: run the chunks there (default: in this
    process, one chunk at a time on all its cores). ``chunk_size``: flights per task (default
    64); ``max_pending``: chunks submitted and not yet collected (default 4; bounds memory).
    ``columns``: the config keys to write (default: those that vary across ``configs``).

    The generator does its work as it is iterated; ``list(sweep(...))`` runs the whole sweep.
    """
    if record not in RECORD_MODES:
        raise _vdrone.InputError(
            f"`record` = {record!r} (expected one of {', '.join(RECORD_MODES)})")
    if parquet is not None:
        _table_path(parquet)
    if executor is not None:
        _check_executor(executor)
    if max_pending is None:
        pending_max = 4
    elif isinstance(max_pending, bool) or not isinstance(max_pending, numbers.Integral):
        raise TypeError(f"`max_pending` must be an int, got {type(max_pending).__name__}")
    elif max_pending < 1:
        raise _vdrone.InputError(f"`max_pending` = {max_pending} (expected >= 1)")
    else:
        pending_max = int(max_pending)
    jobs, keys, base, base_tree = _prepare_jobs(configs, controller, record, record_hz, columns)
    size = _chunk_size(chunk_size, len(jobs))
    directory = _table_dir(parquet) if parquet is not None else None
    return _stream(jobs, keys, base, base_tree, size, pending_max, executor, directory)


def _config_json(base_tree: dict[str, Any], diff: Mapping[str, Any]) -> str:
    """The JSON text of the config that differs from ``base_tree`` by ``diff`` (dotted keys)."""
    c = Config(base_tree)
    for k, v in diff.items():
        if v == _MISSING:
            del c[k]
        else:
            c[k] = v
    return c.to_json()


def _row_names(keys: list[str], summary: Mapping[str, Any]) -> list[str]:
    return ["key", "job", *[f"config.{k}" for k in keys], *summary, "commit", "version"]


def _stream(
    jobs: list[_Job],
    keys: list[str],
    base: dict[str, Any],
    base_tree: dict[str, Any],
    size: int,
    pending_max: int,
    executor: Executor | None,
    directory: Path | None,
) -> Generator[dict[str, Any], None, None]:
    done = read_keys(directory) if directory is not None else set()
    todo = [j for j in jobs if j[1] not in done]
    chunks = [todo[i:i + size] for i in range(0, len(todo), size)]

    def rows_of(chunk: list[_Job], summaries: list[dict[str, Any]]) -> list[dict[str, Any]]:
        rows = []
        for (index, key, diff, _), s in zip(chunk, summaries, strict=True):
            row: dict[str, Any] = {"key": key, "job": index}
            for k in keys:
                v = diff.get(k, base.get(k))
                row[f"config.{k}"] = None if v == _MISSING else _column_value(v)
            row.update(s)
            row["commit"] = _vdrone.GIT_COMMIT
            row["version"] = _vdrone.__version__
            rows.append(row)
        if directory is not None and rows:
            names = _row_names(keys, summaries[0])
            _check_columns(directory, names)
            _write_part(directory, rows, names)
        return rows

    def raw(chunk: list[_Job]) -> list[tuple[str, str, str | None]]:
        return [(_config_json(base_tree, diff), name, None) for _, _, diff, name in chunk]

    if executor is None:
        for chunk in chunks:
            yield from rows_of(chunk, _sweep_chunk(raw(chunk)))
        return
    pending: dict[Future[list[dict[str, Any]]], list[_Job]] = {}
    it = iter(chunks)
    try:
        while True:
            while len(pending) < pending_max:
                todo_chunk: list[_Job] | None = next(it, None)
                if todo_chunk is None:
                    break
                pending[executor.submit(_sweep_chunk, raw(todo_chunk))] = todo_chunk
            if not pending:
                return
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                chunk = pending.pop(f)
                yield from rows_of(chunk, f.result())
    finally:
        for f in pending:
            f.cancel()
