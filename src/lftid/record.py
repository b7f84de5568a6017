"""Records: sampled inputs and, when measured, outputs, with named channels."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from .names import check_names, shown

__all__ = ["INTERPOLATIONS", "LARGEST_SAMPLE", "Record", "too_large"]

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
    """

    def __init__(self, t: object, u: object = None, y: object = None, *,
                 inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                 interpolation: str = "linear", missing: str = "error",
                 n_inputs: int | None = None, units: Mapping[str, str] | None = None,
                 name: str | None = None):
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
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"`interpolation` must be one of {INTERPOLATIONS}, "
                             f"got {interpolation!r}.")
        if missing not in ("error", "drop"):
            raise ValueError(f"`missing` must be 'error' or 'drop', got {missing!r}.")
        self.t = t_arr
        self.t.setflags(write=False)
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
                      missing="drop")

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
