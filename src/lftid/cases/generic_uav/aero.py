"""The UAV's unsteady aerodynamics: strip theory, its table and the rational approximation."""

from __future__ import annotations

import functools
import warnings

import numpy as np

from lftid.ase.aero import GeneralizedAeroForces, StripTheory
from lftid.ase.rfa import RFAResult, fit_rfa

from .design import UAV_REDUCED_FREQUENCIES, UAV_RFA_LAGS, UAVDesign, _design
from .modes import uav_modes
from .structure import UAVStructure


def uav_strip_theory(design: UAVDesign | None = None) -> StripTheory:
    """Exact strip theory (Theodorsen) over the 14 modes and the aileron's control mode.

    ``Q(ik)``, shape (15, 15), ``F = q Q [xi; dc]`` (force convention of
    :mod:`lftid.ase.aero`), ``k = omega b / V`` with ``b`` the wing
    semichord.
    """
    d = _design(design)
    return StripTheory(uav_modes(d), UAVStructure(d).strips(), d.b)


@functools.lru_cache(maxsize=8)
def _aero_table(design: UAVDesign) -> GeneralizedAeroForces:
    return uav_strip_theory(design).table(np.array(UAV_REDUCED_FREQUENCIES))


def uav_aerodynamics(design: UAVDesign | None = None) -> GeneralizedAeroForces:
    """The generalized aerodynamic forces tabulated at :data:`UAV_REDUCED_FREQUENCIES`.

    Returns
    -------
    GeneralizedAeroForces
        ``Q`` of shape (17, 15, 15): rows and columns the 14 modes and the
        aileron's control mode.
    """
    return _aero_table(_design(design))


@functools.lru_cache(maxsize=8)
def _rfa(design: UAVDesign, optimize_lags: bool) -> RFAResult:
    tab = _aero_table(design)
    # Only the structural rows enter eq. 13 (the actuator is not loaded by
    # the hinge moment); columns: the 14 modes and the control mode.
    with warnings.catch_warnings():
        # 500 alternating sweeps without the joint refinement stop short of
        # the fit's convergence test but within 1e-4 of the converged error,
        # in a second instead of twenty; the error is checked below instead.
        warnings.simplefilter("ignore", UserWarning)
        fast = {} if optimize_lags else {"max_iter": 500, "polish": False}
        rfa = fit_rfa(tab.k, tab.Qh, "minimum-state", lags=np.array(UAV_RFA_LAGS),
                      optimize_lags=optimize_lags, exact_at_zero=True, **fast)
    if rfa.max_relative_error > 0.02:
        warnings.warn(
            f"the UAV's rational approximation is poor: largest error "
            f"{rfa.max_relative_error:.3g} of the largest |Q| (try optimize_lags=True).",
            UserWarning, stacklevel=3,
        )
    return rfa


def uav_rfa(design: UAVDesign | None = None, *, optimize_lags: bool = False) -> RFAResult:
    """Minimum-state rational approximation (7 lag states) of :func:`uav_aerodynamics`.

    Parameters
    ----------
    design : UAVDesign, optional
    optimize_lags : bool
        Search the lag roots again, starting from :data:`UAV_RFA_LAGS`, with
        fully converged fits (about a minute); by default the roots are
        taken as stored and ``D``, ``E`` fitted in about a second.

    Returns
    -------
    RFAResult
        Rows: the 14 structural modes; columns: the 14 modes and the
        aileron's control mode; force convention (``F = q Q``). Cached.
    """
    return _rfa(_design(design), bool(optimize_lags))

