"""Rational function approximation (MATH.md section 6, eq. 12): lftid.ase.rfa.

The aerodynamic tables are built here from the closed-form Theodorsen
typical-section forces (independent of lftid.ase.aero), and from synthetic
rational functions whose coefficients are known.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.special import hankel2

from lftid.ase import BeamWing
from lftid.ase.rfa import RFAOptions, RFAResult, default_lag_roots, fit_rfa

# 17 reduced frequencies from 1e-4 to 3.6, as in the paper's example (MATH.md section 7).
K17 = np.concatenate([[1e-4], np.geomspace(0.02, 3.6, 16)])


# --------------------------------------------------------------------------- test data


def theodorsen_c(k: np.ndarray) -> np.ndarray:
    """Theodorsen's C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the 2nd kind."""
    k = np.asarray(k, dtype=float)
    out = np.ones(k.shape, dtype=complex)
    nz = k > 0
    h1, h0 = hankel2(1, k[nz]), hankel2(0, k[nz])
    out[nz] = h1 / (h1 + 1j * h0)
    return out


def theodorsen_q(k: np.ndarray, a: float, c: float | None = None) -> np.ndarray:
    """Typical-section Q(ik), DOFs (h/b, alpha[, beta]), Theodorsen's conventions.

    Forces scaled by rho b^2 V^2 (plunge force P positive down, times b;
    moments nose up / trailing edge down), ``p = ik``. ``a``: elastic axis,
    ``c``: hinge, in semichords from mid-chord. Theodorsen (1935), NACA 496.
    """
    k = np.asarray(k, dtype=float)
    p, C, pi = 1j * k, theodorsen_c(k), np.pi
    n = 2 if c is None else 3
    Q = np.zeros((k.size, n, n), dtype=complex)
    wh, wa = p, 1 + (0.5 - a) * p  # 3/4-chord downwash per unit h/b, alpha
    Q[:, 0, 0] = -pi * p**2 - 2 * pi * C * wh
    Q[:, 0, 1] = -pi * p + pi * a * p**2 - 2 * pi * C * wa
    Q[:, 1, 0] = pi * a * p**2 + 2 * pi * (a + 0.5) * C * wh
    Q[:, 1, 1] = -pi * (0.5 - a) * p - pi * (1 / 8 + a**2) * p**2 + 2 * pi * (a + 0.5) * C * wa
    if c is not None:
        s, f = np.sqrt(1 - c**2), np.arccos(c)
        T1 = -s * (2 + c**2) / 3 + c * f
        T3 = (-(1 / 8 + c**2) * f**2 + c * s * f * (7 + 2 * c**2) / 4
              - (1 - c**2) * (5 * c**2 + 4) / 8)
        T4 = -f + c * s
        T5 = -(1 - c**2) - f**2 + 2 * c * s * f
        T7 = -(1 / 8 + c**2) * f + c * s * (7 + 2 * c**2) / 8
        T8 = -s * (2 * c**2 + 1) / 3 + c * f
        T9 = (s**3 / 3 + a * T4) / 2
        T10 = s + f
        T11 = f * (1 - 2 * c) + s * (2 - c)
        T12 = s * (2 + c) - f * (2 * c + 1)
        T13 = (-T7 - (c - a) * T1) / 2
        wb = T10 / pi + T11 / (2 * pi) * p
        Q[:, 0, 2] = T4 * p + T1 * p**2 - 2 * pi * C * wb
        Q[:, 1, 2] = (-(T4 + T10) - (T1 - T8 - (c - a) * T4 + T11 / 2) * p
                      + (T7 + (c - a) * T1) * p**2 + 2 * pi * (a + 0.5) * C * wb)
        Q[:, 2, 0] = T1 * p**2 - T12 * C * wh
        Q[:, 2, 1] = -(-2 * T9 - T1 + T4 * (a - 0.5)) * p - 2 * T13 * p**2 - T12 * C * wa
        Q[:, 2, 2] = (-(T5 - T4 * T10) / pi + T4 * T11 / (2 * pi) * p + T3 / pi * p**2
                      - T12 * C * wb)
    return Q


