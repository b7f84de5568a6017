"""The state the stages of the study share: the model, the data, and what they write."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lftid.cases.generic_uav import GenericUAV
from lftid.estimation import estimate
from lftid.estimation.result import Estimate
from lftid.progress import Progress, ProgressMode
from lftid.record import Record
from lftid.report.plots import save_png

from .settings import AIDS, StudySettings

if TYPE_CHECKING:  # matplotlib is the figures module's business
    from matplotlib.figure import Figure


@dataclass
class _Study:
    """State shared by the stages of the study."""

    out: Path
    settings: StudySettings
    quiet: bool
    resume: bool = False
    #: how progress shows on stderr (:func:`lftid.progress.progress_mode`)
    progress: ProgressMode = "off"
    reused: int = 0
    uav: GenericUAV = field(init=False)
    truth: dict[str, float] = field(init=False)
    record: Record = field(init=False)
    x0_true: np.ndarray = field(init=False)
    results: dict[str, Any] = field(default_factory=dict)
    md: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)

    # -- helpers ------------------------------------------------------------------

    @property
    def sweeps(self) -> Path:
        """Where the sweeps keep their finished runs until the study ends."""
        return self.out / "sweeps"

    def say(self, text: str = "") -> None:
        """Print ``text`` unless quiet."""
        if not self.quiet:
            print(text, flush=True)

    def note_progress(self, text: str) -> None:
        """A line of progress on stderr (stage started or ended), unless progress is off."""
        if self.progress != "off":
            print(text, file=sys.stderr, flush=True)

    def bar(self, total: int, desc: str, initial: int = 0) -> Progress:
        """Progress of ``total`` estimations of one stage, on stderr."""
        return Progress(total, desc, self.progress, initial=initial)

    def figure(self, fig: Figure, name: str) -> str:
        """Save ``fig`` as ``out/name`` and list it among the figures; returns ``name``."""
        save_png(fig, self.out / name)
        self.figures.append(name)
        return name

    def guess(self, th: float, be: float) -> dict[str, float]:
        """Parameters at ``th`` times the true ``th1, th2`` and ``be`` times the true be."""
        t = self.truth
        return {"th1": th * t["th1"], "th2": th * t["th2"], "be": be * t["be"]}

    def options(self, states: Sequence[str], method: str, aid: str = "plain",
                x0: np.ndarray | None = None, **extra: Any) -> dict[str, Any]:
        """Keyword arguments of :func:`lftid.estimate` for one run of the study."""
        s = self.settings
        x0 = np.zeros(self.uav.lft.n_states) if x0 is None else x0
        opts = dict(x0=x0, estimate_x0=list(states),
                    method=method, max_steps=s.max_steps, tol=s.tol)
        opts.update(AIDS[aid]())
        opts.update(extra)
        return opts

    def estimate(self, guess: Mapping[str, float], states: Sequence[str], method: str,
                 aid: str = "plain", **extra: Any) -> Estimate:
        """One estimation on the study's data, overflow warnings of diverging runs silenced."""
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return estimate(self.uav.lft, self.record, guess,
                            **self.options(states, method, aid, **extra))
