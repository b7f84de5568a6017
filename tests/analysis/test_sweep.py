"""Sweeps: Dask against serial, order, resuming, folder guards, picklable tasks."""

from __future__ import annotations

import importlib
import json
import math
import pickle

import cloudpickle
import numpy as np
import pytest

from lftid import StateSpaceModel
from lftid.analysis import sweep
from lftid.analysis.sweep import (
    ConvergenceMap,
    SweepError,
    SweepTask,
    guess_grid,
    run_task,
    tasks_from_config,
)
from lftid.cases.cubic_damper import CUBIC_DAMPER_X0, cubic_damper, cubic_damper_record
from lftid.config import ConfigError, parse_config
from lftid.io.lock import LockError

SWEEP_GRID = """
[sweep.grid]
"estimate.method" = ["ql2", "kogan"]
"estimate.guess.be" = [0.8, 4.0]
"""


@pytest.fixture(scope="module")
def sweep_toml(cubic_toml):
    return cubic_toml(max_steps=20, estimate_x0=False) + SWEEP_GRID


def comparable(obj):
    """The content of a run without its wall-clock times (NaN made comparable)."""
    if isinstance(obj, dict):
        return {k: comparable(v) for k, v in obj.items() if k not in ("time", "wall_time")}
    if isinstance(obj, list):
        return [comparable(v) for v in obj]
    if isinstance(obj, float) and math.isnan(obj):
        return "NaN"
    return obj


@pytest.fixture(scope="module")
def config_tasks(sweep_toml):
    return tasks_from_config(parse_config(sweep_toml))


@pytest.fixture(scope="module")
def serial(config_tasks):
    return sweep(config_tasks, scheduler="serial")


def test_local_dask_cluster_matches_serial_in_order(config_tasks, serial):
    res = sweep(config_tasks, workers=2)  # the default: an in-process LocalCluster
    assert [r["index"] for r in res.runs] == [0, 1, 2, 3]
    assert [r["label"] for r in res.runs] == [t.label for t in config_tasks]
    assert comparable(list(res.runs)) == comparable(list(serial.runs))
    assert sorted(res.ran) == [0, 1, 2, 3] and res.reused == ()
    assert res.n_converged == serial.n_converged >= 3


def test_serial_results_are_the_estimates(config_tasks, serial, sweep_toml):
    est = serial.estimates()
    direct = parse_config(sweep_toml).with_overrides(config_tasks[3].label).build().estimate()
    assert est[3].params == direct.params and est[3].n_steps == direct.n_steps
    cmap = serial.convergence_map()
    assert cmap.row_key == "estimate.method" and cmap.rows == ["ql2", "kogan"]
    assert cmap.col_key == "estimate.guess.be" and cmap.cols == [0.8, 4.0]
    assert cmap.steps.shape == (2, 2)
    back = ConvergenceMap.from_dict(json.loads(json.dumps(cmap.to_dict())))
    np.testing.assert_array_equal(back.steps, cmap.steps)
    rows = serial.table()
    assert rows[1]["estimate.guess.be"] == 4.0 and "param.k" in rows[1]


def test_tasks_pickle_and_run_the_same(config_tasks):
    model = cubic_damper()
    rec = cubic_damper_record(noise=0.002, seed=1, n_samples=81)
    ss = StateSpaceModel({"pos": "vel", "vel": "-k*pos - 0.2*vel - be*vel**3 + F"},
                         {"pos": "pos", "vel": "vel"}, inputs=["F"], parameters=["k", "be"])
    tasks = [config_tasks[0],
             SweepTask.from_objects(model, rec, {"k": 3.0, "be": 0.8}, label={"m": "lft"},
                                    x0=CUBIC_DAMPER_X0, max_steps=20),
             SweepTask.from_objects(ss, rec, {"k": 3.0, "be": 0.8}, label={"m": "ss"},
                                    x0=CUBIC_DAMPER_X0, max_steps=20)]
    for task in tasks:
        assert pickle.loads(pickle.dumps(task)).fingerprint() == task.fingerprint()
        back = cloudpickle.loads(cloudpickle.dumps(task))  # what Dask sends to a worker
        assert back.fingerprint() == task.fingerprint()
        assert comparable(run_task(back)) == comparable(run_task(task))


