"""Robotiq 2F backend: register encoding against the manual, the streaming law, the
emulator's physics, and the backend's I/O against the emulator over a pty (no DDS).

Expected frames are the worked examples of the Robotiq 2F-85 & 2F-140 manual's Modbus RTU
section, byte for byte (CRC included), framed and parsed with pymodbus.
"""

from __future__ import annotations

import math
import time

import pytest
from pymodbus.framer import FramerRTU
from pymodbus.pdu import DecodePDU

from gripper_sim.driver_core import DriverLimits
from gripper_sim.robotiq import (
    INPUT_ADDRESS,
    MODEL_2F85,
    MODEL_2F140,
    OUTPUT_ADDRESS,
    PositionStreamer,
    Request,
    RobotiqGripper,
    RobotiqSettings,
    Status,
    fault_text,
    gap_of_position,
    model_for_stroke,
    position_of_gap,
    register_at_most,
    register_value,
    travel_counts,
)
from gripper_sim.robotiq_emulator import (
    EmulatorConfig,
    GripperPhysics,
    RobotiqEmulator,
)

LIMITS = DriverLimits(max_speed_m_s=0.05, max_force_n=30.0, min_gap_m=0.0, max_gap_m=0.09)
STROKE = 0.085


def frame(text: str) -> bytes:
    return bytes.fromhex(text)


def parse(data: bytes, server_side: bool):
    """The PDU pymodbus decodes from one RTU frame (CRC checked)."""
    used, pdu = FramerRTU(DecodePDU(server_side)).handleFrame(data, 0, 0)
    assert pdu is not None and used == len(data), data.hex(" ")
    return pdu


def rtu(body: bytes) -> bytes:
    return body + FramerRTU.compute_CRC(body).to_bytes(2, "big")


# --------------------------------------------------------------------------- register map
@pytest.mark.parametrize(
    ("manual", "request_"),
    [
        ("09 10 03 E8 00 03 06 00 00 00 00 00 00 73 30", Request()),  # activation: clear rACT
        (
            "09 10 03 E8 00 03 06 09 00 00 FF FF FF 42 29",  # close at full speed and force
            Request(activate=True, go_to=True, position=255, speed=255, force=255),
        ),
        (
            "09 10 03 E8 00 03 06 09 00 00 00 FF FF 72 19",  # open at full speed and force
            Request(activate=True, go_to=True, position=0, speed=255, force=255),
        ),
    ],
)
def test_requests_encode_to_the_manuals_frames(manual: str, request_: Request) -> None:
    pdu = parse(frame(manual), server_side=True)
    assert pdu.function_code == 16 and pdu.address == OUTPUT_ADDRESS and pdu.dev_id == 9
    assert list(pdu.registers) == request_.registers()
    assert Request.from_registers(pdu.registers) == request_
    body = bytes([9, 16, 0x03, 0xE8, 0, 3, 6]) + b"".join(
        r.to_bytes(2, "big") for r in request_.registers()
    )
    assert rtu(body) == frame(manual)


@pytest.mark.parametrize(
    ("manual", "expected"),
    [
        (
            "09 04 06 B9 00 00 FF BD 00 5C 9A",  # grasp completed: stopped on contact, 189/255
            Status(True, True, 3, 2, 0, 255, 0xBD, 0),
        ),
        (
            "09 04 06 39 00 00 00 BB 10 71 06",  # opening: in motion at 187/255, 160 mA
            Status(True, True, 3, 0, 0, 0, 0xBB, 0x10),
        ),
        (
            "09 04 06 F9 00 00 00 0D 00 17 AA",  # opened: at the requested position, 13/255
            Status(True, True, 3, 3, 0, 0, 0x0D, 0),
        ),
    ],
)
def test_status_decodes_from_the_manuals_replies(manual: str, expected: Status) -> None:
    pdu = parse(frame(manual), server_side=False)
    assert pdu.function_code == 4
    status = Status.from_registers(pdu.registers)
    assert status == expected
    assert status.registers() == list(pdu.registers)
    assert status.ready and not status.major_fault
    assert status.object_detected == (expected.object == 2)


