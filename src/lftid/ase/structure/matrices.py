"""Stiffness and mass of all degrees of freedom: beams, masses, springs, hinge springs.

The full degrees of freedom are the six of every node (in node order) and
then the hinge rotations; :mod:`.constraints` reduces them to the
independent ones.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg

from lftid.ase.structure.elements import Beam, Hinge, Mass, beam_local_matrices, skew

__all__ = ["full_matrices"]

#: A spring ``(node, dof index, other node or None, stiffness)``.
Spring = tuple[str, int, str | None, float]


def full_matrices(
    nodes: Mapping[str, np.ndarray],
    beams: Sequence[Beam],
    masses: Sequence[Mass],
    springs: Sequence[Spring],
    hinges: Mapping[str, Hinge],
) -> tuple[np.ndarray, np.ndarray]:
    """``K`` and ``M`` (nf, nf) on the full degrees of freedom, ``nf = 6 nodes + hinges``.

    Parameters
    ----------
    nodes : mapping of str to ndarray (3,)
        Node coordinates [m], in order.
    beams, masses, springs : sequences
        The elements.
    hinges : mapping of str to Hinge
        The hinge rotations, in order.
    """
    node_ix = {n: i for i, n in enumerate(nodes)}
    nn = len(nodes)
    nf = 6 * nn + len(hinges)
    K = np.zeros((nf, nf))
    M = np.zeros((nf, nf))
    for e in beams:
        x1, x2 = nodes[e.n1], nodes[e.n2]
        L = float(np.linalg.norm(x2 - x1))
        ex = (x2 - x1) / L
        up = e.up
        if up is None:
            up = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
        ez = up - (up @ ex) * ex
        if np.linalg.norm(ez) < 1e-8:
            raise ValueError(f"`up` of beam {e.n1!r}-{e.n2!r} is parallel to the beam.")
        ez /= np.linalg.norm(ez)
        ey = np.cross(ez, ex)
        R = np.vstack([ex, ey, ez])
        Kl, Ml = beam_local_matrices(L, e, R)
        Tm = scipy.linalg.block_diag(R, R, R, R)
        i1, i2 = 6 * node_ix[e.n1], 6 * node_ix[e.n2]
        idx = np.r_[i1 : i1 + 6, i2 : i2 + 6]
        K[np.ix_(idx, idx)] += Tm.T @ Kl @ Tm
        M[np.ix_(idx, idx)] += Tm.T @ Ml @ Tm
    for ms in masses:
        S = skew(ms.offset)
        Mm = np.zeros((6, 6))
        Mm[:3, :3] = ms.mass * np.eye(3)
        Mm[:3, 3:] = -ms.mass * S
        Mm[3:, :3] = ms.mass * S
        Mm[3:, 3:] = ms.mass * S.T @ S + ms.J
        i0 = 6 * node_ix[ms.node]
        M[i0 : i0 + 6, i0 : i0 + 6] += Mm
    for node, d, other, k in springs:
        i = 6 * node_ix[node] + d
        K[i, i] += k
        if other is not None:
            j = 6 * node_ix[other] + d
            K[j, j] += k
            K[i, j] -= k
            K[j, i] -= k
    for j, h in enumerate(hinges.values()):
        if h.stiffness:
            K[6 * nn + j, 6 * nn + j] += h.stiffness
    return K, M
