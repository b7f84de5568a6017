"""The paper's section VI study on the generic UAV, quick version (`lftid demo --quick`)."""

from __future__ import annotations

import json
import math
import re

import pytest

from lftid.studies.uav import METHODS, PAPER_TABLE4, StudySettings, classify, run_study
from lftid.studies.uav.data import _data
from lftid.studies.uav.settings import _slug
from lftid.studies.uav.state import _Study
from lftid.studies.uav.table4 import _adaptive_check
from lftid.studies.uav.tables import _build

CELL = re.compile(r"^(\d+(\*[a-z]*)?|[DMLSFE])$")


@pytest.fixture(scope="module")
def demo(quick_demo):
    """`lftid demo --quick --json --progress`, run once a session (tests/conftest.py)."""
    return quick_demo


@pytest.fixture(scope="module")
def study(demo):
    out, result = demo
    assert result.exit_code == 0, result.stderr
    res = json.loads((out / "results.json").read_text(),
                     parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    return out, res


def test_the_demo_reports_every_stage_and_the_sweeps_runs_as_it_goes(demo, study):
    # progress goes to stderr (CliRunner's is no terminal: lines, not a bar)
    _, result = demo
    err = result.stderr.splitlines()
    starts = [ln for ln in err if ln.startswith("[") and ln.endswith(" ...")]
    ends = [ln for ln in err if ln.startswith("[") and ": done in " in ln]
    assert [ln.split("]")[0] for ln in starts] == [f"[{k}/9" for k in range(1, 10)]
    assert len(ends) == 9 and "study so far" in ends[-1]
    sweeps = [ln.strip() for ln in err if ln.strip().startswith("sweeps, ")]
    assert any("0/90 runs (0 %)" in ln for ln in sweeps)  # the total, stated at the start
    assert any("90/90 runs (100 %)" in ln and "runs/s" in ln and "done in" in ln
               for ln in sweeps)
    assert "lftid: interrupted" not in result.stderr


def test_the_demo_command_prints_one_json_document(demo, study):
    # stdout is exactly one JSON document (the study's own tables are not
    # printed), and it agrees with the report folder
    out, result = demo
    doc = json.loads(result.stdout)
    methods = {"ql2", "tangent-hyperbolas", "kogan"}
    assert doc["study"] == "uav" and doc["quick"] and doc["converged"]
    assert doc["truth_start"] == {m: "truth" for m in methods}
    assert set(doc["table4"]["ours"]) == methods and len(doc["table4"]["be0"]) == 8
    assert doc["table4"]["ours"] == study[1]["table4"]["paper_grid"]["ours"]
    for name in ("report.md", "results.json", "map_plain.png"):
        assert (out / name).is_file()
    assert doc["report"] == str(out / "report.md")


def test_the_report_folder(study):
    out, res = study
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "results.json"} <= names
    figures = set(res["figures"])
    assert figures <= names
    for fig in ("fig4_linear_damping.png", "fig5_pitch_rate.png", "fig6_aileron_rotation.png",
                "fig7_data.png", "fig8_data_aileron.png", "table2_sensitivity.png",
                "map_plain.png", f"map_{_slug(res['aids']['best'])}.png",
                "maps_aids_coarse.png", "known_x0_map_plain.png",
                f"known_x0_map_{_slug(res['known_x0']['aids']['best'])}.png",
                "known_x0_maps_aids_coarse.png", "fig9_history_correct.png",
                "fig10_history_other.png"):
        assert fig in figures, fig
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    for fig in figures:
        assert f"({fig})" in report, f"{fig} is not shown in report.md"
    for heading in ("Table 2", "Table 3", "Table 4", "Globalization aids",
                    "initial state known", "conclusions"):
        assert heading in report
    assert res["quick"] is True


def test_the_data_and_the_responses(study):
    _, res = study
    d = res["data"]
    assert d["n_samples"] == 101 and d["duration"] == 0.05
    assert d["mean_square"] > 0 and d["paper_mean_square"] == 7.4838e-3
    lin = res["responses"]["linear"]
    assert lin["runs"][0]["be"] == 0.0 and lin["runs"][0]["growth"] > 0  # flutter without damping
    assert any(r["growth"] < 0 for r in lin["runs"])  # and enough damping stabilizes it


