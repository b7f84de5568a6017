"""The longitudinal short-period mode, with process noise: the filter error test cases.

::

    alpha' = Za alpha + q + Zd de            (+ F_alpha w, process noise)
    q'     = Ma alpha + Mq q + Md de (+ Ma3 alpha^3)
    y      = [alpha, q]

the classical two-state approximation of the short-period motion at
constant airspeed (Jategaonkar, *Flight Vehicle System Identification*,
2nd ed., ch. 5, the test case of the filter error method: turbulence as
white process noise on ``alpha'``). States ``alpha`` [rad] (angle of
attack perturbation) and ``q`` [rad/s] (pitch rate); input ``de`` [rad]
(elevator); ``Za`` [1/s], ``Ma`` [1/s^2], ``Mq`` [1/s], ``Zd`` [1/s],
``Md`` [1/s^2]; ``Ma3`` [1/(s^2 rad^2)].

Three variants:

* :func:`short_period`, linear, a :class:`~lftid.StateSpaceModel`:
  ``Ma = -6 1/s^2``: 0.45 Hz, damping 0.38 (a transport aircraft's order);
* :func:`short_period_cubic`, an :class:`~lftid.LFTModel` with the cubic
  element ``Ma3 alpha^3`` (``Cubic`` on ``p = alpha``) in the loop: the
  moment curve stiffens (``Ma3 < 0``) at large ``alpha``; at the data's
  peak of about 0.1 rad the cubic moment is a fifth of the linear one;
* :func:`short_period` with :data:`SHORT_PERIOD_UNSTABLE_TRUE`: statically
  unstable (``Ma = +4 1/s^2 > Za Mq``), a real pole at ``+0.41 1/s``
  (doubling in 1.7 s). Its data are flown in closed loop under a digital
  stability augmentation that feeds back the measured ``alpha`` and ``q``
  (:func:`stabilised_short_period` is its continuous counterpart), the
  record holding the elevator the airframe saw; output error simulates
  the open-loop model on it.

The data (:func:`short_period_record`): a Schroeder multisine on the
elevator (the pilot's command for the unstable variant), 0.1-1.5 Hz, RMS
0.02 rad (1.1 deg; 0.06 rad for the cubic variant), 10 s at 50 Hz,
simulated with process noise by
:func:`lftid.simulate_noise.simulate_realizations` (the unstable variant,
a linear plant in a sampled loop: exactly, at the samples) and white
measurement noise of :data:`SHORT_PERIOD_NOISE`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import expm

from ..estimation.filter_error.gain import sampled_system
from ..models.lft import LFTModel
from ..models.nonlinear import Cubic
from ..models.parametric import AffineMatrix
from ..models.statespace import StateSpaceModel
from ..record import Record
from ..simulate_noise import simulate_realizations
from .excitation import schroeder_multisine

__all__ = [
    "SHORT_PERIOD_CUBIC_TRUE",
    "SHORT_PERIOD_GAINS",
    "SHORT_PERIOD_NOISE",
    "SHORT_PERIOD_TRUE",
    "SHORT_PERIOD_UNSTABLE_TRUE",
    "SHORT_PERIOD_X0",
    "short_period",
    "short_period_cubic",
    "short_period_input",
    "short_period_record",
    "short_period_records",
    "stabilised_short_period",
]

#: True parameters of the linear, stable variant.
SHORT_PERIOD_TRUE: dict[str, float] = {"Za": -1.4, "Ma": -6.0, "Mq": -1.8, "Zd": -0.12,
                                       "Md": -9.0}
#: Statically unstable: ``Ma > Za Mq`` (2.52 1/s^2), one real pole at +0.41 1/s.
SHORT_PERIOD_UNSTABLE_TRUE: dict[str, float] = {**SHORT_PERIOD_TRUE, "Ma": 4.0}
#: The cubic variant: ``Ma3`` [1/(s^2 rad^2)] stiffening.
SHORT_PERIOD_CUBIC_TRUE: dict[str, float] = {**SHORT_PERIOD_TRUE, "Ma3": -120.0}
#: Stability augmentation of the unstable variant's experiment, ``de = dc - Ka alpha -
#: Kq q`` [rad/rad, rad/(rad/s)]: closed-loop poles at 3.5 rad/s, damping 0.74.
SHORT_PERIOD_GAINS: dict[str, float] = {"Ka": -1.2, "Kq": -0.2}
#: Trimmed initial state [rad, rad/s].
SHORT_PERIOD_X0: dict[str, float] = {"alpha": 0.0, "q": 0.0}
#: Standard deviations of the measurement noise: ``alpha`` [rad], ``q`` [rad/s].
SHORT_PERIOD_NOISE: tuple[float, float] = (1e-3, 2e-3)

_PERIOD = 10.0
_HARMONICS = tuple(range(1, 16))
_AMPLITUDE = 0.02
#: The cubic variant's RMS [rad]: large enough that alpha reaches 0.1 rad.
_AMPLITUDE_CUBIC = 0.06
#: Substeps per sample of the simulation (5 ms at 50 Hz; |lambda| h < 0.02).
_REFINE = 4

_VARIANTS = ("linear", "cubic", "unstable")


def short_period() -> StateSpaceModel:
    """The linear short-period model (module docstring) as a state-space model.

    Returns
    -------
    StateSpaceModel
        States ``alpha`` [rad], ``q`` [rad/s]; input ``de`` [rad]; outputs
        ``alpha``, ``q``; parameters ``Za, Ma, Mq, Zd, Md``.
    """
    return StateSpaceModel({"alpha": "Za*alpha + q + Zd*de",
                            "q": "Ma*alpha + Mq*q + Md*de"},
                           {"alpha": "alpha", "q": "q"}, inputs=["de"],
                           parameters=["Za", "Ma", "Mq", "Zd", "Md"], name="short period")


def short_period_cubic() -> LFTModel:
    """The short-period model with ``Ma3 alpha^3`` in the pitching moment, as an LFT.

    ``A(Za, Ma, Mq)`` and ``B1(Zd, Md)`` affine; the loop ``p = alpha``,
    ``q_loop = Ma3 p^3`` entering ``q'``.

    Returns
    -------
    LFTModel
        States, input and outputs as :func:`short_period`; parameters
        ``Za, Ma, Mq, Zd, Md, Ma3``.
    """
    A = AffineMatrix([[0.0, 1.0], [0.0, 0.0]],
                     {"Za": [[1, 0], [0, 0]], "Ma": [[0, 0], [1, 0]], "Mq": [[0, 0], [0, 1]]},
                     name="A")
    B1 = AffineMatrix([[0.0], [0.0]], {"Zd": [[1], [0]], "Md": [[0], [1]]}, name="B1")
    return LFTModel(A, B1=B1, B2=[[0.0], [1.0]], C1=np.eye(2), C2=[[1.0, 0.0]],
                    nonlinearity=Cubic("Ma3"), states=["alpha", "q"], inputs=["de"],
                    outputs=["alpha", "q"], name="short period, cubic")


def short_period_input(t: np.ndarray, amplitude: float = _AMPLITUDE) -> np.ndarray:
    """The elevator multisine: harmonics 1-15 of 0.1 Hz, Schroeder phases, RMS ``amplitude``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s].
    amplitude : float
        RMS [rad].

    Returns
    -------
    ndarray, shape (N,)
    """
    return schroeder_multisine(t, _HARMONICS, _PERIOD, amplitude)


def stabilised_short_period(gains: Mapping[str, float] | None = None) -> StateSpaceModel:
    """The short-period model in closed loop, ``de = dc - Ka alpha - Kq q``.

    The unstable airframe under a continuous stability augmentation of the
    true state: the pilot's command ``dc`` [rad] is the input, ``alpha`` and
    ``q`` are fed back (gains :data:`SHORT_PERIOD_GAINS`, fixed), and the
    elevator ``de`` the airframe sees is an output. The case's records come
    from the digital loop of :func:`short_period_records`, which feeds back
    the measurements instead; this model is its noise-free continuous
    counterpart (the two agree to first order in the sample interval).

    Returns
    -------
    StateSpaceModel
        States ``alpha``, ``q``; input ``dc``; outputs ``alpha``, ``q``,
        ``de``; parameters as :func:`short_period`.
    """
    de = "(dc - Ka*alpha - Kq*q)"
    return StateSpaceModel({"alpha": f"Za*alpha + q + Zd*{de}",
                            "q": f"Ma*alpha + Mq*q + Md*{de}"},
                           {"alpha": "alpha", "q": "q", "de": de}, inputs=["dc"],
                           parameters=["Za", "Ma", "Mq", "Zd", "Md"],
                           constants=dict(gains or SHORT_PERIOD_GAINS),
                           name="short period, stabilised")


def short_period_records(n_records: int = 1, *, variant: str = "linear",
                         process_noise: float = 0.0,
                         noise: float | Sequence[float] | None = SHORT_PERIOD_NOISE,
                         seed: int | None = 0, n_samples: int = 501, duration: float = 10.0,
                         params: Mapping[str, float] | None = None,
                         feedback: str = "measured", refine: int = _REFINE,
                         noise_at_samples: str | None = None) -> list[Record]:
    """Independent simulated records of a variant (:func:`short_period_record`).

    Record ``i`` is realization ``i`` of
    :func:`~lftid.simulate_noise.simulate_realizations`: the same whatever
    ``n_records``. A realization whose state became non-finite is left out.
    ``feedback`` (unstable variant): what its stability augmentation feeds
    back, the measured ``alpha`` and ``q`` (``"measured"``) or, to show why
    that matters, the true state (``"true"``; see
    :func:`_digital_loop_records`). ``refine``: the stochastic RK4 steps per
    sample of the open-loop variants (the unstable one is sampled exactly).
    ``noise_at_samples`` (open-loop variants): the process noise added at
    the samples only, the motion between them noise-free, with the
    covariance of the linear part (``"linear"``) or of the Jacobian at the
    sample's state (``"local"``; :func:`_noise_at_samples_records`), instead
    of white within every interval (None).
    """
    if variant not in _VARIANTS:
        raise ValueError(f"unknown short-period `variant` {variant!r}; choose one of "
                         f"{_VARIANTS}.")
    truth = {"linear": SHORT_PERIOD_TRUE, "cubic": SHORT_PERIOD_CUBIC_TRUE,
             "unstable": SHORT_PERIOD_UNSTABLE_TRUE}[variant]
    t = np.linspace(0.0, float(duration), int(n_samples))
    units = {"de": "rad", "alpha": "rad", "q": "rad/s"}
    name = f"short period ({variant})"
    sd = np.zeros(2) if noise is None else np.broadcast_to(np.asarray(noise, dtype=float), (2,))
    if variant == "unstable":
        return _digital_loop_records(n_records, dict(params or truth), t, float(process_noise),
                                     sd, seed, feedback, units, name)
    if feedback != "measured":
        raise ValueError("`feedback` applies to the unstable variant (the others fly open loop).")
    model = short_period_cubic() if variant == "cubic" else short_period()
    amplitude = _AMPLITUDE_CUBIC if variant == "cubic" else _AMPLITUDE
    rec = Record(t, short_period_input(t, amplitude), inputs=["de"], units=units, name=name)
    if noise_at_samples is not None:
        if noise_at_samples not in ("linear", "local"):
            raise ValueError(f"`noise_at_samples` must be None, 'linear' or 'local', got "
                             f"{noise_at_samples!r}.")
        return _noise_at_samples_records(n_records, dict(params or truth), rec,
                                         float(process_noise), sd, seed, int(refine),
                                         noise_at_samples == "local")
    sims = simulate_realizations(model, dict(params or truth), SHORT_PERIOD_X0, rec,
                                 process_noise={"alpha": float(process_noise)},
                                 measurement_noise=sd if np.any(sd != 0.0) else None,
                                 n_realizations=n_records, seed=seed, refine=int(refine))
    return [sim.to_record() for sim in sims if sim.success]


def _digital_loop_records(n_records: int, params: Mapping[str, float], t: np.ndarray,
                          process_noise: float, noise: np.ndarray, seed: int | None,
                          feedback: str, units: Mapping[str, str], name: str) -> list[Record]:
    """The unstable variant flown with a digital stability augmentation.

    At each sample the flight control computer reads the sensors (``alpha``
    and ``q`` with their measurement noise) and holds
    ``de_k = dc_k - Ka y_alpha,k - Kq y_q,k`` until the next one. The plant is
    linear, so it is sampled exactly: ``x_{k+1} = Phi x_k + Gam de_k + w_k``
    with ``Phi = expm(A h)``, ``Gam`` the held input's integral and ``w_k ~
    N(0, Qd)``, ``Qd`` by Van Loan's integral, the discrete model the filter
    error method assumes. The record holds ``de``, held between samples.

    What is fed back matters to an estimator that treats ``de`` as a known
    input: the sensors' signals are in the data, the true state is not. An
    elevator computed from the true state (``feedback="true"``, which no
    real system can do) carries information on the state that the
    measurements lack, and its correlation with the filter's innovations
    biases every estimate that takes it as given, by an amount that does not
    shrink with the record (measured: docs/filter-error.md).
    """
    if feedback not in ("measured", "true"):
        raise ValueError(f"`feedback` must be 'measured' or 'true', got {feedback!r}.")
    h = float(t[1] - t[0])
    A = np.array([[params["Za"], 1.0], [params["Ma"], params["Mq"]]])
    B = np.array([params["Zd"], params["Md"]])
    Phi, Qd = sampled_system(A, np.diag([process_noise, 0.0]), h)
    aug = np.zeros((3, 3))  # expm([[A, B], [0, 0]] h) holds Gam = int_0^h expm(A s) ds B
    aug[:2, :2], aug[:2, 2] = A, B
    Gam = expm(aug * h)[:2, 2]
    lam, vec = np.linalg.eigh(Qd)
    root = vec * np.sqrt(np.clip(lam, 0.0, None))  # Qd = root root'
    gain = np.array([SHORT_PERIOD_GAINS["Ka"], SHORT_PERIOD_GAINS["Kq"]])
    dc = short_period_input(t)
    x0 = np.array([SHORT_PERIOD_X0["alpha"], SHORT_PERIOD_X0["q"]])
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_records):
        w = rng.standard_normal((t.size, 2)) @ root.T
        v = rng.standard_normal((t.size, 2)) * noise
        x, X, de = x0.copy(), np.empty((t.size, 2)), np.empty(t.size)
        for k in range(t.size):
            X[k] = x
            de[k] = dc[k] - gain @ (x + v[k] if feedback == "measured" else x)
            x = Phi @ x + Gam * de[k] + w[k]
        out.append(Record(t, de[:, None], X + v, inputs=["de"], outputs=["alpha", "q"],
                          units=units, name=name, interpolation="zoh"))
    return out


def _noise_at_samples_records(n_records: int, params: Mapping[str, float], rec: Record,
                              process_noise: float, noise: np.ndarray, seed: int | None,
                              refine: int, local: bool = False) -> list[Record]:
    """Open-loop records whose process noise enters at the samples only.

    ``x_{k+1} = Phi_k(x_k) + w_k``: ``Phi_k`` the noise-free model (the
    cubic term included where ``params`` holds ``Ma3``) over ``[t_k,
    t_{k+1}]`` by ``refine`` classical RK4 steps, the elevator linear
    between samples; ``w_k ~ N(0, Qd_k)``, ``Qd_k`` the Van Loan covariance
    of white noise of intensity ``process_noise`` on ``alpha'`` over one
    interval through the linear part (the same at every sample), or with
    ``local`` through the Jacobian at ``x_k`` (``Ma + 3 Ma3 alpha_k^2`` in
    place of ``Ma``): the state-dependent covariance that noise acting
    within the interval has, to first order. For a linear plant both are
    the data the filter error method assumes (to the RK4 error). The
    standard normal draws are the same for both, so that only the
    covariance differs. Realization ``i`` draws from the ``i``-th child of
    ``seed``'s :class:`numpy.random.SeedSequence`.
    """
    t, de = rec.t, rec.u[:, 0]
    h = float(t[1] - t[0])
    Za, Ma, Mq = params["Za"], params["Ma"], params["Mq"]
    Zd, Md, Ma3 = params["Zd"], params["Md"], params.get("Ma3", 0.0)
    Fm = np.diag([process_noise, 0.0])

    def root_of(stiffness: float) -> np.ndarray:  # Qd = root root'
        A = np.array([[Za, 1.0], [stiffness, Mq]])
        lam, vec = np.linalg.eigh(sampled_system(A, Fm, h)[1])
        return vec * np.sqrt(np.clip(lam, 0.0, None))

    root = root_of(Ma)

    def f(x: np.ndarray, u: float) -> np.ndarray:
        a, q = x
        return np.array([Za * a + q + Zd * u, Ma * a + Ma3 * a ** 3 + Mq * q + Md * u])

    x0 = np.array([SHORT_PERIOD_X0["alpha"], SHORT_PERIOD_X0["q"]])
    out = []
    for child in np.random.SeedSequence(seed).spawn(n_records):
        rng = np.random.default_rng(child)
        e = rng.standard_normal((t.size, 2))
        v = rng.standard_normal((t.size, 2)) * noise
        x, X = x0.copy(), np.empty((t.size, 2))
        for k in range(t.size):
            X[k] = x
            if k + 1 == t.size:
                break
            rk = root_of(Ma + 3.0 * Ma3 * x[0] ** 2) if local and process_noise else root
            du = (de[k + 1] - de[k]) / refine
            hs = h / refine
            for i in range(refine):
                u0 = de[k] + i * du
                k1 = f(x, u0)
                k2 = f(x + 0.5 * hs * k1, u0 + 0.5 * du)
                k3 = f(x + 0.5 * hs * k2, u0 + 0.5 * du)
                k4 = f(x + hs * k3, u0 + du)
                x = x + hs / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            x = x + rk @ e[k]
        if np.all(np.isfinite(X)):
            out.append(Record(t, de[:, None], X + v, inputs=["de"], outputs=["alpha", "q"],
                              units=rec.units, name=rec.name))
    return out


def short_period_record(noise: float | Sequence[float] | None = SHORT_PERIOD_NOISE,
                        seed: int = 0, n_samples: int = 501, duration: float = 10.0,
                        params: Mapping[str, float] | None = None, *,
                        process_noise: float = 0.0, variant: str = "linear") -> Record:
    """Simulated measurements of a short-period variant with process noise on ``alpha'``.

    The linear and cubic variants are flown open loop on the elevator
    multisine; the unstable one in closed loop, a digital stability
    augmentation holding ``de = dc - Ka alpha_m - Kq q_m`` over each sample
    from the measured ``alpha_m, q_m`` (the multisine as the pilot's command
    ``dc``), its record holding the elevator deflection the airframe saw as
    the input ``de``: the data stay bounded, the open-loop model driven by
    them does not.

    Parameters
    ----------
    noise : float or sequence of 2 floats, optional
        Standard deviations of white measurement noise on ``alpha`` [rad]
        and ``q`` [rad/s]; 0 or None: none. The elevator is recorded exactly.
    seed : int
        Seed of both noises (:func:`~lftid.simulate_noise.simulate_stochastic`).
    n_samples, duration : int, float
        Uniform samples over ``duration`` [s] (default 501 over 10 s: 50 Hz).
    params : mapping, optional
        Parameters simulated (default: the variant's true ones).
    process_noise : float
        Intensity ``F_alpha`` of the white process noise on ``alpha'``
        [rad / sqrt(s)]; 0: none (output error's ideal).
    variant : {"linear", "cubic", "unstable"}

    Returns
    -------
    Record
        Input ``de`` [rad], linear between samples (held over each sample
        for the unstable variant); outputs ``alpha`` [rad], ``q`` [rad/s].

    Raises
    ------
    ValueError
        For an unknown variant, or where the simulation diverged.
    """
    recs = short_period_records(1, variant=variant, process_noise=process_noise, noise=noise,
                                seed=seed, n_samples=n_samples, duration=duration,
                                params=params)
    if not recs:
        raise ValueError("the simulation diverged (the state became non-finite); lower "
                         "`process_noise`.")
    return recs[0]
