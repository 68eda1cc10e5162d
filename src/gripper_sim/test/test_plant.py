"""Plant (3.4), (3.5), (3.7): Coulomb stick/slip, lift, limits; the object catalog."""

import math
from dataclasses import replace

import numpy as np
import pytest

from gripper_sim.objects import (
    CATALOG,
    CH2_SIM,
    CHAPTER2,
    CHAPTER3,
    NOVEL_RANGES,
    G,
    GraspObject,
    get_object,
    random_objects,
)
from gripper_sim.plant import GripperParams, GripperPlant, LiftMode, LiftParams

REMOVE = LiftParams(mode=LiftMode.REMOVE_BASE)


def test_catalog_f_gt_equals_the_thesis():
    published = {
        "box1": 5.10,
        "sand_bottle_284": 4.20,
        "box2": 3.30,
        "box3": 5.40,
        "sand_bottle_113": 6.80,
        "water_bottle_113": 8.00,
        "water_bottle_cyl": 4.10,
        "box3_rolled30": 4.0,
        "half_bottle": 1.8,
        "full_bottle": 3.1,
    }
    assert set(CHAPTER3) | set(CHAPTER2) == set(published)
    for name, f_gt in published.items():
        assert get_object(name).f_gt_n == pytest.approx(f_gt, abs=1e-9), name


def test_catalog_masses_and_motion_follow_the_thesis():
    masses = {
        "box1": 0.340,
        "sand_bottle_284": 0.284,
        "box2": 0.068,
        "box3": 0.113,
        "sand_bottle_113": 0.113,
        "water_bottle_113": 0.113,
        "water_bottle_cyl": 0.275,
        "box3_rolled30": 0.113,
    }
    for name, m in masses.items():
        assert CATALOG[name].mass_kg == m
    for name in ("box1", "sand_bottle_284", "water_bottle_cyl", *CHAPTER2):
        o = CATALOG[name]
        assert o.f_translational_n > o.f_rotational_n, name
    for name in ("box2", "box3", "sand_bottle_113", "water_bottle_113", "box3_rolled30"):
        o = CATALOG[name]
        assert o.f_rotational_n > o.f_translational_n, name
    assert CATALOG["box3_rolled30"].roll_rad == pytest.approx(math.radians(30))
    # Chapter-2 bottles: mu = 1.5 of table 2.1.
    assert CATALOG["full_bottle"].mu == pytest.approx(1.5)


def test_unknown_object_lists_the_names():
    with pytest.raises(KeyError, match="box1"):
        get_object("teapot")


def test_bad_object_parameters_are_rejected():
    with pytest.raises(ValueError, match="mass_kg"):
        GraspObject(
            "x",
            mass_kg=-1,
            mu=1,
            beta_m=0.01,
            com_offset_m=0,
            inertia_kgm2=1e-4,
            stiffness_n_per_m=1e3,
            crush_force_n=10,
        )
    with pytest.raises(ValueError, match="roll"):
        GraspObject(
            "x",
            mass_kg=1,
            mu=1,
            beta_m=0.01,
            com_offset_m=0,
            inertia_kgm2=1e-4,
            stiffness_n_per_m=1e3,
            crush_force_n=10,
            roll_rad=2.0,
        )


def test_random_objects_are_reproducible_and_within_ranges():
    a, b = random_objects(50, seed=3), random_objects(50, seed=3)
    assert a == b
    assert random_objects(50, seed=4) != a
    for o in a:
        assert NOVEL_RANGES["mass_kg"][0] <= o.mass_kg <= NOVEL_RANGES["mass_kg"][1]
        assert NOVEL_RANGES["mu"][0] <= o.mu <= NOVEL_RANGES["mu"][1]
        assert o.f_gt_n <= 25.0
        assert o.crush_force_n >= max(15.0, 4.0 * o.f_gt_n) - 1e-9


def _held(obj, force, steps=300):
    p = GripperPlant([obj], lift=REMOVE)
    p.set_contact_force(force)
    p.start_lift()
    for _ in range(steps):
        out = p.step(0.0)
    return p, out


def test_static_friction_holds_at_the_minimal_force_and_slips_below():
    box1 = CATALOG["box1"]
    p, out = _held(box1, box1.f_gt_n * 1.001)
    assert out.v[0] == 0.0 and p.state.slip[0] == 0.0
    p, out = _held(box1, box1.f_gt_n * 0.9, steps=10)
    assert out.v[0] > 0


def test_translational_slip_follows_3_4():
    box1 = CATALOG["box1"]
    f = 2.0
    p, out = _held(box1, f, steps=20)
    expected = (G - box1.mu * f / box1.mass_kg) * 20 * p.dt
    assert out.v[0] == pytest.approx(expected, rel=1e-9)


