"""Darkfield laser-mouse slip sensor model (thesis ch. 3, "Slip Sensors").

Two darkfield sensors taken from Logitech MX Anywhere 2S mice sit in one finger,
``d = 35 mm`` apart along the finger, set to 4000 DPI (6.35e-3 mm per count) and polled at
1000 Hz. Each reports integer motion counts of the object's surface along the finger's y
axis. Modelled effects:

* **Quantisation.** The sensor reports whole counts and keeps the sub-count remainder, so
  the reported position is ``round(true / METERS_PER_COUNT)`` counts of the motion since
  tracking started; rounding never accumulates into drift.
* **Lift-off.** Without surface contact the sensor sees nothing: motion is not counted and
  the remainder is dropped, so tracking restarts from the surface position at the next
  sample in contact.
* **Spurious counts.** While tracking, each report is wrong by +1 or -1 count with
  probability ``spurious_count_prob`` (speckle on a still, textured surface); the error
  stays in the cumulative position, as it does on the device. The default, 1e-4 per
  report, is about one glitch every 10 s per sensor.
* **Resolution spread.** Each sensor's effective counts per metre differ from nominal by a
  factor ``1 + scale_std * N(0, 1)``, drawn once per sensor (surface and lens height
  change it on real devices). Default 0: nominal resolution.

Sign convention: +y points along gravity, so positive motion means the object moves down
relative to the finger. Mouse 1 is column 0, mouse 2 (on the side of the object's centre of
mass) is column 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

SENSOR_SEPARATION_M = 0.035
"""Distance d between the two sensors, m ((3.29))."""

DPI = 4000
"""Programmed sensor resolution, counts per inch."""

METERS_PER_COUNT = 0.0254 / DPI
"""Surface motion per count, m (6.35e-6 m)."""

MOUSE_RATE_HZ = 1000.0
"""Polling rate, Hz."""


@dataclass(frozen=True)
class MouseParams:
    """Parameters of one pair of laser-mouse sensors.

    Attributes
    ----------
    dpi : float
        Resolution, counts per inch.
    rate_hz : float
        Polling rate, Hz (the caller calls :meth:`MousePair.measure` at this rate).
    spurious_count_prob : float
        Probability per report and sensor of a +-1 count glitch while tracking.
    scale_std : float
        Relative one-sigma spread of each sensor's effective resolution.
    """

    dpi: float = float(DPI)
    rate_hz: float = MOUSE_RATE_HZ
    spurious_count_prob: float = 1.0e-4
    scale_std: float = 0.0

    def __post_init__(self) -> None:
        for name in ("dpi", "rate_hz"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"MouseParams.{name} must be finite and > 0, got {value!r}")
        if not 0.0 <= self.spurious_count_prob <= 1.0:
            raise ValueError(
                f"MouseParams.spurious_count_prob must be in [0, 1], "
                f"got {self.spurious_count_prob!r}"
            )
        if not (np.isfinite(self.scale_std) and 0.0 <= self.scale_std < 0.5):
            raise ValueError(f"MouseParams.scale_std must be in [0, 0.5), got {self.scale_std!r}")

    @property
    def meters_per_count(self) -> float:
        """Surface motion per count, m."""
        return 0.0254 / self.dpi


class MousePair:
    """Two darkfield laser mice on one finger, 35 mm apart, vectorised over n objects.

    Parameters
    ----------
    params : MouseParams
        Sensor parameters.
    n : int
        Number of objects (each with its own pair of sensors).
    seed : int or None
        Seed of the generator for glitches and resolution spread.
    """

    def __init__(self, params: MouseParams = MouseParams(), n: int = 1, seed: int | None = None):
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        self.params = params
        self.n = int(n)
        self._rng = np.random.default_rng(seed)
        # Counts per metre of each sensor, drawn once.
        scale = 1.0 + params.scale_std * self._rng.standard_normal((self.n, 2))
        self._counts_per_m = scale / params.meters_per_count
        self._origin = np.zeros((self.n, 2))  # surface position where tracking started, m
        self._base = np.zeros((self.n, 2))  # counts when tracking started (+ glitches)
        self._counts = np.zeros((self.n, 2))  # cumulative counts (whole numbers as float)
        self._glitches = np.zeros((self.n, 2))
        self._started = False

    def reset(self) -> None:
        """Forget all motion: counts return to zero and tracking restarts at the next sample."""
        self._base.fill(0.0)
        self._counts.fill(0.0)
        self._glitches.fill(0.0)
        self._started = False

    def counts(self) -> np.ndarray:
        """Cumulative integer counts, shape ``(n, 2)`` (int64 copy)."""
        return self._counts.astype(np.int64)

    def glitches(self) -> np.ndarray:
        """Cumulative sum of the spurious counts injected so far, shape ``(n, 2)``."""
        return self._glitches.astype(np.int64)

    def measure(self, surface_m: ArrayLike, in_contact: ArrayLike) -> np.ndarray:
        """Poll both sensors of every object once.

        Parameters
        ----------
        surface_m : array_like, shape (n, 2) or (2,) when n == 1
            True cumulative surface displacement under mouse 1 and mouse 2 along the
            finger's y axis, m (+y along gravity).
        in_contact : array_like of bool, shape (n,) or ()
            Whether the sensors see the object's surface (False: lift-off, no counts).

        Returns
        -------
        ndarray, shape like ``surface_m``
            Reported cumulative positions, m: integer counts times the count size.
        """
        surface = np.asarray(surface_m, dtype=float)
        squeeze = surface.shape == (2,) and self.n == 1
        if squeeze:
            surface = surface.reshape(1, 2)
        if surface.shape != (self.n, 2):
            raise ValueError(f"surface_m must have shape ({self.n}, 2), got {surface.shape}")
        if not np.all(np.isfinite(surface)):
            raise ValueError("surface_m must be finite")
        contact = np.asarray(in_contact, dtype=bool)
        if contact.shape not in ((), (self.n,)):
            raise ValueError(f"in_contact must have shape () or ({self.n},), got {contact.shape}")
        if not self._started:
            self._origin[...] = surface
            self._started = True

        lost = ~contact
        if lost.any():
            # Re-anchor: motion up to this sample is not counted, the remainder is dropped.
            lost = np.broadcast_to(lost, (self.n,))
            self._origin[lost] = surface[lost]
            self._base[lost] = self._counts[lost]

        p = self.params.spurious_count_prob
        if p > 0.0:
            u = self._rng.random((self.n, 2))
            glitch = (u < 0.5 * p).astype(float) - ((u >= 0.5 * p) & (u < p))
            glitch *= contact[..., None] if contact.ndim else float(contact)
            self._base += glitch
            self._glitches += glitch

        np.subtract(surface, self._origin, out=self._counts)
        self._counts *= self._counts_per_m
        np.rint(self._counts, out=self._counts)
        self._counts += self._base
        out = self._counts * self.params.meters_per_count
        return out.reshape(2) if squeeze else out
