"""The numeric blocks of MATH.md eq. 13 at one flight condition, and the sensor and link rows.

With ``q1 = rho V^2 / 2`` and the RFA matrices in eq. 13's sign (the notes
of :mod:`lftid.ase.assembly`)::

    MhhB = Mhh + q1 b^2/V^2 Ahh2   KhhB = Khh + q1 Ahh0   BhhB = Bhh + q1 b/V Ahh1
    KhcB = q1 Ahc0                 BhcB = q1 b/V Ahc1     MhcB = Mhc + q1 b^2/V^2 Ahc2
    Aae = [[0, I, 0], [-MhhB^-1 KhhB, -MhhB^-1 BhhB, -q1 MhhB^-1 D], [0, Eh, (V/b) R]]
    Bae = [[0, 0, 0], [-MhhB^-1 KhcB, -MhhB^-1 BhcB, -MhhB^-1 MhcB], [0, Ec, 0]]
    A = [[Aae, Bae], [0, Aac]],  B1 = [0; Bac]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from lftid.ase.assembly.actuators import Actuator, check_finite
from lftid.ase.modal import ModalModel

__all__ = ["CONVENTIONS", "numeric_blocks", "rfa_blocks"]

CONVENTIONS = ("force", "negative-force")

#: Rows ``(kind, Phi_h, Phi_c)`` of the sensors or links (:mod:`.elements`).
Rows = Sequence[tuple[str, np.ndarray, np.ndarray]]


def rfa_blocks(rfa: object, modal: ModalModel, convention: str) -> dict[str, np.ndarray]:
    """The RFA matrices in eq. 13's sign, rows of the structural modes only."""
    if convention not in CONVENTIONS:
        raise ValueError(f"`rfa_convention` must be one of {CONVENTIONS}; got {convention!r}.")
    try:
        mats = {k: np.asarray(getattr(rfa, k), dtype=float) for k in ("A0", "A1", "A2", "D",
                                                                       "E", "R")}
    except AttributeError:
        raise TypeError(
            f"`rfa` must have A0, A1, A2, D, E, R (an RFAResult); got {type(rfa).__name__}."
        ) from None
    n, nc = modal.n_modes, modal.n_controls
    rows, cols = mats["A0"].shape
    if rows not in (n, n + nc):
        raise ValueError(
            f"the RFA has {rows} rows; the modal model has {n} structural modes "
            f"(and {nc} control modes): give Q's structural rows (or all {n + nc})."
        )
    if cols != n + nc:
        raise ValueError(
            f"the RFA has {cols} columns; expected {n + nc} (structural then control modes). "
            "Drop gust columns before fitting."
        )
    nl = mats["R"].shape[0]
    if mats["R"].shape != (nl, nl) or mats["D"].shape != (rows, nl) or \
            mats["E"].shape != (nl, cols):
        raise ValueError(
            f"inconsistent RFA shapes: D {mats['D'].shape}, E {mats['E'].shape}, "
            f"R {mats['R'].shape} for Q of shape ({rows}, {cols})."
        )
    for k, v in mats.items():
        check_finite(v, f"rfa.{k}")
    sign = -1.0 if convention == "force" else 1.0
    out = {k: sign * mats[k][:n] for k in ("A0", "A1", "A2", "D")}
    out["E"] = mats["E"]
    out["R"] = mats["R"]
    return out


def _aeroelastic(modal: ModalModel, rb: Mapping[str, np.ndarray], V: float, rho: float,
                 b: float, Khh: np.ndarray, Bhh: np.ndarray) -> dict[str, np.ndarray]:
    """The structural blocks with the aerodynamics (``MhhB`` .. ``MhcB``), ``Minv`` and ``Aae``."""
    n = modal.n_modes
    q1 = 0.5 * rho * V * V
    # q1 b / V and q1 b^2 / V^2 written without V in the denominator, so the
    # model exists at V = 0 (apparent mass stays, the rest vanishes).
    qb = 0.5 * rho * V * b
    qbb = 0.5 * rho * b * b
    A0, A1, A2, D, E, R = (rb[k] for k in ("A0", "A1", "A2", "D", "E", "R"))
    nl = R.shape[0]
    MhhB = modal.Mhh + qbb * A2[:, :n]
    KhhB = Khh + q1 * A0[:, :n]
    BhhB = Bhh + qb * A1[:, :n]
    KhcB = q1 * A0[:, n:]
    BhcB = qb * A1[:, n:]
    MhcB = modal.Mhc + qbb * A2[:, n:]
    try:
        Minv = np.linalg.inv(MhhB)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"MhhB = Mhh + q1 b^2/V^2 Ahh2 is singular at V = {V}, rho = {rho}."
        ) from None
    nae = 2 * n + nl
    Aae = np.zeros((nae, nae))
    Aae[:n, n : 2 * n] = np.eye(n)
    Aae[n : 2 * n, :n] = -Minv @ KhhB
    Aae[n : 2 * n, n : 2 * n] = -Minv @ BhhB
    Aae[n : 2 * n, 2 * n :] = -q1 * Minv @ D
    Aae[2 * n :, n : 2 * n] = E[:, :n]
    Aae[2 * n :, 2 * n :] = (V / b) * R
    return dict(MhhB=MhhB, KhhB=KhhB, BhhB=BhhB, KhcB=KhcB, BhcB=BhcB, MhcB=MhcB, Minv=Minv,
                Aae=Aae)


