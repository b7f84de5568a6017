"""Globalization aids: same solution where the plain procedure converges, wider basins."""

import numpy as np
import pytest

from lftid import Record, estimate, simulate
from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, cubic_damper
from lftid.cases.generic_uav import generic_uav, uav_paper_data
from lftid.estimation.globalization import Backtracking, Blend, Continuation, Segments

AIDS = {
    "backtracking": {"damping": True},
    "levenberg-marquardt": {"levenberg_marquardt": True},
    "segments": {"segments": 4},
    "measured start": {"start": "measured"},
    "blended start": {"start": Blend(0.5)},
    "continuation": {"continuation": Continuation()},
    "capped continuation": {"continuation": Continuation((0.1, 0.3, 1.0), max_steps=3)},
}


@pytest.fixture(scope="module")
def long_record():
    """30 s of the cubic-damping oscillator: long enough for phase to mislead the iteration."""
    model = cubic_damper()
    t = np.linspace(0, 30, 301)
    rec = Record(t, 2.0 * np.sin(1.3 * t))
    return model, simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec).to_record(
        noise=0.01, seed=3)


AID_KEYWORDS = ("damping", "levenberg_marquardt", "segments", "start", "continuation", "aids")


def solve(model, data, guess, method="kogan", **kw):
    """One estimation; the plain procedure unless an aid is given."""
    if not any(k in kw for k in AID_KEYWORDS):
        kw["aids"] = "none"
    return estimate(model, data, guess, x0=CUBIC_DAMPER_X0, estimate_x0="all", method=method,
                    max_steps=80, **kw)


@pytest.mark.parametrize("aid", list(AIDS))
def test_aids_change_nothing_where_the_plain_procedure_converges(long_record, aid):
    model, data = long_record
    plain = solve(model, data, {"k": 3.5, "be": 0.6}, tol=1e-9)
    aided = solve(model, data, {"k": 3.5, "be": 0.6}, tol=1e-9, **AIDS[aid])
    assert plain.converged and aided.converged, aided.message
    assert aided.params == pytest.approx(plain.params, rel=1e-6)
    assert aided.n_steps >= 1


def test_a_plain_step_within_the_tolerance_converges_although_its_merit_rises():
    """At the minimum the re-simulated cost only shows round-off; backtracking used to stall.

    The generic UAV with its data's initial state given, from th = 0.8 th_true,
    be = 0.3 be_true (a start of the demo's map). Found on the model with be_true =
    10 N m s^3, where the last tangent-hyperbolas step changed be by 2e-8 and raised
    the re-simulated J/N from 3.6109e-22 to 3.6122e-22.
    """
    uav = generic_uav()
    m, truth = uav.lft, uav.true_parameters

    x0, sim = uav_paper_data(uav)
    data = sim.to_record()
    guess = {"th1": 0.8046 * truth["th1"], "th2": 0.8046 * truth["th2"], "be": 0.3 * truth["be"]}
    opts = dict(x0=x0, estimate_x0=[], method="tangent-hyperbolas", max_steps=50, tol=1e-3)
    plain = estimate(m, data, guess, **opts)
    assert plain.converged
    for aid in ({"damping": True}, {"damping": True, "levenberg_marquardt": True}):
        aided = estimate(m, data, guess, **opts, **aid)
        assert aided.converged, (aid, aided.message)
        assert aided.n_steps == plain.n_steps
        assert aided.params == pytest.approx(plain.params, rel=1e-9)


def test_best_aid_converges_from_a_wider_basin_than_the_plain_procedure(long_record):
    """A 4 x 4 basin over 0.3x - 3x of the truth (the benchmark runs 15 x 15)."""
    model, data = long_record
    ref = solve(model, data, CUBIC_DAMPER_TRUE, tol=1e-9)
    truth = np.array([ref.params["k"], ref.params["be"]])
    grid = [(k, b) for k in np.geomspace(0.3, 3, 4) * 4 for b in np.geomspace(0.3, 3, 4) * 0.5]

    def fraction(method, **kw):
        hits = 0
        for k, b in grid:
            r = solve(model, data, {"k": k, "be": b}, method=method, **kw)
            hits += r.converged and np.allclose([r.params["k"], r.params["be"]], truth,
                                                rtol=1e-4)
        return hits / len(grid)

    plain = fraction("tangent-hyperbolas")
    best = fraction("tangent-hyperbolas", damping=True, levenberg_marquardt=True)
    assert best == 1.0 and plain < best


def test_measured_start_rescues_a_guess_whose_simulation_blows_up(long_record):
    model, data = long_record
    guess = {"k": 4.0, "be": -0.3}  # negative cubic damping: the simulation diverges
    plain = solve(model, data, guess)
    assert plain.status == "failed" and "initial trajectory" in plain.message
    rescued = solve(model, data, guess, start="measured")
    assert rescued.converged and rescued.params["be"] == pytest.approx(0.498, abs=0.01)


def test_backtracking_keeps_parameters_within_their_bounds(long_record):
    model, data = long_record
    res = solve(model, data, {"k": 1.2, "be": 1.5}, damping=Backtracking(),
                bounds={"be": (0.05, 2.0), "k": (0.5, 20.0)})
    assert res.converged
    assert 0.05 <= res.params["be"] <= 2.0


def test_segments_report_their_phase_and_end_continuous(long_record):
    model, data = long_record
    res = solve(model, data, {"k": 3.0, "be": 0.8}, segments=Segments(count=5))
    assert res.converged
    assert any("multiple shooting: 5 segments" in w for w in res.warnings)
    assert len(res.x0) == 1  # the polish leaves one continuous trajectory per record


def test_continuation_caps_the_steps_of_the_windows_before_the_last(long_record):
    model, data = long_record
    res = solve(model, data, {"k": 3.5, "be": 0.6}, tol=1e-9,
                continuation=Continuation((0.2, 0.5, 1.0), max_steps=2))
    note = next(w for w in res.warnings if w.startswith("continuation"))
    steps = [int(s.split(" in ")[1].split()[0]) for s in note.split(": ", 1)[1].split("; ")]
    assert len(steps) == 3 and steps[0] <= 2 and steps[1] <= 2
    assert res.converged and steps[2] > 2  # the whole record keeps the estimation's limit
    assert res.n_steps == sum(steps)


def test_invalid_aid_settings_are_rejected():
    with pytest.raises(ValueError, match="shrink must be in"):
        Backtracking(shrink=1.5)
    with pytest.raises(ValueError, match="end at 1"):
        Continuation((0.5, 0.8))
    with pytest.raises(ValueError, match="max_steps"):
        Continuation(max_steps=0)
    model = cubic_damper()
    t = np.linspace(0, 1, 11)
    data = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, Record(t, 0 * t)).to_record()
    from lftid import LFTModel
    hidden = LFTModel(model.matrix("A"), B1=[[0], [1]], B2=[[0], [-1]], C1=[[1, 1]],
                      C2=[[0, 1]], nonlinearity=model.nonlinearity)
    with pytest.raises(ValueError, match="no output of the model is one of its states"):
        estimate(hidden, data.with_outputs(data.y[:, :1] + data.y[:, 1:], outputs=["s"]),
                 CUBIC_DAMPER_TRUE, start="measured")
