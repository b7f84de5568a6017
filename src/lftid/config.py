"""Experiment configuration: one TOML file describes a model, its data and the estimation.

:func:`load_config` reads and validates a file into a :class:`Config`;
:meth:`Config.build` turns it into an :class:`Experiment` (the model, the
records and the keyword arguments of :func:`lftid.estimate` and
:func:`lftid.simulate`). Every problem is a :class:`ConfigError` naming the
key path (``record[0].file``) and what is wrong; problems inside data files
are :class:`~lftid.io.data.DataError`. The *resolved* configuration
(:attr:`Experiment.config`: defaults filled in, paths absolute) is saved
with every result; loading it again (from ``config.toml`` or
``result.json``) repeats the run exactly.

The sections, in brief (``docs/cli.md`` has the full list of keys)::

    name = "my experiment"          # optional; default: the file name

    [model]                         # one of three kinds:
    benchmark = "cubic_damper"      #   a built-in model, with `options = {...}`
    # file = "plant.npz"            #   an LFT: [model.matrices], [model.parameters],
    #                               #   [model.nonlinearity] (inline or from `file`)
    # [model.statespace]            #   a state-space model: rhs, outputs, ...

    [[record]]                      # one table per maneuver; one of:
    file = "run1.csv"               #   a data file, `inputs`/`outputs` map channels
    # benchmark = "cubic_damper"    #   the built-in simulated record (noise, seed)
    # signals = {F = "2*sin(t)"}    #   inputs as formulas of t, outputs simulated

    [estimate]                      # arguments of lftid.estimate
    [simulate]                      # arguments of lftid.simulate
    [sweep]                         # a grid of runs: grid = {"estimate.guess.be" = [...]}
    [identifiability]               # lftid identifiability
    [flutter]                       # lftid flutter

Index conventions: matrix elements and data columns count from 0, as in
numpy (the paper's ``A(22, 8)`` is ``element = [21, 7]``).
"""

from __future__ import annotations

import copy
import functools
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .estimation.options import DEFAULTS
from .io.data import FORMATS, DataError, format_of, load_record, read_channels
from .models.base import Model
from .names import suggest
from .record import INTERPOLATIONS, Record

__all__ = [
    "BENCHMARKS",
    "CONFIG_VERSION",
    "NONLINEAR_ELEMENTS",
    "Config",
    "ConfigError",
    "Experiment",
    "load_config",
    "parse_config",
    "to_toml",
]

#: Version of the configuration format written into resolved configurations.
CONFIG_VERSION = 1

_TOP = ("config_version", "name", "description", "source", "model", "record", "estimate",
        "simulate", "sweep", "identifiability", "flutter")
_BLOCKS = ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22")
_SIM_METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA", "RK4", "fixed")


class ConfigError(ValueError):
    """An invalid experiment configuration.

    Attributes
    ----------
    key : str
        The key path at fault, e.g. ``record[0].file`` (empty for the file
        as a whole).
    problem : str
        What is wrong, in words.
    """

    def __init__(self, key: str, problem: str):
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}" if key else problem)


# ---------------------------------------------------------------------------------------
# reading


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
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError("", f"{path}: invalid JSON: {exc}") from None
        if isinstance(data, dict) and isinstance(data.get("config"), dict) \
                and str(data.get("schema", "")).startswith("lftid."):
            data = data["config"]
        if not isinstance(data, dict):
            raise ConfigError("", f"{path}: the JSON file does not hold a configuration table.")
        return _make_config(data, base, path.resolve())
    return parse_config(text, base_dir=base, source=path.resolve())


def parse_config(text: str, *, base_dir: str | os.PathLike | None = None,
                 source: str | os.PathLike | None = None) -> Config:
    """Validate a configuration given as TOML text (see :func:`load_config`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = f"{source}: " if source else ""
        raise ConfigError("", f"{where}invalid TOML: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError("", f"invalid TOML: {exc}") from None
    base = Path(base_dir or Path.cwd()).resolve()
    return _make_config(data, base, Path(source).resolve() if source else None)


def _make_config(raw: dict[str, Any], base_dir: Path, source: Path | None) -> Config:
    return Config(_resolve(raw, base_dir, source), base_dir, source)


# ---------------------------------------------------------------------------------------
# the objects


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
        return _build(self.data, need_outputs)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A copy with values set at key paths (``{"estimate.guess.be": 20.0}``).

        ``record[*].seed`` sets the key in every record. The result is
        validated again; a sweep makes one such copy per run.
        """
        # The resolved data is itself a valid configuration, with the default
        # records written out, so `record[0].seed` exists for a benchmark too.
        raw = copy.deepcopy(self.data)
        raw.pop("sweep", None)
        for path, value in overrides.items():
            _set_path(raw, path, value, f"sweep.grid.{_quote(path)}")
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


@dataclass(frozen=True)
class Experiment:
    """A built configuration: everything :func:`lftid.estimate` needs.

    Attributes
    ----------
    config : dict
        The fully resolved configuration (save it with the result).
    model : Model
    records : tuple of Record
    estimate_options : dict
        Keyword arguments of :func:`lftid.estimate` (``guess``, ``free``,
        ``x0``, ``estimate_x0``, ``method``, ...).
    simulate_options : dict
        ``params``, ``x0`` (one per record), ``method``, ``refine``,
        ``noise``, ``seed``.
    """

    config: dict[str, Any]
    model: Model
    records: tuple[Record, ...]
    estimate_options: dict[str, Any]
    simulate_options: dict[str, Any]

    def estimate(self, callback: Callable | None = None) -> Any:
        """Run :func:`lftid.estimate` with the configured options.

        Raises
        ------
        ConfigError
            When :func:`lftid.estimate` rejects an option.
        """
        from .estimation import estimate

        try:
            options = _aid_objects(self.estimate_options)
            return estimate(self.model, list(self.records), callback=callback, **options)
        except (TypeError, ValueError) as exc:
            raise ConfigError("estimate", str(exc)) from None

    def simulate(self) -> list[Any]:
        """Simulate every record with the ``[simulate]`` options; one Simulation each."""
        from .simulate import simulate

        opts = self.simulate_options
        _check_complete(opts["params"], self.model.parameter_names, "simulate.params", True)
        out = []
        for r, rec in enumerate(self.records):
            try:
                out.append(simulate(self.model, opts["params"], opts["x0"][r], rec,
                                    method=opts["method"], refine=opts["refine"]))
            except (TypeError, ValueError) as exc:
                raise ConfigError("simulate", f"record {r}: {exc}") from None
        return out

    def simulated_records(self, simulations: Sequence[Any]) -> list[Record | None]:
        """The simulations as records, with the ``[simulate]`` noise added.

        Record ``r`` draws its noise from the seed ``[seed, r]``, so records
        get independent noise and the same configuration gives the same
        data. A failed simulation gives None.
        """
        opts = self.simulate_options
        noise = _noise_vector(opts["noise"], self.model, "simulate.noise")
        out: list[Record | None] = []
        for r, sim in enumerate(simulations):
            out.append(sim.to_record(noise=noise if np.any(noise) else None,
                                     rng=np.random.default_rng([opts["seed"], r]))
                       if sim.success else None)
        return out


# ---------------------------------------------------------------------------------------
# benchmarks


def _cubic_damper_model(options: Mapping[str, Any]) -> Model:
    from .cases.cubic_damper import cubic_damper

    return cubic_damper(c=options["c"], estimate_damping=options["estimate_damping"])


def _hfb320_model(options: Mapping[str, Any]) -> Model:
    from .cases.hfb320 import hfb320_model

    return hfb320_model()


def _cubic_damper_defaults(options: Mapping[str, Any]) -> tuple[dict, dict]:
    from .cases.cubic_damper import CUBIC_DAMPER_GUESS, CUBIC_DAMPER_X0

    guess = dict(CUBIC_DAMPER_GUESS)
    if options.get("estimate_damping"):
        guess["c"] = options["c"]
    return guess, dict(CUBIC_DAMPER_X0)


def _hfb320_defaults(options: Mapping[str, Any]) -> tuple[dict, dict]:
    from .cases.hfb320 import HFB320_START, HFB320_X0

    return dict(HFB320_START), dict(HFB320_X0)


def _hfb320_record(key: str) -> dict[str, Any]:
    from .cases.hfb320 import hfb320_data_path

    try:
        path = hfb320_data_path()
    except FileNotFoundError as exc:
        raise ConfigError(key, str(exc)) from None
    units = {"t": "s", "de": "rad", "Fe": "N", "V": "m/s", "alpha": "rad", "theta": "rad",
             "q": "rad/s", "qdot": "rad/s^2", "ax": "m/s^2", "az": "m/s^2"}
    return {"file": str(path.resolve()), "format": "table", "time": 0,
            "inputs": {"de": 1, "Fe": 3},
            "outputs": {"V": 4, "alpha": 5, "theta": 6, "q": 7, "qdot": 8, "ax": 9, "az": 10},
            "units": units, "name": "HFB-320 flight test", "interpolation": "linear",
            "missing": "error"}


