"""Modal data of an aeroservoelastic model: generalized matrices and mode shapes.

The structural half of MATH.md section 6: the generalized mass, damping and
stiffness ``Mhh, Bhh, Khh`` of the ``n`` structural modes ``xi``, the mass
coupling ``Mhc`` to the ``nc`` control modes (a unit deflection of each
control surface), and the rows ``Phi_yh, Phi_yc`` of both at named points
that sensors (eqs. 14-17) and local nonlinear elements (eq. 18) refer to.
The equation of motion, with ``dc`` the control deflections, is::

    Mhh xi'' + Bhh xi' + Khh xi + Mhc dc'' = (generalized aerodynamic forces)
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from lftid.names import check_names

__all__ = ["ModalModel", "ModeShapes", "structural_damping"]


@dataclass(frozen=True, eq=False)
class ModeShapes(Mapping):
    """Rows of the structural and control mode shapes at named points.

    A point is one scalar degree of freedom (a displacement component, a
    rotation, a hinge rotation), named freely; the beam builder of
    :mod:`lftid.ase.structure` names them ``"<node>.<dof>"`` with ``dof`` in
    ``ux, uy, uz, rx, ry, rz`` and uses the hinge's own name for a hinge
    rotation. The displacement of point ``j`` is ``h[j] @ xi + c[j] @ dc``.

    It is a read-only mapping ``name -> (h_row, c_row)``.

    Attributes
    ----------
    names : tuple of str, length npts
    h : ndarray, shape (npts, n)
        Structural mode rows (``Phi_yh`` of eqs. 14-17).
    c : ndarray, shape (npts, nc)
        Control mode rows (``Phi_yc``).
    """

    names: tuple[str, ...]
    h: np.ndarray
    c: np.ndarray
    _index: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = tuple(str(nm) for nm in self.names)
        h = np.atleast_2d(np.asarray(self.h, dtype=float))
        c = np.asarray(self.c, dtype=float)
        if c.ndim == 1 and c.size == 0:
            c = np.zeros((len(names), 0))
        if h.shape[0] != len(names):
            raise ValueError(f"`h` has {h.shape[0]} rows; there are {len(names)} point names.")
        if c.ndim != 2 or c.shape[0] != len(names):
            raise ValueError(f"`c` has shape {c.shape}; expected ({len(names)}, nc).")
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(c))):
            raise ValueError("mode shapes must be finite.")
        if len(set(names)) != len(names):
            dup = sorted({nm for nm in names if names.count(nm) > 1})
            raise ValueError(f"point names repeat: {dup}.")
        h.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "_index", {nm: i for i, nm in enumerate(names)})

    @classmethod
    def from_dict(
        cls, rows: Mapping[str, object], n_modes: int, n_controls: int
    ) -> ModeShapes:
        """Build from ``name -> (h_row, c_row)`` or ``name -> h_row`` (no control part)."""
        names, H, C = [], [], []
        for nm, val in rows.items():
            if isinstance(val, tuple) and len(val) == 2:
                hr, cr = val
            else:
                hr, cr = val, np.zeros(n_controls)
            hr = np.asarray(hr, dtype=float).reshape(-1)
            cr = np.asarray(cr, dtype=float).reshape(-1)
            if hr.size != n_modes or cr.size != n_controls:
                raise ValueError(
                    f"`points[{nm!r}]` has rows of length ({hr.size}, {cr.size}); expected "
                    f"({n_modes}, {n_controls})."
                )
            names.append(nm)
            H.append(hr)
            C.append(cr)
        return cls(
            tuple(names),
            np.array(H).reshape(len(names), n_modes),
            np.array(C).reshape(len(names), n_controls),
        )

    def __getitem__(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        i = self._index[name]
        return self.h[i], self.c[i]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def full_row(self, name: str) -> np.ndarray:
        """``[h_row, c_row]`` of a point, shape (n + nc,)."""
        h, c = self[name]
        return np.concatenate([h, c])

    def rows(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Stacked rows ``(H (len, n), C (len, nc))`` of several points."""
        missing = [nm for nm in names if nm not in self._index]
        if missing:
            raise ValueError(f"unknown point names {missing}.")
        idx = [self._index[nm] for nm in names]
        return self.h[idx], self.c[idx]

    def select_modes(self, modes: Sequence[int]) -> ModeShapes:
        """The same points for a subset of the structural modes."""
        return ModeShapes(self.names, self.h[:, list(modes)], self.c)


