"""What the model is measured and loaded by: :class:`Sensor` and the nonlinear :class:`Link`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from lftid.ase.modal import ModalModel
from lftid.models.nonlinear import Cubic, ScalarElement

__all__ = ["Link", "Sensor", "link_rows", "sensor_rows"]

_SENSOR_KINDS = ("displacement", "velocity", "acceleration")
_LINK_KINDS = ("damping", "stiffness")
_CUBIC_BE = Cubic("be")  # the default element of a Link: eq. 45


@dataclass(frozen=True)
class Sensor:
    """A sensor at a named point of the mode shapes (MATH.md eqs. 14-17).

    The point's displacement is ``y = Phi_yh xi + Phi_yc dc`` (eq. 14,
    :class:`~lftid.ase.modal.ModeShapes`); the sensor reads it, its rate or
    its second derivative. The acceleration (eq. 17) is
    ``Phi_yh xi'' + Phi_yc dc''`` with ``xi''`` from the xi'' block row of
    the model (``A``, and ``B1``, ``B2`` where the actuator or a nonlinear
    link act directly on it).

    Attributes
    ----------
    name : str
        Output name.
    point : str
        Point of the modal model's mode shapes.
    kind : {"displacement", "velocity", "acceleration"}
    """

    name: str
    point: str
    kind: Literal["displacement", "velocity", "acceleration"] = "displacement"

    def __post_init__(self) -> None:
        if self.kind not in _SENSOR_KINDS:
            raise ValueError(f"`kind` must be one of {_SENSOR_KINDS}; got {self.kind!r}.")


@dataclass(frozen=True)
class Link:
    """A local nonlinear element between two points (MATH.md eqs. 18, 45, 46).

    The element's input is the relative rate (``kind="damping"``)
    ``p = Phi_n [xi'; dc']`` or the relative displacement
    (``kind="stiffness"``) ``p = Phi_n [xi; dc]``, with ``Phi_n = Phi_a -
    Phi_b`` the difference of the points' mode-shape rows (eq. 46:
    ``Phi_nh = Phi_ah - Phi_wh``, ``Phi_nc = Phi_ac - Phi_wc``). Its output
    ``q = f(p, be)`` is the force (moment) the element exerts on point a,
    opposing the motion for a positive coefficient; its generalized force
    is ``-Phi_nh^T q`` (``B2 = [0; -MhhB^-1 Phi_nh^T; 0]``, eq. 18). The
    prescribed control coordinates take no reaction (their motion is the
    actuator's).

    Attributes
    ----------
    point_a : str
    point_b : str or None
        None: the element is grounded (``Phi_b = 0``).
    kind : {"damping", "stiffness"}
    element : ScalarElement
        ``q = f(p, be)``, e.g. ``Cubic("be")`` (eq. 45) or ``Linear("c")``;
        every link needs its own parameter names.
    """

    point_a: str
    point_b: str | None = None
    kind: Literal["damping", "stiffness"] = "damping"
    element: ScalarElement = _CUBIC_BE

    def __post_init__(self) -> None:
        if self.kind not in _LINK_KINDS:
            raise ValueError(f"`kind` must be one of {_LINK_KINDS}; got {self.kind!r}.")
        if not isinstance(self.element, ScalarElement):
            raise TypeError(
                f"`element` must be a ScalarElement (e.g. Cubic('be')); got "
                f"{type(self.element).__name__}."
            )
        if self.point_a == self.point_b:
            raise ValueError(f"a link joins two different points; got {self.point_a!r} twice.")


def _point(modal: ModalModel, name: str | None, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Mode-shape rows ``(Phi_h (n,), Phi_c (nc,))`` of a point (zeros for None: the ground)."""
    if name is None:
        return np.zeros(modal.n_modes), np.zeros(modal.n_controls)
    if name not in modal.points:
        raise ValueError(
            f"{what}: unknown point {name!r}; the modal model has {len(modal.points)} points"
            + (f", e.g. {list(modal.points)[:6]}" if len(modal.points) else "") + "."
        )
    h, c = modal.points[name]
    return np.asarray(h, dtype=float), np.asarray(c, dtype=float)


def sensor_rows(modal: ModalModel, sensors: tuple[Sensor, ...]
                ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(kind, Phi_yh, Phi_yc)`` of every sensor (eq. 14)."""
    for s in sensors:
        if not isinstance(s, Sensor):
            raise TypeError(f"`sensors` must hold Sensor objects; got {type(s).__name__}.")
    return [(s.kind, *_point(modal, s.point, f"sensor {s.name!r}")) for s in sensors]


def link_rows(modal: ModalModel, links: tuple[Link, ...]
              ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(kind, Phi_nh, Phi_nc)`` of every link: the points' difference (eq. 46)."""
    for lk in links:
        if not isinstance(lk, Link):
            raise TypeError(f"`links` must hold Link objects; got {type(lk).__name__}.")
    rows = []
    for lk in links:
        ha, ca = _point(modal, lk.point_a, "link `point_a`")
        hb, cb = _point(modal, lk.point_b, "link `point_b`")
        rows.append((lk.kind, ha - hb, ca - cb))
    return rows
