"""Many starts at once (lftid.estimate_many) give each start's lftid.estimate, iterate by iterate.

The reference is the one-start engine itself: every start of a batched run
is compared with ``lftid.estimate`` from the same guess (its whole
history of parameters and costs to 1e-10, its status, message, step count,
cost and standard errors), on an LFT model (the cubic damper, the generic
UAV) and a state-space model (HFB-320), for QL2, tangent hyperbolas and
Kogan, compiled and numpy. The batched kernels are checked against the
one-start kernel they batch (a second implementation of the same scheme).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import lftid
from lftid import Record, simulate
from lftid.cases.cubic_damper import CUBIC_DAMPER_X0, cubic_damper, cubic_damper_record
from lftid.cases.generic_uav import generic_uav
from lftid.cases.generic_uav.data import uav_paper_data
from lftid.cases.hfb320 import HFB320_START, HFB320_X0, hfb320_model
from lftid.estimation.linearize import Trajectory
from lftid.grid import Grid, compiled_available, use_compiled
from lftid.models.lft_many import jacobian_parts_many
from lftid.numerics import linear_rk4_batch
from lftid.numerics.linear_rk4 import rk4_linear_kernel
from lftid.numerics.linear_rk4_batch import (
    batch_kernel,
    rk4_linear_batch_kernel,
    rk4_linear_batch_numpy,
    rk4_linear_shared_kernel,
    rk4_linear_small_kernel,
    shared_differences,
    sized_small_kernel,
)
from lftid.simulate import integrate_fixed
from lftid.status import Status

REL = 1e-10
METHODS = ("ql2", "tangent-hyperbolas", "kogan")
MODES = [pytest.param(True, id="numba", marks=pytest.mark.skipif(
    not compiled_available(), reason="numba is not installed")),
    pytest.param(False, id="numpy")]

#: Cubic damper starts: near and far, and k = 1, be = 3, which diverges under QL2 and
#: tangent hyperbolas (Kogan reaches the minimum from it). A start whose path runs through
#: an ill-conditioned step (k = 1, be = 0.05 under tangent hyperbolas) amplifies round-off
#: to 4e-10 on the way, between the one-start engine's own compiled and numpy paths
#: alike; such a start is left out, so that 1e-10 holds for both.
CUBIC_GUESSES = [{"k": 3.0, "be": 0.8}, {"k": 5.0, "be": 0.1}, {"k": 1.0, "be": 3.0},
                 {"k": 2.0, "be": 2.0}]


@pytest.fixture(scope="module")
def cubic():
    return cubic_damper(), cubic_damper_record(noise=0.01, n_samples=61, duration=6.0)


def _numbers_masked(message: str) -> str:
    """The message up to its first ';', numbers masked (what follows names the weakest
    direction of a singular V, whose near-equal components round-off may reorder)."""
    return re.sub(r"[-+]?\d[\d.]*(e[-+]?\d+)?", "#", message.split(";")[0])


def assert_same_estimate(batched, alone, exact_message: bool = True, rel: float = REL) -> None:
    """Every number of the run (but the elapsed times) as the run alone gives it.

    ``exact_message=False``: the message's numbers may differ (the condition
    number of a numerically singular V is round-off, which the batched
    kernels' other order of summation changes; see :func:`_numbers_masked`).
    """
    assert batched.status == alone.status, (batched.message, alone.message)
    if exact_message:
        assert batched.message == alone.message
    else:
        assert _numbers_masked(batched.message) == _numbers_masked(alone.message)
    assert batched.n_steps == alone.n_steps
    assert batched.n_iterations == alone.n_iterations
    assert len(batched.history) == len(alone.history)
    names = list(alone.params)
    # a cost near zero (a fit to noise-free data) is round-off relative to itself: its
    # floor is the problem's scale, the initial cost
    floor = 1e-12 * alone.cost_initial if np.isfinite(alone.cost_initial) else 0.0
    # a parameter whose iterate passes near zero (the UAV's be) is compared on its scale,
    # its guess: measured 1.2e-13 apart at -6.7e-4, from a guess of 20
    scale = rel * np.abs([alone.guess[k] for k in names])
    for hb, ha in zip(batched.history, alone.history, strict=True):
        pb = np.array([hb.params[k] for k in names])
        pa = np.array([ha.params[k] for k in names])
        assert np.all(np.abs(pb - pa) <= rel * np.abs(pa) + scale), (ha.step, pb, pa)
        np.testing.assert_allclose(hb.cost, ha.cost, rtol=rel, atol=floor)
        np.testing.assert_allclose(np.ravel(hb.x0), np.ravel(ha.x0), rtol=REL, atol=1e-14)
    pb = np.array([batched.params[k] for k in names])
    pa = np.array([alone.params[k] for k in names])
    assert np.all(np.abs(pb - pa) <= rel * np.abs(pa) + scale), (pb, pa)
    np.testing.assert_allclose(batched.cost, alone.cost, rtol=rel, atol=floor)
    se_b = np.array([batched.standard_errors[k] for k in alone.labels])
    se_a = np.array([alone.standard_errors[k] for k in alone.labels])
    # an initial state the outputs barely see has a standard error near round-off (3e-11
    # on the UAV): a 1e-16 difference of the estimate moves it by 1e-16
    np.testing.assert_allclose(se_b, se_a, rtol=1e-8, atol=1e-15, equal_nan=True)
    assert batched.warnings == alone.warnings
    assert batched.options == alone.options


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("method", METHODS)
def test_cubic_damper_batched_iterates_equal_each_start_alone(cubic, method, compiled):
    model, data = cubic
    opts = dict(x0=CUBIC_DAMPER_X0, method=method, aids="none", max_steps=30, tol=1e-9)
    with use_compiled(compiled):
        alone = [lftid.estimate(model, data, g, **opts) for g in CUBIC_GUESSES]
        batched = lftid.estimate_many(model, data, CUBIC_GUESSES, **opts)
    assert len(batched) == len(CUBIC_GUESSES)
    for b, a in zip(batched, alone, strict=True):
        assert_same_estimate(b, a, exact_message=False)
    # the map holds both outcomes, so that stopping on one's own criterion is tested
    assert {r.status for r in alone} >= {Status.CONVERGED}


def test_cubic_damper_map_has_a_diverging_start(cubic):
    model, data = cubic
    res = lftid.estimate_many(model, data, CUBIC_GUESSES, x0=CUBIC_DAMPER_X0, max_steps=30)
    assert res[2].status == Status.DIVERGED
    assert res[0].converged and res[1].converged


def test_a_diverging_start_does_not_disturb_the_others(cubic):
    model, data = cubic
    opts = dict(x0=CUBIC_DAMPER_X0, estimate_x0="all", max_steps=30, tol=1e-9)
    good = [CUBIC_GUESSES[0], CUBIC_GUESSES[1]]
    with_bad = [good[0], CUBIC_GUESSES[2], good[1]]
    a = lftid.estimate_many(model, data, good, **opts)
    b = lftid.estimate_many(model, data, with_bad, **opts)
    assert b[1].status != Status.CONVERGED
    assert_same_estimate(b[0], a[0])
    assert_same_estimate(b[2], a[1])


def test_batch_size_splits_the_starts_without_changing_them(cubic):
    model, data = cubic
    opts = dict(x0=CUBIC_DAMPER_X0, method="kogan", max_steps=20)
    whole = lftid.estimate_many(model, data, CUBIC_GUESSES, **opts)
    split = lftid.estimate_many(model, data, CUBIC_GUESSES, batch_size=3, **opts)
    for s, w in zip(split, whole, strict=True):
        assert_same_estimate(s, w)


def test_array_guesses_with_names_equal_mapping_guesses(cubic):
    model, data = cubic
    arr = np.array([[g["be"], g["k"]] for g in CUBIC_GUESSES[:2]])
    from_array = lftid.estimate_many(model, data, arr, names=["be", "k"], x0=CUBIC_DAMPER_X0)
    from_maps = lftid.estimate_many(model, data, CUBIC_GUESSES[:2], x0=CUBIC_DAMPER_X0)
    for a, m in zip(from_array, from_maps, strict=True):
        assert_same_estimate(a, m)
        assert a.guess == m.guess


@pytest.mark.slow  # 38 states: the shared-matrix kernel's compilation and 4 x 3 estimations
@pytest.mark.parametrize("method, compiled", [
    pytest.param(m, True, id=f"{m}-numba", marks=MODES[0].marks) for m in METHODS] + [
    pytest.param("ql2", False, id="ql2-numpy")])
def test_generic_uav_batched_iterates_equal_each_start_alone(method, compiled):
    """Starts whose paths are well conditioned: from ``(1.5 th, 3 be)`` QL2's iterates run
    through steps that amplify round-off (the batched products sum in another order) to
    5e-9 by the third step, and that start is left out."""
    uav = generic_uav()
    truth = uav.true_parameters
    _x0, sim = uav_paper_data(uav)
    data = sim.to_record()
    data = Record(data.t[:41], data.u[:41], data.y[:41], inputs=data.input_names,
                  outputs=data.output_names)
    guesses = [{"th1": a * truth["th1"], "th2": a * truth["th2"], "be": b * truth["be"]}
               for a, b in ((1.2, 2.0), (0.8, 0.5), (1.1, 0.7))]
    opts = dict(x0=np.zeros(uav.lft.n_states), estimate_x0=["xi14", "xi13"], method=method,
                aids="none", max_steps=8)
    with use_compiled(compiled):
        alone = [lftid.estimate(uav.lft, data, g, **opts) for g in guesses]
        batched = lftid.estimate_many(uav.lft, data, guesses, **opts)
    for b, a in zip(batched, alone, strict=True):
        assert_same_estimate(b, a, exact_message=False)


@pytest.mark.parametrize("compiled", MODES)
@pytest.mark.parametrize("method", METHODS)
def test_state_space_model_batched_iterates_equal_each_start_alone(method, compiled):
    model = hfb320_model()
    t = np.linspace(0.0, 6.0, 61)
    de = -0.02 + 0.03 * np.sin(1.3 * t) * np.exp(-0.1 * t)
    rec = Record(t, np.column_stack([de, np.full_like(t, 2000.0)]), inputs=["de", "Fe"])
    data = simulate(model, HFB320_START, HFB320_X0, rec).to_record(noise=1e-3, seed=2)
    guesses = [{k: v * f for k, v in HFB320_START.items()} for f in (0.95, 1.08)]
    opts = dict(x0=HFB320_X0, estimate_x0=["alpha", "q"], method=method, aids="none",
                max_steps=4)
    with use_compiled(compiled):
        alone = [lftid.estimate(model, data, g, **opts) for g in guesses]
        batched = lftid.estimate_many(model, data, guesses, **opts)
    for b, a in zip(batched, alone, strict=True):
        assert_same_estimate(b, a, exact_message=False)


def test_options_not_batched_run_start_by_start_with_the_same_results(cubic):
    model, data = cubic
    opts = dict(x0=CUBIC_DAMPER_X0, weights="ml", max_steps=20)
    alone = [lftid.estimate(model, data, g, aids="none", **opts) for g in CUBIC_GUESSES[:2]]
    many = lftid.estimate_many(model, data, CUBIC_GUESSES[:2], **opts)
    for m, a in zip(many, alone, strict=True):
        assert_same_estimate(m, a)


def test_aids_auto_runs_start_by_start_as_estimate_does(cubic):
    model, data = cubic
    guesses = [CUBIC_GUESSES[0], CUBIC_GUESSES[2]]
    alone = [lftid.estimate(model, data, g, x0=CUBIC_DAMPER_X0, max_steps=30)
             for g in guesses]
    many = lftid.estimate_many(model, data, guesses, x0=CUBIC_DAMPER_X0, max_steps=30,
                               aids="auto")
    for m, a in zip(many, alone, strict=True):
        assert m.status == a.status and m.n_steps == a.n_steps
        assert m.params == pytest.approx(a.params, rel=REL)


@pytest.mark.parametrize("guesses, names, match", [
    ([], None, "empty"),
    (np.zeros((0, 2)), ["k", "be"], "empty"),
    ([{"k": 3.0, "be": 0.8}, {"k": 3.0}], None, r"guesses\[1\] has no value for \['be'\]"),
    ([{"k": 3.0, "be": 0.8}, [1.0, 2.0, 3.0]], None, r"guesses\[1\] must be"),
    (np.ones((3, 3)), ["k", "be"], r"shape \(starts, 2\).*got shape \(3, 3\)"),
    (np.ones(2), ["k", "be"], r"got shape \(2,\)"),
    (np.ones((2, 2)), ["k", "c"], r"\['c'\] are not parameters"),
    ({"k": 3.0, "be": 0.8}, None, "single dict"),
    ([{"k": 3.0, "be": 0.8}], ["k", "be"], "`names` goes with a 2-D array"),
    ([{"k": 3.0, "be": 0.8}, {"k": 3.0, "be": 0.8, "zeta": 1.0}], None,
     r"guesses\[1\]: .*unknown parameters \['zeta'\]"),
])
def test_bad_guesses_give_one_clear_error(cubic, guesses, names, match):
    model, data = cubic
    with pytest.raises(ValueError, match=match):
        lftid.estimate_many(model, data, guesses, names=names, x0=CUBIC_DAMPER_X0)


def test_bad_batch_size_and_unknown_keyword_are_refused(cubic):
    model, data = cubic
    with pytest.raises(ValueError, match="batch_size"):
        lftid.estimate_many(model, data, CUBIC_GUESSES, batch_size=0)
    with pytest.raises(TypeError, match="estimate_many"):
        lftid.estimate_many(model, data, CUBIC_GUESSES, max_iterations=3)


def test_batched_jacobian_parts_equal_the_model_at_each_start(cubic):
    model, data = cubic
    grid = Grid.from_samples(data.t, refine=2)
    ev = grid.evaluation_points(data)
    W = np.array([[3.0, 0.8], [5.0, 0.1], [4.0, 0.5]])
    X = []
    for w in W:
        xn, xm, ok, msg = integrate_fixed(model, w, model.state_vector(CUBIC_DAMPER_X0),
                                          grid, ev)
        assert ok, msg
        X.append(ev.states(xn, xm))
    many = jacobian_parts_many(model, ev.t, np.stack(X), W, ev.u)
    for b, w in enumerate(W):
        one = model.jacobian_parts(ev.t, Trajectory(X[b], w).x, w, ev.u)
        for field in ("f", "h", "f_in", "A", "B2", "C1", "D12", "qz", "Mth", "Hth"):
            np.testing.assert_allclose(getattr(many, field)[b], getattr(one, field),
                                       rtol=1e-13, atol=1e-13, err_msg=field)


def _random_linear_system(rng, B=3, n=4, R=2, cg=2, c=4, S=30, held=False):
    E = 2 * S + 1 + (S if held else 0)
    start = np.arange(S)
    mid = S + 1 + np.arange(S)
    end = (2 * S + 1 + np.arange(S)) if held else np.arange(1, S + 1)
    h = np.full(S, 0.05) * (1 + 0.1 * rng.standard_normal(S))
    MU = rng.standard_normal((B, n + R, n))
    V = 0.3 * rng.standard_normal((B, E, R, n))
    G = rng.standard_normal((B, E, cg, n))
    Y0 = rng.standard_normal((B, c, n))
    dense = -np.eye(n) + 0.3 * rng.standard_normal((B, E, n, n))
    return dict(MU=MU, V=V, G=G, Y0=Y0, dense=dense, start=start, mid=mid, end=end, h=h)


def _kernel_arguments(a, form):
    """The kernels' arguments for the low-rank or the dense form of ``M``."""
    B, _, n = a["Y0"].shape
    if form == "low-rank":
        dense, MU, V = np.zeros((B, 0, n, n)), a["MU"], a["V"]
    else:
        dense, MU, V = a["dense"], np.zeros((B, n, n)), np.zeros((B, 0, 0, n))
    return (dense, MU, V, a["G"], a["Y0"], a["start"], a["mid"], a["end"], a["h"])


