"""The problem families: the grid, the starts, the verdict, and the registry's new cases."""

import dataclasses

import numpy as np
import pytest

import lftid
from lftid.cases.cubic_damper import cubic_damper
from lftid.cases.families import FAMILY_NAMES, Family, family
from lftid.cases.registry import CASES
from lftid.config import load_config

NEW_CASES = ["section2_cubic", "section2_freeplay", "section3_cubic", "section3_freeplay",
             "pendulum"]


def test_the_family_names():
    assert FAMILY_NAMES == ("cubic-damper", "section2-cubic", "section2-freeplay",
                            "section3-cubic", "section3-freeplay", "pendulum", "hfb320",
                            "generic-uav")
    with pytest.raises(ValueError, match="unknown family"):
        family("duffing")


def test_family_is_cached_and_read_only():
    fam = family("section2-cubic")
    assert family("section2-cubic") is fam
    with pytest.raises(TypeError):
        fam.truth["kh"] = 1.0  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        fam.rtol = 1.0  # type: ignore[misc]
    assert not fam.x0_true[0].flags.writeable


def test_guess_scales_the_axes_and_the_fixed_parameters_only():
    fam = family("section2-cubic")
    assert fam.axes == (("kh",), ("ka",)) and dict(fam.fixed_scale) == {"be": 2.0}
    g = fam.guess(0.5, 2.0)
    assert g == {"kh": 0.5 * 2800.0, "ka": 2.0 * 1000.0, "be": 2.0 * 0.5}
    np.testing.assert_allclose(fam.factors(), np.geomspace(0.5, 2.0, 7))
    assert fam.factors()[3] == pytest.approx(1.0)
    assert len(fam.factors(5)) == 5
    # parameters that are not free stay at the truth
    model = cubic_damper(estimate_damping=True)
    t = np.linspace(0.0, 1.0, 11)
    rec = lftid.Record(t, np.zeros(11), np.zeros((11, 2)), inputs=["F"], outputs=["pos", "vel"])
    f = Family("t", "", model, (rec,), {"k": 4.0, "be": 0.5, "c": 0.2},
               (np.array([0.5, 0.0]),), ("k", "be"), (("k",), ()), {"be": 3.0})
    assert f.guess(2.0, 7.0) == {"k": 8.0, "be": 1.5, "c": 0.2}


def test_the_starts_from_zero_and_from_the_measurements():
    fam = family("section3-cubic")
    rec = fam.records[0]
    z = fam.x0_from_zero()
    assert len(z) == 1 and np.all(z[0] == 0.0)
    m = fam.x0_from_measurements()[0]
    assert fam.measured == ("h", "alpha", "beta")
    np.testing.assert_array_equal(m[:3], rec.y[0])     # h, alpha, beta: the first samples
    np.testing.assert_array_equal(m[3:], 0.0)          # the rates are not measured
    assert np.abs(m[:3] - fam.x0_true[0][:3]).max() < 1e-3   # the noise only
    p = family("pendulum").x0_from_measurements()[0]
    assert p[1] == 0.0 and p[0] == family("pendulum").records[0].y[0, 0]


def test_states_that_are_not_estimated_keep_their_given_values():
    base = family("section2-cubic")
    given = (np.array([0.3, -0.2, 0.1, 0.4]),)
    f = dataclasses.replace(base, estimate_x0=("alpha", "hdot"), x0_given=given)
    np.testing.assert_array_equal(f.x0_from_zero()[0], [0.3, 0.0, 0.0, 0.4])
    np.testing.assert_array_equal(f.x0_from_measurements()[0],
                                  [0.3, base.records[0].y[0, 1], 0.0, 0.4])
    np.testing.assert_array_equal(f.x0_from_truth()[0], [0.3, 0.05, 0.0, 0.4])
    g = dataclasses.replace(base, estimate_x0="none", x0_given=given)
    np.testing.assert_array_equal(g.x0_from_measurements()[0], given[0])
    with pytest.raises(ValueError, match="measured"):
        dataclasses.replace(base, measured=("hdot",))


def test_reached_truth_needs_convergence_and_the_reference_within_rtol():
    fam = family("pendulum")
    assert dict(fam.truth) == {"w2": 19.62, "c": 0.2}
    assert all(abs(fam.reference[p] / fam.truth[p] - 1) < 1e-3 for p in fam.free)
    res = fam.run(fam.guess(1.26, 0.8), "ql2")
    assert res.converged and fam.reached_truth(res)
    off = dataclasses.replace(res, params={**res.params, "c": fam.reference["c"] * 1.02})
    assert not fam.reached_truth(off) and fam.reached_truth(off, rtol=0.03)
    assert not fam.reached_truth(dataclasses.replace(res, converged=False))
    assert fam.tolerance()["w2"] == pytest.approx(1e-2 * fam.reference["w2"])


