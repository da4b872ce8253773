"""Loads a file of ``scripts/`` as a module, for the tests of ``tests/scripts/``."""

from __future__ import annotations

import importlib.util
import pathlib
import types

SCRIPTS = pathlib.Path(__file__).resolve().parents[2] / "scripts"


def load(name: str) -> types.ModuleType:
    """``scripts/<name>.py``, executed as the module ``name``."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
