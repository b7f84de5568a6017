"""Aeroelastic typical sections with a nonlinear pitch or flap hinge, as LFT models.

Rigid aerofoils on springs, per unit span, SI units, Theodorsen's signs
(:mod:`lftid.ase.aero`): plunge ``h`` [m] positive down, pitch ``alpha``
[rad] nose up about the elastic axis at ``a`` semichords aft of mid-chord,
flap ``beta`` [rad] trailing edge down about the hinge at ``c``. With the
coordinates ``d = [h, alpha]`` (2 DOF) or ``[h, alpha, beta]`` (3 DOF)::

    (Ms + Ma) d'' + (Ds + Da) d' + (Ks + Ka) d = e_u u - e_q q,     q = f(p, be)

* ``Ms``: structural mass per span (:meth:`lftid.ase.TypicalSection.from_parameters`
  from the mass ratio, static unbalances and radii of gyration);
  ``Ks = diag(kh, ka[, kb])``, the springs [N/m/m], [N m/rad/m],
  [N m/rad/m]; ``Ds = diag(2 zeta sqrt(k_i Ms_ii))`` at the cubic
  variant's true springs, a fixed structural damping of ``zeta = 2 %``.
* ``Ma, Da, Ka``: **quasi-steady Theodorsen aerodynamics**, Theodorsen's
  loads with ``C(k) = 1`` (NACA Report 496; the noncirculatory apparent
  mass, damping and stiffness, and the circulatory lift through the
  three-quarter-chord downwash, with the T-functions of
  :func:`lftid.ase.t_functions` for the flap)::

      Ma = rho b^2 Mn,   Da = rho b^2 U Bn + 2 pi rho U b R s2^T,
      Ka = rho b^2 U^2 Kn + 2 pi rho U^2 b R s1^T

  (:func:`lftid.ase.aero.quasi_steady_section`; ``Q(ik)`` of :func:`lftid.ase.theodorsen_section`
  is the same with the circulatory part multiplied by ``C(k)``). The
  airspeed ``U`` is fixed. The quasi-steady model is conservative: the
  2-DOF section flutters at 20.0 m/s in it (32.7 m/s by p-k with exact
  Theodorsen aerodynamics) and is flown at 10 m/s; the 3-DOF section
  flutters at 37.4 m/s (p-k 50.4 m/s) and is flown at 15 m/s.
* ``u``: the excitation, a pitching moment ``Ma_in`` [N m/m] on ``alpha``
  (2 DOF) or a hinge moment ``Mb_in`` [N m/m] on ``beta`` (3 DOF), the
  multisine of :func:`section_input`.
* ``q = f(p, be)``: the nonlinear hinge load, a moment on the DOF ``j``
  (``alpha`` for 2 DOF, ``beta`` for 3 DOF), ``e_q = e_j``:

  - ``"cubic"``: a cubic damper ``q = be p^3`` on the rate ``p = d_j'``
    (:class:`~lftid.Cubic`, ``be`` [N m s^3/rad^3/m]);
  - ``"freeplay"``: a freeplay spring ``q = kfp FP(p; delta, w)`` on the
    angle ``p = d_j`` (:class:`~lftid.Freeplay`: a smoothed dead zone of
    half-gap ``delta`` [rad] and smoothing width ``w``, ``kfp`` [N m/rad/m]),
    beside the linear spring of that DOF (``ka`` or ``kb``), which is then
    the stiffness inside the gap. Since ``FP(p; -delta) = 2 p - FP(p; delta)``
    exactly, ``(k, kfp, delta)`` and ``(k + 2 kfp, -kfp, -delta)`` are the
    same model: the sign bounds ``kfp, delta >= 0`` pick the physical one.

As an LFT (MATH.md section 1) with the state ``x = [d, d']``, ``M = Ms + Ma``::

    A(th) = [[0, I], [-M^-1 (Ks + Ka), -M^-1 (Ds + Da)]]     affine in the springs
    B1 = [0; M^-1 e_u],  B2 = [0; -M^-1 e_j],  C1 = [I, 0],  C2 = e_(d_j') or e_(d_j)

The outputs are the coordinates ``d`` (measured directly, so a start from
the measured states is possible). The two sections:

* 2 DOF, :func:`section2`: Hodges & Pierce's section (Introduction to
  Structural Dynamics and Aeroelasticity, 2nd ed., sec. 5.5: ``a = -1/5``,
  mass centre ``e = -1/10``, ``mu = 20``, ``r^2 = 6/25``) at ``b = 0.5 m``,
  sea level: ``m = 19.24 kg/m``; ``kh = 2800 N/m/m``, ``ka = 1000 N m/rad/m``
  (uncoupled 12.1 and 29.4 rad/s). At 10 m/s the linear part has a pitch
  mode at 4.57 Hz, 2.4 % damped, and a plunge mode at 1.87 Hz, 11 % damped.
  Cubic damper ``be = 0.5``: it changes the RMS of ``alpha`` by 32 % and of
  ``h`` by 18 %. Freeplay: ``ka = kfp = 500``, ``delta = 0.03 rad``,
  ``w = 0.006 rad``; inside the gap the pitch mode is at 3.1 Hz (and the
  linear section would flutter at 13.2 m/s); against the spring without
  the gap (``delta = 0``) the RMS of ``alpha`` changes by 110 %.
* 3 DOF, :func:`section3`: Karpel's flapped section (NASA CR-3482:
  ``a = -0.4``, ``c = 0.6``, ``x_alpha = 0.2``, ``r_alpha^2 = 0.25``,
  ``r_beta^2 = 0.00625``, ``mu = 40``) at ``b = 0.5 m`` with the flap mass
  centre on the hinge (``x_beta = 0``) and softer springs: ``kh = 5500``
  (fixed), ``ka = 2200``, ``kb = 220``; at 15 m/s modes at 1.88, 5.09 and
  9.89 Hz, 9.3 %, 3.6 % and 3.7 % damped. Cubic damper ``be = 0.05``: the
  RMS of ``beta`` changes by 32 % (``alpha`` 6 %, ``h`` 2.5 %). Freeplay:
  ``kb = kfp = 110``, ``delta = 0.02 rad``, ``w = 0.004 rad``; the RMS of
  ``beta`` changes by 86 % against the spring without the gap.

The data (:func:`section_record`): the multisine from the true initial
state, 4 s at 100 Hz by default, simulated on a grid 16 times finer than
the estimator's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..ase import TypicalSection
from ..ase.aero import quasi_steady_section
from ..models.lft import LFTModel
from ..models.nonlinear import Cubic, Freeplay
from ..models.parametric import AffineMatrix
from ..names import shown
from ..record import Record
from ..simulate import simulate
from .excitation import schroeder_multisine

__all__ = [
    "SECTION2",
    "SECTION2_CUBIC_TRUE",
    "SECTION2_CUBIC_X0",
    "SECTION2_FREEPLAY_TRUE",
    "SECTION2_FREEPLAY_X0",
    "SECTION3",
    "SECTION3_CUBIC_TRUE",
    "SECTION3_CUBIC_X0",
    "SECTION3_FREEPLAY_TRUE",
    "SECTION3_FREEPLAY_X0",
    "SECTION_MODELS",
    "SECTION_NOISE",
    "section2",
    "section3",
    "section_input",
    "section_model",
    "section_record",
    "section_truth",
    "section_x0",
]


#: The 2-DOF section's data: semichord ``b`` [m], elastic axis ``a`` and
#: mass centre offset ``x_alpha`` [semichords], radius of gyration
#: ``r_alpha`` [semichords], mass ratio ``mu``, air density ``rho``
#: [kg/m^3], airspeed ``speed`` [m/s], structural damping ratio ``zeta``,
#: the fixed freeplay smoothing width ``width`` [rad], and the multisine's
#: amplitude [N m/m].
SECTION2: dict[str, float] = {
    "b": 0.5, "a": -0.2, "x_alpha": 0.1, "r_alpha": math.sqrt(0.24), "mu": 20.0,
    "rho": 1.225, "speed": 10.0, "zeta": 0.02, "width": 0.006, "amplitude": 9.0,
}

#: The 3-DOF section's data, as :data:`SECTION2` plus the hinge ``c``, the
#: flap's ``x_beta``, ``r_beta`` [semichords] and the fixed plunge spring ``kh``.
SECTION3: dict[str, float] = {
    "b": 0.5, "a": -0.4, "c": 0.6, "x_alpha": 0.2, "r_alpha": 0.5, "x_beta": 0.0,
    "r_beta": math.sqrt(0.00625), "mu": 40.0, "kh": 5500.0, "rho": 1.225, "speed": 15.0,
    "zeta": 0.02, "width": 0.004, "amplitude": 1.5,
}

#: True parameters: springs [N/m/m], [N m/rad/m]; ``be`` [N m s^3/rad^3/m];
#: ``kfp`` [N m/rad/m]; ``delta`` [rad].
SECTION2_CUBIC_TRUE: dict[str, float] = {"kh": 2800.0, "ka": 1000.0, "be": 0.5}
SECTION2_FREEPLAY_TRUE: dict[str, float] = {"kh": 2800.0, "ka": 500.0, "kfp": 500.0,
                                            "delta": 0.03}
SECTION3_CUBIC_TRUE: dict[str, float] = {"ka": 2200.0, "kb": 220.0, "be": 0.05}
SECTION3_FREEPLAY_TRUE: dict[str, float] = {"ka": 2200.0, "kb": 110.0, "kfp": 110.0,
                                            "delta": 0.02}

#: True initial states [m, rad, m/s, rad/s].
SECTION2_CUBIC_X0: dict[str, float] = {"h": 0.01, "alpha": 0.05, "hdot": 0.0,
                                       "alphadot": 0.5}
SECTION2_FREEPLAY_X0: dict[str, float] = dict(SECTION2_CUBIC_X0)
SECTION3_CUBIC_X0: dict[str, float] = {"h": 0.005, "alpha": 0.02, "beta": 0.05, "hdot": 0.0,
                                       "alphadot": 0.0, "betadot": 1.0}
SECTION3_FREEPLAY_X0: dict[str, float] = dict(SECTION3_CUBIC_X0)

#: Standard deviations of the measurement noise of the families, per output:
#: ``h`` [m], ``alpha`` [rad] (, ``beta`` [rad]).
SECTION_NOISE: dict[str, tuple[float, ...]] = {
    "section2_cubic": (1e-4, 2e-4), "section2_freeplay": (1e-4, 2e-4),
    "section3_cubic": (2e-5, 5e-5, 2e-4), "section3_freeplay": (2e-5, 5e-5, 2e-4),
}

#: The four models: name -> (DOFs, nonlinearity).
SECTION_MODELS: dict[str, tuple[int, str]] = {
    "section2_cubic": (2, "cubic"), "section2_freeplay": (2, "freeplay"),
    "section3_cubic": (3, "cubic"), "section3_freeplay": (3, "freeplay"),
}

_TRUE = {"section2_cubic": SECTION2_CUBIC_TRUE, "section2_freeplay": SECTION2_FREEPLAY_TRUE,
         "section3_cubic": SECTION3_CUBIC_TRUE, "section3_freeplay": SECTION3_FREEPLAY_TRUE}
_X0 = {"section2_cubic": SECTION2_CUBIC_X0, "section2_freeplay": SECTION2_FREEPLAY_X0,
       "section3_cubic": SECTION3_CUBIC_X0, "section3_freeplay": SECTION3_FREEPLAY_X0}

#: Substeps per sample of the fixed-step RK4 that simulates the data.
_REFINE = 64
#: Multisine: base period [s] and the harmonics of 1/period excited.
_PERIOD = 4.0
_HARMONICS = tuple(range(4, 41, 2))


def _structure(data: Mapping[str, float], flap: bool) -> np.ndarray:
    """The structural mass matrix per span of a section's data [kg/m, kg, kg m]."""
    kw: dict[str, Any] = dict(b=data["b"], a=data["a"], x_alpha=data["x_alpha"],
                              r_alpha=data["r_alpha"], omega_h=1.0, omega_alpha=1.0,
                              mu=data["mu"], rho=data["rho"])
    if flap:
        kw.update(c=data["c"], x_beta=data["x_beta"], r_beta=data["r_beta"], omega_beta=1.0)
    return np.asarray(TypicalSection.from_parameters(**kw).mass)


