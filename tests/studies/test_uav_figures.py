"""The study's figures read without report.md: legends, distinct lines, units on the axes."""

from __future__ import annotations

import numpy as np

from lftid.estimation.result import Estimate, StepRecord
from lftid.studies.uav import figures
from lftid.studies.uav.outcomes import _Outcome
from lftid.studies.uav.settings import METHODS

THS = np.array([0.5, 1.0, 2.0])
BES = np.array([0.5, 1.0, 2.0])
#: what each colour and marker of a map means, as its legend must say it
MEANINGS = ("converged to the truth", "converged elsewhere", "diverged", "the truth",
            "the paper's guess")


def _outcome(method: str, th: float, be: float, outcome: str) -> _Outcome:
    return _Outcome(grid="map", aid="plain", method=method, th=th, be=be,
                    status="diverged" if outcome == "diverged" else "converged",
                    outcome=outcome, steps=7, cost=1e-6, params={}, n_simulations=3,
                    wall_time=0.1)


def _outcomes(method: str) -> list[_Outcome]:
    kinds = ("truth", "elsewhere", "diverged")
    return [_outcome(method, th, be, kinds[(i + j) % 3])
            for i, th in enumerate(THS) for j, be in enumerate(BES)]


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def _names_each_meaning(texts: list[str]) -> None:
    for words in MEANINGS:
        assert any(words in t for t in texts), (words, texts)


def test_the_convergence_maps_have_a_legend_naming_each_colour_and_marker():
    fig, _ = figures.convergence_maps(
        {mt: (_outcomes(mt), mt) for mt in METHODS}, THS, BES, "maps", be_true=0.01,
        guess=(1.5, 3.0), numbers=True)
    _names_each_meaning(_legend_texts(fig))


def test_the_coarse_maps_of_every_aid_have_the_same_legend():
    aids = ("plain", "LM")
    fig = figures.coarse_maps({(mt, aid): _outcomes(mt) for mt in METHODS for aid in aids},
                              METHODS, aids, THS, BES, be_true=0.01, guess=(1.5, 3.0))
    _names_each_meaning(_legend_texts(fig))


def _run(scale: float) -> Estimate:
    """Three steps from twice the correct parameters to them."""
    correct = {"th1": -2.0, "th2": -3.0, "be": 0.01}
    path = [{k: v * f for k, v in correct.items()} for f in (1.5, 1.1, 1.0)]
    hist = [StepRecord(step=i + 1, iteration=i + 1, stage=1, params=p, x0=[[0.0]],
                       cost=scale * 10.0 ** -i, rcond=1.0, rcond_scaled=1.0, time=0.0)
            for i, p in enumerate(path)]
    guess = {k: 2.0 * v for k, v in correct.items()}
    return Estimate(params=path[-1], x0=[np.zeros(1)], free_parameters=list(correct),
                    free_states=[[]], converged=True, status="converged", message="",
                    method="ql2", n_steps=3, n_iterations=3, history=hist, cost=scale * 1e-2,
                    cost_initial=scale, n_samples=10, state_names=["x"], output_names=["q"],
                    guess=guess, fitted=[np.zeros((10, 1))])


def test_the_history_figure_gives_each_method_its_own_marker_and_linestyle():
    # TH and Kogan on the same path: only their styles tell them apart
    runs = {mt: _run(1.0) for mt in METHODS}
    fig = figures.history(runs, {"th1": -2.0, "th2": -3.0, "be": 0.01}, "history")
    for ax in fig.axes:
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert len(lines) == len(METHODS)
        assert len({ln.get_marker() for ln in lines}) == len(METHODS)
        assert len({ln.get_linestyle() for ln in lines}) == len(METHODS)


def test_every_time_axis_says_time_in_seconds():
    t = np.linspace(0.0, 1.0, 11)
    zoom = t > 0.5
    figs = [figures.linear_damping(t, [(np.sin(t), "be = 1")]),
            figures.limit_cycle(t, np.sin(t), zoom, "pitch rate q [rad/s]", "LCO", "C0"),
            figures.data_pitch_rate(t, np.sin(t)), figures.data_aileron(t, np.cos(t))]
    for fig in figs:
        for ax in fig.axes:
            assert ax.get_xlabel() == "time [s]", ax.get_xlabel()
            assert "[" in ax.get_ylabel() or not ax.get_ylabel(), ax.get_ylabel()