def test_table2_and_the_initial_condition_sets(study):
    _, res = study
    model = res["model"]
    ranked = res["table2"]["ranked"]
    assert len(ranked) == model["n_states"] + len(model["parameters"]) == 41
    assert {r["component"] for r in ranked} == set(model["states"]) | set(model["parameters"])
    norms = [r["sup_norm"] for r in ranked]
    assert norms == sorted(norms, reverse=True)
    sets = res["ic_sets"]
    assert sets["1"] == [] and len(sets["2"]) == 6
    assert all(s.startswith("xi") for s in sets["2"])
    modal = [r["component"] for r in ranked if r["component"].startswith("xi")]
    assert sets["2"] == modal[:6]
    assert sets["3"] == res["set3_choice"]["chosen"]  # by Rcond: see the test below


def test_table3(study):
    _, res = study
    t3 = res["table3"]["sets"]
    assert {"1", "2", "3", "auto"} <= set(t3) <= {"1", "2", "3", "3_paper_rule", "auto"}
    # each row estimated the states of its set: Table 2's sets, and for "auto" the
    # states estimate_x0="auto" reported choosing (its warning, kept in results.json)
    assert t3["1"]["states"] == []
    (warning,) = res["table3"]["auto_warning"]
    auto = re.findall(r"'(\w+)'", warning[warning.index("chose"):])
    assert auto and sorted(t3["auto"]["states"]) == sorted(auto)
    for key, row in t3.items():
        if key != "auto":
            assert row["states"] == res["ic_sets"][key]
        for k in ("th1", "th2", "be", "J/N", "rcond_V1", "rcond_V1_scaled"):
            assert isinstance(row[k], float), (key, k)
        assert row["converged"]
    # Estimating initial states fits at least as well as estimating none.
    assert t3["2"]["J/N"] <= t3["1"]["J/N"]


def test_table4_structure_and_the_paper_beside_it(study):
    _, res = study
    grid = res["table4"]["paper_grid"]
    be_true = res["model"]["truth"]["be"]
    assert grid["be0"] == pytest.approx([b * be_true / PAPER_TABLE4["be_true"]
                                         for b in PAPER_TABLE4["be0"]])
    for mt in METHODS:
        assert len(grid["ours"][mt]) == len(grid["be0"])
        assert all(CELL.match(c) for c in grid["ours"][mt]), grid["ours"][mt]
        assert grid["paper"][mt] == list(PAPER_TABLE4[mt])
    # 1-D grid runs: one per method and be guess, for the plain procedures and each aid
    line = [r for r in res["runs"] if r["grid"] == "line"]
    aids = {"plain", *res["settings"]["aids"]}
    assert {r["aid"] for r in line} == aids
    assert len(line) == len(aids) * len(METHODS) * len(grid["be0"])


def test_every_method_converges_to_the_truth_from_the_truth(study):
    _, res = study
    assert res["table4"]["truth_start"] == {mt: "truth" for mt in METHODS}


def test_classification_is_consistent_with_the_cost(study):
    _, res = study
    correct = res["table4"]["correct_solution"]
    j_star = res["table3"]["sets"]["3"]["J/N"]
    rtol = res["settings"]["truth_rtol"]
    others = {o["id"]: o for o in res["other_solutions"]}
    seen = set()
    for r in res["runs"]:
        seen.add(r["outcome"])
        if r["outcome"] == "diverged":
            assert r["status"] != "converged"
            continue
        assert r["status"] == "converged"
        close = all(abs(r["params"][k] - v) <= rtol * abs(v) for k, v in correct.items())
        if r["outcome"] == "truth":
            assert close
            # the correct solution is a minimum: a run there has its J/N, not less
            assert j_star * (1 - 1e-9) <= r["cost"] <= j_star * (1 + 1e-2)
        else:
            assert not close and r["other"] in others
            lo, hi = others[r["other"]]["J/N_range"]
            assert lo <= r["cost"] <= hi
            assert not math.isclose(r["cost"], j_star, rel_tol=1e-3)
    assert "truth" in seen and "diverged" in seen


