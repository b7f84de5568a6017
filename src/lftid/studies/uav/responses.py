"""Stage 1, responses (the paper's Figs. 4-6): linear damping, the nonlinear plant's
limit cycle and its amplitude against ``be`` beside the harmonic balance.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from lftid.cases.generic_uav import GenericUAV, generic_uav
from lftid.simulate import simulate

from . import figures
from .data import _hinge_rotation, _step_record
from .paper import PAPER_BE_UNIT
from .report import _md_table
from .settings import LCO_INTEGRATOR
from .state import _Study


def _amplitude(t: np.ndarray, y: np.ndarray) -> float:
    """Half the peak-to-peak of ``y`` about a quadratic trend (the slow mean drifts)."""
    if y.size < 4:
        return float("nan")
    trend = np.polyval(np.polyfit(t - t[0], y, 2), t - t[0])
    r = y - trend
    return 0.5 * float(np.max(r) - np.min(r))


def _frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Dominant frequency from the upward zero crossings of ``y - mean`` [Hz]."""
    z = y - y.mean()
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    if up.size < 2:
        return float("nan")
    tc = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    return float((tc.size - 1) / (tc[-1] - tc[0]))


def _flutter_growth(uav_lin: GenericUAV, be: float) -> tuple[float, float]:
    """Largest real part [1/s] and its frequency [Hz] of the plant with ``q = be p``."""
    a = uav_lin.ase
    ev = np.linalg.eigvals(a.A + be * (a.B2 @ a.C2))
    # The rigid modes sit at zero; the flutter question is about the oscillatory roots.
    osc = ev[np.abs(ev.imag) > 2 * np.pi * 1.0]
    i = int(np.argmax(osc.real))
    return float(osc[i].real), float(abs(osc[i].imag) / (2 * np.pi))


def _critical_linear_damping(uav_lin: GenericUAV) -> float:
    """The linear damping coefficient that just stabilizes the plant [N m s] (bisection)."""
    lo, hi = 0.0, 1e-3
    if _flutter_growth(uav_lin, 0.0)[0] <= 0:
        return 0.0
    while _flutter_growth(uav_lin, hi)[0] > 0 and hi < 1e6:
        lo, hi = hi, 10 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _flutter_growth(uav_lin, mid)[0] > 0 else (lo, mid)
    return hi


def _early_amplitude(t: np.ndarray, y: np.ndarray, window: float = 0.05) -> float:
    """Largest ``abs(y)`` over the first ``window`` seconds: the start of a response."""
    return float(np.max(np.abs(y[t <= window + 1e-12])))


def _responses(st: _Study) -> None:
    """Stage 1: the linear dampers (Fig. 4), the nonlinear plant (Figs. 5-6), the cycle vs be."""
    md = ["## 1. Responses (the paper's Figs. 4-6)", ""]
    res: dict[str, Any] = {}
    res["linear"] = _linear_responses(st, md)
    be_c = res["linear"]["critical_be"]
    early = [r["early_max_abs_q"] for r in res["linear"]["runs"]]
    t, sims, res["nonlinear"] = _nonlinear_response(st, max(early), md)
    res["lco"] = _lco_table(st, t, sims, be_c, md)
    st.results["responses"] = res
    st.md += md