def synthetic(rows: int, cols: int, gam: np.ndarray, seed: int = 0) -> RFAResult:
    """A minimum-state rational function with known coefficients."""
    rng = np.random.default_rng(seed)
    A0, A1, A2 = (rng.standard_normal((rows, cols)) for _ in range(3))
    D = rng.standard_normal((rows, gam.size))
    E = rng.standard_normal((gam.size, cols))
    return RFAResult(A0, A1, A2, D, E, np.diag(-gam), gam, "minimum-state", np.zeros(1),
                     np.zeros((rows, cols)), 0.0)


def roger_table(k: np.ndarray, poly: list[np.ndarray], terms: np.ndarray,
                gam: np.ndarray) -> np.ndarray:
    p = 1j * np.asarray(k)[:, None, None]
    Q = poly[0] + p * poly[1] + p**2 * poly[2]
    for term, g in zip(terms, gam, strict=True):
        Q = Q + term * p / (p + g)
    return Q


def rank_one_terms(res: RFAResult) -> np.ndarray:
    """D[:, l] E[l, :] for each lag l: invariant to the D T, T^-1 E scaling."""
    return np.einsum("il,lj->lij", res.D, res.E)


# --------------------------------------------------------------------------- tests


def test_theodorsen_reference_values():
    # Tabulated F + iG (e.g. Bisplinghoff, Ashley & Halfman, table 5-1).
    C = theodorsen_c(np.array([0.0, 0.1, 0.5, 1.0]))
    np.testing.assert_allclose(C.real, [1.0, 0.8319, 0.5979, 0.5394], atol=2e-4)
    np.testing.assert_allclose(C.imag, [0.0, -0.1723, -0.1507, -0.1003], atol=2e-4)
    # Steady limit of the 2-DOF table: lift slope 2 pi, moment about the EA.
    Q0 = theodorsen_q(np.array([0.0]), a=-0.4)[0]
    np.testing.assert_allclose(Q0, [[0, -2 * np.pi], [0, 2 * np.pi * 0.1]], atol=1e-14)


@pytest.mark.parametrize("c", [None, 0.6], ids=["2dof", "3dof"])
def test_minimum_state_theodorsen_below_one_percent(c):
    Q = theodorsen_q(K17, a=-0.4, c=c)
    n = Q.shape[1]
    res = fit_rfa(K17, Q, "minimum-state", n_lags=n, optimize_lags=True)
    assert res.n_lag == n and res.D.shape == (n, n) and res.E.shape == (n, n)
    assert res.converged
    assert res.max_relative_error < 0.01
    # Between the tabulated points too (no over-fitting).
    kd = np.linspace(1e-4, 3.6, 400)
    Qd = theodorsen_q(kd, a=-0.4, c=c)
    assert np.abs(res.evaluate(kd) - Qd).max() / np.abs(Qd).max() < 0.01
    # Stable lags, inside the default bounds.
    assert np.all(np.diag(res.R) < 0) and np.all(res.lags < 36.0)


@pytest.mark.parametrize("c", [None, 0.6], ids=["2dof", "3dof"])
@pytest.mark.parametrize("optimizer", ["L-BFGS-B", "Nelder-Mead"])
def test_roger_four_lags_theodorsen(c, optimizer):
    Q = theodorsen_q(K17, a=-0.4, c=c)
    n = Q.shape[1]
    res = fit_rfa(K17, Q, "roger", n_lags=4, optimize_lags=True, lag_optimizer=optimizer)
    assert res.lags.shape == (4,) and res.n_lag == 4 * n
    assert res.max_relative_error < 0.01
    # Optimising the roots beats the default spread.
    base = fit_rfa(K17, Q, "roger", n_lags=4)
    np.testing.assert_allclose(base.lags, default_lag_roots(4, 3.6))
    assert res.cost < base.cost


