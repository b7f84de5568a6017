"""``lftid simulate CONFIG``: the configured model on the records' inputs."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.data import save_csv
from ..io.folders import claim
from ..io.results import save_simulation
from .inputs import build, load, out_dir
from .output import EXIT_NOT_CONVERGED, EXIT_OK, Output, common_options, force_option, guard

__all__ = ["simulate"]


@click.command(short_help="Simulate the model on the records' inputs.", epilog="""\b
Example:
  lftid simulate examples/cubic_damper.toml --out out/cubic-sim
  lftid estimate my_data.toml     # whose [[record]] reads out/cubic-sim/record0.csv""")
@click.argument("config")
@force_option
@common_options("out/<config>/simulate")
@guard
def simulate(config: str, force: bool, out: Path | None, as_json: bool, quiet: bool,
             progress: bool | None) -> int:
    """Simulate the model of CONFIG on the inputs of its records.

    Uses the [simulate] section (params, x0, method, noise, seed; params and
    x0 default to the [estimate] guesses). Writes OUT/result.json,
    OUT/arrays.npz and one CSV per record (OUT/record<r>.csv, with noise if
    [simulate] asks for it), which a [[record]] can read back.
    """
    io = Output(as_json, quiet, progress)
    cfg = load(config)
    exp = build(cfg, config, need_outputs=False)
    folder = out_dir(out, cfg, "simulate")
    io.cleared(folder, claim(folder, "simulate", force=force))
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
               f"t = {rec.t[0]:g} to {rec.t[-1]:g} s, {sim.integrator}: {sim.message}")
    io.say(f"result: {folder}" + (f" (simulated records: {', '.join(files)})" if files else ""))
    io.result({"command": "simulate", "success": ok, "out": str(folder), "files": files,
               "records": [{"name": rec.name, "n_samples": rec.n_samples,
                            "success": s.success, "message": s.message}
                           for rec, s in zip(exp.records, sims, strict=True)]})
    return EXIT_OK if ok else EXIT_NOT_CONVERGED
