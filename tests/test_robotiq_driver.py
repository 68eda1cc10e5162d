"""``gripper_driver backend:=robotiq`` end to end: the driver as a real process on a pty.

The Robotiq 2F-85 emulator (:mod:`gripper_sim.robotiq_emulator`) runs in the test process
behind a symlink to a pseudo-terminal, paced at 115200 baud, with a 40 mm object of
10 kN/m between the fingers. The driver is started as ``gripper_driver --ros-args -p
backend:=robotiq -p port:=<link>``; an in-test rclpy client publishes
``gripper/command`` at 200 Hz and reads ``gripper/joint_states`` and ``/diagnostics``,
while the emulator records every request the driver wrote. One driver process serves
the sequence tests (each starts from a ready gripper):

* activation: rACT 0, then rACT 1, gSTA 3; the joint state follows the emulator;
* close / stop / open: the fingers stall on the object (object detected, effort from the
  current), hold when the command is 0, open when it is negative;
* limits: with ``max_speed`` 0.03 m/s and ``max_force`` 25 N set at run time and 1 m/s
  commanded, no request carries a speed or force register above them;
* watchdog: the command stream stops, the driver reports the trip and the fingers stop;
* a gripper fault (0x0E overcurrent): ERROR naming it, a reset, ready again;
* malformed replies (bad CRC, noise, no reply): counted and reported as WARN;
* a cable pull (the pty closes) and a replug behind the same link: ERROR naming the
  port, no joint states while it is out, reconnected without a new activation;
* a clean shutdown (exit 0) whose last request holds the fingers where they are.

A start-up without ``port`` exits with code 2 naming it. ROS domains 102-104.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph import RosClient, ros_env, running, start_process, wait_for
from sensor_msgs.msg import JointState

from grasp_common.qos import RELIABLE, SENSOR_DATA
from gripper_sim.robotiq import MODEL_2F85, gap_of_position, register_value
from gripper_sim.robotiq_emulator import EmulatorConfig, RobotiqEmulator

pytestmark = pytest.mark.graph

BIN = Path(sys.executable).parent
DOMAIN_SEQUENCE, DOMAIN_START_UP = 102, 103
HARDWARE_ID = "gripper/robotiq"
COUNT_M = 0.085 / 255  # one POSITION count
WIDTH, STIFFNESS = 0.04, 10000.0


class Commander:
    """Publishes ``gripper/command`` at 200 Hz from a thread; ``velocity`` None = silent."""

    def __init__(self, client: RosClient) -> None:
        self._pub = client.node.create_publisher(TwistStamped, "gripper/command", RELIABLE)
        self._clock = client.node.get_clock()
        self.velocity: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        msg = TwistStamped()
        while not self._stop.wait(0.005):
            v = self.velocity
            if v is None:
                continue
            msg.header.stamp = self._clock.now().to_msg()
            msg.twist.linear.x = float(v)
            self._pub.publish(msg)

    def hold_for(self, velocity: float | None, seconds: float) -> None:
        self.velocity = velocity
        time.sleep(seconds)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


class Rig:
    """The emulator, the driver process and the client of the sequence tests."""

    def __init__(self, emulator, proc, client, diags, joints, commander) -> None:
        self.emulator, self.proc, self.client = emulator, proc, client
        self.diags, self.joints, self.commander = diags, joints, commander

    def status(self):
        for msg in reversed(self.diags.messages):
            for s in msg.status:
                if s.hardware_id == HARDWARE_ID:
                    return s
        return None

    def values(self) -> dict[str, str]:
        s = self.status()
        return {kv.key: kv.value for kv in s.values} if s is not None else {}

    def wait_values(self, predicate, timeout: float) -> bool:
        """Whether a status arriving from now on satisfies ``predicate(values, status)``."""
        n = len(self.diags)

        def ok(messages) -> bool:
            for msg in messages[n:]:
                for s in msg.status:
                    if s.hardware_id == HARDWARE_ID and predicate(
                        {kv.key: kv.value for kv in s.values}, s
                    ):
                        return True
            return False

        return self.diags.wait_until(ok, timeout)

    def wait_ready(self, timeout: float = 10.0) -> None:
        ready = self.wait_values(
            lambda v, s: v.get("gripper_state") == "ready" and v.get("port_state") == "connected",
            timeout,
        )
        assert ready, (self.values(), self.proc.text()[-3000:])

    def set_params(self, **values: float) -> None:
        req = SetParameters.Request(
            parameters=[
                Parameter(
                    name=k,
                    value=ParameterValue(
                        type=ParameterType.PARAMETER_DOUBLE, double_value=float(v)
                    ),
                )
                for k, v in values.items()
            ]
        )
        res = self.client.call(SetParameters, "/gripper_driver/set_parameters", req)
        assert all(r.successful for r in res.results), res


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    link = tmp_path_factory.mktemp("robotiq") / "ttyRobotiq"
    emulator = RobotiqEmulator(
        EmulatorConfig(activation_s=0.3, object_width_m=WIDTH, object_stiffness_n_m=STIFFNESS),
        link=link,
    )
    emulator.start()
    proc = start_process(
        [
            BIN / "gripper_driver",
            "--ros-args",
            "-p",
            "backend:=robotiq",
            "-p",
            f"port:={link}",
            "-p",
            "reconnect_s:=1.0",
        ],
        env=ros_env(DOMAIN_SEQUENCE),
        name="gripper_driver",
    )
    try:
        with running(proc), RosClient(DOMAIN_SEQUENCE) as client:
            diags = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
            joints = client.subscribe("gripper/joint_states", JointState, SENSOR_DATA)
            commander = Commander(client)
            try:
                assert wait_for(
                    lambda: client.node.count_subscribers("gripper/command") >= 1, 20
                ), proc.text()
                yield Rig(emulator, proc, client, diags, joints, commander)
            finally:
                commander.close()
    finally:
        emulator.stop()


def test_activation_then_the_joint_state_follows_the_gripper(rig: Rig) -> None:
    rig.wait_ready()
    first = [r for _, r in rig.emulator.written()[:2]]
    assert not first[0].activate and first[1].activate and not first[1].go_to, first
    assert rig.emulator.snapshot().state == 3
    assert rig.joints.wait_for_count(20, 5)
    gap = rig.joints.messages[-1].position[0]
    assert abs(gap - rig.emulator.gap_m()) <= COUNT_M + 1e-9
    assert rig.joints.messages[-1].name == ["finger_gap"]


def test_close_stop_open(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.hold_for(0.05, 0.2)
    assert rig.wait_values(lambda v, s: v.get("object_detected") == "True", 5), rig.values()
    rig.commander.hold_for(0.05, 0.3)
    stall = (
        WIDTH - register_value(rig.emulator.written()[-1][1].force, MODEL_2F85.force_n) / STIFFNESS
    )
    assert abs(rig.emulator.gap_m() - stall) < 1e-6
    js = rig.joints.messages[-1]
    assert abs(js.position[0] - stall) <= COUNT_M
    assert 20.0 < js.effort[0] <= 30.0  # 0.1 N/mA * the squeeze current, below max_force
    rig.commander.hold_for(0.0, 0.3)  # stop: the fingers stay
    held = rig.emulator.gap_m()
    rig.commander.hold_for(0.0, 0.3)
    assert abs(rig.emulator.gap_m() - held) < 1e-9
    assert abs(rig.joints.messages[-1].velocity[0]) < 1e-9
    n = len(rig.joints)
    rig.commander.hold_for(-0.05, 0.4)  # open
    assert rig.emulator.gap_m() > held + 0.005
    assert any(m.velocity[0] > 0.02 for m in rig.joints.messages[n:])
    rig.commander.hold_for(0.0, 0.1)


def test_no_request_exceeds_the_limits(rig: Rig) -> None:
    rig.wait_ready()
    rig.set_params(max_speed=0.03, max_force=25.0)
    try:
        time.sleep(0.1)
        t0 = time.monotonic()
        limited = int(rig.values().get("limited_commands", "0"))
        rig.commander.hold_for(1.0, 0.8)  # far beyond max_speed: limited by the driver
        rig.commander.hold_for(-1.0, 0.5)
        rig.commander.hold_for(0.0, 0.1)
        recent = [r for t, r in rig.emulator.written() if t > t0 and r.go_to]
        assert len(recent) > 50
        assert all(register_value(r.speed, MODEL_2F85.speed_m_s) <= 0.03 for r in recent)
        assert all(register_value(r.force, MODEL_2F85.force_n) <= 25.0 for r in recent)
        assert all(gap_of_position(r.position, 0.085) <= 0.09 for r in recent)
        assert max(r.speed for r in recent) == 19  # the largest register within 0.03 m/s
        assert rig.wait_values(lambda v, s: int(v["limited_commands"]) > limited + 100, 3)
    finally:
        rig.set_params(max_speed=0.05, max_force=30.0)


def test_watchdog_stops_the_fingers(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.hold_for(-0.05, 0.3)  # opening, then the controller goes silent
    rig.commander.hold_for(None, 0.0)
    t_silent = time.monotonic()
    assert rig.wait_values(lambda v, s: s.level == b"\x02" and "watchdog" in s.message, 3)
    gap = rig.emulator.gap_m()
    time.sleep(0.3)
    assert abs(rig.emulator.gap_m() - gap) < 1e-9  # stopped where they were
    stopped_at = next(
        t
        for t, r in reversed(rig.emulator.written())
        if r.go_to and abs(gap_of_position(r.position, 0.085) - gap) > 1e-9
    )
    # the last moving request came within watchdog (50 ms) + a cycle of the silence
    assert stopped_at - t_silent < 0.05 + 0.05, stopped_at - t_silent
    rig.commander.hold_for(0.0, 0.1)


def test_a_gripper_fault_is_reported_and_reset(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.velocity = 0.0
    resets = int(rig.values()["fault_resets"])
    rig.emulator.inject_fault(0x0E)
    assert rig.wait_values(
        lambda v, s: s.level == b"\x02" and "0x0E overcurrent" in s.message, 3
    ), (rig.status(), rig.proc.text()[-2000:])
    rig.wait_ready(5)
    values = rig.values()
    assert int(values["fault_resets"]) == resets + 1, values
    assert values["last_fault"] == "0x0E overcurrent triggered", values
    assert rig.emulator.snapshot().fault == 0


def _link_report(rig: Rig, crc: int, timeouts: int) -> str:
    """The last status in full, with what the test waited for (pytest cuts a dict short)."""
    s = rig.status()
    if s is None:
        return "no status received"
    lines = [f"wanted crc_errors >= {crc}, timeouts >= {timeouts}, level WARN, 'CRC errors'"]
    lines.append(f"last status: level {s.level!r}, message {s.message!r}")
    lines += [f"  {kv.key} = {kv.value}" for kv in s.values]
    return "\n".join(lines)


def test_malformed_replies_are_counted_and_reported(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.velocity = 0.0
    before = rig.values()
    crc, timeouts = int(before["crc_errors"]), int(before["timeouts"])
    rig.emulator.mangle_replies("crc", 3)
    rig.emulator.mangle_replies("noise", 1)
    rig.emulator.mangle_replies("drop", 2)
    assert rig.wait_values(
        lambda v, s: (
            int(v["crc_errors"]) >= crc + 4
            and int(v["timeouts"]) >= timeouts + 2
            and s.level == b"\x01"
            and "CRC errors" in s.message
        ),
        5,
    ), _link_report(rig, crc + 4, timeouts + 2)
    opens = before["port_opens"]
    assert rig.values()["gripper_state"] == "ready" and rig.values()["port_opens"] == opens
    n = len(rig.joints)
    assert rig.joints.wait_for_count(n + 20, 2)


def test_cable_pull_and_replug(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.velocity = 0.0
    activations = rig.values()["activations"]
    opens = int(rig.values()["port_opens"])
    rig.emulator.unplug()
    assert rig.wait_values(
        lambda v, s: (
            s.level == b"\x02"
            and "lost" in s.message
            and str(rig.emulator.link) in s.message
            and v["port_state"] == "lost"
        ),
        3,
    ), rig.values()
    time.sleep(0.3)
    n = len(rig.joints)
    time.sleep(0.5)
    assert len(rig.joints) == n  # no joint states from an unplugged gripper
    rig.emulator.replug()
    rig.wait_ready(5)
    values = rig.values()
    assert int(values["port_opens"]) == opens + 1 and values["activations"] == activations
    assert rig.joints.wait_for_count(n + 20, 3)
    rig.commander.hold_for(0.05, 0.3)  # it answers commands again
    assert rig.joints.messages[-1].velocity[0] < -0.01


def test_clean_shutdown_holds_the_fingers(rig: Rig) -> None:
    rig.wait_ready()
    rig.commander.hold_for(-0.05, 0.2)
    rig.commander.velocity = None
    code = rig.proc.stop()
    assert code == 0, rig.proc.text()[-3000:]
    assert "Traceback" not in rig.proc.text()
    last = rig.emulator.written()[-1][1]
    assert last.go_to and last.position == rig.emulator.snapshot().position


def test_robotiq_without_a_port_exits_2_naming_it() -> None:
    proc = start_process(
        [BIN / "gripper_driver", "--ros-args", "-p", "backend:=robotiq"],
        env=ros_env(DOMAIN_START_UP),
        name="gripper_driver",
    )
    with running(proc):
        code = proc.wait(timeout=30)
    assert code == 2, proc.text()
    assert "'port'" in proc.text() and "Traceback" not in proc.text(), proc.text()
