"""Control-surface actuators: :class:`Actuator`, the actuator of MATH.md eq. 44, their specs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lftid.ase.modal import ModalModel

__all__ = ["ACTUATOR_EQ44", "EQ44_DEN", "EQ44_NUM", "Actuator", "actuators_for", "check_finite"]

#: Numerator and denominator (highest power first) of the actuator of MATH.md eq. 44.
EQ44_NUM: tuple[float, ...] = (6751689.0,)
EQ44_DEN: tuple[float, ...] = (1.0, 259.97, 66157.39, 6751689.0)


def check_finite(arr: np.ndarray, name: str) -> np.ndarray:
    """``arr`` itself, or a ValueError naming ``name`` where it has a non-finite entry."""
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite entries.")
    return arr


@dataclass(frozen=True, eq=False)
class Actuator:
    """A linear control-surface actuator ``xc' = A xc + B uac``, ``dc = C xc``.

    The assembly (eq. 13) needs the deflection and its first two
    derivatives; they follow from the state as ``[dc; dc'; dc''] =
    [C; C A; C A^2] xc + [0; 0; C A B] uac``, which needs a relative degree
    of at least 2 (``D = 0`` and ``C B = 0``: a first-order actuator would
    give an infinite acceleration for a step command).

    Build it with :meth:`from_tf` or :meth:`from_ss`.

    Attributes
    ----------
    A : ndarray, shape (na, na)
        [1/s].
    B : ndarray, shape (na,)
        Input vector [rad / (rad s)] (per unit command).
    C : ndarray, shape (na,)
        Output row: ``dc = C xc`` [rad].
    derivative_states : bool
        True when the states are exactly ``dc, dc', .., dc^(na-1)`` (then
        named ``dc, dcd, dcdd, ..``); otherwise they are named ``xac_1 ..``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    derivative_states: bool = False

    def __post_init__(self) -> None:
        A = check_finite(np.atleast_2d(np.asarray(self.A, dtype=float)), "A")
        na = A.shape[0]
        if A.shape != (na, na) or na == 0:
            raise ValueError(f"actuator `A` must be square and non-empty; got shape {A.shape}.")
        B = check_finite(np.asarray(self.B, dtype=float).reshape(-1), "B")
        C = check_finite(np.asarray(self.C, dtype=float).reshape(-1), "C")
        if B.shape != (na,) or C.shape != (na,):
            raise ValueError(
                f"actuator `B` and `C` must have {na} entries (one input, one output); got "
                f"{B.size} and {C.size}."
            )
        scale = max(float(np.abs(C).max() * np.abs(B).max()), np.finfo(float).tiny)
        cab = float(C @ A @ B)
        if abs(float(C @ B)) > 1e-12 * max(scale, abs(cab)):
            raise ValueError(
                "the actuator's relative degree is 1 (C B != 0): dc'' would need the "
                "derivative of the command. Use an actuator of relative degree >= 2."
            )
        for arr in (A, B, C):
            arr.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "derivative_states", bool(self.derivative_states))

    @classmethod
    def from_tf(cls, num: Sequence[float] | float, den: Sequence[float]) -> Actuator:
        """Actuator from a transfer function ``dc(s)/uac(s) = num(s) / den(s)``.

        Controllable canonical form. With a constant numerator ``b0`` the
        states are the deflection and its derivatives, ``xc = [dc, dc', ..,
        dc^(n-1)]`` (``A`` the companion matrix of ``den``, ``B = b0 e_n``,
        ``C = e_1``), so for eq. 44 they ARE ``dc, dc', dc''``; with zeros,
        the phase variables of ``1/den`` (``C`` holds the numerator).

        Parameters
        ----------
        num, den : array_like
            Polynomial coefficients, highest power first (the
            :mod:`scipy.signal` convention); ``deg num <= deg den - 2``.

        Returns
        -------
        Actuator
        """
        num_a = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
        den_a = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
        check_finite(num_a, "num")
        check_finite(den_a, "den")
        if den_a.size < 3:
            raise ValueError(f"`den` must have degree >= 2; got {den_a.size - 1}.")
        if num_a.size == 0:
            raise ValueError("`num` is zero.")
        n = den_a.size - 1
        if num_a.size - 1 > n - 2:
            raise ValueError(
                f"the actuator needs relative degree >= 2 (deg num <= deg den - 2); got "
                f"deg num = {num_a.size - 1}, deg den = {n}."
            )
        a = den_a[1:] / den_a[0]  # a_{n-1} .. a_0
        num_a = num_a / den_a[0]
        A = np.zeros((n, n))
        A[:-1, 1:] = np.eye(n - 1)
        A[-1] = -a[::-1]
        if num_a.size == 1:
            B = np.zeros(n)
            B[-1] = num_a[0]
            C = np.zeros(n)
            C[0] = 1.0
            return cls(A, B, C, derivative_states=True)
        B = np.zeros(n)
        B[-1] = 1.0
        C = np.zeros(n)
        C[: num_a.size] = num_a[::-1]
        return cls(A, B, C, derivative_states=False)

    @classmethod
    def from_ss(cls, A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike = 0.0) -> Actuator:
        """Actuator from a single-input single-output state-space model.

        Parameters
        ----------
        A : array_like, shape (na, na)
        B : array_like, shape (na,) or (na, 1)
        C : array_like, shape (na,) or (1, na)
        D : float
            Must be 0 (relative degree >= 2).

        Returns
        -------
        Actuator
            ``derivative_states`` is set when ``[C; C A; ..] = I``.
        """
        if np.any(np.asarray(D, dtype=float) != 0):
            raise ValueError("the actuator's `D` must be 0 (relative degree >= 2).")
        act = cls(A, B, C)
        obs = act.observability()
        if np.allclose(obs, np.eye(act.order), rtol=0.0, atol=1e-12):
            act = cls(act.A, act.B, act.C, derivative_states=True)
        return act

    @property
    def order(self) -> int:
        """Number of actuator states ``na``."""
        return int(self.A.shape[0])

    def observability(self, rows: int | None = None) -> np.ndarray:
        """``[C; C A; C A^2; ..]``, shape (rows, na) (default ``rows = na``)."""
        rows = self.order if rows is None else rows
        out = np.zeros((rows, self.order))
        r = self.C.copy()
        for i in range(rows):
            out[i] = r
            r = r @ self.A
        return out

    def derivative_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``T`` (3, na) and ``S`` (3,) with ``[dc; dc'; dc''] = T xc + S uac``."""
        T = self.observability(3)
        S = np.array([0.0, 0.0, float(self.C @ self.A @ self.B)])
        return T, S

    def frequency_response(self, s: ArrayLike) -> np.ndarray:
        """``dc/uac`` at complex ``s`` [rad/s], shape of `s`."""
        s_arr = np.asarray(s, dtype=complex)
        flat = s_arr.reshape(-1)
        eye = np.eye(self.order)
        out = np.array([self.C @ np.linalg.solve(si * eye - self.A, self.B) for si in flat])
        return out.reshape(s_arr.shape)

    def state_names(self, suffix: str = "") -> tuple[str, ...]:
        """``dc, dcd, dcdd, ..`` (+ suffix) or ``xac<suffix>_1, ..``."""
        if self.derivative_states:
            return tuple("dc" + "d" * j + suffix for j in range(self.order))
        return tuple(f"xac{suffix}_{j + 1}" for j in range(self.order))


#: The third-order actuator of MATH.md eq. 44,
#: ``6751689.0 / (s^3 + 259.97 s^2 + 66157.39 s + 6751689.0)``; states ``dc, dc', dc''``.
ACTUATOR_EQ44 = Actuator.from_tf(EQ44_NUM, EQ44_DEN)


#: What :func:`actuators_for` accepts for one control surface: an
#: :class:`Actuator`, a transfer function ``(num, den)`` or a state space
#: ``(A, B, C[, D])``.
ActuatorSpec = Actuator | Sequence[ArrayLike]


def _one_actuator(spec: ActuatorSpec, what: str) -> Actuator:
    if isinstance(spec, Actuator):
        return spec
    if isinstance(spec, (tuple, list)) and len(spec) == 2:
        return Actuator.from_tf(*spec)
    if isinstance(spec, (tuple, list)) and len(spec) in (3, 4):
        return Actuator.from_ss(*spec)
    raise TypeError(
        f"{what} must be an Actuator, a transfer function (num, den) or a state space "
        f"(A, B, C[, D]); got {type(spec).__name__}."
    )


def actuators_for(
    actuator: ActuatorSpec | Sequence[Actuator] | Mapping[str, ActuatorSpec] | None,
    modal: ModalModel,
) -> tuple[Actuator, ...]:
    """One actuator per control surface of ``modal`` (default :data:`ACTUATOR_EQ44`).

    ``actuator``: one spec for every surface, a list of :class:`Actuator`
    (one per surface) or a mapping ``control name -> spec``.
    """
    names = modal.control_names
    nc = len(names)
    if nc == 0:
        if actuator is not None:
            raise ValueError("`actuator` is given but the modal model has no control modes.")
        return ()
    if actuator is None:
        return (ACTUATOR_EQ44,) * nc
    if isinstance(actuator, Mapping):
        unknown = [k for k in actuator if k not in names]
        missing = [k for k in names if k not in actuator]
        if unknown or missing:
            raise ValueError(
                f"`actuator` maps control names; the controls are {list(names)} (unknown: "
                f"{unknown}, missing: {missing})."
            )
        return tuple(_one_actuator(actuator[k], f"`actuator[{k!r}]`") for k in names)
    if isinstance(actuator, (tuple, list)) and actuator and \
            all(isinstance(a, Actuator) for a in actuator):
        if len(actuator) != nc:
            raise ValueError(f"`actuator` lists {len(actuator)} actuators; there are {nc} "
                             "control surfaces.")
        return tuple(actuator)
    return (_one_actuator(actuator, "`actuator`"),) * nc
