"""The large-angle pendulum: its data against solve_ivp, why sin matters, identification."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import lftid
from lftid.cases import pendulum as P
from lftid.cases.families import family


def reference(rec, w2, c, x0):
    """theta'' = -w2 sin(theta) - c theta' + u, u linear between samples; by hand."""
    t, u = rec.t, rec.u[:, 0]

    def rhs(tk, x, i):
        uk = u[i] + (u[i + 1] - u[i]) * (tk - t[i]) / (t[i + 1] - t[i])
        return [x[1], -w2 * np.sin(x[0]) - c * x[1] + uk]

    xs = [np.asarray(x0, dtype=float)]
    for i in range(t.size - 1):
        sol = solve_ivp(rhs, (t[i], t[i + 1]), xs[-1], method="DOP853", rtol=1e-10,
                        atol=1e-13, args=(i,))
        xs.append(sol.y[:, -1])
    return np.array(xs)


def test_pendulum_data_agree_with_an_independent_integration():
    rec = P.pendulum_record(n_samples=201, duration=5.0)
    x = reference(rec, P.PENDULUM_TRUE["w2"], P.PENDULUM_TRUE["c"],
                  [P.PENDULUM_X0["theta"], P.PENDULUM_X0["omega"]])
    np.testing.assert_allclose(rec.y[:, 0], x[:, 0], rtol=0, atol=1e-9)
    # the adaptive path of lftid.simulate too, on the first 2 s
    short = P.pendulum_record(n_samples=81, duration=2.0)
    sim = lftid.simulate(P.pendulum(), P.PENDULUM_TRUE, P.PENDULUM_X0, short)
    np.testing.assert_allclose(sim.y[:, 0], x[:81, 0], rtol=0, atol=1e-9)


def test_the_swings_are_large_enough_for_sin_to_matter():
    rec = P.pendulum_record()
    assert 2.3 < np.abs(rec.y).max() < np.pi      # to 150 deg, never over the top
    small = lftid.StateSpaceModel({"theta": "omega", "omega": "-w2*theta - c*omega + u"},
                                  {"theta": "theta"}, inputs=["u"], parameters=["w2", "c"])
    y0 = lftid.simulate(small, P.PENDULUM_TRUE, P.PENDULUM_X0, rec, integrator="RK4",
                        refine=16).y
    change = np.sqrt(np.mean((rec.y - y0) ** 2) / np.mean(rec.y ** 2))
    assert change > 0.5


def test_the_small_swing_linearisation_is_stable_and_lightly_damped():
    w2, c = P.PENDULUM_TRUE["w2"], P.PENDULUM_TRUE["c"]
    ev = np.linalg.eigvals([[0.0, 1.0], [-w2, -c]])
    assert np.all(ev.real < 0) and np.all(ev.imag != 0)
    assert -ev.real[0] / abs(ev[0]) == pytest.approx(0.0226, abs=1e-3)


def test_kogan_from_five_percent_off_recovers_the_truth():
    fam = family("pendulum")
    res = lftid.estimate(fam.model, list(fam.records), {"w2": 1.05 * 19.62, "c": 0.95 * 0.2},
                         free=fam.free, x0=[1.05 * fam.x0_true[0]], estimate_x0="all",
                         method="kogan")
    assert res.converged and fam.reached_truth(res)
    for p in fam.free:
        assert abs(res.params[p] - fam.truth[p]) < 4 * res.standard_errors[p], p


def test_record_options():
    rec = P.pendulum_record(noise=0.01, seed=2, n_samples=101, duration=5.0,
                            params={"w2": 10.0, "c": 0.5})
    assert rec.n_samples == 101 and rec.t[-1] == 5.0
    assert rec.input_names == ("u",) and rec.output_names == ("theta",)
    u = P.pendulum_input(np.linspace(0, 10, 10001))
    assert np.sqrt(np.mean(u ** 2)) == pytest.approx(4.0, rel=1e-3)
