"""The command line: ``lftid``.

::

    lftid demo                     the built-in demonstration
    lftid simulate CONFIG          simulate the configured model on the records' inputs
    lftid estimate CONFIG          estimate parameters (and initial states)
    lftid sweep CONFIG             many estimations over the [sweep] grid, on Dask
    lftid identifiability CONFIG   sensitivity / identifiability table
    lftid flutter CONFIG           flutter speed of the [flutter] section
    lftid report RESULT            a result folder as a self-contained HTML page

Every command takes ``--out DIR`` (where results go), ``--json`` (one JSON
document on stdout and nothing else there), ``--quiet`` (nothing on stdout)
and shows a progress bar on stderr for long work (``--progress`` /
``--no-progress`` force it on or off; by default it shows on a terminal).

Exit codes: 0 success; 1 it ran but did not converge (an estimation that
diverged or hit the step limit, a sweep with no converged run or with runs
that raised, a failed simulation); 2 bad input (configuration, data or
result files, options), reported as one line ``lftid: error: ...`` on
stderr; 3 an internal error (a bug: the traceback is printed); 130
interrupted.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import json
import sys
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import click
import numpy as np

from . import __version__
from .io.jsonable import to_jsonable

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_NOT_CONVERGED", "EXIT_OK", "cli", "main"]

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3

_CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class InputError(click.ClickException):
    """Bad input: printed as ``lftid: error: ...``, exit code 2."""

    exit_code = EXIT_BAD_INPUT

    def show(self, file: Any = None) -> None:
        click.echo(f"lftid: error: {self.message}", err=True)


class _Output:
    """Where a command's words go: stdout unless --quiet or --json."""

    def __init__(self, as_json: bool, quiet: bool, progress: bool | None):
        self.as_json = as_json
        self.quiet = quiet
        # None: tqdm decides (shown on a terminal, hidden in pipes and logs);
        # --quiet hides it unless --progress asks for it.
        self.progress = False if quiet and progress is None else progress

    def say(self, text: str = "") -> None:
        if not (self.quiet or self.as_json):
            click.echo(text)

    def result(self, payload: Mapping[str, Any]) -> None:
        if self.as_json:
            # Strict JSON for other tools: NaN and infinities become null.
            click.echo(json.dumps(_strict(_jsonable(payload)), indent=1, allow_nan=False))

    def bar(self, **kw: Any) -> Any:
        from tqdm import tqdm

        return tqdm(disable=None if self.progress is None else not self.progress,
                    file=sys.stderr, leave=False, dynamic_ncols=True, **kw)


def _options(default_out: str) -> Callable:
    """The options every command shares."""
    def deco(fn: Callable) -> Callable:
        fn = click.option("--progress/--no-progress", default=None,
                          help="Force the progress bar (stderr) on or off; default: on a "
                               "terminal.")(fn)
        fn = click.option("--quiet", "-q", is_flag=True,
                          help="Print nothing on stdout (errors still go to stderr).")(fn)
        fn = click.option("--json", "as_json", is_flag=True,
                          help="Print the result as one JSON document on stdout, and nothing "
                               "else there.")(fn)
        fn = click.option("--out", "-o", type=click.Path(file_okay=False, path_type=Path),
                          default=None, help=f"Folder for the results [default: {default_out}]."
                          )(fn)
        return fn
    return deco


def _guard(fn: Callable[..., int]) -> Callable[..., None]:
    """Turn the errors of bad input into exit code 2, bugs into 3, and exit with the code."""
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        from .analysis.sweep import SweepError
        from .config import ConfigError
        from .io.data import DataError
        from .io.results import ResultError

        try:
            code = fn(*args, **kwargs)
        except (ConfigError, DataError, ResultError, SweepError) as exc:
            raise InputError(str(exc)) from None
        except (click.ClickException, click.exceptions.Exit, click.Abort, KeyboardInterrupt):
            raise
        except OSError as exc:
            # The loaders turn unreadable inputs into the errors above; what is
            # left is the environment: a folder that cannot be written, a full disk.
            raise InputError(f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": ")) \
                from None
        except Exception:
            traceback.print_exc()
            click.echo("lftid: internal error: this is a bug in lftid; please report it with "
                       "the traceback above.", err=True)
            code = EXIT_INTERNAL
        click.get_current_context().exit(code)
    return wrapper


