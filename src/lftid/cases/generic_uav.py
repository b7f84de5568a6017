"""The generic UAV of the paper's numerical example, rebuilt from a documented structure.

The paper (MATH.md section 7) identifies a 38-state aeroservoelastic model
of a generic UAV whose NASTRAN/ZAERO data are not public. This module
builds an open equivalent with :mod:`lftid.ase`, every number in
:class:`UAVDesign` (``docs/generic_uav.md`` tabulates them):

* the right half of the aircraft as a beam-stick model: a 4.32 m fuselage
  beam on the plane of symmetry carrying lumped masses, a straight high
  wing of 4.0 m half-span and 0.55 m chord whose elastic axis lies
  ``wing_height`` (0.3 m) above the fuselage beam, joined to it by a rigid
  link at the root (a stiff inner panel that carries fuel, a light outer
  panel with a leading-edge balance, a tip pod), an aileron on the outer
  panel, a horizontal tail with an elevator; symmetric boundary conditions
  on the plane of symmetry, about 152 kg. The wing's height is what makes
  its fore-and-aft modes visible to the pitch-rate sensor: a fore-aft shear
  at the wing root, 0.3 m above the fuselage's axis, pitches the fuselage
  (with the wing in the fuselage's plane the two motions decouple exactly);
* the aileron is rigid in torsion and hinged to every wing node it spans;
  the actuator is a rotational spring in its inboard hinge, the other hinge
  points are free to rotate about the hinge line and rigid otherwise (the
  paper's "spring element located in one of the hinges");
* 14 symmetric modes (rigid heave and pitch about the centre of gravity and
  12 elastic modes; the rigid surge mode, which strip theory does not load,
  is left out), structural damping ``g = 0.01``;
* Theodorsen strip theory at 17 reduced frequencies from 1e-4 to 3.6, a
  minimum-state rational approximation with 7 lag states;
* the third-order actuator of eq. 44 and a pitch-rate sensor on the
  fuselage near the centre of gravity: 14 + 14 + 7 + 3 = 38 states;
* the cubic hinge damper ``q = be p^3`` on the relative rotation rate of
  the actuator hinge (eqs. 45-46).

Tuned like the paper's model: the 14 modes come in the order and with the
names of the paper's Table 1 (:data:`MODE_DESCRIPTIONS`,
:data:`UAV_MODE_FREQUENCIES_HZ`); at Mach 0 and sea level the open loop has a
control-surface flutter between the aileron mode (mode 8) and the third
wing-bending mode (mode 9) at 40 m/s and 36 Hz; at 45 m/s the linear
plant is unstable and the cubic damper turns the instability into a limit
cycle. The unknowns are ``th1 = A(22, 8)`` and ``th2 = A(23, 9)`` (1-based;
the 8th and 9th diagonal elements of ``-MhhB^-1 KhhB``) and ``be``.

The damper's true ``be`` is 0.01 N m s^3, the paper's 10 read in NASTRAN's
mm-tonne-s units (N mm s^3): with it the damper moment at the actuator's
peak commanded hinge rate is about twice the actuator's authority
(:func:`uav_lock_number`), while ``be = 10 N m s^3`` would be two
thousand times it and lock the aileron to the wing (``docs/generic_uav.md``,
"The hinge damper: units and the lock number").

Axes and units: SI; x aft from the nose, y along the right wing, z up;
``ry`` is nose-up pitch, a hinge rotation about +y moves the trailing edge
down.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.optimize
import scipy.signal

from lftid.ase.aero import GeneralizedAeroForces, Strip, StripTheory
from lftid.ase.assembly import EQ44_DEN, EQ44_NUM, ASEModel, Link, Sensor, aeroservoelastic_model
from lftid.ase.flutter import FlutterResult, flutter, pk_flutter
from lftid.ase.modal import ModalModel, ModeShapes
from lftid.ase.rfa import RFAResult, fit_rfa
from lftid.ase.structure import Structure
from lftid.models.lft import LFTModel
from lftid.models.nonlinear import Cubic, Linear

__all__ = [
    "MODE_DESCRIPTIONS",
    "PAPER_MODE_NAMES",
    "UAV_BE_TRUE",
    "UAV_FLUTTER_MODES",
    "UAV_MODE_FREQUENCIES_HZ",
    "UAV_REDUCED_FREQUENCIES",
    "UAV_RFA_LAGS",
    "GenericUAV",
    "HingeLock",
    "UAVDesign",
    "UAVStructure",
    "actuator_peak_rate",
    "generic_uav",
    "uav_aerodynamics",
    "uav_flutter",
    "uav_hinge_lock",
    "uav_lock_number",
    "uav_mass_properties",
    "uav_mode_table",
    "uav_modes",
    "uav_rfa",
    "uav_strip_theory",
    "uav_structure",
]

#: The 17 tabulated reduced frequencies ``k = omega b / V`` (``b`` the wing
#: semichord, 0.275 m), 1e-4 to 3.6 as in the paper; denser where the
#: flutter and the limit cycle live (k of 1.2 to 1.8).
UAV_REDUCED_FREQUENCIES: tuple[float, ...] = (
    1e-4, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.1, 2.5, 3.0, 3.6,
)

#: Lag constants ``gamma`` (``R = -diag(gamma)``) of the 7-state minimum-state
#: approximation: geometrically spaced from 0.035 to 0.5. Stored, so that
#: building the model fits only ``D`` and ``E`` (about a second; the
#: optimised roots, ``uav_rfa(optimize_lags=True)``, take about a minute and
#: come in near-equal pairs, an ill-conditioned realisation). The smallest
#: root is not lower because the fit then leaves a spurious unstable real
#: root in the rigid-body dynamics: with 0.03 (the set used before the stiff
#: inner panel) a root ``s = 0.0048 V / b`` at every speed, an artefact of
#: the approximation; from 0.035 up the model's only instabilities below 80
#: m/s are the flutter (``docs/generic_uav.md``, "Flutter").
UAV_RFA_LAGS: tuple[float, ...] = (0.035, 0.0545, 0.0849, 0.1323, 0.2061, 0.321, 0.5)

#: True value of the cubic hinge-damping coefficient ``be`` [N m s^3] (eq. 45):
#: the paper's ``be = 10`` read in N mm s^3 (NASTRAN's mm-tonne-s units; a
#: rotation rate has no length unit, so only the moment scales, by 1000).
#: Its lock number (:func:`uav_lock_number`) is about 2: the damper resists
#: the commanded hinge motion without freezing it, whereas 10 N m s^3 gives
#: about 2000 and locks the aileron to the wing.
UAV_BE_TRUE = 0.01

#: 0-based indices of the two modes in the flutter mechanism: the aileron
#: mode and the third wing-bending mode (the paper's modes 8 and 9).
UAV_FLUTTER_MODES: tuple[int, int] = (7, 8)

#: The paper's Table 1, mode by mode.
PAPER_MODE_NAMES: tuple[str, ...] = (
    "Heave",
    "Pitch",
    "First wing bending",
    "First wing fore and aft",
    "Second wing bending",
    "First wing torsion",
    "Fuselage bending",
    "Aileron bending",
    "Third wing bending with aileron rotation",
    "Second wing fore and aft with aileron torsion",
    "Tail bending",
    "Tail torsion",
    "Fourth wing bending with aileron torsion",
    "Second wing torsion",
)

#: What the 14 modes of the default design are, in order: the paper's Table 1
#: (:data:`PAPER_MODE_NAMES`) as far as a beam-stick model allows. Our aileron
#: is rigid in torsion and bending (one rotation shared by its hinges), so
#: mode 8 is its rotation on the actuator spring rather than "aileron
#: bending", and modes 10 and 13 carry no aileron torsion.
#: ``docs/generic_uav.md`` lists them with their frequencies and
#: kinetic-energy shares; the tests check each name against the shares.
MODE_DESCRIPTIONS: tuple[str, ...] = (
    "Heave (rigid)",
    "Pitch (rigid, about the centre of gravity)",
    "First wing bending",
    "First wing fore and aft",
    "Second wing bending",
    "First wing torsion with aileron rotation",
    "Fuselage bending with tail bending",
    "Aileron rotation on the actuator spring, with wing torsion",
    "Third wing bending with aileron rotation",
    "Second wing fore and aft",
    "Tail bending with fuselage bending",
    "Tail torsion",
    "Fourth wing bending with wing torsion",
    "Second wing torsion with wing bending",
)

#: Natural frequencies of the 14 modes of the default design [Hz], as
#: computed by :func:`uav_modes` and documented in ``docs/generic_uav.md``
#: (4 significant digits; the tests hold the computed ones to 0.5 %). The
#: paper gives no frequencies; its ``th1, th2`` imply about 29.6 and 37.3 Hz
#: for modes 8 and 9 (``sqrt(-th) / 2 pi``, aerodynamic stiffness included).
UAV_MODE_FREQUENCIES_HZ: tuple[float, ...] = (
    0.0, 0.0, 3.484, 10.84, 13.37, 24.24, 29.69, 32.60, 37.65, 42.04, 50.34, 68.51, 76.28,
    83.02,
)


# ---------------------------------------------------------------------------- design


@dataclass(frozen=True)
class UAVDesign:
    """Every number of the beam-stick model (right half of the aircraft, SI units).

    Mass and stiffness of components on the plane of symmetry (the fuselage)
    are those of the half aircraft. Positions are along x from the nose
    [m]; chordwise positions of axes are chord fractions from the leading
    edge. Change a field with :func:`dataclasses.replace` to study a variant;
    every builder of this module takes a ``design``.

    Attributes
    ----------
    fuselage_stations : tuple of float
        x of the fuselage nodes [m] (nose 0 to tail 4.32); the wing root, the
        sensor and the tail root are among them.
    fuselage_EI_front, fuselage_EI_rear : float
        Vertical bending stiffness of the half fuselage ahead of and behind
        the wing [N m^2].
    fuselage_EA : float
        Axial stiffness [N].
    fuselage_mass_per_length : float
        Distributed structural mass of the half fuselage [kg/m].
    fuselage_masses : tuple of (str, float, float)
        Lumped masses ``(name, x [m], mass [kg])`` at fuselage stations.
    wing_le_x : float
        x of the wing leading edge [m].
    semispan, chord : float
        [m].
    wing_elastic_axis : float
        Elastic axis [chord fraction].
    wing_elements : int
        Beam elements along the half-span (uniform length).
    wing_break : float
        Span station between the inner and the outer panel [m].
    inner_EI, outer_EI : float
        Flapwise bending stiffness [N m^2].
    inner_EI_chordwise, outer_EI_chordwise : float
        In-plane (fore-aft) bending stiffness [N m^2].
    inner_GJ, outer_GJ : float
        Torsional stiffness [N m^2].
    inner_mass_per_length, outer_mass_per_length : float
        [kg/m] (the inner panel carries fuel).
    inner_cg_offset, outer_cg_offset : float
        Section mass centre aft of the elastic axis [m] (negative: ahead,
        the leading-edge balance of the outer panel).
    wing_radius_of_gyration : float
        Of the section about the elastic axis [m].
    wing_EA : float
        Axial (spanwise) stiffness [N].
    wing_height : float
        Height of the wing's elastic axis (and of the aileron's hinge line)
        above the fuselage beam [m]: a high wing, joined to the fuselage by a
        rigid link at the root. It couples the wing's fore-and-aft bending
        into the fuselage's pitch, so that the fore-aft modes are seen by the
        pitch-rate sensor as in the paper's Table 2; 0 puts the wing in the
        fuselage's plane, where in-plane and out-of-plane motions decouple
        exactly.
    tip_pod_mass, tip_pod_inertia : float
        Wing-tip pod on the elastic axis [kg], its inertias [kg m^2].
    aileron_span : (float, float)
        Spanwise extent [m] (on wing nodes).
    aileron_hinge : float
        Hinge line [chord fraction].
    aileron_mass_per_length : float
        [kg/m].
    aileron_cg_offset : float
        Aileron mass centre aft of the hinge line [m] (mass imbalance).
    aileron_radius_of_gyration : float
        About its own mass centre [m].
    actuator_stiffness : float
        Rotational spring of the actuator in the inboard hinge [N m/rad].
    tail_le_x, tail_chord, tail_semispan : float
        Horizontal tail [m].
    tail_elastic_axis, elevator_hinge : float
        [chord fractions].
    tail_elements : int
    tail_EI, tail_EI_chordwise, tail_GJ : float
        [N m^2].
    tail_mass_per_length, tail_radius_of_gyration : float
        [kg/m], [m].
    elevator_mass_per_length, elevator_cg_offset, elevator_radius_of_gyration : float
        [kg/m], [m] aft of its hinge, [m].
    elevator_stiffness : float
        Elevator actuator held fixed, as a stiff rotational spring [N m/rad].
    structural_damping : float
        ``g`` of every mode.
    """

    fuselage_stations: tuple[float, ...] = (
        0.0, 0.45, 0.9, 1.35, 1.82, 2.0, 2.4, 2.8, 3.2, 3.6, 3.9775, 4.32,
    )
    fuselage_EI_front: float = 1.6e6
    fuselage_EI_rear: float = 4.0e5
    fuselage_EA: float = 1.0e8
    fuselage_mass_per_length: float = 4.0
    fuselage_masses: tuple[tuple[str, float, float], ...] = (
        ("avionics", 0.45, 12.0),
        ("payload", 1.35, 26.0),
        ("fuel", 1.82, 30.0),
        ("systems", 2.4, 21.0),
        ("engine", 3.2, 14.0),
    )
    wing_le_x: float = 1.60
    semispan: float = 4.0
    chord: float = 0.55
    wing_elastic_axis: float = 0.40
    wing_elements: int = 16
    wing_break: float = 2.0
    inner_EI: float = 1.0e5
    # 8.5e3 puts the third bending mode at 37.6 Hz (the paper's flutter
    # frequency) and the flutter at 40 m/s; 8.0e3 gave 36.9 Hz and 39 m/s.
    outer_EI: float = 8.5e3
    inner_EI_chordwise: float = 1.0e6
    outer_EI_chordwise: float = 8.0e4
    # A closed wing box (GJ about 1.5 EI): keeps the inner panel's torsion,
    # the second wing torsion, above the fourth bending mode (Table 1's
    # modes 13, 14); 3e4 put it at 52 Hz, between the tail modes.
    inner_GJ: float = 1.5e5
    outer_GJ: float = 4.0e3
    inner_mass_per_length: float = 10.0
    outer_mass_per_length: float = 2.5
    inner_cg_offset: float = 0.01
    outer_cg_offset: float = -0.08
    wing_radius_of_gyration: float = 0.14
    wing_EA: float = 5.0e7
    # A high wing on a fuselage some 0.6 m deep: couples the fore-aft modes
    # into pitch (Table 2 ranks xi10 among the most sensitive states).
    wing_height: float = 0.3
    tip_pod_mass: float = 2.5
    tip_pod_inertia: float = 0.005
    aileron_span: tuple[float, float] = (2.5, 3.5)
    aileron_hinge: float = 0.80
    aileron_mass_per_length: float = 1.2
    aileron_cg_offset: float = 0.01
    aileron_radius_of_gyration: float = 0.03
    actuator_stiffness: float = 40.0
    tail_le_x: float = 3.82
    tail_chord: float = 0.45
    tail_semispan: float = 0.9
    tail_elastic_axis: float = 0.35
    elevator_hinge: float = 0.70
    tail_elements: int = 4
    tail_EI: float = 1.4e4
    tail_EI_chordwise: float = 8.0e4
    # Separates tail torsion (68.5 Hz) from tail bending (50.3 Hz), Table
    # 1's modes 11 and 12; 1.6e3 mixed them into two bending-torsion modes.
    tail_GJ: float = 2.4e3
    tail_mass_per_length: float = 2.5
    tail_radius_of_gyration: float = 0.10
    elevator_mass_per_length: float = 0.6
    elevator_cg_offset: float = 0.02
    elevator_radius_of_gyration: float = 0.02
    elevator_stiffness: float = 300.0
    structural_damping: float = 0.01

    @property
    def b(self) -> float:
        """Wing semichord, the reference length of the reduced frequency [m]."""
        return 0.5 * self.chord

    @property
    def wing_x(self) -> float:
        """x of the wing elastic axis [m]."""
        return self.wing_le_x + self.wing_elastic_axis * self.chord

    @property
    def tail_x(self) -> float:
        """x of the tail elastic axis [m]."""
        return self.tail_le_x + self.tail_elastic_axis * self.tail_chord

    def aileron_hinge_inertia(self) -> float:
        """Aileron mass moment of inertia about its hinge line [kg m^2]."""
        y1, y2 = self.aileron_span
        m = self.aileron_mass_per_length
        return m * (self.aileron_cg_offset**2 + self.aileron_radius_of_gyration**2) * (y2 - y1)


# ------------------------------------------------------------------------- structure


class UAVStructure(Structure):
    """The beam-stick model of :class:`UAVDesign` (a :class:`~lftid.ase.structure.Structure`).

    Node names: fuselage ``f0 .. f11`` (``f4`` is under the wing's elastic
    axis), wing ``w0 .. w16`` on the elastic axis (``w0``, the root, on the
    plane of symmetry ``wing_height`` above ``f4``, rigidly linked to it),
    aileron ``a<i>``
    on the hinge line next to wing node ``w<i>``, tail ``t1 .. t4``
    (``t0`` is the fuselage node at the tail's elastic axis), elevator
    ``e0 .. e4``. Hinges ``"aileron"`` (the control surface; spring in the
    inboard hinge ``a<i0>``) and ``"elevator"``.

    Attributes
    ----------
    design : UAVDesign
    fuselage_nodes, wing_nodes, aileron_nodes, tail_nodes, elevator_nodes : tuple of str
        ``wing_nodes[0]`` is the wing root ``w0`` (a slave of the rigid link
        to the fuselage), ``tail_nodes[0]`` a fuselage node (the tail's root).
    wing_stations, tail_stations : ndarray
        Spanwise positions of the wing and tail nodes [m].
    actuator_hinge : (str, str)
        ``(aileron node, wing node)`` of the hinge with the actuator spring:
        the two points of the nonlinear damper (eq. 46).
    sensor_node : str
        Fuselage node of the pitch-rate sensor (the one nearest the centre
        of gravity).
    """

    def __init__(self, design: UAVDesign | None = None) -> None:
        super().__init__()
        d = UAVDesign() if design is None else design
        self.design = d
        self._check(d)
        # Fuselage on the plane of symmetry: symmetric motion keeps uy, rx, rz at 0.
        xs = d.fuselage_stations
        fus = tuple(self.add_node(f"f{i}", (x, 0.0, 0.0)) for i, x in enumerate(xs))
        for n in fus:
            self.symmetry(n, "xz", "symmetric")
        for i in range(len(xs) - 1):
            front = xs[i + 1] <= d.wing_x + 1e-9
            EI = d.fuselage_EI_front if front else d.fuselage_EI_rear
            # Lateral bending and torsion are antisymmetric (fixed by the
            # symmetry plane); their stiffnesses only have to be non-zero.
            self.add_beam(fus[i], fus[i + 1], EIy=EI, EIz=EI, GJ=EI, EA=d.fuselage_EA,
                          mass_per_length=d.fuselage_mass_per_length)
        for _, x, m in d.fuselage_masses:
            self.add_mass(fus[self._station(xs, x, "fuselage_masses")], m)
        self.fuselage_nodes = fus
        # Wing on its elastic axis, a height `wing_height` above the fuselage
        # beam (a high wing): its root node `w0` rides on a rigid link from
        # the fuselage node below it. The offset is what couples the wing's
        # fore-and-aft bending into the fuselage's pitch (a fore-aft shear
        # at the root acts `wing_height` above the fuselage's axis).
        ys = np.linspace(0.0, d.semispan, d.wing_elements + 1)
        zw = d.wing_height
        root_f = fus[self._station(xs, d.wing_x, "wing_x")]
        root = self.add_node("w0", (d.wing_x, 0.0, zw))
        self.add_rigid_link(root_f, root)
        wing = [root] + [self.add_node(f"w{i}", (d.wing_x, y, zw)) for i, y in
                         enumerate(ys[1:], start=1)]
        for i in range(d.wing_elements):
            inner = ys[i + 1] <= d.wing_break + 1e-9
            pre = "inner_" if inner else "outer_"
            m = getattr(d, pre + "mass_per_length")
            self.add_beam(
                wing[i], wing[i + 1], EIy=getattr(d, pre + "EI"),
                EIz=getattr(d, pre + "EI_chordwise"), GJ=getattr(d, pre + "GJ"), EA=d.wing_EA,
                mass_per_length=m, inertia_per_length=m * d.wing_radius_of_gyration**2,
                cg_offset=(getattr(d, pre + "cg_offset"), 0.0, 0.0),
            )
        if d.tip_pod_mass > 0:
            self.add_mass(wing[-1], d.tip_pod_mass, inertia=(d.tip_pod_inertia,) * 3)
        self.wing_nodes = tuple(wing)
        self.wing_stations = ys
        # Aileron: one rotation shared by all its hinge points (rigid in
        # torsion); the actuator spring sits in the inboard hinge.
        y1, y2 = d.aileron_span
        on = [i for i, y in enumerate(ys) if y1 - 1e-9 <= y <= y2 + 1e-9]
        x_h = d.wing_le_x + d.aileron_hinge * d.chord
        I_cg = d.aileron_mass_per_length * d.aileron_radius_of_gyration**2
        ail = []
        for k, i in enumerate(on):
            w = self._tributary(ys, on, k)
            a = self.add_node(f"a{i}", (x_h, ys[i], zw))
            self.add_hinge(wing[i], a, (0.0, 1.0, 0.0), name="aileron",
                           stiffness=d.actuator_stiffness if k == 0 else None)
            self.add_mass(a, d.aileron_mass_per_length * w, inertia=(0.0, I_cg * w, 0.0),
                          offset=(d.aileron_cg_offset, 0.0, 0.0))
            ail.append(a)
        self.aileron_nodes = tuple(ail)
        self.actuator_hinge = (ail[0], wing[on[0]])
        self._aileron_wing_index = tuple(on)
        # Horizontal tail rooted at the fuselage node on its elastic axis,
        # elevator over its whole span, held by a stiff actuator.
        yt = np.linspace(0.0, d.tail_semispan, d.tail_elements + 1)
        troot = fus[self._station(xs, d.tail_x, "tail_x")]
        tail = [troot] + [self.add_node(f"t{i}", (d.tail_x, y, 0.0)) for i, y in
                          enumerate(yt[1:], start=1)]
        mt = d.tail_mass_per_length
        for i in range(d.tail_elements):
            self.add_beam(tail[i], tail[i + 1], EIy=d.tail_EI, EIz=d.tail_EI_chordwise,
                          GJ=d.tail_GJ, EA=d.wing_EA, mass_per_length=mt,
                          inertia_per_length=mt * d.tail_radius_of_gyration**2)
        x_e = d.tail_le_x + d.elevator_hinge * d.tail_chord
        me = d.elevator_mass_per_length
        elev = []
        idx = list(range(len(yt)))
        for k, i in enumerate(idx):
            w = self._tributary(yt, idx, k)
            e = self.add_node(f"e{i}", (x_e, yt[i], 0.0))
            self.add_hinge(tail[i], e, (0.0, 1.0, 0.0), name="elevator",
                           stiffness=d.elevator_stiffness if k == 0 else None)
            self.add_mass(e, me * w, inertia=(0.0, me * d.elevator_radius_of_gyration**2 * w, 0.0),
                          offset=(d.elevator_cg_offset, 0.0, 0.0))
            elev.append(e)
        self.tail_nodes = tuple(tail)
        self.elevator_nodes = tuple(elev)
        self.tail_stations = yt
        self.sensor_node = fus[int(np.argmin(np.abs(np.asarray(xs) - self.mass_properties()[1])))]

    # -------------------------------------------------------------- helpers --
    @staticmethod
    def _check(d: UAVDesign) -> None:
        y1, y2 = d.aileron_span
        if not 0.0 <= y1 < y2 <= d.semispan:
            raise ValueError(
                f"`aileron_span` must lie within the half-span; got {d.aileron_span}."
            )
        if not d.wing_elastic_axis < d.aileron_hinge < 1.0:
            raise ValueError("`aileron_hinge` must lie between the elastic axis and the trailing "
                             f"edge; got {d.aileron_hinge}.")
        if not d.tail_elastic_axis < d.elevator_hinge < 1.0:
            raise ValueError("`elevator_hinge` must lie between the tail's elastic axis and its "
                             f"trailing edge; got {d.elevator_hinge}.")
        dy = d.semispan / d.wing_elements
        for y in (y1, y2, d.wing_break):
            if abs(y / dy - round(y / dy)) > 1e-9:
                raise ValueError(
                    f"the aileron edges and the wing break must fall on wing nodes (every {dy:g} "
                    f"m); got {y}."
                )

    @staticmethod
    def _station(xs: Sequence[float], x: float, what: str) -> int:
        i = int(np.argmin(np.abs(np.asarray(xs) - x)))
        if abs(xs[i] - x) > 1e-6:
            raise ValueError(f"`{what}`: x = {x} is not a fuselage station {tuple(xs)}.")
        return i

    @staticmethod
    def _tributary(y: np.ndarray, idx: Sequence[int], k: int) -> float:
        """Span carried by node ``idx[k]`` of a run of consecutive nodes [m]."""
        lo = y[idx[k - 1]] if k > 0 else y[idx[0]]
        hi = y[idx[k + 1]] if k + 1 < len(idx) else y[idx[-1]]
        return 0.5 * (hi - lo)

    def mass_properties(self) -> tuple[float, float]:
        """Total mass [kg] and x of the centre of gravity [m], from the design.

        Exact for the model (consistent beam masses with their offsets,
        lumped masses with theirs); :func:`uav_mass_properties` gets the same
        numbers from the rigid-body modes.
        """
        d = self.design
        parts = [(m, x) for _, x, m in d.fuselage_masses]
        xs = d.fuselage_stations
        parts.append((d.fuselage_mass_per_length * (xs[-1] - xs[0]), 0.5 * (xs[0] + xs[-1])))
        wb, s = d.wing_break, d.semispan
        parts.append((d.inner_mass_per_length * wb, d.wing_x + d.inner_cg_offset))
        parts.append((d.outer_mass_per_length * (s - wb), d.wing_x + d.outer_cg_offset))
        parts.append((d.tip_pod_mass, d.wing_x))
        y1, y2 = d.aileron_span
        parts.append((d.aileron_mass_per_length * (y2 - y1),
                      d.wing_le_x + d.aileron_hinge * d.chord + d.aileron_cg_offset))
        parts.append((d.tail_mass_per_length * d.tail_semispan, d.tail_x))
        parts.append((d.elevator_mass_per_length * d.tail_semispan,
                      d.tail_le_x + d.elevator_hinge * d.tail_chord + d.elevator_cg_offset))
        m = np.array(parts)
        total = float(m[:, 0].sum())
        return total, float(m[:, 0] @ m[:, 1] / total)

    # ------------------------------------------------------------ aerodynamics --
    def strips(self) -> tuple[Strip, ...]:
        """Aerodynamic strips of the wing and the tail (half an element each side of a node).

        A wing node at an aileron edge gets two strips, one with and one
        without the aileron. Motion read at the elastic axes: ``h = -uz``,
        ``alpha = ry``, flap ``beta`` = the hinge rotation (trailing edge
        down); the tail strips carry the elevator.
        """
        d = self.design
        out = []
        a_w = 2.0 * d.wing_elastic_axis - 1.0
        c_w = 2.0 * d.aileron_hinge - 1.0
        y1, y2 = d.aileron_span
        acc: dict[tuple[int, bool], float] = {}
        ys = self.wing_stations
        for i in range(ys.size - 1):
            lo, hi = ys[i], ys[i + 1]
            flapped = lo >= y1 - 1e-9 and hi <= y2 + 1e-9
            for node in (i, i + 1):
                acc[(node, flapped)] = acc.get((node, flapped), 0.0) + 0.5 * (hi - lo)
        for (node, flapped), w in sorted(acc.items()):
            n = self.wing_nodes[node]
            out.append(Strip(width=w, b=d.b, a=a_w, plunge=f"{n}.uz", pitch=f"{n}.ry",
                             flap="aileron" if flapped else None, c=c_w if flapped else None))
        a_t = 2.0 * d.tail_elastic_axis - 1.0
        c_t = 2.0 * d.elevator_hinge - 1.0
        yt = self.tail_stations
        idx = list(range(yt.size))
        for k, n in enumerate(self.tail_nodes):
            out.append(Strip(width=self._tributary(yt, idx, k), b=0.5 * d.tail_chord, a=a_t,
                             plunge=f"{n}.uz", pitch=f"{n}.ry", flap="elevator", c=c_t))
        return tuple(out)

    # ---------------------------------------------------------------- tables --
    def node_table(self) -> list[dict[str, Any]]:
        """Nodes with their component and coordinates (for the documentation)."""
        comp = {}
        for group, names in (("fuselage", self.fuselage_nodes), ("wing", self.wing_nodes),
                             ("aileron", self.aileron_nodes), ("tail", self.tail_nodes[1:]),
                             ("elevator", self.elevator_nodes)):
            for n in names:
                comp[n] = group
        return [{"node": n, "component": comp[n], "x": float(p[0]), "y": float(p[1]),
                 "z": float(p[2])} for n, p in self.nodes.items()]


# ------------------------------------------------------------------------ builders


def _design(design: UAVDesign | None) -> UAVDesign:
    if design is None:
        return UAVDesign()
    if not isinstance(design, UAVDesign):
        raise TypeError(f"`design` must be a UAVDesign; got {type(design).__name__}.")
    return design


def uav_structure(design: UAVDesign | None = None) -> UAVStructure:
    """The beam-stick model of the half UAV.

    Parameters
    ----------
    design : UAVDesign, optional
        Default: the tuned design of this module.

    Returns
    -------
    UAVStructure
    """
    return UAVStructure(_design(design))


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


def uav_strip_theory(design: UAVDesign | None = None) -> StripTheory:
    """Exact strip theory (Theodorsen) over the 14 modes and the aileron's control mode.

    ``Q(ik)``, shape (15, 15), ``F = q Q [xi; dc]`` (force convention of
    :mod:`lftid.ase.aero`), ``k = omega b / V`` with ``b`` the wing
    semichord.
    """
    d = _design(design)
    return StripTheory(uav_modes(d), UAVStructure(d).strips(), d.b)


@functools.lru_cache(maxsize=8)
def _aero_table(design: UAVDesign) -> GeneralizedAeroForces:
    return uav_strip_theory(design).table(np.array(UAV_REDUCED_FREQUENCIES))


def uav_aerodynamics(design: UAVDesign | None = None) -> GeneralizedAeroForces:
    """The generalized aerodynamic forces tabulated at :data:`UAV_REDUCED_FREQUENCIES`.

    Returns
    -------
    GeneralizedAeroForces
        ``Q`` of shape (17, 15, 15): rows and columns the 14 modes and the
        aileron's control mode.
    """
    return _aero_table(_design(design))


@functools.lru_cache(maxsize=8)
def _rfa(design: UAVDesign, optimize_lags: bool) -> RFAResult:
    tab = _aero_table(design)
    # Only the structural rows enter eq. 13 (the actuator is not loaded by
    # the hinge moment); columns: the 14 modes and the control mode.
    with warnings.catch_warnings():
        # 500 alternating sweeps without the joint refinement stop short of
        # the fit's convergence test but within 1e-4 of the converged error,
        # in a second instead of twenty; the error is checked below instead.
        warnings.simplefilter("ignore", UserWarning)
        fast = {} if optimize_lags else {"max_iter": 500, "polish": False}
        rfa = fit_rfa(tab.k, tab.Qh, "minimum-state", lags=np.array(UAV_RFA_LAGS),
                      optimize_lags=optimize_lags, exact_at_zero=True, **fast)
    if rfa.max_relative_error > 0.02:
        warnings.warn(
            f"the UAV's rational approximation is poor: largest error "
            f"{rfa.max_relative_error:.3g} of the largest |Q| (try optimize_lags=True).",
            UserWarning, stacklevel=3,
        )
    return rfa


def uav_rfa(design: UAVDesign | None = None, *, optimize_lags: bool = False) -> RFAResult:
    """Minimum-state rational approximation (7 lag states) of :func:`uav_aerodynamics`.

    Parameters
    ----------
    design : UAVDesign, optional
    optimize_lags : bool
        Search the lag roots again, starting from :data:`UAV_RFA_LAGS`, with
        fully converged fits (about a minute); by default the roots are
        taken as stored and ``D``, ``E`` fitted in about a second.

    Returns
    -------
    RFAResult
        Rows: the 14 structural modes; columns: the 14 modes and the
        aileron's control mode; force convention (``F = q Q``). Cached.
    """
    return _rfa(_design(design), bool(optimize_lags))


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


# -------------------------------------------------------------- the lock number


def actuator_peak_rate(u0: float = 0.1) -> float:
    """Peak commanded hinge rate ``max |dc'|`` of the eq. 44 actuator's step response [rad/s].

    The actuator output's rate for a step command ``u0`` is ``u0 g(t)`` with
    ``g`` the impulse response of eq. 44, ``g(t) = sum_i r_i exp(p_i t)``
    (residues ``r_i`` at the poles ``p_i``). Its largest magnitude is found
    on a fine grid over the response's life and refined to a root of
    ``g'(t) = sum_i r_i p_i exp(p_i t)``.

    Parameters
    ----------
    u0 : float
        Step command [rad].

    Returns
    -------
    float
        ``max_t |dc'(t)|`` [rad/s] (about 93.4 |u0| 1/s).
    """
    u0 = float(u0)
    if not np.isfinite(u0):
        raise ValueError(f"`u0` must be finite; got {u0}.")
    r, p, _ = scipy.signal.residue(EQ44_NUM, EQ44_DEN)
    tau = 1.0 / np.min(np.abs(p.real))  # slowest time constant [s]

    def g(t: np.ndarray | float) -> np.ndarray:
        return np.real(np.sum(r * np.exp(np.multiply.outer(t, p)), axis=-1))

    def dg(t: float) -> float:
        return float(np.real(np.sum(r * p * np.exp(p * t))))

    t = np.linspace(0.0, 20.0 * tau, 20001)
    k = int(np.argmax(np.abs(g(t))))
    if 0 < k < t.size - 1:
        t_peak = scipy.optimize.brentq(dg, t[k - 1], t[k + 1], xtol=1e-14)
    else:  # the grid's end: no interior extremum to refine
        t_peak = t[k]
    return abs(u0) * float(abs(g(t_peak)))


@dataclass(frozen=True)
class HingeLock:
    """How hard the cubic hinge damper holds the aileron (see :func:`uav_hinge_lock`).

    Attributes
    ----------
    be : float
        Damper coefficient [N m s^3].
    u0 : float
        Actuator step command [rad].
    peak_rate : float
        Peak commanded hinge rate ``max |dc'|`` of the actuator's step
        response [rad/s].
    damper_moment : float
        ``be peak_rate^3`` [N m].
    authority : float
        The actuator's authority ``k_act |u0|``, the moment of its spring at
        the commanded deflection [N m].
    number : float
        The lock number ``damper_moment / authority``.
    """

    be: float
    u0: float
    peak_rate: float
    damper_moment: float
    authority: float
    number: float


def uav_hinge_lock(
    be: float | None = None, u0: float = 0.1, design: UAVDesign | None = None
) -> HingeLock:
    """Lock number of the cubic hinge damper and its pieces.

    ``L = be max|dc'|^3 / (k_act |u0|)``: the damper's moment at the peak
    hinge rate the actuator commands for a step ``u0`` (eq. 44), over the
    moment the actuator's spring ``k_act`` can apply at that deflection.
    ``L << 1``: the damper barely acts; ``L`` of order 1: it shapes the
    hinge motion (the paper's LCO); ``L >> 1``: the damper wins, the hinge
    cannot follow the command and the aileron moves with the wing.

    Parameters
    ----------
    be : float, optional
        [N m s^3]; default :data:`UAV_BE_TRUE`.
    u0 : float
        Step command [rad] (the paper's 0.1).
    design : UAVDesign, optional
        For ``actuator_stiffness`` [N m/rad].

    Returns
    -------
    HingeLock
    """
    d = _design(design)
    be = UAV_BE_TRUE if be is None else float(be)
    if not (np.isfinite(be) and be >= 0.0):
        raise ValueError(f"`be` must be finite and non-negative; got {be}.")
    u0 = float(u0)
    if not (np.isfinite(u0) and u0 != 0.0):
        raise ValueError(f"`u0` must be finite and non-zero; got {u0}.")
    rate = actuator_peak_rate(u0)
    moment = be * rate**3
    authority = d.actuator_stiffness * abs(u0)
    return HingeLock(be=be, u0=u0, peak_rate=rate, damper_moment=moment, authority=authority,
                     number=moment / authority)


def uav_lock_number(
    be: float | None = None, u0: float = 0.1, design: UAVDesign | None = None
) -> float:
    """The lock number ``be max|dc'|^3 / (k_act |u0|)`` (:func:`uav_hinge_lock`).

    About 2 for the shipped ``be = 0.01 N m s^3`` and a 0.1 rad step; about
    2000 for ``be = 10 N m s^3``.
    """
    return uav_hinge_lock(be, u0, design).number


# ------------------------------------------------------------------------- the model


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
        element = Cubic("be") if damping == "cubic" else Linear("be")
    ase = _assemble(d, float(V), float(rho), element)
    true = {k: float(v) for k, v in ase.true_parameters.items()}
    if nonlinear:
        true["be"] = be
    return GenericUAV(ase=ase, lft=ase.lft, true_parameters=true, V=float(V), rho=float(rho),
                      damping=damping if nonlinear else None, design=d)
