"""The full UAV study (`lftid demo`), run once a session (``full_study`` in conftest.py).

About five minutes on 2 cores: marked ``slow`` (``make bench`` runs it). The quick
version's structure is tested in ``test_uav_study.py``; here the numbers docs/uav-study.md
quotes are checked against the paper's claims and against independent references.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lftid.cases.generic_uav import generic_uav
from lftid.record import Record
from lftid.simulate import simulate
from lftid.studies.uav import LCO_INTEGRATOR, METHODS

pytestmark = pytest.mark.slow


def test_plain_kogan_reaches_the_truth_from_most_of_the_papers_guesses(full_study):
    # the paper: Kogan 6 of 8 to the truth at th = 1.5 th_true (2 to another solution)
    cells = full_study["table4"]["paper_grid"]["ours"]["kogan"]
    assert sum(c.isdigit() for c in cells) >= 6, cells


def test_the_limit_cycle_follows_the_harmonic_balance(full_study):
    # one-harmonic balance of the cubic damper: amplitude sqrt(4 be_c / 3 be) / w
    lco = full_study["responses"]["lco"]
    for r in lco["rows"]:
        assert r["rotation_amplitude"] == pytest.approx(
            r["rotation_amplitude_harmonic_balance"], rel=0.1)
    assert lco["log_slope"] == pytest.approx(-0.5, abs=0.05)


def test_the_fixed_grid_limit_cycle_equals_the_adaptive_one(full_study):
    """The study simulates the cycle with RK4 on its 0.5 ms grid; DOP853 is the reference."""
    assert LCO_INTEGRATOR == "RK4"
    uav = generic_uav()
    t = np.linspace(0.0, 3.0, 6001)
    rec = Record(t, np.full((t.size, 1), 0.1), inputs=["uac"])
    late = t >= 2.25
    amp = {}
    for method in ("DOP853", LCO_INTEGRATOR):
        sim = simulate(uav.lft, uav.true_parameters, None, rec, integrator=method)
        rot = uav.hinge_rotation(sim.x)[late]
        r = rot - np.polyval(np.polyfit(t[late], rot, 2), t[late])
        amp[method] = 0.5 * (r.max() - r.min())
    assert amp[LCO_INTEGRATOR] == pytest.approx(amp["DOP853"], rel=1e-5)
    row = next(r for r in full_study["responses"]["lco"]["rows"]
               if math.isclose(r["be"], uav.true_parameters["be"]))
    assert row["rotation_amplitude"] == pytest.approx(amp["DOP853"], rel=1e-4)


def test_every_truth_run_fits_to_the_correct_cost(full_study):
    j_star = full_study["table3"]["sets"]["3"]["J/N"]
    for r in full_study["runs"]:
        if r["outcome"] == "truth":
            assert r["cost"] == pytest.approx(j_star, rel=1e-2)
    # the solutions reached elsewhere fit worse than the correct one, as the paper's
    # other solution does (J/N 13 times its correct one)
    for o in full_study["other_solutions"]:
        assert o["J/N"] > j_star


def test_the_verdict_counts_come_from_the_runs(full_study):
    grid = [r for r in full_study["runs"] if r["grid"] == "line" and r["aid"] == "plain"
            and any(math.isclose(r["be"], b) for b in full_study["settings"]["be_paper"])]
    counts = full_study["verdict"]["paper_grid"]["comparison"]["truth"]
    for mt in METHODS:
        assert counts[mt] == sum(r["outcome"] == "truth" for r in grid if r["method"] == mt)
