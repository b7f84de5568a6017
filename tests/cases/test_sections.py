"""The typical sections: equations, data, stability, the nonlinearity, identification.

The independent references use none of lftid's model code: the structural
matrices from the section data by hand, the 2-DOF quasi-steady loads in
Theodorsen's textbook form, the 3-DOF ones identified from
``lftid.ase.theodorsen_section`` (exact Theodorsen, tested against the
k method and Hodges & Pierce's determinant in tests/ase), and
``scipy.integrate.solve_ivp`` at rtol 1e-10.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import lftid
from lftid.ase import theodorsen, theodorsen_section
from lftid.ase.aero import quasi_steady_section
from lftid.cases import sections as S
from lftid.cases.families import family

NAMES = list(S.SECTION_MODELS)


def structural_mass(d, flap):
    """``Ms`` from the section data, written out (Theodorsen's definitions)."""
    m = d["mu"] * math.pi * d["rho"] * d["b"] ** 2
    b = d["b"]
    Sa, Ia = m * d["x_alpha"] * b, m * d["r_alpha"] ** 2 * b * b
    if not flap:
        return np.array([[m, Sa], [Sa, Ia]])
    Sb, Ib = m * d["x_beta"] * b, m * d["r_beta"] ** 2 * b * b
    cpl = Ib + b * (d["c"] - d["a"]) * Sb
    return np.array([[m, Sa, Sb], [Sa, Ia, cpl], [Sb, cpl, Ib]])


def textbook_loads_2dof(d, U):
    """Quasi-steady (C = 1) Theodorsen loads of the 2-DOF section as (Ma, Da, Ka).

    ``L = pi rho b^2 (h'' + U a' - b a alpha'') + 2 pi rho U b (h' + U alpha + b (1/2 - a)
    alpha')`` up, ``M = pi rho b^2 (b a h'' - U b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha'')
    + 2 pi rho U b^2 (a + 1/2) (...)`` nose up; ``h`` is down, so ``P = -L``.
    """
    rho, b, a = d["rho"], d["b"], d["a"]
    nc, circ = math.pi * rho * b * b, 2 * math.pi * rho * U * b
    # -P = L and M as rows of d'' , d', d coefficients; the loads are -(Ma d'' + Da d' + Ka d)
    Ma = np.array([[nc, -nc * b * a], [-nc * b * a, nc * b * b * (0.125 + a * a)]])
    Da = np.array([[circ, nc * U + circ * b * (0.5 - a)],
                   [-circ * b * (a + 0.5), nc * U * b * (0.5 - a)
                    - circ * b * (a + 0.5) * b * (0.5 - a)]])
    Ka = np.array([[0.0, circ * U], [0.0, -circ * b * (a + 0.5) * U]])
    return Ma, Da, Ka


def identified_loads(d, U):
    """(Ma, Da, Ka) with C(k) = 1, identified from exact Theodorsen ``Q(ik)``.

    ``q Q(ik) = w^2 Ma - i w Dnc - Knc - C(k) (i w Dc + Kc)``: real matrices
    solved from ``Q`` at four reduced frequencies by least squares.
    """
    b, rho = d["b"], d["rho"]
    q = 0.5 * rho * U * U
    n = 3 if "c" in d else 2
    ks = np.array([0.05, 0.2, 0.6, 1.5])
    rows, rhs = [], []
    for k in ks:
        w = k * U / b
        C = complex(theodorsen(k))
        Q = q * theodorsen_section(k, b, d["a"], d.get("c"))
        # unknowns [Ma, Dnc, Knc, Dc, Kc]: coefficients of the complex identity
        coef = np.array([w * w, -1j * w, -1.0, -1j * w * C, -C])
        rows += [coef.real, coef.imag]
        rhs += [Q.real, Q.imag]
    X = np.linalg.lstsq(np.array(rows), np.array(rhs).reshape(len(rows), -1), rcond=None)[0]
    Ma, Dnc, Knc, Dc, Kc = (X[i].reshape(n, n) for i in range(5))
    return Ma, Dnc + Dc, Knc + Kc


def element(kind, p, params, width):
    if kind == "cubic":
        return params["be"] * p ** 3
    w, dl = width, params["delta"]
    return params["kfp"] * w * (np.logaddexp(0, (p - dl) / w) - np.logaddexp(0, (-p - dl) / w))


def reference_response(name, rec, params, x0):
    """Integrate the section's equations by hand, sample interval by sample interval."""
    dofs, kind = S.SECTION_MODELS[name]
    d = S.SECTION2 if dofs == 2 else S.SECTION3
    U = d["speed"]
    Ms = structural_mass(d, dofs == 3)
    Ma, Da, Ka = textbook_loads_2dof(d, U) if dofs == 2 else identified_loads(d, U)
    springs = ([params["kh"], params["ka"]] if dofs == 2 else
               [d["kh"], params["ka"], params["kb"]])
    cubic_springs = ([2800.0, 1000.0] if dofs == 2 else [5500.0, 2200.0, 220.0])
    Ds = np.diag(2 * d["zeta"] * np.sqrt(np.array(cubic_springs) * np.diag(Ms)))
    M, D, K = Ms + Ma, Ds + Da, np.diag(springs) + Ka
    n, j = dofs, dofs - 1
    t, u = rec.t, rec.u[:, 0]

    def rhs(tk, x, i):
        uk = u[i] + (u[i + 1] - u[i]) * (tk - t[i]) / (t[i + 1] - t[i])
        pos, vel = x[:n], x[n:]
        f = -D @ vel - K @ pos
        p = vel[j] if kind == "cubic" else pos[j]
        f[j] += uk - element(kind, p, params, d["width"])
        return np.concatenate([vel, np.linalg.solve(M, f)])

    xs = [np.asarray(x0, dtype=float)]
    for i in range(t.size - 1):
        sol = solve_ivp(rhs, (t[i], t[i + 1]), xs[-1], method="DOP853", rtol=1e-10,
                        atol=1e-13, args=(i,))
        xs.append(sol.y[:, -1])
    return np.array(xs)[:, :n]


@pytest.mark.parametrize("name", NAMES)
def test_section_data_agree_with_an_independent_integration_of_the_equations(name):
    rec = S.section_record(name, duration=2.0, n_samples=201)
    ref = reference_response(name, rec, S.section_truth(name),
                             list(S.section_x0(name).values()))
    assert rec.output_names == ("h", "alpha", "beta")[: ref.shape[1]]
    np.testing.assert_allclose(rec.y, ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_lftid_adaptive_simulation_agrees_with_the_independent_integration():
    # the default DOP853 path of lftid.simulate, on a short record of the 3-DOF freeplay
    name = "section3_freeplay"
    rec = S.section_record(name, duration=0.5, n_samples=51)
    sim = lftid.simulate(S.section_model(name), S.section_truth(name), S.section_x0(name), rec)
    ref = reference_response(name, rec, S.section_truth(name),
                             list(S.section_x0(name).values()))
    np.testing.assert_allclose(sim.y, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("flap", [False, True])
def test_quasi_steady_loads_are_theodorsens_with_C_equal_to_one(flap):
    d = S.SECTION3 if flap else S.SECTION2
    mine = quasi_steady_section(d["b"], d["a"], d.get("c"), d["speed"], d["rho"])
    for a, b in zip(mine, identified_loads(d, d["speed"]), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    if not flap:
        for a, b in zip(mine, textbook_loads_2dof(d, d["speed"]), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def _rms_change(name, off):
    model, truth = S.section_model(name), S.section_truth(name)
    rec = S.section_record(name)
    y0 = lftid.simulate(model, {**truth, **off}, S.section_x0(name), rec, integrator="RK4",
                        refine=16).y
    return np.sqrt(np.mean((rec.y - y0) ** 2, axis=0) / np.mean(rec.y ** 2, axis=0))


@pytest.mark.parametrize("name", NAMES)
def test_the_nonlinearity_changes_the_hinge_response_by_more_than_ten_percent(name):
    # without it: no cubic damper; the freeplay spring without its gap (delta = 0)
    off = {"be": 0.0} if "cubic" in name else {"delta": 0.0}
    change = _rms_change(name, off)
    assert change[-1] > 0.25                  # the DOF of the nonlinear hinge
    assert change.min() > 0.02                # and it is felt by every output


def _eigenvalues(name, params):
    return np.linalg.eigvals(S.section_model(name).matrices(params)["A"])


@pytest.mark.parametrize("name", NAMES)
def test_the_linear_part_at_the_truth_is_stable_oscillatory_and_lightly_damped(name):
    truth = S.section_truth(name)
    cases = [truth]
    if "kfp" in truth:  # inside the gap (the linear spring) and beyond it (both springs)
        j = "ka" if name.startswith("section2") else "kb"
        cases.append({**truth, j: truth[j] + truth["kfp"]})
    for params in cases:
        ev = _eigenvalues(name, params)
        assert np.all(ev.real < 0)
        assert np.all(np.abs(ev.imag) > 0)    # every mode oscillates
        zeta = -ev.real / np.abs(ev)
        assert zeta.min() < 0.05              # the pitch or flap mode: a few percent
        assert zeta.max() < 0.15


def test_the_documented_modes_of_the_two_sections():
    f2 = sorted(e.imag / (2 * np.pi) for e in _eigenvalues("section2_cubic",
                                                           S.SECTION2_CUBIC_TRUE) if e.imag > 0)
    f3 = sorted(e.imag / (2 * np.pi) for e in _eigenvalues("section3_cubic",
                                                           S.SECTION3_CUBIC_TRUE) if e.imag > 0)
    np.testing.assert_allclose(f2, [1.866, 4.566], atol=2e-3)
    np.testing.assert_allclose(f3, [1.884, 5.091, 9.886], atol=2e-3)


def test_the_freeplay_spring_has_an_exact_mirror_that_the_bounds_exclude():
    # ka p + kfp G(p; delta) = (ka + 2 kfp) p - kfp G(p; -delta): the same model
    name = "section2_freeplay"
    t = S.section_truth(name)
    mirror = {"kh": t["kh"], "ka": t["ka"] + 2 * t["kfp"], "kfp": -t["kfp"], "delta": -t["delta"]}
    rec = S.section_record(name, duration=1.0, n_samples=101)
    model = S.section_model(name)
    a = lftid.simulate(model, t, S.section_x0(name), rec, integrator="RK4", refine=8).y
    b = lftid.simulate(model, mirror, S.section_x0(name), rec, integrator="RK4", refine=8).y
    np.testing.assert_allclose(a, b, atol=1e-12)
    # the freeplay element declares both non-negative: the mirror is no solution of the model
    lo = {k: v[0] for k, v in model.parameter_bounds.items()}
    assert set(lo) == {"kfp", "delta"}
    assert all(t[k] >= lo[k] for k in lo)
    assert mirror["kfp"] < lo["kfp"] and mirror["delta"] < lo["delta"]


@pytest.mark.parametrize("name", ["section2-cubic", "section2-freeplay", "section3-cubic",
                                  "section3-freeplay"])
def test_kogan_from_five_percent_off_recovers_the_truth(name):
    fam = family(name)
    guess = {k: v * (1 + 0.05 * (-1) ** i) for i, (k, v) in enumerate(fam.truth.items())}
    x0 = [1.05 * x for x in fam.x0_true]
    res = lftid.estimate(fam.model, list(fam.records), guess, free=fam.free, x0=x0,
                         estimate_x0="all", method="kogan")
    assert res.converged, res.message
    assert fam.reached_truth(res)
    for p in fam.free:  # within the noise's scatter of the true value
        assert abs(res.params[p] - fam.truth[p]) < 4 * res.standard_errors[p] + 1e-6 * abs(
            fam.truth[p]), p
        assert abs(res.params[p] / fam.truth[p] - 1) < 0.01, p


def test_model_names_and_options():
    m = S.section2("freeplay")
    assert m.state_names == ("h", "alpha", "hdot", "alphadot")
    assert m.parameter_names == ("kh", "ka", "kfp", "delta")
    assert S.section3("cubic").parameter_names == ("ka", "kb", "be")
    assert S.section_model("section3-cubic").n_states == 6
    with pytest.raises(ValueError, match="nonlinearity"):
        S.section2("quadratic")
    with pytest.raises(ValueError, match="unknown section"):
        S.section_record("section4_cubic")
    with pytest.raises(ValueError, match="speed"):
        S.section3(speed=-1.0)
    slow = S.section2("cubic", speed=5.0).matrices(S.SECTION2_CUBIC_TRUE)["A"]
    assert not np.allclose(slow, S.section2("cubic").matrices(S.SECTION2_CUBIC_TRUE)["A"])
    u = S.section_input(np.linspace(0, 4, 4001), 2.0)
    assert np.sqrt(np.mean(u ** 2)) == pytest.approx(2.0, rel=1e-3)
    noisy = S.section_record("section2_cubic", noise=S.SECTION_NOISE["section2_cubic"], seed=3)
    clean = S.section_record("section2_cubic")
    sd = np.std(noisy.y - clean.y, axis=0)
    np.testing.assert_allclose(sd, S.SECTION_NOISE["section2_cubic"], rtol=0.15)