def test_a_family_checks_its_axes():
    fam = family("pendulum")
    with pytest.raises(ValueError, match="axes"):
        dataclasses.replace(fam, axes=(("w2",), ("b",)))
    with pytest.raises(ValueError, match="axes"):
        dataclasses.replace(fam, axes=(("w2",), ("w2",)))
    with pytest.raises(ValueError, match="axes"):
        dataclasses.replace(fam, fixed_scale={"w2": 2.0})
    with pytest.raises(ValueError, match="x0_true"):
        dataclasses.replace(fam, x0_true=())


@pytest.mark.slow  # its 30 s record is simulated by DOP853: some 4 s
def test_the_cubic_damper_family():
    fam = family("cubic-damper")
    rec = fam.records[0]
    assert rec.n_samples == 601 and rec.t[-1] == 30.0
    assert fam.axes == (("k",), ("be",)) and fam.estimate_x0 == "all"
    res = fam.run(fam.guess(0.5, 2.0), "kogan", start="measured")
    assert fam.reached_truth(res)


@pytest.mark.parametrize("name", NEW_CASES)
def test_the_registry_builds_each_new_case_from_a_toml_like_table(name):
    case = CASES[name]
    model = case.build(dict(case.options))
    guess, x0 = case.defaults(dict(case.options))
    assert set(guess) == set(model.parameter_names) and set(x0) == set(model.state_names)
    rec = case.simulated_record(noise=0.0, seed=0, n_samples=51, duration=0.5, params=None)
    assert rec.n_samples == 51 and rec.output_names == model.output_names
    cfg = load_config({"model": {"case": name, "options": dict(case.options)},
                       "estimate": {"method": "kogan", "estimate_x0": "all"}})
    exp = cfg.build()
    assert exp.model.parameter_names == model.parameter_names
    assert exp.records[0].n_samples == case.record()["n_samples"]
    res = exp.estimate()
    assert res.converged, res.message
    truth = {k: v / 1.05 for k, v in guess.items()}
    assert all(abs(res.params[k] / truth[k] - 1) < 0.02 for k in truth)


def test_a_section_case_takes_its_speed_option():
    cfg = load_config({"model": {"case": "section2_cubic", "options": {"speed": 5.0}},
                       "record": [{"case": "section2_cubic", "n_samples": 101,
                                   "duration": 1.0, "noise": 1e-4, "seed": 2}]})
    exp = cfg.build()
    slow = lftid.cases.section2("cubic", speed=5.0).matrices(lftid.cases.SECTION2_CUBIC_TRUE)
    np.testing.assert_allclose(exp.model.matrices(lftid.cases.SECTION2_CUBIC_TRUE)["A"],
                               slow["A"])
    assert exp.records[0].n_samples == 101


@pytest.mark.slow
def test_the_flight_test_family():
    try:
        fam = family("hfb320")
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent: {exc}")
    assert fam.estimate_x0 == "none" and dict(fam.options) == {"weights": "ml"}
    assert fam.axes[0] == ("CD0", "CDV", "CDal", "CL0", "CLV", "CLal")
    np.testing.assert_array_equal(fam.x0_from_zero()[0], fam.x0_true[0])
    assert dict(fam.reference) == dict(fam.truth)
    res = fam.run(fam.guess(0.5, 2.0), "kogan")
    assert fam.reached_truth(res)


@pytest.mark.slow
def test_the_generic_uav_family():
    fam = family("generic-uav")
    assert fam.estimate_x0 == ("xi14", "xi13", "xi7", "xi12")
    assert fam.truth["be"] == 0.01
    assert fam.reference["be"] == pytest.approx(0.00867, rel=1e-2)  # IC set 3's solution
    # the paper's guesses: th1 and th2 by the first factor, be by the second
    g = fam.guess(1.5, 2.0)
    assert g["be"] == 0.02 and g["th1"] == 1.5 * fam.truth["th1"]
    assert g["th2"] == 1.5 * fam.truth["th2"]
    res = fam.run(g, "kogan", max_steps=100)
    assert fam.reached_truth(res)
