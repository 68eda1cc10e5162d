"""The part of a sensor-driver source that every source shares: its health and clean-up.

The FSR and mouse drivers each define their source interface on top of
:class:`SensorSource` (``fsr_driver.sources.ForceSource``, ``slip_sensor.sources.MouseSource``).
"""

from __future__ import annotations


class SensorSource:
    """Health and clean-up of one source of a sensor driver."""

    name = "source"

    def status(self) -> tuple[int, str]:
        """``(level, message)`` for ``/diagnostics``: 0 OK, 1 WARN, 2 ERROR."""
        return 0, "ok"

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        return {}

    def close(self) -> None:
        """Release devices and threads."""
