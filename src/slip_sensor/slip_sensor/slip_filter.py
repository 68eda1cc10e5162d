"""Streaming slip-velocity filter (thesis ch. 3, "Slip Sensors", (3.28), (3.29)).

Each laser mouse's cumulative position goes through the chain of the thesis:

1. exponential smoothing ``y_k = y_{k-1} + alpha * (x_k - y_{k-1})``;
2. time derivative ``d_k = (y_k - y_{k-1}) / dt_k`` (backward difference, actual ``dt``);
3. third-order low-pass Butterworth at 45 Hz, second-order sections in transposed direct
   form II with explicit state, run at the nominal rate;

giving ``v1`` and ``v2``, then the translational and angular slip velocities

``v = (v1 + v2) / 2``  (3.28),    ``w = (v2 - v1) / d``  (3.29),

with ``d = 35 mm``, and their integrals: slip distance ``sum(v * dt)`` and slip angle
``sum(w * dt)`` (signed, since the last reset).

Sign conventions: +y points along gravity, so ``v > 0`` means the object slips down
relative to the finger. Mouse 2 is on the side of the object's centre of mass, so a
rotation that lowers the centre of mass gives ``v2 > v1`` and ``w > 0``.

Smoothing constant. The thesis gives no value. The default ``alpha = 0.2`` puts the
smoother's -3 dB corner at 35.7 Hz, just below the Butterworth cut-off, so the chain keeps
a 31.6 Hz bandwidth; it cuts the count-quantisation noise on the velocity of a slow slip by
30-50 % (see the README) while adding only ``(1 - alpha) / alpha = 4`` samples of delay.
With the defaults the chain's low-frequency group delay (:func:`group_delay_s`) is 11.5 ms:
4 ms smoother, 0.5 ms difference, 7.0 ms Butterworth.

The chain is linear with unit gain at DC for velocity, so a constant slip reads exactly
after the transient, and :func:`chain_frequency_response` is its exact frequency response.
The first sample after construction or :meth:`SlipFilter.reset` initialises the state
(the smoother starts at that position), so the output starts at 0 without a spike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from .mouse_model import MOUSE_RATE_HZ, SENSOR_SEPARATION_M


@dataclass(frozen=True)
class SlipFilterParams:
    """Parameters of the slip filter chain.

    Attributes
    ----------
    rate_hz : float
        Nominal sample rate, Hz; the Butterworth is designed for it.
    smoothing_alpha : float
        Exponential smoothing constant in (0, 1]; 1 disables smoothing.
    cutoff_hz : float
        Butterworth cut-off (-3 dB) frequency, Hz; below ``rate_hz / 2``.
    order : int
        Butterworth order.
    separation_m : float
        Distance ``d`` between the two sensors, m ((3.29)).
    """

    rate_hz: float = MOUSE_RATE_HZ
    smoothing_alpha: float = 0.5
    cutoff_hz: float = 45.0
    order: int = 3
    separation_m: float = SENSOR_SEPARATION_M

    def __post_init__(self) -> None:
        for name in ("rate_hz", "cutoff_hz", "separation_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"SlipFilterParams.{name} must be finite and > 0, got {value!r}")
        if not 0.0 < self.smoothing_alpha <= 1.0:
            raise ValueError(
                f"SlipFilterParams.smoothing_alpha must be in (0, 1], got {self.smoothing_alpha!r}"
            )
        if self.cutoff_hz >= 0.5 * self.rate_hz:
            raise ValueError(
                f"SlipFilterParams.cutoff_hz ({self.cutoff_hz}) must be below the Nyquist "
                f"frequency ({0.5 * self.rate_hz})"
            )
        if isinstance(self.order, bool) or not isinstance(self.order, int | np.integer):
            raise ValueError(f"SlipFilterParams.order must be an integer, got {self.order!r}")
        if not 1 <= self.order <= 12:
            raise ValueError(f"SlipFilterParams.order must be in 1..12, got {self.order}")


def design_lowpass(params: SlipFilterParams) -> np.ndarray:
    """Butterworth low-pass in second-order sections, shape ``(n_sections, 6)``."""
    return signal.butter(params.order, params.cutoff_hz, fs=params.rate_hz, output="sos")


def slip_velocities(
    v1: ArrayLike, v2: ArrayLike, separation_m: float = SENSOR_SEPARATION_M
) -> tuple[np.ndarray, np.ndarray]:
    """Translational and angular slip velocity from the two sensors' velocities.

    ``v = (v1 + v2) / 2`` (3.28) in m/s and ``w = (v2 - v1) / d`` (3.29) in rad/s.
    """
    v1 = np.asarray(v1, dtype=float)
    v2 = np.asarray(v2, dtype=float)
    return 0.5 * (v1 + v2), (v2 - v1) / separation_m


def _dc_group_delay_samples(b: np.ndarray, a: np.ndarray) -> float:
    """Group delay at DC of B(z)/A(z) in samples: first moments of the coefficients."""
    k_b = np.arange(b.size)
    k_a = np.arange(a.size)
    return float(k_b @ b / b.sum() - k_a @ a / a.sum())


def group_delay_s(params: SlipFilterParams = SlipFilterParams()) -> float:
    """Low-frequency group delay of the whole chain (position in, velocity out), s.

    Sum of the smoother's ``(1 - alpha) / alpha`` samples, the backward difference's half
    sample and the Butterworth's DC group delay. A slowly varying slip velocity is reported
    this much late; the integrated slip distance lags the true displacement by half a
    sample less (the rectangular sum undoes the difference exactly).
    """
    alpha = params.smoothing_alpha
    samples = (1.0 - alpha) / alpha + 0.5
    for section in design_lowpass(params):
        samples += _dc_group_delay_samples(section[:3], section[3:])
    return samples / params.rate_hz


def chain_frequency_response(
    freqs_hz: ArrayLike, params: SlipFilterParams = SlipFilterParams()
) -> np.ndarray:
    """Complex frequency response of the chain, velocity per position (1/s).

    The product of smoother, backward difference (at the nominal rate) and Butterworth.
    """
    f = np.asarray(freqs_hz, dtype=float)
    alpha = params.smoothing_alpha
    z_inv = np.exp(-2j * np.pi * f / params.rate_hz)
    smoother = alpha / (1.0 - (1.0 - alpha) * z_inv)
    difference = (1.0 - z_inv) * params.rate_hz
    _, butter = signal.sosfreqz(design_lowpass(params), worN=f, fs=params.rate_hz)
    return smoother * difference * butter


@dataclass
class SlipEstimate:
    """Filtered slip signals; each array has the input's shape without the last axis.

    Attributes
    ----------
    v1, v2 : ndarray
        Sensor 1 and sensor 2 slip velocity, m/s.
    v : ndarray
        Translational slip velocity (3.28), m/s.
    w : ndarray
        Angular slip velocity (3.29), rad/s.
    distance : ndarray
        Integrated translational slip since the last reset, m.
    angle : ndarray
        Integrated angular slip since the last reset, rad.
    """

    v1: np.ndarray
    v2: np.ndarray
    v: np.ndarray
    w: np.ndarray
    distance: np.ndarray
    angle: np.ndarray


_STATE_KEYS = ("smoothed", "sos_zi", "distance", "angle", "initialised")


class SlipFilter:
    """Streaming: exponential smoothing of each position, time derivative, 3rd-order 45 Hz
    Butterworth (SOS, explicit state), then (3.28), (3.29), and integrated distance and angle.

    Vectorised over ``n`` objects, each with two sensors.

    Parameters
    ----------
    params : SlipFilterParams
        Filter parameters.
    n : int
        Number of objects.
    """

    def __init__(self, params: SlipFilterParams = SlipFilterParams(), n: int = 1) -> None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        self.params = params
        self.n = int(n)
        self.sos = design_lowpass(params)
        self._dt = 1.0 / params.rate_hz
        self._alpha = params.smoothing_alpha
        self._inv_d = 1.0 / params.separation_m
        # (b0, b1, b2, a1, a2) per section as Python floats (fast scalar * array).
        self._coef = [tuple(float(c) for c in (s[0], s[1], s[2], s[4], s[5])) for s in self.sos]
        shape = (self.n, 2)
        self._y = np.zeros(shape)
        self._zi = np.zeros((len(self.sos), 2, *shape))
        self._distance = np.zeros(self.n)
        self._angle = np.zeros(self.n)
        self._init = np.zeros(self.n, dtype=bool)
        self._all_init = False
        # Work buffers of update().
        self._u = np.zeros(shape)
        self._o = np.zeros(shape)
        self._t = np.zeros(shape)

    # ----------------------------------------------------------------- state
    def reset(self, objects: ArrayLike | None = None) -> None:
        """Clear the state of all objects, or of ``objects`` (bool mask or indices).

        The next sample of a reset object initialises it again.
        """
        sel = slice(None) if objects is None else np.asarray(objects)
        self._y[sel] = 0.0
        self._zi[:, :, sel] = 0.0
        self._distance[sel] = 0.0
        self._angle[sel] = 0.0
        self._init[sel] = False
        self._all_init = bool(self._init.all())

    @property
    def state(self) -> dict[str, np.ndarray]:
        """Copies of the explicit state.

        ``smoothed`` (n, 2): smoother output, also the difference's memory;
        ``sos_zi`` (n_sections, 2, n, 2): Butterworth section states (scipy ``zi`` layout
        for ``axis=0``); ``distance``, ``angle`` (n,): integrals; ``initialised`` (n,) bool.
        """
        return {
            "smoothed": self._y.copy(),
            "sos_zi": self._zi.copy(),
            "distance": self._distance.copy(),
            "angle": self._angle.copy(),
            "initialised": self._init.copy(),
        }

    def set_state(self, state: dict) -> None:
        """Restore a state taken from :attr:`state` (validated, copied)."""
        missing = set(_STATE_KEYS) - set(state)
        if missing:
            raise ValueError(f"state is missing {sorted(missing)}")
        shapes = {
            "smoothed": self._y.shape,
            "sos_zi": self._zi.shape,
            "distance": self._distance.shape,
            "angle": self._angle.shape,
            "initialised": self._init.shape,
        }
        values = {}
        for key, shape in shapes.items():
            value = np.asarray(state[key], dtype=bool if key == "initialised" else float)
            if value.shape != shape:
                raise ValueError(f"state[{key!r}] must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"state[{key!r}] must be finite")
            values[key] = value
        self._y[...] = values["smoothed"]
        self._zi[...] = values["sos_zi"]
        self._distance[...] = values["distance"]
        self._angle[...] = values["angle"]
        self._init[...] = values["initialised"]
        self._all_init = bool(self._init.all())

    # ----------------------------------------------------------------- input checks
    def _positions(self, positions_m: ArrayLike, block: bool) -> tuple[np.ndarray, bool]:
        x = np.asarray(positions_m, dtype=float)
        lead = x.shape[:1] if block else ()
        squeeze = self.n == 1 and x.shape == (*lead, 2)
        if squeeze:
            x = x.reshape(*lead, 1, 2)
        if x.shape[len(lead) :] != (self.n, 2) or (block and x.ndim != 3):
            want = "(T, n, 2) or (T, 2)" if block else "(n, 2) or (2,)"
            raise ValueError(
                f"positions_m must have shape {want} with n={self.n}, got {np.shape(positions_m)}"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError("positions_m must be finite")
        return x, squeeze

    def _step(self, dt: float | None) -> float:
        if dt is None:
            return self._dt
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        return dt

    def _initialise(self, x0: np.ndarray) -> None:
        fresh = ~self._init
        self._y[fresh] = x0[fresh]
        self._init[...] = True
        self._all_init = True

    # ----------------------------------------------------------------- filtering
    def update(self, positions_m: ArrayLike, dt: float | None = None) -> SlipEstimate:
        """Filter one sample of both sensors' cumulative positions.

        Parameters
        ----------
        positions_m : array_like, shape (n, 2) or (2,) when n == 1
            Cumulative positions of sensor 1 and sensor 2, m.
        dt : float or None
            Time since the previous sample, s, used by the derivative and the integrals
            (``None``: nominal ``1 / rate_hz``). The Butterworth always runs at the nominal
            rate.

        Returns
        -------
        SlipEstimate
            Arrays of shape ``(n,)``, or 0-d for a ``(2,)`` input.

        Raises
        ------
        ValueError
            On a wrong shape, a non-finite sample or a bad ``dt``; the state is unchanged.
        """
        x_in, squeeze = self._positions(positions_m, block=False)
        dt = self._step(dt)
        if not self._all_init:
            self._initialise(x_in)
        u, o, t, y = self._u, self._o, self._t, self._y
        # Smoother y_k = y_{k-1} + alpha (x_k - y_{k-1}), then the backward difference.
        np.subtract(x_in, y, out=u)
        u *= self._alpha
        y += u
        u /= dt
        # Butterworth, transposed direct form II per section.
        for (b0, b1, b2, a1, a2), (z0, z1) in zip(self._coef, self._zi, strict=True):
            np.multiply(u, b0, out=o)
            o += z0
            np.multiply(u, b1, out=z0)
            np.multiply(o, a1, out=t)
            z0 -= t
            z0 += z1
            np.multiply(u, b2, out=z1)
            np.multiply(o, a2, out=t)
            z1 -= t
            u, o = o, u
        v1 = u[:, 0].copy()
        v2 = u[:, 1].copy()
        v = 0.5 * (v1 + v2)
        w = (v2 - v1) * self._inv_d
        self._distance += v * dt
        self._angle += w * dt
        est = SlipEstimate(v1, v2, v, w, self._distance.copy(), self._angle.copy())
        if squeeze:
            est = SlipEstimate(*(a.reshape(()) for a in _fields(est)))
        return est

    def filter(self, positions_m: ArrayLike, dt: ArrayLike | None = None) -> SlipEstimate:
        """Filter a block of samples; identical to calling :meth:`update` on each in turn.

        Parameters
        ----------
        positions_m : array_like, shape (T, n, 2) or (T, 2) when n == 1
            Cumulative positions, oldest first, m.
        dt : float, array_like of shape (T,), or None
            Time since the previous sample for each sample (``None``: nominal).

        Returns
        -------
        SlipEstimate
            Arrays of shape ``(T, n)``, or ``(T,)`` for a ``(T, 2)`` input.
        """
        x, squeeze = self._positions(positions_m, block=True)
        T = x.shape[0]
        if dt is None:
            steps = np.full(T, self._dt)
        else:
            steps = np.broadcast_to(np.asarray(dt, dtype=float), (T,)).copy()
            if not (np.all(np.isfinite(steps)) and np.all(steps > 0)):
                raise ValueError("dt must be finite and > 0")
        if T == 0:
            empty = np.zeros((0, self.n))
            est = SlipEstimate(*(empty.copy() for _ in range(6)))
        else:
            if not self._all_init:
                self._initialise(x[0])
            # The smoother runs relative to its current output, so its initial state is 0.
            a = self._alpha
            y_rel = signal.lfilter([a], [1.0, -(1.0 - a)], x - self._y, axis=0)
            u = np.diff(y_rel, axis=0, prepend=0.0) / steps[:, None, None]
            vel, zf = signal.sosfilt(self.sos, u, axis=0, zi=self._zi)
            v1 = vel[:, :, 0]
            v2 = vel[:, :, 1]
            v = 0.5 * (v1 + v2)
            w = (v2 - v1) * self._inv_d
            distance = np.add.accumulate(
                np.concatenate([self._distance[None], v * steps[:, None]]), axis=0
            )[1:]
            angle = np.add.accumulate(
                np.concatenate([self._angle[None], w * steps[:, None]]), axis=0
            )[1:]
            self._y += y_rel[-1]
            self._zi[...] = zf
            self._distance[...] = distance[-1]
            self._angle[...] = angle[-1]
            est = SlipEstimate(v1.copy(), v2.copy(), v, w, distance, angle)
        if squeeze:
            est = SlipEstimate(*(arr.reshape(T) for arr in _fields(est)))
        return est


def _fields(est: SlipEstimate) -> tuple[np.ndarray, ...]:
    return (est.v1, est.v2, est.v, est.w, est.distance, est.angle)
