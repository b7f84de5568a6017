"""The propagation's RK4 loop for B starts at once: ``Y_b' = M_b(t) Y_b + [G_b(t), 0]``.

The batched counterpart of :mod:`lftid.numerics.linear_rk4` (MATH.md eq. 29):
every array of :func:`~lftid.numerics.linear_rk4.rk4_linear_kernel` gains a
leading axis of length B, the starts of a multi-start estimation that share
the grid and its evaluation points.

* Compiled (numba, :func:`lftid.numerics.compiled.use_compiled`):
  :func:`rk4_linear_batch_kernel` runs the one-start kernel for each start
  inside one compiled call, so its arithmetic, and so its numbers, are
  those of the one-start propagation exactly; what the batch saves is the
  Python around it.
* numpy (no numba): :func:`rk4_linear_batch_numpy` steps all starts
  together, one batched ``matmul`` per stage for the whole batch, so that
  the Python loop over the grid's steps is paid once instead of once per
  start. Same scheme, the same flush of tiny entries and the same Hermite
  midpoints as the kernel; equal to round-off.

Both take the kernel's layout: the columns held as rows, ``Y^T`` (c, n).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import linear_rk4 as _linear
from .compiled import compile_kernels
from .linear_rk4 import (
    FLUSH_BELOW,
    _argument,
    _end,
    _stage,
    _stage3,
    _update,
    rk4_linear_kernel,
)
from .rk4 import kernels

__all__ = ["SMALL", "batch_kernel", "rk4_linear_batch_kernel", "rk4_linear_batch_numpy",
           "rk4_linear_shared_kernel", "rk4_linear_small_kernel", "shared_differences",
           "sized_small_kernel"]


def rk4_linear_batch_kernel(dense: np.ndarray, MU: np.ndarray, V: np.ndarray, G: np.ndarray,
                            Y0: np.ndarray, start: np.ndarray, mid: np.ndarray,
                            end: np.ndarray, h: np.ndarray, nodes: np.ndarray,
                            mids: np.ndarray) -> None:
    """:func:`~.linear_rk4.rk4_linear_kernel` for each start ``b`` (compiled).

    Every argument but ``start``, ``mid``, ``end`` and ``h`` has a leading
    axis B: ``dense`` (B, E, n, n) of ``M_e`` or (B, 0, n, n), ``MU`` (B, n + R, n),
    ``V`` (B, E, R, n), ``G`` (B, E, cg, n), ``Y0`` (B, c, n), ``nodes``
    (B, S + 1, c, n), ``mids`` (B, S, c, n).
    """
    for b in range(Y0.shape[0]):
        rk4_linear_kernel(dense[b], MU[b], V[b], G[b], Y0[b], start, mid, end, h, nodes[b],
                          mids[b])


#: Largest ``n + R`` for which :func:`rk4_linear_small_kernel` is used: below it a
#: product written as loops beats a BLAS call, whose fixed cost (a few hundred ns) is
#: most of a 2-state model's step.
SMALL = 12


def _deriv_small(dense: np.ndarray, MU: np.ndarray, V: np.ndarray, G: np.ndarray, e: int,
                 Y: np.ndarray, z: np.ndarray, out: np.ndarray, c: int, n: int, cg: int,
                 R: int, low: bool) -> None:
    """``out = Y M_e^T + [G_e; 0]`` by loops: ``Y`` (c, n); ``z`` (c, R) scratch.

    The sizes come as arguments so that a kernel compiled for one model's
    sizes (:func:`sized_small_kernel`) passes them as constants.
    """
    if low:
        for k in range(c):
            for r in range(R):
                acc = 0.0
                for j in range(n):
                    acc += Y[k, j] * V[e, r, j]
                z[k, r] = acc
    for k in range(c):
        for i in range(n):
            acc = G[e, k, i] if k < cg else 0.0
            if low:
                for j in range(n):
                    acc += Y[k, j] * MU[j, i]
                for r in range(R):
                    acc += z[k, r] * MU[n + r, i]
            else:
                for j in range(n):
                    acc += Y[k, j] * dense[e, i, j]
            out[k, i] = acc


def _axpy_small(Y: np.ndarray, a: float, K: np.ndarray, out: np.ndarray, c: int, n: int
                ) -> None:
    """``out = Y + a K``."""
    for k in range(c):
        for i in range(n):
            out[k, i] = Y[k, i] + a * K[k, i]


def _small_kernel(c_: int = 0, n_: int = 0, cg_: int = 0, r_: int = 0, low_: bool = False
                  ) -> Callable[..., None]:
    """The small-model kernel; its sizes read from the arrays (``c_ = 0``) or fixed.

    Fixed sizes are constants to the compiler (the closure's cells), which
    then unrolls the loops over them: the same operations in the same order,
    so the same numbers bit for bit, several times faster.
    """
    sized = c_ > 0

    def kernel(dense: np.ndarray, MU: np.ndarray, V: np.ndarray, G: np.ndarray,
               Y0: np.ndarray, start: np.ndarray, mid: np.ndarray, end: np.ndarray,
               h: np.ndarray, nodes: np.ndarray, mids: np.ndarray) -> None:
        B = Y0.shape[0]
        c = c_ if sized else Y0.shape[1]
        n = n_ if sized else Y0.shape[2]
        cg = cg_ if sized else G.shape[2]
        R = r_ if sized else V.shape[2]
        low = low_ if sized else dense.shape[1] == 0
        S = h.shape[0]
        z = np.empty((c, max(R, 1)))
        k1 = np.empty((c, n))
        k2 = np.empty((c, n))
        k3 = np.empty((c, n))
        k4 = np.empty((c, n))
        tmp = np.empty((c, n))
        for b in range(B):
            Db, Mb, Vb, Gb = dense[b], MU[b], V[b], G[b]
            nodes[b, 0] = Y0[b]
            _deriv_small(Db, Mb, Vb, Gb, start[0], nodes[b, 0], z, k1, c, n, cg, R, low)
            for j in range(S):
                hj = h[j]
                Y, Yn = nodes[b, j], nodes[b, j + 1]
                _axpy_small(Y, 0.5 * hj, k1, tmp, c, n)
                _deriv_small(Db, Mb, Vb, Gb, mid[j], tmp, z, k2, c, n, cg, R, low)
                _axpy_small(Y, 0.5 * hj, k2, tmp, c, n)
                _deriv_small(Db, Mb, Vb, Gb, mid[j], tmp, z, k3, c, n, cg, R, low)
                _axpy_small(Y, hj, k3, tmp, c, n)
                _deriv_small(Db, Mb, Vb, Gb, end[j], tmp, z, k4, c, n, cg, R, low)
                for k in range(c):
                    for i in range(n):
                        v = Y[k, i] + (hj / 6.0) * (k1[k, i] + 2.0 * (k2[k, i] + k3[k, i])
                                                    + k4[k, i])
                        Yn[k, i] = v if abs(v) >= FLUSH_BELOW else 0.0
                # the end derivative
                _deriv_small(Db, Mb, Vb, Gb, end[j], Yn, z, k4, c, n, cg, R, low)
                for k in range(c):
                    for i in range(n):
                        mids[b, j, k, i] = 0.5 * (Y[k, i] + Yn[k, i]) + (hj / 8.0) * (
                            k1[k, i] - k4[k, i])
                if j + 1 < S:
                    if end[j] == start[j + 1]:
                        for k in range(c):
                            for i in range(n):
                                k1[k, i] = k4[k, i]
                    else:
                        _deriv_small(Db, Mb, Vb, Gb, start[j + 1], Yn, z, k1, c, n, cg, R,
                                     low)

    return kernel


rk4_linear_small_kernel = _small_kernel()
rk4_linear_small_kernel.__name__ = rk4_linear_small_kernel.__qualname__ = \
    "rk4_linear_small_kernel"
rk4_linear_small_kernel.__doc__ = """\
:func:`rk4_linear_batch_kernel` for a small model (``n + R <= SMALL``), by loops.

The same scheme as the one-start kernel (the stages, the flush of tiny
entries, the Hermite midpoints; a jump of the input at a node restarts
``k1``), the products written out, so that the numbers agree with it to
round-off (the order of the sums differs from BLAS's).
"""


def _shared_product(MU0: np.ndarray, dj: np.ndarray, di: np.ndarray, dv: np.ndarray,
                    nnz: np.ndarray, c: int, X: np.ndarray, out: np.ndarray) -> None:
    """``out_b = X_b (MU0 + D_b)`` for every start: one BLAS product for all, then the
    few entries ``D_b[dj, di] = dv`` where start b's matrix differs from ``MU0``."""
    np.dot(X, MU0, out)
    for b in range(nnz.shape[0]):
        for t in range(nnz[b]):
            j, i, v = dj[b, t], di[b, t], dv[b, t]
            for k in range(b * c, (b + 1) * c):
                out[k, i] += X[k, j] * v


def rk4_linear_shared_kernel(MU0: np.ndarray, dj: np.ndarray, di: np.ndarray, dv: np.ndarray,
                             nnz: np.ndarray, V: np.ndarray, G: np.ndarray, Y0: np.ndarray,
                             start: np.ndarray, mid: np.ndarray, end: np.ndarray,
                             h: np.ndarray, nodes: np.ndarray, mids: np.ndarray) -> None:
    """The low-rank batch kernel when the starts' ``[M0 U]^T`` differ in a few entries.

    An LFT whose estimated ``th`` are single elements of its matrices (the
    generic UAV's ``A(22, 8)``, ``A(23, 9)``) has, at B parameter vectors,
    the same ``[M0 U]`` but for those entries: ``MU_b = MU0 + D_b``. The
    starts then step together, and each stage's product is one BLAS call
    for all of them, ``[X_1; ...; X_B] MU0`` ((B c) rows instead of c: a
    product of a few rows costs BLAS nearly as much as one of many), plus
    ``X_b D_b`` by its ``nnz[b]`` entries; the passes between the products
    are the one-start kernel's (:mod:`.linear_rk4`), start by start. Equal
    to the one-start kernel to round-off.

    Parameters
    ----------
    MU0 : ndarray, shape (n + R, n)
    dj, di, dv : ndarray, shape (B, K)
        Row, column and value of each start's entries of ``D_b`` (the first
        ``nnz[b]`` of each row are used).
    nnz : ndarray of int, shape (B,)
    V, G, Y0, start, mid, end, h, nodes, mids :
        As :func:`rk4_linear_batch_kernel`.
    """
    B, c, n = Y0.shape
    S = h.shape[0]
    X = np.zeros((B * c, n + V.shape[2]))
    out = np.empty((B * c, n))
    k1 = np.empty((B, c, n))
    s23 = np.empty((B, c, n))
    for b in range(B):
        nodes[b, 0] = Y0[b]
        _argument(nodes[b, 0], X[b * c:(b + 1) * c], V[b], start[0])
    _shared_product(MU0, dj, di, dv, nnz, c, X, out)
    for b in range(B):
        _stage(out[b * c:(b + 1) * c], G[b], start[0], k1[b], nodes[b, 0], 0.5 * h[0],
               X[b * c:(b + 1) * c], V[b], mid[0])
    for j in range(S):
        hj = h[j]
        _shared_product(MU0, dj, di, dv, nnz, c, X, out)
        for b in range(B):
            _stage(out[b * c:(b + 1) * c], G[b], mid[j], s23[b], nodes[b, j], 0.5 * hj,
                   X[b * c:(b + 1) * c], V[b], mid[j])
        _shared_product(MU0, dj, di, dv, nnz, c, X, out)
        for b in range(B):
            _stage3(out[b * c:(b + 1) * c], G[b], mid[j], s23[b], nodes[b, j], hj,
                    X[b * c:(b + 1) * c], V[b], end[j])
        _shared_product(MU0, dj, di, dv, nnz, c, X, out)
        for b in range(B):
            _update(out[b * c:(b + 1) * c], G[b], end[j], nodes[b, j], hj / 6.0, k1[b],
                    s23[b], nodes[b, j + 1], X[b * c:(b + 1) * c], V[b], end[j])
        _shared_product(MU0, dj, di, dv, nnz, c, X, out)
        last = j + 1 == S
        continuous = not last and end[j] == start[j + 1]
        a_next = 0.0 if last else 0.5 * h[j + 1]
        e_next = 0 if last else mid[j + 1]
        for b in range(B):
            _end(out[b * c:(b + 1) * c], G[b], end[j], nodes[b, j], nodes[b, j + 1], hj / 8.0,
                 k1[b], mids[b, j], a_next, X[b * c:(b + 1) * c], V[b], e_next, continuous)
        if not last and not continuous:
            # a jump of the input at the node: k1 at its right limit
            for b in range(B):
                _argument(nodes[b, j + 1], X[b * c:(b + 1) * c], V[b], start[j + 1])
            _shared_product(MU0, dj, di, dv, nnz, c, X, out)
            for b in range(B):
                _stage(out[b * c:(b + 1) * c], G[b], start[j + 1], k1[b], nodes[b, j + 1],
                       a_next, X[b * c:(b + 1) * c], V[b], e_next)


def shared_differences(MU: np.ndarray, most: int
                       ) -> tuple[np.ndarray, ...] | None:
    """``MU_b - MU_0`` as entries for :func:`rk4_linear_shared_kernel`; None past ``most``.

    ``MU`` (B, n + R, n). Returns ``MU0, dj, di, dv, nnz``, or None where a
    start differs from the first in more than ``most`` entries, or where an
    entry is not finite (a start's NaN in ``MU0`` would reach every start).
    """
    if not np.all(np.isfinite(MU)):
        return None
    D = MU - MU[:1]
    nz = D != 0.0
    counts = nz.sum(axis=(1, 2))
    if counts.max() > most:
        return None
    K = max(int(counts.max()), 1)
    B = MU.shape[0]
    dj, di = np.zeros((B, K), dtype=np.int64), np.zeros((B, K), dtype=np.int64)
    dv = np.zeros((B, K))
    for b in range(B):
        j, i = np.nonzero(nz[b])
        dj[b, : j.size], di[b, : j.size], dv[b, : j.size] = j, i, D[b, j, i]
    return np.ascontiguousarray(MU[0]), dj, di, dv, counts.astype(np.int64)


_COMPILED: dict[str, Callable] = {}


def batch_kernel(kind: str = "batch") -> Callable | None:
    """A compiled kernel: ``"batch"`` (:func:`rk4_linear_batch_kernel`), ``"small"``
    (:func:`rk4_linear_small_kernel`) or ``"shared"`` (:func:`rk4_linear_shared_kernel`);
    None where numba does not load."""
    if not _COMPILED:
        one = kernels()
        if one is None:
            return None
        # the kernels call the compiled one-start kernel and its passes by these names
        g = globals()
        g["rk4_linear_kernel"] = one["rk4_linear_kernel"]
        for name in ("_argument", "_end", "_stage", "_stage3", "_update"):
            g[name] = getattr(_linear, name)
        batch = compile_kernels(g, ("_deriv_small", "_axpy_small", "_shared_product"),
                                ("rk4_linear_batch_kernel", "rk4_linear_small_kernel",
                                 "rk4_linear_shared_kernel"))
        if batch is None:
            return None
        _COMPILED.update(batch)
    return _COMPILED[f"rk4_linear_{kind}_kernel"]


_SIZED: dict[tuple[int, int, int, int, bool], Callable] = {}


def sized_small_kernel(c: int, n: int, cg: int, R: int, low: bool) -> Callable | None:
    """:func:`rk4_linear_small_kernel` compiled for these sizes; None without numba.

    ``c`` columns of ``n`` states, ``cg`` of them forced, a low-rank
    Jacobian of rank ``R`` (``low``) or a dense one. The sizes are constants
    of the compiled code, which unrolls its loops: on the cubic damper's
    columns (3 of 2 states, rank 1) 73 ns per RK4 step against 389 ns, the
    same numbers bit for bit. Compiling takes seconds per set of sizes
    (numba's disk cache keeps it across processes), so it pays on long
    records only (:data:`lftid.estimation.sensitivity.SIZED_FROM`).
    """
    key = (int(c), int(n), int(cg), int(R), bool(low))
    if key not in _SIZED:
        if batch_kernel("small") is None:  # the helpers compiled, bound by name
            return None
        import numba  # loaded by batch_kernel

        _SIZED[key] = numba.njit(cache=True, nogil=True)(_small_kernel(*key))
    return _SIZED[key]


def rk4_linear_batch_numpy(dense: np.ndarray, MU: np.ndarray, V: np.ndarray, G: np.ndarray,
                           Y0: np.ndarray, start: np.ndarray, mid: np.ndarray,
                           end: np.ndarray, h: np.ndarray, nodes: np.ndarray,
                           mids: np.ndarray) -> None:
    """:func:`rk4_linear_batch_kernel` as a numpy loop over the steps, vectorised over B.

    The arguments are those of :func:`rk4_linear_batch_kernel`. ``M_e`` is
    applied as the kernel does: ``[Y, Y V_e^T] [M0 U]^T`` for the low-rank
    form, ``Y M_e^T`` for a dense one.
    """
    n = Y0.shape[2]
    cg = G.shape[2]
    low = dense.shape[1] == 0
    M0T, UT = MU[:, :n], MU[:, n:]
    VT = V.transpose(0, 1, 3, 2)  # (B, E, n, R)

    def deriv(e: int, Y: np.ndarray) -> np.ndarray:
        if low:
            out = np.matmul(Y, M0T)
            if UT.shape[1]:
                out += np.matmul(np.matmul(Y, VT[:, e]), UT)
        else:
            out = np.matmul(Y, dense[:, e].transpose(0, 2, 1))
        out[:, :cg] += G[:, e]
        return out

    S = h.shape[0]
    Y = np.array(Y0, dtype=float)
    nodes[:, 0] = Y
    k1 = deriv(start[0], Y)
    for j in range(S):
        hj = h[j]
        k2 = deriv(mid[j], Y + 0.5 * hj * k1)
        k3 = deriv(mid[j], Y + 0.5 * hj * k2)
        k4 = deriv(end[j], Y + hj * k3)
        Yn = Y + (hj / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        # the kernel's flush (NaN, too, compares false and becomes 0 there)
        Yn = np.where(np.abs(Yn) >= FLUSH_BELOW, Yn, 0.0)
        d = deriv(end[j], Yn)
        mids[:, j] = 0.5 * (Y + Yn) + (hj / 8.0) * (k1 - d)
        nodes[:, j + 1] = Yn
        if j + 1 < S:
            k1 = d if end[j] == start[j + 1] else deriv(start[j + 1], Yn)
        Y = Yn