def _square(x, n: int | None, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"`{name}` must be a square matrix; got shape {arr.shape}.")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"`{name}` is {arr.shape[0]}x{arr.shape[1]}; expected {n}x{n}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite entries.")
    return arr


def structural_damping(
    M: np.ndarray, K: np.ndarray, g: float | Sequence[float]
) -> np.ndarray:
    """Viscous damping matrix equivalent to structural damping `g`, mode by mode.

    Structural (hysteretic) damping ``i g_j K`` in mode ``j`` dissipates, at
    that mode's resonance ``omega_j``, the same energy as a viscous damper
    ``g_j omega_j m_j`` (damping ratio ``zeta_j = g_j / 2``). With the
    mass-normalised modes ``Phi`` of ``(K, M)`` this is::

        B = M Phi diag(g_j omega_j) Phi^T M

    which for modal (diagonal) matrices is ``B = diag(g_j omega_j m_j)``.
    Rigid-body modes (``omega_j = 0``) get no damping.

    Parameters
    ----------
    M, K : ndarray, shape (n, n)
        Mass and (symmetric) stiffness matrices.
    g : float or sequence of float, length n
        Structural damping coefficient [-], one for all modes or one per
        mode in order of increasing frequency.

    Returns
    -------
    ndarray, shape (n, n)
        Damping matrix ``B`` [units of ``M`` per second].
    """
    M = _square(M, None, "M")
    n = M.shape[0]
    K = _square(K, n, "K")
    g_arr = np.asarray(g, dtype=float)
    if g_arr.ndim == 0:
        g_arr = np.full(n, float(g_arr))
    if g_arr.shape != (n,):
        raise ValueError(f"`g` has {g_arr.size} values; there are {n} modes.")
    lam, Phi = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    omega = np.sqrt(np.clip(lam, 0.0, None))
    MP = M @ Phi
    return MP @ np.diag(g_arr * omega) @ MP.T


