"""The assembled aeroservoelastic model (:class:`GenericUAV`, :func:`generic_uav`) and its
open-loop flutter analysis (:func:`uav_flutter`)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from lftid.ase.aero import StripTheory
from lftid.ase.assembly import ASEModel, Link, Sensor, aeroservoelastic_model
from lftid.ase.flutter import FlutterResult, flutter, pk_flutter
from lftid.ase.modal import ModalModel
from lftid.ase.rfa import RFAResult
from lftid.models.lft import LFTModel
from lftid.models.nonlinear import Cubic, Linear

from .aero import uav_rfa
from .design import UAV_BE_TRUE, UAV_FLUTTER_MODES, UAVDesign, _design
from .lock import uav_lock_number
from .modes import uav_modes
from .structure import UAVStructure


def uav_flutter(
    speeds: Sequence[float] | np.ndarray | None = None,
    *,
    method: Literal["pk", "state-space"] = "pk",
    rho: float = 1.225,
    design: UAVDesign | None = None,
) -> FlutterResult:
    """Open-loop flutter analysis of the UAV at Mach 0.

    Parameters
    ----------
    speeds : array_like, optional
        Airspeeds [m/s], increasing; default 5 to 80 m/s by 1 m/s.
    method : {"pk", "state-space"}
        ``"pk"``: the p-k method on the exact strip theory (elastic branches
        only: the rigid ones start at zero frequency, where the p-k
        iteration has nothing to follow); ``"state-space"``: the eigenvalues
        of the aeroelastic block ``Aae`` of the 38-state model, whose
        aerodynamics are the rational approximation, tracked against speed.
    rho : float
        Air density [kg/m^3].
    design : UAVDesign, optional

    Returns
    -------
    FlutterResult
        For ``"pk"`` the branches are the 12 elastic modes (``mode3 ..``).
    """
    d = _design(design)
    V = np.arange(5.0, 80.0 + 1e-9, 1.0) if speeds is None else np.asarray(speeds, float)
    modal = uav_modes(d)
    if method == "pk":
        el = modal.select(range(2, modal.n_modes))
        st = StripTheory(el, UAVStructure(d).strips(), d.b)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return pk_flutter(el.Mhh, el.Bhh, el.Khh, st, d.b, rho, V)
    if method == "state-space":
        ase = _assemble(d, 45.0, rho, None)
        n_ae = 2 * modal.n_modes + ase.n_lag

        def aeroelastic(Vs: float, rho_: float) -> np.ndarray:
            return ase.state_matrix(Vs, rho_)[:n_ae, :n_ae]

        return flutter(aeroelastic, rho, V)
    raise ValueError(f"`method` must be 'pk' or 'state-space'; got {method!r}.")



def _parameters(modes: tuple[int, int]) -> dict[str, tuple[str, tuple[int, int]]]:
    n = 14
    i, j = modes
    return {"th1": ("A", (n + i, i)), "th2": ("A", (n + j, j))}


def _assemble(design: UAVDesign, V: float, rho: float, element: Any) -> ASEModel:
    modal = uav_modes(design)
    s = UAVStructure(design)
    a_node, w_node = s.actuator_hinge
    links = () if element is None else (
        Link(f"{a_node}.ry", f"{w_node}.ry", kind="damping", element=element),)
    return aeroservoelastic_model(
        modal, uav_rfa(design), V=V, rho=rho, b=design.b,
        sensors=(Sensor("q", f"{s.sensor_node}.ry", "velocity"),),
        links=links, parameters=_parameters(UAV_FLUTTER_MODES), name="generic UAV",
    )


@dataclass(frozen=True, eq=False)
class GenericUAV:
    """The generic UAV's aeroservoelastic model at one flight condition.

    Attributes
    ----------
    ase : ASEModel
        The assembled model (eq. 13) with its numeric blocks.
    lft : LFTModel
        The LFT model for simulation and identification: 38 states
        (``xi1..xi14, xid1..xid14, xa1..xa7, dc, dcd, dcdd``), input ``uac``
        (actuator command [rad]), output ``q`` (pitch rate [rad/s]),
        parameters ``th1, th2`` (and ``be`` with a damper).
    true_parameters : dict of str to float
        ``th1``, ``th2`` [1/s^2] (and ``be``: [N m s^3] cubic, [N m s]
        linear).
    V, rho : float
        Airspeed [m/s] and density [kg/m^3].
    damping : {"cubic", "linear"} or None
        The hinge damper, None for the linear plant without it.
    design : UAVDesign
    """

    ase: ASEModel
    lft: LFTModel
    true_parameters: dict[str, float]
    V: float
    rho: float
    damping: str | None
    design: UAVDesign = field(repr=False)

    @property
    def state_names(self) -> tuple[str, ...]:
        """The 38 state names."""
        return self.lft.state_names

    @property
    def modal(self) -> ModalModel:
        """The 14 modes (:func:`uav_modes`)."""
        return self.ase.modal

    @property
    def rfa(self) -> RFAResult:
        """The rational approximation (:func:`uav_rfa`)."""
        return self.ase.rfa

    @property
    def frequencies(self) -> np.ndarray:
        """Natural frequencies of the 14 modes [Hz]."""
        return self.modal.frequencies

    @property
    def flutter_modes(self) -> tuple[int, int]:
        """0-based indices of the aileron and the bending mode of the flutter mechanism."""
        return UAV_FLUTTER_MODES

    @property
    def damper(self) -> Link | None:
        """The hinge damper (points ``"<aileron node>.ry"``, ``"<wing node>.ry"``), if any."""
        return self.ase.links[0] if self.ase.links else None

    def hinge_rotation(self, x: np.ndarray) -> np.ndarray:
        """Relative rotation of the actuator hinge, aileron minus wing [rad].

        ``Phi_nh xi + Phi_nc dc`` (the integral of the damper's ``p``, eq.
        46): the aileron rotation of the paper's Figs. 6 and 8.

        Parameters
        ----------
        x : array_like, shape (N, 38) or (38,)
            States.

        Returns
        -------
        ndarray, shape (N,) or ()
        """
        x = np.asarray(x, dtype=float)
        if x.shape[-1] != self.lft.n_states:
            raise ValueError(f"`x` has {x.shape[-1]} states; the model has {self.lft.n_states}.")
        a_node, w_node = UAVStructure(self.design).actuator_hinge
        ha, ca = self.modal.points[f"{a_node}.ry"]
        hw, cw = self.modal.points[f"{w_node}.ry"]
        n = self.modal.n_modes
        return x[..., :n] @ (ha - hw) + x[..., self.lft.state_names.index("dc")] * (ca - cw)[0]

    def lock_number(self, u0: float = 0.1) -> float:
        """Lock number of this model's cubic damper at its true ``be`` (:func:`uav_lock_number`).

        Raises
        ------
        ValueError
            Without a cubic damper (the number is defined for ``q = be p^3``).
        """
        if self.damping != "cubic":
            raise ValueError("the lock number is defined for the cubic damper; this model has "
                             f"damping={self.damping!r}.")
        return uav_lock_number(self.true_parameters["be"], u0, self.design)

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the linear plant ``A`` at the model's speed [1/s] (damper open)."""
        return np.linalg.eigvals(self.ase.A)

    def flutter(self, speeds: Sequence[float] | np.ndarray | None = None,
                method: Literal["pk", "state-space"] = "pk") -> FlutterResult:
        """Open-loop flutter analysis (:func:`uav_flutter`) at this model's density."""
        return uav_flutter(speeds, method=method, rho=self.rho, design=self.design)


