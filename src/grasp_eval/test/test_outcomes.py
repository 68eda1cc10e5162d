"""Outcome classes and the settling time of grasp_eval, on runs built to end in each class.

Every class of :data:`outcomes.OUTCOMES` is reached by a real simulated run (plant, sensor
models, filter, supervisor, controller) except ``fault``: the harness has no way to make a
stream go stale, so the fault case drives the supervisor core itself into FAULT after the
lift and classifies it with the plant's flags of a lifted object.
"""

from dataclasses import replace

import pytest

from adaptive_grasp.controller import ControllerConfig
from adaptive_grasp.laws import LawConfig
from adaptive_grasp.supervisor import Inputs, State, Supervisor, SupervisorConfig
from grasp_eval import outcomes, scenarios
from grasp_eval.harness import RunConfig, RunResult, simulate
from gripper_sim.objects import CATALOG, random_objects
from gripper_sim.plant import LiftMode, LiftParams, TransportParams

STEP = 1e-3 + 1e-9  # one 1 kHz step: the plant sums the lift height step by step
BOX1 = CATALOG["box1"]  # translational, F_gt 5.1 N, initial grasp 1.7 N
WEAK = ControllerConfig(law=LawConfig(name="fixed", fixed_force_n=2.0))  # < F_gt
SQUEEZE = ControllerConfig(law=LawConfig(name="fixed"))  # the 25 N hardware-limited grasp


def one(obj=BOX1, **config) -> tuple[dict, RunResult]:
    res = simulate([obj], RunConfig(**config))
    return res.metrics[0], res


def visited(res: RunResult) -> list[str]:
    return [line.split("-> ")[1].split(":")[0] for line in res.transitions[0]]


# ------------------------------------------------------------------ pure classification
def test_ground_truth_failures_override_what_the_supervisor_concluded():
    lifted = dict(crushed=False, lost=False, lifted_off=True, on_base=False)
    for concluded in outcomes.OUTCOMES:
        assert outcomes.classify(concluded, **lifted) == concluded
        assert outcomes.classify(concluded, **{**lifted, "crushed": True}) == "crushed"
        assert outcomes.classify(concluded, **{**lifted, "lost": True}) == "dropped"
        # lifted off and back on its base: it slipped down to the table
        assert outcomes.classify(concluded, **{**lifted, "on_base": True}) == "dropped"
        assert (
            outcomes.classify(concluded, **{**lifted, "lifted_off": False, "on_base": True})
            == "not_lifted"
        )
    # crushed wins over dropped, dropped over not lifted
    assert (
        outcomes.classify(
            "held_adaptively", crushed=True, lost=True, lifted_off=False, on_base=True
        )
        == "crushed"
    )
    assert (
        outcomes.classify("timeout", crushed=False, lost=True, lifted_off=False, on_base=False)
        == "dropped"
    )


def test_the_supervisor_outcome_follows_its_final_state_and_its_path():
    adaptive = [State.CLOSING, State.LIFTING, State.REGRASP, State.HOLD]
    assert outcomes.supervisor_outcome(State.HOLD, adaptive) == "held_adaptively"
    # a hold, a new slip, and the fallbacks: the deepest fallback decides
    path = [*adaptive, State.REGRASP, State.OPEN_LOOP_REGRASP, State.HOLD]
    assert outcomes.supervisor_outcome(State.HOLD, path) == "held_open_loop"
    path += [State.REGRASP, State.OPEN_LOOP_REGRASP, State.HARDWARE_LIMIT_REGRASP]
    assert outcomes.supervisor_outcome(State.HOLD, path) == "held_hardware_limit"
    assert outcomes.fallback_of(path) == "hardware_limit_regrasp"
    assert outcomes.supervisor_outcome(State.TIMEOUT, path) == "timeout"
    assert outcomes.supervisor_outcome(State.FAULT, adaptive) == "fault"
    for working in (
        State.CLOSING,
        State.LIFTING,
        State.REGRASP,
        State.OPEN_LOOP_REGRASP,
        State.HARDWARE_LIMIT_REGRASP,
    ):
        assert outcomes.supervisor_outcome(working, adaptive) == "unfinished"


def test_a_disagreement_is_a_hold_the_ground_truth_contradicts():
    for held in outcomes.HELD:
        assert not outcomes.supervisor_disagrees(held, held)
        for failure in outcomes.GROUND_TRUTH_FAILURES:
            assert outcomes.supervisor_disagrees(held, failure)
    assert not outcomes.supervisor_disagrees("timeout", "dropped")  # no claim of a hold


