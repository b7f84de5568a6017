"""Invariants of the generic UAV benchmark (MATH.md section 7, issue 6)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.signal

from lftid import simulate
from lftid.ase import EQ44_DEN, EQ44_NUM
from lftid.cases.generic_uav import (
    MODE_DESCRIPTIONS,
    PAPER_MODE_NAMES,
    UAV_BE_TRUE,
    UAV_FLUTTER_MODES,
    UAV_MODE_FREQUENCIES_HZ,
    UAV_REDUCED_FREQUENCIES,
    UAVDesign,
    actuator_peak_rate,
    generic_uav,
    uav_aerodynamics,
    uav_flutter,
    uav_hinge_lock,
    uav_lock_number,
    uav_mass_properties,
    uav_mode_table,
    uav_modes,
    uav_rfa,
    uav_structure,
)

# The dominant kinetic-energy share each mode of the paper's Table 1 must
# have, in order (our names: MODE_DESCRIPTIONS).
TABLE1_ENERGY = (
    None, None, "wing bending", "wing fore-aft", "wing bending", "wing torsion", "fuselage",
    "aileron rotation", "wing bending", "wing fore-aft", "tail bending", "tail torsion",
    "wing bending", "wing torsion",
)


@pytest.fixture(scope="module")
def uav():
    return generic_uav()


@pytest.fixture(scope="module")
def pk():
    return uav_flutter(np.arange(30.0, 50.0 + 1e-9, 1.0))


def test_state_space_layout_is_the_papers(uav):
    names = uav.state_names
    assert len(names) == 38 == uav.lft.n_states
    assert names[:14] == tuple(f"xi{i}" for i in range(1, 15))
    assert names[14:28] == tuple(f"xid{i}" for i in range(1, 15))
    assert names[28:35] == tuple(f"xa{i}" for i in range(1, 8))
    assert names[35:] == ("dc", "dcd", "dcdd")
    assert uav.lft.input_names == ("uac",)
    assert uav.lft.output_names == ("q",)
    assert uav.lft.parameter_names == ("th1", "th2", "be")
    assert uav.true_parameters["be"] == UAV_BE_TRUE == 0.01  # the paper's 10 N mm s^3
    lin = generic_uav(nonlinear=False)
    assert lin.lft.parameter_names == ("th1", "th2") and lin.lft.n_states == 38


def test_structure_matches_the_papers_aircraft():
    s = uav_structure()
    d = s.design
    assert d.semispan == 4.0 and d.chord == 0.55
    assert d.fuselage_stations[-1] - d.fuselage_stations[0] == pytest.approx(4.32)
    mass, x_cg = s.mass_properties()
    assert 145.0 < mass < 160.0
    mp = uav_mass_properties()
    # The rigid-body modes see the same mass and centre of gravity as the design.
    assert mp["mass"] == pytest.approx(mass, rel=1e-6)
    assert mp["x_cg"] == pytest.approx(x_cg, abs=1e-6)
    # Pitch-rate sensor on the fuselage, at the station nearest the CG.
    x_sensor = s.nodes[s.sensor_node][0]
    assert abs(x_sensor - x_cg) <= 0.5 * max(np.diff(d.fuselage_stations))
    assert s.actuator_hinge[0].startswith("a") and s.actuator_hinge[1].startswith("w")


def test_fourteen_modes_rigid_heave_and_pitch_first():
    modal = uav_modes()
    f = modal.frequencies
    assert modal.n_modes == 14 and modal.control_names == ("aileron",)
    np.testing.assert_allclose(f[:2], 0.0, atol=1e-6)
    assert f[2] > 1.0 and np.all(np.diff(f[2:]) > 0)
    np.testing.assert_allclose(modal.Mhh, np.eye(14), atol=1e-12)
    # Structural damping g = 0.01: Bhh = diag(g omega).
    np.testing.assert_allclose(np.diag(modal.Bhh), 0.01 * 2 * np.pi * f, rtol=1e-8, atol=1e-12)
    pts = modal.points
    s = uav_structure()
    x_cg = uav_mass_properties()["x_cg"]
    # Heave: every node moves up alike; pitch: rotation about the CG.
    heave = np.array([pts[f"{n}.uz"][0][0] for n in s.nodes])
    # the two rigid modes share the eigenvalue 0: round-off mixes them by
    # ~1e-8 (LAPACK-build dependent), a flexible mode would differ by O(1)
    np.testing.assert_allclose(heave, heave[0], rtol=1e-6)
    z_cg = uav_mass_properties()["z_cg"]
    assert 0.0 < z_cg < s.design.wing_height  # the high wing lifts the CG
    theta = pts["f0.ry"][0][1]
    for n, xyz in s.nodes.items():
        assert pts[f"{n}.ry"][0][1] == pytest.approx(theta, rel=1e-8)
        assert pts[f"{n}.uz"][0][1] == pytest.approx(-(xyz[0] - x_cg) * theta, abs=1e-8)
        # About the CG in z too, so that the dropped surge mode is orthogonal to it.
        assert pts[f"{n}.ux"][0][1] == pytest.approx((xyz[2] - z_cg) * theta, abs=1e-8)
    assert pts["aileron"][0][0] == pytest.approx(0.0, abs=1e-10)


def test_mode_table_is_the_papers_table_1():
    """Frequencies as documented, and each mode of the kind the paper's Table 1 names."""
    table = uav_mode_table()
    assert len(table) == len(UAV_MODE_FREQUENCIES_HZ) == len(PAPER_MODE_NAMES) == 14
    f = np.array([r["frequency"] for r in table])
    np.testing.assert_allclose(f, UAV_MODE_FREQUENCIES_HZ, rtol=5e-3, atol=1e-6)
    for r, want in zip(table, TABLE1_ENERGY, strict=True):
        if want is not None:
            assert max(r["energy"], key=r["energy"].get) == want, r
    # The ordinals of the names: 1st-4th bending, 1st-2nd fore-aft and torsion.
    dominant = [max(r["energy"], key=r["energy"].get) for r in table[2:]]
    for kind, ordinals in (("wing bending", ("First", "Second", "Third", "Fourth")),
                           ("wing fore-aft", ("First", "Second")),
                           ("wing torsion", ("First", "Second"))):
        modes = [j + 2 for j, k in enumerate(dominant) if k == kind]
        assert len(modes) == len(ordinals)
        for j, o in zip(modes, ordinals, strict=True):
            assert MODE_DESCRIPTIONS[j].startswith(o) and PAPER_MODE_NAMES[j].startswith(o)


