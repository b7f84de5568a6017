"""The study's figures, drawn with matplotlib (no computation, no files: the stages save them)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from lftid.estimation.result import Estimate

from .outcomes import _Outcome
from .paper import PAPER_BE_UNIT
from .settings import _SHORT


def map_panel(ax: Any, outs: Sequence[_Outcome], ths: np.ndarray, bes: np.ndarray, title: str,
              *, be_true: float, guess: tuple[float, float], numbers: bool = True
              ) -> dict[str, Any]:
    """One method's outcome over the map's guesses; returns the arrays drawn.

    ``ths``, ``bes``: the map's factors on ``th`` and ``be``; ``be_true``
    [N m s^3]; ``guess``: the paper's guess as (th, be) factors, marked x.
    """
    code = np.zeros((bes.size, ths.size))
    steps = np.full((bes.size, ths.size), np.nan)
    for o in outs:
        i = int(np.argmin(np.abs(np.log(bes / o.be))))
        j = int(np.argmin(np.abs(np.log(ths / o.th))))
        code[i, j] = {"truth": 2, "elsewhere": 1}.get(o.outcome, 0)
        steps[i, j] = o.steps if o.outcome == "truth" else np.nan
    # cell edges halfway in log space: the guesses are log-spaced; be in the paper's units
    be_true = be_true * PAPER_BE_UNIT
    xe, ye = log_edges(ths), log_edges(bes * be_true)
    ax.pcolormesh(xe, ye, code, shading="flat", vmin=0, vmax=2,
                  cmap=ListedColormap(["0.82", "#f5a742", "#3a9d4a"]))
    if np.isfinite(steps).any():
        ax.pcolormesh(xe, ye, np.ma.masked_invalid(steps), shading="flat",
                      cmap="Greens", alpha=0.55, vmin=0, vmax=np.nanmax(steps) * 1.3)
        if numbers:
            for i, j in zip(*np.nonzero(np.isfinite(steps)), strict=True):
                ax.text(ths[j], bes[i] * be_true, str(int(steps[i, j])), ha="center",
                        va="center", fontsize=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = [v for v in (0.1, 0.2, 0.3, 0.5, 1, 2, 3, 5, 10) if ths[0] <= v <= ths[-1]]
    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
    ax.set_xticks([], minor=True)
    bt = [v for v in (1, 2, 3, 5, 10, 20, 30, 50, 100, 200)
          if bes[0] * be_true <= v <= bes[-1] * be_true]
    ax.set_yticks(bt, [f"{v:g}" for v in bt])
    ax.set_yticks([], minor=True)
    ax.plot(1.0, be_true, "k+", ms=10, mew=1.5)
    ax.plot(guess[0], guess[1] * be_true, "kx", ms=8, mew=1.5)
    ax.set_title(title, fontsize="medium")
    return {"code": code.tolist(),
            "steps": [[None if not np.isfinite(v) else int(v) for v in r] for r in steps]}


def map_legend(fig: Figure) -> None:
    """What the colours and markers of a convergence map mean, on the figure itself."""
    handles = [Patch(color="#3a9d4a", label="converged to the truth (number: steps)"),
               Patch(color="#f5a742", label="converged elsewhere"),
               Patch(color="0.82", label="diverged or stopped"),
               Line2D([], [], color="k", marker="+", ls="", ms=9, label="the truth"),
               Line2D([], [], color="k", marker="x", ls="", ms=7, label="the paper's guess")]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize="small",
               frameon=False)


def log_edges(centres: np.ndarray) -> np.ndarray:
    """Edges of cells centred (in log space) on increasing positive ``centres``."""
    c = np.log(np.asarray(centres, dtype=float))
    if c.size == 1:
        return np.exp(c + np.array([-0.5, 0.5]))
    mid = 0.5 * (c[1:] + c[:-1])
    return np.exp(np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]]))


def wrap(name: str, width: int = 22) -> str:
    """An aid's name broken at its ``+`` into lines of about ``width`` characters."""
    lines = [""]
    for part in name.split("+"):
        if lines[-1] and len(lines[-1]) + len(part) + 1 > width:
            lines[-1] += "+"
            lines.append(part)
        else:
            lines[-1] += ("+" if lines[-1] else "") + part
    return "\n".join(lines)


