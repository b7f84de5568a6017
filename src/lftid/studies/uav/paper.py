"""The paper's published numbers (section VI), beside which the study prints its own.

Nothing here is computed: these are the values printed in the paper (MATH.md
section 7), with the unit of its ``be`` as this package reads it.
"""

from __future__ import annotations

from typing import Any

from lftid.cases.generic_uav import PAPER_MODE_NAMES

#: The paper's be [N m s^3 as printed] per our be [N m s^3]: the paper's
#: be = 10 read in NASTRAN's mm-tonne-s units is 10 N mm s^3 = 0.01 N m s^3
#: (docs/generic_uav.md, "The hinge damper"). Tables print be in both.
PAPER_BE_UNIT = 1000.0

#: The paper's Table 1: the names of its 14 modes.
PAPER_TABLE1: tuple[str, ...] = PAPER_MODE_NAMES

#: The paper's open-loop flutter point (Mach 0).
PAPER_FLUTTER: dict[str, float] = {"speed": 39.8, "frequency_hz": 37.6}

#: The paper's mean square of the measured pitch rate [s^-2].
PAPER_MEAN_SQUARE = 7.4838e-3

#: The paper's Table 2: (component, sup norm), ranked. The symbols of
#: components 39-41 are lost in the text extraction of the paper; they are
#: read here from their printed subscripts (39 ``be``, 40 ``th1``, 41 ``th2``).
PAPER_TABLE2: tuple[tuple[str, float], ...] = (
    ("xi14", 3.64e1), ("xi12", 2.04e1), ("xi13", 1.31e1), ("xi10", 8.78), ("xi9", 8.31),
    ("xi8", 7.42), ("xa5", 5.74), ("xa4", 5.38), ("xi11", 3.86), ("xi7", 2.64), ("xi6", 2.30),
    ("dc", 1.99), ("xa2", 1.30), ("xa3", 1.18), ("xa7", 6.85e-1), ("xi5", 6.52e-1),
    ("xa1", 5.61e-1), ("xa6", 5.52e-1), ("xid14", 1.09e-1), ("be", 9.20e-2), ("xi4", 7.58e-2),
    ("xid2", 7.03e-2), ("xi2", 6.86e-2), ("xid12", 6.38e-2), ("xid13", 3.65e-2),
    ("xi3", 3.23e-2), ("xid10", 3.14e-2), ("xid9", 2.74e-2), ("xid6", 2.46e-2),
    ("xid8", 2.33e-2), ("dcd", 2.32e-2), ("xid7", 1.96e-2), ("th1", 1.47e-2),
    ("xid11", 1.26e-2), ("xid5", 7.60e-3), ("th2", 3.85e-3), ("xid3", 2.79e-3),
    ("xid1", 1.56e-3), ("xid4", 7.76e-4), ("dcdd", 6.65e-5), ("xi1", 0.0),
)

#: The paper's Table 3 (MATH.md section 7): set -> (states, th1, th2, be, J/N, Rcond).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "1": {"states": [], "th1": -3.4467e4, "th2": -5.5484e4, "be": 9.3846, "J/N": 1.4295e-6,
          "rcond": 4.9758e-3},
    "2": {"states": ["xi14", "xi12", "xi13", "xi10", "xi9", "xi8"], "th1": -3.4437e4,
          "th2": -5.6075e4, "be": 9.9442, "J/N": 2.0426e-7, "rcond": 1.5652e-10},
    "3": {"states": ["xi14", "xi10", "xi9", "xi8"], "th1": -3.4668e4, "th2": -5.4130e4,
          "be": 9.9451, "J/N": 2.3535e-7, "rcond": 6.3137e-10},
}

#: The paper's Table 4: steps to convergence (IC set 3, th = 1.5 th_true) for
#: be0 = 5, 20, 25, ..., 50 (true be = 10): "D" diverged, "*" converged to
#: the other solution th = (-3.768e4, -4.586e4), be = 20.75, J/N = 3.0838e-6.
PAPER_TABLE4: dict[str, Any] = {
    "be0": (5.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0),
    "be_true": 10.0,
    "ql2": ("D", "10", "9", "17*", "15*", "18*", "D", "D"),
    "tangent-hyperbolas": ("D", "9", "9", "6", "9", "16*", "12*", "10*"),
    "kogan": ("D", "6", "7", "7", "8", "8", "18*", "14*"),
    "other_solution": {"th1": -3.768e4, "th2": -4.586e4, "be": 20.75, "J/N": 3.0838e-6},
}
