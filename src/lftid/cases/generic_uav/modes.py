"""The 14 symmetric modes of the UAV: rigid heave and pitch about the centre of gravity,
12 elastic modes, their mass properties and kinetic-energy shares (Table 1)."""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lftid.ase.modal import ModalModel, ModeShapes
from lftid.numerics.threads import one_blas_thread

from .design import MODE_DESCRIPTIONS, UAVDesign, _design
from .structure import UAVStructure


@dataclass(frozen=True, eq=False)
class _Modes:
    modal: ModalModel
    mass: float
    x_cg: float
    z_cg: float
    pitch_inertia: float
    energy: tuple[dict[str, float], ...]


def _rigid_vectors(names: Sequence[str], coords: Mapping[str, np.ndarray]) -> np.ndarray:
    """Heave, surge and pitch about the origin, shape (npts, 3).

    Heave ``uz = 1``; surge ``ux = 1``; pitch ``ry = 1``, ``uz = -x``,
    ``ux = z`` (nose-up rotation about the y axis through the origin).
    """
    R = np.zeros((len(names), 3))
    for j, nm in enumerate(names):
        if "." not in nm:
            continue  # hinge rotations: zero in a rigid motion
        node, dof = nm.split(".")
        x, _, z = coords[node]
        if dof == "uz":
            R[j] = (1.0, 0.0, -x)
        elif dof == "ux":
            R[j] = (0.0, 1.0, z)
        elif dof == "ry":
            R[j, 2] = 1.0
    return R


def _energy_groups(s: UAVStructure, modal: ModalModel) -> tuple[dict[str, float], ...]:
    """Share of each mode's kinetic energy by component and motion (sums to 1)."""
    _, M, dof_names = s.assemble()
    H, _ = modal.points.rows(list(dof_names))
    comp = {}
    for group, names in (("fuselage", s.fuselage_nodes), ("wing", s.wing_nodes[1:]),
                         ("tail", s.tail_nodes[1:])):
        for n in names:
            comp[n] = group
    motion = {"uz": "bending", "rx": "bending", "ux": "fore-aft", "rz": "fore-aft",
              "ry": "torsion", "uy": "axial"}
    labels = []
    for nm in dof_names:
        if "." not in nm:
            labels.append(f"{nm} rotation")
            continue
        node, dof = nm.split(".")
        group = comp[node]
        if group == "fuselage":
            labels.append("fuselage")
        else:
            labels.append(f"{group} {motion[dof]}")
    out = []
    for j in range(modal.n_modes):
        phi = H[:, j]
        e = phi * (M @ phi)
        tot = e.sum()
        shares: dict[str, float] = {}
        for lab, ej in zip(labels, e, strict=True):
            shares[lab] = shares.get(lab, 0.0) + float(ej / tot)
        out.append(dict(sorted(shares.items(), key=lambda kv: -kv[1])))
    return tuple(out)


@functools.lru_cache(maxsize=8)
def _modes(design: UAVDesign) -> _Modes:
    # LAPACK's eigenvectors of the degenerate rigid subspace differ at round-off
    # with the BLAS thread count (1e-9 in the outputs, measured): one thread
    # makes the model the same whoever builds it first, a test or an estimate
    with one_blas_thread():
        return _modes_of(design)


