"""Supervisor flowchart (figures 2.4, 3.16) driven by samples and time."""

import math

import numpy as np
import pytest

from adaptive_grasp.supervisor import Inputs, Mode, State, Supervisor, SupervisorConfig

DT = 0.01


def run(sup, t0, t1, **inputs):
    t = t0
    out = None
    while t < t1 - 1e-12:
        out = sup.update(t, Inputs(**{"force": 0.0, "f_d": 0.0, "v": 0.0, "w": 0.0, **inputs}))
        t += DT
    return t, out


def to_regrasp():
    sup = Supervisor()
    assert sup.start() == (True, "grasp started")
    t, _ = run(sup, 0.0, 0.05)
    assert sup.state is State.CLOSING and sup.mode is Mode.CLOSE
    t, _ = run(sup, t, t + 0.05, force=1.0, v=2e-4)  # the mice see the surface
    assert sup.state is State.CLOSING  # the FSR does not read 1.5 N yet
    lifts = []
    while sup.state is State.CLOSING:
        out = sup.update(t, Inputs(force=1.7, f_d=1.7, v=0.0, w=0.0))
        lifts.append(bool(out.request_lift[0]))
        t += DT
    assert sup.state is State.LIFTING and lifts[-1] and sum(lifts) == 1
    t, _ = run(sup, t, t + 0.1, force=1.7, f_d=1.7, v=5e-3)
    assert sup.state is State.REGRASP and sup.mode is Mode.ADAPTIVE
    return sup, t


def test_one_click_grasp_to_hold():
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 0.3, force=4.0, f_d=4.0, v=0.0)
    assert sup.state is State.REGRASP  # not settled for settle_s yet
    t, _ = run(sup, t, t + 1.0, force=4.0, f_d=4.02, v=0.0)
    assert sup.state is State.HOLD and sup.mode is Mode.HOLD_FORCE
    assert sup.hold_t[0] > sup.slip_onset_t[0]
    names = [(tr.source, tr.target) for tr in sup.history]
    assert names == [
        (State.IDLE, State.CLOSING),
        (State.CLOSING, State.LIFTING),
        (State.LIFTING, State.REGRASP),
        (State.REGRASP, State.HOLD),
    ]


def test_large_force_error_keeps_the_regrasp_going():
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 2.0, force=3.0, f_d=4.0, v=0.0)
    assert sup.state is State.REGRASP


def test_timeout_ten_seconds_after_the_lift():
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 11.0, force=3.0, f_d=4.0, v=2e-3)
    assert sup.state is State.TIMEOUT
    assert "user intervention" in sup.history[-1].reason


def test_no_contact_times_out_the_closing_after_timeout_s():
    """Nothing between the fingers (no force, no surface motion): CLOSING does not wait for
    ever; after contact_timeout_s it is TIMEOUT (the force held, 0 N here), and the reason
    says so."""
    sup = Supervisor()
    assert sup.start()[0]
    t, _ = run(sup, 0.0, 9.9)
    assert sup.state is State.CLOSING
    t, _ = run(sup, t, t + 0.2)
    assert sup.state is State.TIMEOUT and sup.mode is Mode.HOLD_FORCE
    assert sup.history[-1].source is State.CLOSING
    assert sup.history[-1].reason.startswith("no contact 10 s after the closing began")
    assert sup.release()[0]


def test_slip_limit_falls_back_to_open_loop_then_hardware_limit():
    """The angle limit, twice: the second time counted from the open loop's start."""
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 0.5, force=3.0, f_d=4.0, w=0.1, slip_angle=0.7)
    assert sup.state is State.OPEN_LOOP_REGRASP and sup.mode is Mode.CLOSE_SLOW
    t, _ = run(sup, t, t + 0.3, force=5.0, f_d=5.0, w=0.1, slip_angle=1.2)
    assert sup.state is State.OPEN_LOOP_REGRASP  # 0.5 rad since the open loop began
    t, _ = run(sup, t, t + 0.3, force=5.0, f_d=5.0, w=0.1, slip_angle=1.4)
    assert sup.state is State.HARDWARE_LIMIT_REGRASP and sup.mode is Mode.HARDWARE_LIMIT
    assert sup.history[-1].reason == "slip limit exceeded in the open-loop regrasp"


def test_open_loop_regrasp_ends_in_hold_when_the_force_is_flat():
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 0.1, force=3.0, f_d=4.0, v=2e-3, slip_distance=0.02 + 1e-3)
    assert sup.state is State.OPEN_LOOP_REGRASP
    t, _ = run(sup, t, t + 1.5, force=6.0, f_d=6.0, v=0.0, slip_distance=0.021)
    assert sup.state is State.HOLD
    assert [tr.target for tr in sup.history[-3:]] == [
        State.OPEN_LOOP_REGRASP,
        State.OPEN_LOOP_CHECK,
        State.HOLD,
    ]
    assert sup.history[-1].reason == "force flat and slip stopped with the fingers stopped"


