"""Stage 2, the data (the paper's Figs. 7-8): the 0-0.05 s record the study identifies from."""

from __future__ import annotations

from typing import Any

import numpy as np

from lftid.cases.generic_uav import GenericUAV, uav_paper_data, uav_step
from lftid.record import Record

from . import figures
from .paper import PAPER_MEAN_SQUARE
from .state import _Study


def _step_record(t: np.ndarray) -> Record:
    """The actuator step of 0.1 rad on the time grid ``t`` [s] (input ``uac``)."""
    return uav_step(t)


def _hinge_rotation(uav: GenericUAV, sim: Any) -> tuple[np.ndarray, str]:
    """The aileron rotation relative to the wing [rad] along a simulation."""
    return np.asarray(uav.hinge_rotation(sim.x)), "aileron rotation relative to the wing [rad]"


def _data(st: _Study) -> None:
    """Stage 2: the record, 101 samples of 0-0.05 s from ``x0 = 0.02 x(0.01)``; Figs. 7-8."""
    m = st.uav.lft
    st.x0_true, sim = uav_paper_data(st.uav)
    t = sim.t
    st.record = sim.to_record()
    ms = float(np.mean(sim.y[:, 0] ** 2))
    rot, _ = _hinge_rotation(st.uav, sim)
    dc0 = float(st.x0_true[m.state_names.index("dc")])
    n7 = st.figure(figures.data_pitch_rate(t, sim.y[:, 0]), "fig7_data.png")
    n8 = st.figure(figures.data_aileron(t, rot), "fig8_data_aileron.png")
    st.results["data"] = {"n_samples": int(t.size), "duration": 0.05, "mean_square": ms,
                          "paper_mean_square": PAPER_MEAN_SQUARE, "x0": st.x0_true.tolist(),
                          "actuator_deflection_at_t0_deg": float(np.degrees(dc0))}
    st.md += ["## 2. Data (the paper's Figs. 7-8)", "",
              f"Pitch rate, 0-0.05 s, 101 samples, from x0 = 0.02 x(0.01). Mean square of the "
              f"output: **{ms:.5g} s^-2** (the paper: {PAPER_MEAN_SQUARE:.5g} s^-2; ratio "
              f"{PAPER_MEAN_SQUARE / ms if ms else float('nan'):.3g}). Initial actuator "
              f"deflection {np.degrees(dc0):.3g} deg (the paper: about 0.12 deg).", "",
              f"![Fig. 7]({n7})", "", f"![Fig. 8]({n8})", ""]
    st.say(f"\nData: mean square of the pitch rate {ms:.5g} s^-2 "
           f"(paper {PAPER_MEAN_SQUARE:.5g})")