@pytest.mark.parametrize("held", [False, True], ids=["continuous", "held-input"])
@pytest.mark.parametrize("form", ["low-rank", "dense"])
def test_batch_propagations_equal_the_one_start_kernel(form, held):
    """The numpy loop and the small-model kernel to round-off, the batch kernel exactly.

    The compiled kernels are loaded first: loading them rebinds the one-start
    kernel's helpers (and, in the batch module, the one-start kernel) to their
    compiled forms, whose fastmath sums differ from the Python ones in the
    last bit, so both sides must run in the same state.
    """
    rng = np.random.default_rng(3)
    a = _random_linear_system(rng, held=held)
    B, c, n = a["Y0"].shape
    S = a["h"].size
    args = _kernel_arguments(a, form)
    dense, MU, V = args[:3]
    small = batch_kernel("small") if compiled_available() else rk4_linear_small_kernel
    nodes, mids = np.empty((B, S + 1, c, n)), np.empty((B, S, c, n))
    rk4_linear_batch_numpy(*args, nodes, mids)
    nodes2, mids2 = np.empty_like(nodes), np.empty_like(mids)
    rk4_linear_batch_kernel(*args, nodes2, mids2)  # the Python source of the kernel
    nodes3, mids3 = np.empty_like(nodes), np.empty_like(mids)
    small(*args, nodes3, mids3)
    one_start = linear_rk4_batch.rk4_linear_kernel  # the one the batch kernel calls
    for b in range(B):
        n1, m1 = np.empty((S + 1, c, n)), np.empty((S, c, n))
        one_start(dense[b], MU[b], V[b], a["G"][b], a["Y0"][b], a["start"], a["mid"],
                  a["end"], a["h"], n1, m1)
        np.testing.assert_array_equal(nodes2[b], n1)
        for got, want in ((nodes[b], n1), (mids[b], m1), (nodes3[b], n1), (mids3[b], m1)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@pytest.mark.skipif(not compiled_available(), reason="the sized kernel is compiled code")
@pytest.mark.parametrize("form, held", [("low-rank", False), ("dense", True)])
def test_the_kernel_compiled_for_its_sizes_gives_the_same_numbers_bit_for_bit(form, held):
    """Sizes as compile-time constants unroll the loops, not reorder the arithmetic."""
    rng = np.random.default_rng(8)
    a = _random_linear_system(rng, B=2, n=3, R=1, cg=2, c=3, held=held)
    B, c, n = a["Y0"].shape
    S = a["h"].size
    args = _kernel_arguments(a, form)
    V = args[2]
    want = np.empty((B, S + 1, c, n)), np.empty((B, S, c, n))
    batch_kernel("small")(*args, *want)
    got = np.empty_like(want[0]), np.empty_like(want[1])
    sized_small_kernel(c, n, 2, V.shape[2], form == "low-rank")(*args, *got)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert np.all(np.isfinite(got[0])) and np.abs(got[0]).max() > 0.1


@pytest.mark.parametrize("held", [False, True], ids=["continuous", "held-input"])
def test_shared_matrix_kernel_equals_the_one_start_kernel(held):
    """Starts whose ``[M0 U]`` differ in a few entries, stepped with one product for all."""
    rng = np.random.default_rng(5)
    a = _random_linear_system(rng, B=4, held=held)
    B, c, n = a["Y0"].shape
    S = a["h"].size
    MU = np.repeat(a["MU"][:1], B, axis=0)
    MU[1, 2, 3] += 0.7  # single entries, as a parameter that is one element of A
    MU[2, 0, 1] -= 0.4
    MU[3, 5, 0] += 0.2  # the low-rank factor's row
    MU[3, 1, 1] += 0.1
    shared = shared_differences(MU, 2 * n)
    assert list(shared[4]) == [0, 1, 1, 2]
    nodes, mids = np.empty((B, S + 1, c, n)), np.empty((B, S, c, n))
    kernel = batch_kernel("shared") if compiled_available() else rk4_linear_shared_kernel
    kernel(*shared, a["V"], a["G"], a["Y0"], a["start"], a["mid"], a["end"], a["h"], nodes,
           mids)
    for b in range(B):
        n1, m1 = np.empty((S + 1, c, n)), np.empty((S, c, n))
        rk4_linear_kernel(np.zeros((0, n, n)), MU[b], a["V"][b], a["G"][b], a["Y0"][b],
                          a["start"], a["mid"], a["end"], a["h"], n1, m1)
        np.testing.assert_allclose(nodes[b], n1, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(mids[b], m1, rtol=1e-12, atol=1e-12)
    assert shared_differences(MU, 1) is None
    MU[0, 0, 0] = np.nan  # one start's NaN must not enter the others' products
    assert shared_differences(MU, 2 * n) is None


def test_two_records_batched_equal_each_start_alone(cubic):
    model, _ = cubic
    recs = [cubic_damper_record(noise=0.01, n_samples=81, duration=8.0, seed=s)
            for s in (1, 2)]
    opts = dict(x0=[CUBIC_DAMPER_X0, CUBIC_DAMPER_X0], estimate_x0="all", method="kogan",
                max_steps=12)
    alone = [lftid.estimate(model, recs, g, aids="none", **opts) for g in CUBIC_GUESSES[:3]]
    many = lftid.estimate_many(model, recs, CUBIC_GUESSES[:3], **opts)
    for m, a in zip(many, alone, strict=True):
        assert_same_estimate(m, a, exact_message=False)
        assert len(m.x0) == 2


def test_algebraic_loop_model_batched_equals_each_start_alone():
    """``D22 != 0``: the model's own Jacobian parts start by start, stacked."""
    model = lftid.LFTModel([[0.0, 1.0], [-4.0, -0.2]], B1=[[0.0], [1.0]], B2=[[0.0], [-1.0]],
                           C1=np.eye(2), C2=[[0.0, 1.0]], D21=[[0.3]], D22=[[0.2]],
                           nonlinearity=lftid.Cubic("be"), inputs=["u"])
    t = np.linspace(0.0, 3.0, 31)
    rec = Record(t, np.sin(1.3 * t), inputs=["u"])
    data = simulate(model, {"be": 0.5}, [0.4, 0.0], rec, integrator="RK4", refine=8
                    ).to_record(noise=1e-3, seed=4)
    guesses = [{"be": 0.2}, {"be": 1.5}]
    opts = dict(x0=[0.4, 0.0], method="kogan", aids="none", max_steps=8, refine=2)
    alone = [lftid.estimate(model, data, g, **opts) for g in guesses]
    many = lftid.estimate_many(model, data, guesses, **opts)
    for m, a in zip(many, alone, strict=True):
        assert_same_estimate(m, a, exact_message=False)
    assert all(r.converged for r in many)


def test_array_guesses_without_names_follow_the_models_parameter_order(cubic):
    model, data = cubic
    assert model.parameter_names == ("k", "be")
    arr = np.array([[g["k"], g["be"]] for g in CUBIC_GUESSES[:2]])
    from_array = lftid.estimate_many(model, data, arr, x0=CUBIC_DAMPER_X0, max_steps=10)
    from_maps = lftid.estimate_many(model, data, CUBIC_GUESSES[:2], x0=CUBIC_DAMPER_X0,
                                    max_steps=10)
    for a, m in zip(from_array, from_maps, strict=True):
        assert_same_estimate(a, m)


def test_callback_sees_every_step_of_every_start(cubic):
    model, data = cubic
    seen = []
    res = lftid.estimate_many(model, data, CUBIC_GUESSES, x0=CUBIC_DAMPER_X0, max_steps=20,
                              callback=seen.append)
    assert len(seen) == sum(len(r.history) for r in res)
    assert sorted((s.step, s.cost) for s in seen) == sorted(
        (s.step, s.cost) for r in res for s in r.history)