def _lft(data: Mapping[str, float], springs: Sequence[float], free: Mapping[str, int],
         nonlinearity: str, speed: float, name: str) -> LFTModel:
    """Assemble a section's LFT (module docstring).

    ``springs``: the true spring of each DOF (for ``Ds`` and the fixed ones);
    ``free``: parameter name -> DOF of the springs that are parameters; the
    input and the nonlinearity act on the last DOF.
    """
    flap = "c" in data
    Ms = _structure(data, flap)
    n = Ms.shape[0]
    Ma, Da, Ka = quasi_steady_section(data["b"], data["a"], data.get("c"), speed, data["rho"])
    M = Ms + Ma
    Minv = np.linalg.inv(M)
    Ds = np.diag(2.0 * data["zeta"] * np.sqrt(np.asarray(springs) * np.diag(Ms)))
    Kfix = Ka + np.diag([0.0 if j in free.values() else k for j, k in enumerate(springs)])
    z, eye = np.zeros((n, n)), np.eye(n)
    A0 = np.block([[z, eye], [-Minv @ Kfix, -Minv @ (Ds + Da)]])
    terms = {}
    for pname, j in free.items():
        T = np.zeros((2 * n, 2 * n))
        T[n:, j] = -Minv[:, j]
        terms[pname] = T
    j = n - 1
    B = np.concatenate([np.zeros(n), Minv[:, j]])[:, None]
    C2 = np.zeros((1, 2 * n))
    if nonlinearity == "cubic":
        C2[0, n + j] = 1.0
        element: Any = Cubic("be", bounds=(0.0, math.inf))  # a damper dissipates
    elif nonlinearity == "freeplay":
        C2[0, j] = 1.0
        element = Freeplay(data["width"], ("kfp", "delta"))
    else:
        raise ValueError(f"`nonlinearity` must be 'cubic' or 'freeplay', got {nonlinearity!r}.")
    dofs = ["h", "alpha", "beta"][:n]
    return LFTModel(AffineMatrix(A0, terms, name="A"), B1=B, B2=-B,
                    C1=np.hstack([eye, z]), C2=C2, nonlinearity=element,
                    states=[*dofs, *(f"{d}dot" for d in dofs)],
                    inputs=["Mb_in" if flap else "Ma_in"], outputs=dofs, name=name)