def test_fore_aft_modes_are_seen_by_the_pitch_rate_sensor():
    """The high wing couples the fore-aft modes (4, 10) into the fuselage's pitch."""
    s = uav_structure()
    sensor = f"{s.sensor_node}.ry"
    h = uav_modes().points[sensor][0]
    elastic = np.abs(h[2:])
    for j in (3, 9):
        # Of the size of the other elastic modes' pitch at the sensor, not round-off.
        assert abs(h[j]) > 0.2 * np.median(elastic)
    # In the fuselage's plane (wing_height = 0) they decouple exactly.
    flat = uav_modes(replace(UAVDesign(), wing_height=0.0)).points[sensor][0]
    assert np.max(np.abs(flat[[3, 9]])) < 1e-8 * np.max(np.abs(flat[2:]))
    # The pitch-rate response to an initial fore-aft displacement (the paper's
    # Table 2 sensitivities, at the true parameters) over the data's 0.05 s.
    lin = generic_uav(nonlinear=False)
    t = np.linspace(0.0, 0.05, 101)
    u = np.zeros((t.size, 1))
    sup = {n: np.abs(simulate(lin.lft, lin.true_parameters, {n: 1.0}, t, u).y).max()
           for n in ("xi9", "xi10")}
    assert sup["xi10"] > 0.1 * sup["xi9"]


def test_mode_table_names_the_flutter_modes():
    table = uav_mode_table()
    assert [r["description"] for r in table] == list(MODE_DESCRIPTIONS)
    i_ail, i_bend = UAV_FLUTTER_MODES
    ail, bend = table[i_ail]["energy"], table[i_bend]["energy"]
    assert max(ail, key=ail.get) == "aileron rotation"
    assert max(bend, key=bend.get) == "wing bending" and bend["aileron rotation"] > 0.03
    assert 25.0 < table[i_ail]["frequency"] < table[i_bend]["frequency"] < 42.0
    bending = [r["mode"] for r in table if max(r["energy"], key=r["energy"].get)
               == "wing bending"]
    assert bending[2] == i_bend + 1  # the third wing-bending mode


