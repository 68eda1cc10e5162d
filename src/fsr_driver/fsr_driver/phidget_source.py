"""FSR readings from a Phidget VoltageRatioInput (the thesis' InterfaceKit 8/8/8).

The thesis read the FlexiForce adapter through a Phidget InterfaceKit 8/8/8 at 62.5 Hz
(ch. 3, "Force Sensor"). With the Phidget22 library each analog input of the kit is a
``VoltageRatioInput`` channel reporting ``V / V_supply`` (0..1). This module is a thin
seam over it:

* the channel is opened once (``open()`` without waiting): Phidget22 attaches it whenever
  the device appears and detaches it when it goes, and re-attaches it by itself;
* on attach the data interval is set (16 ms for 62.5 Hz, limited to what the device
  supports, with a warning when that changes it) and the change trigger to 0, so every
  interval delivers a reading;
* each ratio is calibrated (:class:`fsr_driver.calibration.CalibratedStream`); saturation
  (input rail or 111 N) and readings beyond the calibrated span are counted;
* detach or a channel error turns :meth:`PhidgetForceSource.status` to ERROR and stops the
  samples (the stream goes stale); re-attach resumes them.

The handler logic lives in :class:`PhidgetChannelState` and imports nothing of Phidget22,
so it is tested without hardware. Phidget22 is imported when a source is built; without
it (or without the system's libusb-1.0) :class:`PhidgetUnavailableError` says what to
install.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable

from fsr_driver.calibration import CalibratedStream, Calibration, ForceSample

PHIDGET_PIN = "phidget22==1.26.20260821"
DEFAULT_DATA_INTERVAL_MS = 16
"""16 ms = 62.5 Hz, the thesis' FSR rate."""


class PhidgetUnavailableError(RuntimeError):
    """The Phidget22 Python package or its native library cannot be loaded."""


def choose_data_interval(requested_ms: int, min_ms: int, max_ms: int) -> tuple[int, str]:
    """Return the data interval to set and a warning ('' if the request is supported as is)."""
    if min_ms <= requested_ms <= max_ms:
        return requested_ms, ""
    chosen = min(max(requested_ms, min_ms), max_ms)
    return chosen, (
        f"data interval {requested_ms} ms is outside the device's "
        f"{min_ms}..{max_ms} ms; using {chosen} ms"
    )