def _check_speed(speed: float | None, data: Mapping[str, float]) -> float:
    U = data["speed"] if speed is None else float(speed)
    if not (math.isfinite(U) and U >= 0.0):
        raise ValueError(f"`speed` must be finite and >= 0 [m/s], got {shown(speed)}.")
    return U


def section2(nonlinearity: str = "cubic", *, speed: float | None = None) -> LFTModel:
    """The 2-DOF pitch-plunge section with a nonlinear pitch hinge (module docstring).

    Parameters
    ----------
    nonlinearity : {"cubic", "freeplay"}
        A cubic pitch damper ``q = be alphadot^3`` (parameters ``kh, ka,
        be``) or a freeplay pitch spring ``q = kfp FP(alpha; delta)`` beside
        the linear ``ka`` (parameters ``kh, ka, kfp, delta``).
    speed : float, optional
        Airspeed [m/s]; default ``SECTION2["speed"]`` (10 m/s).

    Returns
    -------
    LFTModel
        States ``h, alpha, hdot, alphadot``; input ``Ma_in`` [N m/m];
        outputs ``h`` [m], ``alpha`` [rad].
    """
    U = _check_speed(speed, SECTION2)
    truth = SECTION2_CUBIC_TRUE  # Ds: the full pitch spring's, in both variants
    return _lft(SECTION2, (truth["kh"], truth["ka"]), {"kh": 0, "ka": 1}, nonlinearity, U,
                f"2-DOF section, {nonlinearity} pitch hinge")


