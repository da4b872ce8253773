"""Simulation configuration: an editable, dict-like view of vd-sim's ``SimConfig``.

A :class:`Config` wraps a nested dict with exactly the sections of the TOML document
(``seed``, ``vehicle``, ``rotors``, ``electrical``, ``battery``, ``sensors``, ``controller``,
``scenario``, ``run``). Units are SI (temperatures in °C, battery capacity in A h), as documented
in the Rust crate ``vd-sim``. Values are checked by the Rust side when the config is used or
:meth:`Config.validate` is called; errors name the key path and value and are
:class:`vdrone.ConfigError` (a ``ValueError``), or :class:`vdrone.ConfigTypeError` (also a
``TypeError``) for a value of the wrong type.

A :class:`Config` pickles as its nested dict (``pickle``, ``multiprocessing``, ``copy``).
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Iterator, Mapping, MutableMapping
from pathlib import Path
from typing import Any

from . import _vdrone
from ._files import check_new, write_new
from ._vdrone import ConfigError, ConfigTypeError

__all__ = ["PRESETS", "Config", "preset", "resolve", "to_json"]

#: Names accepted by :func:`preset`.
PRESETS: tuple[str, ...] = ("paper", "realistic")


#: Deepest nesting of dicts and lists accepted in a config (the TOML document nests 4 deep).
MAX_DEPTH = 32


def _nested(value: Any, path: str, depth: int, seen: tuple[int, ...]) -> tuple[int, ...]:
    """Refuse a container nested deeper than :data:`MAX_DEPTH` or containing itself, naming the
    key path; returns the ids of the containers above ``value``'s children."""
    if depth > MAX_DEPTH:
        raise ConfigError(
            f"invalid config: `{path or '.'}` is nested deeper than {MAX_DEPTH} levels")
    if id(value) in seen:
        raise ConfigError(f"invalid config: `{path or '.'}` contains itself (a recursive config)")
    return (*seen, id(value))


def _check_values(value: Any, path: str, depth: int = 0, seen: tuple[int, ...] = ()) -> None:
    """Reject non-finite floats, non-string keys, and too deep or recursive nesting, naming the
    key path."""
    if isinstance(value, Mapping):
        inner = _nested(value, path, depth, seen)
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigTypeError(f"config key {k!r} at `{path or '.'}` must be a string")
            _check_values(v, f"{path}.{k}" if path else k, depth + 1, inner)
    elif isinstance(value, list | tuple):
        inner = _nested(value, path, depth, seen)
        for i, v in enumerate(value):
            _check_values(v, f"{path}[{i}]", depth + 1, inner)
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"invalid config: `{path}` = {value} (expected a finite number)")
    elif value is None or isinstance(value, bool | int | str):
        pass
    elif hasattr(value, "item") and hasattr(value, "dtype"):  # numpy scalar
        _check_values(value.item(), path, depth, seen)
    elif hasattr(value, "tolist"):  # numpy array
        _check_values(value.tolist(), path, depth, seen)
    else:
        raise ConfigTypeError(
            f"invalid config: `{path}` has unsupported type {type(value).__name__}"
        )


def _plain(value: Any, path: str = "", depth: int = 0, seen: tuple[int, ...] = ()) -> Any:
    """Nested plain-Python copy (numpy scalars/arrays become numbers/lists); too deep or recursive
    nesting is a :class:`ConfigError` naming the key path."""
    if isinstance(value, Mapping):
        inner = _nested(value, path, depth, seen)
        return {k: _plain(v, f"{path}.{k}" if path else str(k), depth + 1, inner)
                for k, v in value.items()}
    if isinstance(value, list | tuple):
        inner = _nested(value, path, depth, seen)
        return [_plain(v, f"{path}[{i}]", depth + 1, inner) for i, v in enumerate(value)]
    if hasattr(value, "tolist"):
        return _plain(value.tolist(), path, depth, seen)
    return value


