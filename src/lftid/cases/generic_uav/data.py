"""The paper's data protocol on the generic UAV (MATH.md section 7).

An actuator step of 0.1 rad from ``x0 = 0.02 x(0.01)``, ``x(t)`` the step
response from rest; the pitch rate over 0-0.05 s, 101 samples. The study,
the tests and the examples build their UAV data here.
"""

from __future__ import annotations

import numpy as np

from lftid.record import Record
from lftid.simulate import Simulation, simulate

from .model import GenericUAV

__all__ = ["uav_paper_data", "uav_step"]


def uav_step(t: np.ndarray, u0: float = 0.1) -> Record:
    """The actuator step command ``uac = u0`` [rad] on the time grid ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    return Record(t, np.full((t.size, 1), float(u0)), inputs=["uac"])


def uav_paper_data(uav: GenericUAV, n_samples: int = 101,
                   duration: float = 0.05) -> tuple[np.ndarray, Simulation]:
    """The paper's measured data, simulated at the model's true parameters.

    Parameters
    ----------
    uav : GenericUAV
    n_samples : int
        Samples over ``duration`` (the paper: 101).
    duration : float
        [s] (the paper: 0.05).

    Returns
    -------
    x0 : ndarray, shape (n,)
        The initial state ``0.02 x(0.01)``.
    simulation : Simulation
        The response from ``x0`` (``.to_record()`` is the data).
    """
    m, truth = uav.lft, uav.true_parameters
    x001 = simulate(m, truth, None, uav_step(np.linspace(0.0, 0.01, 21))).x[-1]
    x0 = 0.02 * x001
    return x0, simulate(m, truth, x0, uav_step(np.linspace(0.0, duration, n_samples)))
