"""Records: sampled inputs and, when measured, outputs, with named channels."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from itertools import pairwise
from typing import Any

import numpy as np

from .names import check_names, shown

__all__ = ["GAP_FACTOR", "INTERPOLATIONS", "LARGEST_SAMPLE", "Record", "find_gaps", "maneuvers",
           "too_large"]

#: Rules for the input between samples.
INTERPOLATIONS = ("linear", "zoh")

#: The largest magnitude a sample of an input or output may have. The cost
#: squares the residuals and the integration multiplies the inputs by the
#: model's coefficients: past about 1e154 a square overflows, so a value
#: beyond this (a 1e308 fill value, a unit slip) is refused where the data
#: are read, not found later as "the trajectory diverged".
LARGEST_SAMPLE = 1e150


def too_large(values: np.ndarray) -> np.ndarray:
    """Where the finite ``values`` exceed :data:`LARGEST_SAMPLE` in magnitude (a boolean mask)."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(values) & (np.abs(values) > LARGEST_SAMPLE)


#: A record is one maneuver: a sample interval longer than this many times the
#: record's median interval is a gap between maneuvers, which no integration
#: may cross (one RK4 step over it, or a step on interpolated inputs, would be
#: silently wrong). ``max_gap`` overrides it.
GAP_FACTOR = 5.0


def find_gaps(t: np.ndarray, max_gap: float | str | None = "auto") -> np.ndarray:
    """Indices ``i`` where ``t[i + 1] - t[i]`` is a gap between maneuvers.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Strictly increasing sample times [s].
    max_gap : float, "auto" or None
        The longest sample interval that is not a gap [s]; ``"auto"``:
        :data:`GAP_FACTOR` times the median interval; ``None``: no gaps.

    Raises
    ------
    ValueError
        ``max_gap`` none of these, or not positive.
    """
    if not (max_gap is None or max_gap == "auto" or (
            isinstance(max_gap, int | float) and not isinstance(max_gap, bool) and max_gap > 0)):
        raise ValueError(f"`max_gap` must be a positive number of seconds, 'auto' or None, "
                         f"got {max_gap!r}.")
    dt = np.diff(t)
    if max_gap is None or dt.size == 0:
        return np.zeros(0, dtype=int)
    limit = GAP_FACTOR * float(np.median(dt)) if max_gap == "auto" else float(max_gap)
    return np.flatnonzero(dt > limit)