#: Built-in models: name -> builder, options with defaults, default guesses and
#: initial state, and the default record when ``[[record]]`` is absent.
BENCHMARKS: dict[str, dict[str, Any]] = {
    "cubic_damper": {
        "build": _cubic_damper_model,
        "options": {"c": 0.2, "estimate_damping": False},
        "defaults": _cubic_damper_defaults,
        "record": lambda key: {"benchmark": "cubic_damper", "noise": 0.002, "seed": 1},
    },
    "hfb320": {
        "build": _hfb320_model,
        "options": {},
        "defaults": _hfb320_defaults,
        "record": _hfb320_record,
    },
}

#: Nonlinear element types of ``[model.nonlinearity]``, with the number of
#: parameters of one channel (None: given by other keys).
NONLINEAR_ELEMENTS: dict[str, int | None] = {
    "linear": 1, "cubic": 1, "odd_power": 1, "polynomial": None, "smooth_saturation": 2,
    "coulomb_viscous": 2, "freeplay": 2, "sympy": None, "sympy_map": None,
}


# ---------------------------------------------------------------------------------------
# resolution: structure, types, defaults, paths


def _resolve(raw: Any, base: Path, source: Path | None) -> dict[str, Any]:
    top = _table(raw, "", _TOP)
    version = top.get("config_version", CONFIG_VERSION)
    if _int(version, "config_version", lo=1) > CONFIG_VERSION:
        raise ConfigError("config_version", f"version {version} is newer than this lftid "
                                            f"understands ({CONFIG_VERSION}).")
    out: dict[str, Any] = {"config_version": CONFIG_VERSION}
    default_name = source.stem if source is not None and source.suffix == ".toml" else "experiment"
    out["name"] = _str(top.get("name", default_name), "name")
    if "description" in top:
        out["description"] = _str(top["description"], "description")
    if source is not None:
        out["source"] = str(source)
    elif "source" in top:
        out["source"] = _str(top["source"], "source")
    if "model" in top:
        model = _resolve_model(top["model"], base)
        out["model"] = model
        out["record"] = _resolve_records(top.get("record"), model, base)
        out["estimate"] = _resolve_estimate(top.get("estimate", {}), len(out["record"]))
        out["simulate"] = _resolve_simulate(top.get("simulate", {}))
    elif "flutter" not in top:
        # Only a flutter analysis stands without a model to identify.
        raise ConfigError("model", "the configuration has no [model] table.")
    else:
        for k in ("record", "estimate", "simulate", "sweep", "identifiability"):
            if k in top:
                raise ConfigError(k, "needs a [model] table.")
    if "sweep" in top:
        out["sweep"] = _resolve_sweep(top["sweep"])
    if "identifiability" in top:
        out["identifiability"] = _resolve_identifiability(top["identifiability"])
    if "flutter" in top:
        out["flutter"] = _resolve_flutter(top["flutter"], base)
    return out


# -- model --------------------------------------------------------------------------------

_MODEL_KEYS = ("kind", "benchmark", "options", "name", "file", "matrices", "parameters",
               "nonlinearity", "states", "inputs", "outputs", "constants", "theta", "statespace")


def _resolve_model(raw: Any, base: Path) -> dict[str, Any]:
    m = _table(raw, "model", _MODEL_KEYS)
    kind = m.get("kind")
    if kind is None:
        if "benchmark" in m:
            kind = "benchmark"
        elif "statespace" in m:
            kind = "statespace"
        elif "matrices" in m or "file" in m:
            kind = "lft"
        else:
            raise ConfigError("model", "say which model: `benchmark = \"name\"` (one of "
                                       f"{sorted(BENCHMARKS)}), a [model.statespace] table, "
                                       "or LFT [model.matrices] (inline or from `file`).")
    kind = _str(kind, "model.kind", choices=("benchmark", "lft", "statespace"))
    allowed = {"benchmark": ("kind", "benchmark", "options", "name"),
               "statespace": ("kind", "statespace", "name"),
               "lft": ("kind", "name", "file", "matrices", "parameters", "nonlinearity",
                       "states", "inputs", "outputs", "constants", "theta")}[kind]
    for k in m:
        if k not in allowed:
            raise ConfigError(f"model.{k}", f"not a key of a {kind} model (its keys are "
                                            f"{list(allowed)}).")
    if kind == "benchmark":
        name = _str(m.get("benchmark"), "model.benchmark", choices=tuple(BENCHMARKS))
        spec = BENCHMARKS[name]
        given = _table(m.get("options", {}), "model.options", tuple(spec["options"]))
        options = {}
        for k, default in spec["options"].items():
            v = given.get(k, default)
            key = f"model.options.{k}"
            options[k] = _bool(v, key) if isinstance(default, bool) else _float(v, key)
        out = {"kind": "benchmark", "benchmark": name, "options": options}
        if "name" in m:
            out["name"] = _str(m["name"], "model.name")
        return out
    if kind == "statespace":
        return {"kind": "statespace", **_resolve_statespace(m.get("statespace"), m)}
    return _resolve_lft(m, base)


def _resolve_statespace(raw: Any, m: Mapping) -> dict[str, Any]:
    key = "model.statespace"
    s = _table(raw, key, ("rhs", "outputs", "states", "inputs", "parameters", "constants",
                          "definitions", "time", "name"))
    for req in ("rhs", "outputs"):
        if req not in s:
            raise ConfigError(f"{key}.{req}", "is required.")
    out: dict[str, Any] = {
        "rhs": _expr_map(s["rhs"], f"{key}.rhs", nonempty=True),
        "outputs": _expr_map(s["outputs"], f"{key}.outputs", nonempty=True),
        "inputs": _names(s.get("inputs", []), f"{key}.inputs"),
        "parameters": _names(s.get("parameters", []), f"{key}.parameters"),
        "constants": _number_map(s.get("constants", {}), f"{key}.constants"),
        "definitions": _expr_map(s.get("definitions", {}), f"{key}.definitions"),
        "time": _str(s.get("time", "t"), f"{key}.time"),
    }
    if "states" in s:
        out["states"] = _names(s["states"], f"{key}.states")
    name = s.get("name", m.get("name"))
    if name is not None:
        out["name"] = _str(name, f"{key}.name")
    return out


def _resolve_lft(m: Mapping, base: Path) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": "lft"}
    if "file" in m:
        out["file"] = _path(m["file"], "model.file", base)
        try:
            fmt = format_of(out["file"])
        except DataError as exc:
            raise ConfigError("model.file", str(exc)) from None
        if fmt not in ("npz", "mat", "hdf5"):
            raise ConfigError("model.file", f"matrices are read from .npz, .mat or HDF5 "
                                            f"files, not {fmt}.")
    mats = m.get("matrices")
    if mats is None:
        if "file" not in m:
            raise ConfigError("model.matrices", "is required (or give `file` holding arrays "
                                                "named A, B1, ..., D22).")
        out["matrices"] = {}
    else:
        mt = _table(mats, "model.matrices", _BLOCKS)
        if "A" not in mt and "file" not in m:
            raise ConfigError("model.matrices.A", "is required.")
        out["matrices"] = {k: _matrix_source(v, f"model.matrices.{k}", "file" in out)
                           for k, v in mt.items()}
    params = _table(m.get("parameters", {}), "model.parameters", None)
    out["parameters"] = {}
    for name, entries in params.items():
        key = f"model.parameters.{_quote(name)}"
        _identifier(name, key)
        if isinstance(entries, Mapping):
            entries = [entries]
        if not isinstance(entries, list) or not entries:
            raise ConfigError(key, "must be a table {matrix = \"A\", element = [i, j]} or "
                                   "{matrix = \"A\", term = ...}, or a list of them.")
        res = []
        for i, e in enumerate(entries):
            ek = f"{key}[{i}]" if len(entries) > 1 else key
            t = _table(e, ek, ("matrix", "element", "scale", "term"))
            blk = _str(t.get("matrix"), f"{ek}.matrix", choices=_BLOCKS)
            if ("element" in t) == ("term" in t):
                raise ConfigError(ek, "give exactly one of `element = [row, col]` (counted "
                                      "from 0) and `term` (the matrix M_i of M0 + th M_i).")
            r: dict[str, Any] = {"matrix": blk}
            if "element" in t:
                el = t["element"]
                if not (isinstance(el, list) and len(el) == 2):
                    raise ConfigError(f"{ek}.element", f"must be [row, col], got {el!r}.")
                r["element"] = [_int(v, f"{ek}.element", lo=0) for v in el]
                r["scale"] = _float(t.get("scale", 1.0), f"{ek}.scale")
            else:
                if "scale" in t:
                    raise ConfigError(f"{ek}.scale", "applies to `element` only.")
                r["term"] = _matrix_source(t["term"], f"{ek}.term", "file" in out,
                                           symbolic=False)
            res.append(r)
        out["parameters"][name] = res
    if "nonlinearity" in m:
        out["nonlinearity"] = _resolve_nonlinearity(m["nonlinearity"])
    for k in ("states", "inputs", "outputs", "theta"):
        if k in m:
            out[k] = _names(m[k], f"model.{k}")
    out["constants"] = _number_map(m.get("constants", {}), "model.constants")
    if "name" in m:
        out["name"] = _str(m["name"], "model.name")
    return out


