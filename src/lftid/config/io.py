"""Reading and writing configurations: TOML (tomllib, tomli-w) and JSON results.

:func:`load_config` reads a TOML file, a JSON file holding a resolved
configuration or a result (``result.json``, whose ``config`` is used), or a
mapping, and resolves it into a :class:`Config`; :func:`to_toml` writes
configuration data as TOML text that :func:`load_config` reads back to the
same data.
"""

from __future__ import annotations

import copy
import itertools
import json
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .build import build
from .errors import ConfigError, quote
from .experiment import Experiment
from .paths import set_path
from .resolve import resolve

__all__ = ["Config", "load_config", "parse_config", "to_toml"]


@dataclass(frozen=True)
class Config:
    """A validated configuration, not yet built into objects.

    Attributes
    ----------
    data : dict
        The resolved configuration (JSON-ready; model-dependent defaults
        are filled in by :meth:`build`).
    base_dir : Path
        Folder that relative paths were resolved against.
    source : Path or None
        The file it came from.
    """

    data: dict[str, Any]
    base_dir: Path
    source: Path | None

    @property
    def name(self) -> str:
        return self.data["name"]

    def section(self, name: str) -> dict[str, Any] | None:
        """A resolved top-level section, or None when absent."""
        return self.data.get(name)

    def build(self, *, need_outputs: bool = True) -> Experiment:
        """Build the model and the records, and check the options against them.

        Parameters
        ----------
        need_outputs : bool
            Require measured outputs in every record (``False`` for
            simulation).

        Raises
        ------
        ConfigError, DataError
        """
        return build(self.data, need_outputs)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A copy with values set at key paths (``{"estimate.guess.be": 20.0}``).

        ``record[*].seed`` sets the key in every record. The result is
        validated again; a sweep makes one such copy per run.
        """
        # The resolved data is itself a valid configuration, with the default
        # records written out, so `record[0].seed` exists for a case too.
        raw = copy.deepcopy(self.data)
        raw.pop("sweep", None)
        for path, value in overrides.items():
            set_path(raw, path, value, f"sweep.grid.{quote(path)}")
        return _make_config(raw, self.base_dir, self.source)

    def sweep_overrides(self) -> list[dict[str, Any]]:
        """The overrides of each run of the ``[sweep]`` grid, in order.

        Raises
        ------
        ConfigError
            When the configuration has no ``[sweep]`` table.
        """
        sw = self.data.get("sweep")
        if not sw:
            raise ConfigError("sweep", "the configuration has no [sweep] table.")
        keys = list(sw["grid"])
        values = [sw["grid"][k] for k in keys]
        combos = zip(*values, strict=True) if sw["mode"] == "zip" else itertools.product(*values)
        return [dict(zip(keys, c, strict=True)) for c in combos]

    def to_toml(self) -> str:
        """The resolved configuration as TOML text (``load_config`` reads it back)."""
        return to_toml(self.data)


def load_config(source: str | os.PathLike | Mapping[str, Any], *,
                base_dir: str | os.PathLike | None = None) -> Config:
    """Read and validate an experiment configuration.

    Parameters
    ----------
    source : path-like or mapping
        A TOML file; a JSON file holding a resolved configuration or a
        result (``result.json``, whose ``config`` is used); or the
        configuration as a mapping.
    base_dir : path-like, optional
        Folder that relative paths are resolved against. Default: the
        folder of the file (the working directory for a mapping).

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        For a missing or malformed file, or invalid content.
    """
    if isinstance(source, Mapping):
        return _make_config(dict(source), Path(base_dir or Path.cwd()).resolve(), None)
    path = Path(source)
    if not path.is_file():
        raise ConfigError("", f"{path}: no such configuration file.")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("", f"{path}: not a UTF-8 text file ({exc.reason} at byte "
                              f"{exc.start}).") from None
    except OSError as exc:
        raise ConfigError("", f"{path}: cannot read it: {exc}") from None
    base = Path(base_dir).resolve() if base_dir is not None else path.resolve().parent
    if path.suffix.lower() == ".json":
        return _make_config(_json_config(text, path), base, path.resolve())
    return parse_config(text, base_dir=base, source=path.resolve())


def _json_config(text: str, path: Path) -> dict[str, Any]:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError("", f"{path}: invalid JSON: {exc}") from None
    if isinstance(data, dict) and isinstance(data.get("config"), dict) \
            and str(data.get("schema", "")).startswith("lftid."):
        data = data["config"]
    if not isinstance(data, dict):
        raise ConfigError("", f"{path}: the JSON file does not hold a configuration table.")
    return data


def parse_config(text: str, *, base_dir: str | os.PathLike | None = None,
                 source: str | os.PathLike | None = None) -> Config:
    """Validate a configuration given as TOML text (see :func:`load_config`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = f"{source}: " if source else ""
        raise ConfigError("", f"{where}invalid TOML: {exc}") from None
    base = Path(base_dir or Path.cwd()).resolve()
    return _make_config(data, base, Path(source).resolve() if source else None)


def _make_config(raw: dict[str, Any], base_dir: Path, source: Path | None) -> Config:
    return Config(resolve(raw, base_dir, source), base_dir, source)


def to_toml(data: Mapping[str, Any]) -> str:
    """Write a configuration (nested tables, lists, scalars) as TOML text.

    ``None`` values of tables are left out (TOML has no null); numpy
    scalars are written as numbers. :func:`tomllib.loads` of the text gives
    back the same data.

    Raises
    ------
    TypeError
        For a value TOML cannot hold (None in a list, an object).
    """
    return tomli_w.dumps(_plain(data))


def _plain(v: Any) -> Any:
    """``v`` with the types tomli-w writes: no None in tables, numpy scalars as Python ones."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items() if x is not None}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, bool | int | float | str):
        return v
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML.")