class Record:
    """One experiment (maneuver): sample times, inputs and measured outputs.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing sample times [s]; need not be uniform.
    u : array_like, shape (N, m) or (N,), or callable, optional
        Input samples, or a function ``u(t)`` of an array of times (shape
        (K,)) returning shape (K, m). Default: no input.
    y : array_like, shape (N, r) or (N,), optional
        Measured outputs at the sample times.
    inputs, outputs : sequence of str, optional
        Channel names (default ``u1..``, ``y1..``).
    interpolation : {"linear", "zoh"}
        Input between samples: linear, or zero-order hold (the value at a
        sample applies from that sample on, so a step at the first sample
        acts from ``t0``). Ignored for a callable ``u``.
    missing : {"error", "drop"}
        What a NaN in ``y`` means: an error (default), or a missing
        measurement left out of the cost.
    n_inputs : int, optional
        Number of channels of a callable ``u`` (default: evaluated once).
    units : mapping of str to str, optional
        Units of the channels, by name (kept for reports).
    name : str, optional
        Name of the record (maneuver).
    max_gap : float, "auto" or None
        The longest sample interval [s] a record may hold (``"auto"``:
        :data:`GAP_FACTOR` times the median interval; ``None``: any). A
        longer one is a gap between maneuvers and is refused, naming it:
        :func:`maneuvers` splits such data into one record per maneuver.
    """

    def __init__(self, t: object, u: object = None, y: object = None, *,
                 inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                 interpolation: str = "linear", missing: str = "error",
                 n_inputs: int | None = None, units: Mapping[str, str] | None = None,
                 name: str | None = None, max_gap: float | str | None = "auto"):
        t_arr = np.asarray(t, dtype=float)
        if t_arr.ndim != 1 or t_arr.size < 2:
            raise ValueError(f"`t` must be 1-D with at least 2 samples, got shape {t_arr.shape}.")
        if not np.all(np.isfinite(t_arr)):
            i = int(np.flatnonzero(~np.isfinite(t_arr))[0])
            raise ValueError(f"`t` has a non-finite value at index {i}.")
        dt = np.diff(t_arr)
        if np.any(dt <= 0):
            i = int(np.flatnonzero(dt <= 0)[0])
            kind = "duplicated" if dt[i] == 0 else "decreasing"
            raise ValueError(f"`t` must be strictly increasing; it is {kind} at index {i + 1} "
                             f"(t[{i + 1}] = {shown(t_arr[i + 1])} follows t[{i}] = "
                             f"{shown(t_arr[i])}).")
        _check_gaps(t_arr, max_gap)
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"`interpolation` must be one of {INTERPOLATIONS}, "
                             f"got {interpolation!r}.")
        if missing not in ("error", "drop"):
            raise ValueError(f"`missing` must be 'error' or 'drop', got {missing!r}.")
        self.t = t_arr
        self.t.setflags(write=False)
        self.max_gap = max_gap
        N = t_arr.size
        self.interpolation = interpolation
        self._u_fun: Callable | None = None
        if callable(u):
            self._u_fun = u
            probe = self._call_u(t_arr[:1])
            m = probe.shape[1] if n_inputs is None else int(n_inputs)
            if probe.shape[1] != m:
                raise ValueError(f"`u` returns {probe.shape[1]} channels; `n_inputs` is {m}.")
            self.u = self._call_u(t_arr)
        else:
            if u is None:
                u_arr = np.zeros((N, 0 if inputs is None else len(inputs)))
                if u_arr.shape[1]:
                    raise ValueError("`inputs` names channels but `u` is missing.")
            else:
                u_arr = _as_channels(u, N, "u")
            self.u = u_arr
        self.input_names = check_names(inputs, self.u.shape[1], "u", "inputs")
        if not np.all(np.isfinite(self.u)):
            i, j = np.argwhere(~np.isfinite(self.u))[0]
            raise ValueError(f"`u` has a non-finite sample at index {i} (t = {t_arr[i]:g} s)"
                             f", channel {j} (input {self.input_names[j]!r}): "
                             f"{shown(self.u[i, j])}.")
        _check_magnitude(self.u, t_arr, "u", "input", self.input_names)
        self.u.setflags(write=False)
        if y is None:
            self.y = None
            self.mask = None
            self.output_names = check_names(outputs, len(outputs or ()), "y", "outputs")
        else:
            y_arr = _as_channels(y, N, "y")
            names = check_names(outputs, y_arr.shape[1], "y", "outputs")
            if np.any(np.isinf(y_arr)):
                i, j = np.argwhere(np.isinf(y_arr))[0]
                raise ValueError(f"`y` has an infinite sample at index {i} (t = {t_arr[i]:g} s),"
                                 f" channel {j} (output {names[j]!r}): {shown(y_arr[i, j])}.")
            nan = np.isnan(y_arr)
            if np.any(nan) and missing == "error":
                i, j = np.argwhere(nan)[0]
                raise ValueError(f"`y` has a NaN sample at index {i} (t = {t_arr[i]:g} s), "
                                 f"channel {j} (output {names[j]!r}); pass missing='drop' to "
                                 "leave such samples out of the cost.")
            _check_magnitude(y_arr, t_arr, "y", "output", names)
            self.y = y_arr
            self.y.setflags(write=False)
            self.mask = ~nan
            self.mask.setflags(write=False)
            self.output_names = names
        self.units = dict(units or {})
        self.name = name or "record"

    def _call_u(self, tq: np.ndarray) -> np.ndarray:
        val = np.asarray(self._u_fun(tq), dtype=float)
        if val.ndim == 1:
            val = val.reshape(-1, 1) if val.shape[0] == tq.shape[0] else val.reshape(1, -1)
        if val.shape[0] != tq.shape[0]:
            raise ValueError(f"the input function `u` returned shape {val.shape} for "
                             f"{tq.shape[0]} times; expected ({tq.shape[0]}, m).")
        if not np.all(np.isfinite(val)):
            raise ValueError("the input function `u` returned non-finite values.")
        big = too_large(val)
        if np.any(big):
            i, j = np.argwhere(big)[0]
            raise ValueError(f"the input function `u` returned {shown(val[i, j])} at t = "
                             f"{tq[i]:g} s, channel {j}: beyond {LARGEST_SAMPLE:g} in "
                             "magnitude, which overflows the integration and the cost.")
        return val

    # -- properties -------------------------------------------------------------

    @property
    def input_function(self) -> Callable | None:
        """The callable ``u(t)`` the record was given, or None for sampled inputs."""
        return self._u_fun

    @property
    def n_samples(self) -> int:
        return self.t.size

    @property
    def n_inputs(self) -> int:
        return self.u.shape[1]

    @property
    def n_outputs(self) -> int:
        return 0 if self.y is None else self.y.shape[1]

    @property
    def has_discontinuous_input(self) -> bool:
        """True for a zero-order hold: inputs may jump at the samples."""
        return self._u_fun is None and self.interpolation == "zoh" and self.n_inputs > 0

    # -- evaluation ---------------------------------------------------------------

    def input_at(self, tq: object, side: str = "right") -> np.ndarray:
        """Inputs at arbitrary times, shape (K, m).

        Parameters
        ----------
        tq : array_like, shape (K,)
            Times [s], inside ``[t0, tN]`` (outside: held at the end values).
        side : {"right", "left"}
            At a sample time of a zero-order hold, the value after
            (``"right"``) or before (``"left"``) the jump.
        """
        tq = np.atleast_1d(np.asarray(tq, dtype=float))
        if self._u_fun is not None:
            return self._call_u(tq)
        m = self.n_inputs
        if m == 0:
            return np.zeros((tq.size, 0))
        if self.interpolation == "linear":
            return np.column_stack([np.interp(tq, self.t, self.u[:, j]) for j in range(m)])
        idx = np.searchsorted(self.t, tq, side=side) - (1 if side == "right" else 0)
        if side == "left":
            idx = idx - 1
            idx[tq <= self.t[0]] = 0
        idx = np.clip(idx, 0, self.n_samples - 1)
        return self.u[idx]

    def with_outputs(self, y: object, outputs: Sequence[str] | None = None) -> Record:
        """A copy of this record with the given measured outputs."""
        return Record(self.t, self.u if self._u_fun is None else self._u_fun, y,
                      inputs=self.input_names, outputs=outputs or self.output_names or None,
                      interpolation=self.interpolation, units=self.units, name=self.name,
                      missing="drop", max_gap=self.max_gap)

    def __repr__(self) -> str:
        return (f"Record(name={self.name!r}, samples={self.n_samples}, t=[{self.t[0]:g}, "
                f"{self.t[-1]:g}] s, inputs={list(self.input_names)}, "
                f"outputs={list(self.output_names)}, interpolation={self.interpolation!r})")