def _load(config: str) -> Any:
    from .config import ConfigError, load_config

    try:
        return load_config(config)
    except ConfigError as exc:
        if str(exc).startswith(str(config)) or not exc.key:
            raise
        raise ConfigError(exc.key, f"{exc.problem} (in {config})") from None


def _build(cfg: Any, **kw: Any) -> Any:
    from .config import ConfigError

    try:
        return cfg.build(**kw)
    except ConfigError as exc:
        where = cfg.source or "the configuration"
        raise ConfigError(exc.key, f"{exc.problem} (in {where})") from None


def _out_dir(out: Path | None, cfg: Any, command: str) -> Path:
    if out is not None:
        return out
    stem = cfg.source.stem if cfg.source is not None else "experiment"
    return Path("out") / stem / command


# ---------------------------------------------------------------------------------------


@click.group(context_settings=_CONTEXT, epilog="""\b
Examples:
  lftid demo
  lftid estimate examples/cubic_damper.toml --out out/cubic
  lftid report out/cubic

Run `lftid COMMAND --help` for a command's options; docs/cli.md describes the
configuration file.""")
@click.version_option(__version__, "--version", "-V", prog_name="lftid")
def cli() -> None:
    """Identify nonlinear LFT and state-space models by quasi-linearization.

    Exit codes: 0 success, 1 ran but did not converge, 2 bad input,
    3 internal error.
    """


@cli.command(short_help="Run the built-in demonstration: the paper's study on the UAV.",
             epilog="""\b
Examples:
  lftid demo                          the whole study (about 4 min on 2 cores), report in out/demo
  lftid demo --resume                 continue an interrupted study, nothing run twice
  lftid demo --quick --out out/quick  a much smaller version (under a minute)
  lftid demo --cubic --json           the small cubic-damping example""")
@click.option("--quick", is_flag=True,
              help="A much smaller study (the paper's be grid only, a 3 x 3 map, one aid).")
@click.option("--cubic", is_flag=True,
              help="Identify the small cubic-damping oscillator instead of the UAV study.")
@click.option("--workers", type=click.IntRange(min=0), default=None,
              help="Dask worker processes of the sweeps [default: min(2, CPUs)]; 0: no Dask.")
@click.option("--resume", is_flag=True,
              help="Continue an interrupted study in OUT: finished estimations are read back.")
@_options("out/demo")
@_guard
def demo(quick: bool, cubic: bool, workers: int | None, resume: bool, out: Path | None,
         as_json: bool, quiet: bool, progress: bool | None) -> int:
    """Reproduce the paper's numerical study (section VI) on the generic UAV.

    Responses, data, Tables 2-4, convergence maps with and without the
    globalization aids, iteration histories and whether the paper's
    conclusions hold; prints the tables and writes OUT/report.md (with PNG
    figures) and OUT/results.json. Exit code 1 when a procedure started at
    the true parameters fails to reach them (the study's sanity check).
    """
    from .demo import run_cubic_demo, run_demo

    io = _Output(as_json, quiet, progress)
    folder = out or Path("out") / "demo"
    # The demo prints its own tables; in --json and --quiet modes it must not.
    if cubic:
        payload = run_cubic_demo(folder, quiet=quiet or as_json)
        converged = all(bool(v.get("converged")) for v in payload.values())
        io.say(f"\nresults: {folder / 'results.json'}")
        io.result({"command": "demo", "study": "cubic", "out": str(folder),
                   "converged": converged,
                   "results": {m: _estimate_brief(d) for m, d in payload.items()}})
        return EXIT_OK if converged else EXIT_NOT_CONVERGED
    res = run_demo(folder, quiet=quiet or as_json, quick=quick, workers=workers,
                   resume=resume)
    truth = res["table4"]["truth_start"]
    converged = bool(truth) and all(v == "truth" for v in truth.values())
    io.say(f"\nreport: {folder / 'report.md'}; results: {folder / 'results.json'}")
    io.result({"command": "demo", "study": "uav", "quick": bool(res.get("quick")),
               "out": str(folder), "report": str(folder / "report.md"),
               "converged": converged, "truth_start": truth,
               "table4": res["table4"]["paper_grid"], "best_aid": res["aids"]["best"],
               "conclusions": res["verdict"]["overall"],
               "wall_time": res["timings"]["total"]})
    return EXIT_OK if converged else EXIT_NOT_CONVERGED


