"""Write ``docs/generic_uav.md`` and its figures in ``docs/generic_uav/``.

Everything in the page is computed here from :mod:`lftid.cases.generic_uav`:
the structure's tables and sketches, the mode table beside the paper's
Table 1, the flutter analysis (p-k on the exact strip theory and the
eigenvalues of the 38-state model), the error of the rational
approximation, the hinge damper's lock number and step responses, and a
simulation of the limit cycle. Run from the repository root::

    python docs/make_generic_uav_doc.py

It takes about half a minute.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import time
from dataclasses import fields, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lftid import simulate
from lftid.cases.generic_uav import (
    PAPER_MODE_NAMES,
    UAV_BE_TRUE,
    UAV_FLUTTER_MODES,
    UAV_MODE_FREQUENCIES_HZ,
    UAV_RFA_LAGS,
    UAVDesign,
    generic_uav,
    uav_aerodynamics,
    uav_flutter,
    uav_hinge_lock,
    uav_mass_properties,
    uav_mode_table,
    uav_modes,
    uav_rfa,
    uav_strip_theory,
    uav_structure,
)

# The paper's numbers (MATH.md section 7), for the comparison table; f8, f9
# are implied by its th1, th2 (sqrt(-th) / 2 pi, aerodynamic stiffness at
# 45 m/s included).
PAPER = {"V_F": 39.8, "f_F": 37.6, "th1": -3.4548e4, "th2": -5.4927e4}
PAPER["f8"] = float(np.sqrt(-PAPER["th1"]) / (2 * np.pi))
PAPER["f9"] = float(np.sqrt(-PAPER["th2"]) / (2 * np.pi))
# The paper's grid of be guesses (Table 4) in its own units [N mm s^3].
PAPER_BE_GRID = (5.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0)

DPI = 90


def _save(fig, path: Path) -> str:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path.name


# ------------------------------------------------------------------- figures --
def structure_sketch(s, out: Path) -> str:
    """Top view of the half aircraft: nodes, beams, surfaces, masses."""
    d = s.design
    fig, ax = plt.subplots(figsize=(7.5, 6.0))
    xs = np.array(d.fuselage_stations)
    ax.plot(np.zeros_like(xs), xs, "-", color="0.3", lw=3, label="fuselage beam")
    # Wing planform, aileron, tail, elevator.
    le, te = d.wing_le_x, d.wing_le_x + d.chord
    ax.fill([0, d.semispan, d.semispan, 0], [le, le, te, te], color="tab:blue", alpha=0.12,
            label="wing (strips)")
    y1, y2 = d.aileron_span
    xh = d.wing_le_x + d.aileron_hinge * d.chord
    ax.fill([y1, y2, y2, y1], [xh, xh, te, te], color="tab:red", alpha=0.35, label="aileron")
    tle, tte = d.tail_le_x, d.tail_le_x + d.tail_chord
    ax.fill([0, d.tail_semispan, d.tail_semispan, 0], [tle, tle, tte, tte], color="tab:green",
            alpha=0.15, label="horizontal tail")
    xe = d.tail_le_x + d.elevator_hinge * d.tail_chord
    ax.fill([0, d.tail_semispan, d.tail_semispan, 0], [xe, xe, tte, tte], color="tab:green",
            alpha=0.35, label="elevator")
    nodes = s.nodes
    for group, names, style in (
        ("wing", s.wing_nodes, "o-"), ("tail", s.tail_nodes, "o-"),
    ):
        pts = np.array([nodes[n] for n in names])
        ax.plot(pts[:, 1], pts[:, 0], style, ms=3, color="tab:blue" if group == "wing"
                else "tab:green", lw=1.5)
    for names, col in ((s.aileron_nodes, "tab:red"), (s.elevator_nodes, "tab:green")):
        pts = np.array([nodes[n] for n in names])
        ax.plot(pts[:, 1], pts[:, 0], "s", ms=3, color=col)
    ax.plot(np.zeros(len(xs)), xs, "o", ms=3, color="0.3")
    for name, x, m in d.fuselage_masses:
        ax.plot([0], [x], "o", ms=4 + 0.5 * m, mfc="none", mec="k")
        ax.annotate(f"{name} {m:g} kg", (0.05, x), xytext=(0.25, x), fontsize=7,
                    va="center")
    ax.plot([d.semispan], [d.wing_x], "D", ms=7, mfc="none", mec="k")
    ax.annotate(f"tip pod {d.tip_pod_mass:g} kg", (d.semispan, d.wing_x),
                xytext=(d.semispan - 0.9, d.wing_x - 0.35), fontsize=7,
                arrowprops={"arrowstyle": "-", "lw": 0.5})
    a_node = s.actuator_hinge[0]
    ax.plot([nodes[a_node][1]], [nodes[a_node][0]], "*", ms=12, color="k",
            label="actuator spring + damper")
    sx = nodes[s.sensor_node]
    ax.plot([sx[1]], [sx[0]], "^", ms=9, color="tab:purple", label="pitch-rate sensor")
    mass, x_cg = s.mass_properties()
    ax.plot([0], [x_cg], "P", ms=10, color="tab:orange", label=f"CG (x = {x_cg:.3f} m)")
    ax.axvline(d.wing_break, color="0.6", lw=0.8, ls=":")
    ax.text(d.wing_break + 0.03, 0.2, "inner | outer panel", fontsize=7, color="0.4")
    ax.set_xlim(-0.3, d.semispan + 0.3)
    ax.set_ylim(xs[-1] + 0.2, xs[0] - 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("y [m] (span, right wing)")
    ax.set_ylabel("x [m] (aft from the nose)")
    ax.set_title(f"Half UAV beam-stick model, {mass:.1f} kg (symmetry plane y = 0)")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return _save(fig, out / "structure.png")


def side_view(s, mp, out: Path) -> str:
    """Side view (x-z) of the half aircraft: the high wing on its rigid link."""
    d = s.design
    nodes = s.nodes
    fig, ax = plt.subplots(figsize=(7.5, 3.3))
    xs = np.array(d.fuselage_stations)
    ax.plot(xs, np.zeros_like(xs), "o-", color="0.3", lw=3, ms=3, label="fuselage beam")
    zw = d.wing_height
    f_root = next(n for n in s.fuselage_nodes if abs(nodes[n][0] - d.wing_x) < 1e-9)
    ax.plot([d.wing_x, d.wing_x], [0.0, zw], "k-", lw=2.5,
            label=f"rigid link `{f_root}`-`{s.wing_nodes[0]}`")
    le, te = d.wing_le_x, d.wing_le_x + d.chord
    ax.fill([le, te, te, le], [zw - 0.02, zw - 0.005, zw + 0.005, zw + 0.02], color="tab:blue",
            alpha=0.35, label=f"wing section, elastic axis at z = {zw:g} m")
    ax.plot([d.wing_x], [zw], "o", color="tab:blue", ms=5)
    xh = d.wing_le_x + d.aileron_hinge * d.chord
    ax.plot([xh, te], [zw, zw], "-", color="tab:red", lw=3, label="aileron (hinge to TE)")
    tle, tte = d.tail_le_x, d.tail_le_x + d.tail_chord
    ax.plot([tle, tte], [0.0, 0.0], "-", color="tab:green", lw=4, alpha=0.6,
            label="horizontal tail")
    sx = nodes[s.sensor_node]
    ax.plot([sx[0]], [sx[2]], "^", ms=9, color="tab:purple", label="pitch-rate sensor")
    ax.plot([mp["x_cg"]], [mp["z_cg"]], "P", ms=10, color="tab:orange",
            label=f"CG (x = {mp['x_cg']:.3f}, z = {mp['z_cg']:.3f} m)")
    ax.set_xlim(xs[0] - 0.1, xs[-1] + 0.1)
    ax.set_ylim(-0.2, zw + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (aft from the nose)")
    ax.set_ylabel("z [m] (up)")
    ax.set_title("Side view: the wing sits on a rigid link above the fuselage beam", fontsize=9)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.45), ncol=3)
    fig.tight_layout()
    return _save(fig, out / "side_view.png")


def mode_shapes(s, modal, table, out: Path) -> str:
    """Spanwise bending, twist and the aileron rotation of the two flutter modes."""
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.2), sharey=False)
    y = s.wing_stations
    pts = modal.points
    for ax, j in zip(axes, UAV_FLUTTER_MODES, strict=True):
        uz = np.array([pts[f"{n}.uz"][0][j] for n in s.wing_nodes])
        ry = np.array([pts[f"{n}.ry"][0][j] for n in s.wing_nodes])
        ail = pts["aileron"][0][j]
        ax.plot(y, uz, "o-", ms=3, label="bending uz [m]")
        ax.plot(y, 0.1 * ry, "s-", ms=3, label="twist ry / 10 [rad]")
        y1, y2 = s.design.aileron_span
        ax.plot([y1, y2], [0.01 * ail] * 2, "r-", lw=3, label="aileron rotation / 100 [rad]")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_title(f"mode {j + 1}: {table[j]['frequency']:.1f} Hz", fontsize=9)
        ax.set_xlabel("y [m]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("mass-normalised shape")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out / "mode_shapes.png")


def vg_plot(pk, ss, out: Path) -> str:
    """V-g and V-f: p-k branches (lines) and state-space eigenvalues (dots)."""
    fig, (ax_g, ax_f) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    Vs = ss.speeds
    for j in range(ss.damping.shape[1]):
        f = ss.frequency[:, j]
        if np.nanmax(f) < 1.0:
            continue  # the short-period pair, off the elastic scale
        ax_g.plot(Vs, ss.damping[:, j], ".", ms=2.0, color="0.45", zorder=1)
        ax_f.plot(Vs, f, ".", ms=2.0, color="0.45", zorder=1)
    V = pk.speeds
    colors = plt.get_cmap("tab20")(np.linspace(0, 1, pk.damping.shape[1]))
    for j in range(pk.damping.shape[1]):
        mode = j + 3
        hot = mode - 1 in UAV_FLUTTER_MODES
        kw = {"lw": 2.4 if hot else 1.1, "color": colors[j], "zorder": 3 if hot else 2}
        ax_g.plot(V, pk.damping[:, j], label=f"mode {mode}", **kw)
        ax_f.plot(V, pk.frequency[:, j], **kw)
    ax_g.plot([], [], ".", color="0.45", label="state space (RFA)")
    ax_g.axhline(0, color="k", lw=0.8)
    ax_g.axvline(45.0, color="tab:red", lw=0.8, ls="--")
    ax_g.text(45.5, -0.2, "model at 45 m/s", color="tab:red", fontsize=8)
    ax_g.plot([pk.flutter_speed], [0], "ko", mfc="none", ms=9)
    ax_g.set_ylim(-0.6, 0.15)
    ax_g.set_ylabel("damping g = 2 Re(p)/|p|")
    ax_g.set_title(f"p-k (lines): V_F = {pk.flutter_speed:.2f} m/s, f_F = "
                   f"{pk.flutter_frequency:.2f} Hz; state space: V_F = {ss.flutter_speed:.2f}"
                   f" m/s, f_F = {ss.flutter_frequency:.2f} Hz", fontsize=9)
    ax_g.legend(fontsize=6.5, loc="lower left", ncol=3)
    ax_f.set_ylim(0, 85)
    ax_f.set_ylabel("frequency [Hz]")
    ax_f.set_xlabel("airspeed V [m/s] (sea level, Mach 0)")
    for ax in (ax_g, ax_f):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, out / "vg.png")


def rfa_error_plot(rfa, out: Path) -> str:
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    im = ax.imshow(100 * rfa.error, cmap="viridis")
    ax.set_xticks(range(15), [str(i) for i in range(1, 15)] + ["c"], fontsize=7)
    ax.set_yticks(range(14), [str(i) for i in range(1, 15)], fontsize=7)
    ax.set_xlabel("column: mode (c: aileron control mode)")
    ax.set_ylabel("row: mode")
    ax.set_title("RFA error per element, % of max |Q|", fontsize=10)
    fig.colorbar(im, ax=ax, shrink=0.85)
    fig.tight_layout()
    return _save(fig, out / "rfa_error.png")


def rfa_fit_plot(tab, rfa, st, out: Path) -> str:
    """Exact strip theory against the approximation for the flutter modes' elements."""
    k = np.linspace(1e-4, 3.6, 300)
    Qex = st(k)[:, :14, :]
    Qfit = rfa.evaluate(k)
    i, j = UAV_FLUTTER_MODES
    picks = [(i, i), (j, j), (i, j), (j, 14)]
    fig, axes = plt.subplots(2, 2, figsize=(8.0, 5.5))
    for ax, (r, c) in zip(axes.ravel(), picks, strict=True):
        ax.plot(k, Qex[:, r, c].real, "-", color="tab:blue", label="Re exact")
        ax.plot(k, Qex[:, r, c].imag, "-", color="tab:orange", label="Im exact")
        ax.plot(k, Qfit[:, r, c].real, "--", color="k", lw=1, label="RFA")
        ax.plot(k, Qfit[:, r, c].imag, "--", color="k", lw=1)
        ax.plot(tab.k, tab.Qh[:, r, c].real, "o", ms=3, color="tab:blue")
        ax.plot(tab.k, tab.Qh[:, r, c].imag, "o", ms=3, color="tab:orange")
        cl = "c" if c == 14 else str(c + 1)
        ax.set_title(f"Q[{r + 1}, {cl}]", fontsize=9)
        ax.set_xlabel("k")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out / "rfa_fit.png")