def _modes_of(design: UAVDesign) -> _Modes:
    s = UAVStructure(design)
    n_keep = 14
    # Three rigid modes (heave, pitch, surge) plus 12 elastic ones.
    raw = s.modal_analysis(n_keep + 1, controls=("aileron",))
    pts = raw.points
    H = pts.h
    lam = np.diag(raw.Khh).copy()
    nr = 3
    # The rigid subspace comes out of eigh in an arbitrary basis: express
    # heave, surge and pitch in it (exactly, they are rigid motions) and take
    # the mass-orthonormal pair heave, pitch-about-the-CG; surge, which strip
    # theory does not load and the pitch-rate sensor does not see, is
    # mass-orthogonal to both and is dropped.
    R = _rigid_vectors(pts.names, s.nodes)
    C, *_ = np.linalg.lstsq(H[:, :nr], R, rcond=None)
    resid = np.linalg.norm(H[:, :nr] @ C - R) / np.linalg.norm(R)
    if resid > 1e-6 or np.any(lam[:nr] > 1e-6 * lam[nr]):
        raise RuntimeError("the UAV structure does not have exactly three rigid-body modes.")
    # Mass matrix of (heave, surge, pitch about the origin):
    # [[m, 0, -m x_cg], [0, m, m z_cg], [-m x_cg, m z_cg, I0]].
    G = C.T @ C
    mass = float(G[0, 0])
    x_cg = float(-G[0, 2] / G[0, 0])
    z_cg = float(G[1, 2] / G[1, 1])
    c_heave = C[:, 0] / np.sqrt(mass)
    # Gram-Schmidt against heave and surge = pitch about the centre of
    # gravity (x_cg, z_cg); it is then mass-orthogonal to surge, which can
    # be dropped exactly.
    c_pitch = C[:, 2] + x_cg * C[:, 0] - z_cg * C[:, 1]
    I_cg = float(c_pitch @ c_pitch)
    c_pitch = c_pitch / np.sqrt(I_cg)
    Cr = np.column_stack([c_heave, c_pitch])
    h_new = np.column_stack([H[:, :nr] @ Cr, H[:, nr:]])
    Mhc = np.vstack([Cr.T @ raw.Mhc[:nr], raw.Mhc[nr:]])
    omega2 = np.concatenate([[0.0, 0.0], lam[nr:]])
    shapes = ModeShapes(pts.names, h_new, pts.c)
    modal = ModalModel.from_structural_damping(
        np.eye(n_keep), np.diag(omega2), design.structural_damping, Mhc=Mhc,
        mode_names=[f"mode{i + 1}" for i in range(n_keep)], control_names=("aileron",),
        points=shapes,
    )
    return _Modes(modal, mass, x_cg, z_cg, I_cg, _energy_groups(s, modal))


def uav_modes(design: UAVDesign | None = None) -> ModalModel:
    """The 14 symmetric modes: rigid heave and pitch, 12 elastic modes.

    Mass-normalised (``Mhh = I``, ``Khh = diag(omega^2)``), structural
    damping ``g`` (``Bhh = diag(g omega)``), the aileron's control mode
    (``Mhc``) and the mode shapes at every degree of freedom of the
    structure (``"<node>.<dof>"``) and the hinge rotations (``"aileron"``,
    ``"elevator"``). Cached per design.

    Parameters
    ----------
    design : UAVDesign, optional

    Returns
    -------
    ModalModel
        Modes ``mode1 .. mode14`` (see :data:`MODE_DESCRIPTIONS`).
    """
    return _modes(_design(design)).modal


def uav_mass_properties(design: UAVDesign | None = None) -> dict[str, float]:
    """Mass [kg], centre of gravity x, z [m] and pitch inertia about it [kg m^2] of the half UAV.

    From the rigid-body modes of the finite-element model (``z_cg`` above
    the fuselage beam: the high wing lifts it).
    """
    m = _modes(_design(design))
    return {"mass": m.mass, "x_cg": m.x_cg, "z_cg": m.z_cg, "pitch_inertia": m.pitch_inertia}


def uav_mode_table(design: UAVDesign | None = None) -> list[dict[str, Any]]:
    """The modes as the paper's Table 1: number, frequency, description, energy shares.

    Returns
    -------
    list of dict
        One per mode: ``"mode"`` (1-based), ``"frequency"`` [Hz],
        ``"description"`` (:data:`MODE_DESCRIPTIONS` for the default
        design, the leading energy shares otherwise) and ``"energy"`` (share
        of the mode's kinetic energy by component and motion, e.g.
        ``"wing bending"``, ``"aileron rotation"``, largest first).
    """
    d = _design(design)
    m = _modes(d)
    default = d == UAVDesign()
    rows = []
    for j, (f, e) in enumerate(zip(m.modal.frequencies, m.energy, strict=True)):
        auto = ", ".join(f"{k} {v:.2f}" for k, v in list(e.items())[:2])
        rows.append({"mode": j + 1, "frequency": float(f),
                     "description": MODE_DESCRIPTIONS[j] if default else auto,
                     "energy": dict(e)})
    return rows