@cli.command(short_help="Simulate the model on the records' inputs.", epilog="""\b
Example:
  lftid simulate examples/cubic_damper.toml --out out/cubic-sim
  lftid estimate my_data.toml     # whose [[record]] reads out/cubic-sim/record0.csv""")
@click.argument("config")
@_options("out/<config>/simulate")
@_guard
def simulate(config: str, out: Path | None, as_json: bool, quiet: bool,
             progress: bool | None) -> int:
    """Simulate the model of CONFIG on the inputs of its records.

    Uses the [simulate] section (params, x0, method, noise, seed; params and
    x0 default to the [estimate] guesses). Writes OUT/result.json,
    OUT/arrays.npz and one CSV per record (OUT/record<r>.csv, with noise if
    [simulate] asks for it), which a [[record]] can read back.
    """
    from .io.data import save_csv
    from .io.results import save_simulation

    io = _Output(as_json, quiet, progress)
    cfg = _load(config)
    exp = _build(cfg, need_outputs=False)
    folder = _out_dir(out, cfg, "simulate")
    sims = []
    with io.bar(total=len(exp.records), unit="record", desc="lftid simulate") as bar:
        for sim in exp.simulate():
            sims.append(sim)
            bar.update(1)
    files = []
    for r, rec in enumerate(exp.simulated_records(sims)):
        if rec is not None:
            save_csv(folder / f"record{r}.csv", rec)
            files.append(f"record{r}.csv")
    save_simulation(folder, sims, exp.records, config=exp.config, files=files)
    ok = all(s.success for s in sims)
    for r, (rec, sim) in enumerate(zip(exp.records, sims, strict=True)):
        io.say(f"record {r} ({rec.name}): {rec.n_samples} samples, "
               f"t = {rec.t[0]:g} to {rec.t[-1]:g} s, {sim.method}: {sim.message}")
    io.say(f"result: {folder}" + (f" (simulated records: {', '.join(files)})" if files else ""))
    io.result({"command": "simulate", "success": ok, "out": str(folder), "files": files,
               "records": [{"name": rec.name, "n_samples": rec.n_samples,
                            "success": s.success, "message": s.message}
                           for rec, s in zip(exp.records, sims, strict=True)]})
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


@cli.command(short_help="Estimate parameters and initial states.", epilog="""\b
Examples:
  lftid estimate examples/cubic_damper.toml --out out/cubic
  lftid estimate examples/hfb320.toml --out out/hfb320 --json
  lftid estimate out/cubic/config.toml     # repeat a run exactly""")