class PhidgetChannelState:
    """What the Phidget handlers do, without Phidget22 (pure; clock injected).

    Parameters
    ----------
    stream : CalibratedStream
        Receives every ratio (its kind must be ``ratio``).
    label : str
        Channel description used in messages.
    data_interval_ms : int
        Requested data interval.
    """

    def __init__(
        self,
        stream: CalibratedStream,
        label: str,
        data_interval_ms: int = DEFAULT_DATA_INTERVAL_MS,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if stream.kind != "ratio":
            raise ValueError("a VoltageRatioInput stream must have kind 'ratio'")
        if not 1 <= data_interval_ms <= 60000:
            raise ValueError(f"data_interval_ms must be in 1..60000, got {data_interval_ms}")
        self.stream = stream
        self.label = label
        self.requested_ms = int(data_interval_ms)
        self.interval_ms: int | None = None
        self._clock = clock
        self.attached = False
        self.attaches = 0
        self.detaches = 0
        self.errors = 0
        self.warning = ""
        self.last_error = ""
        self.device = ""

    def on_attach(self, device: str, min_ms: int, max_ms: int) -> int:
        """Handle the channel attaching; return the data interval to set."""
        self.attached = True
        self.attaches += 1
        self.device = device
        self.last_error = ""
        self.interval_ms, self.warning = choose_data_interval(self.requested_ms, min_ms, max_ms)
        return self.interval_ms

    def on_detach(self) -> None:
        """Handle the channel going away: no more samples until it attaches again."""
        self.attached = False
        self.detaches += 1
        self.stream.invalidate()

    def on_error(self, code: int, description: str) -> None:
        """Handle an error event of the channel (saturation, out of range, overrun, ...)."""
        self.errors += 1
        self.last_error = f"{description} (code {code})"

    def on_ratio(self, ratio: float) -> ForceSample | None:
        """Calibrate a voltage ratio that arrived (ignored while detached)."""
        if not self.attached:
            return None
        return self.stream.push(ratio, self._clock())

    def status(self) -> tuple[int, str]:
        """``(level, message)``: ERROR while detached, WARN on interval change or errors."""
        if not self.attached:
            verb = "detached" if self.attaches else "not attached yet"
            extra = f" (last error: {self.last_error})" if self.last_error else ""
            return 2, f"{self.label} {verb}{extra}"
        if self.warning:
            return 1, f"{self.label}: {self.warning}"
        if self.last_error:
            return 1, f"{self.label}: {self.last_error}"
        if self.stream.readings == 0:
            return 1, f"{self.label} attached, no reading yet"
        return 0, f"{self.label} attached at {self.interval_ms} ms"

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        s = self.stream
        return {
            "phidget_channel": self.label,
            "phidget_device": self.device,
            "attached": self.attached,
            "attaches": self.attaches,
            "detaches": self.detaches,
            "channel_errors": self.errors,
            "data_interval_ms": self.interval_ms or 0,
            "readings": s.readings,
            "saturated_samples": s.saturated,
            "out_of_calibrated_range": s.out_of_range,
            "calibration": s.calibration.source or s.calibration.model,
        }


def _load_phidget22():
    try:
        from Phidget22._phidget_support import PhidgetSupport
        from Phidget22.Devices.VoltageRatioInput import VoltageRatioInput
        from Phidget22.PhidgetException import PhidgetException

        PhidgetSupport.getDll()
    except (ImportError, OSError) as exc:
        raise PhidgetUnavailableError(
            f"the phidget source needs Phidget22: pip install {PHIDGET_PIN} and the "
            f"system's libusb-1.0 (apt-get install libusb-1.0-0) ({exc})"
        ) from None
    return VoltageRatioInput, PhidgetException


class PhidgetForceSource:
    """FSR force from one Phidget VoltageRatioInput channel (the ``phidget`` source).

    Parameters
    ----------
    calibration : Calibration
        Curve applied to the ratios (a voltage calibration is applied via ``supply_v``).
    channel : int
        Channel (analog input) on the device, 0..7 on an InterfaceKit 8/8/8.
    serial_number : int
        Device serial number; -1 accepts any device.
    hub_port : int
        VINT hub port; -1 for any (or for a device that is not on a hub).
    is_hub_port_device : bool
        True when the hub port itself is used as the analog input.
    data_interval_ms : int
        Requested data interval (16 ms = 62.5 Hz).
    stale_after_s : float or None
        :meth:`sample` gives None once the newest reading is older than this;
        default three data intervals.
    """

    name = "phidget"

    def __init__(
        self,
        calibration: Calibration,
        channel: int = 0,
        serial_number: int = -1,
        hub_port: int = -1,
        is_hub_port_device: bool = False,
        data_interval_ms: int = DEFAULT_DATA_INTERVAL_MS,
        stale_after_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        VoltageRatioInput, PhidgetException = _load_phidget22()
        self._exc = PhidgetException
        stale = stale_after_s if stale_after_s is not None else 3e-3 * data_interval_ms
        label = (
            f"VoltageRatioInput channel {channel}"
            + (f" of device {serial_number}" if serial_number >= 0 else "")
            + (f" on hub port {hub_port}" if hub_port >= 0 else "")
        )
        self.state = PhidgetChannelState(
            CalibratedStream(calibration, "ratio", stale), label, data_interval_ms, clock
        )
        self._clock = clock
        ch = self._ch = VoltageRatioInput()
        try:
            ch.setChannel(channel)
            if serial_number >= 0:
                ch.setDeviceSerialNumber(serial_number)
            if hub_port >= 0:
                ch.setHubPort(hub_port)
            ch.setIsHubPortDevice(is_hub_port_device)
            ch.setOnAttachHandler(self._on_attach)
            ch.setOnDetachHandler(lambda _ch: self.state.on_detach())
            ch.setOnErrorHandler(lambda _ch, code, text: self.state.on_error(int(code), text))
            ch.setOnVoltageRatioChangeHandler(lambda _ch, ratio: self.state.on_ratio(ratio))
            ch.open()
        except PhidgetException as exc:
            raise PhidgetUnavailableError(f"cannot open {label}: {exc.details}") from None

    def _on_attach(self, ch) -> None:
        try:
            device = f"{ch.getDeviceName()} (serial {ch.getDeviceSerialNumber()})"
            ms = self.state.on_attach(device, ch.getMinDataInterval(), ch.getMaxDataInterval())
            ch.setDataInterval(ms)
            ch.setVoltageRatioChangeTrigger(0.0)
        except self._exc as exc:
            self.state.on_error(int(exc.code), f"configuring on attach: {exc.details}")

    def sample(self, now_ns: int | None = None) -> float | None:
        """Return the newest force, N, or None when detached or stale (monotonic clock).

        ``now_ns`` is accepted for the driver interface and not used.
        """
        s = self.state.stream.latest(self._clock())
        return None if s is None else s.force_n

    def drain(self) -> list[ForceSample]:
        """Every calibrated reading since the last call."""
        return self.state.stream.drain()

    def status(self) -> tuple[int, str]:
        """``(level, message)`` for ``/diagnostics``."""
        return self.state.status()

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        return self.state.describe()

    def close(self) -> None:
        """Close the channel."""
        with contextlib.suppress(self._exc):
            self._ch.close()