@pytest.mark.parametrize(
    ("request_frame", "in_progress", "completed"),
    [
        # 2019 edition: function 4 (read input registers)
        ("09 04 07 D0 00 01 30 0F", "09 04 02 11 00 54 A1", "09 04 02 31 00 4D 61"),
        # 2016 edition: function 3 (read holding registers), what the backend sends
        ("09 03 07 D0 00 01 85 CF", "09 03 02 11 00 55 D5", "09 03 02 31 00 4C 15"),
    ],
)
def test_manual_activation_status_reads(
    request_frame: str, in_progress: str, completed: str
) -> None:
    read = parse(frame(request_frame), server_side=True)
    assert (read.address, read.count) == (INPUT_ADDRESS, 1)
    first = parse(frame(in_progress), server_side=False).registers[0]
    done = parse(frame(completed), server_side=False).registers[0]
    assert Status.from_registers([first, 0, 0]).state == 1
    status = Status.from_registers([done, 0, 0])
    assert status.state == 3 and status.activated and not status.going


def test_manual_three_register_reads() -> None:
    read = parse(frame("09 04 07 D0 00 03 B1 CE"), server_side=True)
    assert (read.function_code, read.address, read.count) == (4, INPUT_ADDRESS, 3)
    opened = parse(frame("09 03 06 F9 00 00 00 0D 00 56 4C"), server_side=False)  # 2016
    assert opened.function_code == 3
    assert Status.from_registers(opened.registers) == Status(True, True, 3, 3, 0, 0, 13, 0)


def test_every_bit_field_round_trips() -> None:
    for act in (False, True):
        for gto in (False, True):
            for sta in range(4):
                for obj in range(4):
                    s = Status(act, gto, sta, obj, 0x0E, 17, 200, 31)
                    assert Status.from_registers(s.registers()) == s
    for bits in range(16):
        r = Request(*(bool(bits >> i & 1) for i in range(4)), position=3, speed=7, force=9)
        assert Request.from_registers(r.registers()) == r
    action = (
        Request(activate=True, go_to=True, auto_release=True, release_opening=True).registers()[0]
        >> 8
    )
    assert action == 0b0011_1001  # rACT bit 0, rGTO bit 3, rATR bit 4, rARD bit 5


def test_bad_values_are_rejected() -> None:
    with pytest.raises(ValueError, match="position"):
        Request(position=256).registers()
    with pytest.raises(ValueError, match="3 registers"):
        Status.from_registers([0, 0])
    with pytest.raises(ValueError, match="16 bit"):
        Status.from_registers([0x1_0000, 0, 0])


def test_faults_read_as_the_manual_names_them() -> None:
    assert fault_text(0x0E) == "0x0E overcurrent triggered"
    assert "1 second" in fault_text(0x09)
    assert "kFLT 0x1" in fault_text(0x10)
    assert Status(fault=0x0E).major_fault and not Status(fault=0x08).major_fault
    assert Status(True, False, 3, fault=0x0A).ready is False
    assert Status(current=25).current_ma == 250.0


# --------------------------------------------------------------------------- units
def test_models_and_positions() -> None:
    assert model_for_stroke(0.085).name == "2F-85"
    assert model_for_stroke(0.14).name == "2F-140"
    assert model_for_stroke(0.05).stroke_m == 0.05
    assert gap_of_position(0, STROKE) == STROKE and gap_of_position(255, STROKE) == 0.0
    for p in (0.0, 17.0, 128.5, 255.0):
        assert position_of_gap(gap_of_position(p, STROKE), STROKE) == pytest.approx(p)


