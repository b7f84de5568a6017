"""Incompressible unsteady aerodynamics: Theodorsen's theory and strip theory.

Everything here produces the generalized aerodynamic force (GAF) matrices
`Q(ik)` that the rational function approximation of MATH.md section 6
(eq. 12) is fitted to.

Conventions (used throughout :mod:`lftid.ase`)
---------------------------------------------
* Harmonic motion ``x(t) = Re(x_hat exp(i omega t))``; reduced frequency
  ``k = omega b / V`` with ``b`` a semichord [m] and ``V`` the airspeed [m/s].
* Typical-section degrees of freedom, Theodorsen's signs: plunge ``h`` [m]
  positive **down**, pitch ``alpha`` [rad] positive **nose up**, flap
  ``beta`` [rad] positive **trailing edge down**. The elastic axis is at
  ``a`` and the flap hinge at ``c`` semichords aft of mid-chord (``-1`` is
  the leading edge, ``+1`` the trailing edge).
* Section loads conjugate to those coordinates: force ``P`` per unit span
  [N/m] positive down, moment ``M_alpha`` about the elastic axis [N m/m]
  positive nose up, hinge moment ``M_beta`` [N m/m] positive trailing edge
  down.
* **GAF normalisation**: the aerodynamic generalized force on the
  generalized coordinates ``xi`` is ``F = q Q(ik) xi`` with
  ``q = rho V^2 / 2`` the dynamic pressure [Pa], so that the aeroelastic
  equation reads ``M xi'' + B xi' + K xi = q Q(ik) xi``. ``Q`` is
  dimensional (units of generalized force per unit ``q`` and per unit
  coordinate).

  MATH.md eq. 13 writes ``KhhB = Khh + q Ahh0`` (Karpel's sign, in which the
  approximated matrix is the negative of the aerodynamic force). An RFA of
  the ``Q`` produced here enters eq. 13 with its sign reversed:
  ``Ai = -fit(Q)_i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import hankel2e

from lftid.ase.modal import ModalModel

__all__ = [
    "GeneralizedAeroForces",
    "Strip",
    "StripTheory",
    "TFunctions",
    "quasi_steady_section",
    "strip_theory",
    "t_functions",
    "theodorsen",
    "theodorsen_section",
]

# Below this reduced frequency the Hankel functions overflow; C(k) -> 1 there
# with an error O(k log k) < 1e-200.
_K_TINY = 1e-200


def theodorsen(k: float | np.ndarray) -> np.ndarray:
    """Theodorsen's function ``C(k) = F + i G``.

    Exact, from Hankel functions of the second kind,
    ``C(k) = H1(k) / (H1(k) + i H0(k))``. ``C(0) = 1`` (quasi-steady limit)
    and ``C(k) -> 1/2`` as ``k -> inf``; for negative ``k``,
    ``C(-k) = conj(C(k))`` (harmonic motion with the opposite sign of time).

    Parameters
    ----------
    k : float or array_like
        Reduced frequency ``omega b / V`` [-], real.

    Returns
    -------
    ndarray, complex, shape of `k`
        ``C(k)``.

    Raises
    ------
    ValueError
        If `k` is not finite or not real.
    """
    k_arr = np.asarray(k)
    if np.iscomplexobj(k_arr):
        raise ValueError("`k` must be real; Theodorsen's function is defined on real k.")
    k_arr = k_arr.astype(float)
    if not np.all(np.isfinite(k_arr)):
        raise ValueError("`k` must be finite.")
    ka = np.abs(k_arr)
    out = np.ones(ka.shape, dtype=complex)
    big = ka > _K_TINY
    if np.any(big):
        # The exponentially scaled Hankel functions share the factor
        # exp(i k), which cancels in the ratio and avoids underflow at large k.
        h1 = hankel2e(1, ka[big])
        h0 = hankel2e(0, ka[big])
        out[big] = h1 / (h1 + 1j * h0)
    return np.where(k_arr < 0, np.conj(out), out)


@dataclass(frozen=True)
class TFunctions:
    """Theodorsen's T-functions of the flap hinge position (NACA Report 496).

    With ``s = sqrt(1 - c^2)`` and ``A = arccos(c)``:

    * ``T1 = -s (2 + c^2) / 3 + c A``
    * ``T2 = c s^2 - s (1 + c^2) A + c A^2``
    * ``T3 = -(1/8 + c^2) A^2 + c s A (7 + 2 c^2) / 4 - s^2 (5 c^2 + 4) / 8``
    * ``T4 = -A + c s``
    * ``T5 = -s^2 - A^2 + 2 c s A``
    * ``T6 = T2``
    * ``T7 = -(1/8 + c^2) A + c s (7 + 2 c^2) / 8``
    * ``T8 = -s (2 c^2 + 1) / 3 + c A``
    * ``T9 = (s^3 / 3 + a T4) / 2``
    * ``T10 = s + A``
    * ``T11 = A (1 - 2 c) + s (2 - c)``
    * ``T12 = s (2 + c) - A (2 c + 1)``
    * ``T13 = (-T7 - (c - a) T1) / 2``
    * ``T14 = 1/16 + a c / 2``

    Attributes
    ----------
    c, a : float
        Hinge and elastic-axis positions [semichords aft of mid-chord].
    T1 ... T14 : float
        The functions.
    """

    c: float
    a: float
    T1: float
    T2: float
    T3: float
    T4: float
    T5: float
    T6: float
    T7: float
    T8: float
    T9: float
    T10: float
    T11: float
    T12: float
    T13: float
    T14: float


def t_functions(c: float, a: float = 0.0) -> TFunctions:
    """Theodorsen's T-functions for a hinge at `c` and elastic axis at `a`.

    Parameters
    ----------
    c : float
        Hinge position [semichords aft of mid-chord], ``-1 <= c <= 1``.
    a : float, optional
        Elastic-axis position [semichords aft of mid-chord]; only ``T9``,
        ``T13`` and ``T14`` depend on it.

    Returns
    -------
    TFunctions
        See :class:`TFunctions` for the closed forms.

    Raises
    ------
    ValueError
        If `c` is outside [-1, 1] or either argument is not finite.
    """
    c = float(c)
    a = float(a)
    if not (np.isfinite(c) and -1.0 <= c <= 1.0):
        raise ValueError(f"`c` must lie in [-1, 1] (semichords from mid-chord); got {c}.")
    if not np.isfinite(a):
        raise ValueError(f"`a` must be finite; got {a}.")
    s = np.sqrt(1.0 - c * c)
    A = np.arccos(c)
    T1 = -s * (2.0 + c * c) / 3.0 + c * A
    T2 = c * s * s - s * (1.0 + c * c) * A + c * A * A
    T3 = -(0.125 + c * c) * A * A + 0.25 * c * s * A * (7.0 + 2.0 * c * c) - 0.125 * s * s * (
        5.0 * c * c + 4.0
    )
    T4 = -A + c * s
    T5 = -s * s - A * A + 2.0 * c * s * A
    T7 = -(0.125 + c * c) * A + 0.125 * c * s * (7.0 + 2.0 * c * c)
    T8 = -s * (2.0 * c * c + 1.0) / 3.0 + c * A
    T9 = 0.5 * (s**3 / 3.0 + a * T4)
    T10 = s + A
    T11 = A * (1.0 - 2.0 * c) + s * (2.0 - c)
    T12 = s * (2.0 + c) - A * (2.0 * c + 1.0)
    T13 = 0.5 * (-T7 - (c - a) * T1)
    T14 = 1.0 / 16.0 + 0.5 * a * c
    return TFunctions(
        c, a, T1, T2, T3, T4, T5, T2, T7, T8, T9, T10, T11, T12, T13, T14
    )


def _section_terms(b: float, a: float, c: float | None):
    """Matrices of Theodorsen's section loads, split by physical origin.

    For ``x = [h, alpha, beta]`` and harmonic motion (NACA Report 496)::

        f = -rho b^2 (Mn x'' + V Bn x' + V^2 Kn x) - 2 pi rho V b C(k) R (V s1 + s2 d/dt) x

    (noncirculatory apparent mass, damping and stiffness; circulatory part
    through the downwash at the three-quarter chord ``s1 . x V + s2 . x'``
    and its lever arms ``R``). Returned with ``b`` set to the section's.
    """
    if c is None:
        Mn = np.array([[np.pi, -np.pi * a * b], [-np.pi * a * b, np.pi * b * b * (0.125 + a * a)]])
        Bn = np.array([[0.0, np.pi], [0.0, np.pi * b * (0.5 - a)]])
        Kn = np.zeros((2, 2))
        R = np.array([1.0, -b * (a + 0.5)])
        s1 = np.array([0.0, 1.0])
        s2 = np.array([1.0, b * (0.5 - a)])
        return Mn, Bn, Kn, R, s1, s2
    T = t_functions(c, a)
    pi = np.pi
    Mn = np.array(
        [
            [pi, -pi * a * b, -T.T1 * b],
            [-pi * a * b, pi * b * b * (0.125 + a * a), -(T.T7 + (c - a) * T.T1) * b * b],
            [-T.T1 * b, 2.0 * T.T13 * b * b, -T.T3 * b * b / pi],
        ]
    )
    Bn = np.array(
        [
            [0.0, pi, -T.T4],
            [0.0, pi * b * (0.5 - a), (T.T1 - T.T8 - (c - a) * T.T4 + 0.5 * T.T11) * b],
            [0.0, (-2.0 * T.T9 - T.T1 + T.T4 * (a - 0.5)) * b, -T.T4 * T.T11 * b / (2.0 * pi)],
        ]
    )
    Kn = np.array(
        [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, T.T4 + T.T10],
            [0.0, 0.0, (T.T5 - T.T4 * T.T10) / pi],
        ]
    )
    R = np.array([1.0, -b * (a + 0.5), b * T.T12 / (2.0 * pi)])
    s1 = np.array([0.0, 1.0, T.T10 / pi])
    s2 = np.array([1.0, b * (0.5 - a), b * T.T11 / (2.0 * pi)])
    return Mn, Bn, Kn, R, s1, s2


def quasi_steady_section(b: float, a: float, c: float | None, speed: float,
                         rho: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quasi-steady Theodorsen loads ``f = -(Ma d'' + Da d' + Ka d)`` per unit span.

    Theodorsen's section loads (NACA Report 496) with ``C(k) = 1``: the
    noncirculatory apparent mass ``rho b^2 Mn``, damping ``rho b^2 U Bn`` and
    stiffness ``rho b^2 U^2 Kn``, and the circulatory lift ``2 pi rho U b``
    times the three-quarter-chord downwash ``U s1 . d + s2 . d'`` acting
    through the lever arms ``R``.

    Parameters
    ----------
    b : float
        Semichord [m].
    a : float
        Elastic axis [semichords aft of mid-chord].
    c : float or None
        Flap hinge [semichords aft of mid-chord]; None for the 2-DOF section.
    speed : float
        Airspeed ``U`` [m/s].
    rho : float
        Air density [kg/m^3].

    Returns
    -------
    Ma, Da, Ka : ndarray, shape (ndof, ndof)
        Apparent mass [kg/m ...], aerodynamic damping and stiffness, in the
        DOF order ``[h, alpha(, beta)]``; loads ``[P, M_alpha(, M_beta)]``
        (force down, moment nose up about the elastic axis, hinge moment
        trailing edge down).
    """
    Mn, Bn, Kn, R, s1, s2 = _section_terms(b, a, c)
    circ = 2.0 * np.pi * rho * speed * b
    Ma = rho * b * b * Mn
    Da = rho * b * b * speed * Bn + circ * np.outer(R, s2)
    Ka = rho * b * b * speed * speed * Kn + circ * speed * np.outer(R, s1)
    return Ma, Da, Ka


def theodorsen_section(
    k: float | np.ndarray, b: float, a: float, c: float | None = None
) -> np.ndarray:
    """Typical-section aerodynamic matrix ``Q(ik)`` of Theodorsen's theory.

    Loads per unit span ``[P, M_alpha, M_beta] = q Q(ik) [h, alpha, beta]``
    (module conventions: ``h`` down, ``alpha`` nose up, ``beta`` trailing
    edge down; ``P`` down, moments about the elastic axis and the hinge), with
    ``q = rho V^2 / 2`` and ``k = omega b / V`` based on this section's
    semichord. With ``x`` the coordinates and ``C = C(k)``::

        Q = 2 [k^2 Mn - i k b Bn - b^2 Kn - 2 pi b C R (s1 + i (k/b) s2)^T]

    where ``Mn, Bn, Kn`` are the noncirculatory apparent-mass, damping and
    stiffness matrices (divided by ``rho b^2``), ``R`` the lever arms of the
    circulatory lift and ``s1, s2`` the three-quarter-chord downwash
    coefficients, all in closed form with the T-functions of
    :func:`t_functions`. ``Q`` has no singularity at ``k = 0``, where it is
    the steady (thin-aerofoil) stiffness.

    Parameters
    ----------
    k : float or array_like, shape (nk,)
        Reduced frequencies ``omega b / V`` [-], with `b` this section's.
    b : float
        Semichord [m].
    a : float
        Elastic axis [semichords aft of mid-chord].
    c : float, optional
        Hinge position [semichords aft of mid-chord]; None: no flap
        (2-DOF section ``[h, alpha]``).

    Returns
    -------
    ndarray, complex, shape (3, 3) or (2, 2), or (nk, 3, 3) / (nk, 2, 2)
        ``Q(ik)``: entry ``[i, j]`` is the load ``i`` per unit ``q`` and per
        unit coordinate ``j``; units [-] (P/h), [m] (P/alpha, M/h), [m^2]
        (moments per angle).

    Raises
    ------
    ValueError
        For a non-positive `b`, or `a`, `c` out of range.
    """
    b = float(b)
    if not (np.isfinite(b) and b > 0.0):
        raise ValueError(f"`b` (semichord) must be positive; got {b}.")
    a = float(a)
    if not np.isfinite(a):
        raise ValueError(f"`a` must be finite; got {a}.")
    scalar = np.ndim(k) == 0
    k_arr = np.atleast_1d(np.asarray(k, dtype=float))
    if k_arr.ndim != 1:
        raise ValueError(f"`k` must be a scalar or 1-D; got shape {np.shape(k)}.")
    Mn, Bn, Kn, R, s1, s2 = _section_terms(b, a, c)
    C = theodorsen(k_arr)
    kk = k_arr[:, None, None]
    Q = 2.0 * (
        kk**2 * Mn
        - 1j * kk * b * Bn
        - b * b * Kn
        - 2.0 * np.pi * b * C[:, None, None] * R[None, :, None]
        * (s1[None, None, :] + 1j * (kk / b) * s2[None, None, :])
    )
    return Q[0] if scalar else Q


@dataclass(frozen=True)
class Strip:
    """One aerodynamic strip of a strip-theory model.

    The strip's motion is read from named rows of the modal model's mode
    shapes (:class:`~lftid.ase.modal.ModeShapes`): ``h = plunge_sign *
    row(plunge)``, ``alpha = pitch_sign * row(pitch)``, ``beta = flap_sign *
    row(flap)``. The default signs suit the beam models of
    :mod:`lftid.ase.structure` for a right wing along +y (x aft, z up):
    ``h = -uz``, ``alpha = +ry``, ``beta = +`` hinge rotation about +y.

    Attributes
    ----------
    width : float
        Spanwise width [m].
    b : float
        Local semichord [m].
    a : float
        Reference axis (where `plunge` and `pitch` are read) [semichords aft
        of mid-chord].
    plunge, pitch : str
        Point names of the vertical displacement and the pitch rotation at
        the reference axis.
    flap : str or None
        Point name of the flap rotation relative to the section; None: no
        flap on this strip.
    c : float or None
        Hinge position [semichords aft of mid-chord]; required with `flap`.
    plunge_sign, pitch_sign, flap_sign : float
        Factors from the structural to Theodorsen's signs.
    """

    width: float
    b: float
    a: float
    plunge: str
    pitch: str
    flap: str | None = None
    c: float | None = None
    plunge_sign: float = -1.0
    pitch_sign: float = 1.0
    flap_sign: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.width) and self.width > 0):
            raise ValueError(f"`width` must be positive; got {self.width}.")
        if not (np.isfinite(self.b) and self.b > 0):
            raise ValueError(f"`b` must be positive; got {self.b}.")
        if (self.flap is None) != (self.c is None):
            raise ValueError("`flap` and `c` must be given together (a flap needs its hinge).")
        if self.c is not None and not -1.0 <= self.c <= 1.0:
            raise ValueError(f"`c` must lie in [-1, 1]; got {self.c}.")


