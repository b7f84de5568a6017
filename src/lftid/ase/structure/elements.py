"""The elements of a beam-stick model: degrees of freedom, beams, masses, links, hinges.

Every node has the six degrees of freedom ``ux, uy, uz, rx, ry, rz``
(:data:`DOF_NAMES`); :func:`beam_local_matrices` gives a beam element's
stiffness and consistent mass in its local axes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["DOF_NAMES", "Beam", "Hinge", "Link", "Mass", "beam_local_matrices", "dof_indices",
           "nonneg", "skew", "vec3"]

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")
_DOF_INDEX = {d: i for i, d in enumerate(DOF_NAMES)}

# 4-point Gauss-Legendre rule on [0, 1]: exact for the degree-6 products of
# cubic Hermite functions in the consistent mass matrix.
_GX, _GW = np.polynomial.legendre.leggauss(4)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW


def skew(r: np.ndarray) -> np.ndarray:
    """``S`` with ``S @ v = r x v``."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def vec3(v: Iterable[float], name: str) -> np.ndarray:
    """``v`` as a (3,) float array, or a ValueError unless 3 finite numbers."""
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be 3 finite numbers; got {v!r}.")
    return arr


def nonneg(x: float, name: str) -> float:
    """``x`` as a float, or a ValueError unless finite and non-negative."""
    x = float(x)
    if not (np.isfinite(x) and x >= 0.0):
        raise ValueError(f"`{name}` must be finite and non-negative; got {x}.")
    return x


def dof_indices(dofs: str | Iterable[str]) -> list[int]:
    """Indices (0..5) of degrees of freedom by name (``"all"``: the six)."""
    if isinstance(dofs, str):
        dofs = list(DOF_NAMES) if dofs == "all" else [dofs]
    out = []
    for d in dofs:
        if d not in _DOF_INDEX:
            raise ValueError(f"`dofs`: unknown degree of freedom {d!r}; use one of {DOF_NAMES}.")
        out.append(_DOF_INDEX[d])
    return out


@dataclass(frozen=True)
class Beam:
    """A uniform beam element between nodes ``n1`` and ``n2`` (``Structure.add_beam``)."""

    n1: str
    n2: str
    EA: float | None
    EIy: float
    EIz: float
    GJ: float
    m: float
    Ip: float
    offset: np.ndarray
    up: np.ndarray | None


@dataclass(frozen=True)
class Mass:
    """A rigid lumped mass at a node (``Structure.add_mass``)."""

    node: str
    mass: float
    J: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True)
class Link:
    """A rigid link or hinge of ``slave`` to ``master`` (``axis``: the released rotation)."""

    master: str
    slave: str
    hinge: str | None
    axis: np.ndarray | None


@dataclass
class Hinge:
    """A hinge rotation, a degree of freedom of its own, with an optional spring."""

    name: str
    stiffness: float | None


def beam_local_matrices(L: float, e: Beam, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local 12x12 stiffness and consistent mass of a beam element.

    Local dofs per node ``[u, v, w, tx, ty, tz]``; ``v = dv/dx``-slope
    ``tz``, ``w`` with slope ``-ty`` (right-handed rotations). The section
    kinetic energy with the mass centre at local ``(0, ry, rz)`` and polar
    inertia ``Ip`` about the beam axis is
    ``m (u'^2 + v'^2 + w'^2)/2 + m tx' (ry w' - rz v') + Ip tx'^2 / 2``.
    """
    r = R @ e.offset
    ry, rz = r[1], r[2]
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    for xi, wq in zip(_GX, _GW, strict=True):
        N1, N2 = 1.0 - xi, xi
        H = np.array([1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3),
                      3 * xi**2 - 2 * xi**3, L * (-(xi**2) + xi**3)])
        H2 = np.array([-6 + 12 * xi, L * (-4 + 6 * xi), 6 - 12 * xi, L * (-2 + 6 * xi)]) / L**2
        Nu = np.zeros(12)
        Nu[[0, 6]] = [N1, N2]
        Nt = np.zeros(12)
        Nt[[3, 9]] = [N1, N2]
        Nv = np.zeros(12)
        Nv[[1, 5, 7, 11]] = H
        Nw = np.zeros(12)
        Nw[[2, 4, 8, 10]] = H * np.array([1.0, -1.0, 1.0, -1.0])
        Bv = np.zeros(12)
        Bv[[1, 5, 7, 11]] = H2
        Bw = np.zeros(12)
        Bw[[2, 4, 8, 10]] = H2 * np.array([1.0, -1.0, 1.0, -1.0])
        Bu = np.zeros(12)
        Bu[[0, 6]] = [-1.0 / L, 1.0 / L]
        Bt = np.zeros(12)
        Bt[[3, 9]] = [-1.0 / L, 1.0 / L]
        dK = e.EIz * np.outer(Bv, Bv) + e.EIy * np.outer(Bw, Bw) + e.GJ * np.outer(Bt, Bt)
        if e.EA is not None:
            dK += e.EA * np.outer(Bu, Bu)
        cross = ry * np.outer(Nw, Nt) - rz * np.outer(Nv, Nt)
        dM = e.m * (np.outer(Nu, Nu) + np.outer(Nv, Nv) + np.outer(Nw, Nw) + cross + cross.T)
        dM += e.Ip * np.outer(Nt, Nt)
        K += wq * L * dK
        M += wq * L * dM
    return K, M
