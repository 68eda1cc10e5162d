"""The graph's validation policy: value, range and stamp checks, ordering, mouse jumps."""

from __future__ import annotations

import math

import pytest

from grasp_common.sample_checks import (
    FSR_FORCE,
    FUTURE,
    GRIPPER_COMMAND,
    MAX_AHEAD_S,
    MAX_SURFACE_SPEED_M_S,
    MOUSE_POSITION,
    MOUSE_REBASE_AFTER,
    MOUSE_SLACK_M,
    NONFINITE,
    OK,
    OUT_OF_RANGE,
    SENSOR_MAX_AGE_S,
    SLIP_RATE_LIMIT_RAD_S,
    SLIP_SPEED_LIMIT_M_S,
    SLIP_V,
    SLIP_W,
    STALE,
    WARN,
    JumpGate,
    SampleGate,
    StampOrder,
    StreamPolicy,
    merge_reports,
)

NOW = 1_700_000_000 * 10**9  # a node clock reading, ns
MS = 1_000_000
DAY = 86_400 * 10**9


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        (math.nan, NONFINITE),
        (math.inf, NONFINITE),
        (-math.inf, NONFINITE),
        (-0.5, OUT_OF_RANGE),
        (111.5, OUT_OF_RANGE),
        (500.0, OUT_OF_RANGE),
        (0.0, None),
        (20.0, None),
        (111.0, None),
    ],
)
def test_fsr_values(value, reason):
    gate = SampleGate(FSR_FORCE)
    assert gate.check(NOW - MS, NOW, value) == reason
    assert gate.accepted == (reason is None)
    assert gate.total_dropped == (reason is not None)
    if reason is not None:
        assert gate.dropped[reason] == 1


@pytest.mark.parametrize(
    ("stamp_ns", "reason"),
    [
        (0, STALE),  # 1970
        (NOW - DAY, STALE),
        (NOW - 1001 * MS, STALE),  # cannot be right
        (NOW - 200 * MS, None),  # delivered late: the consumer's own rule judges it
        (NOW, None),
        (NOW + 49 * MS, None),  # within the clock tolerance
        (NOW + 51 * MS, FUTURE),
        (NOW + DAY, FUTURE),
    ],
)
def test_fsr_stamps_against_the_node_clock(stamp_ns, reason):
    gate = SampleGate(FSR_FORCE)
    assert abs(FSR_FORCE.max_age_s - SENSOR_MAX_AGE_S) < 1e-12
    assert abs(SENSOR_MAX_AGE_S - 1.0) < 1e-12 and abs(MAX_AHEAD_S - 0.05) < 1e-12
    assert gate.check(stamp_ns, NOW, 5.0) == reason


def test_every_sensor_stream_has_one_window_and_commands_the_watchdog():
    for policy in (FSR_FORCE, MOUSE_POSITION, SLIP_V, SLIP_W):
        assert policy.max_age_s == SENSOR_MAX_AGE_S and policy.max_ahead_s == MAX_AHEAD_S
    assert abs(GRIPPER_COMMAND.max_age_s - 0.05) < 1e-12


def test_value_reasons_come_before_stamp_reasons():
    gate = SampleGate(FSR_FORCE)
    assert gate.check(0, NOW, math.nan) == NONFINITE
    assert gate.check(NOW + DAY, NOW, 500.0) == OUT_OF_RANGE
    assert gate.dropped == {NONFINITE: 1, OUT_OF_RANGE: 1, STALE: 0, FUTURE: 0}


def test_a_consumer_sets_its_own_timeout():
    gate = SampleGate(GRIPPER_COMMAND)
    gate.max_age_s = 0.2
    assert gate.max_age_s == pytest.approx(0.2)
    assert gate.check(NOW - 150 * MS, NOW, 0.01) is None
    gate.max_age_s = 0.05
    assert gate.check(NOW - 150 * MS, NOW, 0.01) == STALE
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            gate.max_age_s = bad


def test_sim_clock_without_clock_yet_skips_only_the_stamp_checks():
    gate = SampleGate(FSR_FORCE)
    assert gate.check(NOW + DAY, 0, 5.0) is None
    assert gate.check(0, 0, math.nan) == NONFINITE