def test_rotational_slip_follows_3_5_and_stops_when_the_torque_is_carried():
    box3 = CATALOG["box3"]
    f = 3.0
    p, out = _held(box3, f, steps=1)
    alpha = (box3.mass_kg * G * box3.com_offset_m - box3.beta_m * f) / box3.inertia_kgm2
    assert out.w[0] == pytest.approx(alpha * p.dt, rel=1e-9)
    assert out.v[0] == 0.0  # translation carried: mu F > m g
    # Mouse 2 (COM side) sees more motion than mouse 1: w > 0 means v2 > v1.
    for _ in range(20):
        out = p.step(0.0)
    assert out.surface[0, 1] > out.surface[0, 0]
    _, out2 = _held(box3, box3.f_gt_n * 1.001)
    assert out2.w[0] == 0.0


def test_slip_velocity_is_never_negative():
    objs = [CATALOG[n] for n in CHAPTER3]
    p = GripperPlant(objs, lift=REMOVE)
    p.set_contact_force(np.array([o.f_gt_n * 0.8 for o in objs]))
    p.start_lift()
    rng = np.random.default_rng(0)
    for _ in range(500):
        out = p.step(rng.uniform(-0.05, 0.05, len(objs)))
        assert (out.v >= 0).all() and (out.w >= 0).all()


def test_force_rate_is_stiffness_times_closing_speed_3_7():
    box1 = CATALOG["box1"]
    p = GripperPlant([box1], GripperParams(actuator_tau_s=1e-6))
    p.set_contact_force(1.0)
    f0 = p.force()[0]
    for _ in range(100):
        p.step(0.002)
    assert p.force()[0] - f0 == pytest.approx(p.kappa[0] * 0.002 * 0.1, rel=1e-3)


def test_arm_lift_slides_until_friction_carries_the_object():
    box1 = CATALOG["box1"]
    lift = LiftParams(mode=LiftMode.ARM, speed_m_s=0.005, height_m=0.01)
    p = GripperPlant([box1], lift=lift)
    p.set_contact_force(2.0)  # below F_gt = 5.1 N
    p.start_lift()
    for _ in range(100):
        out = p.step(0.0)
    assert out.v[0] == pytest.approx(0.005) and out.on_base[0]
    p.set_contact_force(6.0)  # now friction carries it
    for _ in range(500):
        out = p.step(0.0)
    assert not out.on_base[0] and out.v[0] == 0.0
    assert out.object_height[0] == pytest.approx(0.005 * 0.5, abs=1e-4)


def _on_base(obj, half_length, force):
    """box3 on a base of ``half_length`` (None: a stand), squeezed at ``force``, lift started."""
    lift = LiftParams(mode=LiftMode.ARM, speed_m_s=0.005, height_m=0.01)
    p = GripperPlant([replace(obj, base_half_length_m=half_length)], lift=lift)
    p.set_contact_force(force)
    p.start_lift()
    return p


def test_an_object_carried_but_not_held_against_rotation_tips_about_its_base_edge():
    """The pads carry box3's weight (mu F > m g) but not its torque: it stays on its base
    edge and turns at lift_speed / (b cos theta), with no translational slip."""
    box3 = CATALOG["box3"]
    force = 0.5 * (box3.f_translational_n + box3.f_rotational_n)
    p = _on_base(box3, 0.04, force)
    edge = box3.com_offset_m + 0.04
    for _ in range(400):
        out = p.step(0.0)
    theta = p.state.theta[0]
    assert out.on_base[0] and not p.state.lifted_off[0] and out.v[0] == 0.0
    assert out.w[0] == pytest.approx(0.005 / (edge * math.cos(theta)), rel=1e-3)
    # the edge stays on the base: the fingers rose by b sin(theta)
    assert edge * math.sin(theta) == pytest.approx(p.state.lift_height[0], rel=0.01)
    # once the pads carry the torque it leaves the base and stops turning
    p.set_contact_force(box3.f_gt_n * 1.05)
    for _ in range(300):
        out = p.step(0.0)
    assert not out.on_base[0] and p.state.lifted_off[0] and out.w[0] == 0.0
    # on a stand (no base edge) the same grip leaves at once and then turns freely (3.5)
    p = _on_base(box3, None, force)
    out = p.step(0.0)
    alpha = (box3.mass_kg * G * box3.com_offset_m - box3.beta_m * force) / box3.inertia_kgm2
    assert not out.on_base[0] and out.w[0] == pytest.approx(alpha * p.dt, rel=0.01)


