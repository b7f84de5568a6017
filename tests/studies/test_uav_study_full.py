"""The full UAV study (`lftid demo`), run once a session (``full_study`` in conftest.py).

About five minutes on 2 cores: marked ``slow`` (``make bench`` runs it). The quick
version's structure is tested in ``test_uav_study.py``; here the numbers docs/uav-study.md
quotes are checked against the paper's claims and against independent references.
"""

from __future__ import annotations

import math
from pathlib import Path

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


def _page_text() -> str:
    """docs/uav-study.md with its line breaks and runs of spaces made single spaces."""
    page = Path(__file__).resolve().parents[2] / "docs" / "uav-study.md"
    return " ".join(page.read_text(encoding="utf-8").split())


def _percent(rows: list[dict], grid: str, aid: str) -> dict[str, int]:
    return {r["method"]: round(100 * r["fraction_truth"]) for r in rows
            if r["grid"] == grid and r["aid"] == aid}


def test_the_study_page_quotes_the_numbers_this_study_measures(full_study):
    text = _page_text()
    short = {"ql2": "QL2", "tangent-hyperbolas": "TH", "kogan": "Kogan"}
    for mt in METHODS:
        row = " | ".join(full_study["table4"]["paper_grid"]["ours"][mt])
        assert f"| {short[mt]} (ours) | {row} |" in text, mt
    runs = full_study["runs"]
    n = len(runs) + len(full_study["known_x0"]["runs"])
    assert f"It runs {n} estimations" in text
    plain = [r for r in runs if r["grid"] == "map" and r["aid"] == "plain"]
    truth = {mt: sum(r["outcome"] == "truth" for r in plain if r["method"] == mt)
             for mt in METHODS}
    assert (f"(Kogan {truth['kogan']}, TH {truth['tangent-hyperbolas']}, "
            f"QL2 {truth['ql2']} of {len(plain) // len(METHODS)})") in text
    top = max(full_study["other_solutions"], key=lambda o: o["n_runs"])
    assert f"reached from {top['n_runs']} runs" in text
    rows, coarse = full_study["aids"]["rows"], full_study["aids"]["grids"]["coarse_map"]
    best = full_study["aids"]["best"]
    for aid, tail in (("auto", "of the guesses"), ("plain", "plain"),
                      (best, "of the coarse map")):
        p = _percent(rows, coarse, aid)
        if aid == "plain":
            quoted = f"against {p['ql2']}, {p['tangent-hyperbolas']} and {p['kogan']} % {tail}"
        else:
            quoted = (f"{p['ql2']} % (QL2), {p['tangent-hyperbolas']} % (TH) and "
                      f"{p['kogan']} % (Kogan) {tail}")
        assert quoted in text, aid
    known = _percent(full_study["known_x0"]["aids"]["rows"], coarse,
                     "fine continuation+backtracking+LM+bounds")
    assert f"{known['ql2']} % (QL2) and {known['kogan']} %" in text
