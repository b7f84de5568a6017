"""Write the example notebooks of this folder, executed, with their outputs.

The notebooks are plain ``.ipynb`` files made with nbformat from the cells
below, run with nbclient and stored with their outputs, so that they read
on their own; ``tests/test_notebooks.py`` runs each one again and compares
what it prints with the stored output (and checks that the cells are these).
Edit the cells here, then run from the repository root::

    .venv/bin/python examples/notebooks/make_notebooks.py [NAME ...]

Each notebook writes what it makes under ``out/`` of the folder it runs in
(here ``examples/notebooks/out/``, which git ignores).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

HERE = Path(__file__).resolve().parent

PLOTS = """
plt.rcParams.update({"figure.dpi": 60, "figure.figsize": (8.0, 4.0)})"""

# -- 1. your own model, from a CSV file to a report ----------------------------------------------

OWN_MODEL = [
    ("md", """\
# Your own model: from a CSV file to a report

A mass of 2 kg on a hardening spring, `F = k x + kn x^3`, with viscous
damping `c`, shaken by a force `F` (a chirp). Its parameters `k`, `c` and
`kn` are unknown; a displacement sensor and an accelerometer measure it.
This notebook writes the model as expressions, reads the test record from a
CSV file, asks what the data can determine, estimates the parameters with
their standard errors, and writes the HTML report.

The "test record" is made here by simulating the model with parameters we
then forget, plus sensor noise; with your own data, start at the CSV file."""),
    ("code", """\
%matplotlib inline
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import lftid
from lftid.io.data import load_record
from lftid.io.results import save_estimate
from lftid.report import write_report
""" + PLOTS + """
out = Path("out") / "own_model"
out.mkdir(parents=True, exist_ok=True)"""),
    ("md", """\
## The model

States `x` [m] and `v` [m/s], input `F` [N], outputs the displacement and
the acceleration. A definition (`acc`) is used in the state equation and as
an output. The bounds say what is physical: the damping and the cubic
stiffness are not negative (the estimator's aids keep their steps inside)."""),
    ("code", """\
model = lftid.StateSpaceModel(
    {"x": "v", "v": "acc"},
    {"x": "x", "a": "acc"},
    inputs=["F"], parameters=["k", "c", "kn"], constants={"m": 2.0},
    definitions={"acc": "(F - c*v - k*x - kn*x**3) / m"},
    bounds={"c": (0.0, np.inf), "kn": (0.0, np.inf)},
    name="hardening spring")
print(model)"""),
    ("md", """\
## A test record, written as a CSV file

6 s at 100 Hz; the force sweeps from 0.3 to 3.3 Hz through the resonance
(about 1 Hz at small amplitude, higher as the spring hardens)."""),
    ("code", """\
t = np.linspace(0.0, 6.0, 601)
force = 6.0 * np.sin(2 * np.pi * (0.3 + 0.25 * t) * t)
hidden = {"k": 80.0, "c": 1.5, "kn": 8.0e3}
sim = lftid.simulate(model, hidden, {"x": 0.0, "v": 0.0},
                     lftid.Record(t, force[:, None], inputs=["F"]))
noise = np.random.default_rng(7).standard_normal(sim.y.shape) * [5e-4, 0.05]
csv = out / "shaker_test.csv"
np.savetxt(csv, np.column_stack([t, force, sim.y + noise]), delimiter=",",
           header="time [s],force [N],disp [m],accel [m/s^2]", comments="", fmt="%.6g")
print("\\n".join(csv.read_text().splitlines()[:4]))"""),
    ("md", """\
## Reading it back

`load_record` maps the model's signals to the file's channels and checks the
file (a missing channel, a time that does not increase, a value that is not
a number: an error that names the file, the channel and the row)."""),
    ("code", """\
record = load_record(csv, time="time", inputs={"F": "force"},
                     outputs={"x": "disp", "a": "accel"}, name="shaker test")
print(record)
print(record.units)"""),
    ("md", """\
## What the data determine

The largest change of any output per unit change of each parameter, at the
guesses. None is zero, so each can be estimated; per unit they differ by
orders of magnitude, but `kn` is some hundred times larger than `k`, so that
per relative change the three are comparable. The initial state is known
here (the shaker starts from rest), so it is held and not tabulated."""),
    ("code", """\
guess = {"k": 60.0, "c": 1.0, "kn": 5.0e3}
rest = {"x": 0.0, "v": 0.0}
print(lftid.sensitivity(model, record, guess, rest, estimate_x0="none"))"""),
    ("md", """\
## Estimating

Maximum-likelihood weighting (`weights="ml"`): the noise of the two sensors
is unknown and differs by two orders of magnitude; it is re-estimated from
the residuals at every iteration. The standard errors are Cramer-Rao
bounds."""),
    ("code", """\
res = lftid.estimate(model, record, guess, x0=rest, weights="ml", method="kogan")
print(res.summary())"""),
    ("code", """\
fig, axes = plt.subplots(2, 1, sharex=True)
for i, (ax, name) in enumerate(zip(axes, ["x [m]", "a [m/s^2]"], strict=True)):
    ax.plot(record.t, record.y[:, i], "k.", ms=2, label="measured")
    ax.plot(record.t, res.fitted[0][:, i], "r-", lw=1, label="identified model")
    ax.set_ylabel(name)
axes[0].legend()
axes[1].set_xlabel("t [s]")
plt.show()"""),
    ("md", """\
## The report

A result folder (`result.json`, the arrays, and the HTML page with the
figures embedded) that `lftid report` and `lftid.io.results.load_result`
read back."""),
    ("code", """\
save_estimate(out / "result", res, [record])
print(write_report(out / "result"))"""),
]