def _matrix_source(v: Any, key: str, has_file: bool, symbolic: bool = True) -> Any:
    if isinstance(v, str):
        if not has_file:
            raise ConfigError(key, f"names the array {v!r}, but the model has no `file`.")
        return v
    if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
        raise ConfigError(key, "must be the name of an array in `file`, or a list of rows "
                               "such as [[0, 1], [-4, -0.2]].")
    widths = {len(r) for r in v}
    if len(widths) != 1 or 0 in widths:
        raise ConfigError(key, f"rows have unequal or zero lengths {sorted(widths)}.")
    rows = []
    for i, r in enumerate(v):
        row = []
        for j, e in enumerate(r):
            if isinstance(e, bool) or not isinstance(e, (int, float, str)):
                raise ConfigError(f"{key}[{i}][{j}]", f"must be a number"
                                  f"{' or an expression' if symbolic else ''}, got {e!r}.")
            if isinstance(e, str) and not symbolic:
                raise ConfigError(f"{key}[{i}][{j}]", f"must be a number, got {e!r}.")
            if isinstance(e, float) and not math.isfinite(e):
                raise ConfigError(f"{key}[{i}][{j}]", f"must be finite, got {e!r}.")
            row.append(e)
        rows.append(row)
    return rows


_NL_KEYS = ("element", "parameters", "channels", "powers", "n", "width", "expr", "p", "exprs")


def _resolve_nonlinearity(raw: Any) -> list[dict[str, Any]]:
    items = [raw] if isinstance(raw, Mapping) else raw
    if not isinstance(items, list) or not items:
        raise ConfigError("model.nonlinearity", "must be a table (one element type) or a list "
                                                "of tables (one per channel).")
    out = []
    for i, item in enumerate(items):
        key = "model.nonlinearity" + (f"[{i}]" if isinstance(raw, list) else "")
        t = _table(item, key, _NL_KEYS)
        el = _str(t.get("element"), f"{key}.element").replace("-", "_").lower()
        if el not in NONLINEAR_ELEMENTS:
            raise ConfigError(f"{key}.element", f"unknown element {el!r}"
                                                f"{_suggest(el, NONLINEAR_ELEMENTS)}; choose "
                                                f"one of {sorted(NONLINEAR_ELEMENTS)}.")
        need = {"polynomial": ("powers",), "odd_power": ("n",), "coulomb_viscous": ("width",),
                "freeplay": ("width",), "sympy": ("expr", "parameters"),
                "sympy_map": ("exprs", "parameters")}.get(el, ())
        for k in need:
            if k not in t:
                raise ConfigError(f"{key}.{k}", f"is required for element {el!r}.")
        own = {"polynomial": {"powers"}, "odd_power": {"n"}, "coulomb_viscous": {"width"},
               "freeplay": {"width"}, "sympy": {"expr", "p"}, "sympy_map": {"exprs", "p"}}
        for k in t:
            if k in ("powers", "n", "width", "expr", "p", "exprs") and k not in own.get(el, ()):
                raise ConfigError(f"{key}.{k}", f"is not an option of element {el!r}.")
        r: dict[str, Any] = {"element": el,
                             "channels": _int(t.get("channels", 1), f"{key}.channels", lo=1)}
        if "parameters" in t:
            r["parameters"] = _names(t["parameters"], f"{key}.parameters")
        if "powers" in t:
            pw = t["powers"]
            if not isinstance(pw, list) or not pw:
                raise ConfigError(f"{key}.powers", f"must be a list of integers, got {pw!r}.")
            r["powers"] = [_int(v, f"{key}.powers", lo=0) for v in pw]
        if "n" in t:
            r["n"] = _float(t["n"], f"{key}.n")
        if "width" in t:
            r["width"] = _float(t["width"], f"{key}.width", positive=True)
        if "expr" in t:
            r["expr"] = _str(t["expr"], f"{key}.expr")
        if "exprs" in t:
            ex = t["exprs"]
            ex = [ex] if isinstance(ex, str) else ex
            if not isinstance(ex, list) or not ex:
                raise ConfigError(f"{key}.exprs", "must be a list of expressions.")
            r["exprs"] = [_str(v, f"{key}.exprs") for v in ex]
        if "p" in t:
            r["p"] = _names(t["p"], f"{key}.p") if el == "sympy_map" else _str(t["p"], f"{key}.p")
        if el in ("sympy", "sympy_map") and r["channels"] != 1:
            raise ConfigError(f"{key}.channels", f"element {el!r} has one table per channel; "
                                                 "repeat the table instead.")
        out.append(r)
    if len(out) > 1 and any(r["element"] == "sympy_map" for r in out):
        raise ConfigError("model.nonlinearity", "a 'sympy_map' element is the whole "
                                                "nonlinearity; it cannot be combined with "
                                                "other elements.")
    return out


# -- records ------------------------------------------------------------------------------

_REC_COMMON = ("name", "interpolation", "missing", "units", "simulate")
_REC_FILE = ("file", "format", "time", "inputs", "outputs", "window", "delimiter", "columns")
_REC_BENCH = ("benchmark", "noise", "seed", "n_samples", "duration", "params")
_REC_SIGNALS = ("signals", "t")


def _resolve_records(raw: Any, model: Mapping, base: Path) -> list[dict[str, Any]]:
    if raw is None:
        if model["kind"] == "benchmark":
            rec = BENCHMARKS[model["benchmark"]]["record"]("record")
            raw = [rec]
        else:
            raise ConfigError("record", "no [[record]] table: give at least one record "
                                        "(a data file, or signals to simulate).")
    if isinstance(raw, Mapping):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise ConfigError("record", "must be one or more [[record]] tables.")
    return [_resolve_record(r, f"record[{i}]", model, base) for i, r in enumerate(raw)]


def _resolve_record(raw: Any, key: str, model: Mapping, base: Path) -> dict[str, Any]:
    t = _table(raw, key, _REC_COMMON + _REC_FILE + _REC_BENCH + _REC_SIGNALS)
    kinds = [k for k in ("file", "benchmark", "signals") if k in t]
    if len(kinds) != 1:
        raise ConfigError(key, "give exactly one of `file` (a data file), `benchmark` (a "
                               "built-in record) and `signals` (inputs to simulate)"
                               + (f"; it gives {kinds}." if kinds else "."))
    kind = kinds[0]
    allowed = _REC_COMMON + {"file": _REC_FILE, "benchmark": _REC_BENCH,
                             "signals": _REC_SIGNALS}[kind]
    for k in t:
        if k not in allowed:
            raise ConfigError(f"{key}.{k}", f"not a key of a record with `{kind}` (its keys "
                                            f"are {list(allowed)}).")
    out: dict[str, Any] = {}
    if kind == "benchmark":
        name = _str(t["benchmark"], f"{key}.benchmark", choices=tuple(BENCHMARKS))
        if name == "hfb320":
            for k in _REC_BENCH[1:]:
                if k in t:
                    raise ConfigError(f"{key}.{k}", "the hfb320 record is the flight data; "
                                                    "it has no such option.")
            if "simulate" in t:
                raise ConfigError(f"{key}.simulate", "the hfb320 record is the flight data.")
            out = _hfb320_record(key)
            for k in ("name", "interpolation", "missing", "units"):
                if k in t:
                    out[k] = t[k]
            return _resolve_record(out, key, model, base)
        if "simulate" in t:
            raise ConfigError(f"{key}.simulate", "the cubic_damper record is simulated "
                                                 "already; set noise and seed instead.")
        out = {"benchmark": name,
               "noise": _float(t.get("noise", 0.0), f"{key}.noise", nonneg=True),
               "seed": _int(t.get("seed", 0), f"{key}.seed", lo=0),
               "n_samples": _int(t.get("n_samples", 201), f"{key}.n_samples", lo=2),
               "duration": _float(t.get("duration", 10.0), f"{key}.duration", positive=True)}
        if "params" in t:
            out["params"] = _number_map(t["params"], f"{key}.params")
    elif kind == "file":
        out["file"] = _path(t["file"], f"{key}.file", base, must_exist=True)
        try:
            out["format"] = format_of(out["file"], _str(t["format"], f"{key}.format",
                                                        choices=FORMATS)
                                      if "format" in t else None)
        except DataError as exc:
            raise ConfigError(f"{key}.format", str(exc)) from None
        if "time" in t:
            out["time"] = _channel(t["time"], f"{key}.time")
        for k in ("inputs", "outputs"):
            if k in t:
                out[k] = _channel_map(t[k], f"{key}.{k}")
        if "window" in t:
            w = t["window"]
            if not (isinstance(w, list) and len(w) == 2):
                raise ConfigError(f"{key}.window", f"must be [start, stop] in seconds, got "
                                                   f"{w!r}.")
            lo, hi = (_float(v, f"{key}.window") for v in w)
            if not lo < hi:
                raise ConfigError(f"{key}.window", f"start {lo:g} must be below stop {hi:g}.")
            out["window"] = [lo, hi]
        if "delimiter" in t:
            d = _str(t["delimiter"], f"{key}.delimiter")
            if len(d) != 1:
                raise ConfigError(f"{key}.delimiter", f"must be one character, got {d!r}.")
            out["delimiter"] = d
        if "columns" in t:
            out["columns"] = _names(t["columns"], f"{key}.columns")
    else:
        sig = _table(t["signals"], f"{key}.signals", None)
        out["signals"] = {}
        for nm, ex in sig.items():
            _identifier(nm, f"{key}.signals.{_quote(nm)}")
            if isinstance(ex, bool) or not isinstance(ex, (str, int, float)):
                raise ConfigError(f"{key}.signals.{_quote(nm)}", "must be a formula in `t` "
                                                                  f"or a number, got {ex!r}.")
            out["signals"][nm] = ex
        if "t" not in t:
            raise ConfigError(f"{key}.t", "is required with `signals`: "
                                          "t = {start = 0.0, stop = 10.0, samples = 201}.")
        tt = _table(t["t"], f"{key}.t", ("start", "stop", "samples"))
        for k in ("stop", "samples"):
            if k not in tt:
                raise ConfigError(f"{key}.t.{k}", "is required.")
        start = _float(tt.get("start", 0.0), f"{key}.t.start")
        stop = _float(tt["stop"], f"{key}.t.stop")
        if not stop > start:
            raise ConfigError(f"{key}.t.stop", f"must be after start = {start:g}.")
        out["t"] = {"start": start, "stop": stop,
                    "samples": _int(tt["samples"], f"{key}.t.samples", lo=2)}
    if "simulate" in t:
        out["simulate"] = _resolve_record_simulate(t["simulate"], f"{key}.simulate")
    out["interpolation"] = _str(t.get("interpolation", "linear"), f"{key}.interpolation",
                                choices=INTERPOLATIONS)
    out["missing"] = _str(t.get("missing", "error"), f"{key}.missing",
                          choices=("error", "drop"))
    out["units"] = _str_map(t.get("units", {}), f"{key}.units")
    if "name" in t:
        out["name"] = _str(t["name"], f"{key}.name")
    return out


