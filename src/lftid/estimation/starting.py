"""The first trajectory of the iteration (MATH.md section 3, "Start").

By default it is the nonlinear simulation at the initial guesses, as in the
paper. Where outputs observe states directly, the trajectory of those states
may instead be taken from the measurements (``start="measured"``) or blended
with the simulation (``start=Blend(beta)``): a quasi-linearization iterate is
a whole trajectory, so it can start from data, which keeps the first
linearization sensible when the guesses give an unstable or diverging
simulation.
"""

from __future__ import annotations

import numpy as np

from ..simulate import integrate_fixed
from .globalization import Blend, observed_states

__all__ = ["StartFailed", "starting_trajectories"]


class StartFailed(RuntimeError):
    """The simulation at the guesses failed and nothing may stand in for it."""


def starting_trajectories(problem, w: np.ndarray, start: object
                          ) -> tuple[list[np.ndarray], str]:
    """Set each record's first trajectory (``rp.x``).

    Returns
    -------
    fitted : list of ndarray
        Each record's model outputs at its samples along that trajectory.
    note : str
        What the start did besides simulating (empty if nothing).

    Raises
    ------
    StartFailed
        The simulation failed and neither measured states nor segment
        continuity can replace it.
    """
    model = problem.model
    if start == "simulation":
        beta = 0.0
    elif start == "measured":
        beta = 1.0
    elif isinstance(start, Blend):
        beta = start.beta
    else:
        raise ValueError(f"`start` must be 'simulation', 'measured' or a Blend, got {start!r}.")
    observed = observed_states(model, w, model.n_inputs) if beta > 0 else {}
    if beta > 0 and not observed:
        raise ValueError("`start` asks for measured states, but no output of the model is "
                         "one of its states.")
    note = ""
    fitted = []
    tolerant = beta == 1.0 or bool(problem.continuity)
    for rp in problem.records:
        x_nodes, x_mids, ok, msg = integrate_fixed(model, w, rp.x0, rp.grid, rp.ev)
        problem.n_simulations += 1
        if not ok and not tolerant:
            raise StartFailed(f"record {rp.record.name!r}: {msg}")
        if not ok:
            # The simulation diverged. A quasi-linearization iterate need not be
            # a simulation: hold the last finite state from the failure on.
            x_nodes, x_mids = _hold_last_finite(x_nodes)
            note = (f"the simulation at the guesses diverged ({msg}); the first trajectory "
                    "holds the last finite state from there on")
        x = rp.ev.states(x_nodes, x_mids)
        for i, j in observed.items():
            t_obs = rp.record.t[rp.mask[:, i]]
            y_obs = rp.y[rp.mask[:, i], i]
            meas = np.interp(rp.ev.t, t_obs, y_obs)
            x[:, j] = (1.0 - beta) * x[:, j] + beta * meas
        rp.x = x
        s = rp.grid.sample_nodes
        with np.errstate(all="ignore"):
            fitted.append(model.output(rp.record.t, x[s], w, rp.ev.u[s]))
    if beta > 0:
        names = ", ".join(model.state_names[j] for j in observed.values())
        note = (note + "; " if note else "") + f"first trajectory of {names} from the " \
            f"measurements (weight {beta:g})"
    return fitted, note


def _hold_last_finite(x_nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes after the first non-finite one take the last finite (and bounded) value."""
    x = x_nodes.copy()
    finite = np.all(np.isfinite(x), axis=1)
    last = int(np.argmin(finite)) - 1 if not finite.all() else x.shape[0] - 1
    last = max(last, 0)
    # the last steps before an overflow are already huge: back off to a bounded state
    bound = 1e3 * (1.0 + np.abs(x[0]).max())
    while last > 0 and np.abs(x[last]).max() > bound:
        last -= 1
    x[last + 1:] = x[last]
    mids = 0.5 * (x[:-1] + x[1:])
    return x, mids
