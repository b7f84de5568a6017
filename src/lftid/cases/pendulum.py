"""A damped, forced pendulum swinging through large angles, as a state-space model.

::

    theta' = omega
    omega' = -w2 sin(theta) - c omega + u                (y = theta)

a :class:`~lftid.StateSpaceModel` (MATH.md section 2): ``theta`` [rad] from
the hanging position, ``omega`` [rad/s]; ``w2 = g / l`` [1/s^2] (true
19.62 1/s^2, a 0.5 m simple pendulum: 0.70 Hz for small swings), ``c``
[1/s] the viscous damping per inertia (true 0.2 1/s, 2.3 % of critical for
small swings), ``u`` [rad/s^2] the applied torque per inertia. Only the
angle is measured.

The data (:func:`pendulum_record`): a multisine of 0.2-1.5 Hz from
``theta = 1.2 rad``, ``omega = 0.5 rad/s``, 10 s at 40 Hz by default; the
swings reach 2.6 rad (150 deg), where ``sin theta`` is a fifth of
``theta``: the small-angle model's response differs from this one by as
much as the response itself (RMS).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..models.statespace import StateSpaceModel
from ..record import Record
from ..simulate import simulate
from .excitation import schroeder_multisine

__all__ = [
    "PENDULUM_BOUNDS",
    "PENDULUM_NOISE",
    "PENDULUM_TRUE",
    "PENDULUM_X0",
    "pendulum",
    "pendulum_input",
    "pendulum_record",
]

#: True parameters: ``w2`` [1/s^2], ``c`` [1/s].
PENDULUM_TRUE: dict[str, float] = {"w2": 19.62, "c": 0.2}
#: True initial state [rad, rad/s].
PENDULUM_X0: dict[str, float] = {"theta": 1.2, "omega": 0.5}
#: Physical sign constraints: ``w2 > 0``, ``c >= 0``.
PENDULUM_BOUNDS: dict[str, tuple[float, float]] = {"w2": (0.0, float("inf")),
                                                    "c": (0.0, float("inf"))}
#: Standard deviation of the angle's measurement noise in the family [rad].
PENDULUM_NOISE = 0.005

#: Multisine: base period [s], harmonics of 1/period, RMS [rad/s^2].
_PERIOD = 10.0
_HARMONICS = tuple(range(2, 16))
_AMPLITUDE = 4.0
#: Substeps per sample of the fixed-step RK4 that simulates the data.
_REFINE = 32


def pendulum() -> StateSpaceModel:
    """The pendulum of the module docstring.

    Returns
    -------
    StateSpaceModel
        States ``theta`` [rad], ``omega`` [rad/s]; input ``u`` [rad/s^2];
        output ``theta``; parameters ``w2``, ``c``.
    """
    return StateSpaceModel({"theta": "omega", "omega": "-w2*sin(theta) - c*omega + u"},
                           {"theta": "theta"}, inputs=["u"], parameters=["w2", "c"],
                           name="pendulum", bounds=PENDULUM_BOUNDS)


def pendulum_input(t: np.ndarray, amplitude: float = _AMPLITUDE) -> np.ndarray:
    """The excitation: a Schroeder-phased multisine of period 10 s, 0.2-1.5 Hz.

    ``u(t) = amplitude sqrt(2 / K) sum_k cos(2 pi k t / 10 s + phi_k)``,
    ``k = 2 .. 15``, ``K = 14``, ``phi_k = -pi i (i + 1) / K`` (``i`` the
    harmonic's index); its RMS is ``amplitude``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s].
    amplitude : float
        RMS [rad/s^2].

    Returns
    -------
    ndarray, shape (N,)
    """
    return schroeder_multisine(t, _HARMONICS, _PERIOD, amplitude)


def pendulum_record(noise: float | Sequence[float] = 0.0, seed: int = 0, n_samples: int = 401,
                    duration: float = 10.0, params: Mapping[str, float] | None = None
                    ) -> Record:
    """Simulated angle measurements: the multisine from :data:`PENDULUM_X0`.

    The outputs come from a fixed-step RK4 at 32 substeps per sample
    (0.78 ms, eight times finer than the estimator's default grid): within
    1e-10 rad of DOP853 at rtol 1e-10, twenty times faster (tested against
    an independent ``solve_ivp``).

    Parameters
    ----------
    noise : float or sequence of float
        Standard deviation of white Gaussian noise on the angle [rad]; 0: none.
    seed : int
        Seed of the noise.
    n_samples : int
        Samples, uniform over ``duration`` (default 401: 40 Hz).
    duration : float
        [s] (default 10 s, one period of the multisine).
    params : mapping, optional
        Parameters simulated (default :data:`PENDULUM_TRUE`).

    Returns
    -------
    Record
        Input ``u`` [rad/s^2] sampled, linear between samples; output
        ``theta`` [rad].
    """
    t = np.linspace(0.0, float(duration), int(n_samples))
    rec = Record(t, pendulum_input(t), inputs=["u"],
                 units={"u": "rad/s^2", "theta": "rad"}, name="pendulum")
    sim = simulate(pendulum(), dict(params or PENDULUM_TRUE), PENDULUM_X0, rec,
                   integrator="RK4", refine=_REFINE)
    noisy = np.any(np.asarray(noise, dtype=float) != 0.0)
    return sim.to_record(noise=noise if noisy else None, seed=seed)
