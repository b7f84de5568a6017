"""Aeroservoelastic model building: structure, unsteady aerodynamics, flutter.

MATH.md section 6. Re-exports only; see the modules for the conventions
(:mod:`lftid.ase.aero` defines the signs and the normalisation of ``Q(ik)``).
"""

from lftid.ase.aero import (
    GeneralizedAeroForces,
    Strip,
    StripTheory,
    TFunctions,
    strip_theory,
    t_functions,
    theodorsen,
    theodorsen_section,
)
from lftid.ase.assembly import (
    ACTUATOR_EQ44,
    EQ44_DEN,
    EQ44_NUM,
    Actuator,
    ASEModel,
    Link,
    Sensor,
    aeroservoelastic_model,
)
from lftid.ase.flutter import FlutterResult, flutter, k_method, pk_flutter
from lftid.ase.modal import ModalModel, ModeShapes, structural_damping
from lftid.ase.rfa import RFAOptions, RFAResult, default_lag_roots, fit_rfa
from lftid.ase.structure import DOF_NAMES, BeamWing, Structure
from lftid.ase.tables import (
    check_aero_table,
    load_aero_table,
    load_op4_matrices,
    save_aero_table,
)
from lftid.ase.typical_section import TypicalSection

__all__ = [
    "ACTUATOR_EQ44",
    "DOF_NAMES",
    "EQ44_DEN",
    "EQ44_NUM",
    "ASEModel",
    "Actuator",
    "BeamWing",
    "FlutterResult",
    "GeneralizedAeroForces",
    "Link",
    "ModalModel",
    "ModeShapes",
    "RFAOptions",
    "RFAResult",
    "Sensor",
    "Strip",
    "StripTheory",
    "Structure",
    "TFunctions",
    "TypicalSection",
    "aeroservoelastic_model",
    "check_aero_table",
    "default_lag_roots",
    "fit_rfa",
    "flutter",
    "k_method",
    "load_aero_table",
    "load_op4_matrices",
    "pk_flutter",
    "save_aero_table",
    "strip_theory",
    "structural_damping",
    "t_functions",
    "theodorsen",
    "theodorsen_section",
]