@click.argument("config")
@_options("out/<config>/estimate")
@_guard
def estimate(config: str, out: Path | None, as_json: bool, quiet: bool,
             progress: bool | None) -> int:
    """Estimate the parameters (and initial states) configured in CONFIG.

    CONFIG is a TOML file, or a saved config.toml / result.json (which
    repeats that run). Writes OUT/result.json (the estimate and the resolved
    configuration), OUT/arrays.npz and OUT/config.toml. Exit code 1 when
    the estimation did not converge.
    """
    from .io.results import save_estimate

    io = _Output(as_json, quiet, progress)
    cfg = _load(config)
    exp = _build(cfg)
    folder = _out_dir(out, cfg, "estimate")
    max_steps = exp.estimate_options["max_steps"]
    with io.bar(total=max_steps, unit="step", desc=f"lftid estimate "
                f"({exp.estimate_options['method']})") as bar:
        def step(rec: Any) -> None:
            bar.update(1)
            bar.set_postfix_str(f"J/N {rec.cost:.4g}")
        est = exp.estimate(callback=step)
    save_estimate(folder, est, exp.records, config=exp.config)
    io.say(est.summary())
    io.say(f"result: {folder}")
    io.result({"command": "estimate", "out": str(folder), **_estimate_brief(est.to_dict())})
    return EXIT_OK if est.converged else EXIT_NOT_CONVERGED