def test_the_rotational_threshold_is_the_same_surface_speed_at_the_mice():
    assert outcomes.MOTION_THRESHOLD_M_S == 1e-3
    w = outcomes.motion_threshold_rad_s(0.035)
    assert w * 0.0175 == pytest.approx(1e-3)
    # the supervisor starts a regrasp at the same speeds (1 mm/s, about 0.06 rad/s)
    c = SupervisorConfig()
    assert c.slip_detect_m_s == outcomes.MOTION_THRESHOLD_M_S
    assert w == pytest.approx(c.slip_detect_rad_s, rel=0.05)


# ------------------------------------------------------------------ runs ending in each class
def test_held_adaptively():
    m, res = one()
    assert m["outcome"] == m["supervisor_outcome"] == "held_adaptively"
    assert m["fallback"] == "none" and not m["supervisor_disagrees"]
    assert m["final_state"] == "hold" and m["regrasped"] and m["lifted_off"]
    assert "open_loop_regrasp" not in visited(res)


OPEN_LOOP_PATH = ["closing", "lifting", "regrasp", "open_loop_regrasp", "open_loop_check", "hold"]


def test_held_open_loop_on_box1_past_a_small_slip_limit():
    """A 0.5 mm slip limit sends the regrasp to the open-loop close: it closes until the
    slip stops, stops the fingers, finds the force flat: the flatness hold, above the
    minimal force and far below the 25 N hardware force."""
    m, res = one(supervisor=SupervisorConfig(slip_limit_m=5e-4))
    assert visited(res) == OPEN_LOOP_PATH
    assert m["outcome"] == m["supervisor_outcome"] == "held_open_loop"
    assert m["fallback"] == "open_loop_regrasp"
    assert BOX1.f_gt_n < m["f_a"] < 8.0


# Novel objects of seed 0 (indices 62, 85, 22 of random_objects(100, 0)) on a stand (no
# base edge to tip about, as in the thesis' experiments): they leave it at their
# translational force and the switched law turns them past the 0.6 rad angle limit with
# the default settings. (On their own bases they tip while the arm lifts, slowly enough for
# the law to follow: test_plant.py.)
NOVEL = [replace(o, base_half_length_m=None) for o in random_objects(100, 0)]


@pytest.mark.parametrize("index,stiffness", [(62, 7837.0), (85, 1608.0)])
def test_held_open_loop_with_the_default_settings_rigid_and_compliant(index, stiffness):
    obj = NOVEL[index]
    assert obj.stiffness_n_per_m == pytest.approx(stiffness, abs=1.0)
    m, res = one(obj, duration_s=10.0)
    assert visited(res) == OPEN_LOOP_PATH
    assert m["outcome"] == m["supervisor_outcome"] == "held_open_loop"
    # held (the ground truth agrees), at least the static minimum of its final pose and
    # below the 25 N squeeze
    assert m["f_gt_final"] / obj.static_ratio <= m["f_a"] < 24.0
    assert not m["crushed"] and not m["supervisor_disagrees"]


@pytest.mark.parametrize("index", [62, 85])
def test_on_its_own_base_the_object_tips_and_only_a_law_that_follows_it_lifts_it(index):
    """The same objects on their own bases: carried but not held against rotation, they tip
    about the base edge while the arm lifts, at the arm's rate. The relaxing law follows
    the rotation and lifts them, within 2 % of the final pose's minimum; the switched
    law's estimate grows with the angle turned (3.16), so they stay tipped on their edge,
    never lifted off, and the supervisor, seeing the rotation stop, declares a hold."""
    obj = random_objects(100, 0)[index]
    assert obj.base_edge_m is not None and obj.f_rotational_n > 15.0
    relax = ControllerConfig(law=LawConfig(name="relax"))
    m, res = one(obj, controller=relax, duration_s=10.0)
    assert m["outcome"] == m["supervisor_outcome"] == "held_adaptively" and m["lifted_off"]
    assert abs(m["pct_f_dev_final"]) < 2.0 and m["slip_angle_rad"] < 0.6
    assert "open_loop_regrasp" not in visited(res)
    m, res = one(obj, duration_s=10.0)
    assert m["outcome"] == "not_lifted" and not m["lifted_off"] and m["on_base"]
    assert m["supervisor_outcome"] == "held_adaptively" and m["supervisor_disagrees"]
    assert 0.2 < m["slip_angle_rad"] < 0.6


def test_held_hardware_limit_when_the_open_loop_regrasp_fails():
    """An object needing 23 N: the open loop reaches the 25 N hardware force before the
    slip stops, and the hardware-limited squeeze holds it."""
    obj = NOVEL[22]
    assert 22.0 < obj.f_gt_n < 25.0
    m, res = one(obj, duration_s=10.0)
    assert visited(res)[-3:] == ["open_loop_regrasp", "hardware_limit_regrasp", "hold"]
    assert m["outcome"] == m["supervisor_outcome"] == "held_hardware_limit"
    assert m["fallback"] == "hardware_limit_regrasp"