# -- 2. the HFB-320 flight data ------------------------------------------------------------------

HFB320 = [
    ("md", """\
# Real flight data: the HFB-320

Jategaonkar's output-error test case: 60 s of longitudinal flight of the
HFB-320 business jet, an elevator 3-2-1-1 input and a pulse, 601 samples of
seven outputs, eleven aerodynamic derivatives to estimate. The data file is
not part of the repository: it is read from the shared data folder beside
it (`../shared/data/flight/hfb320/`, or `$LFTID_SHARED/data/flight/hfb320/`).
Where it is absent, the first code cell stops with an error that says where
it looked."""),
    ("code", """\
%matplotlib inline
import matplotlib.pyplot as plt

import lftid
from lftid.cases.hfb320 import HFB320_START, HFB320_X0, hfb320_data_path, hfb320_model
from lftid.io.data import load_record
""" + PLOTS + """
path = hfb320_data_path()  # FileNotFoundError, naming the folders tried, where it is absent
print(path.name)"""),
    ("md", """\
## The record

A whitespace table without a header: the channels are its columns, counted
from 0 (the same mapping as `examples/hfb320.toml`)."""),
    ("code", """\
record = load_record(path, format="table", time=0, inputs={"de": 1, "Fe": 3},
                     outputs={"V": 4, "alpha": 5, "theta": 6, "q": 7, "qdot": 8, "ax": 9,
                              "az": 10},
                     name="HFB-320 3211 + pulse")
model = hfb320_model()
print(record)
print(model)"""),
    ("code", """\
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 5.0))
axes[0].plot(record.t, record.u[:, 0], "k")
axes[0].set_ylabel("de [rad]")
axes[1].plot(record.t, record.y[:, 1], "k")
axes[1].set_ylabel("alpha [rad]")
axes[2].plot(record.t, record.y[:, 3], "k")
axes[2].set_ylabel("q [rad/s]")
axes[2].set_xlabel("t [s]")
plt.show()"""),
    ("md", """\
## What the data determine

At the book's start values, for the eleven derivatives (the initial state
is held at the measured one). Per unit change the pitch-damping derivative
`Cmq` moves the outputs least, but it is ten to a hundred times larger than
the others: per relative change it is well determined (compare the relative
errors of the estimate below)."""),
    ("code", """\
print(lftid.sensitivity(model, record, HFB320_START, HFB320_X0, estimate_x0="none"))"""),
    ("md", """\
## Maximum-likelihood estimation

`weights="ml"`: the noise covariance `R` of the seven outputs is unknown and
re-estimated from the residuals at every iteration; the cost is `det(R)`.
`refine=2` integrates at half the sample interval."""),
    ("code", """\
res = lftid.estimate(model, record, HFB320_START, x0=HFB320_X0, weights="ml", refine=2,
                     method="ql2")
print(res.summary())"""),
    ("md", """\
The flags are what output-error practice knows of this case: over a
maneuver flown at nearly constant speed, the constant and speed derivatives
(`CD0/CDV`, `CL0/CLV`, `Cm0/CmV`) are correlated beyond 0.98."""),
    ("code", """\
names = ["V [m/s]", "alpha [rad]", "theta [rad]", "q [rad/s]", "qdot [rad/s^2]",
         "ax [m/s^2]", "az [m/s^2]"]
fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(8.0, 9.0))
for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
    ax.plot(record.t, record.y[:, i], "k", lw=1, label="measured")
    ax.plot(record.t, res.fitted[0][:, i], "r--", lw=1, label="model")
    ax.set_ylabel(name, fontsize=8)
axes[0].legend(fontsize=8)
axes[-1].set_xlabel("t [s]")
plt.show()"""),
]