def lco_plot(uav, sim_nl, sim_lin, t, out: Path) -> str:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 5.0), sharex=True)
    a1.plot(t, sim_lin.y[:, 0], color="0.6", lw=0.6, label="linear plant (no damper)")
    a1.plot(t, sim_nl.y[:, 0], color="tab:blue", lw=0.6,
            label=f"cubic damper, be = {uav.true_parameters['be']:g} N m s^3")
    a1.set_ylabel("pitch rate q [rad/s]")
    a1.set_ylim(-4 * np.abs(sim_nl.y[:, 0]).max(), 4 * np.abs(sim_nl.y[:, 0]).max())
    a1.legend(fontsize=7, loc="upper left")
    a2.plot(t, np.degrees(uav.hinge_rotation(sim_nl.x)), color="tab:red", lw=0.6)
    a2.set_ylabel("aileron rotation [deg]")
    a2.set_xlabel("t [s]")
    a1.set_title("45 m/s, from xi9' = 1e-3: the instability levels off in a limit cycle",
                 fontsize=9)
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, out / "lco.png")


# ---------------------------------------------------------------------- page --
def _md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def _design_table(d: UAVDesign) -> str:
    units = {
        "EI": "N m^2", "GJ": "N m^2", "EA": "N", "mass_per_length": "kg/m", "offset": "m",
        "stiffness": "N m/rad", "radius": "m", "mass": "kg", "inertia": "kg m^2",
    }
    rows = []
    for f in fields(d):
        v = getattr(d, f.name)
        if f.name in ("fuselage_masses", "fuselage_stations"):
            continue
        unit = next((u for key, u in units.items() if key in f.name), "")
        if f.name in ("wing_le_x", "semispan", "chord", "wing_break", "tail_le_x", "tail_chord",
                      "tail_semispan", "aileron_span", "wing_height"):
            unit = "m"
        if f.name in ("wing_elastic_axis", "aileron_hinge", "tail_elastic_axis",
                      "elevator_hinge"):
            unit = "chord fraction"
        rows.append([f"`{f.name}`", f"{v:g}" if isinstance(v, float) else str(v), unit])
    return _md_table(["field", "value", "unit"], rows)