def test_roger_structure_in_common_form():
    Q = theodorsen_q(K17, a=-0.4, c=0.6)
    res = fit_rfa(K17, Q, "roger", lags=[0.05, 0.3])
    n = 3
    np.testing.assert_array_equal(res.E, np.kron(np.ones((2, 1)), np.eye(n)))
    np.testing.assert_array_equal(res.R, np.kron(np.diag([-0.05, -0.3]), np.eye(n)))
    np.testing.assert_array_equal(res.roger_terms[1], res.D[:, n:])
    # Roger's own form equals the common-form evaluation.
    direct = roger_table(K17, [res.A0, res.A1, res.A2], res.roger_terms, res.lags)
    np.testing.assert_allclose(res.evaluate(K17), direct, rtol=0, atol=1e-12)


def test_roger_recovers_synthetic_exactly():
    rng = np.random.default_rng(3)
    gam = np.array([0.08, 0.35, 1.1])
    poly = [rng.standard_normal((2, 3)) for _ in range(3)]
    terms = rng.standard_normal((3, 2, 3))
    k = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 15)])
    Q = roger_table(k, poly, terms, gam)
    res = fit_rfa(k, Q, "roger", lags=gam)
    for got, want in zip((res.A0, res.A1, res.A2), poly, strict=True):
        np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(res.roger_terms, terms, atol=1e-9)
    assert res.max_relative_error < 1e-12
    # Optimised roots from a perturbed start find the true ones.
    opt = fit_rfa(k, Q, "roger", lags=gam * [1.4, 0.7, 1.3], optimize_lags=True)
    np.testing.assert_allclose(opt.lags, gam, rtol=1e-5)
    assert opt.max_relative_error < 1e-7


@pytest.mark.parametrize("exact_at_zero", [True, False])
def test_minimum_state_recovers_synthetic(exact_at_zero):
    gam = np.array([0.1, 0.4, 1.2])
    true = synthetic(3, 4, gam, seed=1)
    k = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 20)])
    Q = true.evaluate(k)
    res = fit_rfa(k, Q, "minimum-state", lags=gam, exact_at_zero=exact_at_zero)
    for name in ("A0", "A1", "A2"):
        np.testing.assert_allclose(getattr(res, name), getattr(true, name), atol=1e-8)
    np.testing.assert_allclose(rank_one_terms(res), rank_one_terms(true), atol=1e-8)
    np.testing.assert_array_equal(res.R, true.R)
    assert res.max_relative_error < 1e-10
    # Off the table as well: the function itself is recovered.
    kd = np.linspace(0, 3, 50)
    np.testing.assert_allclose(res.evaluate(kd), true.evaluate(kd), atol=1e-8)


def test_minimum_state_optimised_lags_recover_synthetic():
    gam = np.array([0.1, 0.4, 1.2])
    true = synthetic(3, 4, gam, seed=2)
    k = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 20)])
    res = fit_rfa(k, true.evaluate(k), "minimum-state", lags=gam * [1.5, 0.7, 1.3],
                  optimize_lags=True)
    np.testing.assert_allclose(res.lags, gam, rtol=1e-5)
    assert res.max_relative_error < 1e-6
    assert res.n_evaluations > 1


def test_alternating_least_squares_and_polish_on_a_hard_table():
    # A Roger table with 3 roots x 4 columns = 12 lag states, fitted with 3
    # minimum-state lags: no exact fit, so the sweeps do real work.
    rng = np.random.default_rng(4)
    gam = np.array([0.1, 0.4, 1.2])
    k = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 20)])
    Q = roger_table(k, [rng.standard_normal((3, 4)) for _ in range(3)],
                    rng.standard_normal((3, 3, 4)), gam)
    with pytest.warns(UserWarning, match="did not converge in 1 sweeps"):
        one = fit_rfa(k, Q, "minimum-state", n_lags=3, max_iter=1, polish=False)
    sweeps = fit_rfa(k, Q, "minimum-state", n_lags=3, polish=False)
    full = fit_rfa(k, Q, "minimum-state", n_lags=3)
    assert sweeps.converged and sweeps.n_iter > 5
    assert full.converged and full.info["polished"]
    assert full.cost <= sweeps.cost * (1 + 1e-12) < one.cost
    # The polished fit is a stationary point: more sweeps do not improve it.
    more = fit_rfa(k, Q, "minimum-state", n_lags=3, polish=False, max_iter=20000, tol=0)
    assert full.cost <= more.cost * (1 + 1e-9)
    # The reported cost is the weighted objective of the returned matrices.
    r = full.evaluate(k) - Q
    np.testing.assert_allclose(full.cost, np.sum(r.real**2 + r.imag**2) / 1.0, rtol=1e-9)