# -- 3. an aeroservoelastic model: flutter and identification -------------------------------------

ASE = [
    ("md", """\
# An aeroservoelastic model: flutter, a limit cycle, identification

A 4 m clamped wing with a spring-hinged, mass-unbalanced aileron, built from
beam elements; Theodorsen's strip theory for the unsteady aerodynamics and
their rational approximation; the aeroservoelastic LFT model with a cubic
damper on the aileron hinge. Below the flutter speed the linear plant is
stable; above it the damper holds the flutter in a limit cycle. From a
noisy record of an actuator step at 60 m/s we identify two stiffness terms
of the state matrix and the damper."""),
    ("code", """\
%matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

import lftid
from lftid.ase import BeamWing, Link, Sensor, aeroservoelastic_model, fit_rfa, flutter, pk_flutter
""" + PLOTS),
    ("md", """\
## Modes and aerodynamics

Five modes with 2 % structural damping; the generalized aerodynamic forces
at 17 reduced frequencies, and a minimum-state approximation with five lag
roots (found once with `optimize_lags=True`, about 10 s, and given here)."""),
    ("code", """\
wing = BeamWing(4.0, 0.55, 0.35, 0.40, 8.0, 0.08, 2.0e4, 1.2e4, n_elements=8,
                flap=(2.0, 4.0), hinge=0.75, flap_mass_per_length=1.0,
                flap_inertia_per_length=0.0082, flap_cg=0.9, hinge_stiffness=60.0)
modal = wing.modal_analysis(5, g=0.02)
print("natural frequencies [Hz]:", np.round(modal.omegas / (2 * np.pi), 2))
aero = wing.aerodynamics(modal)
table = aero.table(np.concatenate([[0.0], np.geomspace(0.02, 3.6, 16)]))
rfa = fit_rfa(table.k, table.Qh, lags=(0.0207, 0.1177, 0.1352, 0.3414, 0.4088))
print(f"RFA error {100 * rfa.max_relative_error:.2f} % of max |Q|")"""),
    ("md", """\
## Flutter

p-k with the exact aerodynamics, and the eigenvalues of the state-space
model (its aerodynamics the approximation) against airspeed: they agree."""),
    ("code", """\
speeds = np.linspace(10.0, 80.0, 36)
pk = pk_flutter(modal.Mhh, modal.Bhh, modal.Khh, aero, wing.b, 1.225, speeds)
ase = aeroservoelastic_model(
    modal, rfa, V=60.0, rho=1.225, b=wing.b,
    sensors=[Sensor("tip_pitch_rate", "n8.ry", "velocity")],
    links=[Link("f8.ry", "n8.ry", "damping", lftid.Cubic("be"))],
    parameters={"th1": ("A", (8, 3)), "th2": ("A", (9, 4))})
ss = flutter(ase.state_matrix, 1.225, speeds, n_modes=5)
print(f"p-k:         {pk.message}\\nstate space: {ss.message}")"""),
    ("code", """\
pk.plot(labels=[f"mode {i + 1}" for i in range(5)], title="V-g: p-k, exact aerodynamics")"""),
    ("md", """\
## The limit cycle at 60 m/s

`ase.lft` is an `LFTModel` with the parameters `th1`, `th2` (the elements
`A[8, 3]` and `A[9, 4]`, stiffness terms of the aileron and third modes) and
`be`, the cubic damper on the relative rotation rate of the aileron hinge.
From a small disturbance the linear plant's flutter grows, and the damper
stops it."""),
    ("code", """\
truth = {**ase.true_parameters, "be": 0.5}
print(ase.lft.state_names[:5], "...", len(ase.lft.state_names), "states")
print({k: round(v, 1) for k, v in truth.items()})
t = np.linspace(0.0, 2.0, 2001)
x0 = np.zeros(ase.lft.n_states)
x0[ase.lft.state_names.index("xid3")] = 0.3
lco = lftid.simulate(ase.lft, truth, x0, t, np.zeros((t.size, 1)))
late = t > 1.5
print(f"pitch-rate amplitude after 1.5 s: {np.abs(lco.y[late, 0]).max():.4f} rad/s")
plt.plot(t, lco.y[:, 0], lw=0.6)
plt.xlabel("t [s]")
plt.ylabel("tip pitch rate [rad/s]")
plt.show()"""),
    ("md", """\
## Identification from an actuator step

0.5 s of the response to a 0.1 rad actuator step at 200 Hz, with 1 % sensor
noise; guesses 20 % off the stiffness terms and twice the damper. Of the
three, `th2` moves the output least (relative to its size too): it will
have the largest relative error. The plain procedure diverges from these
guesses on this unstable plant; the default strategy (`aids="auto"`) then
continues over growing windows of the record, and converges."""),
    ("code", """\
t = np.linspace(0.0, 0.5, 101)
u = np.full((t.size, 1), 0.1)
step = lftid.simulate(ase.lft, truth, None, t, u)
noise = 0.01 * np.abs(step.y).max() * np.random.default_rng(0).standard_normal(step.y.shape)
data = lftid.Record(t, u, step.y + noise, inputs=["uac"], outputs=["tip_pitch_rate"])
guess = {"th1": 1.2 * truth["th1"], "th2": 1.2 * truth["th2"], "be": 1.0}
print(lftid.sensitivity(ase.lft, data, guess, estimate_x0="none"))"""),
    ("code", """\
res = lftid.estimate(ase.lft, data, guess, method="kogan")
for a in res.attempts:
    print(f"{a.name:6s} {a.status:9s} {a.n_steps:3d} steps  ({a.aids})")
for name, value in res.params.items():
    se = res.standard_errors[name]
    print(f"{name:4s} {value:12.5g} ± {se:8.2g}   (true {truth[name]:.5g})")"""),
    ("code", """\
plt.plot(t, data.y[:, 0], "k.", ms=3, label="measured")
plt.plot(t, res.fitted[0][:, 0], "r-", lw=1, label="identified model")
plt.xlabel("t [s]")
plt.ylabel("tip pitch rate [rad/s]")
plt.legend()
plt.show()"""),
]