@dataclass(frozen=True)
class GeneralizedAeroForces:
    """Tabulated generalized aerodynamic forces ``Q(ik)``.

    Rows and columns are ordered ``[structural modes, control modes]``; rows
    of the control modes are the generalized hinge moments. ``F = q Q xi``
    with ``k = omega b_ref / V`` (module conventions).

    Attributes
    ----------
    k : ndarray, shape (nk,)
        Reduced frequencies [-], increasing.
    Q : ndarray, complex, shape (nk, n + nc, n + nc)
        GAF matrices, reduced frequency along axis 0.
    b_ref : float
        Reference semichord of `k` [m].
    mode_names, control_names : tuple of str
        Names of the ``n`` structural and ``nc`` control modes.
    """

    k: np.ndarray
    Q: np.ndarray
    b_ref: float
    mode_names: tuple[str, ...]
    control_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        k = np.asarray(self.k, dtype=float)
        Q = np.asarray(self.Q, dtype=complex)
        nt = len(self.mode_names) + len(self.control_names)
        if k.ndim != 1 or k.size < 1:
            raise ValueError("`k` must be a non-empty 1-D array.")
        if np.any(np.diff(k) <= 0):
            raise ValueError("`k` must be strictly increasing.")
        if Q.shape != (k.size, nt, nt):
            raise ValueError(
                f"`Q` has shape {Q.shape}; expected ({k.size}, {nt}, {nt}) for {k.size} "
                f"reduced frequencies and {nt} modes."
            )
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "Q", Q)

    @property
    def n_modes(self) -> int:
        return len(self.mode_names)

    @property
    def Qhh(self) -> np.ndarray:
        """Structural-to-structural block, shape (nk, n, n)."""
        n = self.n_modes
        return self.Q[:, :n, :n]

    @property
    def Qhc(self) -> np.ndarray:
        """Forces on the structural modes from the control modes, (nk, n, nc)."""
        n = self.n_modes
        return self.Q[:, :n, n:]

    @property
    def Qh(self) -> np.ndarray:
        """Rows of the structural modes, ``[Qhh Qhc]``, shape (nk, n, n + nc) (eq. 12)."""
        return self.Q[:, : self.n_modes, :]

    @property
    def Qc(self) -> np.ndarray:
        """Generalized hinge moments (control-mode rows), shape (nk, nc, n + nc)."""
        return self.Q[:, self.n_modes :, :]


