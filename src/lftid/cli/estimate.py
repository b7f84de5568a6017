"""``lftid estimate CONFIG``: parameters and initial states of the configured experiment."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from ..io.folders import claim
from ..io.results import save_estimate
from .inputs import build, load, out_dir, with_memory_limit
from .output import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    Output,
    common_options,
    estimate_brief,
    force_option,
    guard,
    memory_limit_option,
)

__all__ = ["estimate"]


@click.command(short_help="Estimate parameters and initial states.", epilog="""\b
Examples:
  lftid estimate examples/cubic_damper.toml --out out/cubic
  lftid estimate examples/hfb320.toml --out out/hfb320 --json
  lftid estimate out/cubic/config.toml     # repeat a run exactly""")
@click.argument("config")
@memory_limit_option
@force_option
@common_options("out/<config>/estimate")
@guard
def estimate(config: str, memory_limit: str | None, force: bool, out: Path | None,
             as_json: bool, quiet: bool, progress: bool | None) -> int:
    """Estimate the parameters (and initial states) configured in CONFIG.

    CONFIG is a TOML file, or a saved config.toml / result.json (which
    repeats that run). Writes OUT/result.json (the estimate and the resolved
    configuration), OUT/arrays.npz and OUT/config.toml. Exit code 1 when
    the estimation did not converge.
    """
    io = Output(as_json, quiet, progress)
    cfg = with_memory_limit(load(config), memory_limit)
    exp = build(cfg, config)
    folder = out_dir(out, cfg, "estimate")
    io.cleared(folder, claim(folder, "estimate", force=force))
    opts = exp.estimate_options
    with io.bar(total=opts["max_steps"], unit="step",
                desc=f"lftid estimate ({opts['method']})") as bar:
        def step(rec: Any) -> None:
            bar.update(1)
            bar.set_postfix_str(f"J/N {rec.cost:.4g}")
        est = exp.estimate(callback=step)
    save_estimate(folder, est, exp.records, config=exp.config)
    io.say(est.summary())
    io.say(f"result: {folder}")
    io.result({"command": "estimate", "out": str(folder), **estimate_brief(est.to_dict())})
    return EXIT_OK if est.converged else EXIT_NOT_CONVERGED
