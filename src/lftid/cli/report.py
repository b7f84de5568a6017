"""``lftid report RESULT``: a result folder as one self-contained HTML page."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.results import load_result
from ..report import write_report
from .output import EXIT_OK, Output, common_options, guard

__all__ = ["report"]


@click.command(short_help="A result folder as one HTML page.", epilog="""\b
Examples:
  lftid report out/cubic                 # writes out/cubic/report.html
  lftid report out/sweep --out reports/  # writes reports/report.html""")
@click.argument("result")
@common_options("the RESULT folder")
@guard
def report(result: str, out: Path | None, as_json: bool, quiet: bool,
           progress: bool | None) -> int:
    """Turn the result folder RESULT into a self-contained HTML page.

    The page (report.html) embeds its figures: measured against model
    outputs, residuals, parameter and cost history, convergence map or
    ranking, with the tables of estimates, the status and the options.
    """
    io = Output(as_json, quiet, progress)
    res = load_result(result)
    with io.bar(total=1, unit="page", desc="lftid report") as bar:
        page = write_report(res.path, out)
        bar.update(1)
    io.say(f"report: {page}")
    io.result({"command": "report", "kind": res.kind, "report": str(page)})
    return EXIT_OK
