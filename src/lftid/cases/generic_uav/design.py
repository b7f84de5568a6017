"""The numbers of the generic UAV: its tuned design and the constants of the model.

:class:`UAVDesign` holds every number of the beam-stick structure
(``docs/generic_uav.md`` tabulates them); the module constants are the
tabulated reduced frequencies, the stored lag roots, the true ``be``, the
flutter modes and the names and frequencies of the 14 modes.
"""

from __future__ import annotations

from dataclasses import dataclass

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



def _design(design: UAVDesign | None) -> UAVDesign:
    if design is None:
        return UAVDesign()
    if not isinstance(design, UAVDesign):
        raise TypeError(f"`design` must be a UAVDesign; got {type(design).__name__}.")
    return design

