"""Flutter analysis: p-k and k methods on ``Q(ik)``, and state-space root loci.

All three report damping with one convention: ``g = 2 Re(p) / |p|`` for a
root ``p = sigma + i omega`` [rad/s], which is ``-2 zeta`` and agrees to
first order with the classical V-g damping ``2 sigma / omega``; positive
``g`` is unstable, and real roots (divergence) stay bounded (``g = +-2``).
Frequencies are ``|omega| / (2 pi)`` [Hz]. The aeroelastic equation is that
of :mod:`lftid.ase.aero`: ``M xi'' + B xi' + K xi = q Q(ik) xi`` with
``q = rho V^2 / 2`` and ``k = omega b / V``.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize
from matplotlib.figure import Figure
from scipy.interpolate import CubicSpline

__all__ = ["FlutterResult", "flutter", "k_method", "pk_flutter"]


@dataclass(frozen=True, eq=False)
class FlutterResult:
    """Damping and frequency of the aeroelastic roots against airspeed.

    Attributes
    ----------
    speeds : ndarray, shape (ns,) or (ns, nb)
        Airspeeds [m/s]; per branch (2-D) for the k method.
    damping : ndarray, shape (ns, nb)
        ``g = 2 Re(p)/|p|`` of each tracked branch (positive: unstable).
    frequency : ndarray, shape (ns, nb)
        ``|Im p| / (2 pi)`` [Hz].
    eigenvalues : ndarray, complex, shape (ns, nb)
        The roots ``p`` [rad/s] (upper half-plane representatives).
    flutter_speed : float
        First speed at which a branch's damping crosses the threshold
        upwards, interpolated or refined [m/s]; NaN if none does.
    flutter_frequency : float
        Frequency of that branch there [Hz]; NaN if none.
    flutter_mode : int or None
        Index of the branch that goes unstable.
    rho : float
        Air density [kg/m^3].
    method : str
        ``"pk"``, ``"k"`` or ``"state-space"``.
    message : str
        What was found, in words.
    """

    speeds: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    eigenvalues: np.ndarray
    flutter_speed: float
    flutter_frequency: float
    flutter_mode: int | None
    rho: float
    method: str
    message: str

    @property
    def found(self) -> bool:
        """Whether an instability was found in the speed range."""
        return bool(np.isfinite(self.flutter_speed))

    @property
    def omega(self) -> np.ndarray:
        """Frequencies [rad/s], shape (ns, nb)."""
        return 2.0 * np.pi * self.frequency

    @property
    def flutter_omega(self) -> float:
        """Flutter frequency [rad/s] (NaN if none)."""
        return 2.0 * np.pi * self.flutter_frequency

    def plot(self, labels: Sequence[str] | None = None, title: str | None = None):
        """V-g and V-f diagrams.

        Uses :class:`matplotlib.figure.Figure` directly (no pyplot state), so
        it works with any backend, Agg included.

        Parameters
        ----------
        labels : sequence of str, optional
            One label per branch.
        title : str, optional

        Returns
        -------
        matplotlib.figure.Figure
        """
        fig = Figure(figsize=(7.0, 6.0))
        ax_g, ax_f = fig.subplots(2, 1, sharex=True)
        nb = self.damping.shape[1]
        V = self.speeds if self.speeds.ndim == 2 else np.repeat(self.speeds[:, None], nb, axis=1)
        for j in range(nb):
            lab = labels[j] if labels is not None and j < len(labels) else f"branch {j + 1}"
            (line,) = ax_g.plot(V[:, j], self.damping[:, j], label=lab)
            ax_f.plot(V[:, j], self.frequency[:, j], color=line.get_color())
        ax_g.axhline(0.0, color="k", lw=0.8)
        if self.found:
            ax_g.plot([self.flutter_speed], [0.0], "ko", ms=6)
            ax_f.plot([self.flutter_speed], [self.flutter_frequency], "ko", ms=6)
            ax_g.set_title(
                f"flutter: V = {self.flutter_speed:.4g} m/s, f = {self.flutter_frequency:.4g} Hz"
                if title is None
                else title
            )
        elif title is not None:
            ax_g.set_title(title)
        ax_g.set_ylabel("damping g = 2 Re(p)/|p|")
        ax_f.set_ylabel("frequency [Hz]")
        ax_f.set_xlabel("airspeed V [m/s]")
        ax_g.legend(fontsize="small")
        ax_g.grid(True, alpha=0.3)
        ax_f.grid(True, alpha=0.3)
        fig.tight_layout()
        return fig


# ----------------------------------------------------------------- helpers --
def _damping(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p)
    mag = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(mag > 0, 2.0 * p.real / np.where(mag > 0, mag, 1.0), 0.0)
    return np.where(np.isnan(mag), np.nan, g)


def _speeds(speeds, allow_zero: bool) -> np.ndarray:
    V = np.asarray(speeds, dtype=float)
    if V.ndim != 1 or V.size < 2:
        raise ValueError("`speeds` must be a 1-D array of at least two airspeeds.")
    if not np.all(np.isfinite(V)) or np.any(np.diff(V) <= 0):
        raise ValueError("`speeds` must be finite and strictly increasing.")
    if (V[0] < 0) if allow_zero else (V[0] <= 0):
        raise ValueError(f"`speeds` must be {'non-negative' if allow_zero else 'positive'}.")
    return V


def _positive(x, name: str) -> float:
    x = float(x)
    if not (np.isfinite(x) and x > 0):
        raise ValueError(f"`{name}` must be positive; got {x}.")
    return x


def _q_function(Q, n: int, extrapolate: bool) -> Callable[[float], np.ndarray]:
    """Normalise the aerodynamic argument of the p-k and k methods to ``k -> (n, n)``."""
    if hasattr(Q, "qhh") and callable(Q.qhh):  # StripTheory: exact
        f = Q.qhh
    elif hasattr(Q, "Qhh") and hasattr(Q, "k"):  # GeneralizedAeroForces: table
        return _q_function((Q.k, Q.Qhh), n, extrapolate)
    elif callable(Q):
        f = Q
    elif isinstance(Q, tuple) and len(Q) == 2:
        kt = np.asarray(Q[0], dtype=float)
        Qt = np.asarray(Q[1], dtype=complex)
        if kt.ndim != 1 or kt.size < 2 or np.any(np.diff(kt) <= 0):
            raise ValueError("`Q`: the table's k must be 1-D, increasing, with 2+ values.")
        if Qt.shape != (kt.size, n, n):
            raise ValueError(
                f"`Q`: the table's matrices have shape {Qt.shape}; expected ({kt.size}, {n}, {n})."
            )
        spline = CubicSpline(kt, Qt, axis=0)
        lo, hi = kt[0], kt[-1]

        def f(k: float) -> np.ndarray:
            if not extrapolate and not (lo - 1e-12 <= k <= hi * (1 + 1e-12)):
                raise ValueError(
                    f"`Q`: reduced frequency k = {k:.4g} is outside the table [{lo:.4g}, "
                    f"{hi:.4g}]; widen the table, restrict `speeds`, or pass extrapolate=True."
                )
            return spline(k)

        return f
    else:
        raise TypeError(
            "`Q` must be a callable k -> Q(ik), a (k, Q) table, a GeneralizedAeroForces or a "
            f"StripTheory; got {type(Q).__name__}."
        )
    q0 = np.asarray(f(0.5))
    if q0.shape != (n, n):
        raise ValueError(f"`Q(k)` returns shape {q0.shape}; expected ({n}, {n}).")
    return f


def _first_crossing(g: np.ndarray, thr: float) -> int | None:
    """Index i of the first upward crossing ``g[i-1] < thr <= g[i]``."""
    ok = np.isfinite(g)
    for i in range(1, g.size):
        if ok[i - 1] and ok[i] and g[i - 1] < thr <= g[i]:
            return i
    return None


def _summarise(V, P, thr, refine_fn, method, rho) -> FlutterResult:
    """Find the first crossing over all branches and build the result."""
    P = np.asarray(P)
    g = _damping(P)
    freq = np.abs(P.imag) / (2.0 * np.pi)
    best = (np.inf, np.nan, None)
    starts_unstable = []
    for j in range(P.shape[1]):
        if np.isfinite(g[0, j]) and g[0, j] >= thr:
            starts_unstable.append(j)
        i = _first_crossing(g[:, j], thr)
        if i is None:
            continue
        Vj = V[:, j] if V.ndim == 2 else V
        w = (thr - g[i - 1, j]) / (g[i, j] - g[i - 1, j])
        Vf = Vj[i - 1] + w * (Vj[i] - Vj[i - 1])
        pf = P[i - 1, j] + w * (P[i, j] - P[i - 1, j])
        if refine_fn is not None:
            try:
                Vf, pf = refine_fn(j, i, Vf, pf)
            except (ValueError, RuntimeError) as exc:
                warnings.warn(
                    f"flutter refinement failed ({exc}); keeping the interpolated point.",
                    RuntimeWarning,
                    stacklevel=3,
                )
        if Vf < best[0]:
            best = (Vf, abs(pf.imag) / (2.0 * np.pi), j)
    Vf, ff, jf = best
    if jf is None:
        msg = "no damping crossing in the speed range"
        Vf, ff = np.nan, np.nan
    else:
        kind = "divergence" if ff < 1e-6 * max(1.0, np.nanmax(freq)) else "flutter"
        msg = f"{kind} of branch {jf} at V = {Vf:.6g} m/s, f = {ff:.6g} Hz"
    if starts_unstable:
        msg += f"; branches {starts_unstable} are unstable at the first speed"
    return FlutterResult(
        speeds=V, damping=g, frequency=freq, eigenvalues=P,
        flutter_speed=float(Vf), flutter_frequency=float(ff), flutter_mode=jf,
        rho=float(rho), method=method, message=msg,
    )


# --------------------------------------------------------------------- p-k --
def pk_flutter(
    M: np.ndarray,
    B: np.ndarray | None,
    K: np.ndarray,
    Q,
    b: float,
    rho: float,
    speeds: Sequence[float] | np.ndarray,
    *,
    tol: float = 1e-9,
    max_iter: int = 100,
    k_min: float = 1e-4,
    refine: bool = True,
    damping_threshold: float = 0.0,
    extrapolate: bool = False,
) -> FlutterResult:
    """Flutter by the p-k method (Hassig) on ``Q(ik)``.

    At each airspeed and for each branch (one per structural mode, started
    at its natural frequency and continued from the previous speed), solve::

        [M p^2 + (B - q (b/V) Q_I(k)/k) p + (K - q Q_R(k))] xi = 0

    with ``Q = Q_R + i Q_I`` and iterate ``k = Im(p) b / V`` to a fixed
    point. At zero damping this is exact (``p = i omega``). The flutter
    point is then refined by root finding on the branch's damping.

    Parameters
    ----------
    M, B, K : array_like, shape (n, n)
        Generalized mass, viscous damping (None: zero) and stiffness.
    Q : callable, tuple, GeneralizedAeroForces or StripTheory
        ``Q(k) -> (n, n)`` complex (exact); or a table ``(k, Q)`` with ``Q``
        of shape (nk, n, n), interpolated by cubic splines in ``k``; or a
        :class:`~lftid.ase.aero.GeneralizedAeroForces` (its ``Qhh``,
        interpolated) or :class:`~lftid.ase.aero.StripTheory` (its exact
        ``qhh``).
    b : float
        Reference semichord of ``k`` [m].
    rho : float
        Air density [kg/m^3].
    speeds : array_like, shape (ns,)
        Airspeeds [m/s], positive and increasing.
    tol : float
        Convergence tolerance on ``k`` (relative to ``max(k, 1)``).
    max_iter : int
        Iterations per root.
    k_min : float
        Floor of ``k`` in ``Q_I/k`` (non-oscillatory roots) [-].
    refine : bool
        Refine the flutter point by root finding (else interpolate linearly
        between the bracketing speeds).
    damping_threshold : float
        Damping ``g`` that defines the instability (0: neutral stability).
    extrapolate : bool
        Allow a table to be evaluated outside its ``k`` range.

    Returns
    -------
    FlutterResult
        Branches in the order of the modes' natural frequencies.

    Notes
    -----
    Each branch takes, at every iteration, the root nearest its previous
    value; as in any p-k code, two branches can end on the same root where
    roots come close (check ``eigenvalues`` if a branch looks odd).
    """
    M, B, K = _structural_matrices(M, B, K)
    n = M.shape[0]
    b = _positive(b, "b")
    rho = _positive(rho, "rho")
    V = _speeds(speeds, allow_zero=False)
    pk = _PK(M, B, K, _q_function(Q, n, extrapolate), b, rho, tol, max_iter, k_min)
    P, conv = pk.branches(V)
    if not conv.all():
        bad = sorted({int(j) for j in np.nonzero(~conv)[1]})
        warnings.warn(f"p-k iteration did not converge for branches {bad} at some speeds.",
                      RuntimeWarning, stacklevel=2)

    def refine_fn(j: int, i: int, Vf: float, pf: complex) -> tuple[float, complex]:
        return pk.crossing(V, P, j, i, damping_threshold)

    return _summarise(V, P, damping_threshold, refine_fn if refine else None, "pk", rho)


def _structural_matrices(M: np.ndarray, B: np.ndarray | None, K: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M``, ``B`` (zero for None) and ``K`` as float (n, n) arrays, checked."""
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    if M.shape != (n, n):
        raise ValueError(f"`M` must be square; got shape {M.shape}.")
    K = np.asarray(K, dtype=float)
    if K.shape != (n, n):
        raise ValueError(f"`K` has shape {K.shape}; expected ({n}, {n}).")
    B = np.zeros((n, n)) if B is None else np.asarray(B, dtype=float)
    if B.shape != (n, n):
        raise ValueError(f"`B` has shape {B.shape}; expected ({n}, {n}).")
    return M, B, K


