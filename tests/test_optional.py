"""The core wheel needs numpy only: a missing extra is an ImportError naming the extra."""

from __future__ import annotations

import importlib
import sys

import pytest

from vdrone._optional import require


def test_require_returns_the_module() -> None:
    assert require("json", "none", "this test").dumps([1]) == "[1]"


def test_a_missing_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    # a `None` entry in sys.modules makes `import matplotlib` raise ImportError
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.delitem(sys.modules, "vdrone.plot", raising=False)
    with pytest.raises(ImportError, match=r'vdrone\.plot needs the `matplotlib` package.*'
                                          r'pip install "vdrone\[plot\]"'):
        importlib.import_module("vdrone.plot")
    monkeypatch.undo()
    # and with matplotlib back, the module imports again
    sys.modules.pop("vdrone.plot", None)
    assert hasattr(importlib.import_module("vdrone.plot"), "tracking")


def test_read_mcap_without_the_mcap_extra_names_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import vdrone

    monkeypatch.setitem(sys.modules, "mcap", None)
    with pytest.raises(ImportError, match=r'vdrone\.read_mcap needs the `mcap` package'):
        vdrone.read_mcap("missing.mcap")
