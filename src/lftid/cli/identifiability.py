"""``lftid identifiability CONFIG``: the sensitivity table of the configured experiment."""

from __future__ import annotations

from pathlib import Path

import click

from ..analysis.identifiability import SimulationFailedError, sensitivity
from ..analysis.sections import check_call
from ..io.folders import claim
from ..io.jsonable import to_jsonable
from ..io.results import describe_record, save_result
from .inputs import build, load, out_dir
from .output import EXIT_NOT_CONVERGED, EXIT_OK, Output, common_options, force_option, guard

__all__ = ["identifiability"]


@click.command(short_help="Sensitivity and identifiability table.", epilog="""\b
Example:
  lftid identifiability examples/hfb320.toml --out out/hfb320-ident""")
@click.argument("config")
@force_option
@common_options("out/<config>/identifiability")
@guard
def identifiability(config: str, force: bool, out: Path | None, as_json: bool, quiet: bool,
                    progress: bool | None) -> int:
    """Sensitivity and identifiability of the parameters of CONFIG.

    Evaluated at [identifiability] params (default: the [estimate]
    guesses) for the free parameters and initial states ([identifiability]
    free, estimate_x0; default: those of [estimate]); [identifiability]
    options are passed on to lftid.sensitivity.
    """
    io = Output(as_json, quiet, progress)
    cfg = load(config)
    exp = build(cfg, config)
    folder = out_dir(out, cfg, "identifiability")
    params, kwargs = exp.sensitivity_arguments(sensitivity)
    records = list(exp.records)
    check_call(sensitivity, "identifiability.options", exp.model, records, params, **kwargs)
    io.cleared(folder, claim(folder, "identifiability", force=force))
    with io.bar(total=1, unit="analysis", desc="lftid identifiability") as bar:
        try:
            res = sensitivity(exp.model, records, params, **kwargs)
        except SimulationFailedError as exc:
            click.echo(f"lftid: identifiability: {exc}", err=True)
            io.result({"command": "identifiability", "success": False, "message": str(exc)})
            return EXIT_NOT_CONVERGED
        bar.update(1)
    payload = to_jsonable(res)
    save_result(folder, "identifiability", payload, config=exp.config,
                records=[describe_record(r) for r in exp.records])
    io.say(res.table())
    io.say(f"result: {folder}")
    io.result({"command": "identifiability", "out": str(folder), "result": payload})
    return EXIT_OK