def test_with_the_initial_state_known_the_correct_solution_is_the_truth(study):
    _, res = study
    known = res["known_x0"]
    truth = res["model"]["truth"]
    # found by Kogan from the truth, compared here with the parameters that made the data
    assert known["correct_solution"] == pytest.approx(truth, rel=1e-6)
    runs = known["runs"]
    assert {r["grid"] for r in runs} == {"known_x0:line", "known_x0:map"}
    rtol = res["settings"]["truth_rtol"]
    for r in runs:
        if r["outcome"] == "truth":
            assert all(abs(r["params"][k] - v) <= rtol * abs(v) for k, v in truth.items())
            assert r["cost"] < 1e-6 * res["data"]["mean_square"]
    # the paper's protocol keeps its own runs
    assert not any(r["grid"].startswith("known_x0:") for r in res["runs"])
    # the target's numbers, recounted from the runs themselves
    target, best = known["aids"]["target"], known["aids"]["best"]
    be_paper = res["settings"]["be_paper"]
    for mt in METHODS:
        mine = [r for r in runs if r["aid"] == best and r["method"] == mt]
        grid = [r for r in mine if r["grid"] == "known_x0:map"]
        line = [r for r in mine if r["grid"] == "known_x0:line"
                and any(math.isclose(r["be"], b) for b in be_paper)]
        hits = sum(r["outcome"] == "truth" for r in line)
        frac = sum(r["outcome"] == "truth" for r in grid) / len(grid)
        got = target["per_method"][mt]
        assert got["paper_grid"] == [hits, len(be_paper)]
        assert got["map_fraction"] == pytest.approx(frac)
        assert got["met"] == (hits == len(be_paper) and frac >= 0.9)


def test_the_correct_solution_and_its_cost_hold_under_an_adaptive_solver(study, tmp_path):
    """The check the study applies to a solution that fits better than the correct one.

    Re-simulated by DOP853 (rtol 1e-11) from its own refined initial states, the
    correct set-3 solution has the J/N of Table 3 (the estimator's fixed grid), and a
    start at the true parameters refines to that solution.
    """
    _, res = study
    st = _Study(tmp_path, StudySettings.quick(), quiet=True)
    _build(st)
    _data(st)
    st.results["ic_sets"] = res["ic_sets"]
    correct = res["table4"]["correct_solution"]
    check = _adaptive_check(st, correct, {"id": "truth", "params": res["model"]["truth"]})
    assert check["correct"] == pytest.approx(res["table3"]["sets"]["3"]["J/N"], rel=1e-3)
    assert check["other_params"] == pytest.approx(correct, rel=1e-4)
    assert check["other"] == pytest.approx(check["correct"], rel=1e-3)