@dataclass(frozen=True)
class StripTheory:
    """Strip theory with Theodorsen's section loads over a modal model.

    ``Q(ik) = sum_s width_s T_s^T Q_s(i k b_s / b_ref) T_s`` where ``T_s``
    (3 x (n + nc)) maps the modal coordinates to the strip's ``[h, alpha,
    beta]`` and ``Q_s`` is :func:`theodorsen_section` with the strip's
    ``b, a, c``. This is the rectangle rule on the given strips, with no
    three-dimensional (tip) correction.

    Calling the object evaluates ``Q`` exactly at any reduced frequency;
    :meth:`table` tabulates it.

    Attributes
    ----------
    modal : ModalModel
        Supplies the mode-shape rows named by the strips.
    strips : tuple of Strip
    b_ref : float
        Reference semichord of the reduced frequency [m].
    """

    modal: ModalModel
    strips: tuple[Strip, ...]
    b_ref: float
    _T: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        strips = tuple(self.strips)
        if not strips:
            raise ValueError("`strips` is empty.")
        for s in strips:
            if not isinstance(s, Strip):
                raise TypeError(f"`strips` must hold Strip objects; got {type(s).__name__}.")
        if not (np.isfinite(self.b_ref) and self.b_ref > 0):
            raise ValueError(f"`b_ref` must be positive; got {self.b_ref}.")
        pts = self.modal.points
        T_all = []
        for s in strips:
            names = [s.plunge, s.pitch] + ([s.flap] if s.flap is not None else [])
            for nm in names:
                if nm not in pts:
                    raise ValueError(
                        f"strip point {nm!r} is not among the modal model's points."
                    )
            rows = [s.plunge_sign * pts.full_row(s.plunge), s.pitch_sign * pts.full_row(s.pitch)]
            if s.flap is not None:
                rows.append(s.flap_sign * pts.full_row(s.flap))
            T_all.append(np.array(rows))
        object.__setattr__(self, "strips", strips)
        object.__setattr__(self, "b_ref", float(self.b_ref))
        object.__setattr__(self, "_T", T_all)

    @property
    def n_total(self) -> int:
        return self.modal.n_modes + self.modal.n_controls

    def __call__(self, k: float | np.ndarray) -> np.ndarray:
        """``Q(ik)``, shape (n + nc, n + nc), or (nk, n + nc, n + nc) for an array `k`."""
        scalar = np.ndim(k) == 0
        k_arr = np.atleast_1d(np.asarray(k, dtype=float))
        nt = self.n_total
        Q = np.zeros((k_arr.size, nt, nt), dtype=complex)
        for s, T in zip(self.strips, self._T, strict=True):
            Qs = theodorsen_section(k_arr * (s.b / self.b_ref), s.b, s.a, s.c)
            Q += s.width * np.einsum("ri,krs,sj->kij", T, Qs, T)
        return Q[0] if scalar else Q

    def qhh(self, k: float | np.ndarray) -> np.ndarray:
        """Structural block ``Qhh(ik)``, shape (n, n) or (nk, n, n)."""
        n = self.modal.n_modes
        return self(k)[..., :n, :n]

    def table(self, k: Sequence[float] | np.ndarray) -> GeneralizedAeroForces:
        """Tabulate ``Q`` at the reduced frequencies `k` (increasing) [-]."""
        k_arr = np.asarray(k, dtype=float)
        if k_arr.ndim != 1:
            raise ValueError(f"`k` must be 1-D; got shape {k_arr.shape}.")
        return GeneralizedAeroForces(
            k=k_arr,
            Q=self(k_arr),
            b_ref=self.b_ref,
            mode_names=self.modal.mode_names,
            control_names=self.modal.control_names,
        )


def strip_theory(
    modal: ModalModel,
    strips: Sequence[Strip],
    k: Sequence[float] | np.ndarray,
    *,
    b_ref: float,
) -> GeneralizedAeroForces:
    """Generalized aerodynamic forces of a modal model by strip theory.

    Parameters
    ----------
    modal : ModalModel
        Structural and control modes, with the points named by `strips`.
    strips : sequence of Strip
        The aerodynamic strips (see :class:`Strip` for their signs).
    k : array_like, shape (nk,)
        Reduced frequencies ``omega b_ref / V`` [-], increasing.
    b_ref : float
        Reference semichord [m].

    Returns
    -------
    GeneralizedAeroForces
        ``Q(ik)`` with ``F = q Q xi`` (module conventions), rows and columns
        ``[structural, control]``.
    """
    return StripTheory(modal, tuple(strips), b_ref).table(k)

