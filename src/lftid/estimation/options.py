"""The defaults of an estimation, in one place.

:func:`lftid.estimate`, the engine's stopping rules and the configuration's
``[estimate]`` table all take their defaults from :data:`DEFAULTS`, so that
a default changed here changes everywhere (the paper's stopping rule:
``tol = 1e-3`` on the relative change of the parameters).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DEFAULTS", "EstimateDefaults"]


@dataclass(frozen=True)
class EstimateDefaults:
    """Default options of :func:`lftid.estimate` (see its docstring for each).

    Attributes
    ----------
    method : str
        The procedure (``"ql2"``, the classic quasi-linearization).
    estimate_x0 : str
        Which initial states to estimate (``"none"``).
    refine : int
        Integration substeps per sample interval of the fixed RK4 grid.
    tol : float
        The paper's stopping rule: largest relative change of the estimated
        parameters over an iteration.
    stop : str
        ``"parameters"`` (the paper's rule) or ``"cost"``.
    cost_tol : float
        Relative change of ``J/N`` for ``stop="cost"``.
    max_steps : int
        Most linear least-squares solves.
    blowup : float
        Diverged when ``J/N`` exceeds this multiple of the initial one.
    rcond_warning : float
        Warn when the Rcond of ``V`` falls below it.
    auto_rcond : float
        Smallest scaled Rcond kept by ``estimate_x0="auto"``.
    start : str
        The first trajectory (``"simulation"``, the paper's).
    """

    method: str = "ql2"
    estimate_x0: str = "none"
    refine: int = 4
    tol: float = 1e-3
    stop: str = "parameters"
    cost_tol: float = 1e-8
    max_steps: int = 100
    blowup: float = 1e8
    rcond_warning: float = 1e-12
    auto_rcond: float = 1e-10
    start: str = "simulation"


#: The defaults every entry point uses.
DEFAULTS = EstimateDefaults()
