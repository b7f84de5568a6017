"""``lftid sweep CONFIG``: one estimation per point of the ``[sweep]`` grid, on Dask."""

from __future__ import annotations

import shlex
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import click

from ..analysis.sweep import sweep as run_sweep
from ..io.folders import claim
from ..io.lock import hold
from ..status import Status
from .inputs import load, out_dir, section, sweep_tasks, with_memory_limit
from .output import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    Output,
    common_options,
    force_option,
    guard,
    memory_limit_option,
    no_force_with_resume,
    resumable,
)

__all__ = ["sweep"]


@click.command(short_help="Many estimations over a grid, on Dask.", epilog="""\b
Examples:
  lftid sweep examples/cubic_damper_sweep.toml --out out/sweep
  lftid sweep examples/cubic_damper_sweep.toml --out out/sweep --resume   # after Ctrl-C
  lftid sweep big.toml --scheduler tcp://10.0.0.5:8786                      # a Dask cluster""")
@click.argument("config")
@click.option("--resume", is_flag=True,
              help="Finish an interrupted sweep in OUT: finished runs are kept, not rerun.")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Dask scheduler address (tcp://host:port), 'local' (an in-process "
                   "cluster, the default) or 'serial' (no Dask).")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Workers of the local cluster [default: [sweep] workers, else 2]; 0: run "
                   "in this process, no Dask (as --scheduler serial).")
@click.option("--processes", is_flag=True, default=None,
              help="Local cluster of worker processes instead of threads.")
@memory_limit_option
@force_option
@common_options("out/<config>/sweep")
@guard
def sweep(config: str, resume: bool, scheduler: str | None, workers: int | None,
          processes: bool | None, memory_limit: str | None, force: bool, out: Path | None,
          as_json: bool, quiet: bool, progress: bool | None) -> int:
    """Run one estimation per point of the [sweep] grid of CONFIG.

    The grid varies configuration keys (initial guesses, methods, noise
    seeds, ...). Each finished run is written at once to OUT/runs/; an
    interrupted sweep continues with --resume and never repeats a finished
    run. At the end OUT/result.json holds the table and the convergence map
    (`lftid report OUT`). Exit code 1 when no run converged or a run raised.
    """
    io = Output(as_json, quiet, progress)
    no_force_with_resume(force, resume)
    cfg = with_memory_limit(load(config), memory_limit)
    sw = section(cfg, "sweep", config)
    tasks = sweep_tasks(cfg, config)
    folder = out_dir(out, cfg, "sweep")
    # locked before --force may clear it: another sweep may be running there
    with hold(folder) as lock:
        io.locked(lock)
        io.cleared(folder, claim(folder, "sweep", force=force))
        result = _run(io, tasks, sw, config, folder, resume, scheduler, workers, processes,
                      cfg.data)
    cmap = result.convergence_map()
    errors = [r for r in result.runs if r["status"] == Status.ERROR]
    io.say(f"{len(result.runs)} runs ({len(result.ran)} run now, {len(result.reused)} "
           f"resumed), {result.n_converged} converged")
    io.say(result.text())
    for r in errors[:5]:
        io.say(f"run {r['index']} raised: {r['error']}")
    io.say(f"result: {folder}")
    io.result({"command": "sweep", "out": str(folder), "n_runs": len(result.runs),
               "n_converged": result.n_converged, "n_ran": len(result.ran),
               "n_reused": len(result.reused), "map": cmap.to_dict(),
               "runs": [{"index": r["index"], "label": r["label"], "status": r["status"],
                         "n_steps": (r["estimate"] or {}).get("n_steps"),
                         "params": (r["estimate"] or {}).get("params")}
                        for r in result.runs]})
    ok = result.n_converged > 0 and not errors
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def _run(io: Output, tasks: list[Any], sw: Mapping[str, Any], config: str, folder: Path,
         resume: bool, scheduler: str | None, workers: int | None, processes: bool | None,
         data: Mapping[str, Any]) -> Any:
    """The sweep itself, with its progress bar and Ctrl-C's hint; the SweepResult."""
    again = shlex.join(["lftid", "sweep", config, "--out", str(folder), "--resume"])
    with io.bar(total=len(tasks), unit="run", desc="lftid sweep") as bar, \
            resumable(f"the finished runs are kept in {folder}; continue with `{again}`"):
        def done(i: int, run: Mapping[str, Any]) -> None:
            bar.update(1)
            bar.set_postfix_str(f"run {i}: {run['status']}")
        return run_sweep(
            tasks, scheduler=scheduler or sw.get("scheduler"),
            workers=workers if workers is not None else sw.get("workers"),
            processes=processes if processes is not None else sw.get("processes", False),
            out=folder, resume=resume, on_result=done, meta={"config": data})
