"""The lock number of the cubic hinge damper: how hard it holds the aileron."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal

from lftid.ase.assembly import EQ44_DEN, EQ44_NUM

from .design import UAV_BE_TRUE, UAVDesign, _design


def actuator_peak_rate(u0: float = 0.1) -> float:
    """Peak commanded hinge rate ``max |dc'|`` of the eq. 44 actuator's step response [rad/s].

    The actuator output's rate for a step command ``u0`` is ``u0 g(t)`` with
    ``g`` the impulse response of eq. 44, ``g(t) = sum_i r_i exp(p_i t)``
    (residues ``r_i`` at the poles ``p_i``). Its largest magnitude is found
    on a fine grid over the response's life and refined to a root of
    ``g'(t) = sum_i r_i p_i exp(p_i t)``.

    Parameters
    ----------
    u0 : float
        Step command [rad].

    Returns
    -------
    float
        ``max_t |dc'(t)|`` [rad/s] (about 93.4 |u0| 1/s).
    """
    u0 = float(u0)
    if not np.isfinite(u0):
        raise ValueError(f"`u0` must be finite; got {u0}.")
    r, p, _ = scipy.signal.residue(EQ44_NUM, EQ44_DEN)
    tau = 1.0 / np.min(np.abs(p.real))  # slowest time constant [s]

    def g(t: np.ndarray | float) -> np.ndarray:
        return np.real(np.sum(r * np.exp(np.multiply.outer(t, p)), axis=-1))

    def dg(t: float) -> float:
        return float(np.real(np.sum(r * p * np.exp(p * t))))

    t = np.linspace(0.0, 20.0 * tau, 20001)
    k = int(np.argmax(np.abs(g(t))))
    if 0 < k < t.size - 1:
        t_peak = scipy.optimize.brentq(dg, t[k - 1], t[k + 1], xtol=1e-14)
    else:  # the grid's end: no interior extremum to refine
        t_peak = t[k]
    return abs(u0) * float(abs(g(t_peak)))


@dataclass(frozen=True)
class HingeLock:
    """How hard the cubic hinge damper holds the aileron (see :func:`uav_hinge_lock`).

    Attributes
    ----------
    be : float
        Damper coefficient [N m s^3].
    u0 : float
        Actuator step command [rad].
    peak_rate : float
        Peak commanded hinge rate ``max |dc'|`` of the actuator's step
        response [rad/s].
    damper_moment : float
        ``be peak_rate^3`` [N m].
    authority : float
        The actuator's authority ``k_act |u0|``, the moment of its spring at
        the commanded deflection [N m].
    number : float
        The lock number ``damper_moment / authority``.
    """

    be: float
    u0: float
    peak_rate: float
    damper_moment: float
    authority: float
    number: float


def uav_hinge_lock(
    be: float | None = None, u0: float = 0.1, design: UAVDesign | None = None
) -> HingeLock:
    """Lock number of the cubic hinge damper and its pieces.

    ``L = be max|dc'|^3 / (k_act |u0|)``: the damper's moment at the peak
    hinge rate the actuator commands for a step ``u0`` (eq. 44), over the
    moment the actuator's spring ``k_act`` can apply at that deflection.
    ``L << 1``: the damper barely acts; ``L`` of order 1: it shapes the
    hinge motion (the paper's LCO); ``L >> 1``: the damper wins, the hinge
    cannot follow the command and the aileron moves with the wing.

    Parameters
    ----------
    be : float, optional
        [N m s^3]; default :data:`UAV_BE_TRUE`.
    u0 : float
        Step command [rad] (the paper's 0.1).
    design : UAVDesign, optional
        For ``actuator_stiffness`` [N m/rad].

    Returns
    -------
    HingeLock
    """
    d = _design(design)
    be = UAV_BE_TRUE if be is None else float(be)
    if not (np.isfinite(be) and be >= 0.0):
        raise ValueError(f"`be` must be finite and non-negative; got {be}.")
    u0 = float(u0)
    if not (np.isfinite(u0) and u0 != 0.0):
        raise ValueError(f"`u0` must be finite and non-zero; got {u0}.")
    rate = actuator_peak_rate(u0)
    moment = be * rate**3
    authority = d.actuator_stiffness * abs(u0)
    return HingeLock(be=be, u0=u0, peak_rate=rate, damper_moment=moment, authority=authority,
                     number=moment / authority)


def uav_lock_number(
    be: float | None = None, u0: float = 0.1, design: UAVDesign | None = None
) -> float:
    """The lock number ``be max|dc'|^3 / (k_act |u0|)`` (:func:`uav_hinge_lock`).

    About 2 for the shipped ``be = 0.01 N m s^3`` and a 0.1 rad step; about
    2000 for ``be = 10 N m s^3``.
    """
    return uav_hinge_lock(be, u0, design).number