def test_exact_at_zero_machine_precision():
    k = np.concatenate([[0.0], K17[1:]])
    Q = theodorsen_q(k, a=-0.4, c=0.6)
    for method in ("minimum-state", "roger"):
        res = fit_rfa(k, Q, method)
        np.testing.assert_array_equal(res.evaluate([0.0])[0], Q[0].real)
        np.testing.assert_array_equal(res.A0, Q[0].real)
        free = fit_rfa(k, Q, method, exact_at_zero=False)
        assert np.abs(free.A0 - Q[0].real).max() > 1e-6  # the constraint does something
    # No k = 0 in the table: the smallest-k entry stands for Q(0).
    Q17 = theodorsen_q(K17, a=-0.4)
    np.testing.assert_array_equal(fit_rfa(K17, Q17).A0, Q17[0].real)
    # An explicit Q0.
    Q0 = theodorsen_q(np.array([0.0]), a=-0.4)[0].real
    np.testing.assert_array_equal(fit_rfa(K17, Q17, Q0=Q0).evaluate([0.0])[0], Q0)
    with pytest.warns(UserWarning, match="no small reduced frequency"):
        fit_rfa(K17[5:], Q17[5:])


def test_fixed_a2():
    rng = np.random.default_rng(5)
    gam = np.array([0.2, 0.9])
    k = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 12)])
    poly = [rng.standard_normal((2, 2)), rng.standard_normal((2, 2)), np.zeros((2, 2))]
    terms = rng.standard_normal((2, 2, 2))
    Q = roger_table(k, poly, terms, gam)
    res = fit_rfa(k, Q, "roger", lags=gam, A2=0)
    np.testing.assert_array_equal(res.A2, 0.0)
    np.testing.assert_allclose(res.roger_terms, terms, atol=1e-10)
    A2 = np.array([[1.0, 2.0], [3.0, 4.0]])
    Q2 = Q + (1j * k[:, None, None]) ** 2 * A2
    res = fit_rfa(k, Q2, "minimum-state", n_lags=2, A2=A2)
    np.testing.assert_array_equal(res.A2, A2)


def test_magnitude_and_physical_weighting():
    # A full-rank lag term fitted with one lag state at its root: the fit is
    # the weighted best rank-one approximation, so the weights decide which
    # elements it matches. Element (1, 1) is made 1000 times smaller.
    rng = np.random.default_rng(6)
    Q = roger_table(K17, [rng.standard_normal((3, 3)) for _ in range(3)],
                    3 * rng.standard_normal((1, 3, 3)), np.array([0.3]))
    Q[:, 1, 1] *= 1e-3
    peak = np.abs(Q).max(axis=0)
    fit = lambda **kw: fit_rfa(K17, Q, "minimum-state", lags=[0.3], **kw)  # noqa: E731
    plain = fit()
    rel = lambda r: r.error * np.abs(Q).max() / peak  # noqa: E731 - per-element relative
    assert rel(fit(magnitude_weighting=True))[1, 1] < 0.5 * rel(plain)[1, 1]
    # Physical weighting: a heavily weighted column or row is matched.
    heavy_col = fit(col_weights=[1, 1, 1e4])
    assert heavy_col.error[:, 2].max() < 1e-3 * plain.error[:, 2].max()
    heavy_row = fit(row_weights=[1e4, 1, 1])
    assert heavy_row.error[0].max() < 1e-3 * plain.error[0].max()
    # Frequency weights (nk, 1, 1) broadcast.
    w = np.where(K17 < 1, 10.0, 1.0)[:, None, None]
    low = fit(weights=w)
    err = lambda r: np.abs(r.evaluate(K17) - Q)[K17 < 1].max()  # noqa: E731
    assert err(low) < err(plain)