@pytest.mark.parametrize("span", [MODEL_2F85.speed_m_s, MODEL_2F85.force_n, MODEL_2F140.force_n])
def test_register_at_most_is_the_largest_not_above(span: tuple[float, float]) -> None:
    lo, hi = span
    for k in range(2001):
        value = lo + (hi - lo) * k / 2000
        r = register_at_most(value, span)
        assert register_value(r, span) <= value
        assert r == 255 or register_value(r + 1, span) > value
    assert register_at_most(lo * 0.5, span) == 0
    assert register_at_most(math.nan, span) == 0
    assert register_at_most(hi * 2, span) == 255


def test_travel_counts_stay_inside_the_travel_limits() -> None:
    for min_gap, max_gap in ((0.0, 0.09), (0.01, 0.07), (0.0333, 0.0501)):
        limits = DriverLimits(min_gap_m=min_gap, max_gap_m=max_gap)
        lowest, highest = travel_counts(limits, STROKE)
        assert gap_of_position(lowest, STROKE) <= max_gap + 1e-12
        assert gap_of_position(highest, STROKE) >= min_gap - 1e-12
        assert lowest == 0 or gap_of_position(lowest - 1, STROKE) > max_gap
        assert highest == 255 or gap_of_position(highest + 1, STROKE) < min_gap


# --------------------------------------------------------------------------- streaming law
def test_zero_velocity_requests_the_measured_position() -> None:
    s = PositionStreamer(MODEL_2F85, 0.03)
    s.reset(100)
    for p in (100, 101, 140):
        r = s.step(0.0, 0.01, p, LIMITS)
        assert r.position == p and r.activate and r.go_to


def test_requests_follow_the_velocity_and_lead_by_a_bounded_amount() -> None:
    """An ideal gripper that reaches each request: the position advances at v (3.7)."""
    dt, v = 0.01, 0.02
    s = PositionStreamer(MODEL_2F85, 0.03)
    s.reset(10)
    p, first = 10, None
    for k in range(100):
        r = s.step(v, dt, p, LIMITS)
        lead = max(v * 255 / STROKE * 0.03, 1.0)
        assert p <= r.position <= p + lead + 0.5
        p = r.position
        if k == 0:
            first = p
    rate = (p - first) / (99 * dt)
    assert rate == pytest.approx(v * 255 / STROKE, abs=1.0 / (99 * dt))


def test_slow_commands_average_out_below_one_count_per_cycle() -> None:
    dt, v = 0.01, 0.001  # 3 counts/s: 0.03 counts a cycle
    s = PositionStreamer(MODEL_2F85, 0.03)
    s.reset(50)
    p = 50
    for _ in range(1000):
        p = s.step(v, dt, p, LIMITS).position
    assert p - 50 == pytest.approx(v * 255 / STROKE * 10.0, abs=1.0)


def test_a_stalled_gripper_does_not_wind_up_and_a_reversal_acts_at_once() -> None:
    s = PositionStreamer(MODEL_2F85, 0.03)
    s.reset(120)
    for _ in range(200):  # stuck on an object at 120
        r = s.step(0.05, 0.01, 120, LIMITS)
    assert r.position <= 120 + 0.05 * 255 / STROKE * 0.03 + 0.5
    opening = s.step(-0.05, 0.01, 120, LIMITS)
    assert opening.position <= 120


@pytest.mark.parametrize("max_speed", [0.03, 0.05, 0.15, 0.5])
@pytest.mark.parametrize("max_force", [20.0, 30.0, 111.0])
def test_no_request_exceeds_the_limits(max_speed: float, max_force: float) -> None:
    limits = DriverLimits(
        max_speed_m_s=max_speed, max_force_n=max_force, min_gap_m=0.01, max_gap_m=0.07
    )
    lowest, highest = travel_counts(limits, STROKE)
    s = PositionStreamer(MODEL_2F85, 0.03)
    s.reset(0)
    p = 0
    for v in [1.0, 0.2, 0.05, 0.0, -0.05, -1.0, math.nan, math.inf, 0.01] * 30:
        r = s.step(v, 0.01, p, limits)
        assert lowest <= r.position <= highest
        assert register_value(r.speed, MODEL_2F85.speed_m_s) <= max_speed
        assert register_value(r.force, MODEL_2F85.force_n) <= max_force
        speed = min(abs(v), max_speed) if math.isfinite(v) and v != 0.0 else max_speed
        assert register_value(r.speed, MODEL_2F85.speed_m_s) <= max(speed, MODEL_2F85.speed_m_s[0])
        p = r.position
    assert gap_of_position(p, STROKE) >= 0.01


