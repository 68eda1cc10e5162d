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

Smoothing constant. The thesis gives no value. The default ``alpha = 0.5`` puts the
smoother's -3 dB corner at 115 Hz, above the Butterworth cut-off, so the chain keeps a
42.8 Hz bandwidth, and adds ``(1 - alpha) / alpha = 1`` sample of delay. With the defaults
the chain's low-frequency group delay (:func:`group_delay_s`) is 8.5 ms: 1 ms smoother,
0.5 ms difference, 7.0 ms Butterworth. A smaller ``alpha`` cuts more of the
count-quantisation noise on the velocity of a slow slip and costs delay: ``alpha = 0.2``
gives 11.5 ms and a 31.6 Hz bandwidth.

The chain is linear with unit gain at DC for velocity, so a constant slip reads exactly
after the transient, and :func:`chain_frequency_response` is its exact frequency response.
The first sample after construction or :meth:`SlipFilter.reset` initialises the state
(the smoother starts at that position), so the output starts at 0 without a spike.

One implementation serves one object and many: :class:`SlipFilter` with ``n = None`` works
on Python floats (the filter node, one sample pair at 1 kHz), with ``n`` an int on arrays of
shape ``(n,)`` (the evaluation harness); the streaming recursion is the same lines of code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from grasp_common.arrays import (
    Value,
    all_,
    compiled_for_floats,
    falses,
    float_methods,
    full,
    not_,
    ops,
    where,
)
from grasp_common.constants import MOUSE_RATE_HZ, SENSOR_SEPARATION_M

from .mouse_model import _size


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
    """Compute translational and angular slip velocity from the two sensors' velocities.

    ``v = (v1 + v2) / 2`` (3.28) in m/s and ``w = (v2 - v1) / d`` (3.29) in rad/s. Floats
    give floats; anything else is taken as arrays.
    """
    if not (isinstance(v1, float) and isinstance(v2, float)):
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
    """Filtered slip signals of one sample or of a block.

    From :meth:`SlipFilter.update_pair`: Python floats in scalar mode, arrays of shape
    ``(n,)`` in array mode; from :meth:`SlipFilter.filter`: arrays with a leading time axis.

    Attributes
    ----------
    v1, v2 : float or ndarray
        Sensor 1 and sensor 2 slip velocity, m/s.
    v : float or ndarray
        Translational slip velocity (3.28), m/s.
    w : float or ndarray
        Angular slip velocity (3.29), rad/s.
    distance : float or ndarray
        Integrated translational slip since the last reset, m.
    angle : float or ndarray
        Integrated angular slip since the last reset, rad.
    """

    v1: Value
    v2: Value
    v: Value
    w: Value
    distance: Value
    angle: Value


_STATE_KEYS = ("smoothed", "sos_zi", "distance", "angle", "initialised")


def _sections_step(
    coefficients: list[tuple[float, ...]], state: list[list[Value]], x: Value
) -> Value:
    """One sample through cascaded second-order sections in transposed direct form II.

    ``coefficients`` holds ``(b0, b1, b2, a1, a2)`` of each section (``a0 = 1``), ``state``
    the ``[z0, z1]`` of each section, replaced in place. The operations are those of
    ``scipy.signal.sosfilt``, in the same order, on floats or on arrays.
    """
    # Equal lengths by construction (one state per section); a keyword to zip costs more
    # than the section itself on floats.
    for (b0, b1, b2, a1, a2), z in zip(coefficients, state):  # noqa: B905
        z0, z1 = z
        y = b0 * x + z0
        z[0] = b1 * x - a1 * y + z1
        z[1] = b2 * x - a2 * y
        x = y
    return x


