"""The Dask path: a real ``distributed.LocalCluster`` with worker processes on the loopback
interface runs 200 metrics-only flights, bit-identical to the local run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone

distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")


def _bits(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (np.float64(v).tobytes() if isinstance(v, float) else v) for k, v in row.items()}


def _configs(n: int) -> list[vdrone.Config]:
    out = []
    for i in range(n):
        c = vdrone.preset("paper")
        c["scenario.duration"] = 1.5
        c["scenario.transient"] = 0.5
        c["seed"] = i
        c["battery.soc0"] = 0.95 - 0.001 * (i % 50)
        out.append(c)
    return out


def test_localcluster_sweep_is_bit_identical_to_the_local_run(tmp_path: Path) -> None:
    configs = _configs(200)
    local = list(vdrone.sweep(configs))
    assert len(local) == 200
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, local_directory=str(tmp_path / "dask"),
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        # worker processes, not threads of this one
        pids = client.run(lambda: __import__("os").getpid())
        assert len(pids) == 2 and all(p != __import__("os").getpid() for p in pids.values())
        assert all(addr.startswith("tcp://127.0.0.1:") for addr in pids)
        remote = list(vdrone.sweep(configs, executor=client.get_executor(), chunk_size=20,
                                   parquet=tmp_path / "table"))
        flights = vdrone.simulate_many(configs[:10], record="metrics",
                                       executor=client.get_executor(), chunk_size=3)
    assert len(remote) == 200
    a = {r["key"]: _bits(r) for r in local}
    b = {r["key"]: _bits(r) for r in remote}
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == b[k], k
    # Flight objects through the executor are the local flights
    for f, g in zip(flights, vdrone.simulate_many(configs[:10], record="metrics"), strict=True):
        assert f.equals(g)
    import pyarrow.parquet as pq

    assert len(pq.read_table(tmp_path / "table")) == 200
