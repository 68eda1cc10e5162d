"""Phidget VoltageRatioInput source: handler logic without hardware, and the real library."""

from __future__ import annotations

import time

import pytest

from fsr_driver.calibration import CalibratedStream, nominal
from fsr_driver.fsr_model import voltage_to_force
from fsr_driver.phidget_source import (
    DEFAULT_DATA_INTERVAL_MS,
    PhidgetChannelState,
    PhidgetUnavailableError,
    choose_data_interval,
)


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def make_state(clock, interval_ms=DEFAULT_DATA_INTERVAL_MS):
    stream = CalibratedStream(nominal(), "ratio", stale_after_s=3 * interval_ms * 1e-3)
    return PhidgetChannelState(stream, "VoltageRatioInput channel 0", interval_ms, clock)


def test_default_interval_is_the_thesis_rate():
    assert pytest.approx(62.5) == 1000.0 / DEFAULT_DATA_INTERVAL_MS  # thesis: 62.5 Hz


def test_choose_data_interval():
    assert choose_data_interval(16, 1, 1000) == (16, "")
    ms, warning = choose_data_interval(16, 20, 1000)
    assert ms == 20 and "outside" in warning and "20 ms" in warning
    assert choose_data_interval(5000, 1, 1000)[0] == 1000


def test_attach_ratio_detach_reattach():
    clock = Clock()
    st = make_state(clock)
    assert st.status()[0] == 2 and "not attached yet" in st.status()[1]
    assert st.on_ratio(0.5) is None  # nothing before attach
    assert st.on_attach("PhidgetInterfaceKit 8/8/8 (serial 1234)", 1, 1000) == 16
    assert st.status()[0] == 1 and "no reading yet" in st.status()[1]
    clock.t = 1.0
    s = st.on_ratio(0.5)
    # a ratio of 0.5 is 2.5 V on the nominal voltage curve
    assert s.force_n == pytest.approx(float(voltage_to_force(2.5)))
    assert st.stream.latest(1.0) is s
    assert st.status() == (0, "VoltageRatioInput channel 0 attached at 16 ms")
    clock.t = 1.016
    assert st.on_ratio(1.0).saturated
    assert st.stream.saturated == 1
    # detach: error, and no sample even though the last one is recent
    st.on_detach()
    level, message = st.status()
    assert level == 2 and "detached" in message
    assert st.stream.latest(1.016) is None
    assert st.on_ratio(0.3) is None
    # re-attach resumes
    st.on_attach("PhidgetInterfaceKit 8/8/8 (serial 1234)", 1, 1000)
    clock.t = 2.0
    assert st.on_ratio(0.3) is not None and st.stream.latest(2.0) is not None
    d = st.describe()
    assert (d["attaches"], d["detaches"], d["readings"]) == (2, 1, 3)


def test_stale_after_three_intervals():
    clock = Clock()
    st = make_state(clock)
    st.on_attach("kit", 1, 1000)
    s = st.on_ratio(0.2)
    assert st.stream.latest(0.047) is s  # 3 x 16 ms = 48 ms
    assert st.stream.latest(0.049) is None


def test_errors_and_interval_warnings_are_reported():
    clock = Clock()
    st = make_state(clock, interval_ms=16)
    st.on_attach("kit", 32, 1000)
    assert st.interval_ms == 32
    assert st.status()[0] == 1 and "32 ms" in st.status()[1]
    st.on_error(4103, "Saturation Detected")
    assert st.errors == 1 and "Saturation" in st.last_error


def test_bad_configuration_is_rejected():
    with pytest.raises(ValueError, match="kind 'ratio'"):
        PhidgetChannelState(CalibratedStream(nominal(), "voltage"), "ch", 16)
    with pytest.raises(ValueError, match="data_interval_ms"):
        PhidgetChannelState(CalibratedStream(nominal(), "ratio"), "ch", 0)


def _phidget_problem() -> str:
    from fsr_driver.phidget_source import _load_phidget22

    try:
        _load_phidget22()
    except PhidgetUnavailableError as exc:
        return str(exc)
    return ""


def test_missing_library_message_names_the_install():
    problem = _phidget_problem()
    if problem:
        assert "pip install phidget22" in problem and "libusb" in problem
    else:
        pytest.skip("Phidget22 loads here; the missing-library message cannot be seen")


@pytest.mark.skipif(bool(_phidget_problem()), reason="Phidget22 native library not loadable")
def test_real_library_without_a_device_reports_not_attached():
    from fsr_driver.phidget_source import PhidgetForceSource

    src = PhidgetForceSource(nominal(), channel=0, serial_number=999999)
    try:
        time.sleep(0.2)  # a device with this serial number does not exist: it never attaches
        level, message = src.status()
        assert level == 2 and "not attached yet" in message
        assert src.sample() is None
        assert src.describe()["attached"] is False
    finally:
        src.close()
