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

The package's modules: :mod:`.design` (the numbers), :mod:`.structure`
(the beam-stick model), :mod:`.modes` (the 14 modes), :mod:`.aero` (strip
theory and its rational approximation), :mod:`.lock` (the damper's lock
number) and :mod:`.model` (the assembled model and its flutter analysis).
"""

from __future__ import annotations

from .aero import uav_aerodynamics, uav_rfa, uav_strip_theory
from .data import uav_paper_data, uav_step
from .design import (
    MODE_DESCRIPTIONS,
    PAPER_MODE_NAMES,
    UAV_BE_TRUE,
    UAV_FLUTTER_MODES,
    UAV_MODE_FREQUENCIES_HZ,
    UAV_REDUCED_FREQUENCIES,
    UAV_RFA_LAGS,
    UAVDesign,
)
from .lock import HingeLock, actuator_peak_rate, uav_hinge_lock, uav_lock_number
from .model import GenericUAV, generic_uav, uav_flutter
from .modes import uav_mass_properties, uav_mode_table, uav_modes
from .structure import UAVStructure, uav_structure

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
    "uav_paper_data",
    "uav_rfa",
    "uav_step",
    "uav_strip_theory",
    "uav_structure",
]
