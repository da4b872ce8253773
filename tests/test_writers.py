"""Issue 26: the files the Python side writes keep the simulator's promises (docs/RELIABILITY.md
row 20): what exists is refused before any work, content goes to an exclusive temporary file and
is linked with no clobber, a report of several files is all written or none. Every test works in
pytest's ``tmp_path``."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vdrone
from vdrone._files import NewFiles, check_new, write_new
from vdrone.sweep import read_keys

X8 = Path(__file__).parent / "data" / "px4-octo-coaxial-01_07_59.px4log"


def _plant_everything(d: Path, name: str) -> dict[str, Path]:
    """One path per kind of thing that must never be written through or replaced, under names
    ``<kind>-<name>``; a file ``victim`` that the symlinks and the hard link point at."""
    victim = d / "victim"
    victim.write_text("precious")
    paths = {k: d / f"{k}-{name}" for k in ("file", "symlink", "dangling", "hardlink", "fifo",
                                          "dir")}
    paths["file"].write_text("old")
    paths["symlink"].symlink_to(victim)
    paths["dangling"].symlink_to(d / "nowhere")
    os.link(victim, paths["hardlink"])
    os.mkfifo(paths["fifo"])
    paths["dir"].mkdir()
    return paths


def _untouched(d: Path) -> None:
    assert (d / "victim").read_text() == "precious"
    assert not (d / "nowhere").exists()
    assert not [p for p in d.rglob("*") if p.name.endswith(".partial")]


def _no_partials(d: Path) -> None:
    assert not [p for p in d.rglob("*") if p.name.endswith(".partial")]


# --- the module ----------------------------------------------------------------------------------


def test_new_files_refuse_everything_that_exists(tmp_path: Path) -> None:
    for kind, p in _plant_everything(tmp_path, "x.txt").items():
        with pytest.raises(vdrone.InputError, match=r"`path`.*expected a path where nothing"):
            write_new(p, "new")
        assert kind != "file" or p.read_text() == "old"
    _untouched(tmp_path)
    for bad, what in (("", "empty path"), (f"{tmp_path}/sub/", "no file name"),
                      (f"{tmp_path}/.", "no file name")):
        with pytest.raises(vdrone.InputError, match=what):
            write_new(bad, "new")
    with pytest.raises(FileNotFoundError, match=r"`path`.*does not exist"):
        write_new(tmp_path / "missing" / "x.txt", "new")
    with pytest.raises(vdrone.InputError, match="longer than the file system allows"):
        write_new(tmp_path / ("n" * 300), "new")
    # a legal name whose `.<name>.<random>.partial` would not fit: the temporary name is cut
    long = tmp_path / ("l" * 250)
    write_new(long, "fits")
    assert long.read_text() == "fits"
    _no_partials(tmp_path)


def test_a_name_taken_while_writing_is_left_alone_and_nothing_is_written(tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    victim.write_text("precious")
    with NewFiles() as files:
        files.write_text(tmp_path / "a.md", "a")
        files.write_text(tmp_path / "sub" / "b.json", "b")
        (tmp_path / "sub" / "b.json").symlink_to(victim)  # planted after the check
        with pytest.raises(FileExistsError, match="appeared at the path"):
            files.commit()
    assert not (tmp_path / "a.md").exists()  # all or none
    assert (tmp_path / "sub" / "b.json").is_symlink() and victim.read_text() == "precious"
    _no_partials(tmp_path)
    with NewFiles() as files:  # left without a commit: nothing, and no directory it created
        files.write_text(tmp_path / "new" / "deeper" / "c.md", "c")
    assert not (tmp_path / "new").exists()


# --- Config.save ---------------------------------------------------------------------------------


def test_config_save_never_writes_through_or_replaces(tmp_path: Path) -> None:
    cfg = vdrone.preset("paper")
    for _kind, p in _plant_everything(tmp_path, "c.toml").items():
        with pytest.raises(vdrone.InputError, match="`path`"):
            cfg.save(p)  # before: wrote through the symlink and the hard link, replaced `old`
    _untouched(tmp_path)
    assert (tmp_path / "file-c.toml").read_text() == "old"
    cfg.save(tmp_path / "new.toml")
    assert vdrone.Config.from_file(tmp_path / "new.toml") == cfg
    assert oct((tmp_path / "new.toml").stat().st_mode & 0o444) == oct(0o444)  # not 0600
    _no_partials(tmp_path)


# --- python -m vdrone paper --out ----------------------------------------------------------------


def test_paper_out_refuses_existing_report_files_before_flying(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from vdrone.__main__ import main

    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (out / "table.json").symlink_to(victim)
    args = ["paper", "--out", str(out), "--duration", "0.5", "--controllers", "vdo",
            "--no-progress"]
    assert main(args) == 2
    err = capsys.readouterr()
    assert "--out" in err.err and "symlink" in err.err
    assert err.out == ""  # refused before flying: no table printed
    assert victim.read_text() == "precious" and sorted(p.name for p in out.iterdir()) == [
        "table.json"]
    (out / "table.json").unlink()
    (out / "battery.png").write_bytes(b"old")
    assert main(args) == 2
    assert (out / "battery.png").read_bytes() == b"old"
    (out / "battery.png").unlink()
    assert main(args) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["table.md", "table.json", "fig5_vdo_trajectory_3d.png",
                            "fig6_tracking.png", "battery.png", "lift_loss.png"])
    _no_partials(tmp_path)
    assert main(args) == 2  # a second run into the same directory replaces nothing
    file = tmp_path / "a-file"
    file.write_text("x")
    assert main(["paper", "--out", str(file), "--duration", "0.5", "--no-progress"]) == 2
    assert file.read_text() == "x"


# --- python -m vdrone replay --out ---------------------------------------------------------------


@pytest.fixture
def x8_copy(tmp_path: Path) -> Path:
    log = tmp_path / "x8.px4log"
    shutil.copy(X8, log)
    return log


def test_replay_report_refuses_existing_files_before_reading_the_log(
        tmp_path: Path, x8_copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from vdrone.__main__ import main

    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim"
    victim.write_text("precious")
    for name, plant in (("report.md", lambda p: p.write_text("old report")),
                        ("report.md", lambda p: os.link(victim, p)),
                        ("report.md", lambda p: p.symlink_to(victim)),
                        ("report.mcap", lambda p: p.write_bytes(b"old log")),
                        ("figures/thrust.png", lambda p: p.symlink_to(victim))):
        target = out / name
        target.parent.mkdir(exist_ok=True)
        plant(target)
        before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
        # before: report.md overwritten in place, written through the link, --mcap replaced
        assert main(["replay", str(x8_copy), "--out", str(out), "--mcap", "--no-progress"]) == 2
        assert name in capsys.readouterr().err
        assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
        assert victim.read_text() == "precious"
        target.unlink()
    _no_partials(tmp_path)


def test_replay_report_is_all_or_nothing_when_a_name_is_taken_meanwhile(
        tmp_path: Path, x8_copy: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from vdrone import realflight

    # the files, not the reader, are under test: a synthetic hover stands in for the log
    monkeypatch.setattr(realflight, "read_log", lambda _path, **_kw: _hover_log())
    out = tmp_path / "out"
    victim = tmp_path / "victim"
    victim.write_text("precious")

    def plant(step: str) -> None:
        if step.startswith("figures"):  # after the check, while the report is being staged
            out.mkdir(exist_ok=True)
            (out / "report.md").symlink_to(victim)

    with pytest.raises((FileExistsError, vdrone.InputError), match=r"report\.md"):
        realflight.write_report(x8_copy, out, mcap=True, progress=plant)
    assert victim.read_text() == "precious"
    # the planted link only: the figures, the TOML, the MCAP staged before it are gone
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == ["report.md"]
    _no_partials(tmp_path)
    (out / "report.md").unlink()
    realflight.write_report(x8_copy, out, mcap=True)
    assert {p.name for p in out.rglob("*")} >= {"report.md", "report.mcap", "figures",
                                                "thrust.png", "report.json"}
    _no_partials(tmp_path)


def _hover_log() -> Any:
    """60 s of hover at constant attitude with a sagging pack (as tests/test_logs.py's)."""
    from vdrone.logs import FlightLog

    n, dt = 6000, 0.01
    t = np.arange(n) * dt
    eps = 1.0 - 0.06 * t / t[-1]
    z = np.zeros((n, 3))
    pos = np.tile([0.0, 0.0, -5.0], (n, 1))
    pos[:100, 2] = 0.0
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return FlightLog(path="synthetic.ulg", format="synthetic", t=t, attitude=q,
                     body_rate=z.copy(), specific_force=np.tile([0.0, 0.0, -9.81], (n, 1)),
                     velocity=z.copy(), position=pos, thrust_command=0.4 / eps,
                     battery_voltage=24.0 * np.sqrt(eps), battery_current=np.full(n, 20.0))


# --- vdrone.logs.to_mcap -------------------------------------------------------------------------


def _tiny_log() -> Any:
    from vdrone.logs import FlightLog

    n = 50
    t = np.arange(n) * 0.02
    z = np.zeros((n, 3))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return FlightLog(path="tiny", format="synthetic", t=t, attitude=q, body_rate=z.copy(),
                     specific_force=z.copy(), velocity=z.copy(), position=z.copy(),
                     thrust_command=np.full(n, 0.5))


def test_to_mcap_checks_its_arguments_before_writing(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from vdrone import logs

    log = _tiny_log()
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    # before: temporary files in the parent of the working directory, then FileNotFoundError
    with pytest.raises(vdrone.InputError, match="`path` = ''"):
        logs.to_mcap(log, "")
    assert sorted(os.listdir(tmp_path)) == ["work"] and os.listdir(work) == []
    with pytest.raises(TypeError, match="`estimates`"):  # before: AttributeError
        logs.to_mcap(log, work / "a.mcap", estimates=5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`log`"):
        logs.to_mcap("not a log", work / "a.mcap")  # type: ignore[arg-type]
    for kind, p in _plant_everything(work, "l.mcap").items():
        with pytest.raises(vdrone.InputError, match="`path`"):
            logs.to_mcap(log, p)
        assert kind != "file" or p.read_text() == "old"  # before: replaced
    _untouched(work)
    logs.to_mcap(log, work / "ok.mcap")
    assert len(vdrone.read_mcap(work / "ok.mcap")) == 50
    assert not [n for n in os.listdir(work) if n.startswith(".")]


# --- simulate(mcap=...) --------------------------------------------------------------------------


def test_an_unwritable_log_path_is_refused_before_the_flight(tmp_path: Path) -> None:
    for bad, cls in ((f"{tmp_path}/newdir/", vdrone.InputError),
                     (str(tmp_path / ("n" * 300 + ".mcap")), vdrone.InputError),
                     (str(tmp_path / "missing" / "f.mcap"), FileNotFoundError)):
        with pytest.raises(cls, match="`mcap`"):
            # 10⁵ s of flight: refused at once, or this test would take hours
            vdrone.simulate(duration=1e5, mcap=bad, record="metrics")
    assert os.listdir(tmp_path) == []


# --- sweep(parquet=...) --------------------------------------------------------------------------


def test_sweep_tables_empty_paths_and_foreign_parts_are_errors_naming_the_table(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pyarrow")
    monkeypatch.chdir(tmp_path)
    cfgs = [vdrone.preset("paper").with_values({"scenario.duration": 0.2})]
    with pytest.raises(vdrone.InputError, match="`parquet` = ''"):
        vdrone.sweep(cfgs, parquet="")  # before: part files in the working directory
    assert os.listdir(tmp_path) == []
    table = tmp_path / "table"
    rows = list(vdrone.sweep(cfgs, parquet=table))
    assert len(rows) == 1
    corrupt = table / "part-corrupt.parquet"
    corrupt.write_bytes(b"PAR1 not really")
    with pytest.raises(vdrone.InputError, match=r"`parquet` = .*table.*part-corrupt\.parquet"):
        list(vdrone.sweep(cfgs, parquet=table))  # before: pyarrow's ArrowInvalid
    corrupt.unlink()
    fifo = table / "part-fifo.parquet"
    os.mkfifo(fifo)
    with pytest.raises(vdrone.InputError, match=r"part-fifo\.parquet is not a regular file"):
        read_keys(table)  # before: blocked on the FIFO
    fifo.unlink()
    (table / "part-dangling.parquet").symlink_to(tmp_path / "nowhere")
    with pytest.raises(vdrone.InputError, match="not a regular file"):
        list(vdrone.sweep(cfgs, parquet=table))  # before: FileNotFoundError
    _no_partials(tmp_path)


def test_check_new_names_the_argument(tmp_path: Path) -> None:
    (tmp_path / "x").write_text("")
    with pytest.raises(vdrone.InputError, match="`--out`"):
        check_new(tmp_path / "x", "--out")