def _onset_kind(f: float) -> str:
    """Name of an instability by its frequency [Hz]."""
    if f > 30.0:
        return "the control-surface flutter"
    if f < 2.0:
        return "the short period: rigid heave and pitch"
    return "an elastic mode"


def _linear_damper_threshold(lin) -> float:
    """Smallest linear hinge damping [N m s] that stabilises the 45 m/s plant (bisection)."""
    a = lin.ase

    def growth(be: float) -> float:
        ev = np.linalg.eigvals(a.A + be * a.B2 @ a.C2)
        return float(ev[np.abs(ev) > 1e-3].real.max())  # not the heave root (0)

    lo, hi = 1e-4, 1.0
    if growth(lo) <= 0 or growth(hi) >= 0:
        return float("nan")
    for _ in range(40):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if growth(mid) > 0 else (lo, mid)
    return hi


def _step_responses(uav, lin, bes) -> list[tuple[float | None, float, float]]:
    """Peak hinge rate [rad/s] and mean-square pitch rate [s^-2] of a 0.1 rad step from rest.

    0 to 0.05 s (the paper's data window); ``None``: the linear plant without a damper.
    """
    t = np.linspace(0.0, 0.05, 1001)
    u = np.full((t.size, 1), 0.1)
    out = []
    for be in bes:
        if be is None:
            sim = simulate(lin.lft, lin.true_parameters, None, t, u)
        else:
            sim = simulate(uav.lft, dict(uav.true_parameters, be=be), None, t, u)
        rate = np.gradient(uav.hinge_rotation(sim.x), t)
        y = sim.y[::10, 0]  # the 101 samples of the data
        out.append((be, float(np.abs(rate).max()), float(np.mean(y**2))))
    return out


