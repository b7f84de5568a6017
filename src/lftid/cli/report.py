"""``lftid report RESULT``: a result or study folder as one self-contained HTML page."""

from __future__ import annotations

from pathlib import Path

import click

from ..studies.pages import write_any_report
from .output import EXIT_OK, Output, common_options, guard

__all__ = ["report"]


@click.command(short_help="A result or study folder as one HTML page.", epilog="""\b
Examples:
  lftid report out/cubic                 # writes out/cubic/report.html
  lftid report out/sweep --out reports/  # writes reports/report.html
  lftid report out/demo                  # the study of `lftid demo`""")
@click.argument("result")
@common_options("the RESULT folder")
@guard
def report(result: str, out: Path | None, as_json: bool, quiet: bool,
           progress: bool | None) -> int:
    """Turn the result folder RESULT into a self-contained HTML page.

    The page (report.html) embeds its figures: measured against model
    outputs, residuals, parameter and cost history, convergence map or
    ranking, with the tables of estimates, the status and the options.
    RESULT may also be the folder of `lftid demo` (its results.json): the
    page shows the study's tables beside the paper's, its figures and
    verdicts.
    """
    io = Output(as_json, quiet, progress)
    with io.bar(total=1, unit="page", desc="lftid report") as bar:
        kind, page = write_any_report(result, out)
        bar.update(1)
    io.say(f"report: {page}")
    io.result({"command": "report", "kind": kind, "report": str(page)})
    return EXIT_OK
