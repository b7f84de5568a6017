"""The assembled model :class:`ASEModel` and :func:`aeroservoelastic_model` (MATH.md eq. 13)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from lftid.ase.assembly.actuators import Actuator, ActuatorSpec, actuators_for
from lftid.ase.assembly.elements import Link, Sensor, link_rows, sensor_rows
from lftid.ase.assembly.equations import numeric_blocks, rfa_blocks
from lftid.ase.assembly.parameters import MATRICES, affine_blocks, parameter_terms
from lftid.ase.modal import ModalModel
from lftid.ase.rfa import RFAResult
from lftid.models.lft import LFTModel
from lftid.models.nonlinear import Elementwise

__all__ = ["ASEModel", "aeroservoelastic_model"]

#: The numeric blocks an ASEModel keeps (read-only).
_NUMERIC = ("A", "B1", "B2", "C1", "C2", "D11", "D12", "MhhB", "KhhB", "BhhB", "KhcB", "BhcB",
            "MhcB", "Aae", "Bae", "Aac", "Bac")


@dataclass(frozen=True, eq=False)
class ASEModel:
    """An assembled aeroservoelastic model at one flight condition (eq. 13).

    Use :attr:`lft` for simulation and identification; the numeric blocks
    are the values at the assembly point (the declared parameters at
    :attr:`true_parameters`).

    Attributes
    ----------
    lft : LFTModel
        The nonlinear LFT model (eqs. 8-11) with the declared parameters as
        ``theta`` and the links' element parameters as ``be``.
    A : ndarray, shape (nx, nx)
        ``[[Aae, Bae], [0, Aac]]`` [1/s].
    B1 : ndarray, shape (nx, nc)
        ``[0; Bac]`` (plus the ``dc''`` feedthrough of actuators of relative
        degree 2).
    B2 : ndarray, shape (nx, nl)
        Generalized forces of the links (eq. 18).
    C1 : ndarray, shape (ny, nx)
        Sensor rows (eqs. 15-17).
    C2 : ndarray, shape (nl, nx)
        Link inputs (eq. 18).
    D11 : ndarray, shape (ny, nc)
    D12 : ndarray, shape (ny, nl)
        Feedthrough of acceleration sensors (zero otherwise).
    MhhB, KhhB, BhhB : ndarray, shape (n, n)
        Aerodynamically augmented mass, stiffness, damping (eq. 13).
    KhcB, BhcB, MhcB : ndarray, shape (n, nc)
        Aerodynamic and inertial coupling to the control modes (eq. 13).
    Aae : ndarray, shape (2n + nlag, 2n + nlag)
    Bae : ndarray, shape (2n + nlag, na)
        Aeroelastic blocks of ``A`` (``Bae`` on the actuator states).
    Aac : ndarray, shape (na, na)
    Bac : ndarray, shape (na, nc)
        Actuators (block diagonal).
    state_names, input_names, output_names : tuple of str
    V : float
        Airspeed [m/s].
    rho : float
        Air density [kg/m^3].
    b : float
        Reference semichord of the RFA's reduced frequency [m].
    true_parameters : mapping of str to float
        The declared parameters' values at the assembly point.
    modal : ModalModel
    rfa : RFAResult
        As given (its sign convention is :attr:`rfa_convention`).
    actuators : tuple of Actuator
        One per control surface.
    sensors : tuple of Sensor
    links : tuple of Link
    parameters : mapping
        The parameter declarations as given.
    rfa_convention : {"force", "negative-force"}
    name : str
    """

    lft: LFTModel
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    MhhB: np.ndarray
    KhhB: np.ndarray
    BhhB: np.ndarray
    KhcB: np.ndarray
    BhcB: np.ndarray
    MhcB: np.ndarray
    Aae: np.ndarray
    Bae: np.ndarray
    Aac: np.ndarray
    Bac: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    V: float
    rho: float
    b: float
    true_parameters: Mapping[str, float]
    modal: ModalModel = field(repr=False)
    rfa: RFAResult = field(repr=False)
    actuators: tuple[Actuator, ...] = field(repr=False)
    sensors: tuple[Sensor, ...] = ()
    links: tuple[Link, ...] = ()
    parameters: Mapping[str, tuple] = field(default_factory=dict)
    rfa_convention: str = "force"
    name: str = "ASE"

    @property
    def q(self) -> float:
        """Dynamic pressure ``q1 = rho V^2 / 2`` [Pa]."""
        return 0.5 * self.rho * self.V * self.V

    @property
    def n_modes(self) -> int:
        return self.modal.n_modes

    @property
    def n_controls(self) -> int:
        return self.modal.n_controls

    @property
    def n_lag(self) -> int:
        return int(np.asarray(self.rfa.R).shape[0])

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def slices(self) -> dict[str, slice]:
        """State index ranges: ``"xi"``, ``"xid"``, ``"xa"``, ``"actuators"``."""
        n, nl = self.n_modes, self.n_lag
        return {
            "xi": slice(0, n),
            "xid": slice(n, 2 * n),
            "xa": slice(2 * n, 2 * n + nl),
            "actuators": slice(2 * n + nl, self.n_states),
        }

    def state_index(self, name: str) -> int:
        """0-based index of a state by name."""
        if name not in self.state_names:
            raise ValueError(f"unknown state {name!r}; the states are {list(self.state_names)}.")
        return self.state_names.index(name)

    def state_matrix(self, V: float, rho: float | None = None) -> np.ndarray:
        """The linear state matrix ``A`` (nx, nx) at airspeed `V` [m/s] (and density `rho`).

        For :func:`~lftid.ase.flutter.flutter`: ``flutter(model.state_matrix,
        rho, speeds)`` passes its density; called with `V` only, the
        assembly density is used. The declared parameters keep their
        physical values (a matrix-element parameter follows the physics);
        the nonlinear links are open (``q = 0``).
        """
        rho_ = self.rho if rho is None else float(rho)
        num = numeric_blocks(self.modal, rfa_blocks(self.rfa, self.modal, self.rfa_convention),
                             float(V), rho_, self.b, self.actuators, (), ())
        return num["A"]

    def at(self, V: float, rho: float | None = None) -> ASEModel:
        """The same model assembled at another airspeed [m/s] (and density)."""
        return aeroservoelastic_model(
            self.modal, self.rfa, V=V, rho=self.rho if rho is None else rho, b=self.b,
            actuator=list(self.actuators) or None,
            sensors=self.sensors, links=self.links, parameters=self.parameters,
            name=self.name, rfa_convention=self.rfa_convention,
        )


def aeroservoelastic_model(
    modal: ModalModel,
    rfa: RFAResult,
    *,
    V: float,
    rho: float,
    b: float,
    actuator: ActuatorSpec | Sequence[Actuator] | Mapping[str, ActuatorSpec] | None = None,
    sensors: Sequence[Sensor] = (),
    links: Sequence[Link] = (),
    parameters: Mapping[str, tuple] | None = None,
    name: str | None = None,
    rfa_convention: Literal["force", "negative-force"] = "force",
) -> ASEModel:
    """Assemble the aeroservoelastic LFT model of MATH.md eq. 13 at one flight condition.

    With ``q1 = rho V^2 / 2`` and the RFA matrices in eq. 13's sign
    (module notes)::

        MhhB = Mhh + q1 b^2/V^2 Ahh2   KhhB = Khh + q1 Ahh0   BhhB = Bhh + q1 b/V Ahh1
        KhcB = q1 Ahc0                 BhcB = q1 b/V Ahc1     MhcB = Mhc + q1 b^2/V^2 Ahc2
        Aae = [[0, I, 0], [-MhhB^-1 KhhB, -MhhB^-1 BhhB, -q1 MhhB^-1 D], [0, Eh, (V/b) R]]
        Bae = [[0, 0, 0], [-MhhB^-1 KhcB, -MhhB^-1 BhcB, -MhhB^-1 MhcB], [0, Ec, 0]]
        A = [[Aae, Bae], [0, Aac]],  B1 = [0; Bac]

    (``Bae`` acting on ``[dc; dc'; dc'']``, which the actuator states give).
    Sensors follow eqs. 14-17 and links eq. 18.

    Parameters
    ----------
    modal : ModalModel
        ``Mhh, Bhh, Khh`` (n, n), ``Mhc`` (n, nc) and mode shapes at named
        points.
    rfa : RFAResult
        Rational approximation of ``Q(ik)`` with columns ``[structural (n),
        control (nc)]`` and rows the structural modes (n, or all n + nc; only
        the structural rows are used); ``k = omega b / V``.
    V : float
        Airspeed [m/s], >= 0.
    rho : float
        Air density [kg/m^3], >= 0 (0: in vacuo).
    b : float
        Reference semichord of the RFA's reduced frequency [m].
    actuator : Actuator, (num, den), (A, B, C[, D]), list or mapping, optional
        The actuator of every control surface (a mapping ``control name ->
        spec`` or a list of :class:`Actuator` gives one per surface).
        Default :data:`ACTUATOR_EQ44`.
    sensors : sequence of Sensor
        Outputs, in order.
    links : sequence of Link
        Local nonlinear elements, one loop channel each.
    parameters : mapping, optional
        Declared parameters ``theta``, in order: ``name -> (matrix, (i, j))``
        makes a 0-based element of ``"A"``, ``"B1"``, .., ``"D22"`` a
        parameter (the paper's ``th1 = A(22, 8)`` 1-based is ``("A", (21,
        7))``); ``name -> ("stiffness", mode)`` or ``("damping", mode)`` makes
        the generalized stiffness ``Khh[j, j]`` (damping ``Bhh[j, j]``) of a
        mode (index or name; a pair ``(i, j)`` for an off-diagonal element)
        a parameter, which enters ``A`` affinely through ``-MhhB^-1 KhhB``.
        All give :class:`~lftid.models.parametric.AffineMatrix` blocks,
        exact derivatives. An element of the xi'' rows of ``A`` (``B1``,
        ``B2``) also moves the acceleration sensors' rows, consistently.
    name : str, optional
        Name of the LFT model.
    rfa_convention : {"force", "negative-force"}
        Sign of the RFA: of the aerodynamic force (:mod:`lftid.ase.aero`,
        :func:`~lftid.ase.rfa.fit_rfa` on its tables, NASTRAN ``QHH``;
        default) or of its negative (MATH.md eq. 13 as written).

    Returns
    -------
    ASEModel
        The LFT model and the numeric blocks.

    Raises
    ------
    ValueError
        Inconsistent shapes, unknown points or modes, bad parameters, or a
        singular ``MhhB``.

    Examples
    --------
    >>> ase = aeroservoelastic_model(modal, fit_rfa(tab.k, tab.Qh), V=45.0, rho=1.225,
    ...                              b=0.275, sensors=[Sensor("q", "cg.ry", "velocity")],
    ...                              links=[Link("aileron.ry", "wing.ry")],
    ...                              parameters={"th1": ("A", (21, 7))})  # doctest: +SKIP
    >>> sim = simulate(ase.lft, {**ase.true_parameters, "be": 10.0}, None, t, u)  # doctest: +SKIP
    """
    if not isinstance(modal, ModalModel):
        raise TypeError(f"`modal` must be a ModalModel; got {type(modal).__name__}.")
    V, rho, b = _flight_condition(V, rho, b)
    rb = rfa_blocks(rfa, modal, rfa_convention)
    acts = actuators_for(actuator, modal)
    sensors = tuple(sensors)
    links = tuple(links)
    s_rows = sensor_rows(modal, sensors)
    l_rows = link_rows(modal, links)
    num = numeric_blocks(modal, rb, V, rho, b, acts, s_rows, l_rows)
    states, inputs, outputs = _names(modal, rb["R"].shape[0], acts, sensors)
    params = dict(parameters or {})
    acc_rows = [(r, h) for r, (kind, h, _c) in enumerate(s_rows) if kind == "acceleration"]
    values, terms, _ = parameter_terms(params, modal, num, acc_rows)
    blocks = affine_blocks(num, values, terms, len(links), modal.n_controls)
    lft = LFTModel(
        *(blocks[key] for key in MATRICES),
        nonlinearity=Elementwise([lk.element for lk in links]) if links else None,
        theta=list(values), states=states, inputs=inputs, outputs=outputs,
        name=name or "ASE",
    )
    for key in _NUMERIC:
        num[key].setflags(write=False)
    return ASEModel(
        lft=lft, **{k: num[k] for k in _NUMERIC}, state_names=tuple(states),
        input_names=tuple(inputs), output_names=tuple(outputs), V=V, rho=rho, b=b,
        true_parameters=values, modal=modal, rfa=rfa, actuators=acts, sensors=sensors,
        links=links, parameters=params, rfa_convention=rfa_convention, name=name or "ASE",
    )


def _flight_condition(V: float, rho: float, b: float) -> tuple[float, float, float]:
    """``V``, ``rho`` and ``b`` as floats, checked."""
    V = float(V)
    rho = float(rho)
    b = float(b)
    if not (np.isfinite(V) and V >= 0):
        raise ValueError(f"`V` must be finite and >= 0; got {V}.")
    if not (np.isfinite(rho) and rho >= 0):
        raise ValueError(f"`rho` must be finite and >= 0; got {rho}.")
    if not (np.isfinite(b) and b > 0):
        raise ValueError(f"`b` must be positive; got {b}.")
    return V, rho, b


def _names(modal: ModalModel, n_lag: int, acts: tuple[Actuator, ...],
           sensors: tuple[Sensor, ...]) -> tuple[list[str], list[str], list[str]]:
    """State, input and output names (module notes of :mod:`lftid.ase.assembly`)."""
    n, nc = modal.n_modes, modal.n_controls
    suffixes = [""] if nc == 1 else [str(i + 1) for i in range(nc)]
    states = (
        [f"xi{i + 1}" for i in range(n)]
        + [f"xid{i + 1}" for i in range(n)]
        + [f"xa{i + 1}" for i in range(n_lag)]
        + [nm for act, sfx in zip(acts, suffixes, strict=False) for nm in act.state_names(sfx)]
    )
    inputs = [f"uac{sfx}" for sfx in suffixes[:nc]]
    outputs = [s.name for s in sensors]
    return states, inputs, outputs