def _resolve_record_simulate(raw: Any, key: str) -> dict[str, Any]:
    t = _table(raw, key, ("params", "x0", "noise", "seed", "method", "refine"))
    out: dict[str, Any] = {"noise": _noise(t.get("noise", 0.0), f"{key}.noise"),
                           "seed": _int(t.get("seed", 0), f"{key}.seed", lo=0),
                           "method": _str(t.get("method", "DOP853"), f"{key}.method",
                                          choices=_SIM_METHODS),
                           "refine": _int(t.get("refine", DEFAULTS.refine), f"{key}.refine", lo=1)}
    if "params" in t:
        out["params"] = _number_map(t["params"], f"{key}.params")
    if "x0" in t:
        out["x0"] = _number_map(t["x0"], f"{key}.x0")
    return out


# -- estimate, simulate -------------------------------------------------------------------

_EST_KEYS = ("method", "guess", "free", "x0", "estimate_x0", "weights", "bounds", "tol", "stop",
             "cost_tol", "max_steps", "refine", "max_step", "blowup", "coloured_residuals",
             "rcond_warning", "auto_rcond")


def _estimate_keywords() -> tuple[str, ...]:
    """Keyword arguments of :func:`lftid.estimate` beyond the ones checked here.

    They pass through as given (booleans, numbers, strings), so a new option
    of the estimator is usable from a configuration at once.
    """
    import inspect

    from .estimation import estimate

    skip = {"model", "records", "guess", "callback", *_EST_KEYS}
    return tuple(n for n, p in inspect.signature(estimate).parameters.items()
                 if n not in skip and p.kind is inspect.Parameter.KEYWORD_ONLY)


def _resolve_estimate(raw: Any, n_records: int) -> dict[str, Any]:
    from .estimation import PROCEDURES

    key = "estimate"
    extra = _estimate_keywords()
    t = _table(raw, key, _EST_KEYS + extra)
    out: dict[str, Any] = {}
    method = _str(t.get("method", DEFAULTS.method), f"{key}.method").lower()
    if method not in PROCEDURES:
        raise ConfigError(f"{key}.method", f"unknown method {method!r}"
                                           f"{_suggest(method, PROCEDURES)}; choose one of "
                                           f"{sorted(PROCEDURES)}.")
    out["method"] = method
    if "guess" in t:
        out["guess"] = _number_map(t["guess"], f"{key}.guess")
    if "free" in t:
        fr = t["free"]
        out["free"] = "all" if fr == "all" else _names(fr, f"{key}.free")
    if "x0" in t:
        x0 = t["x0"]
        if isinstance(x0, list):
            if len(x0) != n_records:
                raise ConfigError(f"{key}.x0", f"gives {len(x0)} initial states; there are "
                                               f"{n_records} records.")
            out["x0"] = [_number_map(v, f"{key}.x0[{i}]") for i, v in enumerate(x0)]
        else:
            out["x0"] = _number_map(x0, f"{key}.x0")
    ex = t.get("estimate_x0", "none")
    if isinstance(ex, str):
        out["estimate_x0"] = ex if ex in ("none", "all", "auto") else [ex]
    elif isinstance(ex, list) and ex and all(isinstance(v, list) for v in ex):
        if len(ex) != n_records:
            raise ConfigError(f"{key}.estimate_x0", f"gives {len(ex)} lists; there are "
                                                    f"{n_records} records.")
        out["estimate_x0"] = [_names(v, f"{key}.estimate_x0[{i}]") for i, v in enumerate(ex)]
    else:
        out["estimate_x0"] = _names(ex, f"{key}.estimate_x0")
    if "weights" in t:
        out["weights"] = _weights(t["weights"], f"{key}.weights")
    if "bounds" in t:
        b = _table(t["bounds"], f"{key}.bounds", None)
        out["bounds"] = {}
        for nm, v in b.items():
            bk = f"{key}.bounds.{_quote(nm)}"
            if not (isinstance(v, list) and len(v) == 2):
                raise ConfigError(bk, f"must be [low, high], got {v!r}.")
            lo, hi = (_float(x, bk, finite=False) for x in v)
            if not lo < hi:
                raise ConfigError(bk, f"low {lo:g} must be below high {hi:g}.")
            out["bounds"][nm] = [lo, hi]
    out["tol"] = _float(t.get("tol", DEFAULTS.tol), f"{key}.tol", positive=True)
    out["stop"] = _str(t.get("stop", DEFAULTS.stop), f"{key}.stop",
                       choices=("parameters", "cost"))
    out["cost_tol"] = _float(t.get("cost_tol", DEFAULTS.cost_tol), f"{key}.cost_tol",
                             positive=True)
    out["max_steps"] = _int(t.get("max_steps", DEFAULTS.max_steps), f"{key}.max_steps", lo=1)
    out["refine"] = _int(t.get("refine", DEFAULTS.refine), f"{key}.refine", lo=1)
    if "max_step" in t:
        out["max_step"] = _float(t["max_step"], f"{key}.max_step", positive=True)
    out["blowup"] = _float(t.get("blowup", DEFAULTS.blowup), f"{key}.blowup", positive=True)
    # Options left out stay lftid.estimate's defaults (and out of the resolved file).
    if "coloured_residuals" in t:
        out["coloured_residuals"] = _bool(t["coloured_residuals"], f"{key}.coloured_residuals")
    for k in ("rcond_warning", "auto_rcond"):
        if k in t:
            out[k] = _float(t[k], f"{key}.{k}", positive=True)
    for k in extra:
        if k in t:
            v = t[k]
            if k in _AID_TABLES and isinstance(v, dict):
                _aid_objects({k: v}, f"{key}.{k}")  # validate now, build at run time
                out[k] = dict(v)
                continue
            if not isinstance(v, (bool, int, float, str)):
                raise ConfigError(f"{key}.{k}", f"is passed on to lftid.estimate as it is; give "
                                                f"a boolean, a number or a string, not "
                                                f"{_kind(v)}.")
            out[k] = v
    return out


#: Options of lftid.estimate that a table of keyword arguments may give:
#: ``damping = {shrink = 0.5}``, ``segments = {count = 6}``,
#: ``start = {blend = 0.5}``, ``continuation = {fractions = [0.25, 1.0]}``.
_AID_TABLES = ("damping", "levenberg_marquardt", "segments", "start", "continuation")


def _aid_objects(options: dict[str, Any], key: str = "estimate") -> dict[str, Any]:
    """Turn the table-valued aid options into their objects."""
    from .estimation.globalization import (
        Backtracking,
        Blend,
        Continuation,
        LevenbergMarquardt,
        Segments,
    )

    classes = {"damping": Backtracking, "levenberg_marquardt": LevenbergMarquardt,
               "segments": Segments, "continuation": Continuation}
    out = dict(options)
    for k, v in options.items():
        if k not in _AID_TABLES or not isinstance(v, dict):
            continue
        try:
            if k == "start":
                if set(v) != {"blend"}:
                    raise ConfigError(f"{key}.start", "as a table takes one key, blend "
                                                      "(the weight of the measurements).")
                out[k] = Blend(float(v["blend"]))
            else:
                out[k] = classes[k](**v)
        except TypeError as exc:
            raise ConfigError(f"{key}.{k}", f"has an unknown key: {exc}") from None
        except ValueError as exc:
            raise ConfigError(f"{key}.{k}", str(exc)) from None
    return out