def test_too_weak_a_fixed_force_never_lifts_the_object_and_the_supervisor_sees_it():
    """2 N cannot carry box1 (F_gt 5.1 N): the fingers slide along it for the whole lift,
    the mice see the lift speed all along, and the supervisor concludes not lifted."""
    m, res = one(controller=WEAK, duration_s=12.0)
    assert m["final_state"] == "not_lifted" and m["supervisor_outcome"] == "not_lifted"
    assert m["outcome"] == "not_lifted" and not m["lifted_off"]
    assert not m["supervisor_disagrees"]
    assert "slid along a standing object" in res.transitions[0][-1]


def test_too_weak_a_fixed_force_drops_the_object_when_the_base_goes():
    m, res = one(controller=WEAK, lift=LiftParams(mode=LiftMode.REMOVE_BASE), duration_s=5.0)
    assert m["outcome"] == "dropped"
    assert m["slip_distance_m"] > 0.04  # out of the 40 mm pads
    assert m["supervisor_outcome"] == "dropped" and not m["supervisor_disagrees"]
    assert "beyond the 40 mm pads" in res.transitions[0][-1]


def test_a_grip_too_weak_for_the_transport_drops_the_object_and_the_supervisor_sees_it():
    """5.3 N holds box1 (5.1 N) at rest but not at 1.5 g: it slips out in the transport."""
    weak = ControllerConfig(law=LawConfig(name="fixed", fixed_force_n=5.3))
    m, _ = one(controller=weak, transport=TransportParams())
    assert m["transport_started"] and m["dropped_in_transport"]
    assert m["outcome"] == m["supervisor_outcome"] == "dropped"
    assert m["transport_slip_mm"] > 40.0


def test_a_firm_fixed_grip_keeps_the_object_in_the_transport():
    """7 N (1.4 F_gt): it slips 9 mm at the transport's peaks and holds."""
    firm = ControllerConfig(law=LawConfig(name="fixed", fixed_force_n=7.0))
    m, _ = one(controller=firm, transport=TransportParams())
    assert m["transport_done"] and not m["dropped_in_transport"]
    assert m["outcome"] == "held_adaptively"
    assert 1.0 < m["transport_slip_mm"] < 20.0


def test_dropped_back_on_its_base_during_the_lift():
    """The supervisor core: lifted 10 mm without slip, then the object slips back down."""
    sup = Supervisor(n=None)
    sup.start()
    t = 0.0
    while sup.state is State.CLOSING:
        sup.update(t, Inputs(force=2.0, f_d=2.0, v=2e-4, w=0.0))
        t += 0.01
    lift_t = t
    while t < lift_t + 2.0:
        sup.update(t, Inputs(force=2.0, f_d=2.0, v=0.0, w=0.0))
        t += 0.01
    while sup.state is not State.DROPPED and t < lift_t + 3.0:
        d = 0.05 * (t - lift_t - 2.0)
        sup.update(t, Inputs(force=2.0, f_d=3.0, v=0.05, w=0.0, slip_distance=d))
        t += 0.01
    assert sup.state is State.DROPPED
    concluded = outcomes.supervisor_outcome(sup.state, [tr.target for tr in sup.history])
    assert concluded == "dropped"


def test_the_hardware_limited_squeeze_crushes_a_fragile_object():
    fragile = replace(BOX1, crush_force_n=8.0)
    m, _ = one(fragile, controller=SQUEEZE, duration_s=8.0)
    assert m["peak_force_n"] > 8.0
    assert m["outcome"] == "crushed" and m["supervisor_outcome"] == "held_adaptively"
    assert m["supervisor_disagrees"]


def test_timeout():
    m, _ = one(supervisor=SupervisorConfig(timeout_s=0.3), duration_s=4.0)
    assert m["final_state"] == "timeout"
    assert m["outcome"] == m["supervisor_outcome"] == "timeout"
    assert not m["supervisor_disagrees"]


def test_unfinished_when_the_run_ends_during_the_regrasp():
    m, _ = one(duration_s=1.5)
    assert m["final_state"] == "regrasp"
    assert m["outcome"] == m["supervisor_outcome"] == "unfinished"


def test_fault_after_the_lift():
    """The supervisor core in FAULT (the force stream goes stale during the regrasp), then
    classified with the plant flags of an object in the fingers off its base."""
    sup = Supervisor(n=None)
    sup.start()
    t = 0.0
    while sup.state is not State.REGRASP:
        lifted = sup.state is not State.CLOSING
        sup.update(t, Inputs(force=2.0, f_d=2.0, v=5e-3 if lifted else 2e-4, w=0.0))
        t += 0.01
    sup.update(t, Inputs(force=2.0, f_d=3.0, v=5e-3, w=0.0, force_age=0.5))
    assert sup.state is State.FAULT
    concluded = outcomes.supervisor_outcome(sup.state, [tr.target for tr in sup.history])
    assert concluded == "fault"
    assert (
        outcomes.classify(concluded, crushed=False, lost=False, lifted_off=True, on_base=False)
        == "fault"
    )