def section3(nonlinearity: str = "cubic", *, speed: float | None = None) -> LFTModel:
    """The 3-DOF plunge-pitch-flap section with a nonlinear flap hinge (module docstring).

    Parameters
    ----------
    nonlinearity : {"cubic", "freeplay"}
        A cubic hinge damper ``q = be betadot^3`` (parameters ``ka, kb,
        be``) or a freeplay hinge spring ``q = kfp FP(beta; delta)`` beside
        the linear ``kb`` (parameters ``ka, kb, kfp, delta``). The plunge
        spring ``SECTION3["kh"]`` is fixed.
    speed : float, optional
        Airspeed [m/s]; default ``SECTION3["speed"]`` (15 m/s).

    Returns
    -------
    LFTModel
        States ``h, alpha, beta, hdot, alphadot, betadot``; input ``Mb_in``
        [N m/m]; outputs ``h`` [m], ``alpha``, ``beta`` [rad].
    """
    U = _check_speed(speed, SECTION3)
    truth = SECTION3_CUBIC_TRUE
    return _lft(SECTION3, (SECTION3["kh"], truth["ka"], truth["kb"]), {"ka": 1, "kb": 2},
                nonlinearity, U, f"3-DOF section, {nonlinearity} flap hinge")


def _name(model_name: str) -> str:
    key = model_name.replace("-", "_")
    if key not in SECTION_MODELS:
        raise ValueError(f"unknown section model {model_name!r}; choose from "
                         f"{list(SECTION_MODELS)}.")
    return key