def history(runs: Mapping[str, Estimate], correct: Mapping[str, float],
                    title: str) -> Figure:
    """Figs. 9-10: each method's parameters (over the correct ones) and J/N, step by step."""
    names = list(correct)
    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for k, (mt, r) in enumerate(runs.items()):
        ph = r.parameter_history
        # markers and dashes differ per method: converging runs lie on one another
        style = dict(marker="os^"[k % 3], ls=("-", "--", ":")[k % 3], ms=4 - k % 3, lw=1.0,
                     color=f"C{k}", label=_SHORT.get(mt, mt), mfc="none" if k else None)
        for ax, nm in zip(axes, names, strict=False):
            ax.plot(np.arange(ph[nm].size), ph[nm] / correct[nm], **style)
        cost = np.array([r.cost_initial] + [h.cost for h in r.history])
        ok = np.isfinite(cost) & (cost > 0)
        axes[3].semilogy(np.arange(cost.size)[ok], cost[ok], **style)
    for ax, nm in zip(axes, names, strict=False):
        ax.axhline(1.0, color="0.3", lw=0.6)
        ax.set_ylabel(f"{nm} / correct")
        ax.set_xlabel("step (0: guess)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    axes[3].set_ylabel("J/N")
    axes[3].set_xlabel("step (0: guess)")
    axes[3].grid(alpha=0.3, which="both")
    axes[3].legend(fontsize="small")
    fig.suptitle(title)
    return fig


def linear_damping(t: np.ndarray, curves: Sequence[tuple[np.ndarray, str]]) -> Figure:
    """Fig. 4: the pitch rate [rad/s] against ``t`` [s] for each linear damper ``(q, label)``."""
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    for k, (q, label) in enumerate(curves):
        ax.plot(t, q, lw=0.9, color=f"C{k}", label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pitch rate q [rad/s]")
    ax.set_title("Linear hinge damping q = be p: pitch rate, actuator step 0.1 rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def limit_cycle(t: np.ndarray, y: np.ndarray, zoom: np.ndarray, ylabel: str, title: str,
                colour: str) -> Figure:
    """Figs. 5-6: a response of the nonlinear plant, whole and its last part (``zoom`` mask)."""
    fig = Figure(figsize=(10.0, 3.4), layout="constrained")
    ax, az = fig.subplots(1, 2, width_ratios=(2.2, 1.0))
    for a, w in ((ax, slice(None)), (az, zoom)):
        a.plot(t[w], y[w], lw=0.8, color=colour)
        a.set_xlabel("time [s]")
        a.grid(alpha=0.3)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    az.set_title("the last part: the limit cycle", fontsize="medium")
    return fig


def data_pitch_rate(t: np.ndarray, q: np.ndarray) -> Figure:
    """Fig. 7: the measured pitch rate [rad/s], sample by sample."""
    fig = Figure(figsize=(8.0, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, q, "o-", ms=2.5, lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pitch rate q [rad/s]")
    ax.set_title("Measured data: 101 samples, x0 = 0.02 x(0.01), actuator step 0.1 rad")
    ax.grid(alpha=0.3)
    return fig


def data_aileron(t: np.ndarray, rot: np.ndarray) -> Figure:
    """Fig. 8: the aileron rotation [rad] along the data."""
    fig = Figure(figsize=(8.0, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, rot, lw=0.9, color="C1")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rotation [rad]")
    ax.set_title("Aileron rotation along the data")
    ax.grid(alpha=0.3)
    return fig


def coarse_maps(panels: Mapping[tuple[str, str], Sequence[_Outcome]], methods: Sequence[str],
                aids: Sequence[str], ths: np.ndarray, bes: np.ndarray, *, be_true: float,
                guess: tuple[float, float]) -> Figure:
    """Every aid (columns) and method (rows) on the coarse map; ``panels[method, aid]``."""
    fig = Figure(figsize=(2.3 * len(aids) + 0.8, 6.8), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(methods), len(aids), sharex=True, sharey=True))
    for a, mt in enumerate(methods):
        for b, aid in enumerate(aids):
            outs = panels[mt, aid]
            n = sum(o.outcome == "truth" for o in outs)
            map_panel(axes[a, b], outs, ths, bes, f"{_SHORT[mt]}, {wrap(aid)}: {n}/{len(outs)}",
                      be_true=be_true, guess=guess, numbers=False)
            axes[a, b].title.set_fontsize("small")
        axes[a, 0].set_ylabel("be guess [N mm s^3]")
    for b in range(len(aids)):
        axes[-1, b].set_xlabel("th guess / th_true")
    map_legend(fig)
    return fig


def convergence_maps(panels: Mapping[str, tuple[Sequence[_Outcome], str]], ths: np.ndarray,
                     bes: np.ndarray, suptitle: str, *, be_true: float,
                     guess: tuple[float, float], numbers: bool
                     ) -> tuple[Figure, dict[str, Any]]:
    """One map per method side by side: ``panels[method] = (outcomes, title)``.

    Returns the figure and, per method, the arrays drawn (:func:`map_panel`).
    """
    fig = Figure(figsize=(12.0, 4.2), layout="constrained")
    axes = fig.subplots(1, len(panels), sharey=True)
    store = {}
    for ax, (mt, (outs, title)) in zip(axes, panels.items(), strict=True):
        store[mt] = map_panel(ax, outs, ths, bes, title, be_true=be_true, guess=guess,
                              numbers=numbers)
        ax.set_xlabel("th guess / th_true")
    axes[0].set_ylabel("be guess [N mm s^3]")
    fig.suptitle(suptitle, fontsize="medium")
    map_legend(fig)
    return fig, store
