"""``lftid flutter CONFIG``: flutter speed and frequency of the ``[flutter]`` section."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from ..analysis.flutter import flutter_of_section
from ..io.folders import claim
from ..io.results import save_result
from .inputs import load, out_dir, section
from .output import EXIT_OK, Output, common_options, force_option, guard

__all__ = ["flutter"]


@click.command(short_help="Flutter speed and frequency.", epilog="""\b
Example:
  lftid flutter section.toml --out out/flutter    # docs/cli.md has such a file""")
@click.argument("config")
@force_option
@common_options("out/<config>/flutter")
@guard
def flutter(config: str, force: bool, out: Path | None, as_json: bool, quiet: bool,
            progress: bool | None) -> int:
    """Flutter speed and frequency of the [flutter] section of CONFIG.

    The p-k method (method = "pk", over `speeds`) or the k method
    (method = "k", over reduced frequencies `k`), on a typical section with
    Theodorsen aerodynamics ([flutter.typical_section]) or on generalized
    matrices with a table of Q(ik) ([flutter.matrices]).
    """
    io = Output(as_json, quiet, progress)
    cfg = load(config)
    sec = section(cfg, "flutter", config)
    folder = out_dir(out, cfg, "flutter")
    io.cleared(folder, claim(folder, "flutter", force=force))
    with io.bar(total=1, unit="analysis", desc="lftid flutter") as bar:
        res = flutter_of_section(sec)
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