def test_evaluate_matches_matrix_form():
    gam = np.array([0.1, 0.4, 1.2])
    res = synthetic(3, 4, gam, seed=7)
    sb = np.array([0.3 + 0.2j, -0.05 + 1.0j, 2.0])
    want = [res.A0 + s * res.A1 + s**2 * res.A2
            + res.D @ np.linalg.solve(s * np.eye(3) - res.R, res.E) * s for s in sb]
    np.testing.assert_allclose(res.evaluate_s(sb), want, atol=1e-12)
    np.testing.assert_allclose(res.evaluate([0.5, 1.0]), res.evaluate_s([0.5j, 1.0j]))
    assert res.evaluate(0.5).shape == (1, 3, 4)


def test_result_is_frozen_and_reports():
    res = fit_rfa(K17, theodorsen_q(K17, a=-0.4), "roger", n_lags=2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.A0 = res.A1
    assert res.error.shape == (2, 2) and res.max_relative_error == res.error.max()
    assert res.shape == (2, 2) and res.method == "roger"
    with pytest.raises(AttributeError, match="roger"):
        _ = fit_rfa(K17, theodorsen_q(K17, a=-0.4)).roger_terms


def test_lags_as_roots_and_default_roots():
    Q = theodorsen_q(K17, a=-0.4)
    a = fit_rfa(K17, Q, lags=[0.05, 0.3])
    b = fit_rfa(K17, Q, lags=[-0.05, -0.3])
    np.testing.assert_array_equal(a.lags, b.lags)
    np.testing.assert_allclose(default_lag_roots(3, 4.0), 1.7 * 4.0 * np.array([1, 4, 9]) / 16)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Q": np.zeros((17, 2))}, r"`Q` must have shape \(nk, rows, cols\)"),
        ({"Q": np.zeros((16, 2, 2))}, r"nk = 17"),
        ({"k": K17[::-1]}, "strictly increasing"),
        ({"k": K17[:, None]}, r"`k` must have shape \(nk,\)"),
        ({"k": -K17}, "negative"),
        ({"method": "pade"}, "method"),
        ({"lags": [0.1, -0.2]}, "mixes signs"),
        ({"lags": [0.1, 0.1]}, "distinct"),
        ({"lags": [0.1, 0.2], "n_lags": 3}, "n_lags"),
        ({"weights": np.ones(5)}, "weights"),
        ({"row_weights": [1.0]}, "row_weights"),
        ({"weights": -np.ones((17, 1, 1))}, "positive"),
        ({"Q0": np.zeros(3)}, r"`Q0` must have shape \(2, 2\)"),
        ({"exact_at_zero": False, "Q0": np.zeros((2, 2))}, "exact_at_zero"),
        ({"optimize_lags": True, "lag_bounds": (1.0, 0.1)}, "lag_bounds"),
        ({"optimize_lags": True, "lag_optimizer": "BFGS"}, "lag_optimizer"),
    ],
)
def test_validation(kwargs, match):
    args = {"k": K17, "Q": theodorsen_q(K17, a=-0.4)}
    args.update(kwargs)
    k, Q = args.pop("k"), args.pop("Q")
    with pytest.raises(ValueError, match=match):
        fit_rfa(k, Q, **args)


def test_too_few_frequencies():
    k = np.array([0.0, 0.5, 1.0])
    Q = theodorsen_q(k, a=-0.4)
    with pytest.raises(ValueError, match="fewer than"):
        fit_rfa(k, Q, "roger", n_lags=4, exact_at_zero=False)


# --------------------------------------------------- the joint refinement (least_squares)