def test_guess_grid_from_objects_and_recorded_errors():
    model = cubic_damper()
    rec = cubic_damper_record(noise=0.002, seed=1, n_samples=81)
    tasks = guess_grid(model, rec, {"k": 3.0, "be": 0.8}, {"be": [0.8, 2.0]},
                       methods=["ql2"], x0=CUBIC_DAMPER_X0, max_steps=20)
    bad = SweepTask.from_objects(model, rec, {"k": 3.0, "be": 0.8}, label={"method": "bad"},
                                 free=["nope"])
    res = sweep([*tasks, bad], scheduler="serial")
    assert [r["label"] for r in res.runs] == [{"method": "ql2", "be": 0.8},
                                              {"method": "ql2", "be": 2.0},
                                              {"method": "bad"}]
    assert res.runs[0]["converged"] and res.runs[1]["converged"]
    assert res.runs[2]["status"] == "error" and "nope" in res.runs[2]["error"]
    cmap = res.convergence_map()  # not a product grid: one row, one column per run
    assert cmap.col_key == "run" and cmap.cell_text(0, 2) == "E"


class Interrupt(Exception):
    pass


def stop_after(n):
    seen = []

    def on_result(i, run):
        seen.append(i)
        if len(seen) >= n:
            raise Interrupt

    return on_result


def snapshot(folder):
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes())
            for p in sorted((folder / "runs").glob("*.json"))}


def test_resume_after_interruption_never_repeats_a_finished_run(tmp_path, config_tasks, serial):
    out = tmp_path / "sweep"
    with pytest.raises(Interrupt):
        sweep(config_tasks, out=out, workers=2, on_result=stop_after(2))
    before = snapshot(out)
    assert len(before) == 2 and not (out / "result.json").exists()
    finished = sorted(int(name[:-5]) for name in before)

    res = sweep(config_tasks, out=out, resume=True, scheduler="serial")
    assert sorted(res.reused) == finished
    assert sorted(res.ran) == sorted(set(range(4)) - set(finished))
    after = snapshot(out)
    assert all(after[name] == before[name] for name in before)  # untouched: not rerun
    assert len(after) == 4 and (out / "result.json").is_file()
    assert comparable(list(res.runs)) == comparable(list(serial.runs))


def test_deleted_or_damaged_run_files_rerun_only_those(tmp_path, config_tasks):
    out = tmp_path / "sweep"
    sweep(config_tasks, out=out, scheduler="serial")
    (out / "runs" / "000001.json").unlink()
    (out / "runs" / "000002.json").write_text('{"truncated')
    (out / "runs" / ".000003.json.abc.tmp").write_text("left by a crash")
    res = sweep(config_tasks, out=out, resume=True, scheduler="serial")
    assert sorted(res.ran) == [1, 2] and sorted(res.reused) == [0, 3]
    assert not list((out / "runs").glob(".*.tmp"))


def test_folder_guards(tmp_path, config_tasks):
    out = tmp_path / "sweep"
    sweep(config_tasks[:2], out=out, scheduler="serial")
    with pytest.raises(SweepError, match="already holds 2 finished run"):
        sweep(config_tasks[:2], out=out, scheduler="serial")
    with pytest.raises(SweepError, match="holds another sweep"):
        sweep(config_tasks, out=out, resume=True, scheduler="serial")
    res = sweep(config_tasks[:2], out=out, resume=True, scheduler="serial")
    assert res.ran == () and sorted(res.reused) == [0, 1]
    with pytest.raises(ValueError, match="`resume` needs"):
        sweep(config_tasks, resume=True)
    with pytest.raises(SweepError, match="cannot reach the Dask scheduler"):
        sweep(config_tasks[:1], scheduler="tcp://127.0.0.1:9", timeout=0.5)


def test_a_sweep_into_a_folder_another_process_holds_is_refused_before_any_run(
        tmp_path, config_tasks, held_elsewhere):
    out = tmp_path / "sweep"
    proc = held_elsewhere(out)
    with pytest.raises(LockError, match=rf"{out} is in use: its lock .* is held by pid "
                                        rf"{proc.pid} on "):
        sweep(config_tasks[:1], out=out, scheduler="serial")
    assert not (out / "sweep.json").exists()
    proc.kill()
    proc.wait()
    with pytest.warns(UserWarning, match=rf"lftid sweep: took over the stale lock .* of pid "
                                         rf"{proc.pid} .*no longer running"):
        res = sweep(config_tasks[:1], out=out, scheduler="serial")
    assert res.ran == (0,)