def _resolve_simulate(raw: Any) -> dict[str, Any]:
    key = "simulate"
    t = _table(raw, key, ("params", "x0", "method", "refine", "noise", "seed"))
    out: dict[str, Any] = {"method": _str(t.get("method", "DOP853"), f"{key}.method",
                                          choices=_SIM_METHODS),
                           "refine": _int(t.get("refine", DEFAULTS.refine), f"{key}.refine", lo=1),
                           "noise": _noise(t.get("noise", 0.0), f"{key}.noise"),
                           "seed": _int(t.get("seed", 0), f"{key}.seed", lo=0)}
    if "params" in t:
        out["params"] = _number_map(t["params"], f"{key}.params")
    if "x0" in t:
        x0 = t["x0"]
        out["x0"] = ([_number_map(v, f"{key}.x0[{i}]") for i, v in enumerate(x0)]
                     if isinstance(x0, list) else _number_map(x0, f"{key}.x0"))
    return out


# -- sweep, identifiability, flutter ------------------------------------------------------

_PATH_SEGMENT = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_\-]*)(?:\[(?P<idx>\d+|\*)\])?$")
_SWEEP_ROOTS = ("model", "record", "estimate", "simulate")


def _resolve_sweep(raw: Any) -> dict[str, Any]:
    key = "sweep"
    t = _table(raw, key, ("grid", "mode", "workers", "scheduler", "processes"))
    if "grid" not in t:
        raise ConfigError(f"{key}.grid", "is required: a table of key paths and their "
                                         "values, e.g. \"estimate.guess.be\" = [5, 20, 40].")
    grid_raw = _table(t["grid"], f"{key}.grid", None)
    if not grid_raw:
        raise ConfigError(f"{key}.grid", "is empty.")
    grid: dict[str, list[Any]] = {}
    for path, values in grid_raw.items():
        gk = f"{key}.grid.{_quote(path)}"
        full = _expand_shorthand(path)
        _parse_path(full, gk)
        grid[full] = _grid_values(values, gk)
    mode = _str(t.get("mode", "product"), f"{key}.mode", choices=("product", "zip"))
    if mode == "zip" and len({len(v) for v in grid.values()}) > 1:
        raise ConfigError(f"{key}.grid", "with mode = 'zip' every list must have the same "
                                         f"length; they have {[len(v) for v in grid.values()]}.")
    out: dict[str, Any] = {"grid": grid, "mode": mode}
    if "workers" in t:
        out["workers"] = _int(t["workers"], f"{key}.workers", lo=1)
    if "scheduler" in t:
        out["scheduler"] = _str(t["scheduler"], f"{key}.scheduler")
    if "processes" in t:
        out["processes"] = _bool(t["processes"], f"{key}.processes")
    return out


def _expand_shorthand(path: str) -> str:
    if path == "method":
        return "estimate.method"
    if path.startswith("guess."):
        return "estimate." + path
    return path


def _grid_values(v: Any, key: str) -> list[Any]:
    if isinstance(v, Mapping):
        t = _table(v, key, ("values", "linspace", "range"))
        if len(t) != 1:
            raise ConfigError(key, "give one of `values`, `linspace = [start, stop, count]`, "
                                   "`range = [start, stop]` (integers, stop excluded).")
        (kind, spec), = t.items()
        if kind == "values":
            return _grid_values(spec, key)
        if kind == "linspace":
            if not (isinstance(spec, list) and len(spec) == 3):
                raise ConfigError(f"{key}.linspace", "must be [start, stop, count].")
            a, b = _float(spec[0], f"{key}.linspace"), _float(spec[1], f"{key}.linspace")
            n = _int(spec[2], f"{key}.linspace", lo=1)
            if n > 100_000:
                raise ConfigError(f"{key}.linspace", f"{n} values is too many (at most 100000).")
            return [float(x) for x in np.linspace(a, b, n)]
        if not (isinstance(spec, list) and len(spec) in (2, 3)):
            raise ConfigError(f"{key}.range", "must be [start, stop] or [start, stop, step].")
        a, b = (_int(x, f"{key}.range") for x in spec[:2])
        step = _int(spec[2], f"{key}.range", lo=1) if len(spec) == 3 else 1
        vals = list(range(a, b, step))
        if not vals or len(vals) > 100_000:
            raise ConfigError(f"{key}.range", f"gives {len(vals)} values; expected 1 to 100000.")
        return vals
    if not isinstance(v, list) or not v:
        raise ConfigError(key, "must be a non-empty list of values (or a table with "
                               "`linspace` or `range`).")
    for i, x in enumerate(v):
        if not isinstance(x, (bool, int, float, str)):
            raise ConfigError(f"{key}[{i}]", f"must be a number, a string or a boolean, got "
                                             f"{x!r}.")
    return list(v)


def _resolve_identifiability(raw: Any) -> dict[str, Any]:
    key = "identifiability"
    t = _table(raw, key, ("params", "free", "x0", "estimate_x0", "options"))
    out: dict[str, Any] = {}
    if "params" in t:
        out["params"] = _number_map(t["params"], f"{key}.params")
    if "free" in t:
        out["free"] = _names(t["free"], f"{key}.free")
    if "x0" in t:
        out["x0"] = _number_map(t["x0"], f"{key}.x0")
    if "estimate_x0" in t:
        ex = t["estimate_x0"]
        out["estimate_x0"] = ex if isinstance(ex, str) else _names(ex, f"{key}.estimate_x0")
    out["options"] = _plain(t.get("options", {}), f"{key}.options")
    return out


_TS_PARAMS = ("b", "a", "c", "x_alpha", "r_alpha", "omega_h", "omega_alpha", "mu",
              "mass_per_span", "x_beta", "r_beta", "omega_beta")
_TS_MATRICES = ("b", "a", "c", "mass", "stiffness", "damping")


def _resolve_flutter(raw: Any, base: Path) -> dict[str, Any]:
    key = "flutter"
    t = _table(raw, key, ("method", "rho", "speeds", "k", "options", "typical_section",
                          "matrices"))
    method = _str(t.get("method", "pk"), f"{key}.method", choices=("pk", "k"))
    out: dict[str, Any] = {"method": method}
    if "rho" not in t:
        raise ConfigError(f"{key}.rho", "is required: the air density [kg/m^3].")
    out["rho"] = _float(t["rho"], f"{key}.rho", positive=True)
    axis = "speeds" if method == "pk" else "k"
    if axis not in t:
        raise ConfigError(f"{key}.{axis}", "is required: " + (
            "the airspeeds [m/s], a list or {linspace = [start, stop, count]}." if axis ==
            "speeds" else "the reduced frequencies, a list or {linspace = [...]}."))
    other = "k" if axis == "speeds" else "speeds"
    if other in t:
        raise ConfigError(f"{key}.{other}", f"is not used by method = {method!r} (it takes "
                                            f"`{axis}`).")
    vals = _grid_values(t[axis], f"{key}.{axis}")
    out[axis] = [_float(x, f"{key}.{axis}", positive=True) for x in vals]
    if ("typical_section" in t) == ("matrices" in t):
        raise ConfigError(key, "give exactly one of [flutter.typical_section] (Theodorsen "
                               "aerodynamics) and [flutter.matrices] (M, K from a file with a "
                               "table of Q(ik)).")
    if "typical_section" in t:
        tk = f"{key}.typical_section"
        ts = _table(t["typical_section"], tk, tuple(dict.fromkeys(_TS_PARAMS + _TS_MATRICES)))
        res: dict[str, Any] = {}
        for k, v in ts.items():
            if k in ("mass", "stiffness", "damping"):
                res[k] = _matrix_source(v, f"{tk}.{k}", False, symbolic=False)
            else:
                res[k] = _float(v, f"{tk}.{k}")
        for k in ("b", "a"):
            if k not in res:
                raise ConfigError(f"{tk}.{k}", "is required.")
        out["typical_section"] = res
    else:
        mk = f"{key}.matrices"
        mt = _table(t["matrices"], mk, ("file", "M", "K", "B", "aero_table", "k_key", "q_key",
                                        "k_axis", "b"))
        for k in ("file", "aero_table", "b"):
            if k not in mt:
                raise ConfigError(f"{mk}.{k}", "is required.")
        out["matrices"] = {
            "file": _path(mt["file"], f"{mk}.file", base, must_exist=True),
            "M": _str(mt.get("M", "M"), f"{mk}.M"), "K": _str(mt.get("K", "K"), f"{mk}.K"),
            "aero_table": _path(mt["aero_table"], f"{mk}.aero_table", base, must_exist=True),
            "k_key": _str(mt.get("k_key", "k"), f"{mk}.k_key"),
            "q_key": _str(mt.get("q_key", "Q"), f"{mk}.q_key"),
            "k_axis": _int(mt.get("k_axis", 0), f"{mk}.k_axis", lo=-3),
            "b": _float(mt["b"], f"{mk}.b", positive=True)}
        if "B" in mt:
            out["matrices"]["B"] = _str(mt["B"], f"{mk}.B")
    out["options"] = _plain(t.get("options", {}), f"{key}.options")
    return out


# ---------------------------------------------------------------------------------------
# building


