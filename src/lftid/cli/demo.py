"""``lftid demo``: the paper's study on the generic UAV, or the small cubic example."""

from __future__ import annotations

from pathlib import Path

import click

from ..demo import run_cubic_demo, run_demo
from ..io.folders import claim
from ..io.lock import hold
from .output import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    Output,
    common_options,
    estimate_brief,
    force_option,
    guard,
    no_force_with_resume,
    resumable,
)

__all__ = ["demo"]


@click.command(short_help="Run the built-in demonstration: the paper's study on the UAV.",
               epilog="""\b
Examples:
  lftid demo                 the study (about 4 min on 2 cores), report in out/demo
  lftid demo --resume        continue an interrupted study, nothing run twice
  lftid demo --complete      every aid on a 15 x 15 map (about 30 min), in out/demo-complete
  lftid demo --quick         a much smaller study (about 1 min), in out/demo-quick
  lftid demo --cubic --json  the small cubic-damping example, in out/demo-cubic""")
@click.option("--quick", is_flag=True,
              help="A much smaller study (the paper's be grid only, a 3 x 3 map, one aid).")
@click.option("--complete", is_flag=True,
              help="The complete comparison of the aids: five aids, a 15 x 15 map.")
@click.option("--cubic", is_flag=True,
              help="Identify the small cubic-damping oscillator instead of the UAV study.")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Dask worker processes of the sweeps [default: min(2, CPUs)]; 0: run in "
                   "this process, no Dask.")
@click.option("--resume", is_flag=True,
              help="Continue an interrupted study in OUT: finished estimations are read back.")
@force_option
@common_options("out/demo (out/demo-quick, out/demo-complete, out/demo-cubic)")
@guard
def demo(quick: bool, complete: bool, cubic: bool, workers: int | None, resume: bool,
         force: bool, out: Path | None, as_json: bool, quiet: bool,
         progress: bool | None) -> int:
    """Reproduce the paper's numerical study (section VI) on the generic UAV.

    Responses, data, Tables 2-4, convergence maps with and without the
    globalization aids, iteration histories and whether the paper's
    conclusions hold; prints the tables and writes OUT/report.md (with PNG
    figures), the same as one HTML page OUT/report.html, and OUT/results.json.
    Exit code 1 when a procedure started at the true parameters fails to
    reach them (the study's sanity check).
    """
    io = Output(as_json, quiet, progress)
    no_force_with_resume(force, resume)
    if sum((quick, complete, cubic)) > 1:
        raise click.UsageError("choose one of --quick, --complete and --cubic.")
    # The study writes its files itself (lftid.studies.uav); the folder is claimed here.
    kind = ("demo-cubic" if cubic else "demo-quick" if quick else
            "demo-complete" if complete else "demo")
    # each variant its own default folder: one never refuses to follow another
    folder = out or Path("out") / kind
    # locked before --force may clear it: another demo may be running there
    with hold(folder) as lock:
        io.locked(lock)
        io.cleared(folder, claim(folder, kind, force=force))
        return _run(io, folder, kind, out, workers, resume, progress, quiet or as_json)


def _run(io: Output, folder: Path, kind: str, out: Path | None, workers: int | None,
         resume: bool, progress: bool | None, quiet: bool) -> int:
    """The demo of ``kind`` in its locked folder; the exit code."""
    quick, complete, cubic = kind == "demo-quick", kind == "demo-complete", kind == "demo-cubic"
    # The demo prints its own tables; in --json and --quiet modes it must not.
    if cubic:
        with resumable("run it again (it takes seconds)"):
            payload = run_cubic_demo(folder, quiet=quiet)
        converged = all(bool(v.get("converged")) for v in payload.values())
        io.say(f"\nresults: {folder / 'results.json'}; page: {folder / 'report.html'}")
        io.result({"command": "demo", "study": "cubic", "out": str(folder),
                   "page": str(folder / "report.html"), "converged": converged,
                   "results": {m: estimate_brief(d) for m, d in payload.items()}})
        return EXIT_OK if converged else EXIT_NOT_CONVERGED
    again = " ".join(["lftid demo", *(["--quick"] if quick else []),
                      *(["--complete"] if complete else []), "--resume",
                      *([f"--out {folder}"] if out is not None else [])])
    with resumable(f"the finished estimations are kept in {folder}; continue with `{again}`"):
        res = run_demo(folder, quiet=quiet, quick=quick, workers=workers,
                       resume=resume, progress=progress, complete=complete)
    truth = res["table4"]["truth_start"]
    converged = bool(truth) and all(v == "truth" for v in truth.values())
    io.say(f"\nreport: {folder / 'report.md'} and {folder / 'report.html'}; results: "
           f"{folder / 'results.json'}")
    io.result({"command": "demo", "study": "uav", "quick": bool(res.get("quick")),
               "version": res.get("version"),
               "out": str(folder), "report": str(folder / "report.md"),
               "page": str(folder / "report.html"),
               "converged": converged, "truth_start": truth,
               "table4": res["table4"]["paper_grid"], "best_aid": res["aids"]["best"],
               "conclusions": res["verdict"]["overall"],
               "wall_time": res["timings"]["total"]})
    return EXIT_OK if converged else EXIT_NOT_CONVERGED
