"""FlexiForce A201 force sensor model (thesis ch. 3, "Force Sensor").

The prototype reads a FlexiForce A201 (0-111 N) through a FlexiForce adapter on a Phidget
InterfaceKit 8/8/8 at 62.5 Hz and converts the voltage to force with a fitted calibration
curve. This module models that chain and provides the nominal calibration:

* **Sensor.** The FSR's conductance grows with force as a power law,
  ``G(F) = G_fs * (F / F_fs) ** n``; ``n < 1`` is the sub-linear response that the thesis'
  plastic disc only partly removes.
* **Adapter.** An inverting op-amp stage (the drive circuit recommended for FlexiForce
  sensors) gives an output proportional to conductance. Its gain is trimmed so the rated
  full scale ``F_fs`` spans the ADC input range, so

  ``V(F) = V_fs * (F / F_fs) ** n``,  ``F(V) = F_fs * (V / V_fs) ** (1 / n)``,

  with ``V_fs = supply_v``. The curve is monotonic, non-linear and saturates at full scale:
  an over-range load drives the amplifier into its upper rail, no load leaves it at the
  lower rail. A railed amplifier is quiet, so rail readings carry no noise.
* **ADC.** Ratiometric, ``adc_bits`` bits over ``0..supply_v`` (the InterfaceKit 8/8/8's
  analog inputs are 10-bit), with white voltage noise ``noise_std_v`` before conversion.

Because the curve is a power law, one ADC code is a smaller force step at light loads than at
heavy ones (:func:`force_resolution`): with the defaults about 0.06 N at 1 N, 0.09 N at
10 N and 0.13 N near full scale. Creep, hysteresis and temperature drift are not modelled.

One implementation serves one object and many: the functions take a float or an array and
return the same kind, and :class:`FsrModel` with ``n = None`` works on Python floats (a
driver node sampling one sensor), with ``n`` an int on arrays of shape ``(n,)`` (the
evaluation harness), with the same numbers for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from grasp_common.arrays import Noise, Value, clamp, rint
from grasp_common.constants import FSR_FULL_SCALE_N as FULL_SCALE_N
from grasp_common.constants import FSR_RATE_HZ

"""Sampling rate of the thesis' Phidget interface, Hz."""


@dataclass(frozen=True)
class FsrParams:
    """Parameters of the FSR measurement chain.

    Attributes
    ----------
    full_scale_n : float
        Rated full-scale force ``F_fs``, N; it maps to the top ADC code.
    rate_hz : float
        Sampling rate, Hz (the caller schedules samples; kept here for nodes and docs).
    supply_v : float
        Ratiometric reference of the ADC and full-scale adapter output ``V_fs``, V.
    exponent : float
        Power-law exponent ``n`` of conductance versus force (``n = 1`` is linear).
        0.85 is a representative sub-linear value; a fitted calibration replaces it.
    adc_bits : int
        ADC resolution in bits: 10 for the InterfaceKit 8/8/8 analog inputs.
    noise_std_v : float
        Standard deviation of white voltage noise at the ADC input, V (2 mV, about
        0.4 LSB at 10 bits, so the noise dithers the quantisation).
    """

    full_scale_n: float = FULL_SCALE_N
    rate_hz: float = FSR_RATE_HZ
    supply_v: float = 5.0
    exponent: float = 0.85
    adc_bits: int = 10
    noise_std_v: float = 2.0e-3

    def __post_init__(self) -> None:
        for name in ("full_scale_n", "rate_hz", "supply_v", "exponent"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"FsrParams.{name} must be finite and > 0, got {value!r}")
        if isinstance(self.adc_bits, bool) or not isinstance(self.adc_bits, int | np.integer):
            raise ValueError(f"FsrParams.adc_bits must be an integer, got {self.adc_bits!r}")
        if not 1 <= self.adc_bits <= 24:
            raise ValueError(f"FsrParams.adc_bits must be in 1..24, got {self.adc_bits}")
        if not (np.isfinite(self.noise_std_v) and self.noise_std_v >= 0):
            raise ValueError(
                f"FsrParams.noise_std_v must be finite and >= 0, got {self.noise_std_v!r}"
            )

    @property
    def max_code(self) -> int:
        """Top ADC code, ``2**adc_bits - 1``; it reads as full scale."""
        return (1 << self.adc_bits) - 1

    @property
    def lsb_v(self) -> float:
        """Voltage of one ADC code, V."""
        return self.supply_v / self.max_code


def _finite(values: ArrayLike, name: str) -> Value:
    """Return ``values`` as a float or a float array, checked finite.

    A float for a Python or NumPy number, a float array for anything else.
    """
    if isinstance(values, float | int | np.number):
        value = float(values)
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite")
        return value
    array = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def _curve(force: Value, params: FsrParams) -> Value:
    """``V(F) = V_fs * (F / F_fs) ** n`` with F clipped to the rails; no input checks."""
    force = clamp(force, 0.0, params.full_scale_n)
    return params.supply_v * (force / params.full_scale_n) ** params.exponent


