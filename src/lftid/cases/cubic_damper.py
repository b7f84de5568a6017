"""The built-in small example: a mass-spring oscillator with cubic damping.

::

    pos' = vel
    vel' = -k pos - c vel + F - be vel^3          (q = be p^3, p = vel)
    y    = [pos, vel]

as an LFT (MATH.md section 1): ``A(k)`` affine in the stiffness ``k``, the
cubic element in the feedback loop on the velocity; a damper, so it declares
``be >= 0`` (:attr:`~lftid.models.base.Model.parameter_bounds`).
Units are SI for a unit
mass: ``k`` [N/m], ``c`` [N s/m], ``be`` [N s^3/m^3], ``F`` [N].
"""

from __future__ import annotations

import numpy as np

from ..models.lft import LFTModel
from ..models.nonlinear import Cubic
from ..models.parametric import AffineMatrix
from ..record import Record
from ..simulate import simulate

__all__ = ["CUBIC_DAMPER_GUESS", "CUBIC_DAMPER_TRUE", "CUBIC_DAMPER_X0", "cubic_damper",
           "cubic_damper_record"]

#: True parameters of the example.
CUBIC_DAMPER_TRUE = {"k": 4.0, "be": 0.5}
#: The initial guesses used by the demo and the README (25% and 60% off).
CUBIC_DAMPER_GUESS = {"k": 3.0, "be": 0.8}
#: True initial state [m, m/s].
CUBIC_DAMPER_X0 = {"pos": 0.5, "vel": 0.0}


def cubic_damper(c: float = 0.2, estimate_damping: bool = False) -> LFTModel:
    """The cubic-damping oscillator as an :class:`~lftid.LFTModel`.

    Parameters
    ----------
    c : float
        Linear damping [N s/m] (fixed unless ``estimate_damping``).
    estimate_damping : bool
        Make ``c`` a parameter too (then ``A`` is affine in ``k`` and ``c``).
    """
    terms = {"k": [[0, 0], [-1, 0]]}
    A0 = [[0.0, 1.0], [0.0, -c]]
    if estimate_damping:
        terms["c"] = [[0, 0], [0, -1]]
        A0 = [[0.0, 1.0], [0.0, 0.0]]
    return LFTModel(AffineMatrix(A0, terms, name="A"), B1=[[0], [1]], B2=[[0], [-1]],
                    C1=np.eye(2), C2=[[0, 1]], nonlinearity=Cubic("be", bounds=(0.0, np.inf)),
                    states=["pos", "vel"], inputs=["F"], outputs=["pos", "vel"],
                    name="cubic damper")


def cubic_damper_record(noise: float = 0.0, seed: int = 0, n_samples: int = 201,
                        duration: float = 10.0, params: dict | None = None) -> Record:
    """Simulated measurements of the example, driven by ``F = 2 sin(1.3 t)`` [N].

    The outputs come from the adaptive high-accuracy integrator (DOP853 at
    rtol 1e-10), independent of the estimator's fixed grid.
    """
    model = cubic_damper()
    t = np.linspace(0.0, duration, n_samples)
    rec = Record(t, 2.0 * np.sin(1.3 * t), inputs=["F"], units={"F": "N", "pos": "m",
                                                                 "vel": "m/s"},
                 name="cubic damper")
    sim = simulate(model, params or CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec)
    return sim.to_record(noise=noise if noise else None, seed=seed)
