"""Rigid links and hinges: the map from the independent degrees of freedom to all of them.

A slave node moves rigidly with its master, ``u_s = u_m + r_m x (x_s -
x_m)``; a hinge releases the rotation about its axis, ``r_s = r_m + phi
axis`` with ``phi`` a degree of freedom of its own.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lftid.ase.structure.elements import Hinge, Link, skew

__all__ = ["transformation"]


def transformation(
    nodes: Mapping[str, np.ndarray], links: Mapping[str, Link], hinges: Mapping[str, Hinge]
) -> tuple[np.ndarray, list[int]]:
    """``q_full = T q_indep`` and the full indices of the independent dofs.

    Parameters
    ----------
    nodes : mapping of str to ndarray (3,)
        Node coordinates [m], in order.
    links : mapping of str to Link
        By slave node.
    hinges : mapping of str to Hinge
        The hinge rotations, in order.

    Returns
    -------
    T : ndarray, shape (nf, ni)
    indep : list of int, length ni
        Full index of each independent degree of freedom (the nodes that are
        no slave, then the hinges).

    Raises
    ------
    ValueError
        Where links form a loop.
    """
    node_ix = {n: i for i, n in enumerate(nodes)}
    nn = len(nodes)
    nf = 6 * nn + len(hinges)
    hinge_ix = {h: 6 * nn + j for j, h in enumerate(hinges)}
    indep = [6 * node_ix[n] + d for n in nodes if n not in links for d in range(6)]
    indep += list(hinge_ix.values())
    col = {f: c for c, f in enumerate(indep)}
    T = np.zeros((nf, len(indep)))
    for f in indep:
        T[f, col[f]] = 1.0
    done = {n for n in nodes if n not in links}

    def resolve(node: str, chain: tuple[str, ...]) -> None:
        if node in done:
            return
        if node in chain:
            raise ValueError(f"links form a loop through nodes {(*chain, node)}.")
        link = links[node]
        resolve(link.master, (*chain, node))
        im, is_ = 6 * node_ix[link.master], 6 * node_ix[node]
        r = nodes[node] - nodes[link.master]
        T[is_ : is_ + 3] = T[im : im + 3] - skew(r) @ T[im + 3 : im + 6]
        T[is_ + 3 : is_ + 6] = T[im + 3 : im + 6]
        if link.hinge is not None:
            T[is_ + 3 : is_ + 6] += np.outer(link.axis, T[hinge_ix[link.hinge]])
        done.add(node)

    for n in nodes:
        resolve(n, ())
    return T, indep
