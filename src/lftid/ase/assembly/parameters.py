"""Declared parameters ``theta``: exact affine terms of the LFT blocks (MATH.md eq. 13).

``name -> (matrix, (i, j))`` makes an element of a block a parameter;
``name -> ("stiffness" | "damping", mode)`` a generalized stiffness or
damping, which enters ``A`` affinely through ``-MhhB^-1 KhhB``. An element
of the xi'' rows of ``A`` (``B1``, ``B2``) also moves the acceleration
sensors' rows, consistently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from lftid.ase.modal import ModalModel
from lftid.models.parametric import AffineMatrix

__all__ = ["MATRICES", "affine_blocks", "parameter_terms"]

MATRICES = ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22")
#: The acceleration sensors' rows inherit the parameters of these xi'' blocks.
_PROPAGATE = {"A": "C1", "B1": "D11", "B2": "D12"}

#: A mode by index or name, or a pair of them for an off-diagonal element.
ModeSpec = int | str | Sequence[int | str]
#: ``(row of C1, Phi_yh)`` of each acceleration sensor.
AccelerationRows = Sequence[tuple[int, np.ndarray]]


def _mode_index(modal: ModalModel, spec: ModeSpec, what: str) -> tuple[int, int]:
    def idx(m: int | str) -> int:
        if isinstance(m, str):
            if m not in modal.mode_names:
                raise ValueError(f"{what}: unknown mode {m!r}; modes {list(modal.mode_names)}.")
            return modal.mode_names.index(m)
        if isinstance(m, (bool, np.bool_)) or not isinstance(m, (int, np.integer)):
            raise TypeError(f"{what}: a mode is an index or a name; got {m!r}.")
        if not 0 <= int(m) < modal.n_modes:
            raise ValueError(f"{what}: mode index {m} out of range 0..{modal.n_modes - 1}.")
        return int(m)

    if isinstance(spec, (tuple, list)):
        if len(spec) != 2:
            raise ValueError(f"{what}: give a mode (index or name) or a pair (i, j).")
        return idx(spec[0]), idx(spec[1])
    i = idx(spec)
    return i, i


def _element_terms(pname: str, kind: str, where: object, num: Mapping[str, np.ndarray],
                   n: int, acc_rows: AccelerationRows
                   ) -> tuple[float, dict[str, np.ndarray], tuple[int, int]]:
    """An element ``(i, j)`` of block ``kind``: its value, affine terms and position."""
    try:
        i, j = (int(v) for v in where)
    except (TypeError, ValueError):
        raise ValueError(
            f"`parameters[{pname!r}]`: the element of {kind} is a 0-based pair (i, j); "
            f"got {where!r}."
        ) from None
    M = num[kind]
    if not (0 <= i < M.shape[0] and 0 <= j < M.shape[1]):
        raise ValueError(
            f"`parameters[{pname!r}]`: element ({i}, {j}) is outside {kind} of shape "
            f"{M.shape} (indices are 0-based)."
        )
    E = np.zeros_like(M)
    E[i, j] = 1.0
    T = {kind: E}
    if kind in _PROPAGATE and n <= i < 2 * n and acc_rows:
        tgt = _PROPAGATE[kind]
        P = np.zeros_like(num[tgt])
        for r, h in acc_rows:
            P[r, j] = h[i - n]
        T[tgt] = P
    return float(M[i, j]), T, (i, j)


def _modal_terms(pname: str, kind: str, where: ModeSpec, modal: ModalModel,
                 num: Mapping[str, np.ndarray], acc_rows: AccelerationRows
                 ) -> tuple[float, dict[str, np.ndarray]]:
    """A generalized stiffness or damping ``[i, j]``: its value and affine terms."""
    n = modal.n_modes
    i, j = _mode_index(modal, where, f"`parameters[{pname!r}]`")
    src = modal.Khh if kind == "stiffness" else modal.Bhh
    # A is affine in Khh and Bhh (MhhB does not depend on them):
    # d A / d K_ij = -MhhB^-1 e_i e_j^T in the xi'' rows.
    dA = np.zeros_like(num["A"])
    cols = slice(0, n) if kind == "stiffness" else slice(n, 2 * n)
    dA[n : 2 * n, cols][:, j] = -num["Minv"][:, i]
    T = {"A": dA}
    if acc_rows:
        P = np.zeros_like(num["C1"])
        for r, h in acc_rows:
            P[r] = h @ dA[n : 2 * n]
        T["C1"] = P
    return float(src[i, j]), T


def parameter_terms(
    parameters: Mapping[str, tuple],
    modal: ModalModel,
    num: Mapping[str, np.ndarray],
    acc_rows: AccelerationRows,
) -> tuple[dict[str, float], dict[str, dict[str, np.ndarray]], dict[str, list]]:
    """Values and affine terms ``{matrix: {name: T}}`` of the declared parameters.

    ``acc_rows``: ``(row of C1, h_row)`` of the acceleration sensors, whose
    rows are ``h A(2)`` (and ``h B1(2)``, ``h B2(2)``) and so inherit the
    parameters of the xi'' rows. The third value lists, per block, the
    elements that are parameters ``(name, i, j)``.
    """
    values: dict[str, float] = {}
    terms: dict[str, dict[str, np.ndarray]] = {k: {} for k in MATRICES}
    elements: dict[str, list] = {k: [] for k in MATRICES}
    for pname, spec in parameters.items():
        pname = str(pname)
        if not pname.isidentifier():
            raise ValueError(f"`parameters`: {pname!r} is not a valid name.")
        if not (isinstance(spec, (tuple, list)) and len(spec) == 2):
            raise ValueError(
                f"`parameters[{pname!r}]` must be (matrix, (i, j)) or (\"stiffness\" | "
                f"\"damping\", mode); got {spec!r}."
            )
        kind, where = spec
        if kind in MATRICES:
            values[pname], T, (i, j) = _element_terms(pname, kind, where, num, modal.n_modes,
                                                      acc_rows)
            elements[kind].append((pname, i, j))
        elif kind in ("stiffness", "damping"):
            values[pname], T = _modal_terms(pname, kind, where, modal, num, acc_rows)
        else:
            raise ValueError(
                f"`parameters[{pname!r}]`: unknown kind {kind!r}; use one of {list(MATRICES)} "
                "with an element (i, j), or 'stiffness' / 'damping' with a mode."
            )
        for key, Tm in T.items():
            terms[key][pname] = Tm
    # An element that is a parameter must not also move with another parameter.
    for key, lst in elements.items():
        for pname, i, j in lst:
            others = [o for o, Tm in terms[key].items() if o != pname and Tm[i, j] != 0]
            if others:
                raise ValueError(
                    f"`parameters`: element ({i}, {j}) of {key} is the parameter {pname!r} and "
                    f"also depends on {others}; declare one of them."
                )
    return values, terms, elements


def affine_blocks(
    num: Mapping[str, np.ndarray],
    values: Mapping[str, float],
    terms: Mapping[str, Mapping[str, np.ndarray]],
    n_links: int,
    n_controls: int,
) -> dict[str, np.ndarray | AffineMatrix | None]:
    """The nine LFT blocks: numeric, or affine in the parameters where they enter.

    ``M(theta) = M0 + sum_p theta_p T_p`` with ``M0`` such that the block is
    ``num[key]`` at ``values``; without links the loop blocks are None.
    """
    blocks: dict[str, np.ndarray | AffineMatrix | None] = {}
    for key in MATRICES:
        if key in ("D21", "D22"):
            shape = (n_links, n_controls) if key == "D21" else (n_links, n_links)
            Mnum = np.zeros(shape)
        else:
            Mnum = num[key]
        tk = terms[key]
        if tk:
            M0 = Mnum - sum(values[p] * T for p, T in tk.items())
            blocks[key] = AffineMatrix(M0, tk, name=key)
        else:
            blocks[key] = Mnum
    if not n_links:
        for key in ("B2", "C2", "D12", "D21", "D22"):
            blocks[key] = None
    return blocks