def test_lockstep_stamps_a_few_steps_ahead_of_the_consumer_clock_pass():
    # sim time from 0: the consumer's clock has not yet taken the newest /clock steps
    gate = SampleGate(MOUSE_POSITION)
    for k in range(1, 2000):
        assert gate.check(k * MS, max(k - 3, 1) * MS, 1e-3) is None


def test_two_values_checked_against_their_own_ranges():
    gate = SampleGate(SLIP_V, SLIP_W)
    assert gate.check2(NOW, NOW, 0.01, 1.0) is None
    assert gate.check2(NOW, NOW, 0.01, SLIP_RATE_LIMIT_RAD_S * 1.01) == OUT_OF_RANGE
    assert gate.check2(NOW, NOW, SLIP_SPEED_LIMIT_M_S * 1.01, 0.0) == OUT_OF_RANGE
    assert gate.check2(NOW, NOW, 0.0, math.nan) == NONFINITE
    assert gate.check2(NOW, NOW, math.inf, 500.0) == NONFINITE
    assert gate.check2(NOW + DAY, NOW, 0.0, 0.0) == FUTURE


def test_command_range():
    gate = SampleGate(GRIPPER_COMMAND)
    assert gate.check(NOW, NOW, 0.05) is None
    assert gate.check(NOW, NOW, -1.0) is None
    assert gate.check(NOW, NOW, 500.0) == OUT_OF_RANGE
    assert gate.check(NOW, NOW, math.nan) == NONFINITE