def _build(cfg: dict[str, Any], need_outputs: bool) -> Experiment:
    if "model" not in cfg:
        raise ConfigError("model", "the configuration has no [model] table.")
    cfg = copy.deepcopy(cfg)
    model = _model_cached(_cache_key(cfg["model"]))
    mspec = cfg["model"]
    bench = BENCHMARKS.get(mspec.get("benchmark", "")) if mspec["kind"] == "benchmark" else None
    g_def, x_def = bench["defaults"](mspec["options"]) if bench else ({}, {})
    names = model.parameter_names
    states = model.state_names

    est = cfg["estimate"]
    guess = {**g_def, **est.get("guess", {})}
    _check_names_in(guess, names, "estimate.guess", "parameter")
    missing = [p for p in names if p not in guess]
    if missing and need_outputs:
        raise ConfigError("estimate.guess", f"gives no value for the parameters {missing} "
                                            f"(the model's parameters are {list(names)}).")
    # A simulation needs no guesses when [simulate] gives every value.
    guess = {p: float(guess[p]) for p in names if p in guess}
    est["guess"] = guess
    n_rec = len(cfg["record"])
    x0 = est.get("x0", x_def)
    x0_list = x0 if isinstance(x0, list) else [x0] * n_rec
    for i, v in enumerate(x0_list):
        _check_names_in(v, states, f"estimate.x0[{i}]" if isinstance(x0, list) else
                        "estimate.x0", "state")
    x0_full = [{s: float(v.get(s, 0.0)) for s in states} for v in x0_list]
    est["x0"] = x0_full if isinstance(x0, list) else x0_full[0]
    free = est.get("free", "all")
    free = list(names) if free == "all" else free
    _check_list_in(free, names, "estimate.free", "parameter")
    est["free"] = list(free)
    ex = est["estimate_x0"]
    if isinstance(ex, list) and ex and isinstance(ex[0], list):
        for i, e in enumerate(ex):
            _check_list_in(e, states, f"estimate.estimate_x0[{i}]", "state")
    elif isinstance(ex, list):
        _check_list_in(ex, states, "estimate.estimate_x0", "state")
    for nm in est.get("bounds", {}):
        _check_list_in([nm], names, "estimate.bounds", "parameter")

    sim = cfg["simulate"]
    sim_params = {**guess, **sim.get("params", {})}
    _check_names_in(sim_params, names, "simulate.params", "parameter")
    sim["params"] = sim_params
    sx0 = sim.get("x0", est["x0"])
    sx0_list = sx0 if isinstance(sx0, list) else [sx0] * n_rec
    if len(sx0_list) != n_rec:
        raise ConfigError("simulate.x0", f"gives {len(sx0_list)} initial states; there are "
                                         f"{n_rec} records.")
    for i, v in enumerate(sx0_list):
        _check_names_in(v, states, f"simulate.x0[{i}]", "state")
    sim["x0"] = [{s: float(v.get(s, 0.0)) for s in states} for v in sx0_list]

    records = []
    for i, rspec in enumerate(cfg["record"]):
        key = f"record[{i}]"
        if "file" in rspec:
            rspec.setdefault("inputs", {nm: nm for nm in model.input_names})
            rspec["inputs"] = _complete_map(rspec["inputs"], model.input_names,
                                            f"{key}.inputs", "input")
            if "simulate" in rspec:
                rspec.pop("outputs", None)
            else:
                if need_outputs:
                    rspec.setdefault("outputs", {nm: nm for nm in model.output_names})
                if "outputs" in rspec:
                    rspec["outputs"] = _complete_map(rspec["outputs"], model.output_names,
                                                     f"{key}.outputs", "output")
        elif "signals" in rspec:
            if list(rspec["signals"]) != list(model.input_names):
                raise ConfigError(f"{key}.signals", f"must give a formula for every model "
                                                    f"input {list(model.input_names)}, in "
                                                    f"order; it gives {list(rspec['signals'])}.")
        elif rspec["benchmark"] != mspec.get("benchmark"):
            raise ConfigError(f"{key}.benchmark", f"the {rspec['benchmark']!r} record needs "
                                                  f"the {rspec['benchmark']!r} model.")
        if "simulate" in rspec:
            rs = rspec["simulate"]
            p = {**guess, **rs.get("params", {})}
            _check_names_in(p, names, f"{key}.simulate.params", "parameter")
            _check_complete(p, names, f"{key}.simulate.params", True)
            rs["params"] = p
            xx = rs.get("x0", x0_full[i])
            _check_names_in(xx, states, f"{key}.simulate.x0", "state")
            rs["x0"] = {s: float(xx.get(s, 0.0)) for s in states}
        records.append(_record_cached(_cache_key(rspec), _cache_key(mspec), key))
    if need_outputs:
        for i, rec in enumerate(records):
            if rec.y is None:
                raise ConfigError(f"record[{i}]", "has no measured outputs; map them with "
                                                  "`outputs`, or simulate them with "
                                                  "[record.simulate].")

    kwargs = {k: v for k, v in est.items() if k not in ("weights",)}
    kwargs["bounds"] = {k: tuple(v) for k, v in est.get("bounds", {}).items()} or None
    if "weights" in est:
        kwargs["weights"] = _weights_array(est["weights"], model, "estimate.weights")
    sim_opts = dict(sim)
    return Experiment(cfg, model, tuple(records), kwargs, sim_opts)


def _cache_key(spec: Mapping[str, Any]) -> str:
    """JSON of a spec, with the size and time of the files it names (they may change)."""
    stamps = {}
    for k in ("file",):
        if k in spec:
            try:
                st = os.stat(spec[k])
                stamps[k] = [st.st_size, st.st_mtime_ns]
            except OSError:
                stamps[k] = None
    # Not sort_keys: the order of tables is meaningful (inputs, rhs, definitions).
    return json.dumps({"spec": spec, "stamps": stamps})


@functools.lru_cache(maxsize=16)
def _model_cached(key: str) -> Model:
    # Models are immutable, so runs of a sweep in one process share them.
    return _build_model(json.loads(key)["spec"])


@functools.lru_cache(maxsize=64)
def _record_cached(rkey: str, mkey: str, where: str) -> Record:
    return _build_record(json.loads(rkey)["spec"], _model_cached(mkey), where)


def _build_model(spec: Mapping[str, Any]) -> Model:
    from .models import LFTModel, StateSpaceModel

    kind = spec["kind"]
    try:
        if kind == "benchmark":
            return BENCHMARKS[spec["benchmark"]]["build"](spec["options"])
        if kind == "statespace":
            kw = {k: spec[k] for k in ("inputs", "parameters", "constants", "definitions",
                                       "time", "states", "name") if k in spec}
            return StateSpaceModel(spec["rhs"], spec["outputs"], **kw)
    except (TypeError, ValueError, SyntaxError) as exc:
        raise ConfigError("model", str(exc)) from None
    return _build_lft(spec, LFTModel)


def _build_lft(spec: Mapping[str, Any], LFTModel: type) -> Model:
    from .models import AffineMatrix, SymbolicMatrix

    arrays: dict[str, np.ndarray] = {}
    if "file" in spec:
        try:
            arrays = read_channels(spec["file"]).channels
        except DataError as exc:
            raise ConfigError("model.file", str(exc)) from None
    constants = spec.get("constants", {})

    def array(name: str, key: str) -> np.ndarray:
        if name not in arrays:
            raise ConfigError(key, f"no array {name!r} in {spec['file']}; it holds "
                                   f"{sorted(arrays)}.")
        a = arrays[name]
        if a.ndim != 2:
            raise ConfigError(key, f"array {name!r} has shape {a.shape}; store it as a 2-D "
                                   "matrix.")
        return a

    sources = dict(spec["matrices"])
    if not sources:
        sources = {b: b for b in _BLOCKS if b in arrays}
        if "A" not in sources:
            raise ConfigError("model.file", f"{spec['file']} holds no array named 'A' (it "
                                            f"holds {sorted(arrays)}); list the blocks in "
                                            "[model.matrices].")
    numeric: dict[str, np.ndarray] = {}
    blocks: dict[str, Any] = {}
    for blk, src in sources.items():
        key = f"model.matrices.{blk}"
        if isinstance(src, str):
            numeric[blk] = array(src, key)
        elif any(isinstance(e, str) for row in src for e in row):
            try:
                blocks[blk] = SymbolicMatrix(src, constants=constants, name=blk)
            except (TypeError, ValueError, SyntaxError) as exc:
                raise ConfigError(key, str(exc)) from None
        else:
            numeric[blk] = np.array(src, dtype=float)
    terms: dict[str, dict[str, np.ndarray]] = {}
    for pname, entries in spec.get("parameters", {}).items():
        for i, e in enumerate(entries):
            key = f"model.parameters.{_quote(pname)}" + (f"[{i}]" if len(entries) > 1 else "")
            blk = e["matrix"]
            if blk in blocks:
                raise ConfigError(f"{key}.matrix", f"block {blk} is symbolic; write the "
                                                   "parameter into its expressions instead.")
            if blk not in numeric:
                raise ConfigError(f"{key}.matrix", f"block {blk!r} is not among the model's "
                                                   f"matrices {sorted(sources)}.")
            M0 = numeric[blk]
            if "element" in e:
                r, c = e["element"]
                if not (r < M0.shape[0] and c < M0.shape[1]):
                    raise ConfigError(f"{key}.element", f"[{r}, {c}] is outside {blk} of "
                                                        f"shape {M0.shape} (counted from 0).")
                E = np.zeros_like(M0)
                E[r, c] = e["scale"]
                M0 = M0.copy()
                M0[r, c] = 0.0
                numeric[blk] = M0
            else:
                src = e["term"]
                E = array(src, f"{key}.term") if isinstance(src, str) else \
                    np.array(src, dtype=float)
                if E.shape != M0.shape:
                    raise ConfigError(f"{key}.term", f"has shape {E.shape}; {blk} has shape "
                                                     f"{M0.shape}.")
            tb = terms.setdefault(blk, {})
            tb[pname] = tb.get(pname, 0.0) + E
    for blk, M in numeric.items():
        blocks[blk] = AffineMatrix(M, terms[blk], name=blk) if blk in terms else M
    nl = None
    if "nonlinearity" in spec:
        nl = _build_nonlinearity(spec["nonlinearity"])
    kw = {k: spec[k] for k in ("states", "inputs", "outputs", "theta", "name") if k in spec}
    try:
        return LFTModel(**blocks, nonlinearity=nl, **kw)
    except (TypeError, ValueError) as exc:
        raise ConfigError("model", str(exc)) from None