def generic_uav(
    V: float = 45.0,
    rho: float = 1.225,
    *,
    nonlinear: bool = True,
    damping: Literal["cubic", "linear"] = "cubic",
    be: float = UAV_BE_TRUE,
    design: UAVDesign | None = None,
) -> GenericUAV:
    """The generic UAV's 38-state aeroservoelastic LFT model (MATH.md sections 6-7).

    Parameters
    ----------
    V : float
        Airspeed [m/s]; the paper's model is at 45 m/s, beyond the flutter
        speed (about 40 m/s).
    rho : float
        Air density [kg/m^3] (Mach 0 aerodynamics).
    nonlinear : bool
        Include the hinge damper in the LFT loop. False: the linear plant,
        parameters ``th1, th2`` only.
    damping : {"cubic", "linear"}
        The damper: ``q = be p^3`` (eq. 45, [N m s^3]) or ``q = be p``
        ([N m s]) with ``p`` the relative rotation rate of the actuator
        hinge [rad/s] (eq. 46) and ``q`` its moment [N m].
    be : float
        True value of the damping coefficient reported in
        ``true_parameters``.
    design : UAVDesign, optional
        Default: the tuned design.

    Returns
    -------
    GenericUAV
        ``.lft`` (the LFT model), ``.true_parameters`` (``th1``, ``th2``,
        ``be``), ``.state_names``, ``.modal``, ``.rfa``, ``.flutter()``.

    Examples
    --------
    >>> uav = generic_uav()
    >>> uav.lft.n_states
    38
    >>> sorted(uav.true_parameters)
    ['be', 'th1', 'th2']
    """
    d = _design(design)
    if damping not in ("cubic", "linear"):
        raise ValueError(f"`damping` must be 'cubic' or 'linear'; got {damping!r}.")
    be = float(be)
    if not np.isfinite(be):
        raise ValueError(f"`be` must be finite; got {be}.")
    element = None
    if nonlinear:
        # a hinge damper dissipates: be >= 0 (the automatic strategy keeps to it)
        damper = Cubic if damping == "cubic" else Linear
        element = damper("be", bounds=(0.0, np.inf))
    ase = _assemble(d, float(V), float(rho), element)
    true = {k: float(v) for k, v in ase.true_parameters.items()}
    if nonlinear:
        true["be"] = be
    return GenericUAV(ase=ase, lft=ase.lft, true_parameters=true, V=float(V), rho=float(rho),
                      damping=damping if nonlinear else None, design=d)
