"""Flags of an estimate: structured, starring exactly their components, stored losslessly."""

import json

import numpy as np

from lftid import AffineMatrix, LFTModel, Record, estimate, simulate
from lftid.estimation.covariance import cramer_rao
from lftid.estimation.result import Estimate, Flag

LABELS = ["a", "c", "k"]


def _uncertainty():
    """k is barely seen by the outputs (tiny sensitivity): its standard error is large."""
    rng = np.random.default_rng(1)
    N = 200
    Yz = np.zeros((N, 1, 3))
    Yz[:, 0, 0] = np.sin(np.linspace(0, 6, N))
    Yz[:, 0, 1] = np.cos(np.linspace(0, 6, N))
    Yz[:, 0, 2] = 1e-4 * rng.standard_normal(N)
    residuals = [0.1 * rng.standard_normal((N, 1))]
    values = np.array([1.0, 2.0, 3.0])
    return cramer_rao(LABELS, values, [Yz], residuals, [np.ones((N, 1), bool)], None)


def _estimate(flags) -> Estimate:
    unc = _uncertainty()
    return Estimate(
        params={"a": 1.0, "c": 2.0, "k": 3.0}, x0=[np.zeros(1)], free_parameters=LABELS,
        free_states=[[]], converged=True, status="converged", message="test", method="ql2",
        n_steps=1, n_iterations=1, history=[], cost=0.01, cost_initial=1.0, n_samples=200,
        state_names=["x"], output_names=["y"], guess={"a": 1.0, "c": 2.0, "k": 3.0},
        fitted=[np.zeros((200, 1))], labels=LABELS, covariance=unc.covariance,
        standard_errors=dict(zip(LABELS, map(float, unc.standard_errors), strict=True)),
        correlation=unc.correlation, noise_covariance=unc.noise_covariance, flags=flags)


def _starred(text: str) -> set[str]:
    return {line.split()[0] for line in text.splitlines()
            if line.startswith("  ") and line.rstrip().endswith(" *")}


def test_only_the_flagged_component_is_starred_although_a_occurs_in_the_flag_text():
    unc = _uncertainty()
    se = dict(zip(LABELS, unc.standard_errors, strict=True))
    # the independent rule: a standard error above 10 % of the estimate
    expected = {k for k, v in zip(LABELS, [1.0, 2.0, 3.0], strict=True) if se[k] > 0.1 * v}
    assert expected == {"k"}
    assert [f.components for f in unc.flags] == [("k",)]
    text = unc.flags[0].text
    assert "a" in text  # "standard error"
    assert _starred(_estimate(unc.flags).summary()) == expected


def test_a_correlation_flag_stars_its_pair_not_c_although_c_occurs_in_correlated():
    flag = Flag.correlation("a", "k", 0.99)
    assert flag.kind == "correlation" and flag.values == (0.99,)
    assert "a and k" in flag and str(flag) == flag.text and "c" in flag
    assert _starred(_estimate([flag]).summary()) == {"a", "k"}


def test_flags_survive_json_unchanged():
    est = _estimate([*_uncertainty().flags, Flag.correlation("a", "c", -0.97)])
    back = Estimate.from_json(est.to_json())
    assert back.flags == est.flags
    assert json.loads(est.to_json())["flags"] == [f.text for f in est.flags]


def test_a_result_written_with_flags_as_plain_strings_loads_them_as_text_only_flags():
    d = _estimate([Flag.correlation("a", "c", 0.99)]).to_dict()
    del d["flag_details"]
    d["flags"] = ["k: standard error 2 is 70% of the estimate 3"]
    back = Estimate.from_dict(json.loads(json.dumps(d)))
    assert back.flags == [Flag("text", (), (), d["flags"][0])]
    assert "70%" in back.flags[0]
    assert _starred(back.summary()) == set()


def _blind_to_k(copy_of: int | None = None):
    """The outputs do not depend on k (zero column), or k's column repeats another's."""
    rng = np.random.default_rng(2)
    N = 200
    Yz = np.zeros((N, 1, 3))
    Yz[:, 0, 0] = np.sin(np.linspace(0, 6, N))
    Yz[:, 0, 1] = np.cos(np.linspace(0, 6, N))
    if copy_of is not None:
        Yz[:, 0, 2] = Yz[:, 0, copy_of]
    residuals = [0.1 * rng.standard_normal((N, 1))]
    return cramer_rao(LABELS, np.array([1.0, 2.0, 3.0]), [Yz], residuals,
                      [np.ones((N, 1), bool)], None)


def test_a_parameter_the_outputs_do_not_see_is_flagged_not_identifiable_and_only_it_starred():
    unc = _blind_to_k()
    # the pseudo-inverse alone gives k a standard error of 0: confident, and wrong
    assert [(f.kind, f.components) for f in unc.flags] == [("not_identifiable", ("k",))]
    assert np.isinf(unc.standard_errors[2]) and np.all(np.isfinite(unc.standard_errors[:2]))
    assert "k" in str(unc.flags[0])
    assert _starred(_estimate(unc.flags).summary()) == {"k"}


def test_two_parameters_with_one_column_are_flagged_together_and_c_is_not_starred():
    unc = _blind_to_k(copy_of=0)
    assert [(f.kind, f.components) for f in unc.flags] == [("not_identifiable", ("a", "k"))]
    assert _starred(_estimate(unc.flags).summary()) == {"a", "k"}


def test_a_not_identifiable_flag_survives_json():
    est = _estimate(_blind_to_k().flags)
    assert est.flags
    assert Estimate.from_json(est.to_json()).flags == est.flags


def test_an_initial_state_no_output_sees_is_the_only_starred_row_of_a_singular_estimate():
    # pos, vel observed; x3 decays on its own and reaches no output
    A = AffineMatrix([[0, 1, 0], [0, -0.2, 0], [0, 0, -1.0]],
                     {"k": [[0, 0, 0], [-1, 0, 0], [0, 0, 0]]})
    model = LFTModel(A, B1=[[0], [1], [0]], C1=[[1, 0, 0]], inputs=["F"],
                     states=["pos", "vel", "x3"])
    t = np.linspace(0, 8, 161)
    data = simulate(model, {"k": 4.0}, [0.5, -0.2, 1.0], Record(t, np.sin(t))).to_record()
    res = estimate(model, data, {"k": 3.0}, estimate_x0="all", aids="none")
    assert res.status == "singular"
    assert [f.components for f in res.flags if f.kind == "not_identifiable"] == [
        ("x0[0].x3",)]
    assert _starred(res.summary()) == {"x0[0].x3"}