@pytest.mark.slow
def test_a_killed_demo_resumes_without_repeating_finished_runs(study, tmp_path):
    """SIGKILL `lftid demo --quick` during its first sweep, then resume in-process."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = Path(sys.executable).parent / "lftid"
    if not exe.exists() or os.name != "posix":
        pytest.skip("needs the installed console script on a POSIX system")
    out = tmp_path / "demo"
    proc = subprocess.Popen([str(exe), "demo", "--quick", "--workers", "0", "--quiet",
                             "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    runs = out / "sweeps" / "paper_grids" / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(runs.glob("*.json"))) >= 10:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the demo finished before it could be interrupted")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    finished = len(list(runs.glob("*.json")))
    assert finished >= 10 and not (out / "results.json").exists()

    res = run_study(out, quick=True, quiet=True, workers=0, resume=True)
    assert res["runs_read_back"] == finished
    assert not (out / "sweeps").exists()  # a finished study keeps results.json only

    def key(r):
        return (r["grid"], r["aid"], r["method"], r["th"], r["be"], r["status"],
                r["outcome"], r["steps"])

    fresh = study[1]
    assert [key(r) for r in res["runs"]] == [key(r) for r in fresh["runs"]]
    assert [key(r) for r in res["known_x0"]["runs"]] == \
        [key(r) for r in fresh["known_x0"]["runs"]]
    assert res["table4"] == fresh["table4"]


def test_classify():
    correct = {"a": 1.0, "b": -2.0}
    assert classify({"converged": True, "estimate": {"params": {"a": 1.001, "b": -2.0}}},
                    correct, 1e-2) == "truth"
    assert classify({"converged": True, "estimate": {"params": {"a": 1.2, "b": -2.0}}},
                    correct, 1e-2) == "elsewhere"
    assert classify({"converged": False, "estimate": {"params": {"a": 1.0, "b": -2.0}}},
                    correct, 1e-2) == "diverged"
    assert classify({"converged": False, "estimate": None}, correct, 1e-2) == "diverged"


def test_the_verdict_is_computed(study):
    _, res = study
    v = res["verdict"]
    allowed = {"holds", "does not hold", "partly", "equal", "not testable", "mixed"}
    assert set(v["overall"]) == {"wider_range", "fewer_steps", "kogan_wider_than_th",
                                 "kogan_fewer_steps_than_th"}
    assert set(v["overall"].values()) <= allowed
    for key in ("paper_grid", "map"):
        c = v[key]["comparison"]
        counts = c["truth"]
        if not any(counts.values()):
            assert v[key]["claims"]["wider_range"] == "not testable"
        elif counts["tangent-hyperbolas"] > counts["ql2"] and counts["kogan"] > counts["ql2"]:
            assert v[key]["claims"]["wider_range"] == "holds"
        # the paragraph quotes the measured counts
        assert f"QL2 reaches the correct solution from {counts['ql2']}" in v["paragraph"]


def test_settings_are_checked():
    with pytest.raises(ValueError, match="be_line"):
        StudySettings(be_line=(1.0, 2.0))
    with pytest.raises(ValueError, match="aids"):
        StudySettings(aids=("nonsense",))


#: Keys of results.json before Table 1, flutter and the set-3 choice were added;
#: users' scripts read them, so they stay (lower_solution_check is conditional).
KEYS_BEFORE = {"model", "responses", "data", "table2", "ic_sets", "table3", "other_solutions",
               "table4", "aids", "maps", "runs", "known_x0", "histories", "verdict",
               "timings", "notes", "figures", "settings", "quick", "runs_read_back"}


def test_results_keep_their_keys_and_add_table1_and_flutter(study):
    _, res = study
    assert KEYS_BEFORE <= set(res)
    assert {"table1", "flutter", "set3_choice"} <= set(res)
    assert {"n_states", "states", "parameters", "truth", "V", "frequencies_hz"} <= \
        set(res["model"])
    assert {"n_samples", "duration", "mean_square", "paper_mean_square", "x0"} <= \
        set(res["data"])


def test_table1_and_the_flutter_point(study):
    _, res = study
    t1 = res["table1"]
    assert [r["mode"] for r in t1] == list(range(1, 15))
    assert [r["frequency_hz"] for r in t1] == pytest.approx(res["model"]["frequencies_hz"])
    assert t1[0]["paper_description"] == "Heave" and t1[8]["paper_description"].startswith(
        "Third wing bending")
    fl = res["flutter"]
    assert fl["paper"] == {"speed": 39.8, "frequency_hz": 37.6}
    for key in ("pk", "state_space"):
        # below the study's 45 m/s, and the mechanism of the paper: mode 9, near 37 Hz
        assert 30.0 < fl[key]["speed"] < res["model"]["V"]
        assert fl[key]["frequency_hz"] == pytest.approx(t1[8]["frequency_hz"], rel=0.1)
    assert fl["pk"]["speed"] == pytest.approx(fl["state_space"]["speed"], rel=0.03)


def test_table2_parameter_rows_in_both_forms(study):
    _, res = study
    forms = res["table2"]["parameter_forms"]
    sup = {r["component"]: r["sup_norm"] for r in res["table2"]["ranked"]}
    guess = res["table2"]["guess"]
    for r in forms["rows"]:
        assert r["per_unit"] == pytest.approx(sup[r["parameter"]])
        assert r["per_relative"] == pytest.approx(abs(guess[r["parameter"]]) * r["per_unit"])
    # the form chosen is the one nearer the paper's th rows, recomputed here
    dist = {k: max(abs(math.log10(r["paper"] / r[k])) for r in forms["rows"]
                   if r["parameter"] != "be") for k in ("per_unit", "per_relative")}
    assert forms["paper_form"] == min(dist, key=dist.get)
    ranked = [r["sup_norm"] for r in forms["ranked_paper_form"]]
    assert ranked == sorted(ranked, reverse=True) and len(ranked) == 41


def test_set_3_is_the_best_conditioned_four_of_set_2(study):
    _, res = study
    choice, sets = res["set3_choice"], res["ic_sets"]
    cands = choice["candidates"]
    assert len(cands) == math.comb(6, 4)
    assert all(set(c["states"]) <= set(sets["2"]) and len(c["states"]) == 4 for c in cands)
    best = max(cands, key=lambda c: c["rcond_scaled"])
    assert sets["3"] == best["states"] == choice["chosen"]
    assert choice["paper_rule"] == [sets["2"][0], *sets["2"][3:]]
    if choice["paper_rule"] != sets["3"]:
        assert sets["3_paper_rule"] == choice["paper_rule"]
    # J/N is also given relative to the data's mean square
    ms = res["data"]["mean_square"]
    for row in res["table3"]["sets"].values():
        assert row["J/N_relative"] == pytest.approx(row["J/N"] / ms)


def test_table4_counts_are_consistent(study):
    _, res = study
    for r in res["runs"]:
        if r["status"] != "converged":
            continue
        spi = 1 if r["method"] == "ql2" else 2
        if r["aid"] != "plain":
            # an aid's rejected iteration (a singular or overflowing step retried with
            # a larger LM lambda) is counted without its steps
            assert r["steps"] <= spi * r["iterations"]
        elif r["method"] == "ql2":
            assert r["steps"] == r["iterations"]
        else:  # two steps an iteration; the last may stop after its first step
            assert 2 * r["iterations"] - 1 <= r["steps"] <= 2 * r["iterations"]
        assert r["n_simulations"] >= 1 and r["wall_time"] > 0
    by_count = res["verdict"]["paper_grid"]["by_count"]
    assert set(by_count) == {"steps", "iterations", "n_simulations", "wall_time"}
    assert by_count["steps"]["claims"] == res["verdict"]["paper_grid"]["claims"]


def test_the_limit_cycle_against_be(study):
    _, res = study
    lco = res["responses"]["lco"]
    rows = lco["rows"]
    assert [r["be"] for r in rows] == pytest.approx(
        [f * res["model"]["truth"]["be"] for f in res["settings"]["lco_be_factors"]])
    # more damping, a smaller cycle (harmonic balance: amplitude ~ be^-1/2)
    amps = [r["rotation_amplitude"] for r in rows]
    assert amps == sorted(amps, reverse=True) and lco["log_slope"] < 0
    v = res["responses"]["linear"]["verdict"]
    assert set(v.values()) <= {"holds", "does not hold", "partly"}


@pytest.mark.slow
def test_ctrl_c_on_the_demo_ends_cleanly_says_how_to_resume_and_exits_130(tmp_path):
    """SIGINT to the demo's process group (Ctrl-C in a terminal), Dask workers included."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = Path(sys.executable).parent / "lftid"
    if not exe.exists() or os.name != "posix":
        pytest.skip("needs the installed console script on a POSIX system")
    out = tmp_path / "demo"
    err = tmp_path / "stderr.txt"
    with err.open("w") as ferr:
        proc = subprocess.Popen([str(exe), "demo", "--quick", "--workers", "2", "--quiet",
                                 "--progress", "--out", str(out)], stdout=subprocess.DEVNULL,
                                stderr=ferr, start_new_session=True)
        runs = out / "sweeps" / "paper_grids" / "runs"
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list(runs.glob("*.json"))) >= 3:
                break
            time.sleep(0.05)
        if proc.poll() is not None:
            pytest.skip("the demo finished before it could be interrupted")
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=60)
    text = err.read_text()
    assert code == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    last = [ln for ln in text.splitlines() if ln.strip()][-1]
    assert last.startswith("lftid: interrupted") and "--resume" in last, text
    # the progress said where the study was: a stage line and a sweep line
    assert "[6/9] sweeps of the paper's protocol" in text and "runs (" in text, text
    assert len(list(runs.glob("*.json"))) >= 3


def test_the_quick_demo_writes_its_html_page_with_every_figure(demo, study):
    out, res = study
    assert json.loads(demo[1].stdout)["page"] == str(out / "report.html")
    page = (out / "report.html").read_text()
    assert len(re.findall(r"<img [^>]*src='data:image/png;base64,", page)) == len(res["figures"])
    assert "Globalization aids with the initial state known" in page  # the known-x0 protocol
    assert "missing from the folder" not in page