@cli.command(short_help="Many estimations over a grid, on Dask.", epilog="""\b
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
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Workers of the local cluster [default: [sweep] workers, else 2].")
@click.option("--processes", is_flag=True, default=None,
              help="Local cluster of worker processes instead of threads.")
@_options("out/<config>/sweep")
@_guard
def sweep(config: str, resume: bool, scheduler: str | None, workers: int | None,
          processes: bool | None, out: Path | None, as_json: bool, quiet: bool,
          progress: bool | None) -> int:
    """Run one estimation per point of the [sweep] grid of CONFIG.

    The grid varies configuration keys (initial guesses, methods, noise
    seeds, ...). Each finished run is written at once to OUT/runs/; an
    interrupted sweep continues with --resume and never repeats a finished
    run. At the end OUT/result.json holds the table and the convergence map
    (`lftid report OUT`). Exit code 1 when no run converged or a run raised.
    """
    from .analysis.sweep import sweep as run_sweep
    from .analysis.sweep import tasks_from_config

    io = _Output(as_json, quiet, progress)
    cfg = _load(config)
    if "sweep" not in cfg.data:
        raise InputError(f"{config}: the configuration has no [sweep] table.")
    sw = cfg.data["sweep"]
    tasks = tasks_from_config(cfg)
    folder = _out_dir(out, cfg, "sweep")
    sched = scheduler or sw.get("scheduler")
    procs = processes if processes is not None else sw.get("processes", False)
    with io.bar(total=len(tasks), unit="run", desc="lftid sweep") as bar:
        def done(i: int, run: Mapping[str, Any]) -> None:
            bar.update(1)
            bar.set_postfix_str(f"run {i}: {run['status']}")
        result = run_sweep(tasks, scheduler=sched, workers=workers or sw.get("workers"),
                           processes=procs, out=folder, resume=resume, on_result=done,
                           meta={"config": cfg.data})
    cmap = result.convergence_map()
    errors = [r for r in result.runs if r["status"] == "error"]
    io.say(f"{len(result.runs)} runs ({len(result.ran)} run now, {len(result.reused)} "
           f"resumed), {result.n_converged} converged")
    io.say(_map_text(cmap))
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


@cli.command(short_help="Sensitivity and identifiability table.", epilog="""\b
Example:
  lftid identifiability examples/hfb320.toml --out out/hfb320-ident""")
@click.argument("config")
@_options("out/<config>/identifiability")
@_guard
def identifiability(config: str, out: Path | None, as_json: bool, quiet: bool,
                    progress: bool | None) -> int:
    """Sensitivity and identifiability of the parameters of CONFIG.

    Evaluated at [identifiability] params (default: the [estimate]
    guesses) for the [estimate] free parameters and initial states;
    [identifiability] options are passed on to lftid.sensitivity.
    """
    from .io.results import describe_record, save_result

    io = _Output(as_json, quiet, progress)
    fn = _analysis_function()
    cfg = _load(config)
    exp = _build(cfg)
    sec = cfg.data.get("identifiability", {"options": {}})
    est = exp.estimate_options
    params = {**est["guess"], **sec.get("params", {})}
    # Passed where lftid.sensitivity takes them (it may not take them all).
    defaults = {"free": sec.get("free", est["free"]), "x0": sec.get("x0", est["x0"]),
                "estimate_x0": sec.get("estimate_x0", est["estimate_x0"]),
                "refine": est["refine"]}
    if "max_step" in est:
        defaults["max_step"] = est["max_step"]
    if "weights" in est:
        defaults["weights"] = est["weights"]
    kwargs = _fit_signature(fn, defaults, sec.get("options", {}), "identifiability.options")
    folder = _out_dir(out, cfg, "identifiability")
    with io.bar(total=1, unit="analysis", desc="lftid identifiability") as bar:
        try:
            res = fn(exp.model, list(exp.records), params, **kwargs)
        except (TypeError, ValueError) as exc:
            raise InputError(f"identifiability: {exc}") from None
        bar.update(1)
    payload = _payload(res)
    save_result(folder, "identifiability", payload, config=exp.config,
                records=[describe_record(r) for r in exp.records])
    text = next((getattr(res, m)() for m in ("summary", "table")
                 if callable(getattr(res, m, None))), None)
    io.say(text if text is not None else json.dumps(_jsonable(payload), indent=1))
    io.say(f"result: {folder}")
    io.result({"command": "identifiability", "out": str(folder), "result": payload})
    return EXIT_OK


@cli.command(short_help="Flutter speed and frequency.", epilog="""\b
Example:
  lftid flutter section.toml --out out/flutter    # docs/cli.md has such a file""")
@click.argument("config")
@_options("out/<config>/flutter")
@_guard
def flutter(config: str, out: Path | None, as_json: bool, quiet: bool,
            progress: bool | None) -> int:
    """Flutter speed and frequency of the [flutter] section of CONFIG.

    The p-k method (method = "pk", over `speeds`) or the k method
    (method = "k", over reduced frequencies `k`), on a typical section with
    Theodorsen aerodynamics ([flutter.typical_section]) or on generalized
    matrices with a table of Q(ik) ([flutter.matrices]).
    """
    from .io.results import save_result

    io = _Output(as_json, quiet, progress)
    ase = _ase_modules()
    cfg = _load(config)
    sec = cfg.data.get("flutter")
    if sec is None:
        raise InputError(f"{config}: the configuration has no [flutter] table.")
    folder = _out_dir(out, cfg, "flutter")
    with io.bar(total=1, unit="analysis", desc="lftid flutter") as bar:
        res = _run_flutter(sec, ase)
        bar.update(1)
    payload = {k: getattr(res, k) for k in ("flutter_speed", "flutter_frequency",
                                            "flutter_mode", "rho", "method", "message")}
    payload["found"] = bool(res.found)
    payload["n_branches"] = int(np.shape(res.damping)[1])
    arrays = {"speeds": np.asarray(res.speeds), "damping": np.asarray(res.damping),
              "frequency": np.asarray(res.frequency),
              "eigenvalues": np.asarray(res.eigenvalues)}
    save_result(folder, "flutter", payload, arrays=arrays, config=cfg.data)
    io.say(res.message)
    if res.found:
        io.say(f"flutter speed {res.flutter_speed:.6g} m/s, frequency "
               f"{res.flutter_frequency:.6g} Hz (branch index {res.flutter_mode}, from 0)")
    io.say(f"result: {folder}")
    io.result({"command": "flutter", "out": str(folder), **payload})
    return EXIT_OK


@cli.command(short_help="A result folder as one HTML page.", epilog="""\b
Examples:
  lftid report out/cubic                 # writes out/cubic/report.html
  lftid report out/sweep --out reports/  # writes reports/report.html""")
@click.argument("result")
@_options("the RESULT folder")
@_guard
def report(result: str, out: Path | None, as_json: bool, quiet: bool,
           progress: bool | None) -> int:
    """Turn the result folder RESULT into a self-contained HTML page.

    The page (report.html) embeds its figures: measured against model
    outputs, residuals, parameter and cost history, convergence map or
    ranking, with the tables of estimates, the status and the options.
    """
    from .io.results import load_result
    from .report import write_report

    io = _Output(as_json, quiet, progress)
    res = load_result(result)
    with io.bar(total=1, unit="page", desc="lftid report") as bar:
        page = write_report(res.path, out)
        bar.update(1)
    io.say(f"report: {page}")
    io.result({"command": "report", "kind": res.kind, "report": str(page)})
    return EXIT_OK


# ---------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    """Run ``lftid`` with ``argv`` (default: the process's arguments); return the exit code."""
    try:
        rv = cli.main(args=argv, prog_name="lftid", standalone_mode=False)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.Abort:
        click.echo("lftid: interrupted", err=True)
        return 130
    return rv if isinstance(rv, int) else EXIT_OK


# -- helpers --------------------------------------------------------------------------------


def _estimate_brief(d: Mapping[str, Any]) -> dict[str, Any]:
    """The machine-readable essentials of ``Estimate.to_dict()``."""
    keys = ("status", "converged", "message", "method", "params", "free_parameters",
            "standard_errors", "cost", "cost_initial", "det_r", "n_steps", "n_iterations",
            "n_samples", "flags", "warnings")
    out = {k: d[k] for k in keys if k in d}
    out["x0"] = [dict(zip(d["state_names"], v, strict=True)) for v in d.get("x0", [])]
    out["free_states"] = d.get("free_states")
    return out


def _map_text(cmap: Any) -> str:
    w = max([len(str(c)) for c in cmap.cols] + [4]) + 1
    rw = max([len(str(r)) for r in cmap.rows] + [len(cmap.row_key), 4]) + 1
    lines = [f"{cmap.row_key:<{rw}}" + "".join(f"{_fmt(c):>{w}}" for c in cmap.cols)
             + f"   ({cmap.col_key})"]
    for i, r in enumerate(cmap.rows):
        lines.append(f"{_fmt(r):<{rw}}" + "".join(f"{cmap.cell_text(i, j):>{w}}"
                                                   for j in range(len(cmap.cols))))
    lines.append("(steps to convergence; * another solution; D diverged, M step limit, "
                 "S singular, F failed, E error)")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _missing_module(exc: ModuleNotFoundError, prefix: str) -> bool:
    return bool(exc.name) and (exc.name == prefix or exc.name.startswith(prefix + "."))


def _analysis_function() -> Callable[..., Any]:
    """``lftid.sensitivity``, or the function of ``lftid.analysis.sensitivity``.

    A colleague's module; until it exists the command says so (exit 2).
    """
    import lftid

    fn = getattr(lftid, "sensitivity", None)
    if callable(fn) and not inspect.ismodule(fn):
        return fn
    try:
        mod = importlib.import_module("lftid.analysis.sensitivity")
    except ModuleNotFoundError as exc:
        if not _missing_module(exc, "lftid.analysis.sensitivity"):
            raise
        raise InputError("identifiability analysis is not available in this lftid: "
                         "lftid.sensitivity does not exist yet.") from None
    for name in ("sensitivity", "identifiability"):
        fn = getattr(mod, name, None)
        if callable(fn):
            return fn
    raise InputError("identifiability analysis is not available in this lftid: "
                     "lftid.analysis.sensitivity has no function `sensitivity`.")


def _ase_modules() -> Any:
    """``lftid.ase`` with ``pk_flutter``, ``k_method`` and ``TypicalSection``."""
    try:
        ase = importlib.import_module("lftid.ase")
    except ModuleNotFoundError as exc:
        if not _missing_module(exc, "lftid.ase"):
            raise
        raise InputError(f"flutter analysis is not available in this lftid: {exc.name} "
                         "cannot be imported.") from None
    for name in ("pk_flutter", "k_method", "TypicalSection"):
        if not hasattr(ase, name):
            raise InputError(f"flutter analysis is not available in this lftid: "
                             f"lftid.ase.{name} is missing.")
    return ase


def _fit_signature(fn: Callable[..., Any], defaults: Mapping[str, Any],
                   options: Mapping[str, Any], key: str) -> dict[str, Any]:
    """Keyword arguments for ``fn``: the defaults it accepts, and every user option.

    An option ``fn`` does not take is bad input naming it.
    """
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return {**defaults, **options}
    params = sig.parameters
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    accepted = {n for n, p in params.items() if p.kind in (inspect.Parameter.KEYWORD_ONLY,
                                                           inspect.Parameter.POSITIONAL_OR_KEYWORD)}
    out = {k: v for k, v in defaults.items() if var_kw or k in accepted}
    for k, v in options.items():
        if not var_kw and k not in accepted:
            raise InputError(f"{key}.{k}: not an option of {fn.__module__}.{fn.__name__} "
                             f"(its options are {sorted(accepted)}).")
        out[k] = v
    return out


def _run_flutter(sec: Mapping[str, Any], ase: Any) -> Any:
    method = sec["method"]
    fn = ase.pk_flutter if method == "pk" else ase.k_method
    axis = np.array(sec["speeds"] if method == "pk" else sec["k"])
    if "typical_section" in sec:
        ts = dict(sec["typical_section"])
        try:
            if "mass" in ts or "stiffness" in ts:
                section = ase.TypicalSection(**{k: (np.array(v) if isinstance(v, list) else v)
                                                for k, v in ts.items()})
            else:
                section = ase.TypicalSection.from_parameters(
                    ts.pop("b"), ts.pop("a"),
                    **({"rho": sec["rho"]} if "mu" in ts else {}), **ts)
        except (TypeError, ValueError) as exc:
            raise InputError(f"flutter.typical_section: {exc}") from None
        M, B, K = section.mass, section.damping, section.stiffness
        Q, b = section.aero_matrix, section.b
    else:
        from .io.data import read_channels

        mt = sec["matrices"]
        arrays = read_channels(mt["file"]).channels
        try:
            M, K = arrays[mt["M"]], arrays[mt["K"]]
            B = arrays[mt["B"]] if "B" in mt else None
        except KeyError as exc:
            raise InputError(f"flutter.matrices: no array {exc.args[0]!r} in {mt['file']}; "
                             f"it holds {sorted(arrays)}.") from None
        tables = importlib.import_module("lftid.ase.tables")
        try:
            Q = tables.load_aero_table(mt["aero_table"], k_key=mt["k_key"],
                                           q_key=mt["q_key"], k_axis=mt["k_axis"])
        except (OSError, KeyError, ValueError) as exc:
            raise InputError(f"flutter.matrices.aero_table: {exc}") from None
        b = mt["b"]
    opts = _fit_signature(fn, {}, sec.get("options", {}), "flutter.options")
    try:
        if method == "pk":
            return fn(M, B, K, Q, b, sec["rho"], axis, **opts)
        return fn(M, K, Q, b, sec["rho"], axis, **opts)
    except (TypeError, ValueError, np.linalg.LinAlgError) as exc:
        raise InputError(f"flutter: {exc}") from None


def _payload(res: Any) -> Any:
    if hasattr(res, "to_dict") and callable(res.to_dict):
        return _jsonable(res.to_dict())
    import dataclasses

    if dataclasses.is_dataclass(res) and not isinstance(res, type):
        return _jsonable({f.name: getattr(res, f.name) for f in dataclasses.fields(res)})
    if isinstance(res, Mapping):
        return _jsonable(res)
    return {"result": str(res)}


def _jsonable(obj: Any) -> Any:
    from .io.results import to_jsonable

    return to_jsonable(obj)


def _strict(obj: Any) -> Any:
    return to_jsonable(obj, strict=True)
