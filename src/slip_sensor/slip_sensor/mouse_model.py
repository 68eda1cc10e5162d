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

One implementation serves one object and many: :class:`MousePair` with ``n = None`` works
on Python floats (a node polling one pair at 1 kHz), with ``n`` an int on arrays of shape
``(n,)`` (the evaluation harness), with the same numbers for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from grasp_common.arrays import Noise, Value, compiled_for_floats, float_methods, full, ops
from grasp_common.constants import MOUSE_RATE_HZ

DPI = 4000
"""Programmed sensor resolution, counts per inch."""

METERS_PER_COUNT = 0.0254 / DPI
"""Surface motion per count, m (6.35e-6 m)."""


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


def _size(n: int | None) -> int | None:
    """``n`` checked: None (scalar mode) or a positive integer."""
    if n is None:
        return None
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be None or a positive integer, got {n!r}")
    return int(n)


class MousePair:
    """Two darkfield laser mice on one finger, 35 mm apart, for one object or for n.

    Parameters
    ----------
    params : MouseParams
        Sensor parameters.
    n : int or None
        Number of objects, each with its own pair of sensors; ``None`` is scalar mode: one
        object, inputs and outputs are Python floats.
    seed : int or None
        Seed of the per-object random streams (:class:`grasp_common.arrays.Noise`) for
        glitches and resolution spread; object ``i`` of an array run draws the numbers of
        a scalar run only for ``i = 0``.
    """

    def __init__(
        self, params: MouseParams = MouseParams(), n: int | None = 1, seed: int | None = None
    ):
        self.n = _size(n)
        self._op = ops(self.n)  # the element-wise operations for floats or for arrays
        self.params = params
        self._noise = Noise(seed, self.n)
        self._meters_per_count = params.meters_per_count
        self._glitch_prob = params.spurious_count_prob
        self._half_glitch_prob = 0.5 * params.spurious_count_prob
        # Counts per metre of each sensor, drawn once (mouse 1, then mouse 2).
        spread = params.scale_std
        self._counts_per_m1 = (1.0 + spread * self._noise.normal()) / self._meters_per_count
        self._counts_per_m2 = (1.0 + spread * self._noise.normal()) / self._meters_per_count
        # Surface position where tracking started, m.
        self._origin1 = full(self.n, 0.0)
        self._origin2 = full(self.n, 0.0)
        self.reset()
        float_methods(self, self.n, "measure_pair")  # its operations written out on floats

    def reset(self) -> None:
        """Forget all motion: counts return to zero and tracking restarts at the next sample."""
        n = self.n
        self._base1 = full(n, 0.0)  # counts when tracking started (+ glitches)
        self._base2 = full(n, 0.0)
        self._counts1 = full(n, 0.0)  # cumulative counts (whole numbers as float)
        self._counts2 = full(n, 0.0)
        self._glitches1 = full(n, 0.0)
        self._glitches2 = full(n, 0.0)
        self._started = False

    def counts(self) -> np.ndarray:
        """Cumulative integer counts (int64), shape ``(n, 2)``, or ``(2,)`` in scalar mode."""
        return _pair_array(self._counts1, self._counts2)

    def glitches(self) -> np.ndarray:
        """Cumulative sum of the spurious counts injected so far, shaped as :meth:`counts`."""
        return _pair_array(self._glitches1, self._glitches2)

    @compiled_for_floats
    def measure_pair(self, y1: Value, y2: Value, in_contact: Value) -> tuple[Value, Value]:
        """Poll both sensors of every object once.

        Parameters
        ----------
        y1, y2 : float or array_like of shape (n,)
            True cumulative surface displacement under mouse 1 and mouse 2 along the
            finger's y axis, m (+y along gravity).
        in_contact : bool or array_like of bool, shape () or (n,)
            Whether the sensors see the object's surface (False: lift-off, no counts).

        Returns
        -------
        p1, p2 : float or ndarray of shape (n,)
            Reported cumulative positions of mouse 1 and mouse 2, m: integer counts times
            the count size.

        Raises
        ------
        ValueError
            On a non-finite displacement or a wrong shape; the state is unchanged.
        """
        op = self._op
        if self.n is None:
            y1 = float(y1)
            y2 = float(y2)
            if not (op.isfinite(y1) and op.isfinite(y2)):
                raise ValueError("surface displacements must be finite")
            contact = bool(in_contact)
        else:
            y1, y2, contact = self._arrays(y1, y2, in_contact)
        if not self._started:
            self._origin1 = op.copy(y1)
            self._origin2 = op.copy(y2)
            self._started = True
        base1 = self._base1
        base2 = self._base2
        if not op.all_(contact):
            # Re-anchor: motion up to this sample is not counted, the remainder is dropped.
            self._origin1 = op.where(contact, self._origin1, y1)
            self._origin2 = op.where(contact, self._origin2, y2)
            base1 = op.where(contact, base1, self._counts1)
            base2 = op.where(contact, base2, self._counts2)
        p = self._glitch_prob
        if p > 0.0:
            u1 = self._noise.uniform()
            u2 = self._noise.uniform()
            if op.any_((u1 < p) | (u2 < p)):
                # +1 count with probability p/2, -1 with probability p/2, only in contact.
                half = self._half_glitch_prob
                glitch1 = (1.0 * (u1 < half) - ((u1 >= half) & (u1 < p))) * contact
                glitch2 = (1.0 * (u2 < half) - ((u2 >= half) & (u2 < p))) * contact
                base1 = base1 + glitch1
                base2 = base2 + glitch2
                self._glitches1 = self._glitches1 + glitch1
                self._glitches2 = self._glitches2 + glitch2
        counts1 = op.rint((y1 - self._origin1) * self._counts_per_m1) + base1
        counts2 = op.rint((y2 - self._origin2) * self._counts_per_m2) + base2
        self._base1 = base1
        self._base2 = base2
        self._counts1 = counts1
        self._counts2 = counts2
        return counts1 * self._meters_per_count, counts2 * self._meters_per_count

    def measure(self, surface_m: ArrayLike, in_contact: ArrayLike) -> np.ndarray:
        """Poll both sensors of every object once, both displacements in one array.

        Parameters
        ----------
        surface_m : array_like, shape (n, 2), or (2,) when n is 1 or None
            True cumulative surface displacement under mouse 1 (column 0) and mouse 2
            (column 1), m.
        in_contact : array_like of bool, shape (n,) or ()
            Whether the sensors see the object's surface.

        Returns
        -------
        ndarray, shape like ``surface_m``
            Reported cumulative positions, m (see :meth:`measure_pair`).
        """
        surface = np.asarray(surface_m, dtype=float)
        if self.n is None:
            if surface.shape != (2,):
                raise ValueError(f"surface_m must have shape (2,), got {surface.shape}")
            return np.array(self.measure_pair(surface[0], surface[1], in_contact))
        squeeze = surface.shape == (2,) and self.n == 1
        if squeeze:
            surface = surface.reshape(1, 2)
        if surface.shape != (self.n, 2):
            raise ValueError(f"surface_m must have shape ({self.n}, 2), got {surface.shape}")
        p1, p2 = self.measure_pair(surface[:, 0], surface[:, 1], in_contact)
        out = np.stack([p1, p2], axis=1)
        return out.reshape(2) if squeeze else out

    def _arrays(
        self, y1: ArrayLike, y2: ArrayLike, in_contact: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Array-mode inputs checked: two (n,) float arrays and a () or (n,) bool array."""
        shape = (self.n,)
        y1 = np.asarray(y1, dtype=float)
        y2 = np.asarray(y2, dtype=float)
        if y1.shape != shape or y2.shape != shape:
            raise ValueError(
                f"surface displacements must have shape {shape}, got {y1.shape} and {y2.shape}"
            )
        if not (np.isfinite(y1).all() and np.isfinite(y2).all()):
            raise ValueError("surface displacements must be finite")
        contact = np.asarray(in_contact, dtype=bool)
        if contact.shape not in ((), shape):
            raise ValueError(f"in_contact must have shape () or {shape}, got {contact.shape}")
        return y1, y2, contact


def _pair_array(first: Value, second: Value) -> np.ndarray:
    """Two per-sensor states as int64 columns: (n, 2), or (2,) for floats."""
    return np.stack([np.asarray(first), np.asarray(second)], axis=-1).astype(np.int64)