#: The page's code example; its output is what it prints (and tests/test_docs.py runs it).
EXAMPLE = """\
from lftid.cases.generic_uav import generic_uav

uav = generic_uav()              # 45 m/s, rho = 1.225, the cubic hinge damper
print(uav.lft)
print({k: float(f"{v:.5g}") for k, v in uav.true_parameters.items()})  # A(22,8), A(23,9), be
print(f"lock number {uav.lock_number():.2f}")
"""


def _example_output() -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(EXAMPLE, {"__name__": "__main__"})
    return out.getvalue()


def main(out_dir: Path) -> None:
    t_start = time.perf_counter()
    fig_dir = out_dir / "generic_uav"
    fig_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    uav = generic_uav()
    t_build = time.perf_counter() - t0
    example_output = _example_output()
    s = uav_structure()
    d = s.design
    modal = uav.modal
    table = uav_mode_table()
    mp = uav_mass_properties()
    tab = uav_aerodynamics()
    rfa = uav_rfa()
    st = uav_strip_theory()
    V = np.arange(5.0, 80.0 + 1e-9, 0.5)
    pk = uav_flutter(V)
    ss = uav_flutter(V, method="state-space")
    # Every instability of the 38-state model up to 100 m/s (first crossing per branch).
    wide = uav_flutter(np.arange(5.0, 100.0 + 1e-9, 0.5), method="state-space")
    onsets = []
    for jb in range(wide.damping.shape[1]):
        g = wide.damping[:, jb]
        up = np.flatnonzero((g[1:] > 0) & (g[:-1] <= 0))
        if up.size:
            i0 = up[0]
            w = -g[i0] / (g[i0 + 1] - g[i0])  # linear interpolation to g = 0
            onsets.append((wide.speeds[i0] + w * (wide.speeds[i0 + 1] - wide.speeds[i0]),
                           wide.frequency[i0, jb]))
    onsets.sort()
    t = np.linspace(0.0, 10.0, 5001)
    u = np.zeros((t.size, 1))
    sim_nl = simulate(uav.lft, uav.true_parameters, {"xid9": 1e-3}, t, u, integrator="RK4",
                      refine=2)
    lin = generic_uav(nonlinear=False)
    sim_lin = simulate(lin.lft, lin.true_parameters, {"xid9": 1e-3}, t, u, integrator="RK4",
                       refine=2)
    last = t >= t[-1] - 1.0
    p_amp = float(np.abs(sim_nl.p[last, 0]).max())
    q_amp = float(np.abs(sim_nl.y[last, 0]).max())
    rot_amp = float(np.abs(uav.hinge_rotation(sim_nl.x[last])).max())
    f_lco = 0.5 * np.count_nonzero(np.diff(np.sign(sim_nl.p[last, 0])) != 0) / 1.0
    ev = uav.eigenvalues()
    unstable = ev[(ev.real > 1e-6) & (ev.imag > 0)]
    be_lin = _linear_damper_threshold(generic_uav(damping="linear"))
    # The paper's th1 with a softer actuator, and what it does to the flutter.
    soft = replace(d, actuator_stiffness=32.0)
    soft_th1 = generic_uav(nonlinear=False, design=soft).true_parameters["th1"]
    soft_pk = uav_flutter(V, design=soft)

    figs = {
        "structure": structure_sketch(s, fig_dir),
        "side": side_view(s, mp, fig_dir),
        "modes": mode_shapes(s, modal, table, fig_dir),
        "vg": vg_plot(pk, ss, fig_dir),
        "rfa_error": rfa_error_plot(rfa, fig_dir),
        "rfa_fit": rfa_fit_plot(tab, rfa, st, fig_dir),
        "lco": lco_plot(uav, sim_nl, sim_lin, t, fig_dir),
    }

    # Tables.
    node_rows = []
    for r in s.node_table():
        node_rows.append([f"`{r['node']}`", r["component"], f"{r['x']:.4g}", f"{r['y']:.4g}",
                          f"{r['z']:.4g}"])
    xs = d.fuselage_stations
    beam_rows = [
        ["fuselage, front", f"x {xs[0]:g} to {d.wing_x:g}", f"{d.fuselage_EI_front:.3g}", "-",
         "-", f"{d.fuselage_mass_per_length:g}", "-"],
        ["fuselage, rear", f"x {d.wing_x:g} to {xs[-1]:g}", f"{d.fuselage_EI_rear:.3g}", "-",
         "-", f"{d.fuselage_mass_per_length:g}", "-"],
        ["wing, inner panel", f"y 0 to {d.wing_break:g}", f"{d.inner_EI:.3g}",
         f"{d.inner_EI_chordwise:.3g}", f"{d.inner_GJ:.3g}", f"{d.inner_mass_per_length:g}",
         f"{d.inner_cg_offset:+g}"],
        ["wing, outer panel", f"y {d.wing_break:g} to {d.semispan:g}", f"{d.outer_EI:.3g}",
         f"{d.outer_EI_chordwise:.3g}", f"{d.outer_GJ:.3g}", f"{d.outer_mass_per_length:g}",
         f"{d.outer_cg_offset:+g}"],
        ["horizontal tail", f"y 0 to {d.tail_semispan:g}", f"{d.tail_EI:.3g}",
         f"{d.tail_EI_chordwise:.3g}", f"{d.tail_GJ:.3g}", f"{d.tail_mass_per_length:g}", "0"],
    ]
    y1, y2 = d.aileron_span
    mass_rows = [[name, f"x = {x:g}", f"{m:g}"] for name, x, m in d.fuselage_masses]
    mass_rows += [
        ["tip pod", f"wing tip (`{s.wing_nodes[-1]}`)", f"{d.tip_pod_mass:g}"],
        ["aileron", f"y {y1:g} to {y2:g}, {d.aileron_cg_offset:g} m aft of the hinge",
         f"{d.aileron_mass_per_length * (y2 - y1):g}"],
        ["elevator", f"whole tail span, {d.elevator_cg_offset:g} m aft of the hinge",
         f"{d.elevator_mass_per_length * d.tail_semispan:g}"],
    ]
    # Table 1: the paper's names beside ours, with the pitch at the sensor.
    sensor = f"{s.sensor_node}.ry"
    h_sensor = modal.points[sensor][0]
    flat = uav_modes(replace(d, wing_height=0.0))
    h_flat = flat.points[sensor][0]
    i, j = UAV_FLUTTER_MODES
    paper_f = {i + 1: PAPER["f8"], j + 1: PAPER["f9"]}
    f_now = np.array([r["frequency"] for r in table])
    if not np.allclose(f_now, UAV_MODE_FREQUENCIES_HZ, rtol=5e-3, atol=1e-6):
        raise RuntimeError(f"UAV_MODE_FREQUENCIES_HZ is stale: the modes are at {f_now}.")
    mode_rows = []
    for r, paper in zip(table, PAPER_MODE_NAMES, strict=True):
        m = r["mode"]
        shares = ", ".join(f"{k} {v:.2f}" for k, v in list(r["energy"].items())[:3])
        pf = f"{paper_f[m]:.1f}" if m in paper_f else "-"
        mode_rows.append([str(m), paper, pf, r["description"], f"{r['frequency']:.2f}",
                          f"{abs(h_sensor[m - 1]):.2e}", shares])
    fa = (3, 9)  # the fore-aft modes, 0-based
    elastic_median = float(np.median(np.abs(h_sensor[2:])))
    cmp_rows = [
        ["flutter speed V_F [m/s]", f"{PAPER['V_F']}", f"{pk.flutter_speed:.2f}",
         f"{ss.flutter_speed:.2f}"],
        ["flutter frequency f_F [Hz]", f"{PAPER['f_F']}", f"{pk.flutter_frequency:.2f}",
         f"{ss.flutter_frequency:.2f}"],
        [f"mode {i + 1} (aileron) [Hz]", f"{PAPER['f8']:.1f} (from th1)",
         f"{table[i]['frequency']:.2f}", ""],
        [f"mode {j + 1} (third wing bending) [Hz]", f"{PAPER['f9']:.1f} (from th2)",
         f"{table[j]['frequency']:.2f}", ""],
        [f"th1 = A({14 + i + 1},{i + 1}) at 45 m/s [1/s^2]", f"{PAPER['th1']:.5g}", "",
         f"{uav.true_parameters['th1']:.5g}"],
        [f"th2 = A({14 + j + 1},{j + 1}) at 45 m/s [1/s^2]", f"{PAPER['th2']:.5g}", "",
         f"{uav.true_parameters['th2']:.5g}"],
        ["be", "10.0 (printed N m s^3; read as N mm s^3)", "",
         f"{uav.true_parameters['be']:g} N m s^3 = {1e3 * uav.true_parameters['be']:g} N mm s^3"],
        ["lock number (0.1 rad step)", "-", "", f"{uav.lock_number():.2f}"],
    ]
    err = 100 * rfa.error
    worst = np.unravel_index(np.argmax(err), err.shape)
    wl = "c" if worst[1] == 14 else str(worst[1] + 1)
    err_rows = [[str(r + 1)] + [f"{e:.2f}" for e in err[r]] for r in range(14)]

    # The hinge damper: lock numbers and step responses.
    lock = uav_hinge_lock()
    lock_rows = []
    for be_mm, label in [(1e4, "paper's 10 read as N m s^3")] + [
            (b, "paper's grid") for b in PAPER_BE_GRID[:1]] + [
            (1e3 * UAV_BE_TRUE, "**shipped** (paper's 10 N mm s^3)")] + [
            (b, "paper's grid") for b in PAPER_BE_GRID[1:]]:
        be = 1e-3 * be_mm
        hl = uav_hinge_lock(be)
        lock_rows.append([f"{be_mm:g}", f"{be:g}", f"{be / UAV_BE_TRUE:g}",
                          f"{hl.damper_moment:.4g}", f"{hl.number:.3g}", label])
    steps = _step_responses(uav, lin, (None, 0.005, UAV_BE_TRUE, 0.05, 10.0))
    step_rows = [["none (linear plant)" if be is None else f"{be:g}",
                  f"{rate:.3g}", f"{ms:.3g}"] for be, rate, ms in steps]
    # The alternative reading: the paper's aileron is heavier and stiffer.
    k_heavy = 10.0 * lock.peak_rate**3 / (lock.number * abs(lock.u0))
    I_hinge = d.aileron_hinge_inertia()
    I_heavy = I_hinge * k_heavy / d.actuator_stiffness  # same spring frequency
    f_spring = np.sqrt(d.actuator_stiffness / I_hinge) / (2 * np.pi)
    c_ail = (1.0 - d.aileron_hinge) * d.chord
    span_ail = y2 - y1
    m_min = I_heavy / c_ail**2  # every kilogram at the trailing edge
    m_plate = 3.0 * I_heavy / c_ail**2  # a uniform plate hinged at its leading edge
    m_ail = d.aileron_mass_per_length * span_ail

    md = f"""# The generic UAV benchmark

*Generated by `docs/make_generic_uav_doc.py`; do not edit by hand.*

The paper's numerical example (MATH.md section 7) is the 38-state
aeroservoelastic model of a generic UAV whose NASTRAN and ZAERO data are not
public. `lftid.cases.generic_uav` rebuilds an open equivalent from a
documented beam-stick structure with `lftid.ase`, tuned to behave like the
paper's: its 14 modes in the order of the paper's Table 1, a
control-surface flutter between the aileron mode and the third
wing-bending mode near 40 m/s, the model taken at 45 m/s where the linear
plant is unstable, and a cubic hinge damper that turns the instability into
a limit cycle.

```python
{EXAMPLE}```

```text
{example_output}```

`uav.flutter()` is the p-k flutter analysis of the table below (a
`FlutterResult`; some seconds), `uav.lock_number()` the damper's lock
number, `uav.hinge_rotation(x)` the aileron's rotation in a simulation;
`generic_uav(damping="linear")` has `q = be p` instead of `be p^3`,
`generic_uav(nonlinear=False)` is the linear plant without the damper, and
`generic_uav(V=..., design=...)` another airspeed or design.

Building it takes {t_build:.1f} s here (modes, strip theory, rational
approximation with stored lag roots; cached after the first call).

## Comparison with the paper

{_md_table(["quantity", "paper", "ours: p-k, exact aerodynamics",
            "ours: 38-state model (RFA)"], cmp_rows)}

The frequencies and parameters are of the same size as the paper's, not
equal to them: our aircraft is a different (and much smaller) finite-element
model with strip theory instead of ZAERO's panel method. Strip theory has no
spanwise interference, so the aileron's lift acts only on its own strips
and the bending mode is damped by the whole wing: a control-surface flutter
as slow as the paper's needs the third bending mode concentrated on the
aileron's part of the span. That is why the wing has a stiff inner panel
(which carries the fuel), a light and flexible outer panel with a
leading-edge balance, and a tip pod. Our th1 and th2 lie closer together
than the paper's (aileron and third-bending frequencies of
{table[i]['frequency']:.1f} and {table[j]['frequency']:.1f} Hz against the
paper's implied {PAPER['f8']:.1f} and {PAPER['f9']:.1f} Hz): our flutter needs
the two modes closer. A softer actuator ({soft.actuator_stiffness:g} instead of
{d.actuator_stiffness:g} N m/rad) brings th1 to {soft_th1:.4g} 1/s^2, near the
paper's, but moves the flutter to {soft_pk.flutter_speed:.1f} m/s
({soft_pk.flutter_frequency:.1f} Hz), {'above' if soft_pk.flutter_speed > 45 else 'below'}
the model's 45 m/s.

## Structure

Right half of the aircraft, symmetric boundary conditions on the plane
y = 0 (the fuselage nodes keep uy = rx = rz = 0), total mass
{mp['mass']:.2f} kg, centre of gravity at x = {mp['x_cg']:.3f} m,
z = {mp['z_cg']:.3f} m, pitch inertia about it {mp['pitch_inertia']:.1f} kg m^2
(of the half aircraft). Axes: x aft from the nose, y along the right wing,
z up; SI units.

![structure]({fig_dir.name}/{figs['structure']})

![side view]({fig_dir.name}/{figs['side']})

* **Fuselage**: a {xs[-1] - xs[0]:g} m beam along x on the plane of symmetry
  (half the aircraft's stiffness and mass), {len(xs)} nodes `f0 .. f{len(xs) - 1}`,
  lumped masses below. The tail is rooted at a fuselage node
  (`{s.tail_nodes[0]}`, at the tail's elastic axis).
* **Wing**: a straight high wing, half-span {d.semispan:g} m, chord
  {d.chord:g} m, leading edge at x = {d.wing_le_x:g} m, elastic axis at
  {d.wing_elastic_axis:g} chord (x = {d.wing_x:g} m) and
  {d.wing_height:g} m above the fuselage beam; {d.wing_elements} beam elements
  (nodes `w1 .. w{d.wing_elements}`) with bending in two planes, torsion and
  stretching; its root node `{s.wing_nodes[0]}` (on the plane of symmetry) is
  carried by a rigid link from the fuselage node below it; a tip pod of
  {d.tip_pod_mass:g} kg.
* **Aileron**: y = {y1:g} to {y2:g} m, hinge line at {d.aileron_hinge:g}
  chord (at the wing's height), rigid in torsion, one hinge point per wing
  node it spans (nodes `{', '.join(s.aileron_nodes)}`). The hinge points share
  one rotation (`"aileron"`); the actuator is a rotational spring of
  {d.actuator_stiffness:g} N m/rad in the inboard hinge
  (`{s.actuator_hinge[0]}` on `{s.actuator_hinge[1]}`); the other hinge points
  are free to rotate about the hinge line and rigid otherwise. Inertia about
  the hinge {I_hinge:.4g} kg m^2, mass centre
  {d.aileron_cg_offset:g} m aft of the hinge. The control mode is a unit
  rotation of the aileron. (A torsionally flexible aileron, the paper's
  "aileron torsion" in modes 10 and 13, would need one hinge rotation per
  hinge point and a flap angle per strip, which `lftid.ase`'s hinges and
  strips, one shared rotation per surface, do not model; it is left out.)
* **Horizontal tail**: half-span {d.tail_semispan:g} m, chord
  {d.tail_chord:g} m, leading edge at x = {d.tail_le_x:g} m, elastic axis at
  {d.tail_elastic_axis:g} chord, {d.tail_elements} elements; an elevator over
  its whole span hinged at {d.elevator_hinge:g} chord, held by a stiff
  actuator spring ({d.elevator_stiffness:g} N m/rad; it is not a control in
  this model). A vertical tail carries no load in symmetric motion and is
  left out.
* **Nonlinear damper**: `q = be p^3` between `{s.actuator_hinge[0]}.ry` and
  `{s.actuator_hinge[1]}.ry`: `p` is the relative rotation rate of the
  actuator hinge (eq. 46), including the commanded `dc'`.
* **Sensor**: pitch rate `ry'` at fuselage node `{s.sensor_node}`
  (x = {s.nodes[s.sensor_node][0]:g} m), the station nearest the centre of
  gravity.

### The high wing: why the fore-aft modes reach the pitch-rate sensor

With the wing in the fuselage's plane (z = 0) a beam-stick model decouples
exactly: in-plane (fore-aft) motion of the wing moves nodes along x and
rotates them about z, the symmetric pitch and bending live in the x-z plane,
and no element couples the two. The fore-aft modes 4 and 10 then leave the
pitch rate at the sensor at round-off ({abs(h_flat[fa[0]]):.1e} and
{abs(h_flat[fa[1]]):.1e} rad per unit modal coordinate, mass-normalised), and
so do their sensitivities in Table 2; the paper ranks xi10 4th there.

A real wing is not in the fuselage's plane: on a high-wing UAV its elastic
axis sits some tenths of a metre above the fuselage's structural axis. Here
`wing_height` = {d.wing_height:g} m (a fuselage some 0.6 m deep with the wing
box on top), joined by a rigid link at the root. A fore-aft shear at the
wing root then acts {d.wing_height:g} m above the fuselage's axis and pitches
the fuselage; mass-orthogonality to rigid pitch about the (now raised)
centre of gravity gives every fore-aft mode a fuselage pitch. At the sensor,
modes 4 and 10 now pitch {abs(h_sensor[fa[0]]):.2e} and
{abs(h_sensor[fa[1]]):.2e} rad per unit modal coordinate, against a median
of {elastic_median:.2e} over the 12 elastic modes (column "pitch at sensor"
of the mode table). The rigid pitch mode is taken about the centre of
gravity in x and z, so that the dropped surge mode is mass-orthogonal to it.

### Beam properties

{_md_table(["component", "extent [m]", "EI flapwise [N m^2]", "EI chordwise [N m^2]",
            "GJ [N m^2]", "mass [kg/m]", "mass centre aft of axis [m]"], beam_rows)}

Radius of gyration of the wing sections about the elastic axis
{d.wing_radius_of_gyration:g} m, of the tail's {d.tail_radius_of_gyration:g} m.
The fuselage's lateral bending and torsion are antisymmetric motions, fixed
by the symmetry plane. The inner panel's torsional stiffness (GJ about
{d.inner_GJ / d.inner_EI:.1f} times its flapwise EI, as for a closed wing
box) keeps its torsion above the fourth bending mode, and the tail's
torsion above its bending, as in the paper's Table 1.

### Lumped masses

{_md_table(["mass", "where", "[kg]"], mass_rows)}

### Nodes

{_md_table(["node", "component", "x [m]", "y [m]", "z [m]"], node_rows)}

The fuselage and the tail lie in the plane z = 0, the wing and the aileron
at z = {d.wing_height:g} m. Every field of the design
(`lftid.cases.generic_uav.UAVDesign`; change one with
`dataclasses.replace` and pass `design=` to any builder):

{_design_table(d)}

## Modes: Table 1

The 15 lowest modes of the free-free half model (3 rigid: heave, pitch and
surge) are computed; the rigid ones are rotated to heave and pitch about the
centre of gravity, and surge, which strip theory does not load and the
sensor does not see, is left out: 14 symmetric modes, mass-normalised,
structural damping g = {d.structural_damping:g} (`Bhh = diag(g omega)`). The
paper gives names only (its Table 1); its th1 and th2 imply the frequencies
of modes 8 and 9. Ours are stored as `UAV_MODE_FREQUENCIES_HZ` (the tests
hold the computed ones to 0.5 %); "pitch at sensor" is `|Phi|` of the
pitch rotation at `{s.sensor_node}` [rad per unit modal coordinate]; the last
column is the share of the mode's kinetic energy by component and motion.

{_md_table(["mode", "paper (Table 1)", "paper f [Hz]", "ours", "f [Hz]",
            "pitch at sensor", "kinetic energy shares"], mode_rows)}

The order and the kinds match mode by mode. What a beam-stick model with a
rigid aileron cannot give: the paper's mode 8 is "aileron bending", ours the
aileron's rotation on the actuator spring (with wing torsion); its modes 10
and 13 carry aileron torsion, ours do not (ours 13 carries wing torsion
instead).

Modes {i + 1} and {j + 1} are the flutter pair:

![mode shapes]({fig_dir.name}/{figs['modes']})

## Aerodynamics and their rational approximation

Theodorsen's incompressible strip theory (`lftid.ase.StripTheory`) on
{len(s.strips())} strips (half an element each side of every wing and tail
node; the aileron and elevator as Theodorsen flaps), tabulated at 17 reduced
frequencies `k = omega b / V` (b = {d.b:g} m):
{', '.join(f'{k:g}' for k in tab.k)}.

Minimum-state approximation (eq. 12) of the 14 structural rows and 15 columns
(modes and the aileron's control mode) with 7 lag states, `Q(0)` exact; the
lag roots are stored (`UAV_RFA_LAGS` =
{', '.join(f'{g:g}' for g in UAV_RFA_LAGS)}, geometric), so that building the
model fits only `D` and `E`; a smallest root of 0.03 leaves a spurious
unstable real root (about `s = 0.0048 V / b`) in the rigid-body dynamics of
this design. Largest error {100 * rfa.max_relative_error:.2f} % of the
largest `|Q|` (element [{worst[0] + 1}, {wl}]); per element, in %:

![rfa error]({fig_dir.name}/{figs['rfa_error']})

{_md_table(["row"] + [str(c) for c in range(1, 15)] + ["c"], err_rows)}

The elements of the flutter modes, exact (lines, tabulated points) and
approximated (dashed):

![rfa fit]({fig_dir.name}/{figs['rfa_fit']})

## Flutter (open loop, Mach 0, sea level)

p-k on the exact strip theory over the 12 elastic modes (lines) and the
eigenvalues of the aeroelastic block of the 38-state model, whose
aerodynamics are the rational approximation (dots); the two agree:

![V-g]({fig_dir.name}/{figs['vg']})

* p-k: flutter at **{pk.flutter_speed:.2f} m/s, {pk.flutter_frequency:.2f} Hz**:
  the branch of mode {pk.flutter_mode + 3} (third wing bending) loses its
  damping through its coupling with the aileron mode {i + 1} (mass imbalance of
  the aileron, whose frequency is below the bending mode's).
* 38-state model: **{ss.flutter_speed:.2f} m/s, {ss.flutter_frequency:.2f} Hz**.
* At 45 m/s the linear plant has the unstable pair
  {unstable[0].real:.3f} ± {abs(unstable[0].imag):.2f}i 1/s
  ({abs(unstable[0].imag) / (2 * np.pi):.2f} Hz, amplitude doubling in
  {np.log(2) / unstable[0].real:.2f} s); every other root is stable, the short
  period included, except the heave mode's zero root (altitude is not
  restored).
* Up to 100 m/s the 38-state model's roots cross to instability at
  {'; '.join(f"{v:.1f} m/s ({f:.2f} Hz, {_onset_kind(f)})" for v, f in onsets)}.

## The hinge damper: units and the lock number

The paper prints `be = 10.0 N m s^3`. Its model came from MSC/NASTRAN,
customarily run in mm-tonne-s units, where a moment is in N mm and a
rotation rate in rad/s (a rotation has no length unit): `be = 10` in those
units is **10 N mm s^3 = {UAV_BE_TRUE:g} N m s^3**, the value shipped here
(`UAV_BE_TRUE`). The choice is made on physics, by the **lock number**

    L = be max|dc'|^3 / (k_act |u0|)

(`uav_lock_number`, `uav_hinge_lock`): the damper's moment at the peak
hinge rate that the actuator commands, over the actuator's authority, the
moment its spring ({d.actuator_stiffness:g} N m/rad) applies at the commanded
deflection. For the paper's step `u0` = {lock.u0:g} rad the eq. 44 actuator's
peak rate is max|dc'| = {lock.peak_rate:.4g} rad/s (from its impulse
response, residues and poles) and the authority {lock.authority:g} N m. `L` of
order 1: the damper shapes the hinge's motion, as the paper's Figs. 4-6
show; `L >> 1`: the damper wins, the hinge cannot follow its command and the
aileron moves with the wing.

{_md_table(["be [N mm s^3]", "be [N m s^3]", "x be_true", "be (max dc')^3 [N m]",
            "lock number L", ""], lock_rows)}

The paper's grid of guesses be0 = {', '.join(f'{b:g}' for b in PAPER_BE_GRID)}
(its Table 4) maps onto the same multiples, 0.5x to 5x, of the shipped
value: lock numbers {uav_hinge_lock(1e-3 * PAPER_BE_GRID[0]).number:.3g} to
{uav_hinge_lock(1e-3 * PAPER_BE_GRID[-1]).number:.3g}.

What it does to a {lock.u0:g} rad actuator step from rest, over the paper's
0.05 s data window (peak relative rotation rate of the actuator hinge; mean
square of the pitch rate at the 101 samples):

{_md_table(["be [N m s^3]", "peak hinge rate [rad/s]", "mean square pitch rate [s^-2]"],
           step_rows)}

At 10 N m s^3 the hinge moves at a fraction of its commanded rate and the
pitch response shrinks by more than an order of magnitude: the aileron is
locked to the wing, and the identification would see a plant without its
control-surface dynamics.

*The alternative reading*, that the paper's `be` is in N m s^3 and its
aileron is far heavier and stiffer than ours, needs an actuator of
{k_heavy:.3g} N m/rad to bring `L` at be = 10 N m s^3 down to the shipped
{lock.number:.2f}, and, to keep the aileron's spring frequency
(sqrt(k_act / I) = {f_spring:.1f} Hz, our aileron mode is at
{table[i]['frequency']:.1f} Hz; the paper's about {PAPER['f8']:.0f} Hz), a
hinge inertia of {I_heavy:.3g} kg m^2, {I_heavy / I_hinge:.0f} times ours. For
an aileron of {span_ail:g} m span and {c_ail:.3g} m chord (aft of the hinge at
{d.aileron_hinge:g} chord) that takes at least {m_min:.0f} kg with every
kilogram at the trailing edge, {m_plate:.0f} kg as a uniform plate: against
{m_ail:.2g} kg here and {mp['mass']:.0f} kg for the whole model. Impossible,
so the units are N mm s^3.

## The limit cycle at 45 m/s

With the cubic damper (`be` = {UAV_BE_TRUE:g} N m s^3) the oscillation that
grows in the linear plant levels off; simulated with `lftid.simulate`
(fixed-step RK4, 1 ms) from `xid9 = 1e-3`, no input:

![limit cycle]({fig_dir.name}/{figs['lco']})

In the last second: relative hinge rotation rate `p` amplitude
{p_amp:.4f} rad/s, aileron rotation {rot_amp:.3g} rad
({np.degrees(rot_amp):.3g} deg), pitch rate {q_amp:.3g} rad/s, at
{f_lco:.1f} Hz. The amplitude is where `be p^3` balances the flutter's small
negative damping; it scales as `1/sqrt(be)`. A linear damper `q = be p`
stabilises the plant from `be` = {be_lin:.3g} N m s/rad on.

*Page written in {time.perf_counter() - t_start:.0f} s.*
"""
    (out_dir / "generic_uav.md").write_text(md)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent,
                    help="folder of generic_uav.md (default: docs/)")
    main(ap.parse_args().out)