# ------------------------------------------------------------------ settling
def test_settling_runs_over_a_known_motion():
    """The weak grip slides along box1 at exactly the lift speed (5 mm/s) from the lift
    request until the arm has risen 20 mm: the true motion lasts 4 s (to a step)."""
    m, res = one(controller=WEAK, duration_s=12.0)
    lift_t = float(res.transitions[0][1].split(" s")[0])  # closing -> lifting
    assert m["motion_start_s"] == pytest.approx(lift_t, abs=1e-9)
    assert m["motion_end_s"] == pytest.approx(lift_t + 4.0, abs=STEP)
    assert m["settling_s"] == pytest.approx(4.0, abs=STEP)
    # the supervisor concludes "not lifted", never holds: no settling of its own
    assert m["final_state"] == "not_lifted"
    assert m["settling_supervisor_s"] != m["settling_supervisor_s"]


@pytest.mark.parametrize("speed,moves", [(0.9e-3, False), (1.1e-3, True)])
def test_the_motion_threshold_is_one_millimetre_per_second(speed, moves):
    """The fingers slide along the box at the lift speed for 2.2 mm: at 0.9 mm/s that is no
    motion, at 1.1 mm/s it is 2.2 mm / 1.1 mm/s = 2 s of it (to a step)."""
    m, _ = one(controller=WEAK, lift=LiftParams(speed_m_s=speed, height_m=2.2e-3), duration_s=6.0)
    if moves:
        assert m["settling_s"] == pytest.approx(2.0, abs=STEP)
    else:
        assert m["settling_s"] != m["settling_s"] and m["motion_end_s"] != m["motion_end_s"]


def test_settling_is_unknown_while_the_object_still_moves():
    m, _ = one(controller=WEAK, duration_s=3.0)
    assert m["outcome"] == "not_lifted"
    assert m["motion_end_s"] == pytest.approx(3.0) and m["settling_s"] != m["settling_s"]


def test_settling_ends_at_the_last_recorded_true_motion_of_an_adaptive_grasp():
    """Against the recorded true v and w (sample j holds the state at j dt): the last
    sample above 1 mm/s (or 1 mm/s at the mice by rotation) is the end of the settling."""
    import numpy as np

    for name in ("box1", "box2"):
        res = simulate([CATALOG[name]], scenarios.ch3_config(), record=[0])
        m, s = res.metrics[0], res.series
        speed = np.maximum(s.true_v[:, 0], s.true_w[:, 0] * 0.0175)
        moving = np.flatnonzero(speed > 1e-3)
        assert m["motion_end_s"] == pytest.approx(s.t[moving[-1]], abs=1e-9)
        assert m["motion_start_s"] == pytest.approx(s.t[moving[0]] - 1e-3, abs=1e-9)
        assert m["outcome"] == "held_adaptively"
        # the supervisor holds only after the motion has stopped and its settle_s passed
        assert m["hold_s"] >= m["motion_end_s"] + SupervisorConfig().settle_s


# ------------------------------------------------------------------ summary
def test_the_summary_counts_every_class_and_keeps_statistics_to_adaptive_holds():
    objects = [BOX1, replace(BOX1, name="fragile", crush_force_n=8.0)]
    res = simulate(objects, RunConfig(controller=SQUEEZE, duration_s=8.0))
    s = scenarios.summarise(res)
    assert s["outcomes"] == {
        o: (1 if o in ("held_adaptively", "crushed") else 0) for o in outcomes.OUTCOMES
    }
    assert s["supervisor_outcomes"]["held_adaptively"] == 2
    assert s["supervisor_disagrees"] == 1
    assert s["held_adaptively_pct"] == 50.0 and s["crushed_pct"] == 50.0
    assert s["fallback_pct"] == s["held_open_loop_pct"] + s["held_hardware_limit_pct"] == 0.0
    for key in (
        "pct_f_dev_final",
        "abs_pct_f_dev_final",
        "pct_f_dev",
        "abs_pct_f_dev",
        "settling_s",
        "settling_supervisor_s",
        "slip_distance_m",
    ):
        assert s[key]["count"] == 1, key  # the crushed object is left out
    box = res.metrics[0]
    assert s["abs_pct_f_dev_final"]["median"] == pytest.approx(abs(box["pct_f_dev_final"]))
    assert s["settling_s"]["median"] == pytest.approx(box["settling_s"])
