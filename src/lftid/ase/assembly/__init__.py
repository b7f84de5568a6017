"""State-space assembly of the aeroservoelastic LFT model (MATH.md section 6, eqs. 12-18).

From modal data (:class:`~lftid.ase.modal.ModalModel`), a rational
approximation of the generalized aerodynamic forces
(:class:`~lftid.ase.rfa.RFAResult`, eq. 12), the control-surface actuators,
sensors and local nonlinear elements, :func:`aeroservoelastic_model` builds
the LFT model of eqs. (8)-(11) at one flight condition (airspeed ``V``,
density ``rho``):

* states ``x = [xi; xi'; xa; actuator states]`` (eq. 13), named ``xi1..xin``,
  ``xid1..xidn``, ``xa1..xanlag`` and, for one control surface with the
  third-order actuator of eq. 44, ``dc, dcd, dcdd`` (``dc, dc', dc''``);
* inputs: the actuator commands ``uac`` (``uac1, uac2, ..`` for several
  control surfaces);
* outputs: the sensors (eqs. 14-17), in the order given;
* loop channels: one per local nonlinear link (eq. 18), ``q = f(p, be)``
  with :class:`~lftid.models.nonlinear.Elementwise` elements.

Sign convention of the aerodynamics
-----------------------------------
:mod:`lftid.ase.aero` (and NASTRAN's ``QHH``) tabulate the generalized
aerodynamic **force**: ``M xi'' + B xi' + K xi + Mhc dc'' = q Q(ik) [xi; dc]``.
MATH.md eq. 13 (Karpel's form) writes ``KhhB = Khh + q1 Ahh0``, i.e. its
``A0, A1, A2, D`` approximate **minus** the force. With the default
``rfa_convention="force"`` the RFA of the force (as :func:`~lftid.ase.rfa.fit_rfa`
returns for a :func:`~lftid.ase.aero.strip_theory` table) enters eq. 13 as
``Ai -> -Ai``, ``D -> -D`` (``E``, ``R`` unchanged); ``rfa_convention=
"negative-force"`` takes the matrices as eq. 13 writes them.

Multiple control surfaces
-------------------------
Each control surface has its own actuator; their states follow the lag
states control by control (``[dc1, dc1', dc1'', dc2, ..]``); for one
surface this is exactly the paper's layout.

The package: :mod:`~lftid.ase.assembly.actuators` (:class:`Actuator`, eq.
44), :mod:`~lftid.ase.assembly.elements` (:class:`Sensor`, :class:`Link`),
:mod:`~lftid.ase.assembly.parameters` (declared parameters as affine terms),
:mod:`~lftid.ase.assembly.equations` (the numeric blocks of eq. 13) and
:mod:`~lftid.ase.assembly.model` (:class:`ASEModel`,
:func:`aeroservoelastic_model`).
"""

from lftid.ase.assembly.actuators import ACTUATOR_EQ44, EQ44_DEN, EQ44_NUM, Actuator
from lftid.ase.assembly.elements import Link, Sensor
from lftid.ase.assembly.model import ASEModel, aeroservoelastic_model

__all__ = [
    "ACTUATOR_EQ44",
    "EQ44_DEN",
    "EQ44_NUM",
    "ASEModel",
    "Actuator",
    "Link",
    "Sensor",
    "aeroservoelastic_model",
]