def _build_nonlinearity(items: Sequence[Mapping[str, Any]]) -> Any:
    from .models import nonlinear as nlm

    if items[0]["element"] == "sympy_map":
        it = items[0]
        try:
            return nlm.SympyNonlinearity(it["exprs"], p=it.get("p"),
                                         parameters=it["parameters"])
        except (TypeError, ValueError, SyntaxError) as exc:
            raise ConfigError("model.nonlinearity", str(exc)) from None
    elements = []
    for i, it in enumerate(items):
        key = "model.nonlinearity" + (f"[{i}]" if len(items) > 1 else "")
        el = it["element"]
        per = NONLINEAR_ELEMENTS[el]
        if el == "polynomial":
            per = len(it["powers"])
        elif el == "sympy":
            per = len(it["parameters"])
        c = it["channels"]
        names = it.get("parameters")
        if names is not None and len(names) != c * per:
            raise ConfigError(f"{key}.parameters", f"gives {len(names)} names; {c} channel(s) "
                                                   f"of {el!r} need {c * per}.")
        for ch in range(c):
            own = None if names is None else tuple(names[ch * per:(ch + 1) * per])
            try:
                elements.append(_element(el, it, own, ch if c > 1 else None, nlm))
            except (TypeError, ValueError, SyntaxError) as exc:
                raise ConfigError(key, str(exc)) from None
    try:
        return nlm.Elementwise(elements)
    except (TypeError, ValueError) as exc:
        raise ConfigError("model.nonlinearity", str(exc)) from None


def _element(el: str, it: Mapping[str, Any], names: tuple[str, ...] | None,
             channel: int | None, nlm: Any) -> Any:
    def default(*base: str) -> tuple[str, ...]:
        if names is not None:
            return names
        return tuple(f"{b}{channel + 1}" for b in base) if channel is not None else base

    if el == "linear":
        return nlm.Linear(default("be")[0])
    if el == "cubic":
        return nlm.Cubic(default("be")[0])
    if el == "odd_power":
        return nlm.OddPower(it["n"], default("be")[0])
    if el == "polynomial":
        return nlm.Polynomial(tuple(it["powers"]),
                              default(*(f"c{k}" for k in it["powers"])))
    if el == "smooth_saturation":
        return nlm.SmoothSaturation(default("L", "g"))
    if el == "coulomb_viscous":
        return nlm.CoulombViscous(it["width"], default("fc", "c"))
    if el == "freeplay":
        return nlm.Freeplay(it["width"], default("k", "delta"))
    return nlm.SympyElement(it["expr"], p=it.get("p", "p"), parameters=tuple(it["parameters"]))


def _build_record(spec: Mapping[str, Any], model: Model, key: str) -> Record:
    from .simulate import simulate

    common = dict(interpolation=spec["interpolation"], units=spec.get("units") or None)
    if "benchmark" in spec:
        from .cases.cubic_damper import cubic_damper_record

        try:
            rec = cubic_damper_record(noise=spec["noise"], seed=spec["seed"],
                                      n_samples=spec["n_samples"], duration=spec["duration"],
                                      params=spec.get("params"))
        except (TypeError, ValueError) as exc:
            raise ConfigError(key, str(exc)) from None
        if spec.get("name"):
            rec = Record(rec.t, rec.u, rec.y, inputs=rec.input_names,
                         outputs=rec.output_names, units=rec.units, name=spec["name"],
                         interpolation=spec["interpolation"])
        return rec
    if "file" in spec:
        rec = load_record(spec["file"], format=spec.get("format"), time=spec.get("time"),
                          inputs=spec.get("inputs"),
                          outputs=None if "simulate" in spec else spec.get("outputs"),
                          missing=spec["missing"], name=spec.get("name"),
                          window=spec.get("window"), delimiter=spec.get("delimiter"),
                          columns=spec.get("columns"), **common)
    else:
        ts = spec["t"]
        t = np.linspace(ts["start"], ts["stop"], ts["samples"])
        u = _signals(spec["signals"], t, key)
        try:
            rec = Record(t, u if u.shape[1] else None, inputs=list(spec["signals"]) or None,
                         name=spec.get("name", "simulated"), **common)
        except (TypeError, ValueError) as exc:
            raise ConfigError(key, str(exc)) from None
    if "simulate" in spec:
        rs = spec["simulate"]
        try:
            sim = simulate(model, rs["params"], rs["x0"], rec, method=rs["method"],
                           refine=rs["refine"])
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{key}.simulate", str(exc)) from None
        if not sim.success:
            raise ConfigError(f"{key}.simulate", f"the simulation failed: {sim.message}")
        noise = _noise_vector(rs["noise"], model, f"{key}.simulate.noise")
        rec = sim.to_record(noise=noise if np.any(noise) else None, seed=rs["seed"])
    return rec


def _signals(signals: Mapping[str, Any], t: np.ndarray, key: str) -> np.ndarray:
    import sympy

    from .models.symbolic import as_expression

    tsym = sympy.Symbol("t", real=True)
    cols = []
    for nm, ex in signals.items():
        sk = f"{key}.signals.{_quote(nm)}"
        try:
            e = as_expression(ex, {"t": tsym}, "the formula")
        except (TypeError, ValueError) as exc:
            raise ConfigError(sk, f"{exc} (an input signal may use only the time `t`)") \
                from None
        with np.errstate(all="ignore"):
            v = np.broadcast_to(np.asarray(sympy.lambdify(tsym, e, "numpy")(t), dtype=float),
                                t.shape)
        if not np.all(np.isfinite(v)):
            raise ConfigError(sk, f"{ex!r} is not finite on the whole time span.")
        cols.append(v)
    return np.column_stack(cols) if cols else np.zeros((t.size, 0))


def _noise_vector(noise: Any, model: Model, key: str) -> np.ndarray:
    if isinstance(noise, Mapping):
        _check_names_in(noise, model.output_names, key, "output")
        return np.array([float(noise.get(o, 0.0)) for o in model.output_names])
    return np.full(model.n_outputs, float(noise))


def _weights_array(w: Any, model: Model, key: str) -> Any:
    if isinstance(w, str):
        return w
    r = model.n_outputs
    if isinstance(w, Mapping):
        _check_names_in(w, model.output_names, key, "output")
        return np.array([float(w.get(o, 1.0)) for o in model.output_names])
    arr = np.array(w, dtype=float)
    if arr.shape not in ((r,), (r, r)):
        raise ConfigError(key, f"has shape {arr.shape}; the model has {r} outputs "
                               f"{list(model.output_names)}: give {r} numbers, an {r}x{r} "
                               "matrix, or a table by output name.")
    return arr


def _check_complete(params: Mapping[str, float], names: Sequence[str], key: str,
                    required: bool) -> None:
    missing = [p for p in names if p not in params]
    if missing and required:
        raise ConfigError(key, f"gives no value for the parameters {missing}, and "
                               "[estimate] guess does not either.")


def _complete_map(mapping: Mapping[str, Any], known: Sequence[str], key: str,
                  what: str) -> dict[str, Any]:
    """A channel mapping for every model signal, put in the model's order."""
    _check_names_in(mapping, known, key, what)
    missing = [n for n in known if n not in mapping]
    if missing:
        raise ConfigError(key, f"maps no channel to the model {what}s {missing}; the model's "
                               f"{what}s are {list(known)}.")
    return {n: mapping[n] for n in known}


def _check_names_in(mapping: Mapping[str, Any], known: Sequence[str], key: str,
                    what: str) -> None:
    _check_list_in(list(mapping), known, key, what)


def _check_list_in(names: Sequence[str], known: Sequence[str], key: str, what: str) -> None:
    for nm in names:
        if nm not in known:
            raise ConfigError(key, f"unknown {what} {nm!r}{_suggest(nm, known)}; the model's "
                                   f"{what}s are {list(known)}.")
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise ConfigError(key, f"repeats {dup}.")


# ---------------------------------------------------------------------------------------
# key paths (sweeps)


def _parse_path(path: str, key: str) -> list[tuple[str, int | str | None]]:
    segs = []
    parts = path.split(".")
    for part in parts:
        m = _PATH_SEGMENT.match(part)
        if not m:
            raise ConfigError(key, f"{path!r} is not a key path such as "
                                   "\"estimate.guess.be\" or \"record[0].seed\".")
        idx = m["idx"]
        segs.append((m["key"], None if idx is None else ("*" if idx == "*" else int(idx))))
    if segs[0][0] not in _SWEEP_ROOTS:
        raise ConfigError(key, f"a sweep varies keys under {list(_SWEEP_ROOTS)}; {path!r} "
                               "is not one.")
    if segs[0][0] == "record" and segs[0][1] is None:
        raise ConfigError(key, "say which record: \"record[0]....\" or \"record[*]....\".")
    if len(segs) < 2:
        raise ConfigError(key, f"{path!r} names a whole section; name a key inside it.")
    return segs


