"""Beam finite elements, constraints, modal analysis and the modal model."""

import numpy as np
import pytest

from lftid.ase import (
    BeamWing,
    ModalModel,
    ModeShapes,
    Structure,
    structural_damping,
    theodorsen_section,
)

BETA_L_CANTILEVER = np.array([1.8751040687, 4.6940911330, 7.8547574382])
BETA_L_FREE_FREE = np.array([4.7300407449, 7.8532046241])


def _line(n_el, L, axis=0, **props):
    s = Structure()
    for i in range(n_el + 1):
        xyz = [0.0, 0.0, 0.0]
        xyz[axis] = i * L / n_el
        s.add_node(f"p{i}", xyz)
    for i in range(n_el):
        s.add_beam(f"p{i}", f"p{i + 1}", **props)
    return s


PROPS = dict(EIy=1.0e4, EIz=3.0e4, GJ=5.0e3, EA=2.0e6, mass_per_length=3.0,
             inertia_per_length=0.02)


def test_cantilever_bending_torsion_axial_frequencies():
    L = 2.0
    s = _line(20, L, **PROPS)
    s.clamp("p0")
    w = np.sort(s.modal_analysis(12).omegas)
    m = PROPS["mass_per_length"]
    bend_z = BETA_L_CANTILEVER**2 * np.sqrt(PROPS["EIy"] / (m * L**4))
    bend_y = BETA_L_CANTILEVER**2 * np.sqrt(PROPS["EIz"] / (m * L**4))
    tors = (2 * np.arange(1, 3) - 1) * np.pi / (2 * L) * np.sqrt(PROPS["GJ"] / 0.02)
    axial = np.pi / (2 * L) * np.sqrt(PROPS["EA"] / m)
    for target in [*bend_z, *bend_y, *tors, axial]:
        assert np.min(np.abs(w - target)) / target < 5e-3, target


def test_beam_along_y_and_along_z_give_the_same_frequencies():
    ref = _line(10, 1.5, axis=0, **PROPS)
    ref.clamp("p0")
    for axis in (1, 2):
        s = _line(10, 1.5, axis=axis, **PROPS)
        s.clamp("p0")
        np.testing.assert_allclose(np.sort(s.modal_analysis(8).omegas),
                                   np.sort(ref.modal_analysis(8).omegas), rtol=1e-9)


def test_free_free_beam_has_six_rigid_modes():
    L = 2.0
    s = _line(20, L, **PROPS)
    modal = s.modal_analysis(8)
    f = modal.frequencies
    first_elastic = BETA_L_FREE_FREE[0] ** 2 * np.sqrt(PROPS["EIy"] / (3.0 * L**4)) / (2 * np.pi)
    assert np.all(f[:6] < 1e-4 * first_elastic)
    assert f[6] == pytest.approx(first_elastic, rel=5e-3)


def test_symmetry_plane_half_model_gives_the_symmetric_modes():
    # Free-free beam of length 2L along y, and its half with a symmetry
    # condition at the centre (plane xz): the half model's vertical bending
    # modes are the full beam's symmetric ones.
    L = 1.0
    full = _line(20, 2 * L, axis=1, **PROPS)
    for i in range(21):
        full.fix(f"p{i}", ["ux", "uy", "rz"])  # vertical bending and torsion only
    half = _line(10, L, axis=1, **PROPS)
    for i in range(11):
        half.fix(f"p{i}", ["ux", "uy", "rz"])
    half.symmetry("p0", plane="xz", kind="symmetric")
    wf = full.modal_analysis(8).omegas
    wh = half.modal_analysis(4).omegas
    # rigid modes come out as the square roots of round-off-sized eigenvalues
    # (0 or ~1e-3 rad/s, depending on the LAPACK build): compare them as rigid
    rigid = 1e-4 * wf[wf > 1.0].min()
    assert np.sum(wh < rigid) <= np.sum(wf < rigid)
    for w in wh[wh >= rigid]:
        assert np.min(np.abs(wf - w)) / w < 1e-9


def test_tip_mass_on_massless_beam_condenses_statically():
    # Only the tip translations carry mass: every rotation is condensed out.
    L, EI, m = 1.2, 2.0e3, 5.0
    s = _line(4, L, EIy=EI, EIz=EI, GJ=1e3, EA=1e8)
    s.clamp("p0")
    s.add_mass("p4", m)
    w = s.modal_analysis(1).omegas[0]
    assert w == pytest.approx(np.sqrt(3 * EI / (m * L**3)), rel=1e-10)