def _actuator_blocks(actuators: Sequence[Actuator], nc: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``Aac``, ``Bac`` and the maps ``Tall`` (3, nc, na), ``Sall`` (3, nc, nc).

    ``[dc; dc'; dc'']`` of every control is ``Tall xc + Sall uac`` (rows 0, 1,
    2 of the first axis).
    """
    na = sum(a.order for a in actuators)
    Aac = np.zeros((na, na))
    Bac = np.zeros((na, nc))
    Tall = np.zeros((3, nc, na))
    Sall = np.zeros((3, nc, nc))
    o = 0
    for i, act in enumerate(actuators):
        sl = slice(o, o + act.order)
        T, S = act.derivative_map()
        Tall[:, i, sl] = T
        Sall[:, i, i] = S
        Aac[sl, sl] = act.A
        Bac[sl, i] = act.B
        o += act.order
    return Aac, Bac, Tall, Sall


def _link_blocks(links: Rows, n: int, nae: int, nx: int, Minv: np.ndarray,
                 Tall: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B2, C2 (eq. 18): ``p = Phi_n [xi'; dc']`` or ``[xi; dc]``; force ``-Phi_nh^T q``."""
    B2 = np.zeros((nx, len(links)))
    C2 = np.zeros((len(links), nx))
    for j, (kind, ph, pc) in enumerate(links):
        B2[n : 2 * n, j] = -Minv @ ph
        if kind == "damping":
            C2[j, n : 2 * n] = ph
            C2[j, nae:] = pc @ Tall[1]
        else:
            C2[j, :n] = ph
            C2[j, nae:] = pc @ Tall[0]
    return B2, C2


def _sensor_blocks(sensors: Rows, n: int, nae: int, A: np.ndarray, B1: np.ndarray,
                   B2: np.ndarray, Tall: np.ndarray, Sall: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``C1``, ``D11``, ``D12`` of the sensors (eqs. 14-17)."""
    nx, nc = A.shape[0], B1.shape[1]
    C1 = np.zeros((len(sensors), nx))
    D11 = np.zeros((len(sensors), nc))
    D12 = np.zeros((len(sensors), B2.shape[1]))
    for r, (kind, h, c) in enumerate(sensors):
        if kind == "displacement":
            C1[r, :n] = h
            C1[r, nae:] = c @ Tall[0]
        elif kind == "velocity":
            C1[r, n : 2 * n] = h
            C1[r, nae:] = c @ Tall[1]
        else:
            C1[r] = h @ A[n : 2 * n]
            C1[r, nae:] += c @ Tall[2]
            D11[r] = h @ B1[n : 2 * n] + c @ Sall[2]
            D12[r] = h @ B2[n : 2 * n]
    return C1, D11, D12


def numeric_blocks(
    modal: ModalModel,
    rb: Mapping[str, np.ndarray],
    V: float,
    rho: float,
    b: float,
    actuators: Sequence[Actuator],
    sensors: Rows,
    links: Rows,
    Khh: np.ndarray | None = None,
    Bhh: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Numeric eq. 13 and the sensor and link rows.

    Parameters
    ----------
    modal : ModalModel
    rb : mapping
        The RFA in eq. 13's sign (:func:`rfa_blocks`).
    V, rho, b : float
        Airspeed [m/s], density [kg/m^3], reference semichord [m].
    actuators : sequence of Actuator
        One per control surface.
    sensors, links : sequence of (kind, Phi_h, Phi_c)
        Rows of the sensors and the links (:mod:`.elements`).
    Khh, Bhh : ndarray, shape (n, n), optional
        Default the modal model's.

    Returns
    -------
    dict of str to ndarray
        ``A, B1, B2, C1, C2, D11, D12``, the blocks ``MhhB`` .. ``MhcB``,
        ``Aae, Bae, Aac, Bac`` and ``Minv = MhhB^-1``.
    """
    n, nc = modal.n_modes, modal.n_controls
    Khh = modal.Khh if Khh is None else Khh
    Bhh = modal.Bhh if Bhh is None else Bhh
    out = _aeroelastic(modal, rb, V, rho, b, Khh, Bhh)
    Minv, Aae, E = out["Minv"], out["Aae"], rb["E"]
    nae = Aae.shape[0]
    Aac, Bac, Tall, Sall = _actuator_blocks(actuators, nc)
    na = Aac.shape[0]
    Bae = np.zeros((nae, na))
    Bae[n : 2 * n] = -Minv @ (out["KhcB"] @ Tall[0] + out["BhcB"] @ Tall[1]
                              + out["MhcB"] @ Tall[2])
    Bae[2 * n :] = E[:, n:] @ Tall[1]
    nx = nae + na
    A = np.zeros((nx, nx))
    A[:nae, :nae] = Aae
    A[:nae, nae:] = Bae
    A[nae:, nae:] = Aac
    B1 = np.zeros((nx, nc))
    B1[n : 2 * n] = -Minv @ out["MhcB"] @ Sall[2]
    B1[nae:] = Bac
    B2, C2 = _link_blocks(links, n, nae, nx, Minv, Tall)
    C1, D11, D12 = _sensor_blocks(sensors, n, nae, A, B1, B2, Tall, Sall)
    return dict(A=A, B1=B1, B2=B2, C1=C1, C2=C2, D11=D11, D12=D12, **out, Bae=Bae, Aac=Aac,
                Bac=Bac)