def test_a_grip_that_holds_the_torque_lifts_the_object_level():
    box3 = CATALOG["box3"]
    p = _on_base(box3, 0.04, box3.f_gt_n * 1.05)
    for _ in range(100):
        out = p.step(0.0)
    assert not out.on_base[0] and p.state.theta[0] == 0.0


def test_novel_objects_rest_on_bases_drawn_from_their_own_stream():
    from gripper_sim.objects import BASE_HALF_LENGTH_RANGE

    a, b = random_objects(50, 3), random_objects(60, 3)
    assert [o.base_half_length_m for o in a] == [o.base_half_length_m for o in b[:50]]
    lo, hi = BASE_HALF_LENGTH_RANGE
    assert all(lo <= o.base_half_length_m <= hi for o in a)
    assert all(o.base_edge_m > o.com_offset_m for o in a)
    assert all(o.base_half_length_m is None for o in CATALOG.values())
    with pytest.raises(ValueError, match="base_half_length_m"):
        replace(CATALOG["box1"], base_half_length_m=-0.01)


def test_object_that_slips_back_lands_on_its_base():
    box1 = CATALOG["box1"]
    p = GripperPlant([box1], lift=LiftParams(speed_m_s=0.01, height_m=0.005))
    p.set_contact_force(5.2)
    p.start_lift()
    for _ in range(1000):
        p.step(0.0)
    assert not p.state.on_base[0]
    p.set_contact_force(4.0)  # weaker grip: it slides down to the base
    for _ in range(2000):
        out = p.step(0.0)
    assert out.on_base[0] and p.state.lifted_off[0]


def test_travel_and_speed_limits():
    p = GripperPlant([CATALOG["box1"]], GripperParams(max_speed_m_s=0.02, travel_m=0.07))
    for _ in range(2000):
        out = p.step(-1.0)  # open beyond the limits
    assert out.gap[0] == pytest.approx(0.07)
    assert abs(out.finger_velocity[0]) <= 0.02 + 1e-12
    out = p.step(float("nan"))
    assert np.isfinite(out.gap).all()


def test_crush_is_latched_and_deformation_is_force_over_stiffness():
    box3 = CATALOG["box3"]
    p = GripperPlant([box3])
    p.set_contact_force(box3.crush_force_n + 1)
    out = p.step(0.0)
    assert p.state.crushed[0]
    assert out.deformation[0] == pytest.approx(out.force[0] / box3.stiffness_n_per_m)


def test_chapter2_simulation_object():
    assert CH2_SIM.mass_kg * 9.8 / CH2_SIM.mu == pytest.approx(3.2667, abs=1e-3)


def test_bad_plant_parameters():
    with pytest.raises(ValueError, match="dt"):
        GripperPlant([CATALOG["box1"]], dt=0.5)
    with pytest.raises(ValueError, match="lift speed"):
        LiftParams(speed_m_s=0.0)
    with pytest.raises(ValueError, match="max_speed_m_s"):
        GripperParams(max_speed_m_s=-1)


def test_a_second_arm_lift_rises_again_from_where_the_fingers_are():
    box1 = CATALOG["box1"]
    lift = LiftParams(mode=LiftMode.ARM, speed_m_s=0.01, height_m=0.005)
    p = GripperPlant([box1], lift=lift)
    p.set_contact_force(6.0)  # friction carries it
    p.start_lift()
    for _ in range(1000):
        out = p.step(0.0)
    assert not p.state.lifting[0] and out.object_height[0] == pytest.approx(0.005, abs=2e-4)
    p.set_contact_force(0.0)  # released: it falls back onto its base
    for _ in range(1000):
        out = p.step(0.0)
    assert out.on_base[0] and out.object_height[0] == 0.0
    p.set_contact_force(6.0)  # grasped again, no reset
    p.start_lift()
    for _ in range(1000):
        out = p.step(0.0)
    assert p.state.lift_height[0] == pytest.approx(0.010)
    assert not out.on_base[0] and out.object_height[0] == pytest.approx(0.005, abs=2e-4)


def test_a_lift_requested_while_one_is_under_way_ends_a_full_height_above():
    lift = LiftParams(mode=LiftMode.ARM, speed_m_s=0.01, height_m=0.005)
    p = GripperPlant([CATALOG["box1"]], lift=lift)
    p.start_lift()
    for _ in range(300):
        p.step(0.0)
    assert p.state.lifting[0] and p.state.lift_height[0] == pytest.approx(0.003)
    p.start_lift()  # a new grasp's lift before the first one ended
    for _ in range(1000):
        p.step(0.0)
    assert not p.state.lifting[0] and p.state.lift_height[0] == pytest.approx(0.008)
