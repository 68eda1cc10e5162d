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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

FULL_SCALE_N = 111.0
"""FlexiForce A201 rated range, N (0-111 N version used in the thesis)."""

FSR_RATE_HZ = 62.5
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


def _finite_array(values: ArrayLike, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def force_to_voltage(force_n: ArrayLike, params: FsrParams = FsrParams()) -> np.ndarray:
    """Noise-free adapter output ``V(F) = V_fs * (F / F_fs) ** n``.

    Forces are clipped to ``[0, full_scale_n]`` (the amplifier's rails), so the output lies
    in ``[0, supply_v]``. Non-finite input raises ``ValueError``.
    """
    force = np.clip(_finite_array(force_n, "force_n"), 0.0, params.full_scale_n)
    return params.supply_v * (force / params.full_scale_n) ** params.exponent


def voltage_to_force(voltage_v: ArrayLike, params: FsrParams = FsrParams()) -> np.ndarray:
    """Nominal calibration ``F(V) = F_fs * (V / V_fs) ** (1 / n)``, the inverse of
    :func:`force_to_voltage`.

    Voltages are clipped to the calibrated span ``[0, supply_v]``, so the result lies in
    ``[0, full_scale_n]``. Non-finite input raises ``ValueError``.
    """
    voltage = np.clip(_finite_array(voltage_v, "voltage_v"), 0.0, params.supply_v)
    return params.full_scale_n * (voltage / params.supply_v) ** (1.0 / params.exponent)


def force_resolution(force_n: ArrayLike, params: FsrParams = FsrParams()) -> np.ndarray:
    """Force step of one ADC code at the given force, N.

    The difference of the calibration between the voltages half a code above and below
    ``V(F)``; it grows with force because the curve flattens (``dF/dV = F / (n V)``).
    At the rails only the half code inside the range counts.
    """
    voltage = force_to_voltage(force_n, params)
    half = 0.5 * params.lsb_v
    return voltage_to_force(voltage + half, params) - voltage_to_force(voltage - half, params)


@dataclass
class FsrReading:
    """One FSR sample per object.

    Attributes
    ----------
    force_n : ndarray
        Calibrated force, N, in ``[0, full_scale_n]``.
    voltage_v : ndarray
        Quantised voltage, V (ADC code times ``lsb_v``).
    saturated : ndarray of bool
        True where the reading is at the top ADC code (force at or above full scale).
    """

    force_n: np.ndarray
    voltage_v: np.ndarray
    saturated: np.ndarray


class FsrModel:
    """FSR measurement chain for ``n`` objects: curve -> noise -> ADC -> calibration.

    Stateless apart from its random generator; the caller decides when to sample
    (every 16 ms for the thesis' 62.5 Hz).

    Parameters
    ----------
    params : FsrParams
        Sensor, adapter and ADC parameters.
    n : int
        Number of objects measured per call.
    seed : int or None
        Seed of the noise generator (``None``: fresh entropy).
    """

    def __init__(self, params: FsrParams = FsrParams(), n: int = 1, seed: int | None = None):
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        self.params = params
        self.n = int(n)
        self._rng = np.random.default_rng(seed)

    def measure(self, true_force_n: ArrayLike) -> FsrReading:
        """Sample the sensor once for every object.

        Parameters
        ----------
        true_force_n : array_like, shape () or (n,)
            True normal force on the sensor, N. Values at or above full scale rail the
            adapter (read as full scale, flagged saturated); values at or below 0 read 0.

        Returns
        -------
        FsrReading
            Arrays of shape ``(n,)``.
        """
        p = self.params
        force = _finite_array(true_force_n, "true_force_n")
        if force.shape not in ((), (self.n,)):
            raise ValueError(f"true_force_n must have shape () or ({self.n},), got {force.shape}")
        force = np.broadcast_to(force, (self.n,))
        voltage = force_to_voltage(force, p)
        if p.noise_std_v > 0:
            in_range = (force > 0.0) & (force < p.full_scale_n)
            voltage = voltage + in_range * (p.noise_std_v * self._rng.standard_normal(self.n))
        code = np.clip(np.rint(voltage / p.lsb_v), 0, p.max_code)
        voltage_q = p.supply_v * (code / p.max_code)
        return FsrReading(
            force_n=voltage_to_force(voltage_q, p),
            voltage_v=voltage_q,
            saturated=code >= p.max_code,
        )