def _set_path(raw: dict[str, Any], path: str, value: Any, key: str) -> None:
    segs = _parse_path(path, key)

    def assign(node: Any, i: int) -> None:
        name, idx = segs[i]
        last = i == len(segs) - 1
        if not isinstance(node, dict):
            raise ConfigError(key, f"cannot set {path!r}: {'.'.join(s for s, _ in segs[:i])} "
                                   "is not a table.")
        if idx is None:
            if last:
                node[name] = copy.deepcopy(value)
            else:
                assign(node.setdefault(name, {}), i + 1)
            return
        seq = node.get(name)
        if isinstance(seq, dict):
            seq = node[name] = [seq]
        if not isinstance(seq, list):
            raise ConfigError(key, f"cannot set {path!r}: there is no list {name!r}.")
        targets = range(len(seq)) if idx == "*" else [idx]
        for j in targets:
            if j >= len(seq):
                raise ConfigError(key, f"{name}[{j}] does not exist; there are {len(seq)}.")
            if last:
                seq[j] = copy.deepcopy(value)
            else:
                assign(seq[j], i + 1)

    if segs[0][0] == "record" and "record" not in raw:
        raise ConfigError(key, "the configuration has no [[record]] tables to vary; write "
                               "the record out.")
    assign(raw, 0)


# ---------------------------------------------------------------------------------------
# small validators


def _kind(v: Any) -> str:
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean",
            int: "an integer", float: "a number"}.get(type(v), type(v).__name__)


def _quote(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_\-]+", k) else json.dumps(k)


def _join(key: str, k: str) -> str:
    return f"{key}.{_quote(k)}" if key else _quote(k)


def _suggest(name: str, known: Any) -> str:
    return suggest(name, known)


def _table(v: Any, key: str, allowed: Sequence[str] | None) -> dict[str, Any]:
    if not isinstance(v, Mapping):
        raise ConfigError(key or "(top level)", f"must be a table, got {_kind(v)}.")
    if allowed is not None:
        for k in v:
            if k not in allowed:
                raise ConfigError(_join(key, str(k)), f"unknown key{_suggest(k, allowed)}; "
                                                      f"expected one of {list(allowed)}.")
    return dict(v)


def _str(v: Any, key: str, choices: Sequence[str] | None = None) -> str:
    if not isinstance(v, str):
        raise ConfigError(key, f"must be a string, got {_kind(v)} {v!r}." if v is not None
                          else "is required.")
    if choices is not None and v not in choices:
        raise ConfigError(key, f"must be one of {list(choices)}, got {v!r}"
                               f"{_suggest(v, choices)}.")
    return v


def _bool(v: Any, key: str) -> bool:
    if not isinstance(v, bool):
        raise ConfigError(key, f"must be true or false, got {_kind(v)} {v!r}.")
    return v


def _float(v: Any, key: str, *, positive: bool = False, nonneg: bool = False,
           finite: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(key, f"must be a number, got {_kind(v)} {v!r}.")
    f = float(v)
    if math.isnan(f) or (finite and not math.isfinite(f)):
        raise ConfigError(key, f"must be a finite number, got {v!r}.")
    if positive and not f > 0:
        raise ConfigError(key, f"must be > 0, got {v!r}.")
    if nonneg and f < 0:
        raise ConfigError(key, f"must be >= 0, got {v!r}.")
    return f


def _int(v: Any, key: str, *, lo: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ConfigError(key, f"must be an integer, got {_kind(v)} {v!r}.")
    if lo is not None and v < lo:
        raise ConfigError(key, f"must be >= {lo}, got {v}.")
    if abs(v) > 2**62:
        raise ConfigError(key, f"{v} is too large.")
    return v


def _identifier(name: Any, key: str) -> str:
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(key, f"{name!r} is not a valid name (letters, digits, _).")
    return name


def _names(v: Any, key: str) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list):
        raise ConfigError(key, f"must be a list of names, got {_kind(v)} {v!r}.")
    out = [_str(x, f"{key}[{i}]") for i, x in enumerate(v)]
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise ConfigError(key, f"repeats the names {dup}.")
    return out


def _number_map(v: Any, key: str) -> dict[str, float]:
    t = _table(v, key, None)
    return {str(k): _float(x, _join(key, str(k))) for k, x in t.items()}


def _str_map(v: Any, key: str) -> dict[str, str]:
    t = _table(v, key, None)
    return {str(k): _str(x, _join(key, str(k))) for k, x in t.items()}


def _expr_map(v: Any, key: str, nonempty: bool = False) -> dict[str, Any]:
    t = _table(v, key, None)
    if nonempty and not t:
        raise ConfigError(key, "is empty.")
    out = {}
    for k, x in t.items():
        if isinstance(x, bool) or not isinstance(x, (str, int, float)):
            raise ConfigError(_join(key, str(k)), f"must be an expression (a string) or a "
                                                  f"number, got {_kind(x)} {x!r}.")
        out[str(k)] = x
    return out


def _channel(v: Any, key: str) -> str | int:
    if isinstance(v, bool) or not isinstance(v, (str, int)):
        raise ConfigError(key, f"must be a channel name or a column number (from 0), got "
                               f"{_kind(v)} {v!r}.")
    if isinstance(v, int) and v < 0:
        raise ConfigError(key, f"column numbers count from 0; got {v}.")
    return v


def _channel_map(v: Any, key: str) -> dict[str, str | int]:
    if isinstance(v, list):
        names = _names(v, key)
        return {n: n for n in names}
    t = _table(v, key, None)
    return {str(k): _channel(x, _join(key, str(k))) for k, x in t.items()}


def _noise(v: Any, key: str) -> float | dict[str, float]:
    if isinstance(v, Mapping):
        return {k: _float(x, _join(key, k), nonneg=True) for k, x in v.items()}
    return _float(v, key, nonneg=True)


def _weights(v: Any, key: str) -> Any:
    if isinstance(v, str):
        return _str(v, key, choices=("ml",))
    if isinstance(v, Mapping):
        return {k: _float(x, _join(key, k), nonneg=True) for k, x in v.items()}
    if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
        n = len(v)
        for i, r in enumerate(v):
            if len(r) != n:
                raise ConfigError(f"{key}[{i}]", f"has {len(r)} entries; a weight matrix is "
                                                 f"{n}x{n}.")
        return [[_float(x, f"{key}[{i}][{j}]") for j, x in enumerate(r)]
                for i, r in enumerate(v)]
    if isinstance(v, list) and v:
        return [_float(x, f"{key}[{i}]", nonneg=True) for i, x in enumerate(v)]
    raise ConfigError(key, "must be a list of numbers (one per output), a matrix, a table "
                           "of weights by output name, or \"ml\" (maximum likelihood).")


def _path(v: Any, key: str, base: Path, must_exist: bool = False) -> str:
    s = _str(v, key)
    if not s.strip():
        raise ConfigError(key, "is empty.")
    if "\x00" in s:
        raise ConfigError(key, "contains a NUL character.")
    p = Path(os.path.expandvars(os.path.expanduser(s)))
    if not p.is_absolute():
        p = base / p
    try:
        p = p.resolve()
    except (OSError, RuntimeError) as exc:
        raise ConfigError(key, f"cannot resolve {s!r}: {exc}") from None
    if must_exist and not p.is_file():
        raise ConfigError(key, f"no such file: {p}" + (f" ({s!r} relative to {base})"
                                                       if not Path(s).is_absolute() else ""))
    return str(p)


def _plain(v: Any, key: str) -> dict[str, Any]:
    """A table of TOML values kept as they are (options passed through to a function)."""
    return copy.deepcopy(_table(v, key, None))


# ---------------------------------------------------------------------------------------
# TOML output


def to_toml(data: Mapping[str, Any]) -> str:
    """Write a configuration (nested tables, lists, scalars) as TOML text.

    ``None`` values are left out (TOML has no null). :func:`tomllib.loads`
    of the text gives back the same data.
    """
    lines: list[str] = []
    _emit(lines, [], data)
    return "\n".join(lines).strip() + "\n"


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, Mapping) for x in v)


def _emit(lines: list[str], path: list[str], d: Mapping[str, Any]) -> None:
    tables, arrays = [], []
    for k, v in d.items():
        if v is None:
            continue
        if isinstance(v, Mapping):
            tables.append((k, v))
        elif _is_table_array(v):
            arrays.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in tables:
        lines.append("")
        lines.append("[" + ".".join(_toml_key(p) for p in [*path, k]) + "]")
        _emit(lines, [*path, k], v)
    for k, v in arrays:
        for item in v:
            lines.append("")
            lines.append("[[" + ".".join(_toml_key(p) for p in [*path, k]) + "]]")
            _emit(lines, [*path, k], item)


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_\-]+", k) else _toml_string(k)


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return repr(f)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, Mapping):
        items = [f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items() if x is not None]
        return "{" + ", ".join(items) + "}" if items else "{}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML.")