def _calibration(voltage: Value, params: FsrParams) -> Value:
    """``F(V) = F_fs * (V / V_fs) ** (1 / n)`` with V clipped to the span; no input checks."""
    voltage = clamp(voltage, 0.0, params.supply_v)
    return params.full_scale_n * (voltage / params.supply_v) ** (1.0 / params.exponent)


def force_to_voltage(force_n: ArrayLike, params: FsrParams = FsrParams()) -> Value:
    """Noise-free adapter output ``V(F) = V_fs * (F / F_fs) ** n``.

    Forces are clipped to ``[0, full_scale_n]`` (the amplifier's rails), so the output lies
    in ``[0, supply_v]``. A number gives a float, an array or sequence an array.
    Non-finite input raises ``ValueError``.
    """
    return _curve(_finite(force_n, "force_n"), params)


def voltage_to_force(voltage_v: ArrayLike, params: FsrParams = FsrParams()) -> Value:
    """Nominal calibration ``F(V) = F_fs * (V / V_fs) ** (1 / n)``.

    The inverse of :func:`force_to_voltage`.

    Voltages are clipped to the calibrated span ``[0, supply_v]``, so the result lies in
    ``[0, full_scale_n]``. A number gives a float, an array or sequence an array.
    Non-finite input raises ``ValueError``.
    """
    return _calibration(_finite(voltage_v, "voltage_v"), params)


def force_resolution(force_n: ArrayLike, params: FsrParams = FsrParams()) -> Value:
    """Force step of one ADC code at the given force, N (a float for a number).

    The difference of the calibration between the voltages half a code above and below
    ``V(F)``; it grows with force because the curve flattens (``dF/dV = F / (n V)``).
    At the rails only the half code inside the range counts.
    """
    voltage = force_to_voltage(force_n, params)
    half = 0.5 * params.lsb_v
    return _calibration(voltage + half, params) - _calibration(voltage - half, params)


@dataclass
class FsrReading:
    """One FSR sample per object.

    Python floats and a bool in scalar mode, arrays of shape ``(n,)`` in array mode.

    Attributes
    ----------
    force_n : float or ndarray
        Calibrated force, N, in ``[0, full_scale_n]``.
    voltage_v : float or ndarray
        Quantised voltage, V (ADC code times ``lsb_v``).
    saturated : bool or ndarray of bool
        True where the reading is at the top ADC code (force at or above full scale).
    """

    force_n: Value
    voltage_v: Value
    saturated: Value


class FsrModel:
    """FSR measurement chain for one object or ``n``: curve -> noise -> ADC -> calibration.

    Stateless apart from its random streams; the caller decides when to sample
    (every 16 ms for the thesis' 62.5 Hz).

    Parameters
    ----------
    params : FsrParams
        Sensor, adapter and ADC parameters.
    n : int or None
        Number of objects measured per call; ``None`` is scalar mode (one object, floats).
    seed : int or None
        Seed of the per-object noise streams (:class:`grasp_common.arrays.Noise`;
        ``None``: fresh entropy). A scalar model draws the numbers of object 0 of an array
        model with the same seed.
    """

    def __init__(self, params: FsrParams = FsrParams(), n: int | None = 1, seed: int | None = None):
        if n is not None and (isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1):
            raise ValueError(f"n must be None or a positive integer, got {n!r}")
        self.params = params
        self.n = None if n is None else int(n)
        self._noise = Noise(seed, self.n)
        self._noise_std_v = params.noise_std_v
        self._lsb_v = params.lsb_v
        self._max_code = float(params.max_code)

    def measure(self, true_force_n: ArrayLike) -> FsrReading:
        """Sample the sensor once for every object.

        Parameters
        ----------
        true_force_n : float, or array_like of shape () or (n,) in array mode
            True normal force on the sensor, N. Values at or above full scale rail the
            adapter (read as full scale, flagged saturated); values at or below 0 read 0.

        Returns
        -------
        FsrReading
            Floats (and a bool) in scalar mode, arrays of shape ``(n,)`` in array mode.
        """
        p = self.params
        if self.n is None:
            force = float(true_force_n)
            if not math.isfinite(force):
                raise ValueError("true_force_n must be finite")
        else:
            force = np.asarray(true_force_n, dtype=float)
            if force.shape not in ((), (self.n,)):
                raise ValueError(
                    f"true_force_n must have shape () or ({self.n},), got {force.shape}"
                )
            if not np.all(np.isfinite(force)):
                raise ValueError("true_force_n must be finite")
            force = np.broadcast_to(force, (self.n,))
        voltage = _curve(force, p)
        if self._noise_std_v > 0:
            # A railed amplifier is quiet: noise only inside the range.
            in_range = (force > 0.0) & (force < p.full_scale_n)
            voltage = voltage + in_range * (self._noise_std_v * self._noise.normal())
        max_code = self._max_code
        code = clamp(rint(voltage / self._lsb_v), 0.0, max_code)
        voltage_q = p.supply_v * (code / max_code)
        return FsrReading(_calibration(voltage_q, p), voltage_q, code >= max_code)