def _linear_responses(st: _Study, md: list[str]) -> dict[str, Any]:
    """Fig. 4: linear damping ``q = be p``, several be around the one that stabilizes."""
    s = st.settings
    lin = generic_uav(damping="linear")
    be_c = _critical_linear_damping(lin)
    values = [0.0] + [float(f"{f * be_c:.2g}") for f in (0.5, 2.0, 8.0)]
    t = np.linspace(0.0, s.response_duration, round(s.response_duration * 2000) + 1)
    rows, curves = [], []
    for be in values:
        sim = simulate(lin.lft, dict(lin.true_parameters, be=be), None, _step_record(t))
        sigma, f = _flutter_growth(lin, be)
        curves.append((sim.y[:, 0], f"be = {be:g} N m s (growth {sigma:+.3g} 1/s)"))
        rows.append({"be": be, "growth": sigma, "frequency_hz": f,
                     "max_abs_q": float(np.nanmax(np.abs(sim.y[:, 0]))),
                     "early_max_abs_q": _early_amplitude(t, sim.y[:, 0])})
    name = st.figure(figures.linear_damping(t, curves), "fig4_linear_damping.png")
    early = [r["early_max_abs_q"] for r in rows]
    rising = all(b > a for a, b in itertools.pairwise(early))
    stabilizes = rows[0]["growth"] > 0 and rows[-1]["growth"] < 0
    fig4 = {"stabilizes": "holds" if stabilizes else "does not hold",
            "early_amplitude_rises": "holds" if rising else (
                "does not hold" if all(b < a for a, b in itertools.pairwise(early))
                else "partly")}
    md += [f"Linear damping `q = be p`: the plant is stable for be above {be_c:.3g} N m s "
           "(largest real part of the oscillatory eigenvalues crosses zero).", "",
           _md_table(["be [N m s]", "growth rate [1/s]", "frequency [Hz]",
                      "max abs(q) [rad/s]", "max abs(q), 0-0.05 s [rad/s]"],
                     [[f"{r['be']:g}", f"{r['growth']:+.4g}", f"{r['frequency_hz']:.4g}",
                       f"{r['max_abs_q']:.4g}", f"{r['early_max_abs_q']:.4g}"]
                      for r in rows]), "", f"![Fig. 4]({name})", "",
           f"Verdict on the paper's Fig. 4: \"increase of the damping coefficient stabilizes "
           f"the system\": **{fig4['stabilizes']}**; \"the rise of the be value increases "
           f"the oscillation amplitude at the beginning of the response\" (largest pitch rate "
           f"in the first 0.05 s, {', '.join(f'{v:.3g}' for v in early)} rad/s for the be "
           f"above): **{fig4['early_amplitude_rises']}**.", ""]
    return {"critical_be": be_c, "runs": rows, "verdict": fig4}


def _nonlinear_response(st: _Study, early_linear: float, md: list[str]
                        ) -> tuple[np.ndarray, dict[float, Any], dict[str, Any]]:
    """Figs. 5-6: the nonlinear plant from rest settles into a limit cycle.

    Returns the time grid, the simulations at each ``lco_be_factors`` and
    the results at the true ``be``; ``early_linear`` is the largest early
    pitch rate of the linear dampers [rad/s].
    """
    s = st.settings
    t = np.linspace(0.0, s.lco_duration, round(s.lco_duration * 2000) + 1)
    sims = {}
    for f_be in s.lco_be_factors:
        # RK4 on the 0.5 ms output grid: over 3 s it gives DOP853's cycle
        # amplitude to 2e-7 relative (tests/studies/test_uav_study_full.py)
        # in an eighth of the time
        sims[f_be] = simulate(st.uav.lft, dict(st.truth, be=f_be * st.truth["be"]), None,
                              _step_record(t), integrator=LCO_INTEGRATOR)
    sim = next(v for k, v in sims.items() if math.isclose(k, 1.0))
    rot, rot_label = _hinge_rotation(st.uav, sim)
    quarter = t >= 0.75 * t[-1]
    half = (t >= 0.5 * t[-1]) & ~quarter
    a_late, a_mid = _amplitude(t[quarter], rot[quarter]), _amplitude(t[half], rot[half])
    q_late, q_mid = (_amplitude(t[quarter], sim.y[quarter, 0]),
                     _amplitude(t[half], sim.y[half, 0]))
    freq = _lco_frequency(t[quarter], rot[quarter])
    zoom = t >= t[-1] - min(0.2, 0.25 * t[-1])
    names = []
    for fname, y, ylabel, what, colour in (
            ("fig5_pitch_rate.png", sim.y[:, 0], "pitch rate q [rad/s]", "pitch rate", "C0"),
            ("fig6_aileron_rotation.png", rot, "rotation [rad]",
             rot_label.split(" [")[0], "C1")):
        title = f"Nonlinear plant (q = be p^3, be = {st.truth['be']:g} N m s^3): {what}"
        names.append(st.figure(figures.limit_cycle(t, y, zoom, ylabel, title, colour), fname))
    early_nl = _early_amplitude(t, sim.y[:, 0])
    larger = early_nl > early_linear
    res = {"duration": float(t[-1]), "rotation": rot_label,
           "rotation_amplitude_third_quarter": a_mid,
           "rotation_amplitude_last_quarter": a_late,
           "pitch_rate_amplitude_third_quarter": q_mid,
           "pitch_rate_amplitude_last_quarter": q_late, "frequency_hz": freq,
           "early_max_abs_q": early_nl,
           "early_larger_than_linear": "holds" if larger else "does not hold"}
    ratio = a_late / a_mid if a_mid else float("nan")
    md += [f"Nonlinear plant, {t[-1]:g} s from rest: about a slowly drifting mean, the "
           f"aileron rotation oscillates at {freq:.4g} Hz with amplitude {a_mid:.3g} rad in "
           f"the third quarter of the record and {a_late:.3g} rad in the last (ratio "
           f"{ratio:.3f}; the pitch rate: {q_mid:.3g} and {q_late:.3g} rad/s). A ratio near 1 "
           "with the linear plant unstable: a limit cycle.", "", f"![Fig. 5]({names[0]})", "",
           f"![Fig. 6]({names[1]})", "",
           f"Verdict on the paper's Figs. 5-6: a stable limit cycle: **"
           f"{'holds' if 0.8 <= ratio <= 1.25 else 'does not hold'}** (amplitude ratio "
           f"{ratio:.3f}); \"greater amplitude of the pitch-rate oscillations at the beginning "
           "of the response than the linear system\": **"
           f"{res['early_larger_than_linear']}** (largest pitch rate in the first "
           f"0.05 s {early_nl:.3g} rad/s against at most "
           f"{early_linear:.3g} rad/s for the linear dampers of Fig. 4).", ""]
    return t, sims, res