def section_model(model_name: str, *, speed: float | None = None) -> LFTModel:
    """The section model of a name of :data:`SECTION_MODELS` (``"section2_cubic"`` ...)."""
    dofs, nl = SECTION_MODELS[_name(model_name)]
    return (section2 if dofs == 2 else section3)(nl, speed=speed)


def section_truth(model_name: str) -> dict[str, float]:
    """The true parameters of a section model (a copy of its ``*_TRUE``)."""
    return dict(_TRUE[_name(model_name)])


def section_x0(model_name: str) -> dict[str, float]:
    """The true initial state of a section model (a copy of its ``*_X0``)."""
    return dict(_X0[_name(model_name)])


def section_input(t: np.ndarray, amplitude: float = 1.0) -> np.ndarray:
    """The excitation: a Schroeder-phased multisine of period 4 s, 1-10 Hz.

    ``u(t) = amplitude sqrt(2 / K) sum_k cos(2 pi f_k t + phi_k)`` over the
    ``K = 19`` even harmonics ``f_k = k / 4 s``, ``k = 4, 6, ..., 40``, with
    Schroeder's phases ``phi_k = -pi i (i + 1) / K`` (``i`` the harmonic's
    index), so that its RMS is ``amplitude``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s].
    amplitude : float
        RMS [N m/m].

    Returns
    -------
    ndarray, shape (N,)
    """
    return schroeder_multisine(t, _HARMONICS, _PERIOD, amplitude)


def section_record(model_name: str, noise: float | Sequence[float] = 0.0, seed: int = 0,
                   duration: float = 4.0, n_samples: int = 401,
                   params: Mapping[str, float] | None = None,
                   speed: float | None = None) -> Record:
    """Simulated measurements of a section: the multisine from the true initial state.

    Parameters
    ----------
    model_name : str
        A key of :data:`SECTION_MODELS` (``"section2_cubic"``, ...; hyphens
        are read as underscores).
    noise : float or sequence of float
        Standard deviation of white Gaussian measurement noise, one for all
        outputs or one per output [m, rad]; 0: none
        (:data:`SECTION_NOISE` holds the families' values).
    seed : int
        Seed of the noise.
    duration : float
        [s] (default 4 s, one period of the multisine).
    n_samples : int
        Samples, uniform over ``duration`` (default 401: 100 Hz).
    params : mapping, optional
        Parameters simulated (default the model's ``*_TRUE``).
    speed : float, optional
        Airspeed [m/s] (default the section's).

    Returns
    -------
    Record
        Input ``Ma_in`` or ``Mb_in`` [N m/m] sampled, linear between samples;
        outputs from a fixed-step RK4 at 64 substeps per sample (0.16 ms at
        100 Hz, 16 times finer than the estimator's default grid): within
        1e-9 of the peak output of DOP853 at rtol 1e-10 and some 50 times
        faster (tested against an independent ``solve_ivp``).
    """
    key = _name(model_name)
    model = section_model(key, speed=speed)
    data = SECTION2 if SECTION_MODELS[key][0] == 2 else SECTION3
    t = np.linspace(0.0, float(duration), int(n_samples))
    units = {model.input_names[0]: "N m/m", "h": "m", "alpha": "rad", "beta": "rad"}
    rec = Record(t, section_input(t, data["amplitude"]), inputs=model.input_names,
                 units={k: v for k, v in units.items()
                        if k in (*model.input_names, *model.output_names)},
                 name=key.replace("_", " "))
    sim = simulate(model, dict(params or _TRUE[key]), _X0[key], rec, integrator="RK4",
                   refine=_REFINE)
    noisy = np.any(np.asarray(noise, dtype=float) != 0.0)
    return sim.to_record(noise=noise if noisy else None, seed=seed)
