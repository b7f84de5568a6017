"""The nonlinear LFT model of MATH.md section 1 (eqs. 8-11).

::

    x' = A(th) x + B1(th) u + B2(th) q,        x(t0) = x0
    y  = C1(th) x + D11(th) u + D12(th) q
    p  = C2(th) x + D21(th) u + D22(th) q
    q  = f(p, be)

The parameter vector is ``w = [th; be]``. Jacobians are computed from the
structured coefficients of Appendix A (``Mth``, ``Gth``, ``Np``, ``Nbe``)
and the closed loop of Appendix B; the directional derivative of the
Jacobians (needed by the tangent-hyperbolas method, MATH.md 4.2) follows
from the same structure by the product rule. Nothing is differenced
numerically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..names import check_names
from .base import ExplicitLoop, JacobianDerivative, Model, ModelEvaluation
from .checks import check_bounds
from .nonlinear import Nonlinearity, NonlinearityEvaluation, as_nonlinearity
from .parametric import ConstantMatrix, ParametricMatrix, as_parametric
from .sparsity import ThetaProducts
from .thin_products import times_transposed
from .units import declared_units

__all__ = ["IllPosedLoopError", "JacobianDerivativeParts", "JacobianParts", "LFTModel"]

_MATRICES = ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22")
#: The blocks of Appendix A's coefficients, multiplying ``x``, ``u`` and ``q``.
_COEFFICIENTS = {"Mth": ("A", "B1", "B2"), "Hth": ("C1", "D11", "D12"),
                 "Gth": ("C2", "D21", "D22")}


class IllPosedLoopError(ValueError):
    """The algebraic loop ``p = C2 x + D21 u + D22 f(p, be)`` has no regular solution.

    Attributes
    ----------
    time : float
        The first time [s] at which it failed.
    """

    def __init__(self, message: str, time: float):
        super().__init__(message)
        self.time = time


@dataclass(frozen=True)
class _Values:
    """Matrix values and their derivatives at one parameter vector."""

    M: dict[str, np.ndarray]  # value, (rows, cols)
    dM: dict[str, np.ndarray]  # (d, rows, cols), global theta order
    d2M: dict[str, np.ndarray] | None  # (d, d, rows, cols)


@dataclass(frozen=True)
class JacobianParts:
    """``phi``, ``h`` and their Jacobians, kept in the LFT's low-rank form.

    ``fx = A + B2 qz[:, :, :n]``, ``fw = [Mth, 0] + B2 qz[:, :, n:]``, and
    ``hx``, ``hw`` alike with ``C1``, ``D12``, ``Hth``; ``qz = dq/dz`` is
    (N, nq, n + nw) and ``Mth``, ``Hth`` are (N, rows, d), views of their
    transposes (N, d, rows). ``f_in = B1 u + B2 q`` is the part of ``f`` that
    is not ``A x`` (the linearisation's forcing needs it alone). ``f``, ``h``
    and ``f_in`` are None where the parts were asked without the values.
    """

    f: np.ndarray | None
    h: np.ndarray | None
    A: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D12: np.ndarray
    qz: np.ndarray
    Mth: np.ndarray
    Hth: np.ndarray
    f_in: np.ndarray | None = None


@dataclass(frozen=True)
class JacobianDerivativeParts:
    """The directional derivative of the Jacobians in low-rank form.

    ``dfx = dA + dB2 qz_x + B2 dqz_x``, ``dfw = [dMth, 0] + dB2 qz_w + B2 dqz_w``,
    and the output rows alike with ``dC1``, ``dD12``, ``D12``, ``dHth``.
    """

    dA: np.ndarray
    dB2: np.ndarray
    B2: np.ndarray
    dC1: np.ndarray
    dD12: np.ndarray
    D12: np.ndarray
    qz: np.ndarray
    dqz: np.ndarray
    dMth: np.ndarray
    dHth: np.ndarray


class LFTModel(Model):
    """A parameter-dependent linear system with a static nonlinearity in feedback.

    Parameters
    ----------
    A : array_like or ParametricMatrix, shape (n, n)
        State matrix.
    B1, B2, C1, C2, D11, D12, D21, D22 : array_like or ParametricMatrix, optional
        The other blocks of eqs. (8)-(10); a missing one is zero of the right
        shape. Each may be a numeric array, an
        :class:`~lftid.models.parametric.AffineMatrix`, a
        :class:`~lftid.models.parametric.SymbolicMatrix` or a ``sympy.Matrix``.
    nonlinearity : Nonlinearity, element or list of elements, optional
        The static element ``q = f(p, be)`` (eq. 11), see
        :mod:`lftid.models.nonlinear`. ``None``: a linear model.
    theta : sequence of str, optional
        Order of the linear-part parameters ``th``. Default: as they first
        appear in ``A, B1, ..., D22``.
    states, inputs, outputs : sequence of str, optional
        Signal names (default ``x1..``, ``u1..``, ``y1..``).
    loop_tol, loop_maxiter : float, int
        Newton iteration for the algebraic loop when ``D22 != 0``.
    bounds : mapping of str to (float, float), optional
        Physical bounds on parameters, added to those the nonlinear elements
        declare (:attr:`parameter_bounds`).
    units : mapping of str to str, optional
        Units of inputs, outputs, states or parameters by name (``{"alpha":
        "rad"}``): records in other units are refused (:mod:`lftid.models.units`).

    Examples
    --------
    >>> import numpy as np
    >>> from lftid import LFTModel, AffineMatrix, Cubic
    >>> A = AffineMatrix([[0, 1], [0, 0]], {"k": [[0, 0], [-1, 0]]})
    >>> model = LFTModel(A, B1=[[0], [1]], B2=[[0], [-1]], C1=[[1, 0]],
    ...                  C2=[[0, 1]], nonlinearity=Cubic("be"))
    >>> model.parameter_names
    ('k', 'be')
    """

    def __init__(self, A: object, B1: object = None, B2: object = None, C1: object = None,
                 C2: object = None, D11: object = None, D12: object = None, D21: object = None,
                 D22: object = None, *, nonlinearity: object = None,
                 theta: Sequence[str] | None = None, states: Sequence[str] | None = None,
                 inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                 name: str | None = None, loop_tol: float = 1e-12, loop_maxiter: int = 50,
                 bounds: Mapping[str, tuple[float, float]] | None = None,
                 units: Mapping[str, str] | None = None):
        given = dict(A=A, B1=B1, B2=B2, C1=C1, C2=C2, D11=D11, D12=D12, D21=D21, D22=D22)
        mats: dict[str, ParametricMatrix | None] = {
            k: (None if v is None else as_parametric(v, k)) for k, v in given.items()}
        self.nonlinearity: Nonlinearity | None = (
            None if nonlinearity is None else as_nonlinearity(nonlinearity))

        if mats["A"] is None:
            raise ValueError("`A` is required.")
        n, n2 = mats["A"].shape
        if n != n2:
            raise ValueError(f"`A` must be square, got shape {(n, n2)}.")
        nl = self.nonlinearity
        dims = {"n": n, "m": None, "r": None, "np": nl.n_in if nl else None,
                "nq": nl.n_out if nl else None}
        layout = {"A": ("n", "n"), "B1": ("n", "m"), "B2": ("n", "nq"), "C1": ("r", "n"),
                  "D11": ("r", "m"), "D12": ("r", "nq"), "C2": ("np", "n"),
                  "D21": ("np", "m"), "D22": ("np", "nq")}
        for key, (ra, ca) in layout.items():
            M = mats[key]
            if M is None:
                continue
            for axis, dim in zip((0, 1), (ra, ca), strict=True):
                size = M.shape[axis]
                if dims[dim] is None:
                    dims[dim] = size
                elif dims[dim] != size:
                    raise ValueError(
                        f"`{key}` has shape {M.shape}, but its "
                        f"{'rows' if axis == 0 else 'columns'}"
                        f" must number {dims[dim]} ({dim} = {dims[dim]} from the other blocks"
                        f"{' and the nonlinearity' if dim in ('np', 'nq') and nl else ''}).")
        if inputs is not None and dims["m"] is None:
            dims["m"] = len(inputs)
        if outputs is not None and dims["r"] is None:
            dims["r"] = len(outputs)
        for dim in dims:
            if dims[dim] is None:
                dims[dim] = 0
        if (dims["np"] or dims["nq"]) and nl is None:
            raise ValueError("`B2`, `C2`, `D12`, `D21` or `D22` is given but no `nonlinearity`.")
        self._dims = dims
        for key, (ra, ca) in layout.items():
            if mats[key] is None:
                mats[key] = ConstantMatrix.zeros(dims[ra], dims[ca])
        self._mats: dict[str, ParametricMatrix] = mats  # type: ignore[assignment]

        used: list[str] = []
        for key in _MATRICES:
            for p in self._mats[key].parameter_names:
                if p not in used:
                    used.append(p)
        if theta is None:
            theta = used
        theta = tuple(str(t) for t in theta)
        missing = [p for p in used if p not in theta]
        if missing:
            raise ValueError(f"`theta` omits the parameters {missing} used by the matrices.")
        if len(set(theta)) != len(theta):
            raise ValueError(f"`theta` repeats names: {theta}.")
        be_names = nl.parameter_names if nl else ()
        clash = sorted(set(theta) & set(be_names))
        if clash:
            raise ValueError(f"the names {clash} are used both by the matrices and by the "
                             "nonlinearity; give them distinct names.")
        self.theta_names: tuple[str, ...] = theta
        self.beta_names: tuple[str, ...] = tuple(be_names)
        self.parameter_names = theta + tuple(be_names)
        self._declared_bounds = {**(nl.parameter_bounds() if nl else {}), **{
            k: (lo, hi) for k, lo, hi in check_bounds(bounds, self.parameter_names)}}
        self._index = {key: np.array([theta.index(p) for p in self._mats[key].parameter_names],
                                     dtype=int) for key in _MATRICES}
        self._build_products()
        self.state_names = check_names(states, n, "x", "states")
        self.input_names = check_names(inputs, dims["m"], "u", "inputs")
        self.output_names = check_names(outputs, dims["r"], "y", "outputs")
        self.name = name or "LFTModel"
        self._declared_units = declared_units(units, self.input_names, self.output_names,
                                              self.state_names, self.parameter_names)
        self._loop_is_algebraic = not (self._mats["D22"].is_zero or dims["nq"] == 0)
        self.loop_tol = float(loop_tol)
        self.loop_maxiter = int(loop_maxiter)

    # -- structure ------------------------------------------------------------

    def _build_products(self) -> None:
        """The sparse products of Appendix A's coefficients, from the blocks' supports (once).

        ``(dK/dth) z`` for ``Mth``, ``Hth``, ``Gth`` (eqs. A5-A7), and for their
        directional derivatives (tangent hyperbolas) the terms ``(d2K/dth dth
        . dth) z`` (non-affine blocks only: an affine block's vanish) and
        ``(dK/dth) dz``.
        """
        d = len(self.theta_names)
        support = {}
        for key in _MATRICES:
            mat, idx = self._mats[key], self._index[key]
            full = np.zeros((d, *mat.shape), dtype=bool)
            if idx.size:
                full[idx] = mat.d1_support()
            support[key] = full

        def second(key: str) -> np.ndarray:
            return support[key] if not self._mats[key].is_affine else \
                np.zeros_like(support[key])

        self._products = {name: ThetaProducts([support[k] for k in keys])
                          for name, keys in _COEFFICIENTS.items()}
        # d/de of (dKx/dth) x + (dKu/dth) u + (dKq/dth) q along (dx, dq, dth)
        self._d_products = {name: ThetaProducts([second(kx), support[kx], second(ku),
                                                 second(kq), support[kq]])
                            for name, (kx, ku, kq) in _COEFFICIENTS.items()}

    @property
    def n_loop(self) -> tuple[int, int]:
        """``(np, nq)``: sizes of the nonlinearity's input `p` and output `q`."""
        return self._dims["np"], self._dims["nq"]

    @property
    def n_theta(self) -> int:
        return len(self.theta_names)

    @property
    def loop_is_algebraic(self) -> bool:
        """Whether ``p`` depends on ``q`` (``D22 != 0``): the loop is then solved by Newton."""
        return self._loop_is_algebraic

    def explicit_loop(self, w: np.ndarray) -> ExplicitLoop | None:
        """The model taken apart at ``w`` (nw,) where its loop is explicit (``D22 = 0``).

        See :meth:`Model.explicit_loop`; None for an algebraic loop.
        """
        if self._loop_is_algebraic:
            return None
        w = np.asarray(w, dtype=float)
        d = self.n_theta
        M = self._values(w[:d], 0).M
        be = w[d:]
        nl = self.nonlinearity
        if nl is None:
            def q_of(p: np.ndarray) -> np.ndarray:
                return np.zeros(0)
            forms: list[tuple[int, list[float]]] | None = []
        else:
            def q_of(p: np.ndarray) -> np.ndarray:
                return nl.evaluate(p[None, :], be, order=0).q[0]
            forms = nl.scalar_forms(be)
        mats = [np.ascontiguousarray(M[k], dtype=float) for k in ("A", "B1", "B2", "C2", "D21")]
        return ExplicitLoop(*mats, q_of, forms)

    def matrix(self, key: str) -> ParametricMatrix:
        """The parameterised block ``key`` (``"A"``, ``"B1"``, ..., ``"D22"``)."""
        if key not in self._mats:
            raise ValueError(f"unknown block {key!r}; the blocks are {list(_MATRICES)}.")
        return self._mats[key]

    def matrices(self, params: object) -> dict[str, np.ndarray]:
        """Numeric values of all nine blocks at the given parameters."""
        w = self.parameter_vector(params)
        return {k: v.copy() for k, v in self._values(w[: self.n_theta], 0).M.items()}

    def _values(self, th: np.ndarray, order: int) -> _Values:
        d = self.n_theta
        M, dM, d2M = {}, {}, ({} if order >= 2 else None)
        for key in _MATRICES:
            mat, idx = self._mats[key], self._index[key]
            local = th[idx]
            M[key] = mat.value(local)
            if order >= 1:
                full = np.zeros((d, *mat.shape))
                if idx.size:
                    full[idx] = mat.d1(local)
                dM[key] = full
            if order >= 2:
                full2 = np.zeros((d, d, *mat.shape))
                if idx.size and not mat.is_affine:
                    full2[np.ix_(idx, idx)] = mat.d2(local)
                d2M[key] = full2
        return _Values(M, dM, d2M)

    # -- the loop (eq. 10-11) ---------------------------------------------------

    def _solve_loop(self, t: np.ndarray, x: np.ndarray, u: np.ndarray, be: np.ndarray,
                    V: _Values, order: int) -> tuple[np.ndarray, NonlinearityEvaluation]:
        nl = self.nonlinearity
        M = V.M
        p_lin = x @ M["C2"].T
        p_lin += times_transposed(u, M["D21"])
        if not self._loop_is_algebraic:
            return p_lin, nl.evaluate(p_lin, be, order=order)
        # Newton on g(p) = p - p_lin - D22 f(p): the model is well posed where
        # I - D22 df/dp is invertible (MATH.md section 1).
        D22 = M["D22"]
        eye = np.eye(p_lin.shape[1])
        p = p_lin.copy()
        for _ in range(self.loop_maxiter):
            ev = nl.evaluate(p, be, order=1)
            g = p - p_lin - ev.q @ D22.T
            K = eye - np.einsum("ij,njk->nik", D22, ev.q_p)
            self._check_regular(K, t, "Newton iteration of the loop")
            step = np.linalg.solve(K, g[..., None])[..., 0]
            p = p - step
            if np.all(np.abs(step) <= self.loop_tol * (1.0 + np.abs(p))):
                break
        else:
            bad = np.flatnonzero(np.any(np.abs(step) > self.loop_tol * (1.0 + np.abs(p)),
                                        axis=1))
            raise IllPosedLoopError(
                f"the algebraic loop p = C2 x + D21 u + D22 f(p, be) did not converge in "
                f"{self.loop_maxiter} Newton steps at t = {t[bad[0]]:.6g} s "
                f"({bad.size} time points fail).", float(t[bad[0]]))
        ev = nl.evaluate(p, be, order=order)
        return p, ev

    @staticmethod
    def _check_regular(K: np.ndarray, t: np.ndarray, where: str) -> None:
        cond = np.linalg.cond(K)
        bad = np.flatnonzero(~np.isfinite(cond) | (cond > 1e13))
        if bad.size:
            raise IllPosedLoopError(
                f"the LFT is not well posed: I - D22 df/dp is singular (condition number "
                f"{cond[bad[0]]:.3g}) at t = {t[bad[0]]:.6g} s, in the {where}.", float(t[bad[0]]))

    def loop(self, t: np.ndarray, x: np.ndarray, w: np.ndarray,
             u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The loop signals ``p`` (N, np) and ``q`` (N, nq) at N points."""
        t, x, w, u = self._check(t, x, w, u)
        if self.nonlinearity is None:
            return np.zeros((len(t), 0)), np.zeros((len(t), 0))
        V = self._values(w[: self.n_theta], 0)
        p, ev = self._solve_loop(t, x, u, w[self.n_theta:], V, 0)
        return p, ev.q

    # -- the Model contract -----------------------------------------------------

    def _check(self, t, x, w, u):
        t = np.asarray(t, dtype=float).reshape(-1)
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        N = t.shape[0]
        if x.shape != (N, self.n_states):
            raise ValueError(f"`x` must have shape {(N, self.n_states)}, got {x.shape}.")
        if u.shape != (N, self.n_inputs):
            if u.size == 0 and self.n_inputs == 0:
                u = np.zeros((N, 0))
            else:
                raise ValueError(f"`u` must have shape {(N, self.n_inputs)}, got {u.shape}.")
        w = np.asarray(w, dtype=float).reshape(-1)
        if w.shape != (self.n_parameters,):
            raise ValueError(f"`w` must have {self.n_parameters} entries "
                             f"{list(self.parameter_names)}, got {w.shape}.")
        return t, x, w, u

    def evaluate(self, t, x, w, u, order=0):
        if order == 0:
            t, x, w, u = self._check(t, x, w, u)
            V = self._values(w[: self.n_theta], 0)
            q = self._loop_output(t, x, u, w[self.n_theta:], V)
            f, h = self._rhs_output(x, u, q, V.M)
            return ModelEvaluation(f, h)
        parts = self.jacobian_parts(t, x, w, u)
        fx, fw = self._close(parts.A, parts.Mth, parts.B2, parts.qz)
        hx, hw = self._close(parts.C1, parts.Hth, parts.D12, parts.qz)
        return ModelEvaluation(parts.f, parts.h, fx, fw, hx, hw)

    def _loop_output(self, t, x, u, be, V: _Values) -> np.ndarray:
        if self.nonlinearity is None:
            return np.zeros((len(t), 0))
        return self._solve_loop(t, x, u, be, V, 0)[1].q

    @staticmethod
    def _rhs_output(x, u, q, M) -> tuple[np.ndarray, np.ndarray]:
        f = x @ M["A"].T + u @ M["B1"].T + q @ M["B2"].T
        h = x @ M["C1"].T + u @ M["D11"].T + q @ M["D12"].T
        return f, h

    def jacobian_parts(self, t, x, w, u, values: bool = True) -> JacobianParts:
        """``phi``, ``h`` and their Jacobians in the LFT's own low-rank form.

        The estimator propagates with ``fx = A + B2 dq/dx`` without ever
        forming the (N, n, n) array; :meth:`evaluate` closes it. With
        ``values=False`` ``f``, ``h`` and ``f_in`` are not formed (a
        linearisation point whose Jacobians alone are used).
        """
        t, x, w, u = self._check(t, x, w, u)
        d = self.n_theta
        V = self._values(w[:d], 1)
        M = V.M
        N = len(t)
        if self.nonlinearity is None:
            q = np.zeros((N, 0))
            ev = None
        else:
            _p, ev = self._solve_loop(t, x, u, w[d:], V, 1)
            q = ev.q
        f = h = f_in = None
        if values:
            f_in = times_transposed(u, M["B1"])
            f_in += times_transposed(q, M["B2"])
            f = x @ M["A"].T
            f += f_in
            h = x @ M["C1"].T
            h += times_transposed(u, M["D11"])
            h += times_transposed(q, M["D12"])
        coeffs = self._coefficients(x, u, q, V)
        qz = self._loop_jacobian(t, ev, coeffs, V) if self.nonlinearity \
            else np.zeros((N, 0, self.n_states + self.n_parameters))
        return JacobianParts(f, h, M["A"], M["B2"], M["C1"], M["D12"], qz, coeffs["Mth"],
                              coeffs["Hth"], f_in)

    def _coefficients(self, x, u, q, V: _Values) -> dict[str, np.ndarray]:
        """``Mth``, ``Hth``, ``Gth`` of Appendix A (eqs. A5-A7), each (N, rows, d).

        Column l is ``(dKx/dth_l) x + (dKu/dth_l) u + (dKq/dth_l) q``, formed
        from the slices' non-zero entries (:class:`~.sparsity.ThetaProducts`);
        each is a view of its (N, d, rows) transpose.
        """
        dM = V.dM
        return {name: self._products[name]([dM[k] for k in keys], (x, u, q)
                                           ).transpose(0, 2, 1)
                for name, keys in _COEFFICIENTS.items()}

    def _loop_jacobian(self, t, ev: NonlinearityEvaluation, coeffs, V: _Values) -> np.ndarray:
        """``dq/dz`` (N, nq, n + nw), closing the loop (Appendix B).

        With ``K = I - Np D22``, ``dq/dz = K^-1 [Np Gx, Np Gth, Nbe]``; by the
        push-through identity ``Np W = K^-1 Np`` with ``W = (I - D22 Np)^-1``
        this is MATH.md's ``MxB = Mx + Lx Np W Gx`` etc.
        """
        Np, Nbe = ev.q_p, ev.q_be
        Gx = V.M["C2"]
        R = np.concatenate([np.einsum("nij,jk->nik", Np, Gx),
                            np.einsum("nij,njk->nik", Np, coeffs["Gth"]), Nbe], axis=2)
        if not self._loop_is_algebraic:
            return R
        K = np.eye(Np.shape[1]) - np.einsum("nij,jk->nik", Np, V.M["D22"])
        self._check_regular(K, t, "closed-loop Jacobian")
        return np.linalg.solve(K, R)

    def _close(self, Kx: np.ndarray, Kth: np.ndarray, Kq: np.ndarray, qz: np.ndarray):
        """Jacobian ``[Kx, Kth, 0] + Kq dq/dz`` split into x- and w-columns."""
        n = self.n_states
        N = Kth.shape[0]
        Jq = np.matmul(Kq, qz)  # broadcast over N: one BLAS call per point, no einsum loop
        jx = Kx[None] + Jq[:, :, :n]
        jw = Jq[:, :, n:].copy()
        jw[:, :, : self.n_theta] += Kth
        return jx if jx.shape[0] == N else np.broadcast_to(jx, (N, *Kx.shape)).copy(), jw

    def jacobian_derivative(self, t, x, w, u, dx, dw):
        parts = self.jacobian_derivative_parts(t, x, w, u, dx, dw)
        dfx, dfw = self._d_close(parts.dA, parts.dMth, parts.B2, parts.dB2, parts.qz, parts.dqz)
        dhx, dhw = self._d_close(parts.dC1, parts.dHth, parts.D12, parts.dD12, parts.qz,
                                 parts.dqz)
        return JacobianDerivative(dfx, dfw, dhx, dhw)

    def jacobian_derivative_parts(self, t, x, w, u, dx, dw) -> JacobianDerivativeParts:
        """The directional derivative of the Jacobians in low-rank form.

        ``dfx = dA + dB2 dq/dx + B2 d(dq/dx)``: constant plus rank ``2 nq``;
        :meth:`jacobian_derivative` closes it.
        """
        t, x, w, u = self._check(t, x, w, u)
        N, n, d = len(t), self.n_states, self.n_theta
        dx = np.asarray(dx, dtype=float)
        dw = np.asarray(dw, dtype=float).reshape(-1)
        if dx.shape != x.shape:
            raise ValueError(f"`dx` must have shape {x.shape}, got {dx.shape}.")
        if dw.shape != w.shape:
            raise ValueError(f"`dw` must have shape {w.shape}, got {dw.shape}.")
        th, be = w[:d], w[d:]
        dth, dbe = dw[:d], dw[d:]
        V = self._values(th, 2)
        M, dM, d2M = V.M, V.dM, V.d2M
        # Directional derivatives of the blocks: dK = sum_l dK/dth_l dth_l.
        dK = {k: np.tensordot(dth, dM[k], axes=(0, 0)) for k in _MATRICES}
        # d/de of column l of dK/dth: sum_m d2K/dth_l dth_m dth_m
        ddK = {k: np.tensordot(d2M[k], dth, axes=(1, 0)) for k in _MATRICES}  # (d, r, c)

        if self.nonlinearity is None:
            q = dq = np.zeros((N, 0))
            qz = dqz = np.zeros((N, 0, n + self.n_parameters))
        else:
            _p, ev = self._solve_loop(t, x, u, be, V, 2)
            q = ev.q
            coeffs = self._coefficients(x, u, q, V)
            qz = self._loop_jacobian(t, ev, coeffs, V)
            dz = np.concatenate([dx, np.broadcast_to(dw, (N, dw.size))], axis=1)
            dq = np.einsum("nik,nk->ni", qz, dz)
            # total derivative of the loop input along dz: p = C2 x + D21 u + D22 q
            dp = (dx @ M["C2"].T + x @ dK["C2"].T + u @ dK["D21"].T + q @ dK["D22"].T
                  + dq @ M["D22"].T)
            dNp = np.einsum("nijk,nk->nij", ev.q_pp, dp) + np.einsum("nijb,b->nij", ev.q_pbe,
                                                                      dbe)
            dNbe = np.einsum("nija,nj->nia", ev.q_pbe, dp) + np.einsum("niab,b->nia",
                                                                        ev.q_bebe, dbe)
            dGth = self._d_th_block("Gth", x, u, q, dx, dq, ddK, dM)
            Np, _Nbe, Gth = ev.q_p, ev.q_be, coeffs["Gth"]
            dR = np.concatenate([
                np.einsum("nij,jk->nik", dNp, M["C2"]) + np.einsum("nij,jk->nik", Np, dK["C2"]),
                np.einsum("nij,njk->nik", dNp, Gth) + np.einsum("nij,njk->nik", Np, dGth),
                dNbe], axis=2)
            if self._loop_is_algebraic:
                # d(K^-1 R) = K^-1 (dR - dK K^-1 R), K = I - Np D22
                Kmat = np.eye(Np.shape[1]) - np.einsum("nij,jk->nik", Np, M["D22"])
                dKmat = -(np.einsum("nij,jk->nik", dNp, M["D22"])
                          + np.einsum("nij,jk->nik", Np, dK["D22"]))
                dqz = np.linalg.solve(Kmat, dR - np.einsum("nij,njk->nik", dKmat, qz))
            else:
                dqz = dR
        dMth = self._d_th_block("Mth", x, u, q, dx, dq, ddK, dM)
        dHth = self._d_th_block("Hth", x, u, q, dx, dq, ddK, dM)
        return JacobianDerivativeParts(dK["A"], dK["B2"], M["B2"], dK["C1"], dK["D12"],
                                        M["D12"], qz, dqz, dMth, dHth)

    def _d_th_block(self, name, x, u, q, dx, dq, ddK, dM):
        """Directional derivative of ``(dKx/dth) x + (dKu/dth) u + (dKq/dth) q`` (N, rows, d).

        ``(ddKx) x + (dKx) dx + (ddKu) u + (ddKq) q + (dKq) dq`` by the sparse
        products; the terms of an affine block's ``ddK`` vanish and are skipped.
        """
        kx, ku, kq = _COEFFICIENTS[name]
        return self._d_products[name]([ddK[kx], dM[kx], ddK[ku], ddK[kq], dM[kq]],
                                      (x, dx, u, q, dq)).transpose(0, 2, 1)

    def _d_close(self, dKx, dKth, Kq, dKq, qz, dqz):
        n = self.n_states
        N = dKth.shape[0]
        dJq = np.matmul(dKq, qz) + np.matmul(Kq, dqz)
        jx = dKx[None] + dJq[:, :, :n]
        jw = dJq[:, :, n:].copy()
        jw[:, :, : self.n_theta] += dKth
        return np.broadcast_to(jx, (N, *dKx.shape)).copy() if jx.shape[0] != N else jx, jw

    def __repr__(self) -> str:
        nq = self._dims["nq"]
        return (f"LFTModel(name={self.name!r}, states={len(self.state_names)}, inputs="
                f"{list(self.input_names)}, outputs={list(self.output_names)}, theta="
                f"{list(self.theta_names)}, be={list(self.beta_names)}, loop={nq} channel(s)"
                f"{', algebraic' if self._loop_is_algebraic else ''})")
