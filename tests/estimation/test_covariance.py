"""The coloured-residual correction of the Cramer-Rao bounds, in both conventions.

Each convention is checked against a second implementation of its
correlation sum: numpy's ``np.correlate`` for the lags and a plain double
loop over the sample pairs, ``F = sum_i sum_j G_i Rvv(i - j) G_j'``.
"""

from __future__ import annotations

import numpy as np
import pytest

import lftid
from lftid.cases.cubic_damper import cubic_damper, cubic_damper_record
from lftid.config import ConfigError, parse_config
from lftid.estimation.covariance import COLOURED_CONVENTIONS, coloured_convention, cramer_rao


def _problem(N: int = 40, r: int = 2, c: int = 3, seed: int = 0):
    """Sensitivities (N, r, c) and residuals (N, r) coloured and cross-correlated at a lag."""
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(N, r, c))
    w = rng.normal(size=(N + 3, r))
    e = np.empty((N, r))
    e[:, 0] = w[3:, 0] + 0.8 * w[2:-1, 0]
    e[:, 1] = 0.5 * w[3:, 1] + 0.9 * w[:-3, 0]  # output 1 lags output 0 by 3 samples
    return S, e


def _lag(e: np.ndarray, k: int) -> np.ndarray:
    """``sum_i e_{i+k} e_i'`` for ``k >= 0``, from np.correlate channel pair by pair."""
    N, r = e.shape
    out = np.empty((r, r))
    for a in range(r):
        for b in range(r):
            out[a, b] = np.correlate(e[:, a], e[:, b], mode="full")[N - 1 + k]
    return out


def _direct(S: np.ndarray, e: np.ndarray, convention: str) -> np.ndarray:
    """``V^-1 F V^-1`` by the double sum over sample pairs, ``Q = R^-1`` (R diagonal)."""
    N, _, c = S.shape
    R = np.diag((e ** 2).mean(axis=0))
    Q = np.linalg.inv(R)
    V = sum(S[i].T @ Q @ S[i] for i in range(N))
    F = np.zeros((c, c))
    for i in range(N):
        for j in range(N):
            k = i - j
            if convention == "morelli-klein":
                Rvv = _lag(e, k) / N if k >= 0 else _lag(e, -k).T / N
            else:  # SIDPAC: unbiased, the same block at +k and -k
                Rvv = _lag(e, abs(k)) / (N - abs(k))
            F += S[i].T @ Q @ Rvv @ Q @ S[j]
    Vinv = np.linalg.inv(V)
    P = Vinv @ F @ Vinv
    return 0.5 * (P + P.T)


@pytest.mark.parametrize("convention", COLOURED_CONVENTIONS)
def test_the_coloured_covariance_equals_the_double_sum_over_sample_pairs(convention):
    S, e = _problem()
    N, r, c = S.shape
    unc = cramer_rao(["a", "b", "c"], np.ones(c), [S], [e], [np.ones((N, r), bool)], None,
                     coloured=convention, max_lag=None)
    ref = _direct(S, e, convention)
    np.testing.assert_allclose(unc.covariance, ref, rtol=1e-11, atol=0)
    assert unc.coloured and unc.convention == convention


def test_the_conventions_differ_in_the_normalisation_and_the_block_at_minus_k():
    S, e = _problem()
    N, r, c = S.shape
    masks = [np.ones((N, r), bool)]
    mk, sp = (cramer_rao(["a", "b", "c"], np.ones(c), [S], [e], masks, None, coloured=cv)
              for cv in COLOURED_CONVENTIONS)
    ratio = sp.standard_errors / mk.standard_errors
    assert not np.allclose(ratio, 1.0, rtol=1e-3)
    # one output, lags kept short next to the record: the only difference left is
    # N / (N - k), so the two agree to within max_lag / N
    one = [S[:, :1]], [e[:, :1]], [np.ones((N, 1), bool)]
    mk1, sp1 = (cramer_rao(["a", "b", "c"], np.ones(c), *one, None, coloured=cv, max_lag=1)
                for cv in COLOURED_CONVENTIONS)
    np.testing.assert_allclose(sp1.standard_errors, mk1.standard_errors, rtol=2 / N)


def test_white_residuals_are_the_default_and_true_means_the_textbook_convention():
    S, e = _problem()
    N, r, c = S.shape
    args = (["a", "b", "c"], np.ones(c), [S], [e], [np.ones((N, r), bool)], None)
    white = cramer_rao(*args)
    assert not white.coloured and white.convention is None
    np.testing.assert_array_equal(cramer_rao(*args, coloured=True).covariance,
                                  cramer_rao(*args, coloured="morelli-klein").covariance)
    assert coloured_convention(False) is None and coloured_convention(None) is None


def test_estimate_takes_the_sidpac_convention_and_records_it():
    model, data = cubic_damper(), cubic_damper_record(noise=0.01, seed=3, n_samples=301)
    kw = dict(x0={"pos": 0.5}, method="kogan")
    res = {cv: lftid.estimate(model, data, {"k": 3.8, "be": 0.9}, coloured_residuals=cv, **kw)
           for cv in (False, "morelli-klein", "sidpac")}
    assert res["sidpac"].options["coloured_residuals"] == "sidpac"
    assert res[False].options["coloured_residuals"] is False
    assert res["sidpac"].params == res["morelli-klein"].params == res[False].params
    se = {cv: np.array(list(r.standard_errors.values())) for cv, r in res.items()}
    assert not np.allclose(se["sidpac"], se["morelli-klein"], rtol=1e-6)


def test_an_unknown_convention_is_refused_naming_the_value_and_the_choices():
    model, data = cubic_damper(), cubic_damper_record(n_samples=21)
    with pytest.raises(ValueError, match=r"`coloured_residuals` must be .*'sidpac'.*'colores'"):
        lftid.estimate(model, data, {"k": 4.0, "be": 1.0}, coloured_residuals="colores")
    toml = ('[model]\nbenchmark = "cubic_damper"\n[[record]]\nbenchmark = "cubic_damper"\n'
            '[estimate]\ncoloured_residuals = "sidpak"\n')
    with pytest.raises(ConfigError, match=r"estimate\.coloured_residuals.*did you mean 'sidpac'"):
        parse_config(toml).build()
    ok = toml.replace('"sidpak"', '"sidpac"')
    assert parse_config(ok).build().config["estimate"]["coloured_residuals"] == "sidpac"


def test_scaled_inverse_keeps_the_directions_only_the_units_make_weak():
    from lftid.estimation.covariance import scaled_inverse

    rng = np.random.default_rng(4)
    B = rng.standard_normal((5, 5))
    A = B @ B.T + 5 * np.eye(5)                  # well conditioned
    D = np.diag([1e-6, 1.0, 1e3, 1e5, 1e7])      # units: variances beside derivatives
    V = D @ A @ D                                # cond(V) ~ 1e26
    exact = np.linalg.inv(D) @ np.linalg.inv(A) @ np.linalg.inv(D)
    np.testing.assert_allclose(scaled_inverse(V), exact, rtol=1e-9)
    # unscaled, the pseudo-inverse drops the weak directions: the first bound collapses
    assert np.linalg.pinv(V)[0, 0] < 1e-3 * exact[0, 0]
