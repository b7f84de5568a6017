"""The command line: ``lftid``.

::

    lftid demo                     the built-in demonstration
    lftid simulate CONFIG          simulate the configured model on the records' inputs
    lftid estimate CONFIG          estimate parameters (and initial states)
    lftid sweep CONFIG             many estimations over the [sweep] grid, on Dask
    lftid identifiability CONFIG   sensitivity / identifiability table
    lftid flutter CONFIG           flutter speed of the [flutter] section
    lftid report RESULT            a result or study folder as a self-contained HTML page

Every command takes ``--out DIR`` (where results go), ``--json`` (one JSON
document on stdout and nothing else there), ``--quiet`` (nothing on stdout)
and shows a progress bar on stderr for long work (``--progress`` /
``--no-progress`` force it on or off; by default it shows on a terminal).
A folder holds one kind of result (:mod:`lftid.io.folders`): the commands
that write one refuse a folder of another kind unless ``--force``.

Exit codes: 0 success; 1 it ran but did not converge (an estimation that
diverged or hit the step limit, a sweep with no converged run or with runs
that raised, a failed simulation); 2 bad input (configuration, data or
result files, options, an output folder of another kind), reported as one
line ``lftid: error: ...`` on stderr; 3 an internal error (a bug in lftid:
a short message; ``lftid --traceback COMMAND ...`` prints the traceback);
130 interrupted (Ctrl-C: one line saying how to continue, e.g.
``--resume``).

One module per command (:mod:`.demo`, :mod:`.simulate`, :mod:`.estimate`,
:mod:`.sweep`, :mod:`.identifiability`, :mod:`.flutter`, :mod:`.report`):
each parses its arguments, makes one library call and prints.
:mod:`.output` holds what they share (exit codes, the common options,
errors, output); :mod:`.inputs` reads and builds the configuration.
"""

from __future__ import annotations

import click

from .. import __version__
from . import demo, estimate, flutter, identifiability, report, simulate, sweep
from .output import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
)

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_NOT_CONVERGED",
           "EXIT_OK", "cli", "main"]

_CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


@click.group(context_settings=_CONTEXT, epilog="""\b
Examples:
  lftid demo
  lftid estimate examples/cubic_damper.toml --out out/cubic
  lftid report out/cubic

Run `lftid COMMAND --help` for a command's options; docs/cli.md describes the
configuration file.""")
@click.version_option(__version__, "--version", "-V", prog_name="lftid")
@click.option("--traceback", "show_traceback", is_flag=True,
              help="On an internal error (exit code 3), print the Python traceback.")
@click.pass_context
def cli(ctx: click.Context, show_traceback: bool) -> None:
    """Identify nonlinear LFT and state-space models by quasi-linearization.

    Exit codes: 0 success, 1 ran but did not converge, 2 bad input,
    3 internal error, 130 interrupted.
    """
    ctx.obj = {"traceback": show_traceback}


for _command in (demo.demo, simulate.simulate, estimate.estimate, sweep.sweep,
                 identifiability.identifiability, flutter.flutter, report.report):
    cli.add_command(_command)


def main(argv: list[str] | None = None) -> int:
    """Run ``lftid`` with ``argv`` (default: the process's arguments); return the exit code."""
    try:
        rv = cli.main(args=argv, prog_name="lftid", standalone_mode=False)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.Abort:
        click.echo("lftid: interrupted", err=True)
        return EXIT_INTERRUPTED
    return rv if isinstance(rv, int) else EXIT_OK
