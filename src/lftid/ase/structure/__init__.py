"""A small finite-element builder for beam-stick structures, and modal analysis.

Enough to model wings, fuselages, tails and hinged control surfaces as the
structural half of an aeroservoelastic model (MATH.md section 6):

* 3-D beam elements: Euler-Bernoulli bending in two planes (cubic Hermite),
  St-Venant torsion and optional axial stretching (linear), consistent mass
  with the section's mass centre offset from the beam axis;
* lumped masses and inertias at nodes, with offsets;
* rigid links, and hinges (a rigid link whose rotation about one axis is
  released, with an optional rotational spring; several links may share one
  hinge rotation, as the hinges of one control surface do);
* grounded or node-to-node springs, fixed degrees of freedom, clamps and
  symmetry planes;
* :meth:`Structure.modal_analysis` (``scipy.linalg.eigh``) returning a
  :class:`~lftid.ase.modal.ModalModel` with mass-normalised modes, the
  control modes of hinges driven by actuators, and mode shapes at every
  node and hinge.

Conventions: SI units; every node has the six degrees of freedom
``ux, uy, uz, rx, ry, rz`` (displacements [m] and small rotations [rad]
about the global axes). For wings, take x aft, y along the right span and z
up: then ``ry`` is nose-up pitch and a hinge about +y deflects the trailing
edge down, as in Theodorsen's theory (:mod:`lftid.ase.aero`).

The package: :mod:`~lftid.ase.structure.elements` (degrees of freedom and
element matrices), :mod:`~lftid.ase.structure.matrices` (``K`` and ``M`` of
all degrees of freedom), :mod:`~lftid.ase.structure.constraints` (links and
hinges), :mod:`~lftid.ase.structure.modes` (normal modes),
:mod:`~lftid.ase.structure.builder` (:class:`Structure`) and
:mod:`~lftid.ase.structure.beam_wing` (:class:`BeamWing`).
"""

from lftid.ase.structure.beam_wing import BeamWing
from lftid.ase.structure.builder import Structure
from lftid.ase.structure.elements import DOF_NAMES

__all__ = ["DOF_NAMES", "BeamWing", "Structure"]