def test_offset_mass_equals_rigidly_linked_mass():
    def build(linked):
        s = _line(4, 1.0, EIy=2e3, EIz=5e3, GJ=1e3, EA=1e8)
        s.clamp("p0")
        if linked:
            s.add_node("m", (1.0, 0.2, -0.1))
            s.add_rigid_link("p4", "m")
            s.add_mass("m", 2.0, inertia=(0.01, 0.02, 0.03))
        else:
            s.add_mass("p4", 2.0, inertia=(0.01, 0.02, 0.03), offset=(0.0, 0.2, -0.1))
        return s.modal_analysis(6)

    np.testing.assert_allclose(build(True).omegas, build(False).omegas, rtol=1e-10)


def test_hinge_spring_frequency_control_mode_and_mass_coupling():
    # A heaving base (mass m on a spring) carries a flap hinged about +y, its
    # mass m_f a distance d aft of the hinge: flap rotation TE down moves
    # the flap mass down by d per radian.
    m, mf, d, kz = 3.0, 0.5, 0.1, 1.0e4
    s = Structure()
    s.add_node("base", (0, 0, 0))
    s.add_node("flap", (0.3, 0, 0))
    s.fix("base", ["ux", "uy", "rx", "ry", "rz"])
    s.add_spring("base", "uz", kz)
    s.add_mass("base", m)
    s.add_hinge("base", "flap", (0, 1, 0), name="hinge")
    s.add_mass("flap", mf, offset=(d, 0, 0))
    modal = s.modal_analysis(1, controls=["hinge"])  # no spring: driven rigidly
    assert modal.omegas[0] == pytest.approx(np.sqrt(kz / (m + mf)))
    assert modal.Mhc[0, 0] == pytest.approx(-mf * d / np.sqrt(m + mf))
    h, c = modal.points["hinge"]
    assert h[0] == 0.0 and c[0] == 1.0
    assert modal.points["flap.uz"][1][0] == pytest.approx(0.0)  # at the hinge line
    # With a hinge spring, the flap has its own mode at sqrt(k / I_hinge) when
    # the base is held.
    s2 = Structure()
    s2.add_node("base", (0, 0, 0))
    s2.add_node("flap", (0.3, 0, 0))
    s2.clamp("base")
    s2.add_hinge("base", "flap", (0, 1, 0), name="hinge", stiffness=40.0)
    s2.add_mass("flap", mf, inertia=(0, 0.002, 0), offset=(d, 0, 0))
    modal2 = s2.modal_analysis(1, controls=["hinge"])
    assert modal2.omegas[0] == pytest.approx(np.sqrt(40.0 / (0.002 + mf * d * d)))
    assert modal2.points["hinge"][0][0] == pytest.approx(1 / np.sqrt(0.002 + mf * d * d))


def test_goland_wing_natural_frequencies():
    # Goland wing (Goland 1945): 1st bending 7.66 Hz, 1st torsion 15.24 Hz,
    # 2nd bending 38.6 Hz (exact coupled beam solution).
    wing = BeamWing(6.096, 1.8288, 0.33, 0.43, 35.71, 8.64, 9.77e6, 0.99e6, n_elements=20)
    f = wing.modal_analysis(3).frequencies
    np.testing.assert_allclose(f, [7.66, 15.24, 38.6], rtol=1e-2)
    assert wing.a == pytest.approx(-0.34)
    assert len(wing.strips()) == 21
    assert sum(s.width for s in wing.strips()) == pytest.approx(6.096)


def test_beam_wing_with_flap():
    wing = BeamWing(6.096, 1.8288, 0.33, 0.43, 35.71, 8.64, 9.77e6 * 1e4, 0.99e6 * 1e4,
                    n_elements=10, flap=(3.0, 6.096), hinge=0.8, flap_mass_per_length=2.0,
                    flap_inertia_per_length=0.05, hinge_stiffness=2.0e3)
    span = 6.096 - 3.0
    assert 3.0 in wing.stations
    modal = wing.modal_analysis(2)
    assert modal.control_names == ("flap",)
    # Flap mass on the hinge line and a very stiff wing: the first mode is
    # the flap rotating on its spring.
    assert modal.omegas[0] == pytest.approx(np.sqrt(2.0e3 / (0.05 * span)), rel=1e-4)
    strips = wing.strips()
    assert sum(s.width for s in strips if s.flap) == pytest.approx(span)
    gaf = wing.aerodynamics(modal).table([0.0, 0.5])
    assert gaf.Q.shape == (2, 3, 3)
    # Steady hinge moment of the control mode: the flap's own Q_beta_beta times its span.
    Qs = theodorsen_section(0.0, wing.b, wing.a, 2 * 0.8 - 1)
    assert gaf.Q[0, 2, 2] == pytest.approx(span * Qs[2, 2], rel=1e-12)
    rigid = BeamWing(6.096, 1.8288, 0.33, 0.43, 35.71, 8.64, 9.77e6, 0.99e6, n_elements=10,
                     flap=(3.0, 6.096), hinge=0.8, flap_mass_per_length=2.0,
                     flap_inertia_per_length=0.05)
    rm = rigid.modal_analysis(3)
    np.testing.assert_allclose(rm.points.rows(["flap"])[0], 0.0, atol=1e-12)
    assert np.any(np.abs(rm.Mhc) > 1e-3)