def test_policy_rejects_nonsense():
    with pytest.raises(ValueError):
        StreamPolicy("x", 1.0, 0.0, 1.0)
    with pytest.raises(ValueError):
        StreamPolicy("x", 0.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        StreamPolicy("x", 0.0, 1.0, 1.0, math.inf)


def test_report_is_warn_while_drops_occur():
    gate = SampleGate(FSR_FORCE)
    assert gate.report() == (OK, "")
    gate.check(NOW, NOW, math.nan)
    gate.check(0, NOW, 5.0)
    level, text = gate.report()
    assert level == WARN and "2 fsr/force samples dropped" in text
    assert "nonfinite 1" in text and "stale 1" in text
    gate.check(NOW, NOW, 5.0)
    assert gate.report() == (OK, "")  # no new drops: OK again
    assert gate.values("fsr") == {
        "fsr_nonfinite_dropped": 1,
        "fsr_range_dropped": 0,
        "fsr_stale_dropped": 1,
        "fsr_future_dropped": 0,
    }


def test_merge_reports_keeps_the_worse_level_and_both_messages():
    a, b = SampleGate(FSR_FORCE), SampleGate(SLIP_V, SLIP_W)
    assert merge_reports(0, "ok", [a, b]) == (0, "ok")
    a.check(NOW + DAY, NOW, 5.0)
    level, text = merge_reports(0, "ok", [a, b])
    assert level == WARN and text.startswith("1 fsr/force samples dropped")
    b.check2(NOW, NOW, math.nan, 0.0)
    level, text = merge_reports(2, "fsr/force stale", [a, b])
    assert level == 2 and text.startswith("fsr/force stale; 1 slip/velocity")
    assert merge_reports(0, "hold", [a, b]) == (0, "hold")


def test_stamp_order_drops_late_stamps_and_resynchronises():
    order = StampOrder(resync_after=20)
    assert order.accept(NOW) == 0
    assert order.accept(NOW + MS) == MS
    # one pair stamped a day ahead (had it passed the stamp window) ...
    assert order.accept(NOW + DAY) == DAY - MS
    # ... makes the next 20 late; the 21st is the new time base
    results = [order.accept(NOW + (2 + k) * MS) for k in range(21)]
    assert results[:20] == [-1] * 20 and results[20] == 0
    assert order.late == 20 and order.resyncs == 1
    assert order.accept(NOW + 23 * MS) == MS
    assert order.accept(NOW + 23 * MS) == -1  # a repeated stamp is late
    order.reset()
    assert order.accept(NOW) == 0


def test_stamp_order_isolated_late_samples_never_resync():
    order = StampOrder(resync_after=3)
    order.accept(NOW)
    for k in range(1, 100):
        assert order.accept(NOW + k * MS) == MS
        assert order.accept(NOW + k * MS - 1) == -1  # one late between good ones
    assert order.resyncs == 0 and order.late == 99


def _feed(gate: JumpGate, samples):
    out = []
    for t_ns, y in samples:
        out.append(gate.accept(t_ns, y) if gate.plausible(t_ns, y) else gate.reject(t_ns, y))
    return out


def test_jump_rule_is_the_surface_speed_bound_plus_slack():
    gate = JumpGate()
    gate.accept(NOW, 0.0)
    reach = MAX_SURFACE_SPEED_M_S * 1e-3 + MOUSE_SLACK_M
    assert gate.plausible(NOW + MS, 0.999 * reach)
    assert not gate.plausible(NOW + MS, 1.001 * reach)
    assert gate.plausible(NOW + MS, -0.999 * reach)
    # the reach grows with the time since the last accepted sample (lost samples) ...
    assert gate.plausible(NOW + 5 * MS, 4.9e-3)
    # ... but is never less than one nominal period (a stamp a few us later)
    assert gate.plausible(NOW + 1000, 0.9 * reach)


def test_a_single_one_metre_spike_is_dropped_and_the_stream_goes_on():
    gate = JumpGate()
    samples = [(NOW + k * MS, k * 1e-5) for k in range(50)]
    samples[20] = (samples[20][0], samples[20][1] + 1.0)
    out = _feed(gate, samples)
    assert out[20] is None
    assert out[:20] + out[21:] == [y for _, y in samples[:20] + samples[21:]]
    assert gate.jumps == 1 and gate.rebases == 0 and gate.offset == 0.0


def test_a_persistent_step_is_rebased_with_no_motion_across_it():
    gate = JumpGate()
    samples = [(NOW + k * MS, k * 1e-5 + (0.3 if k >= 20 else 0.0)) for k in range(60)]
    out = _feed(gate, samples)
    n = MOUSE_REBASE_AFTER
    assert out[20 : 20 + n - 1] == [None] * (n - 1)
    # re-based on the n-th sample of the step: it reads as the last sample before it
    assert out[20 + n - 1] == pytest.approx(out[19])
    # and the motion after the step comes through unchanged
    later = [b - a for a, b in zip(out[20 + n - 1 :], out[20 + n :], strict=False)]
    assert later == pytest.approx([1e-5] * len(later))
    assert gate.rebases == 1 and gate.offset == pytest.approx(0.3 + n * 1e-5)


def test_inconsistent_outliers_never_rebase():
    gate = JumpGate()
    gate.accept(NOW, 0.0)
    for k in range(1, 100):  # alternating far values: no run of consistent samples
        y = 1.0 if k % 2 else -1.0
        assert gate.reject(NOW + k * MS, y) is None
    assert gate.rebases == 0 and gate.jumps == 99


def test_real_slip_passes_the_jump_rule():
    # 0.5 m/s slip, sampled at 1 kHz in whole counts with +-1 count glitches: all accepted
    gate = JumpGate()
    count = 0.0254 / 4000
    samples = [(NOW + k * MS, (round(k * 0.5e-3 / count) + (-1) ** k) * count) for k in range(500)]
    assert None not in _feed(gate, samples)
    assert gate.jumps == 0


def test_a_surface_that_gets_faster_than_the_bound_smoothly_is_motion():
    # free fall from rest for 0.3 s (to 2.9 m/s, beyond the 1 m/s bound): all accepted;
    # a 1 m jump in the middle of it is still one
    gate = JumpGate()
    g = 9.81
    samples = [(NOW + k * MS, 0.5 * g * (k * 1e-3) ** 2) for k in range(300)]
    assert None not in _feed(gate, samples)
    assert gate.jumps == 0
    t, y = NOW + 300 * MS, 0.5 * g * 0.3**2 + 1.0
    assert not gate.plausible(t, y)


def test_jump_gate_arguments_are_checked():
    for kwargs in (
        {"max_speed_m_s": 0.0},
        {"slack_m": -1.0},
        {"rebase_after": 0},
        {"min_dt_s": 0.0},
    ):
        with pytest.raises(ValueError):
            JumpGate(**kwargs)
    with pytest.raises(ValueError):
        StampOrder(resync_after=0)