def _check_magnitude(arr: np.ndarray, t: np.ndarray, name: str, kind: str,
                     channels: Sequence[str]) -> None:
    """Refuse a finite sample beyond :data:`LARGEST_SAMPLE`, naming where it is."""
    big = too_large(arr)
    if np.any(big):
        i, j = np.argwhere(big)[0]
        raise ValueError(f"`{name}` has an absurdly large sample {shown(arr[i, j])} at index {i} "
                         f"(t = {t[i]:g} s), channel {j} ({kind} {channels[j]!r}): beyond "
                         f"{LARGEST_SAMPLE:g} in magnitude it overflows the integration and "
                         f"the cost; check the data there (a fill value, a unit) "
                         f"({int(big.sum())} such sample(s) in all).")


def _as_channels(value: object, N: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be numeric, got {type(value).__name__}.") from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.shape[0] != N:
        raise ValueError(f"`{name}` must have shape ({N}, channels) to match `t` with {N} "
                         f"samples, got {arr.shape}.")
    return arr


def _check_gaps(t: np.ndarray, max_gap: float | str | None) -> None:
    gaps = find_gaps(t, max_gap)
    if gaps.size:
        i = int(gaps[0])
        dt = np.diff(t)
        median = float(np.median(dt))
        limit = (f"{GAP_FACTOR:g} times the median sample interval of {median:g} s"
                 if max_gap == "auto" else f"max_gap = {max_gap:g} s")
        raise ValueError(
            f"`t` has a gap of {dt[i]:g} s between t[{i}] = {t[i]:g} s and t[{i + 1}] = "
            f"{t[i + 1]:g} s ({gaps.size} gap{'s' if gaps.size > 1 else ''} longer than {limit}):"
            " a record is one maneuver and is never integrated across a gap; split the data "
            "with lftid.maneuvers(t, u, y, ...) (or load_record(..., gaps='split')), one record "
            "and initial state per maneuver, or pass max_gap=None to integrate across it.")


def maneuvers(t: object, u: object = None, y: object = None, *,
              max_gap: float | str = "auto", name: str | None = None,
              **kwargs: Any) -> list[Record]:
    """Split sampled data at its gaps: one :class:`Record` per maneuver.

    Parameters
    ----------
    t, u, y
        As for :class:`Record` (``u`` an array, not a function).
    max_gap : float or "auto"
        The longest sample interval within a maneuver [s] (see
        :func:`find_gaps`).
    name : str, optional
        The records are named ``"<name> 1"``, ``"<name> 2"``, ... (one
        maneuver: ``name``).
    **kwargs
        Passed to each :class:`Record` (``inputs``, ``outputs``, ``units``, ...).

    Returns
    -------
    list of Record
        In time order; estimate them together, each with its own initial state.

    Raises
    ------
    ValueError
        A maneuver of fewer than two samples, or as :class:`Record`.
    """
    if callable(u):
        raise TypeError("`u` must be sampled (an array) to be split at gaps.")
    t_arr = np.asarray(t, dtype=float)
    if t_arr.ndim != 1 or t_arr.size < 2:
        raise ValueError(f"`t` must be 1-D with at least 2 samples, got shape {t_arr.shape}.")
    dt = np.diff(t_arr)
    if np.any(~np.isfinite(dt)) or np.any(dt <= 0):
        Record(t_arr, max_gap=None)  # the time checks' own message
    cuts = find_gaps(t_arr, max_gap) + 1
    bounds = [0, *cuts.tolist(), t_arr.size]
    u_arr = None if u is None else np.asarray(u, dtype=float)
    y_arr = None if y is None else np.asarray(y, dtype=float)
    out = []
    for k, (a, b) in enumerate(pairwise(bounds)):
        if b - a < 2:
            raise ValueError(f"maneuver {k + 1} of {len(bounds) - 1} holds one sample "
                             f"(t = {t_arr[a]:g} s) between gaps: drop it or lower max_gap.")
        label = name if len(bounds) == 2 else f"{name or 'maneuver'} {k + 1}"
        out.append(Record(t_arr[a:b], None if u_arr is None else u_arr[a:b],
                          None if y_arr is None else y_arr[a:b], name=label,
                          max_gap=None, **kwargs))
    return out