def test_aerodynamics_and_rfa():
    tab = uav_aerodynamics()
    assert tab.k.size == 17 and tab.k[0] == pytest.approx(1e-4) and tab.k[-1] == 3.6
    np.testing.assert_allclose(tab.k, UAV_REDUCED_FREQUENCIES)
    assert tab.Q.shape == (17, 15, 15)
    rfa = uav_rfa()
    assert rfa.method == "minimum-state" and rfa.n_lag == 7
    assert rfa.shape == (14, 15)
    assert rfa.max_relative_error < 0.01
    np.testing.assert_allclose(rfa.A0, tab.Qh[0].real, atol=1e-9 * np.abs(tab.Q).max())


def test_flutter_between_aileron_and_third_bending(pk):
    assert pk.found
    assert 35.0 <= pk.flutter_speed <= 45.0
    assert 33.0 <= pk.flutter_frequency <= 42.0
    # p-k branches are the elastic modes (mode3 ..): the unstable one is mode 9.
    assert pk.flutter_mode + 2 == UAV_FLUTTER_MODES[1]
    ss = uav_flutter(np.arange(30.0, 50.0 + 1e-9, 1.0), method="state-space")
    assert abs(ss.flutter_speed - pk.flutter_speed) < 1.0
    assert abs(ss.flutter_frequency - pk.flutter_frequency) < 0.5


def test_linear_plant_stable_below_flutter_unstable_at_45(uav, pk):
    below = generic_uav(V=pk.flutter_speed - 5.0, nonlinear=False)
    assert np.max(below.eigenvalues().real) < 1e-6
    ev = uav.eigenvalues()
    bad = ev[ev.real > 1e-6]
    assert bad.size == 2  # one oscillatory pair
    assert abs(abs(bad[0].imag) / (2 * np.pi) - pk.flutter_frequency) < 2.0


def test_no_spurious_instability_up_to_80_m_s(uav):
    """Besides the flutter, every root is stable (the RFA's lag roots are chosen so)."""
    for V in np.arange(5.0, 80.0 + 1e-9, 5.0):
        ev = np.linalg.eigvals(uav.ase.state_matrix(V))
        bad = ev[(ev.real > 1e-6) & (np.abs(ev) > 1e-3)]  # not the heave root (0)
        # Only oscillatory roots of the flutter's frequency, none before it.
        assert np.all(np.abs(bad.imag) / (2 * np.pi) > 30.0), (V, bad)
        assert V > 39.0 or bad.size == 0


def test_parameters_are_the_diagonal_of_minus_MhhB_inv_KhhB(uav):
    a = uav.ase
    i, j = UAV_FLUTTER_MODES
    K = -np.linalg.solve(a.MhhB, a.KhhB)
    assert uav.true_parameters["th1"] == pytest.approx(a.A[14 + i, i]) == pytest.approx(K[i, i])
    assert uav.true_parameters["th2"] == pytest.approx(a.A[14 + j, j]) == pytest.approx(K[j, j])
    # Close to -omega^2 of the modes (the aerodynamic stiffness shifts them).
    w2 = np.diag(uav.modal.Khh)
    assert -1.2 * w2[i] < uav.true_parameters["th1"] < -0.8 * w2[i]
    assert -1.2 * w2[j] < uav.true_parameters["th2"] < -0.8 * w2[j]


def test_linear_hinge_damping_stabilises():
    lin = generic_uav(damping="linear")
    a = lin.ase
    A = a.A + 0.1 * a.B2 @ a.C2  # q = be p with be = 0.1 N m s
    assert np.max(np.linalg.eigvals(A).real) < 1e-6


