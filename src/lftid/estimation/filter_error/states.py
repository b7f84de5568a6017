"""The filter's states at an estimate: predicted, corrected, the innovations and their covariance.

An :class:`~lftid.estimation.result.Estimate` of the filter error method
keeps the predicted outputs (``fitted``) and the gain; the state
trajectories of its filter are recomputed here from what it holds (the
parameters, ``F``, the initial states, the gain or ``R_m``, ``refine``),
for plots and for the turbulence the filter reconstructed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...models.base import Model
from ...record import Record
from ..result import Estimate
from .estimator import _setup
from .extended_estimator import _filter, _XPoint
from .predictor import run_filter
from .problem import _Point

__all__ = ["FilterStates", "filter_states"]

#: Most relinearizations of the extended filter along its own trajectory.
_PASSES = 20


@dataclass(frozen=True)
class FilterStates:
    """The filter over one record at an estimate.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    x_pred, x_filt : ndarray, shape (N, n)
        Predicted ``x~_k`` and corrected ``x^_k`` states.
    y_pred : ndarray, shape (N, r)
        Predicted outputs.
    innovations : ndarray, shape (N, r)
        ``z_k - y_pred_k``.
    S : ndarray, shape (N, r, r)
        Innovation covariance at each sample (the steady-state filter's ``R``
        repeated, or the extended filter's ``S_k``).
    P : ndarray, shape (N, n, n), or None
        The extended filter's prediction-error covariance ``P_k``; None for
        the steady-state filter.
    """

    t: np.ndarray
    x_pred: np.ndarray
    x_filt: np.ndarray
    y_pred: np.ndarray
    innovations: np.ndarray
    S: np.ndarray
    P: np.ndarray | None = None


def filter_states(model: Model, estimate: Estimate, records: Record | Sequence[Record]
                  ) -> list[FilterStates]:
    """Run the estimate's filter over its records again and return its states.

    Parameters
    ----------
    model : Model
        The model that was estimated.
    estimate : Estimate
        A filter error estimate (``noise="process"``), steady-state,
        extended or second-order (``options["gain"]``).
    records : Record or sequence of Record
        The records it was estimated from, in the same order.

    Returns
    -------
    list of FilterStates
        One per record.

    Raises
    ------
    ValueError
        ``estimate`` is not a filter error estimate, or the records do not
        match it (their number, or their outputs).
    """
    opts = estimate.options
    if opts.get("noise") != "process":
        raise ValueError("`estimate` is not a filter error estimate (noise='process'); its "
                         "residuals are the output errors of `estimate.fitted`.")
    recs = [records] if isinstance(records, Record) else list(records)
    if len(recs) != len(estimate.x0):
        raise ValueError(f"`records` holds {len(recs)} records; the estimate was made from "
                         f"{len(estimate.x0)}.")
    F = np.asarray(opts["process_noise"], dtype=float)
    s = _setup(model, recs, None, F if np.any(F) else np.zeros_like(F), False, "none",
               int(opts.get("refine", 2)))
    w = model.parameter_vector(estimate.params, "estimate.params")
    pt = _Point(w, F, [np.asarray(x, dtype=float) for x in estimate.x0])
    K = np.asarray(estimate.gain, dtype=float)
    runs = [run_filter(model, w, x0, K, grid, ev, y) for x0, grid, ev, y in
            zip(pt.x0, s.grids, s.evs, s.ys, strict=True)]
    R = np.asarray(estimate.noise_covariance, dtype=float)
    gain = opts.get("gain", "steady")
    if gain == "steady":
        return [FilterStates(rec.t, r.x_pred, r.x_filt, r.y_pred, r.nu,
                             np.broadcast_to(R, (rec.t.size, *R.shape)).copy())
                for rec, r in zip(recs, runs, strict=True)]
    q = _XPoint(pt, np.diag(R).copy())
    so = gain == "second-order"
    fs = _filter(s, q, runs, False, so)
    for _ in range(_PASSES):  # along its own trajectory: the extended filter
        new = _filter(s, q, [f.run for f in fs], False, so)
        change = max(float(np.max(np.abs(a.run.x_pred - b.run.x_pred)))
                     for a, b in zip(new, fs, strict=True))
        scale = max(float(np.max(np.abs(f.run.x_pred))) for f in new)
        fs = new
        if change <= 1e-13 * max(scale, 1e-300):
            break
    return [FilterStates(rec.t, f.run.x_pred, f.run.x_filt, f.run.y_pred, f.run.nu, f.gain.S,
                         f.gain.P) for rec, f in zip(recs, fs, strict=True)]