@dataclass(frozen=True, eq=False)
class ModalModel:
    """Generalized structural matrices, control-mode coupling and mode shapes.

    Parameters
    ----------
    Mhh : array_like, shape (n, n)
        Generalized mass, symmetric positive definite.
    Khh : array_like, shape (n, n)
        Generalized stiffness.
    Bhh : array_like, shape (n, n), optional
        Generalized viscous damping; zeros if omitted. See
        :meth:`from_structural_damping` for structural damping ``g``.
    Mhc : array_like, shape (n, nc), optional
        Inertial coupling of the structural modes with the control modes
        (``Phi_h^T M Phi_c``); zeros of shape (n, 0) if omitted.
    mode_names : sequence of str, optional
        Names of the ``n`` modes; ``xi1 .. xin`` by default.
    control_names : sequence of str, optional
        Names of the ``nc`` control modes; ``dc1 ..`` by default.
    points : ModeShapes or mapping, optional
        Mode-shape rows at named points: a :class:`ModeShapes`, or a mapping
        ``name -> (h_row (n,), c_row (nc,))`` (or ``name -> h_row`` when
        ``nc = 0``).

    Raises
    ------
    ValueError
        For inconsistent shapes, non-finite entries or a mass matrix that is
        not symmetric positive definite.
    """

    Mhh: np.ndarray
    Khh: np.ndarray
    Bhh: np.ndarray | None = None
    Mhc: np.ndarray | None = None
    mode_names: Sequence[str] | None = None
    control_names: Sequence[str] | None = None
    points: ModeShapes | Mapping | None = None

    def __post_init__(self) -> None:
        M = _square(self.Mhh, None, "Mhh")
        n = M.shape[0]
        if n == 0:
            raise ValueError("`Mhh` is empty; a modal model needs at least one mode.")
        scale = max(np.max(np.abs(M)), np.finfo(float).tiny)
        if np.max(np.abs(M - M.T)) > 1e-9 * scale:
            raise ValueError("`Mhh` must be symmetric.")
        M = 0.5 * (M + M.T)
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            raise ValueError("`Mhh` must be positive definite.") from None
        K = _square(self.Khh, n, "Khh")
        B = np.zeros((n, n)) if self.Bhh is None else _square(self.Bhh, n, "Bhh")
        if self.Mhc is None:
            nc = 0 if self.control_names is None else len(tuple(self.control_names))
            Mhc = np.zeros((n, nc))
        else:
            Mhc = np.asarray(self.Mhc, dtype=float)
            if Mhc.ndim == 1 and n == 1:
                Mhc = Mhc[None, :]
            if Mhc.ndim != 2 or Mhc.shape[0] != n:
                raise ValueError(f"`Mhc` has shape {Mhc.shape}; expected ({n}, nc).")
            if not np.all(np.isfinite(Mhc)):
                raise ValueError("`Mhc` has non-finite entries.")
        nc = Mhc.shape[1]
        mode_names = check_names(self.mode_names, n, "xi", "mode_names")
        control_names = check_names(self.control_names, nc, "dc", "control_names")
        if self.points is None:
            pts = ModeShapes((), np.zeros((0, n)), np.zeros((0, nc)))
        elif isinstance(self.points, ModeShapes):
            pts = self.points
            if pts.h.shape[1] != n or pts.c.shape[1] != nc:
                raise ValueError(
                    f"`points` rows have ({pts.h.shape[1]}, {pts.c.shape[1]}) columns; the model "
                    f"has {n} modes and {nc} control modes."
                )
        elif isinstance(self.points, Mapping):
            pts = ModeShapes.from_dict(self.points, n, nc)
        else:
            raise TypeError(
                f"`points` must be a ModeShapes or a mapping; got {type(self.points).__name__}."
            )
        for arr in (M, K, B, Mhc):
            arr.setflags(write=False)
        object.__setattr__(self, "Mhh", M)
        object.__setattr__(self, "Khh", K)
        object.__setattr__(self, "Bhh", B)
        object.__setattr__(self, "Mhc", Mhc)
        object.__setattr__(self, "mode_names", mode_names)
        object.__setattr__(self, "control_names", control_names)
        object.__setattr__(self, "points", pts)

    @classmethod
    def from_structural_damping(
        cls,
        Mhh: np.ndarray,
        Khh: np.ndarray,
        g: float | Sequence[float],
        **kwargs,
    ) -> ModalModel:
        """A modal model whose ``Bhh`` models structural damping `g`.

        ``Bhh = diag(g_j omega_j m_j)`` for modal matrices, in general
        :func:`structural_damping`. Other keywords as for the constructor.
        """
        return cls(Mhh=Mhh, Khh=Khh, Bhh=structural_damping(Mhh, Khh, g), **kwargs)

    @property
    def n_modes(self) -> int:
        return self.Mhh.shape[0]

    @property
    def n_controls(self) -> int:
        return self.Mhc.shape[1]

    @property
    def omegas(self) -> np.ndarray:
        """Undamped natural frequencies of ``(Khh, Mhh)`` [rad/s], increasing, shape (n,)."""
        lam = scipy.linalg.eigvals(self.Khh, self.Mhh)
        lam = np.sort(lam.real)
        return np.sqrt(np.clip(lam, 0.0, None))

    @property
    def frequencies(self) -> np.ndarray:
        """Undamped natural frequencies [Hz], increasing, shape (n,)."""
        return self.omegas / (2.0 * np.pi)

    def with_damping(self, g: float | Sequence[float]) -> ModalModel:
        """A copy with ``Bhh`` replaced by structural damping `g` (:func:`structural_damping`)."""
        return self._replace(Bhh=structural_damping(self.Mhh, self.Khh, g))

    def select(self, modes: Iterable[int | str]) -> ModalModel:
        """A modal model restricted to some structural modes (by index or name)."""
        idx = []
        for m in modes:
            if isinstance(m, str):
                if m not in self.mode_names:
                    raise ValueError(f"`modes`: unknown mode {m!r}.")
                idx.append(self.mode_names.index(m))
            else:
                if not -self.n_modes <= int(m) < self.n_modes:
                    raise ValueError(f"`modes`: index {m} out of range for {self.n_modes} modes.")
                idx.append(int(m) % self.n_modes)
        ix = np.ix_(idx, idx)
        return ModalModel(
            Mhh=self.Mhh[ix],
            Khh=self.Khh[ix],
            Bhh=self.Bhh[ix],
            Mhc=self.Mhc[idx, :],
            mode_names=[self.mode_names[i] for i in idx],
            control_names=self.control_names,
            points=self.points.select_modes(idx),
        )

    def _replace(self, **changes) -> ModalModel:
        kw = dict(
            Mhh=self.Mhh,
            Khh=self.Khh,
            Bhh=self.Bhh,
            Mhc=self.Mhc,
            mode_names=self.mode_names,
            control_names=self.control_names,
            points=self.points,
        )
        kw.update(changes)
        return ModalModel(**kw)
