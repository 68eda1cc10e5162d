"""``fsr_driver source:=serial`` end to end: a pseudo-terminal in, ``fsr/force`` out.

The test opens a pty pair, starts the driver as a real process on the slave side and
writes ADC lines on the master side, as a microcontroller would. An in-test subscriber
checks that ``fsr/force`` carries the calibrated force of every reading, in order, and
that malformed lines are skipped and counted in ``/diagnostics``; closing the master (the
adapter unplugged) turns the status to ERROR and stops the stream. Expected forces come
from formulas written out here, not from the driver's code: the nominal curve
``F = 111 N * (V / 5 V) ** (1 / 0.85)`` (:mod:`fsr_driver.fsr_model`'s defaults) and a
linear calibration file ``F = 2 N + 10 N/V * V`` written by the test. Both are exact
in float64 up to rounding, so the tolerance is 1e-9 N.

Start-up errors of the hardware sources (no port, bad calibration file, unknown reading
kind) exit with code 2 and a message naming the parameter.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tty
from collections.abc import Iterator
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph import RosClient, ros_env, running, start_process, wait_for

from grasp_common.qos import RELIABLE, SENSOR_DATA

# Driver processes on a private domain.
pytestmark = pytest.mark.graph

BIN = Path(sys.executable).parent
TOL_N = 1e-9
GOOD = ["1.0", "t=0.016 v=2.5", "0.032,0.25", "# a comment", "adc=1023", "r=0.5"]
"""Readings: 1 V, 2.5 V (key=value with device time), 0.25 V (time,reading), an ignored
comment, full-scale code of the 10-bit ADC (= ratio 1 = 5 V) and ratio 0.5 (= 2.5 V)."""
GOOD_VOLTS = [1.0, 2.5, 0.25, 5.0, 2.5]
BAD = ["hello", "1.0,2.0,3.0", "nan", "v=7.0"]
"""Text, three fields, not finite, a voltage beyond 5 V + 5 %: four malformed lines."""


def nominal_force(v: float) -> float:
    return min(111.0, 111.0 * (v / 5.0) ** (1.0 / 0.85))


def linear_force(v: float) -> float:
    return min(111.0, 2.0 + 10.0 * v)


LINEAR_YAML = """\
format: fsr_calibration/1
model: poly2
parameters: [2.0, 10.0, 0.0]
input: {kind: voltage, supply_v: 5.0, valid_range: [0.0, 5.0]}
full_scale_n: 111.0
"""


@pytest.fixture
def pty_pair() -> Iterator[tuple[int, str]]:
    """``(master fd, slave path)``; the slave is held open (raw) so the line stays up."""
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        yield master, os.ttyname(slave)
    finally:
        for fd in (master, slave):
            with contextlib.suppress(OSError):  # the test may have closed the master
                os.close(fd)


def _status(messages: list, hardware_id: str):
    for msg in reversed(messages):
        for status in msg.status:
            if status.hardware_id == hardware_id:
                return status
    return None


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values} if status is not None else {}


@pytest.mark.parametrize("calibration", ["nominal", "file"])
def test_serial_readings_reach_fsr_force_calibrated(
    calibration: str, pty_pair: tuple[int, str], tmp_path: Path, domain_id: int
) -> None:
    master, port = pty_pair
    args = ["-p", "source:=serial", "-p", f"serial_port:={port}", "-p", "reconnect_s:=0.2"]
    expected_of = nominal_force
    if calibration == "file":
        cal = tmp_path / "linear.yaml"
        cal.write_text(LINEAR_YAML)
        args += ["-p", f"calibration_file:={cal}"]
        expected_of = linear_force
    proc = start_process(
        [BIN / "fsr_driver", "--ros-args", *args], env=ros_env(domain_id), name="fsr_driver"
    )
    with running(proc), RosClient(domain_id) as client:
        force = client.subscribe("fsr/force", WrenchStamped, SENSOR_DATA)
        diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
        opened = diag.wait_until(
            lambda m: _values(_status(m, "fsr/serial")).get("port_state") == "connected", 20
        )
        assert opened, proc.text()
        assert wait_for(lambda: client.publishers("fsr/force") >= 1, 10)
        lines = [
            GOOD[0],
            BAD[0],
            GOOD[1],
            BAD[1],
            GOOD[2],
            GOOD[3],
            BAD[2],
            GOOD[4],
            BAD[3],
            GOOD[5],
        ]
        # one line per write, as an ADC prints them; the subscriber is matched by now
        for line in lines:
            os.write(master, (line + "\r\n").encode())
        assert force.wait_for_count(len(GOOD_VOLTS), 10), (len(force), proc.text())
        got = [m.wrench.force.z for m in force.messages]
        expected = [expected_of(v) for v in GOOD_VOLTS]
        assert len(got) == len(expected), got
        for g, e in zip(got, expected, strict=True):
            assert abs(g - e) <= TOL_N, (got, expected)
        assert all(m.header.frame_id == "fsr_finger" for m in force.messages)
        counted = diag.wait_until(
            lambda m: _values(_status(m, "fsr/serial")).get("malformed_lines") == "4", 5
        )
        status = _status(diag.messages, "fsr/serial")
        assert counted, _values(status)
        values = _values(status)
        assert values["readings"] == "5" and values["ignored_lines"] == "1", values
        assert status.level == b"\x01" and "malformed" in status.message, status
        # the adapter is unplugged: ERROR on /diagnostics and no more fsr/force
        os.close(master)
        lost = diag.wait_until(
            lambda m: (s := _status(m, "fsr/serial")) is not None and s.level == b"\x02", 10
        )
        status = _status(diag.messages, "fsr/serial")
        assert lost, (status, proc.text())
        assert port in status.message and "retrying" in status.message, status.message
        n = len(force)
        assert not force.wait_for_count(n + 1, 1.0)
        assert proc.alive()
    assert proc.returncode == 0, proc.text()


@pytest.mark.parametrize(
    ("args", "param"),
    [
        (["-p", "source:=serial"], "serial_port"),
        (
            [
                "-p",
                "source:=serial",
                "-p",
                "serial_port:=/dev/null",
                "-p",
                "calibration_file:=/no/such/calibration.yaml",
            ],
            "calibration_file",
        ),
        (
            ["-p", "source:=serial", "-p", "serial_port:=/dev/null", "-p", "reading_kind:=amps"],
            "reading_kind",
        ),
        (["-p", "source:=phidget", "-p", "calibration_file:=BAD_YAML"], "calibration_file"),
    ],
)
def test_hardware_start_up_error_exits_2_naming_the_parameter(
    args: list[str], param: str, tmp_path: Path, domain_id: int
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: fsr_calibration/1\nmodel: power\nparameters: [1.0]\n")
    args = [a.replace("BAD_YAML", str(bad)) for a in args]
    proc = start_process(
        [BIN / "fsr_driver", "--ros-args", *args], env=ros_env(domain_id), name="fsr_driver"
    )
    with running(proc):
        code = proc.wait(timeout=30)
    assert code == 2, proc.text()
    assert f"'{param}'" in proc.text(), proc.text()
    assert "Traceback" not in proc.text(), proc.text()


@pytest.mark.parametrize(
    ("exe", "args", "hardware_id", "topic", "words"),
    [
        ("fsr_driver", ["-p", "source:=phidget"], "fsr/phidget", "fsr/force", "not attached"),
        (
            "slip_sensor",
            [
                "-p",
                "source:=evdev",
                "-p",
                "mouse1_device:=uniq:no-such-mouse-1",
                "-p",
                "mouse2_device:=uniq:no-such-mouse-2",
            ],
            "mice/evdev",
            "slip_sensor/sensor1/position",
            "not found",
        ),
    ],
)
def test_missing_device_is_an_error_on_diagnostics_and_nothing_is_published(
    exe: str, args: list[str], hardware_id: str, topic: str, words: str, domain_id: int
) -> None:
    """No Phidget and no mice on this machine: the drivers run, report ERROR, stay quiet."""
    from geometry_msgs.msg import PointStamped

    msg_type = WrenchStamped if exe == "fsr_driver" else PointStamped
    proc = start_process([BIN / exe, "--ros-args", *args], env=ros_env(domain_id), name=exe)
    with running(proc), RosClient(domain_id) as client:
        stream = client.subscribe(topic, msg_type, SENSOR_DATA)
        diag = client.subscribe("/diagnostics", DiagnosticArray, RELIABLE)
        assert diag.wait_until(
            lambda m: len([1 for x in m for s in x.status if s.hardware_id == hardware_id]) >= 3, 20
        ), proc.text()
        status = _status(diag.messages, hardware_id)
        assert status.level == b"\x02" and words in status.message, status
        assert len(stream) == 0
        assert proc.alive()
    assert proc.returncode == 0, proc.text()
