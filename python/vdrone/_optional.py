"""Optional dependencies: the core wheel needs numpy only, everything else is an extra.

:func:`require` imports a module of an extra, or raises an ``ImportError`` that names the extra
to install (``pip install "vdrone[plot]"``) instead of a bare ``No module named 'matplotlib'``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["require"]


def require(module: str, extra: str, needed_by: str) -> ModuleType:
    """Import ``module`` (a dependency of the extra ``extra``) for ``needed_by``, or raise an
    ``ImportError`` naming both and the command that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ImportError(
            f"{needed_by} needs the `{module.split('.')[0]}` package, which is not installed: "
            f'pip install "vdrone[{extra}]"'
        ) from e