def test_a_memory_limit_leaves_a_sweep_s_fingerprints_alone(config_tasks, sweep_toml):
    limited = tasks_from_config(parse_config(sweep_toml.replace(
        "[estimate]\n", "[estimate]\nmemory_limit = \"8 GiB\"\n")))
    assert limited[0].config["estimate"]["memory_limit"] == "8 GiB"
    assert [t.fingerprint() for t in limited] == [t.fingerprint() for t in config_tasks]


def test_bad_grid_value_names_the_run(sweep_toml):
    text = sweep_toml.replace('"estimate.guess.be" = [0.8, 4.0]', '"estimate.guess.bee" = [1.0]')
    with pytest.raises(ConfigError, match=r"unknown parameter 'bee'.*sweep run") as info:
        tasks_from_config(parse_config(text))
    assert info.value.key == "estimate.guess"


def test_fingerprints_tell_tasks_apart(config_tasks):
    fps = {t.fingerprint() for t in config_tasks}
    assert len(fps) == len(config_tasks)
    with pytest.raises(ValueError, match="either `config`"):
        SweepTask({}, config={"a": 1}, guess={"k": 1.0})
    with pytest.raises(ValueError, match="callback"):
        SweepTask.from_objects(cubic_damper(), cubic_damper_record(), {"k": 1, "be": 1},
                               label={}, callback=print)


@pytest.mark.slow
def test_local_process_cluster_matches_serial(config_tasks, serial):
    res = sweep(config_tasks, workers=2, processes=True)
    assert comparable(list(res.runs)) == comparable(list(serial.runs))


def test_killed_sweep_process_resumes_without_repeating(tmp_path):
    """A real crash: SIGKILL the `lftid sweep` process after a few runs, then --resume."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = Path(sys.executable).parent / "lftid"
    if not exe.exists() or os.name != "posix":
        pytest.skip("needs the installed console script on a POSIX system")
    cfg = tmp_path / "mc.toml"
    # Monte Carlo over noise seeds; the fixed-step simulation keeps each run cheap.
    cfg.write_text("""