# --------------------------------------------------------------------------- emulator physics
def _activated(config: EmulatorConfig | None = None) -> GripperPhysics:
    g = GripperPhysics(config or EmulatorConfig(activation_s=0.5), t=0.0)
    g.write(0.0, Request())
    g.write(0.0, Request(activate=True))
    assert g.status(0.1).state == 1
    assert g.status(0.6).state == 3
    return g


def test_activation_and_the_priority_faults() -> None:
    g = GripperPhysics(EmulatorConfig(activation_s=0.5), t=0.0)
    g.write(0.0, Request(go_to=True))  # go-to without rACT
    assert g.status(0.0).fault == 0x07
    g.write(0.1, Request(activate=True, go_to=True))  # during the activation
    assert g.status(0.2).fault == 0x05 and g.status(0.2).state == 1
    g.write(0.7, Request(activate=True, go_to=True, position=0, speed=255, force=0))
    s = g.status(0.7)
    assert s.state == 3 and s.fault == 0 and s.activated and s.going


def test_fingers_move_at_the_speed_register_and_stop_at_the_request() -> None:
    g = _activated(EmulatorConfig(activation_s=0.5, object_width_m=None))
    speed = register_value(100, MODEL_2F85.speed_m_s)
    g.write(1.0, Request(activate=True, go_to=True, position=200, speed=100, force=0))
    s = g.status(1.2)
    assert s.object == 0 and s.current > 0  # moving, motion current
    assert g.gap_m() == pytest.approx(STROKE - speed * 0.2, abs=1e-9)
    s = g.status(3.0)
    assert s.position == 200 and s.object == 3


@pytest.mark.parametrize("force_register", [0, 60, 200])
def test_fingers_stall_on_the_object_with_a_current_that_grows_with_the_squeeze(
    force_register: int,
) -> None:
    config = EmulatorConfig(
        activation_s=0.5,
        object_width_m=0.04,
        object_stiffness_n_m=5000.0,
        current_per_newton_ma=10.0,
    )
    g = _activated(config)
    g.write(1.0, Request(activate=True, go_to=True, position=255, speed=255, force=force_register))
    s = g.status(3.0)
    force = register_value(force_register, MODEL_2F85.force_n)
    assert s.object == 2 and s.object_detected
    assert g.gap_m() == pytest.approx(0.04 - force / 5000.0, abs=1e-9)
    assert g.squeeze_n() == pytest.approx(force, rel=1e-9)
    assert s.current == min(255, round(force * 10.0 / 10.0))
    g.write(3.1, Request(activate=True, go_to=True, position=0, speed=255, force=0))
    assert g.status(5.0).object == 3 and g.squeeze_n() == 0.0


def test_major_fault_stops_the_fingers_until_a_reset() -> None:
    g = _activated(EmulatorConfig(activation_s=0.5, object_width_m=None))
    g.write(1.0, Request(activate=True, go_to=True, position=255, speed=255, force=0))
    g.inject_fault(0x0E, 1.1)
    at_fault = g.position
    g.write(1.5, Request(activate=True, go_to=True, position=255, speed=255, force=0))
    s = g.status(2.0)
    assert s.fault == 0x0E and s.major_fault and g.position == at_fault
    g.write(2.0, Request())
    g.write(2.0, Request(activate=True))
    assert g.status(2.0).fault == 0 and g.status(2.6).state == 3


def test_silence_for_one_second_is_fault_0x09_and_a_request_clears_it() -> None:
    g = _activated()  # the last request was at t = 0
    assert g.status(0.95).fault == 0
    assert g.status(1.05).fault == 0x09
    g.touch(1.1)
    assert g.status(1.1).fault == 0


