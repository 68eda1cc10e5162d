"""The serial ADC source: line formats, and end to end over a pseudo-terminal pair."""

from __future__ import annotations

import os
import time

import pytest

from fsr_driver.calibration import nominal
from fsr_driver.fsr_model import voltage_to_force
from fsr_driver.serial_source import (
    MAX_LINE_BYTES,
    LineParser,
    MalformedLineError,
    ParsedLine,
    SerialForceSource,
    parse_line,
)


@pytest.mark.parametrize(
    "line, expected",
    [
        ("1.234", ParsedLine(1.234, "voltage")),
        ("  1.234\r", ParsedLine(1.234, "voltage")),
        ("123.4,1.25", ParsedLine(1.25, "voltage", 123.4)),
        ("123.4;1.25", ParsedLine(1.25, "voltage", 123.4)),
        ("123.4\t1.25", ParsedLine(1.25, "voltage", 123.4)),
        ("t=123.4 v=1.234", ParsedLine(1.234, "voltage", 123.4)),
        ("time=2,ratio=0.5", ParsedLine(0.5, "ratio", 2.0)),
        ("r=0.25", ParsedLine(0.25, "ratio")),
        ("adc=1023", ParsedLine(1.0, "ratio")),
        ("code=0", ParsedLine(0.0, "ratio")),
    ],
)
def test_accepted_formats(line, expected):
    assert parse_line(line, "voltage", 5.0, 10) == expected


@pytest.mark.parametrize("line", ["", "   ", "# header comment"])
def test_comments_and_blank_lines_are_ignored(line):
    assert parse_line(line) is None


@pytest.mark.parametrize(
    "line, message",
    [
        ("abc", "not a number"),
        ("nan", "not finite"),
        ("1,2,3", "3 fields"),
        ("t=1", "exactly one of"),
        ("v=1 r=0.2", "exactly one of"),
        ("v=1 v=2", "given twice"),
        ("x=1", "unknown field"),
        ("adc=1024", "0..1023"),
        ("adc=1.5", "not an integer"),
        ("9.0", "outside 0..5"),
        ("r=1.2", "outside 0..1"),
    ],
)
def test_malformed_lines(line, message):
    with pytest.raises(MalformedLineError, match=message):
        parse_line(line, "voltage", 5.0, 10)


def test_line_parser_splits_chunks_and_counts():
    p = LineParser("voltage")
    out = p.feed(b"1.0\n2.")
    out += p.feed(b"0\r\nbad\n\xff\xfe\n# c\n\n")
    out += p.feed(b"x" * (MAX_LINE_BYTES + 10))
    out += p.feed(b"tail-of-long-line\n3.0\n")
    assert [r.value for r in out] == [1.0, 2.0, 3.0]
    assert (p.parsed, p.malformed, p.ignored) == (3, 3, 2)
    assert "longer than" in p.last_error


def _pty():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    os.close(slave)  # the source opens the slave by its path, like /dev/ttyUSB0
    return master, path


def _poll_until(src, cond, timeout=5.0):
    got = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not cond(got):
        got += src.poll(0.05)
    return got


def test_end_to_end_over_a_pty():
    master, path = _pty()
    src = SerialForceSource(path, nominal(), kind="voltage", stale_after_s=0.5)
    try:
        src.poll(0.01)
        assert src.status()[0] == 1 and "no reading yet" in src.status()[1]
        volts = [0.5, 1.0, 2.5, 4.0]
        lines = [
            "# adc v1",
            f"{volts[0]}",
            "garbage",
            f"10.0,{volts[1]}",
            "1,2,3",
            f"t=10.5 v={volts[2]}",
            "",
            f"r={volts[3] / 5.0}",
            "nan",
            "adc=1023",
        ]
        os.write(master, ("\n".join(lines) + "\n").encode())
        got = _poll_until(src, lambda g: len(g) >= 5)
        forces = [s.force_n for s in got]
        expected = [float(voltage_to_force(v)) for v in volts] + [111.0]
        assert forces == pytest.approx(expected, abs=1e-9)
        assert [s.t_device for s in got[:3]] == [None, 10.0, 10.5]
        assert [s.saturated for s in got] == [False] * 4 + [True]
        d = src.describe()
        assert (d["readings"], d["malformed_lines"], d["ignored_lines"]) == (5, 3, 2)
        assert d["saturated_samples"] == 1
        assert src.sample() == pytest.approx(111.0)
        level, message = src.status()
        assert level == 1 and "3 malformed lines" in message
        assert [s.force_n for s in src.drain()] == pytest.approx(expected)
        # the adapter goes away: error status, no samples (the stream goes stale)
        os.close(master)
        master = None
        _poll_until(src, lambda g: src.status()[0] == 2)
        level, message = src.status()
        assert level == 2 and path in message and "retrying" in message
        assert src.sample() is None
    finally:
        src.close()
        if master is not None:
            os.close(master)


def test_stale_when_the_adc_stops_sending():
    master, path = _pty()
    src = SerialForceSource(path, nominal(), stale_after_s=0.1)
    try:
        src.poll(0.01)  # open first: opening a port discards what was sent before
        os.write(master, b"1.0\n")
        _poll_until(src, lambda g: len(g) >= 1)
        assert src.sample() == pytest.approx(float(voltage_to_force(1.0)))
        deadline = time.monotonic() + 2.0
        while src.sample() is not None and time.monotonic() < deadline:
            src.poll(0.02)
        assert src.sample() is None
        assert src.status()[0] == 0  # the port is fine, only the data is old
    finally:
        src.close()
        os.close(master)


def test_background_thread_and_missing_port(tmp_path):
    src = SerialForceSource(str(tmp_path / "ttyUSB9"), nominal(), retry_s=0.05)
    src.start()
    try:
        deadline = time.monotonic() + 2.0
        while "cannot be opened" not in src.status()[1] and time.monotonic() < deadline:
            time.sleep(0.01)
        level, message = src.status()
        assert level == 2 and "cannot be opened" in message
    finally:
        src.close()
    assert not src._reader.alive


def test_plain_termios_path_without_pyserial(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "serial", None)  # import serial -> ImportError
    master, path = _pty()
    src = SerialForceSource(path, nominal(), kind="ratio", baudrate=9600)
    try:
        src.poll(0.01)
        assert src.status()[0] == 1, src.status()
        os.write(master, b"0.2\nbad\n")
        got = _poll_until(src, lambda g: len(g) >= 1)
        assert [s.force_n for s in got] == pytest.approx([float(voltage_to_force(1.0))])
        _poll_until(src, lambda g: src.parser.malformed >= 1, timeout=1.0)
        assert src.parser.malformed == 1
    finally:
        src.close()
        os.close(master)