class Config(MutableMapping[str, Any]):
    """An editable simulation config (nested dict), round-tripping to TOML.

    Item access works per section (``cfg["scenario"]["duration"] = 20.0``) or with dotted
    paths (``cfg["scenario.duration"] = 20.0``). Missing keys take the ``paper`` preset's values
    when the config is used; unknown keys and bad values raise :class:`vdrone.ConfigError` (a
    ``ValueError``) naming the key. Configs compare equal by content and pickle.
    """

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        """Wrap a nested dict (copied); ``None`` means the ``paper`` preset."""
        if data is None:
            data = json.loads(_vdrone.preset_json("paper"))
        if not isinstance(data, Mapping):
            raise TypeError(f"config must be a mapping, got {type(data).__name__}")
        self._data: dict[str, Any] = _plain(data)

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def preset(cls, name: str = "paper") -> Config:
        """The built-in preset ``name`` (``"paper"`` or ``"realistic"``), every key filled in."""
        if not isinstance(name, str):
            raise TypeError(f"preset name must be a string, got {type(name).__name__}")
        return cls(json.loads(_vdrone.preset_json(name)))

    @classmethod
    def from_toml(cls, text: str) -> Config:
        """Parse and validate a TOML document (missing keys take the ``paper`` values)."""
        if not isinstance(text, str):
            raise TypeError(f"TOML text must be a string, got {type(text).__name__}")
        return cls(json.loads(_vdrone.toml_to_json(text)))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Config:
        """Read, parse and validate a TOML file, by the one rule of ``vd-sim --config``: a
        regular file (a FIFO is never opened) of at most 1 MiB with at least one key (an empty
        file would fly the defaults), else :class:`vdrone.ConfigError` naming the file."""
        if not isinstance(path, str | os.PathLike):
            raise TypeError(f"`path` must be a path, got {type(path).__name__}")
        return cls.from_toml(_vdrone.read_config_file(os.fspath(path)))

    # --- conversion ---------------------------------------------------------------------------
    def to_json(self) -> str:
        """The config as JSON text (not validated)."""
        _check_values(self._data, "")
        return json.dumps(self._data, allow_nan=False)

    def to_toml(self) -> str:
        """Validate and return the config as a TOML document."""
        return _vdrone.json_to_toml(self.to_json())

    def save(self, path: str | os.PathLike[str]) -> None:
        """Validate and write the config as TOML to the new file ``path``.

        Never replaces anything: if ``path`` exists (a file, a symlink, a FIFO, a directory) or
        cannot name a new file (empty, no directory, too long a name) it is an
        :class:`~vdrone.InputError` naming it and nothing is written; the file appears complete
        or not at all (exclusive temporary file, then a link that never clobbers)."""
        check_new(path, "path")
        write_new(path, self.to_toml(), "path")

    def __reduce__(self) -> tuple[type[Config], tuple[dict[str, Any]]]:
        """Pickle as the nested dict (plain Python values only)."""
        return (Config, (self._data,))

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the nested dict."""
        return copy.deepcopy(self._data)

    def validate(self) -> Config:
        """Check every key and value (raises :class:`vdrone.ConfigError` /
        :class:`vdrone.ConfigTypeError` naming the key path); returns the normalised config (every
        key present)."""
        return Config(json.loads(_vdrone.normalize_json(self.to_json())))

    def copy(self) -> Config:
        """A deep copy."""
        return Config(self._data)

    def with_values(self, values: Mapping[str, Any]) -> Config:
        """A deep copy with every (dotted) key of ``values`` set, in order."""
        c = self.copy()
        c.update(values)
        return c

    # --- mapping protocol ---------------------------------------------------------------------
    def _walk(self, key: str, create: bool = False) -> tuple[dict[str, Any], str]:
        if not isinstance(key, str):
            raise TypeError(f"config keys are strings, got {type(key).__name__}")
        parts = key.split(".")
        node: Any = self._data
        for i, p in enumerate(parts[:-1]):
            if create and isinstance(node, dict) and p not in node:
                node[p] = {}
            nxt = node.get(p) if isinstance(node, dict) else None
            if not isinstance(nxt, dict):
                raise KeyError(".".join(parts[: i + 1]))
            node = nxt
        return node, parts[-1]

    def __getitem__(self, key: str) -> Any:
        node, last = self._walk(key)
        return node[last]

    def __setitem__(self, key: str, value: Any) -> None:
        node, last = self._walk(key, create=True)
        node[last] = _plain(value)

    def __delitem__(self, key: str) -> None:
        node, last = self._walk(key)
        del node[last]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Config):
            return self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        sc = self._data.get("scenario", {})
        return (
            f"Config(seed={self._data.get('seed')!r}, scenario={sc.get('kind')!r}, "
            f"duration={sc.get('duration')!r} s, sections={list(self._data)})"
        )


def preset(name: str = "paper") -> Config:
    """The built-in preset ``name`` (``"paper"`` or ``"realistic"``) as an editable
    :class:`Config`."""
    return Config.preset(name)


def resolve(config: Any) -> Config:
    """Turn a ``config`` argument into a :class:`Config`.

    ``None`` → the ``paper`` preset; a preset name; a path (``str`` or ``os.PathLike``) to a TOML
    file; a mapping (nested dict, missing keys take the ``paper`` values); or a :class:`Config`.
    The result is validated and normalised (every key present).
    """
    if config is None:
        return Config.preset("paper")
    if isinstance(config, Config):
        return config.validate()
    if isinstance(config, str):
        if config in PRESETS:
            return Config.preset(config)
        if os.path.isfile(config):
            return Config.from_file(config)
        raise ConfigError(
            f"`config` = {config!r}: neither a preset ({', '.join(PRESETS)}) nor a TOML file"
        )
    if isinstance(config, os.PathLike):
        p = Path(config)
        if not p.is_file():
            raise ConfigError(f"`config` = {str(p)!r}: no such TOML file")
        return Config.from_file(p)
    if isinstance(config, Mapping):
        return Config(config).validate()
    raise TypeError(
        "`config` must be None, a preset name, a TOML path, a dict or a Config, "
        f"got {type(config).__name__}"
    )


def to_json(config: Any) -> str:
    """JSON text of any ``config`` argument (see :func:`resolve`), validated: what the Rust
    constructors of :mod:`vdrone.components` are given."""
    return resolve(config).to_json()