def test_automatic_release_opens_then_reports_completion() -> None:
    g = _activated(EmulatorConfig(activation_s=0.5, object_width_m=None, start_position=200))
    g.write(1.0, Request(activate=True, go_to=True, position=255, speed=255, force=0))
    g.write(1.2, Request(activate=True, auto_release=True, release_opening=True))
    assert g.status(1.3).fault == 0x0B
    assert g.status(20.0).fault == 0x0F and g.position == 0.0


# --------------------------------------------------------------------------- backend I/O
def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


@pytest.fixture
def rig(tmp_path):
    """An emulator behind a symlink and a backend on it (reconnect 0.3 s)."""
    emulator = RobotiqEmulator(EmulatorConfig(activation_s=0.2), link=tmp_path / "robotiq")
    emulator.start()
    limits = {"now": LIMITS}
    events: list[tuple[int, str]] = []
    gripper = RobotiqGripper(
        RobotiqSettings(port=emulator.port, reconnect_s=0.3),
        lambda: limits["now"],
        log=lambda lv, text: events.append((lv, text)),
    )
    gripper.start()
    try:
        assert _wait(lambda: gripper.phase == "ready", 5.0), (gripper.health(), events)
        yield emulator, gripper, limits, events
    finally:
        gripper.close()
        emulator.stop()