class SlipFilter:
    """Streaming slip filter: smoothing, derivative, 3rd-order 45 Hz Butterworth, (3.28), (3.29).

    Exponential smoothing of each position, time derivative, 3rd-order 45 Hz Butterworth (SOS,
    explicit state), then (3.28), (3.29), and integrated distance and angle.

    For one object on Python floats or for ``n`` objects on arrays, each with two sensors.

    Parameters
    ----------
    params : SlipFilterParams
        Filter parameters.
    n : int or None
        Number of objects; ``None`` is scalar mode (one object, floats in and out).
        :meth:`filter`, :attr:`state` and :meth:`set_state` treat scalar mode as one
        object (the array shapes of ``n = 1``).
    """

    def __init__(self, params: SlipFilterParams = SlipFilterParams(), n: int | None = 1) -> None:
        self.n = _size(n)
        self._op = ops(self.n)  # the element-wise operations for floats or for arrays
        self.params = params
        self.sos = design_lowpass(params)
        self._dt = 1.0 / params.rate_hz
        self._alpha = params.smoothing_alpha
        self._inv_d = 1.0 / params.separation_m
        # (b0, b1, b2, a1, a2) per section as Python floats (fast on floats and arrays).
        self._coef = [tuple(float(c) for c in (s[0], s[1], s[2], s[4], s[5])) for s in self.sos]
        self.reset()
        float_methods(self, self.n, "update_pair")  # its operations written out on floats

    # ----------------------------------------------------------------- state
    def reset(self, objects: ArrayLike | None = None) -> None:
        """Clear the state of all objects, or of ``objects``.

        ``objects`` is a bool mask or indices (array mode only).

        The next sample of a reset object initialises it again.
        """
        n = self.n
        if objects is None:
            self._y1 = full(n, 0.0)  # smoother outputs, also the difference's memory
            self._y2 = full(n, 0.0)
            self._z1 = [[full(n, 0.0), full(n, 0.0)] for _ in self._coef]  # sensor 1 sections
            self._z2 = [[full(n, 0.0), full(n, 0.0)] for _ in self._coef]
            self._distance = full(n, 0.0)
            self._angle = full(n, 0.0)
            self._init = falses(n)
        else:
            if n is None:
                raise ValueError("reset(objects) needs array mode; call reset() in scalar mode")
            keep = np.ones(n, dtype=bool)
            keep[np.asarray(objects)] = False
            self._y1 = where(keep, self._y1, 0.0)
            self._y2 = where(keep, self._y2, 0.0)
            self._z1 = [[where(keep, z, 0.0) for z in pair] for pair in self._z1]
            self._z2 = [[where(keep, z, 0.0) for z in pair] for pair in self._z2]
            self._distance = where(keep, self._distance, 0.0)
            self._angle = where(keep, self._angle, 0.0)
            self._init = self._init & keep
        self._all_init = all_(self._init)

    @property
    def state(self) -> dict[str, np.ndarray]:
        """Copies of the explicit state (scalar mode: the shapes of ``n = 1``).

        ``smoothed`` (n, 2): smoother output, also the difference's memory;
        ``sos_zi`` (n_sections, 2, n, 2): Butterworth section states (scipy ``zi`` layout
        for ``axis=0``); ``distance``, ``angle`` (n,): integrals; ``initialised`` (n,) bool.
        """

        def column(x: Value) -> np.ndarray:
            return np.array(x, dtype=float).reshape(-1)

        def columns(a: Value, b: Value) -> np.ndarray:
            return np.stack([column(a), column(b)], axis=-1)

        return {
            "smoothed": columns(self._y1, self._y2),
            "sos_zi": np.array(
                [
                    [columns(z1, z2) for z1, z2 in zip(s1, s2, strict=True)]
                    for s1, s2 in zip(self._z1, self._z2, strict=True)
                ]
            ),
            "distance": column(self._distance),
            "angle": column(self._angle),
            "initialised": np.array(self._init, dtype=bool).reshape(-1),
        }

    def set_state(self, state: dict) -> None:
        """Restore a state taken from :attr:`state` (validated, copied)."""
        missing = set(_STATE_KEYS) - set(state)
        if missing:
            raise ValueError(f"state is missing {sorted(missing)}")
        m = self._objects
        shapes = {
            "smoothed": (m, 2),
            "sos_zi": (len(self._coef), 2, m, 2),
            "distance": (m,),
            "angle": (m,),
            "initialised": (m,),
        }
        values = {}
        for key, shape in shapes.items():
            value = np.asarray(state[key], dtype=bool if key == "initialised" else float)
            if value.shape != shape:
                raise ValueError(f"state[{key!r}] must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"state[{key!r}] must be finite")
            values[key] = value
        self._store(
            values["smoothed"],
            values["sos_zi"],
            values["distance"],
            values["angle"],
            values["initialised"],
        )

    def _store(
        self,
        smoothed: np.ndarray,
        sos_zi: np.ndarray,
        distance: np.ndarray,
        angle: np.ndarray,
        initialised: np.ndarray,
    ) -> None:
        """Take the state from arrays in the layout of :attr:`state` (copied)."""
        if self.n is None:

            def unpack(x: np.ndarray) -> Value:
                return float(x[0])

            self._init = bool(initialised[0])
        else:

            def unpack(x: np.ndarray) -> Value:
                return np.array(x, dtype=float)

            self._init = np.array(initialised, dtype=bool)
        self._y1 = unpack(smoothed[:, 0])
        self._y2 = unpack(smoothed[:, 1])
        self._z1 = [[unpack(z[:, 0]) for z in section] for section in sos_zi]
        self._z2 = [[unpack(z[:, 1]) for z in section] for section in sos_zi]
        self._distance = unpack(distance)
        self._angle = unpack(angle)
        self._all_init = all_(self._init)

    @property
    def _objects(self) -> int:
        """Number of objects in the array layouts: 1 in scalar mode."""
        return 1 if self.n is None else self.n

    # ----------------------------------------------------------------- input checks
    def _positions(self, positions_m: ArrayLike, block: bool) -> tuple[np.ndarray, bool]:
        x = np.asarray(positions_m, dtype=float)
        m = self._objects
        lead = x.shape[:1] if block else ()
        squeeze = m == 1 and x.shape == (*lead, 2)
        if squeeze:
            x = x.reshape(*lead, 1, 2)
        if x.shape[len(lead) :] != (m, 2) or (block and x.ndim != 3):
            want = "(T, n, 2) or (T, 2)" if block else "(n, 2) or (2,)"
            raise ValueError(
                f"positions_m must have shape {want} with n={m}, got {np.shape(positions_m)}"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError("positions_m must be finite")
        return x, squeeze

    def _vector(self, y: ArrayLike) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if y.shape != (self.n,):
            raise ValueError(f"positions must have shape ({self.n},), got {y.shape}")
        if not np.isfinite(y).all():
            raise ValueError("positions must be finite")
        return y

    # ----------------------------------------------------------------- filtering
    @compiled_for_floats
    def update_pair(self, y1: Value, y2: Value, dt: float | None = None) -> SlipEstimate:
        """Filter one sample of both sensors' cumulative positions.

        Parameters
        ----------
        y1, y2 : float or array_like of shape (n,)
            Cumulative positions of sensor 1 and sensor 2, m.
        dt : float or None
            Time since the previous sample, s, used by the derivative and the integrals
            (``None``: nominal ``1 / rate_hz``). The Butterworth always runs at the nominal
            rate.

        Returns
        -------
        SlipEstimate
            Python floats in scalar mode, new arrays of shape ``(n,)`` in array mode.

        Raises
        ------
        ValueError
            On a wrong shape, a non-finite sample or a bad ``dt``; the state is unchanged.
        """
        op = self._op
        if self.n is None:
            y1 = float(y1)
            y2 = float(y2)
            if not (op.isfinite(y1) and op.isfinite(y2)):
                raise ValueError("positions must be finite")
        else:
            y1 = self._vector(y1)
            y2 = self._vector(y2)
        if dt is None:
            dt = self._dt
        else:
            dt = float(dt)
            if not (math.isfinite(dt) and dt > 0):
                raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        if not self._all_init:
            # The first sample of an object starts its smoother there: output 0, no spike.
            self._y1 = op.where(self._init, self._y1, y1)
            self._y2 = op.where(self._init, self._y2, y2)
            self._init = not_(falses(self.n))
            self._all_init = True
        # Smoother y_k = y_{k-1} + alpha (x_k - y_{k-1}), then the backward difference.
        alpha = self._alpha
        step1 = (y1 - self._y1) * alpha
        step2 = (y2 - self._y2) * alpha
        self._y1 = self._y1 + step1
        self._y2 = self._y2 + step2
        # Butterworth of each sensor's velocity, then (3.28), (3.29) and the integrals.
        v1 = _sections_step(self._coef, self._z1, step1 / dt)
        v2 = _sections_step(self._coef, self._z2, step2 / dt)
        v = 0.5 * (v1 + v2)
        w = (v2 - v1) * self._inv_d
        distance = self._distance + v * dt
        angle = self._angle + w * dt
        self._distance = distance
        self._angle = angle
        return SlipEstimate(v1, v2, v, w, op.copy(distance), op.copy(angle))

    def update(self, positions_m: ArrayLike, dt: float | None = None) -> SlipEstimate:
        """Filter one sample given as one array (see :meth:`update_pair`).

        Parameters
        ----------
        positions_m : array_like, shape (n, 2), or (2,) when n is 1 or None
            Cumulative positions of sensor 1 (column 0) and sensor 2 (column 1), m.
        dt : float or None
            Time since the previous sample, s (``None``: nominal).

        Returns
        -------
        SlipEstimate
            Arrays of shape ``(n,)``, 0-d for a ``(2,)`` input; floats in scalar mode.
        """
        x, squeeze = self._positions(positions_m, block=False)
        if self.n is None:
            return self.update_pair(x[0, 0], x[0, 1], dt)
        est = self.update_pair(x[:, 0], x[:, 1], dt)
        if squeeze:
            est = SlipEstimate(*(a.reshape(()) for a in _fields(est)))
        return est

    def filter(self, positions_m: ArrayLike, dt: ArrayLike | None = None) -> SlipEstimate:
        """Filter a block of samples; identical to calling :meth:`update` on each in turn.

        Parameters
        ----------
        positions_m : array_like, shape (T, n, 2), or (T, 2) when n is 1 or None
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
        m = self._objects
        if dt is None:
            steps = np.full(T, self._dt)
        else:
            steps = np.broadcast_to(np.asarray(dt, dtype=float), (T,)).copy()
            if not (np.all(np.isfinite(steps)) and np.all(steps > 0)):
                raise ValueError("dt must be finite and > 0")
        if T == 0:
            empty = np.zeros((0, m))
            est = SlipEstimate(*(empty.copy() for _ in range(6)))
        else:
            state = self.state
            # A fresh object's smoother starts at its first sample.
            smoothed = np.where(state["initialised"][:, None], state["smoothed"], x[0])
            # The smoother runs relative to its current output, so its initial state is 0.
            a = self._alpha
            y_rel = signal.lfilter([a], [1.0, -(1.0 - a)], x - smoothed, axis=0)
            u = np.diff(y_rel, axis=0, prepend=0.0) / steps[:, None, None]
            vel, zf = signal.sosfilt(self.sos, u, axis=0, zi=state["sos_zi"])
            v1 = vel[:, :, 0]
            v2 = vel[:, :, 1]
            v = 0.5 * (v1 + v2)
            w = (v2 - v1) * self._inv_d
            distance = np.add.accumulate(
                np.concatenate([state["distance"][None], v * steps[:, None]]), axis=0
            )[1:]
            angle = np.add.accumulate(
                np.concatenate([state["angle"][None], w * steps[:, None]]), axis=0
            )[1:]
            self._store(smoothed + y_rel[-1], zf, distance[-1], angle[-1], np.ones(m, bool))
            est = SlipEstimate(v1.copy(), v2.copy(), v, w, distance, angle)
        if squeeze:
            est = SlipEstimate(*(arr.reshape(T) for arr in _fields(est)))
        return est


def _fields(est: SlipEstimate) -> tuple[Value, ...]:
    return (est.v1, est.v2, est.v, est.w, est.distance, est.angle)