NOTEBOOKS = {
    "own_model_from_csv.ipynb": OWN_MODEL,
    "hfb320_flight_data.ipynb": HFB320,
    "ase_flutter_identification.ipynb": ASE,
}

KERNEL = {"name": "python3", "display_name": "Python 3", "language": "python"}


def notebook(cells: list[tuple[str, str]]) -> nbformat.NotebookNode:
    """The notebook of ``cells`` ((kind, source) pairs), without outputs."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = KERNEL
    nb.metadata["language_info"] = {"name": "python"}
    make = {"md": nbformat.v4.new_markdown_cell, "code": nbformat.v4.new_code_cell}
    nb.cells = [make[kind](source) for kind, source in cells]
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{i}"  # stable ids: the stored files change only where the cells do
    return nb


def execute(nb: nbformat.NotebookNode, cwd: str | Path, timeout: int = 120) -> None:
    """Run ``nb`` in place, in the folder ``cwd`` (nbclient and an ipykernel "python3")."""
    NotebookClient(nb, timeout=timeout, kernel_name="python3", record_timing=False,
                   resources={"metadata": {"path": str(cwd)}}).execute()


def main(names: list[str]) -> None:
    for name in names or list(NOTEBOOKS):
        nb = notebook(NOTEBOOKS[name])
        with tempfile.TemporaryDirectory() as tmp:
            execute(nb, tmp)
        nbformat.write(nb, HERE / name)
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main(sys.argv[1:])