def test_open_loop_regrasp_closes_in_steps_until_slip_stops_and_the_force_is_flat():
    """Close while it slips (CLOSE_SLOW), stop the fingers once the slip stops (STOP) and
    check: slip again -> another step; a force still rising -> another step after
    open_loop_check_s; slip stopped and the averaged force flat -> HOLD."""
    c = SupervisorConfig()
    sup, t = to_regrasp()
    t, _ = run(sup, t, t + 0.1, force=3.0, f_d=4.0, v=2e-3, slip_distance=0.021)
    assert sup.state is State.OPEN_LOOP_REGRASP
    # still slipping: the fingers keep closing past the shortest step
    t, _ = run(sup, t, t + 0.3, force=3.5, f_d=4.0, v=2e-3, slip_distance=0.022)
    assert sup.state is State.OPEN_LOOP_REGRASP and sup.mode is Mode.CLOSE_SLOW
    t, _ = run(sup, t, t + 0.05, force=4.0, f_d=4.0, v=0.0, slip_distance=0.022)
    assert sup.state is State.OPEN_LOOP_CHECK and sup.mode is Mode.STOP
    # slip again: another closing step
    t, _ = run(sup, t, t + 0.05, force=4.0, f_d=4.0, v=2e-3, slip_distance=0.023)
    assert sup.state is State.OPEN_LOOP_REGRASP
    t, _ = run(sup, t, t + 0.2, force=4.5, f_d=4.5, v=0.0, slip_distance=0.023)
    assert sup.state is State.OPEN_LOOP_CHECK
    # a force that keeps rising (creep of a soft object) is not flat: no hold
    t0 = t
    while sup.state is State.OPEN_LOOP_CHECK and t < t0 + 3.0:
        f = 4.5 + 2.0 * (t - t0)  # 2 N/s, four times flat_rate_n_s
        sup.update(t, Inputs(force=f, f_d=f, v=0.0, w=0.0, slip_distance=0.023))
        t += DT
    assert sup.state is State.OPEN_LOOP_REGRASP
    checked = sup.history[-1].t - sup.history[-2].t
    assert checked == pytest.approx(c.open_loop_check_s, abs=2 * DT)
    assert sup.history[-1].reason == ("force not flat or slip not stopped: closing another step")
    t, _ = run(sup, t, t + 0.15, force=8.0, f_d=8.0, v=0.0, slip_distance=0.023)
    assert sup.state is State.OPEN_LOOP_CHECK
    t, _ = run(sup, t, t + 1.5, force=8.0, f_d=8.0, v=0.0, slip_distance=0.023)
    assert sup.state is State.HOLD and sup.mode is Mode.HOLD_FORCE
    # the limits count from the open loop's start across its steps: 20 mm after 21 mm
    sup2, t = to_regrasp()
    t, _ = run(sup2, t, t + 0.1, force=3.0, f_d=4.0, v=2e-3, slip_distance=0.021)
    for d in (0.03, 0.035):  # steps at 30 mm, and 35 mm: 14 mm since the open loop began
        t, _ = run(sup2, t, t + 0.2, force=4.0, f_d=4.0, v=2e-3, slip_distance=d)
        t, _ = run(sup2, t, t + 0.05, force=4.0, f_d=4.0, v=0.0, slip_distance=d)
        assert sup2.state is State.OPEN_LOOP_CHECK


def test_not_lifted_when_the_surface_moves_at_the_lift_speed_for_the_whole_lift():
    c = SupervisorConfig()
    sup, t = to_regrasp()  # slipping at 5 mm/s, the lift speed, since the lift began
    lift_t = sup.lift_t[0]
    while sup.state is State.REGRASP and t < lift_t + 6.0:
        d = c.lift_speed_m_s * (t - lift_t)
        sup.update(t, Inputs(force=2.0, f_d=3.0, v=5.2e-3, w=0.0, slip_distance=d))
        t += DT
    assert sup.state is State.NOT_LIFTED and sup.mode is Mode.STOP
    assert t - lift_t == pytest.approx(c.lift_duration_s, abs=2 * DT)
    reason = sup.history[-1].reason
    assert reason.startswith("not lifted: the surface moved at the lift speed (5 mm/s)")
    assert "slid along a standing object" in reason
    t, _ = run(sup, t, t + 1.0, force=2.0, f_d=3.0, v=5e-3)
    assert sup.state is State.NOT_LIFTED  # waits for the release
    assert sup.release() == (True, "releasing")
    t, _ = run(sup, t, t + 1.0)
    assert sup.state is State.IDLE