[model]
benchmark = "cubic_damper"
[[record]]
signals = {F = "2*sin(1.3*t)"}
t = {stop = 8.0, samples = 81}
simulate = {params = {k = 4.0, be = 0.5}, x0 = {pos = 0.5}, noise = 0.002, method = "RK4"}
[estimate]
x0 = {pos = 0.5}
max_steps = 20
[sweep.grid]
"record[0].simulate.seed" = {range = [0, 16]}
""")
    out = tmp_path / "mc"
    proc = subprocess.Popen([str(exe), "sweep", str(cfg), "--out", str(out), "--quiet",
                             "--scheduler", "serial"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "runs").glob("*.json"))) >= 2:
            break
        time.sleep(0.01)
    if proc.poll() is not None:
        pytest.skip("the sweep finished before it could be interrupted")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    before = snapshot(out)
    assert 2 <= len(before) < 16 and not (out / "result.json").exists()

    done = subprocess.run([str(exe), "sweep", str(cfg), "--out", str(out), "--resume",
                           "--json", "--scheduler", "serial"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["n_reused"] == len(before) and doc["n_ran"] == 16 - len(before)
    after = snapshot(out)
    assert len(after) == 16 and all(after[k] == before[k] for k in before)


def test_kept_environment_undoes_what_a_cluster_start_sets(monkeypatch):
    import os

    from lftid.analysis.sweep import kept_environment

    monkeypatch.setenv("LFTID_TEST_KEPT", "before")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with kept_environment():
        os.environ["OPENBLAS_NUM_THREADS"] = "1"  # what a Dask LocalCluster leaves behind
        os.environ["LFTID_TEST_KEPT"] = "changed"
        del os.environ["LFTID_TEST_KEPT"]
    assert "OPENBLAS_NUM_THREADS" not in os.environ
    assert os.environ["LFTID_TEST_KEPT"] == "before"


def test_every_status_has_its_own_letter_in_maps_and_the_legend():
    from lftid.analysis.sweep.maps import convergence_map, legend
    from lftid.status import Status

    runs = [{"index": i, "label": {"run": i}, "status": s.value,
             "converged": s is Status.CONVERGED,
             "estimate": {"n_steps": 5, "cost": 1.0, "params": {"k": 1.0},
                          "free_parameters": ["k"]} if s is Status.CONVERGED else None}
            for i, s in enumerate(Status)]
    cmap = convergence_map(runs)
    cells = [cmap.cell_text(0, j) for j in range(len(runs))]
    assert cells == ["5", *(s.letter for s in list(Status)[1:])]
    assert cells[list(Status).index(Status.STALLED)] == "L"  # no more "?" for stalled
    assert len(set(cells)) == len(cells) and "?" not in cells
    for s in list(Status)[1:]:
        assert f"{s.letter} {s.value.replace('_', ' ')}" in legend()
    assert cmap.text().splitlines()[-1] == f"({legend()})"


def test_local_cluster_serial_threads_and_the_fallback_when_processes_cannot_start(
        monkeypatch):
    import os

    from distributed import Client

    from lftid.analysis.sweep import local_cluster

    client_mod = importlib.import_module("lftid.analysis.sweep.client")
    with local_cluster(0) as c:
        assert c == "serial"
    started = []
    real = client_mod.LocalCluster

    def no_processes(**kw):
        started.append((kw, os.environ.get("PYTHONWARNINGS")))
        if kw["processes"]:
            raise OSError("no subprocesses in this sandbox")
        return real(**kw)

    monkeypatch.setattr(client_mod, "LocalCluster", no_processes)
    monkeypatch.delenv("PYTHONWARNINGS", raising=False)
    notes: list[str] = []
    with local_cluster(2, notes) as client:
        assert isinstance(client, Client)
        assert client.submit(sum, [1, 2]).result() == 3
        threads = client.nthreads()
    assert [kw["processes"] for kw, _ in started] == [True, False]
    assert started[0][0]["n_workers"] == 2 and started[0][0]["threads_per_worker"] == 1
    assert all(kw["dashboard_address"] == ":0" for kw, _ in started)
    assert all(w == "ignore::RuntimeWarning" for _, w in started)  # for the workers
    assert "PYTHONWARNINGS" not in os.environ  # given back
    assert list(threads.values()) == [2]
    assert len(notes) == 1 and "threads" in notes[0]


def _runs_of_grid(axes, status_of):
    """Runs of a product grid, without estimating: each run's status from its label."""
    import itertools

    runs = []
    for i, combo in enumerate(itertools.product(*axes.values())):
        label = dict(zip(axes, combo, strict=True))
        status = status_of(label)
        runs.append({"index": i, "label": label, "status": status,
                     "converged": status == "converged",
                     "estimate": {"n_steps": 7, "cost": 1.0, "params": {"k": 1.0},
                                  "free_parameters": ["k"]} if status == "converged" else None})
    return runs


def test_the_text_of_a_three_key_grid_fits_100_columns_and_counts_every_value():
    from lftid.analysis.sweep import SweepResult

    # 4 x 6 x 12 = 288 runs: as one row of the map, thousands of columns
    axes = {"estimate.method": ["ql2", "kogan", "tangent-hyperbolas", "trapezoidal"],
            "estimate.guess.be": [0.1, 0.8, 2.0, 4.0, 8.0, 16.0],
            "record[0].seed": list(range(12))}
    runs = _runs_of_grid(axes, lambda lb: "diverged" if lb["estimate.guess.be"] > 4.0
                         else "converged")
    text = SweepResult((), tuple(runs), (), ()).text()
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 100
    for key, values in axes.items():
        assert key in lines
        assert sum(line.startswith("  ") for line in lines) >= len(values)
    row = next(line for line in lines if line.split()[:1] == ["16"])
    assert row.split() == ["16", "48", "0", "0", "D", "48"]
    assert lines[lines.index("record[0].seed") + 1].split() == ["0", "24", "16", "0", "D", "8"]
    total = next(line for line in lines if line.startswith("all runs"))
    assert total.split() == ["all", "runs", "288", "192", "0", "D", "96"]


def test_the_text_of_a_two_key_grid_is_its_map_unless_too_wide():
    from lftid.analysis.sweep import SweepResult

    small = _runs_of_grid({"estimate.method": ["ql2", "kogan"],
                           "estimate.guess.be": [0.8, 3.0]}, lambda lb: "converged")
    text = SweepResult((), tuple(small), (), ()).text()
    assert text.splitlines()[0].endswith("(estimate.guess.be)")
    assert max(len(line) for line in text.splitlines()) <= 100
    wide = _runs_of_grid({"estimate.method": ["ql2", "kogan"],
                          "record[0].seed": list(range(40))}, lambda lb: "converged")
    text = SweepResult((), tuple(wide), (), ()).text()
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "all runs" in text