def _lco_frequency(t: np.ndarray, rot: np.ndarray) -> float:
    """Frequency of the cycle [Hz], the rotation's quadratic drift removed."""
    return _frequency(t, rot - np.polyval(np.polyfit(t, rot, 2), t))


def _lco_table(st: _Study, t: np.ndarray, sims: Mapping[float, Any], be_c: float,
               md: list[str]) -> dict[str, Any]:
    """Limit-cycle amplitude and frequency against be, beside the harmonic balance.

    One-harmonic balance of the cubic damper: with ``p = P sin(w t)`` the
    damper's fundamental is ``(3/4) be P^2 p``, an equivalent linear damper;
    the cycle settles where that equals the critical linear damping ``be_c``,
    so ``P = sqrt(4 be_c / (3 be))`` and the rotation amplitude is ``P / w``:
    amplitude proportional to ``be^-1/2``.
    """
    late = t >= 0.75 * t[-1]
    rows = []
    for f_be, sim in sims.items():
        be = f_be * st.truth["be"]
        rot, _ = _hinge_rotation(st.uav, sim)
        freq = _lco_frequency(t[late], rot[late])
        amp = _amplitude(t[late], rot[late])
        p_amp = _amplitude(t[late], np.asarray(sim.p)[late, 0])
        pred = math.sqrt(4.0 * be_c / (3.0 * be)) / (2 * math.pi * freq) if freq > 0 else \
            float("nan")
        rows.append({"be": be, "be_paper_units": be * PAPER_BE_UNIT, "frequency_hz": freq,
                     "rotation_amplitude": amp, "rotation_amplitude_harmonic_balance": pred,
                     "hinge_rate_amplitude": p_amp,
                     "pitch_rate_amplitude": _amplitude(t[late], sim.y[late, 0])})
    bes = np.array([r["be"] for r in rows])
    amps = np.array([r["rotation_amplitude"] for r in rows])
    ok = np.isfinite(amps) & (amps > 0)
    slope = float(np.polyfit(np.log(bes[ok]), np.log(amps[ok]), 1)[0]) if ok.sum() >= 2 \
        else float("nan")
    md += [f"The limit cycle at {st.uav.V:g} m/s against be (last quarter of {t[-1]:g} s from "
           "rest; harmonic balance: the one-harmonic prediction sqrt(4 be_c / 3 be) / w from "
           f"the critical linear damping be_c = {be_c:.3g} N m s):", "",
           _md_table(["be [N mm s^3]", "frequency [Hz]", "rotation amplitude [deg]",
                      "harmonic balance [deg]", "hinge rate amplitude [rad/s]",
                      "pitch-rate amplitude [rad/s]"],
                     [[f"{r['be_paper_units']:g}", f"{r['frequency_hz']:.4g}",
                       f"{np.degrees(r['rotation_amplitude']):.3g}",
                       f"{np.degrees(r['rotation_amplitude_harmonic_balance']):.3g}",
                       f"{r['hinge_rate_amplitude']:.3g}", f"{r['pitch_rate_amplitude']:.3g}"]
                      for r in rows]), "",
           f"Amplitude against be: slope of log amplitude on log be {slope:.3f} (harmonic "
           "balance: -0.5). The paper shows the cycle at one be only.", ""]
    return {"rows": rows, "log_slope": slope, "critical_linear_be": be_c}