def test_a_slip_that_stops_during_the_lift_is_no_not_lifted():
    """At the lift speed for 3 s of the 4 s lift, then carried: 75 % < not_lifted_frac."""
    sup, t = to_regrasp()
    lift_t = sup.lift_t[0]
    while t < lift_t + 3.0:
        sup.update(t, Inputs(force=2.0, f_d=3.0, v=5e-3, w=0.0, slip_distance=5e-3 * (t - lift_t)))
        t += DT
    t, _ = run(sup, t, t + 3.0, force=5.0, f_d=5.0, slip_distance=0.015)
    assert sup.state is State.HOLD


def test_dropped_when_the_object_slips_back_onto_its_base():
    """Lifted without slip for 2 s (10 mm up), then it slips 9 mm: back within 2 mm of
    where it stood."""
    sup, t = to_regrasp()
    lift_t = sup.lift_t[0]
    t, _ = run(sup, t, lift_t + 2.0, force=4.0, f_d=5.0, v=0.0, slip_distance=0.0)
    assert sup.state is State.REGRASP  # the force error keeps it from settling
    t, _ = run(sup, t, t + 0.1, force=4.0, f_d=5.0, v=0.05, slip_distance=0.005)
    assert sup.state is State.REGRASP  # 5.5 mm above the base
    t, _ = run(sup, t, t + 0.1, force=4.0, f_d=5.0, v=0.05, slip_distance=0.009)
    assert sup.state is State.DROPPED and sup.mode is Mode.STOP
    assert sup.history[-1].reason.startswith("dropped: slipped 9.0 mm since the lift")
    assert "back on its base" in sup.history[-1].reason


def test_dropped_when_the_object_slips_out_of_the_pads():
    """Base removed (lift_speed_m_s 0: no arm motion, no not-lifted or back-on-base
    test): slip beyond the 40 mm pads since the lift is a drop."""
    c = SupervisorConfig(lift_speed_m_s=0.0, slip_limit_m=0.05)
    sup = Supervisor(c)
    sup.start()
    t, _ = run(sup, 0.0, 0.1, force=1.0, v=2e-4)
    t, _ = run(sup, t, t + 0.1, force=1.7, f_d=1.7)
    assert sup.state is State.LIFTING
    t, _ = run(sup, t, t + 0.2, force=2.0, f_d=3.0, v=0.1, slip_distance=0.03)
    assert sup.state is State.REGRASP
    t, _ = run(sup, t, t + 6.0, force=2.0, f_d=3.0, v=5e-3, slip_distance=0.035)
    assert sup.state is State.REGRASP  # no not-lifted test without an arm lift
    t, _ = run(sup, t, t + 0.1, force=2.0, f_d=3.0, v=0.1, slip_distance=0.041)
    assert sup.state is State.DROPPED
    assert sup.history[-1].reason == (
        "dropped: slipped 41.0 mm since the lift, beyond the 40 mm pads"
    )


def test_stale_slip_stream_faults_within_200_ms():
    sup, t = to_regrasp()
    start = t
    age = 0.0
    while sup.state is State.REGRASP:
        sup.update(t, Inputs(force=3.0, f_d=4.0, v=2e-3, w=0.0, slip_age=age))
        t += DT
        age += DT
    assert sup.state is State.FAULT and sup.mode is Mode.STOP
    assert t - start <= 0.2
    assert "slip stream stale" in sup.history[-1].reason


def _lose_the_controller(sup, t, **inputs):
    """Step with no controller output from ``t`` on (killed or stopped: its stream's age
    grows) while the slip samples keep arriving; the time it took to reach FAULT."""
    start, age = t, 0.0
    while sup.state is not State.FAULT and t - start < 1.0:
        sup.update(
            t,
            Inputs(
                **{"force": 3.0, "f_d": 4.0, "v": 0.0, "w": 0.0, **inputs, "controller_age": age}
            ),
        )
        t += DT
        age += DT
    return t - start


def test_lost_controller_faults_the_regrasp_within_200_ms_naming_it():
    sup, t = to_regrasp()
    reaction = _lose_the_controller(sup, t, v=2e-3)
    assert sup.state is State.FAULT and sup.mode is Mode.STOP
    assert reaction <= 0.2, reaction
    tr = sup.history[-1]
    assert (tr.source, tr.target) == (State.REGRASP, State.FAULT)
    assert "controller stream stale" in tr.reason and "grasp_controller" in tr.reason