def _polish_cases() -> dict:
    """Minimum-state fits of the tables above (and of a beam wing), each with the refinement."""
    k0 = np.concatenate([[0.0], K17[1:]])
    rng = np.random.default_rng(4)
    kh = np.concatenate([[0.0], np.geomspace(0.01, 2.0, 20)])
    Qh = roger_table(kh, [rng.standard_normal((3, 4)) for _ in range(3)],
                     rng.standard_normal((3, 3, 4)), np.array([0.1, 0.4, 1.2]))
    rng = np.random.default_rng(6)
    Qw = roger_table(K17, [rng.standard_normal((3, 3)) for _ in range(3)],
                     3 * rng.standard_normal((1, 3, 3)), np.array([0.3]))
    Qw[:, 1, 1] *= 1e-3

    def wing():
        wing = BeamWing(4.0, 0.55, 0.35, 0.40, 8.0, 0.08, 2.0e4, 3.0e3, n_elements=8,
                        flap=(2.0, 4.0), hinge=0.75, flap_mass_per_length=0.6,
                        flap_inertia_per_length=0.002, flap_cg=0.8, hinge_stiffness=150.0)
        return wing.aerodynamics(wing.modal_analysis(5, g=0.02)).table(k0)

    return {
        "theodorsen-2dof-optimised": lambda **kw: fit_rfa(
            K17, theodorsen_q(K17, a=-0.4), n_lags=2, optimize_lags=True, **kw),
        "theodorsen-3dof-optimised": lambda **kw: fit_rfa(
            K17, theodorsen_q(K17, a=-0.4, c=0.6), n_lags=3, optimize_lags=True, **kw),
        "theodorsen-3dof-default": lambda **kw: fit_rfa(k0, theodorsen_q(k0, a=-0.4, c=0.6),
                                                        **kw),
        "theodorsen-3dof-free-A0": lambda **kw: fit_rfa(
            k0, theodorsen_q(k0, a=-0.4, c=0.6), exact_at_zero=False, **kw),
        "roger-table-3-lags": lambda **kw: fit_rfa(kh, Qh, n_lags=3, **kw),
        "magnitude-weighted": lambda **kw: fit_rfa(K17, Qw, lags=[0.3],
                                                   magnitude_weighting=True, **kw),
        "beam-wing-3-lags": lambda **kw: fit_rfa(wing().k, wing().Qh, n_lags=3, **kw),
    }


#: (max relative error, cost) of the same fits with the hand-written
#: Levenberg-Marquardt refinement that scipy.optimize.least_squares replaced
#: (recorded at commit b453042, before the change).
HAND_WRITTEN_LM = {
    "theodorsen-2dof-optimised": (0.0019425505321322306, 0.05031162398111891),
    "theodorsen-3dof-optimised": (0.0006592811607450096, 0.004691402239801227),
    "theodorsen-3dof-default": (0.01869303337003087, 5.526160530931203),
    "theodorsen-3dof-free-A0": (0.01218377389987726, 2.426525753014058),
    "roger-table-3-lags": (0.06333040337424584, 12.215227084466333),
    "magnitude-weighted": (0.08173156871540274, 0.22062433977293963),
    "beam-wing-3-lags": (0.06619947092176821, 46.14728046014447),
}


@pytest.mark.parametrize("case", list(HAND_WRITTEN_LM))
def test_least_squares_refinement_is_as_accurate_as_the_hand_written_one(case):
    res = _polish_cases()[case]()
    err, cost = HAND_WRITTEN_LM[case]
    # The same local minimum: the cost to round-off, the largest error (not
    # what is minimised) to the digits that round-off in the cost moves.
    assert res.cost <= cost * (1 + 1e-10)
    assert res.max_relative_error <= err * (1 + 1e-6)


@pytest.mark.parametrize("case", ["theodorsen-3dof-free-A0", "beam-wing-3-lags"])
def test_refined_fit_is_where_long_alternating_sweeps_go(case):
    # Independent of the refinement: 20000 sweeps without it approach the
    # same stationary point from above.
    fit = _polish_cases()[case]
    full = fit()
    sweeps = fit(polish=False, max_iter=20000, tol=0)
    assert full.info["polished"] and full.converged
    assert full.cost <= sweeps.cost * (1 + 1e-9)
    np.testing.assert_allclose(full.max_relative_error, sweeps.max_relative_error, rtol=1e-3)


def test_options_record_the_keywords_and_refit_alike():
    Q = theodorsen_q(K17, a=-0.4)
    opts = RFAOptions(n_lags=2, exact_at_zero=False)
    a = fit_rfa(K17, Q, **vars(opts))
    b = fit_rfa(K17, Q, n_lags=2, exact_at_zero=False)
    np.testing.assert_array_equal(a.D, b.D)
    np.testing.assert_array_equal(a.A0, b.A0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.n_lags = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="max_iter"):
        RFAOptions(max_iter=0)