def _drive(gripper: RobotiqGripper, v: float, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        gripper.command(v)
        time.sleep(0.005)


def test_activation_is_reset_then_set_and_the_state_follows(rig) -> None:
    emulator, gripper, _, events = rig
    first = [r for _, r in emulator.written()[:2]]
    assert first == [Request(), Request(activate=True)]
    assert emulator.snapshot().state == 3 and gripper.activations == 1
    gap, _, _ = gripper.state()
    assert gap == pytest.approx(emulator.gap_m(), abs=STROKE / 255 + 1e-9)
    assert gripper.health()[0] == 0, (gripper.health(), events, gripper.diagnostics())


def test_close_stop_open_within_the_limits(rig) -> None:
    emulator, gripper, limits, _ = rig
    _drive(gripper, 0.05, 1.5)  # closes onto the 40 mm object and stalls
    status = emulator.snapshot()
    assert status.object == 2, status
    assert gripper.diagnostics()["object_detected"] is True
    _, _, effort = gripper.state()
    assert effort == pytest.approx(0.1 * status.current_ma, abs=1e-9) and effort > 20.0
    _drive(gripper, 0.0, 0.3)
    held = emulator.gap_m()
    _drive(gripper, 0.0, 0.2)
    assert emulator.gap_m() == pytest.approx(held, abs=1e-9)
    limits["now"] = DriverLimits(max_speed_m_s=0.03, max_force_n=25.0, max_gap_m=0.06)
    _drive(gripper, -0.05, 0.8)
    assert gripper.state()[1] > 0.0  # opening
    _drive(gripper, -0.05, 1.5)
    assert emulator.gap_m() <= 0.06 + 1e-9
    for _, r in emulator.written():
        if r.go_to:
            assert register_value(r.speed, MODEL_2F85.speed_m_s) <= 0.05 + 1e-12
            assert register_value(r.force, MODEL_2F85.force_n) <= 30.0 + 1e-12
    late = [r for _, r in emulator.written()[-20:] if r.go_to]
    assert len(late) >= 10
    assert all(register_value(r.speed, MODEL_2F85.speed_m_s) <= 0.03 for r in late)
    assert all(register_value(r.force, MODEL_2F85.force_n) <= 25.0 for r in late)
    assert all(gap_of_position(r.position, STROKE) <= 0.06 for r in late), late


def test_a_stale_command_holds_the_fingers(rig) -> None:
    emulator, gripper, _, _ = rig
    gripper.command(0.05)  # one command, then silence: stale after watchdog_s = 50 ms
    time.sleep(0.3)
    gap = emulator.gap_m()
    time.sleep(0.2)
    assert emulator.gap_m() == pytest.approx(gap, abs=1e-9)
    assert STROKE - gap < 0.05 * (0.05 + 0.1)  # moved for the watchdog time at most


def test_crc_errors_and_timeouts_are_counted_and_the_link_recovers(rig) -> None:
    emulator, gripper, _, _ = rig
    emulator.mangle_replies("crc", 3)
    emulator.mangle_replies("noise", 2)
    emulator.mangle_replies("drop", 2)
    assert _wait(lambda: gripper.crc_errors >= 5 and gripper.timeouts >= 2, 3.0), (
        gripper.diagnostics()
    )
    assert emulator.replies_mangled == 7
    level, message = gripper.health()
    assert level == 1 and "CRC errors" in message and "timeouts" in message
    before = gripper.transactions
    assert _wait(lambda: gripper.transactions > before + 10 and gripper.age() < 0.05, 2.0)
    assert gripper.phase == "ready" and gripper.opens == 1


def test_cable_pull_and_replug_reconnect_without_a_new_activation(rig) -> None:
    emulator, gripper, _, events = rig
    emulator.unplug()
    assert _wait(lambda: gripper.health()[0] == 2, 2.0)
    _, message = gripper.health()
    assert "lost" in message and emulator.port in message and "retrying" in message
    assert gripper.state() is None
    emulator.replug()
    assert _wait(lambda: gripper.phase == "ready" and gripper.opens == 2, 3.0), (
        gripper.health(),
        events,
    )
    assert gripper.activations == 1  # still activated: no calibration stroke
    assert gripper.state() is not None


def test_rs485_cut_closes_and_reopens_the_port(rig) -> None:
    emulator, gripper, _, _ = rig
    emulator.cut(True)
    assert _wait(lambda: gripper.health()[0] == 2 and "no reply" in gripper.health()[1], 3.0)
    emulator.cut(False)
    assert _wait(lambda: gripper.phase == "ready" and gripper.opens >= 2, 3.0)


def test_a_major_fault_is_reported_and_reset(rig) -> None:
    emulator, gripper, _, _ = rig
    emulator.inject_fault(0x0E)
    assert _wait(lambda: gripper.phase == "fault", 1.0)
    level, message = gripper.health()
    assert level == 2 and "0x0E overcurrent" in message
    assert _wait(lambda: gripper.phase == "ready", 3.0), gripper.health()
    assert gripper.fault_resets == 1 and gripper.activations == 2
    assert emulator.snapshot().fault == 0


def test_a_wrong_slave_id_is_no_reply_and_an_error(tmp_path) -> None:
    with RobotiqEmulator(EmulatorConfig(activation_s=0.2)) as emulator:
        gripper = RobotiqGripper(
            RobotiqSettings(port=emulator.port, slave_id=8, reconnect_s=0.3), lambda: LIMITS
        )
        gripper.start()
        try:
            assert _wait(lambda: gripper.health()[0] == 2, 3.0), gripper.health()
            assert "no reply from slave 8" in gripper.health()[1]
            assert gripper.timeouts >= 5 and gripper.state() is None
            assert emulator.written() == []
        finally:
            gripper.close()


def test_the_emulator_never_replaces_a_file_with_its_link(tmp_path) -> None:
    precious = tmp_path / "ttyUSB0"
    precious.write_text("not a link")
    with pytest.raises(FileExistsError):
        RobotiqEmulator(link=precious).start()
    assert precious.read_text() == "not a link"


def test_settings_are_validated() -> None:
    with pytest.raises(ValueError, match="port"):
        RobotiqSettings(port="")
    with pytest.raises(ValueError, match="slave_id"):
        RobotiqSettings(port="/dev/null", slave_id=0)
    with pytest.raises(ValueError, match="io_rate_hz"):
        RobotiqSettings(port="/dev/null", io_rate_hz=0.0)
