"""The simulation and the propagation give the numbers the code gave before the restructuring.

The arrays in ``tests/data/frozen_*.npz`` were written by this module
(``python tests/test_frozen_numbers.py``) from the code as it stood before
the numerics were restructured (issue 14): the fixed-grid and the adaptive
simulation, and one classic and one tangent-hyperbolas step of the
linearisation and propagation, of three models that take different paths
(an explicit-loop LFT with a scalar element, a state-space model run on
floats, the 38-state generic UAV). Every path, compiled and numpy, must
still give them to 1e-10 relative to each column's largest entry.

The generic UAV's model comes from an eigen-decomposition with a degenerate
(rigid-body) subspace, whose round-off depends on the LAPACK build: 1e-9 in
its outputs between two machines, measured, and 4e-4 of a column that is
round-off alone (the output's sensitivity to the heave displacement it does
not see, 3e-8 of the largest). Its arrays are compared to 1e-7, each column
relative to at least 1e-3 of the array's largest entry; a restructuring
error is of order one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from lftid import Record, simulate
from lftid.cases.cubic_damper import (
    CUBIC_DAMPER_GUESS,
    CUBIC_DAMPER_X0,
    cubic_damper,
    cubic_damper_record,
)
from lftid.cases.generic_uav import generic_uav
from lftid.cases.hfb320 import HFB320_START, HFB320_X0, hfb320_model
from lftid.estimation.linearize import Trajectory
from lftid.estimation.procedures import get_procedure
from lftid.estimation.sensitivity import step_sensitivity
from lftid.grid import Grid, compiled_available, use_compiled
from lftid.simulate import integrate_fixed

DATA = Path(__file__).resolve().parent / "data"
TOL = 1e-10
CASES = ("cubic_damper", "hfb320", "generic_uav")
MODES = [pytest.param(True, id="numba", marks=pytest.mark.skipif(
    not compiled_available(), reason="numba is not installed")),
    pytest.param(False, id="numpy")]
#: Every how many sample nodes / steps the propagated columns are kept (small files).
EVERY = 10


def case(name: str) -> tuple:
    """``(model, params, x0, record, x_columns, adaptive)`` of a test case."""
    if name == "cubic_damper":
        return (cubic_damper(), CUBIC_DAMPER_GUESS, CUBIC_DAMPER_X0,
                cubic_damper_record(n_samples=101), np.array([0, 1]), True)
    if name == "hfb320":
        t = np.linspace(0.0, 10.0, 101)
        # An elevator doublet on the trim thrust: a deterministic, smooth excitation.
        de = -0.02 + 0.03 * np.sin(1.3 * t) * np.exp(-0.1 * t)
        u = np.column_stack([de, np.full_like(t, 2000.0)])
        rec = Record(t, u, inputs=["de", "Fe"])
        return hfb320_model(), HFB320_START, HFB320_X0, rec, np.array([0, 3]), True
    uav = generic_uav()
    t = np.linspace(0.0, 0.05, 101)  # the study's 2 kHz sampling, a 0.1 rad step command
    rec = Record(t, np.full((t.size, 1), 0.1), inputs=["uac"])
    return uav.lft, uav.true_parameters, None, rec, np.array([0, 5]), False


def compute(name: str) -> dict[str, np.ndarray]:
    """The arrays to freeze for one case."""
    model, params, x0, rec, x_columns, adaptive = case(name)
    out = {}
    sim = simulate(model, params, x0, rec, integrator="RK4")
    assert sim.success, sim.message
    out["rk4_x"], out["rk4_y"] = sim.x, sim.y
    if sim.p is not None:
        out["rk4_p"], out["rk4_q"] = sim.p, sim.q
    if adaptive:
        ad = simulate(model, params, x0, rec, integrator="DOP853")
        out["dop853_x"], out["dop853_y"] = ad.x, ad.y
    # One classic and one tangent-hyperbolas step about the RK4 trajectory.
    grid = Grid.from_samples(rec.t, refine=4)
    ev = grid.evaluation_points(rec)
    w = model.parameter_vector(params)
    x0v = model.state_vector(x0)
    xn, xm, ok, msg = integrate_fixed(model, w, x0v, grid, ev)
    assert ok, msg
    ref = Trajectory(ev.states(xn, xm), w)
    w_columns = np.arange(w.size)
    increment = Trajectory(0.01 * ref.x + 1e-3, 0.02 * w + 1e-3)
    for key, inc, proc in (("classic", None, "ql2"),
                           ("hyperbolas", increment, "tangent-hyperbolas")):
        s = step_sensitivity(model, get_procedure(proc), grid, ev, ref, x0v, w_columns,
                             x_columns, increment=inc)
        out[f"{key}_y_part"] = s.y_part
        out[f"{key}_Yz"] = s.Yz
        out[f"{key}_nodes"] = s.propagation.nodes[grid.sample_nodes[::EVERY]]
        out[f"{key}_mids"] = s.propagation.mids[::EVERY * 4]
    return out


#: ``(tolerance, column-scale floor relative to the array's largest entry)``
TOLERANCES = {"cubic_damper": (TOL, 0.0), "hfb320": (TOL, 0.0), "generic_uav": (1e-7, 1e-3)}


def assert_close(actual: np.ndarray, expected: np.ndarray, tol: float = TOL,
                 floor: float = 0.0) -> None:
    """Relative to each column's largest entry (last axis), at least ``floor`` of the array's."""
    assert actual.shape == expected.shape
    axes = tuple(range(expected.ndim - 1))
    largest = np.max(np.abs(expected)) if expected.size else 0.0
    scale = np.maximum(np.max(np.abs(expected), axis=axes, keepdims=True),
                       max(floor * largest, 1e-300))
    err = np.max(np.abs(actual - expected) / scale) if expected.size else 0.0
    assert err <= tol, err


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("name", CASES)
def test_simulation_and_propagation_give_the_numbers_of_before(name, compiled):
    frozen = np.load(DATA / f"frozen_{name}.npz")
    with use_compiled(compiled):
        got = compute(name)
    assert sorted(got) == sorted(frozen.files)
    tol, floor = TOLERANCES[name]
    for key in frozen.files:
        assert_close(got[key], frozen[key], tol, floor), key


if __name__ == "__main__":  # write the frozen arrays (run once, on the code before)
    for nm in sys.argv[1:] or CASES:
        arrays = compute(nm)
        np.savez_compressed(DATA / f"frozen_{nm}.npz", **arrays)
        print(nm, {k: v.shape for k, v in arrays.items()})