@dataclass(frozen=True, eq=False)
class _PK:
    """The p-k problem: ``[M p^2 + (B - q (b/V) Q_I/k) p + (K - q Q_R)] xi = 0``."""

    M: np.ndarray
    B: np.ndarray
    K: np.ndarray
    Qf: Callable[[float], np.ndarray]
    b: float
    rho: float
    tol: float
    max_iter: int
    k_min: float
    Minv: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Minv", np.linalg.inv(self.M))

    def roots(self, Vs: float, k: float) -> np.ndarray:
        """Eigenvalues [rad/s] of the first-order form at airspeed ``Vs`` with ``Q(ik)``."""
        n = self.M.shape[0]
        q = 0.5 * self.rho * Vs * Vs
        kk = max(k, self.k_min)
        Qk = np.asarray(self.Qf(kk))
        Ke = self.K - q * Qk.real
        Be = self.B - q * (self.b / Vs) * Qk.imag / kk
        Z, I = np.zeros((n, n)), np.eye(n)
        A = np.block([[Z, I], [-self.Minv @ Ke, -self.Minv @ Be]])
        return np.linalg.eigvals(A)

    def solve(self, Vs: float, p0: complex) -> tuple[complex, bool]:
        """The root near ``p0`` with a consistent ``k = |Im p| b / V``; whether it converged."""
        # Fixed point k = F(k) = |Im p(k)| b / V. Plain iteration converges
        # linearly and slowly for heavily damped roots; secant steps on
        # F(k) - k take over after the first iterations.
        p = complex(p0)
        k = abs(p.imag) * self.b / Vs
        hist: list[tuple[float, float]] = []
        for it in range(self.max_iter):
            ev = self.roots(Vs, k)
            ev = ev[ev.imag >= -1e-9 * np.max(np.abs(ev))]
            p_new = complex(ev[np.argmin(np.abs(ev - p))])
            F = abs(p_new.imag) * self.b / Vs
            r = F - k
            if abs(r) <= self.tol * max(k, 1.0):
                return p_new, True
            hist.append((k, r))
            k_next = F
            if it >= 2:
                (k0, r0), (k1, r1) = hist[-2], hist[-1]
                if r1 != r0:
                    ks = k1 - r1 * (k1 - k0) / (r1 - r0)
                    if np.isfinite(ks) and ks >= 0.0:
                        k_next = ks
            p, k = p_new, k_next
        return p, False

    def branches(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roots ``P`` (ns, n) of every branch over the speeds, each started at its mode."""
        n = self.M.shape[0]
        lam = np.sort(np.real(scipy.linalg.eigvals(self.K, self.M)))
        w0 = np.sqrt(np.clip(lam, 0.0, None))
        P = np.zeros((V.size, n), dtype=complex)
        conv = np.ones((V.size, n), dtype=bool)
        for j in range(n):
            p = 1j * max(w0[j], 1e-6)
            for i, Vs in enumerate(V):
                p, ok = self.solve(Vs, p)
                P[i, j] = p
                conv[i, j] = ok
        return P, conv

    def crossing(self, V: np.ndarray, P: np.ndarray, j: int, i: int,
                 threshold: float) -> tuple[float, complex]:
        """Speed and root where branch ``j``'s damping crosses ``threshold`` in ``V[i-1:i+1]``."""
        def p_at(Vs: float) -> complex:
            w = (Vs - V[i - 1]) / (V[i] - V[i - 1])
            guess = P[i - 1, j] + w * (P[i, j] - P[i - 1, j])
            return self.solve(Vs, guess)[0]

        def f(Vs: float) -> float:
            return float(_damping(p_at(Vs))) - threshold

        Vr = scipy.optimize.brentq(f, V[i - 1], V[i], xtol=1e-10 * V[i], rtol=1e-12)
        return Vr, p_at(Vr)


# ----------------------------------------------------------------------- k --
def k_method(
    M: np.ndarray,
    K: np.ndarray,
    Q,
    b: float,
    rho: float,
    k: Sequence[float] | np.ndarray,
    *,
    refine: bool = True,
    extrapolate: bool = False,
) -> FlutterResult:
    """Flutter by the k (V-g) method: the structural damping needed for harmonic motion.

    For each reduced frequency, ``[K (1 + i g) - omega^2 (M + rho b^2 Q(ik) / (2 k^2))] xi = 0``
    is a linear eigenproblem in ``lambda = (1 + i g) / omega^2``; each root
    gives ``omega``, the required damping ``g`` and ``V = omega b / k``.
    Flutter is where a branch's ``g`` crosses zero upwards as ``k``
    decreases; there it coincides with the p-k result, by a different
    computation. Viscous damping is not included.

    Parameters
    ----------
    M, K : array_like, shape (n, n)
    Q : as for :func:`pk_flutter`
    b, rho : float
        Reference semichord [m] and density [kg/m^3].
    k : array_like, shape (nk,)
        Positive reduced frequencies (any order; swept from high to low).
    refine : bool
        Refine the crossing by root finding in ``k``.
    extrapolate : bool
        As for :func:`pk_flutter`.

    Returns
    -------
    FlutterResult
        ``speeds`` of shape (nk, n) (one speed per branch and ``k``);
        ``damping`` is the required structural damping ``g`` (positive:
        unstable); ``eigenvalues`` are ``omega (g/2 + i sqrt(1 - g^2/4))``,
        which carry that ``g`` in the module's convention (not true roots).
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    K = np.asarray(K, dtype=float)
    if M.shape != (n, n) or K.shape != (n, n):
        raise ValueError("`M` and `K` must be square and of the same size.")
    b = _positive(b, "b")
    rho = _positive(rho, "rho")
    ks = np.sort(np.asarray(k, dtype=float).reshape(-1))[::-1]
    if ks.size < 2 or ks[-1] <= 0 or not np.all(np.isfinite(ks)):
        raise ValueError("`k` must hold at least two positive reduced frequencies.")
    if np.any(np.diff(ks) == 0):
        raise ValueError("`k` repeats values.")
    Qf = _q_function(Q, n, extrapolate)
    Kinv = np.linalg.inv(K)

    def eig(kk: float) -> np.ndarray:
        A = Kinv @ (M + rho * b * b * np.asarray(Qf(kk)) / (2.0 * kk * kk))
        return np.linalg.eigvals(A)

    lam = np.zeros((ks.size, n), dtype=complex)
    lam[0] = eig(ks[0])[np.argsort(-eig(ks[0]).real)]  # low frequency first
    for i in range(1, ks.size):
        ev = eig(ks[i])
        cost = np.abs(ev[None, :] - lam[i - 1][:, None]) / np.abs(lam[i - 1][:, None])
        _, col = scipy.optimize.linear_sum_assignment(cost)
        lam[i] = ev[col]

    def to_roots(lm: np.ndarray, kk):
        re = lm.real
        # Re(lambda) <= 0 has no real frequency: no harmonic solution there.
        with np.errstate(invalid="ignore", divide="ignore"):
            omega = np.where(re > 0, 1.0 / np.sqrt(np.abs(re)), np.nan)
            g = np.where(re > 0, lm.imag / re, np.nan)
        return omega, g, omega * b / kk

    omega, g, Vk = to_roots(lam, ks[:, None])
    # Express as roots p with the k method's g as damping: g = 2 Re p / |p|.
    s = np.clip(g / 2.0, -1.0, 1.0)
    P = omega * (s + 1j * np.sqrt(1.0 - s * s))

    def refine_fn(j, i, Vf, pf):
        def gk(kk):
            ev = eig(kk)
            w = (kk - ks[i - 1]) / (ks[i] - ks[i - 1])
            guess = lam[i - 1, j] + w * (lam[i, j] - lam[i - 1, j])
            lm = ev[np.argmin(np.abs(ev - guess))]
            return lm

        def f(kk):
            lm = gk(kk)
            return lm.imag / lm.real

        kr = scipy.optimize.brentq(f, ks[i], ks[i - 1], xtol=1e-12, rtol=1e-12)
        om = 1.0 / np.sqrt(gk(kr).real)
        return om * b / kr, 1j * om

    res = _summarise(Vk, P, 0.0, refine_fn if refine else None, "k", rho)
    # The summary's damping is 2 Re p/|p| = g by construction (|g| <= 2).
    return res


# -------------------------------------------------------------- state space --
def _call_system(system: Callable, V: float, rho: float) -> np.ndarray:
    return np.asarray(system(V, rho) if _takes_rho(system) else system(V), dtype=float)


def _takes_rho(system: Callable) -> bool:
    try:
        sig = inspect.signature(system)
    except (TypeError, ValueError):
        return False
    try:
        sig.bind(1.0, 1.0)
    except TypeError:
        return False
    return True


def flutter(
    system: Callable,
    rho: float,
    speeds: Sequence[float] | np.ndarray,
    *,
    n_modes: int | None = None,
    track: bool = True,
    refine: bool = True,
    damping_threshold: float = 0.0,
) -> FlutterResult:
    """Flutter from the eigenvalues of a state matrix ``A(V)`` against airspeed.

    The oscillatory eigenvalues of ``A`` at the first speed (upper
    half-plane, lowest frequencies first) start the branches; at each next
    speed every branch takes the eigenvalue closest to its linear
    extrapolation (an optimal assignment, so two branches never share a
    root). The flutter speed is the first upward crossing of the damping
    threshold, refined by root finding on the branch's damping.

    Parameters
    ----------
    system : callable
        ``system(V) -> A`` or ``system(V, rho) -> A`` (called with `rho`
        when it accepts two positional arguments): the state matrix
        [1/s], shape (nx, nx), at airspeed ``V`` [m/s], e.g. the assembled
        ASE model of MATH.md eq. 13 at dynamic pressure ``rho V^2 / 2``.
    rho : float
        Air density [kg/m^3].
    speeds : array_like, shape (ns,)
        Airspeeds [m/s], non-negative and increasing.
    n_modes : int, optional
        Number of branches to track (default: every oscillatory root at the
        first speed).
    track : bool
        Follow branches by continuity (default). False: at every speed take
        the `n_modes` upper-half-plane roots of lowest frequency, in order
        of frequency (no tracking; branches may swap where roots cross).
    refine : bool
        Refine the crossing by root finding along the tracked branch (else,
        and always with ``track=False``, linear interpolation).
    damping_threshold : float
        Damping ``g`` that defines the instability.

    Returns
    -------
    FlutterResult
    """
    rho = _positive(rho, "rho")
    V = _speeds(speeds, allow_zero=True)
    A0 = _call_system(system, V[0], rho)
    if A0.ndim != 2 or A0.shape[0] != A0.shape[1]:
        raise ValueError(f"`system(V)` must return a square matrix; got shape {A0.shape}.")

    def upper(A: np.ndarray) -> np.ndarray:
        ev = np.linalg.eigvals(A)
        scale = max(np.max(np.abs(ev)), 1.0)
        return ev[ev.imag >= -1e-9 * scale]

    ev0 = upper(A0)
    scale0 = max(np.max(np.abs(ev0)), 1.0)
    osc = ev0[ev0.imag > 1e-8 * scale0]
    osc = osc[np.argsort(osc.imag)]
    if osc.size == 0:
        raise ValueError("`system(V)` has no oscillatory eigenvalues at the first speed.")
    if n_modes is not None:
        if not isinstance(n_modes, (int, np.integer)) or not 1 <= n_modes <= osc.size:
            raise ValueError(f"`n_modes` must be in 1..{osc.size}; got {n_modes!r}.")
        osc = osc[:n_modes]
    nb = osc.size
    P = np.zeros((V.size, nb), dtype=complex)
    P[0] = osc
    for i in range(1, V.size):
        ev = upper(_call_system(system, V[i], rho))
        if ev.size < nb:
            raise ValueError(f"at V = {V[i]} the state matrix has fewer roots than branches.")
        if not track:
            P[i] = ev[np.argsort(np.abs(ev.imag), kind="stable")][:nb]
            continue
        pred = P[i - 1] if i == 1 else P[i - 1] + (P[i - 1] - P[i - 2]) * (
            (V[i] - V[i - 1]) / (V[i - 1] - V[i - 2])
        )
        cost = np.abs(ev[None, :] - pred[:, None])
        _, col = scipy.optimize.linear_sum_assignment(cost)
        P[i] = ev[col]

    def refine_fn(j, i, Vf, pf):
        def p_at(Vs):
            w = (Vs - V[i - 1]) / (V[i] - V[i - 1])
            guess = P[i - 1, j] + w * (P[i, j] - P[i - 1, j])
            ev = upper(_call_system(system, Vs, rho))
            return ev[np.argmin(np.abs(ev - guess))]

        def f(Vs):
            return float(_damping(p_at(Vs))) - damping_threshold

        Vr = scipy.optimize.brentq(f, V[i - 1], V[i], xtol=1e-10 * max(V[i], 1.0), rtol=1e-12)
        return Vr, p_at(Vr)

    use_refine = refine and track
    return _summarise(V, P, damping_threshold, refine_fn if use_refine else None, "state-space",
                      rho)
