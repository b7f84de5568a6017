"""The result of an estimation: :class:`Estimate`, with a lossless JSON form."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = ["SCHEMA_VERSION", "Attempt", "Estimate", "Flag", "StepRecord", "jsonable", "x0_label"]

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Flag:
    """A poorly determined component (or pair) of the estimate.

    Attributes
    ----------
    kind : str
        ``"not_identifiable"`` (components in a null direction of V: the data
        do not determine them), ``"relative_error"`` (a standard error above
        a fraction of the estimate), ``"correlation"`` (a pair with
        ``|correlation|`` above the threshold) or ``"text"`` (a flag read
        from a result written before flags had a structure: only its text is
        known).
    components : tuple of str
        The labels it concerns (one, the correlated pair, or those V does not
        determine).
    values : tuple of float
        Its numbers: ``(rank of V, its size)`` for ``"not_identifiable"``,
        ``(standard error, estimate)`` for ``"relative_error"``,
        ``(correlation,)`` for ``"correlation"``.
    text : str
        The flag in words.

    Notes
    -----
    ``str(flag)`` is its text and ``"a and b" in flag`` searches the text,
    so code written when flags were strings keeps working.
    """

    kind: str
    components: tuple[str, ...]
    values: tuple[float, ...]
    text: str

    def __str__(self) -> str:
        return self.text

    def __contains__(self, part: str) -> bool:
        return part in self.text

    @classmethod
    def not_identifiable(cls, labels: tuple[str, ...], rank: int, size: int) -> Flag:
        names = ", ".join(labels)
        what = (f"{names} is not identifiable: the data do not determine it"
                if len(labels) == 1 else
                f"{names} are not identifiable: the data determine at most a combination "
                "of them")
        return cls("not_identifiable", tuple(labels), (float(rank), float(size)),
                   f"{what} (V has rank {rank} of {size}); standard error unbounded")

    @classmethod
    def relative_error(cls, label: str, se: float, value: float) -> Flag:
        return cls("relative_error", (label,), (float(se), float(value)),
                   f"{label}: standard error {se:.3g} is {100 * se / abs(value):.0f}% of the "
                   f"estimate {value:.4g}")

    @classmethod
    def correlation(cls, first: str, second: str, rho: float) -> Flag:
        return cls("correlation", (first, second), (float(rho),),
                   f"{first} and {second} are correlated ({rho:+.3f}); the data hardly tell "
                   "them apart")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "components": list(self.components),
                "values": list(self.values), "text": self.text}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | str) -> Flag:
        """A flag from :meth:`to_dict`, or a text-only one from a plain string."""
        if isinstance(d, str):
            return cls("text", (), (), d)
        return cls(str(d["kind"]), tuple(d["components"]), tuple(float(v) for v in d["values"]),
                   str(d["text"]))


@dataclass(frozen=True)
class Attempt:
    """One stage of the automatic strategy (:mod:`lftid.estimation.strategy`).

    Attributes
    ----------
    name : str
        ``"plain"``, ``"aided"`` or ``"restart k"``.
    aids : str
        The aids it ran with, in words (``"none"`` for the plain procedure).
    status, message : str
        How it ended.
    n_steps, n_simulations : int
        Its linear solves and nonlinear simulations.
    cost : float
        ``J/N`` of the re-simulated model where it ended.
    guess, params : dict of str to float
        Where it started and ended.
    """

    name: str
    aids: str
    status: str
    message: str
    n_steps: int
    n_simulations: int
    cost: float
    guess: dict[str, float]
    params: dict[str, float]


@dataclass(frozen=True)
class StepRecord:
    """One linear least-squares step.

    Attributes
    ----------
    step : int
        1-based count of linear solves.
    iteration : int
        1-based iteration of the procedure.
    stage : int
        Step within the iteration (1 .. steps per iteration).
    params : dict of str to float
        All parameters after the step.
    x0 : list of list of float
        Initial states of each record after the step.
    cost : float
        ``J/N`` of the linear solution (eq. 30).
    rcond : float
        Rcond of V (1-norm, as the paper reports).
    rcond_scaled : float
        Rcond of V scaled to unit diagonal.
    time : float
        Wall-clock seconds since the start of the estimation.
    det_r : float
        ``det(R)`` of the linear solution's residuals, ``R`` diagonal: the
        cost of maximum-likelihood estimation.
    """

    step: int
    iteration: int
    stage: int
    params: dict[str, float]
    x0: list[list[float]]
    cost: float
    rcond: float
    rcond_scaled: float
    time: float
    det_r: float = float("nan")


@dataclass(frozen=True)
class Estimate:
    """Result of :func:`lftid.estimate`.

    Attributes
    ----------
    params : dict of str to float
        All parameters at the estimate (fixed ones at the values given).
    x0 : list of ndarray, each shape (n,)
        Initial state of each record.
    free_parameters : list of str
        The estimated parameters.
    free_states : list of list of str
        The estimated initial states of each record.
    converged : bool
        Whether the stopping rule was met.
    status : Status
        ``"converged"``, ``"max_steps"``, ``"diverged"``, ``"stalled"``,
        ``"singular"`` or ``"failed"`` (a :class:`lftid.status.Status`, equal
        to those strings).
    message : str
        Why the iteration stopped, in words.
    method : str
        Name of the procedure.
    n_steps, n_iterations : int
        Linear least-squares solves, and iterations of the procedure.
    history : list of StepRecord
        Every step.
    cost : float
        ``J/N`` of the nonlinear model re-simulated at the estimate.
    cost_initial : float
        ``J/N`` of the nonlinear model at the initial guesses.
    n_samples : int
        Samples summed over the records (the ``N`` of ``J/N``).
    state_names, output_names : list of str
    guess : dict of str to float
        The initial guesses.
    fitted : list of ndarray
        Model outputs of each record at the estimate, shape (N_r, r).
    options : dict
        The estimation options, for repeating the run.
    labels : list of str
        The estimated components of ``z0``: parameter names, then
        ``"x0[record].state"``; the order of ``covariance`` and ``correlation``.
    covariance : ndarray, shape (c, c)
        Covariance of the estimate (Cramer-Rao bound, see
        :mod:`lftid.estimation.covariance`); NaN when it could not be formed.
    standard_errors : dict of str to float
        Square roots of its diagonal, by label; infinite for a component the
        data do not determine (its ``"not_identifiable"`` flag).
    correlation : ndarray, shape (c, c)
    noise_covariance : ndarray, shape (r, r)
        Measurement-noise covariance ``R`` estimated from the residuals (diagonal).
    det_r : float
        ``det(R)`` at the estimate with maximum-likelihood weighting, else NaN.
    flags : list of Flag
        Poorly determined parameters: components V does not determine, large
        relative standard errors and ``|correlation| > 0.95``, each with the
        components it concerns; the summary stars exactly those components.
    warnings : list of str
        Other things to know (low Rcond of V, the automatic choice of states).
    n_simulations : int
        Nonlinear simulations run (the start, the line searches of the aids,
        the final re-simulation): the cost of globalization.
    attempts : list of Attempt
        With ``aids="auto"``: each stage the strategy ran (the plain
        procedure, the aided one, restarts), in order. The counts and the
        history above include all of them. Empty for ``aids="none"`` and
        for explicitly given aids.
    process_noise : dict of str to float
        The filter error method (``noise="process"``): the estimated entries
        of the process-noise matrix ``F`` by label (``F[state]``); empty for
        output error. ``noise_covariance`` is then the innovation covariance
        (with ``options["gain"]`` "extended" or "second-order": the measurement-noise
        covariance, its variances among ``labels`` as ``R[output]``).
    gain : ndarray, shape (n, r)
        The filter error method's steady-state gain at the estimate (the
        extended filter's mean gain); empty for output error.
    """

    params: dict[str, float]
    x0: list[np.ndarray]
    free_parameters: list[str]
    free_states: list[list[str]]
    converged: bool
    status: str
    message: str
    method: str
    n_steps: int
    n_iterations: int
    history: list[StepRecord]
    cost: float
    cost_initial: float
    n_samples: int
    state_names: list[str]
    output_names: list[str]
    guess: dict[str, float]
    fitted: list[np.ndarray] = field(repr=False)
    options: dict[str, Any] = field(default_factory=dict, repr=False)
    labels: list[str] = field(default_factory=list, repr=False)
    covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    standard_errors: dict[str, float] = field(default_factory=dict)
    correlation: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    noise_covariance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    det_r: float = float("nan")
    flags: list[Flag] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    n_simulations: int = 0
    attempts: list[Attempt] = field(default_factory=list)
    process_noise: dict[str, float] = field(default_factory=dict)
    gain: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    # -- views ------------------------------------------------------------------

    @property
    def parameter_history(self) -> dict[str, np.ndarray]:
        """Each parameter after every step, including the guess: shape (n_steps + 1,)."""
        return {k: np.array([self.guess[k]] + [h.params[k] for h in self.history])
                for k in self.params}

    def record_params(self, record: int = 0) -> dict[str, float]:
        """The model's parameters as record ``record`` (its index) was fitted with.

        With per-record parameters (``estimate(..., per_record=...)``) a
        record's own copies stand for them, so that the result can be
        simulated with the model: ``simulate(model, est.record_params(r),
        est.x0[r], records[r])``. Without, ``params`` itself.
        """
        table = self.options.get("record_parameters")
        if not table:
            return dict(self.params)
        if not 0 <= record < len(table):
            raise ValueError(f"`record` = {record}: the estimate has {len(table)} records.")
        return {k: self.params[g] for k, g in table[record].items()}

    def summary(self) -> str:
        """A printable table of guesses, estimates and standard errors, with flags."""
        method = self.method + (", filter error" if self.process_noise else "")
        lines = [f"lftid estimate ({method}): {self.status}; {self.message}",
                 f"  steps {self.n_steps}, iterations {self.n_iterations}, J/N "
                 f"{self.cost:.6g} (initial {self.cost_initial:.6g})"
                 + (f", det(R) {self.det_r:.6g}" if np.isfinite(self.det_r) else ""),
                 f"  {'parameter':<16}{'guess':>15}{'estimate':>16}{'std. error':>12}"
                 f"{'rel.':>8}"]
        flagged = {c for f in self.flags for c in f.components}

        def row(label: str, guess: str, value: float) -> str:
            se = self.standard_errors.get(label, float("nan"))
            rel = abs(se / value) if value else float("nan")
            mark = " *" if label in flagged else ""
            return (f"  {label:<16}{guess:>15}{value:>16.8g}{se:>12.3g}"
                    f"{100 * rel:>7.1f}%{mark}")

        for k, v in self.params.items():
            if k in self.free_parameters:
                lines.append(row(k, f"{self.guess[k]:.8g}", v))
            else:
                lines.append(f"  {k:<16}{self.guess[k]:>15.8g}{v:>16.8g}{'(fixed)':>12}")
        for r, names in enumerate(self.free_states):
            for nm in names:
                lines.append(row(x0_label(r, nm), "",
                                 float(self.x0[r][self.state_names.index(nm)])))
        for k, v in self.process_noise.items():
            if k in self.labels:
                lines.append(row(k, f"{self.guess.get(k, float('nan')):.8g}", v))
            else:  # fixed by the caller, or dropped where it vanished
                lines.append(f"  {k:<16}{self.guess.get(k, float('nan')):>15.8g}{v:>16.8g}"
                             f"{'(fixed)':>12}")
        extended = self.options.get("gain") in ("extended", "second-order")
        if extended:  # the extended filter's measurement-noise variances are unknowns
            R = np.asarray(self.noise_covariance)
            for i, o in enumerate(self.output_names):
                lines.append(row(f"R[{o}]", "", float(R[i, i])))
        if self.process_noise and not extended:
            R = np.asarray(self.noise_covariance)
            lines.append("  R (innovation covariance): diag [" + ", ".join(
                f"{v:.6g}" for v in np.diag(R)) + "]" + ("" if np.allclose(R, np.diag(
                    np.diag(R))) else " (full)"))
        for f in self.flags:
            lines.append(f"  * {f}")
        if len(self.attempts) > 1:
            lines.append("  strategy (aids='auto'): " + "; ".join(
                f"{a.name} ({a.aids}) {a.status} in {a.n_steps} steps" for a in self.attempts))
        forced = self.options.get("measured_states")
        if forced:  # lftid.estimation.measured
            lines.append("  measured states, fed in from their channels: " + ", ".join(
                s if c == s else f"{s} <- {c}" for s, c in forced.items()))
        for wmsg in self.warnings:
            lines.append(f"  note: {wmsg}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    # -- serialisation ---------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; floats are kept exactly (``repr`` round-trip)."""
        d = {
            "schema": "lftid.estimate",
            "schema_version": SCHEMA_VERSION,
            "params": dict(self.params),
            "x0": [np.asarray(v).tolist() for v in self.x0],
            "free_parameters": list(self.free_parameters),
            "free_states": [list(s) for s in self.free_states],
            "converged": bool(self.converged),
            "status": self.status,
            "message": self.message,
            "method": self.method,
            "n_steps": int(self.n_steps),
            "n_iterations": int(self.n_iterations),
            "history": [asdict(h) for h in self.history],
            "cost": float(self.cost),
            "cost_initial": float(self.cost_initial),
            "n_samples": int(self.n_samples),
            "state_names": list(self.state_names),
            "output_names": list(self.output_names),
            "guess": dict(self.guess),
            "fitted": [np.asarray(f).tolist() for f in self.fitted],
            "options": jsonable(self.options),
            "labels": list(self.labels),
            "covariance": np.asarray(self.covariance).tolist(),
            "standard_errors": dict(self.standard_errors),
            "correlation": np.asarray(self.correlation).tolist(),
            "noise_covariance": np.asarray(self.noise_covariance).tolist(),
            "det_r": float(self.det_r),
            # the text, as every reader of result.json has known it; the structure beside
            "flags": [str(f) for f in self.flags],
            "flag_details": [f.to_dict() for f in self.flags],
            "warnings": list(self.warnings),
            "n_simulations": int(self.n_simulations),
            "attempts": [asdict(a) for a in self.attempts],
            "process_noise": dict(self.process_noise),
            "gain": np.asarray(self.gain).tolist(),
        }
        return d

    def to_json(self, indent: int | None = 1) -> str:
        """JSON text; non-finite numbers are written as ``NaN``/``Infinity``."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Estimate:
        if d.get("schema") != "lftid.estimate":
            raise ValueError("not an lftid estimate: the `schema` key is missing or wrong.")
        if d.get("schema_version", 0) > SCHEMA_VERSION:
            raise ValueError(f"estimate schema version {d['schema_version']} is newer than "
                             f"this lftid understands ({SCHEMA_VERSION}).")
        return cls(
            params=dict(d["params"]), x0=[np.array(v, dtype=float) for v in d["x0"]],
            free_parameters=list(d["free_parameters"]),
            free_states=[list(s) for s in d["free_states"]], converged=bool(d["converged"]),
            status=d["status"], message=d["message"], method=d["method"],
            n_steps=int(d["n_steps"]), n_iterations=int(d["n_iterations"]),
            history=[StepRecord(**h) for h in d["history"]], cost=float(d["cost"]),
            cost_initial=float(d["cost_initial"]), n_samples=int(d["n_samples"]),
            state_names=list(d["state_names"]), output_names=list(d["output_names"]),
            guess=dict(d["guess"]),
            fitted=[np.array(f, dtype=float) for f in d["fitted"]],
            options=dict(d.get("options", {})), labels=list(d["labels"]),
            covariance=_matrix(d["covariance"], len(d["labels"])),
            standard_errors=dict(d["standard_errors"]),
            correlation=_matrix(d["correlation"], len(d["labels"])),
            noise_covariance=_matrix(d["noise_covariance"], len(d["output_names"])),
            det_r=float(d["det_r"]), flags=_flags(d), warnings=list(d["warnings"]),
            n_simulations=int(d.get("n_simulations", 0)),
            attempts=[Attempt(**a) for a in d.get("attempts", [])],
            process_noise=dict(d.get("process_noise", {})),
            gain=np.array(d.get("gain", []), dtype=float).reshape(
                (len(d["state_names"]), len(d["output_names"])) if d.get("gain") else (0, 0)))

    @classmethod
    def from_json(cls, text: str) -> Estimate:
        return cls.from_dict(json.loads(text))


def x0_label(record: int, state: str) -> str:
    """Label of an estimated initial state: ``x0[record].state``."""
    return f"x0[{record}].{state}"


def _flags(d: Mapping[str, Any]) -> list[Flag]:
    """The flags of a stored estimate; text-only ones from a file written before their
    structure (or one whose details do not match its texts)."""
    details = d.get("flag_details")
    texts = list(d.get("flags", []))
    if isinstance(details, list) and [x.get("text") for x in details
                                      if isinstance(x, Mapping)] == texts:
        return [Flag.from_dict(x) for x in details]
    return [Flag.from_dict(t) for t in texts]


def _matrix(rows: list, n: int) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(n, n)


def jsonable(obj: Any) -> Any:
    """Plain JSON types for nested options: arrays to lists, numpy scalars to
    Python ones, anything else by its ``repr``."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return repr(obj)
