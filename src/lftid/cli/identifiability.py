"""``lftid identifiability CONFIG``: the sensitivity table of the configured experiment."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import click

from ..analysis.identifiability import SimulationFailedError, sensitivity
from ..analysis.sections import SectionError, check_call
from ..io.jsonable import to_jsonable
from ..io.results import describe_record, save_result
from .inputs import build, load, out_dir
from .output import EXIT_NOT_CONVERGED, EXIT_OK, Output, common_options, guard

__all__ = ["identifiability"]


@click.command(short_help="Sensitivity and identifiability table.", epilog="""\b
Example:
  lftid identifiability examples/hfb320.toml --out out/hfb320-ident""")
@click.argument("config")
@common_options("out/<config>/identifiability")
@guard
def identifiability(config: str, out: Path | None, as_json: bool, quiet: bool,
                    progress: bool | None) -> int:
    """Sensitivity and identifiability of the parameters of CONFIG.

    Evaluated at [identifiability] params (default: the [estimate]
    guesses) for the free parameters and initial states ([identifiability]
    free, estimate_x0; default: those of [estimate]); [identifiability]
    options are passed on to lftid.sensitivity.
    """
    io = Output(as_json, quiet, progress)
    cfg = load(config)
    exp = build(cfg)
    folder = out_dir(out, cfg, "identifiability")
    params, kwargs = _arguments(exp.model, exp.estimate_options,
                                cfg.data.get("identifiability") or {})
    records = list(exp.records)
    check_call(sensitivity, "identifiability.options", exp.model, records, params, **kwargs)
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


def _arguments(model: Any, est: Mapping[str, Any],
               sec: Mapping[str, Any]) -> tuple[dict[str, float], dict[str, Any]]:
    """Parameters and keyword arguments of :func:`lftid.sensitivity` from the sections.

    Names are checked here, so that a wrong one is reported with its key.
    """
    def where(name: str) -> str:
        return f"identifiability.{name}" if name in sec else f"estimate.{name}"

    free = sec.get("free", est["free"])
    estimate_x0 = sec.get("estimate_x0", est["estimate_x0"])
    _check_names(free, model.parameter_names, where("free"), "parameter")
    chosen: list[str] = []
    if isinstance(estimate_x0, str):
        chosen = [] if estimate_x0 == "none" else list(model.state_names) \
            if estimate_x0 in ("all", "auto") else [estimate_x0]
    else:
        for item in estimate_x0:
            chosen += [item] if isinstance(item, str) else list(item)
    _check_names(chosen, model.state_names, where("estimate_x0"), "state")
    if not chosen and free is not None and not free:
        raise SectionError(where("free"), "nothing to tabulate: no free parameter and no "
                                          "initial state (estimate_x0).")
    kwargs: dict[str, Any] = {"x0": sec.get("x0", est["x0"]), "free": free,
                              "estimate_x0": estimate_x0, "refine": est["refine"]}
    if est.get("max_step") is not None:
        kwargs["max_step"] = est["max_step"]
    kwargs.update(sec.get("options") or {})
    return {**est["guess"], **sec.get("params", {})}, kwargs


def _check_names(names: Sequence[str] | None, known: Sequence[str], key: str,
                 what: str) -> None:
    for name in names or ():
        if name not in known:
            raise SectionError(key, f"unknown {what} {name!r}; the model's are {list(known)}.")