def test_structure_input_errors():
    s = Structure()
    s.add_node("a", (0, 0, 0))
    s.add_node("b", (1, 0, 0))
    with pytest.raises(ValueError, match="`name`"):
        s.add_node("a", (0, 0, 0))
    with pytest.raises(ValueError, match="`n2`"):
        s.add_beam("a", "zz", EIy=1, EIz=1, GJ=1)
    with pytest.raises(ValueError, match="`EIy`"):
        s.add_beam("a", "b", EIy=-1, EIz=1, GJ=1)
    with pytest.raises(ValueError, match="`dofs`"):
        s.fix("a", "uw")
    s.add_beam("a", "b", EIy=1, EIz=1, GJ=1, EA=1, mass_per_length=1, inertia_per_length=1)
    s.clamp("a")
    with pytest.raises(ValueError, match="`n_modes`"):
        s.modal_analysis(7)
    with pytest.raises(ValueError, match="unknown hinge"):
        s.modal_analysis(2, controls=["nope"])
    s.add_node("c", (2, 0, 0))
    s.add_rigid_link("b", "c")
    with pytest.raises(ValueError, match="slave"):
        s.fix("c")
    s2 = Structure()
    s2.add_node("a", (0, 0, 0))
    s2.add_node("b", (1, 0, 0))
    s2.add_beam("a", "b", EIy=1, EIz=1, GJ=1, EA=1, mass_per_length=1)
    s2.add_node("c", (2, 0, 0))  # neither mass nor stiffness
    with pytest.raises(ValueError, match="neither mass nor stiffness"):
        s2.modal_analysis(1)


def test_modal_model_validation_and_damping():
    M = np.diag([2.0, 3.0])
    K = np.diag([8.0, 27.0])
    mm = ModalModel.from_structural_damping(M, K, 0.02, mode_names=["bend", "twist"])
    np.testing.assert_allclose(mm.Bhh, np.diag([0.02 * 2.0 * 2.0, 0.02 * 3.0 * 3.0]))
    np.testing.assert_allclose(mm.frequencies, np.array([2.0, 3.0]) / (2 * np.pi))
    assert mm.n_controls == 0 and mm.Mhc.shape == (2, 0)
    assert mm.select(["twist"]).Khh[0, 0] == 27.0
    # The general form reproduces diag(g omega_j m_j) in the modal basis.
    Mf = np.array([[2.0, 0.3], [0.3, 1.0]])
    Kf = np.array([[5.0, -1.0], [-1.0, 4.0]])
    B = structural_damping(Mf, Kf, [0.01, 0.03])
    import scipy.linalg
    lam, Phi = scipy.linalg.eigh(Kf, Mf)
    np.testing.assert_allclose(Phi.T @ B @ Phi, np.diag([0.01, 0.03] * np.sqrt(lam)), atol=1e-12)
    with pytest.raises(ValueError, match="`Mhh` must be symmetric"):
        ModalModel(Mhh=[[1.0, 0.1], [0.0, 1.0]], Khh=np.eye(2))
    with pytest.raises(ValueError, match="positive definite"):
        ModalModel(Mhh=[[1.0, 0.0], [0.0, -1.0]], Khh=np.eye(2))
    with pytest.raises(ValueError, match="`Khh`"):
        ModalModel(Mhh=np.eye(2), Khh=np.eye(3))
    with pytest.raises(ValueError, match="`Mhc`"):
        ModalModel(Mhh=np.eye(2), Khh=np.eye(2), Mhc=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="`control_names`"):
        ModalModel(Mhh=np.eye(2), Khh=np.eye(2), Mhc=np.zeros((2, 1)), control_names=["a", "b"])
    with pytest.raises(ValueError, match="points"):
        ModalModel(Mhh=np.eye(2), Khh=np.eye(2), points={"p": [1.0, 2.0, 3.0]})
    shapes = ModeShapes(("p", "q"), np.eye(2), np.zeros((2, 0)))
    mm2 = ModalModel(Mhh=np.eye(2), Khh=np.eye(2), points=shapes)
    assert list(mm2.points) == ["p", "q"]
    np.testing.assert_allclose(mm2.points.rows(["q"])[0], [[0.0, 1.0]])