@pytest.mark.parametrize("where", ["closing", "lifting", "hold", "timeout"])
def test_lost_controller_faults_every_active_state(where):
    sup = Supervisor()
    sup.start()
    t, _ = run(sup, 0.0, 0.05)
    if where != "closing":
        t, _ = run(sup, t, t + 0.05, force=1.0, v=2e-4)
        t, _ = run(sup, t, t + 0.05, force=1.7, f_d=1.7)
    if where == "hold":
        t, _ = run(sup, t, t + 6.0, force=1.7, f_d=1.7)  # lifted without slip
    if where == "timeout":
        t, _ = run(sup, t, t + 0.1, force=1.7, f_d=1.7, v=5e-3)
        t, _ = run(sup, t, t + 11.0, force=3.0, f_d=4.0, v=2e-3)
    assert sup.state is State(where)
    assert _lose_the_controller(sup, t, force=1.7, f_d=1.7) <= 0.2
    assert sup.state is State.FAULT and "grasp_controller" in sup.history[-1].reason


def test_no_controller_output_at_all_faults_the_grasp_at_once():
    sup = Supervisor()
    sup.start()
    sup.update(0.0, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0, controller_age=math.inf))
    assert sup.state is State.CLOSING
    sup.update(0.01, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0, controller_age=math.inf))
    assert sup.state is State.FAULT
    assert "grasp_controller lost (no output yet" in sup.history[-1].reason


def test_a_silent_controller_is_no_fault_while_idle_or_releasing():
    sup = Supervisor()
    run(sup, 0.0, 0.5, controller_age=math.inf)
    assert sup.state is State.IDLE and not sup.history
    sup, t = to_regrasp()
    sup.release()
    run(sup, t, t + 0.3, force=3.0, controller_age=math.inf)
    assert sup.state is State.RELEASING


@pytest.mark.parametrize("controller_last", [-0.009, 0.0, 0.009])
def test_a_stopped_slip_stream_is_reported_as_such_not_as_a_lost_controller(controller_last):
    # The controller answers slip samples: when they stop, it falls silent too, its last
    # output a slow-stream period before or after the last slip sample.
    sup, t = to_regrasp()
    age = 0.0
    while sup.state is State.REGRASP:
        sup.update(
            t,
            Inputs(
                force=3.0,
                f_d=4.0,
                v=2e-3,
                w=0.0,
                slip_age=age,
                controller_age=max(age + controller_last, 0.0),
            ),
        )
        t += DT
        age += DT
    assert "slip stream stale" in sup.history[-1].reason


def test_non_finite_measurement_faults():
    sup, t = to_regrasp()
    sup.update(t, Inputs(force=float("nan"), f_d=4.0, v=0.0, w=0.0))
    assert sup.state is State.FAULT


def test_a_second_click_before_the_first_is_applied_is_refused():
    sup = Supervisor()
    assert sup.start()[0]
    ok, msg = sup.start()
    assert not ok and "already starting" in msg
    sup.update(0.0, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0))
    assert sup.state is State.CLOSING and len(sup.history) == 1


def test_release_returns_to_idle_and_start_is_refused_when_busy():
    sup, t = to_regrasp()
    ok, msg = sup.start()
    assert not ok and "regrasp" in msg
    assert sup.release()[0]
    t, _ = run(sup, t, t + 0.1, force=3.0)
    assert sup.state is State.RELEASING and sup.mode is Mode.OPEN
    t, _ = run(sup, t, t + 1.0, force=0.0)
    assert sup.state is State.IDLE
    assert sup.release() == (False, "already idle")


def test_machines_are_independent_when_vectorised():
    sup = Supervisor(n=3)
    sup.start(0)
    sup.start(2)
    out = sup.update(0.0, Inputs(force=np.zeros(3), f_d=np.zeros(3), v=np.zeros(3), w=np.zeros(3)))
    assert sup.states() == [State.CLOSING, State.IDLE, State.CLOSING]
    assert len(out.transitions) == 2 and {tr.index for tr in out.transitions} == {0, 2}


def test_config_validation():
    with pytest.raises(ValueError, match="timeout_s"):
        SupervisorConfig(timeout_s=0.0)


def test_config_pairs_keep_their_order():
    with pytest.raises(
        ValueError,
        match=r"release_min_s \(5 s\) must not exceed "
        r"release_max_s \(3 s\)",
    ):
        SupervisorConfig(release_min_s=5.0)
    SupervisorConfig(release_min_s=3.0)  # equal: one fixed release time
    with pytest.raises(ValueError, match=r"settle_slip_m_s .* must be below slip_detect_m_s"):
        SupervisorConfig(settle_slip_m_s=2e-3)
    with pytest.raises(ValueError, match=r"settle_rad_s .* must be below slip_detect_rad_s"):
        SupervisorConfig(settle_rad_s=0.06)