def test_cubic_damper_turns_the_instability_into_a_limit_cycle(uav):
    # be = 0.01 N m s^3: the cycle's p is about 1.5 rad/s; from xid9 = 1e-3
    # the oscillation needs about 6 s to grow to it.
    t = np.linspace(0.0, 8.0, 4001)
    u = np.zeros((t.size, 1))
    sim = simulate(uav.lft, uav.true_parameters, {"xid9": 1e-3}, t, u, integrator="RK4", refine=2)
    assert sim.success and np.all(np.isfinite(sim.x))
    p = sim.p[:, 0]
    amp = [np.abs(p[(t >= s) & (t < s + 1.0)]).max() for s in range(8)]
    # It grows from the small start (the linear plant is unstable) ...
    assert amp[1] > 1.3 * amp[0]
    # ... and levels off at a sustained, bounded oscillation ...
    assert 0.95 < amp[7] / amp[6] < 1.05
    # ... which a large start decays to: the cycle attracts from both sides.
    big = simulate(uav.lft, uav.true_parameters, {"xid9": 1.0}, t, u, integrator="RK4", refine=2)
    amp_big = np.abs(big.p[t >= 7.0, 0]).max()
    assert np.abs(big.p[t < 1.0, 0]).max() > 3.0 * amp_big
    assert amp_big == pytest.approx(amp[7], rel=0.03)
    last = t >= 7.0
    crossings = np.count_nonzero(np.diff(np.sign(p[last])) != 0)
    assert 0.5 * crossings == pytest.approx(36.0, abs=4.0)  # cycles in one second [Hz]
    rot = uav.hinge_rotation(sim.x[last])
    assert 0.0 < np.abs(rot).max() < 1e-2  # a small limit cycle [rad]


def test_lock_number_of_the_shipped_damper():
    """be = 0.01 N m s^3 resists the commanded hinge motion without locking it."""
    lock = uav_hinge_lock()
    assert lock.be == UAV_BE_TRUE and lock.u0 == 0.1
    assert 1.0 <= lock.number <= 10.0
    assert generic_uav().lock_number() == pytest.approx(lock.number, rel=1e-12)
    # The paper's be = 10 read in N m s^3 would lock the aileron.
    assert uav_lock_number(10.0) == pytest.approx(1000.0 * lock.number, rel=1e-12)
    assert uav_lock_number(10.0) > 1000.0
    with pytest.raises(ValueError, match="cubic"):
        generic_uav(damping="linear").lock_number()


def test_lock_number_against_a_simulated_actuator():
    """Peak hinge rate from lsim of eq. 44 alone; the number from its definition."""
    u0 = 0.1
    t = np.linspace(0.0, 0.2, 200001)
    # dc'(s)/uac(s) = s G(s): the rate of the actuator's output.
    rate_tf = scipy.signal.lti(np.polymul(EQ44_NUM, [1.0, 0.0]), EQ44_DEN)
    _, rate, _ = scipy.signal.lsim(rate_tf, np.full(t.size, u0), t)
    peak = np.abs(rate).max()
    assert actuator_peak_rate(u0) == pytest.approx(peak, rel=1e-6)
    assert actuator_peak_rate(-u0) == pytest.approx(peak, rel=1e-6)
    k_act = UAVDesign().actuator_stiffness
    for be in (0.005, 0.01, 0.05):
        lock = uav_hinge_lock(be, u0)
        assert lock.peak_rate == pytest.approx(peak, rel=1e-6)
        assert lock.authority == pytest.approx(k_act * u0)
        assert lock.damper_moment == pytest.approx(be * peak**3, rel=1e-5)
        assert lock.number == pytest.approx(be * peak**3 / (k_act * u0), rel=1e-5)
    # A stiffer actuator has more authority: the number falls as 1/k_act.
    stiff = replace(UAVDesign(), actuator_stiffness=4.0 * k_act)
    assert uav_lock_number(design=stiff) == pytest.approx(0.25 * uav_lock_number(), rel=1e-12)


def test_design_is_validated():
    from dataclasses import replace

    with pytest.raises(ValueError, match="wing nodes"):
        uav_structure(replace(UAVDesign(), aileron_span=(2.4, 3.5)))
    with pytest.raises(TypeError, match="UAVDesign"):
        uav_modes("default")
    with pytest.raises(ValueError, match="damping"):
        generic_uav(damping="quadratic")
