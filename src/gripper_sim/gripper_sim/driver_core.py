"""Gripper driver core: the limits that protect the hardware, and the command watchdog.

Every command passes :func:`limit_command` before it reaches the gripper: the speed is
capped, closing slows down before the maximum force (measured by the FSR or the gripper's
own effort) so that the fingers can stop below it, closing stops at the end of the travel,
and opening stops when fully open. The watchdog stops the fingers where they are when no
command arrived for ``watchdog_s``.

Stopping below the force limit. In contact the force rises as ``dF/dt = kappa v_f`` (3.7),
with ``kappa`` the contact stiffness (the pads in series with the object) and ``v_f`` the
finger speed, which follows the command through a first-order lag ``tau``; the force the
driver reads is up to ``delay`` old when the command it computes from it takes effect (the
reading's age, the command's way to the actuator, and how long the command is held before
the next one is limited). Closing is therefore capped by the braking line

    v <= (F_stop - F) / (kappa T),    T = 4 (tau + delay),    F_stop = F_max - margin,

the closing speed proportional to the force left before ``F_stop``; ``margin``
(``force_margin_n``) is a reserve below the limit for what the line does not model (force
noise, a delay beyond ``delay``). With the lag alone (no delay) ``m = F_stop - F`` then
obeys ``tau T m'' + T m' + m = 0``, which is critically damped at ``T = 4 tau`` and
overdamped above: the force approaches ``F_stop`` without overshoot from any speed the
line allows. The delay is counted as further lag (``e^{-sD}
~ 1 / (1 + sD)``), which is conservative: a search in the plant's 1 ms steps (the force
read up to ``delay`` old, counting the step itself, and each command held until the next)
finds for tau = 4 ms the smallest safe T = 18, 27, 32 and 42 ms at delays of 1, 5, 7 and
11 ms, where 4 (tau + delay) = 20, 36, 44 and 60 ms. Closing at full speed slows from
``kappa v_max T`` below ``F_stop`` on (16.8 N with the defaults 6000 N/m, 0.05 m/s, 4 ms and
10 ms: from 12.7 N, with ``F_stop`` = 29.5 N): the stopping band.

:func:`limit_command` is one implementation for one command (Python floats, in the driver
node) and for many (arrays of shape (n,), in the evaluation harness).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from grasp_common.arrays import DUAL_OPS, FLOAT_OPS, Ops, Value, float_function
from grasp_common.constants import FSR_FULL_SCALE_N


@dataclass(frozen=True)
class DriverLimits:
    """The limits the driver enforces (hardware protection, see the module docstring)."""

    max_speed_m_s: float = 0.05
    max_force_n: float = 30.0
    min_gap_m: float = 0.0
    max_gap_m: float = 0.09
    force_margin_n: float = 0.5  # closing stops this far below max_force_n (a reserve)
    watchdog_s: float = 0.05
    actuator_tau_s: float = 0.004  # first-order lag of the finger speed behind the command
    contact_stiffness_n_per_m: float = 6000.0  # stiffest contact: pads on a rigid object
    delay_s: float = 0.01  # force reading -> command in effect, including its hold time

    def __post_init__(self) -> None:
        if not (0 < self.max_speed_m_s <= 1.0):
            raise ValueError(f"max_speed_m_s must be in (0, 1] m/s, got {self.max_speed_m_s:g}")
        if not (0 < self.max_force_n <= FSR_FULL_SCALE_N):
            raise ValueError(f"max_force_n must be in (0, 111] N, got {self.max_force_n:g}")
        if not (0 <= self.min_gap_m < self.max_gap_m):
            raise ValueError(
                f"travel limits need 0 <= min_gap_m < max_gap_m, got min_gap_m = "
                f"{self.min_gap_m:g} m, max_gap_m = {self.max_gap_m:g} m"
            )
        if not (self.force_margin_n > 0 and self.watchdog_s > 0):
            raise ValueError("force_margin_n and watchdog_s must be > 0")
        if not (0 < self.contact_stiffness_n_per_m < math.inf):
            raise ValueError("contact_stiffness_n_per_m must be > 0 and finite")
        if not (
            0 <= self.actuator_tau_s <= 1.0
            and 0 <= self.delay_s <= 1.0
            and self.actuator_tau_s + self.delay_s > 0
        ):
            raise ValueError("actuator_tau_s and delay_s must be in [0, 1] s, not both 0")
        if not self.force_margin_n < self.max_force_n:
            raise ValueError(
                f"force_margin_n ({self.force_margin_n:g} N) must be below "
                f"max_force_n ({self.max_force_n:g} N): closing stops this far "
                "below the force limit"
            )

    @cached_property
    def braking_time_s(self) -> float:
        """T of the braking line ``v <= (F_max - F) / (kappa T)``: 4 (tau + delay), s."""
        return 4.0 * (self.actuator_tau_s + self.delay_s)

    @cached_property
    def stop_force_n(self) -> float:
        """F_stop: the force at which the braking line allows no more closing, N."""
        return self.max_force_n - self.force_margin_n

    @cached_property
    def stopping_band_n(self) -> float:
        """How far below ``stop_force_n`` closing at full speed starts to slow down, N.

        ``kappa v_max T``.
        """
        return self.contact_stiffness_n_per_m * self.max_speed_m_s * self.braking_time_s


def _value(x: Any) -> Value:
    """``x`` as a float, or as a float-valued array when it is an array or a sequence."""
    if type(x) is float or isinstance(x, np.ndarray):
        return x
    if isinstance(x, (list, tuple)):
        return np.asarray(x, dtype=float)
    return float(x)


def limit_command(v_cmd: Value, force_n: Value, gap_m: Value, limits: DriverLimits) -> Value:
    """Return the closing velocity the gripper may execute: a float for scalar inputs, else array.

    Closing (positive) is capped by the braking line (module docstring): it falls from
    ``max_speed_m_s`` to zero across the stopping band below ``stop_force_n``, in
    proportion to the force left before it, and is zero from there on; it is also zero at
    the closed end of the travel. Opening is zero at the open end. A non-finite
    command is zero; a non-finite force allows no closing.
    """
    if type(v_cmd) is float and type(force_n) is float and type(gap_m) is float:
        return _limit_floats(FLOAT_OPS, v_cmd, force_n, gap_m, limits)  # (the common case)
    v, f, gap = _value(v_cmd), _value(force_n), _value(gap_m)  # floats or arrays
    if type(v) is float and type(f) is float and type(gap) is float:
        return _limit_floats(FLOAT_OPS, v, f, gap, limits)
    return _limit(DUAL_OPS, v, f, gap, limits)


def _limit(op: Ops, v: Value, f: Value, gap: Value, limits: DriverLimits) -> Value:
    """:func:`limit_command` on floats or arrays with the operations ``op``."""
    vmax, f_max = limits.max_speed_m_s, limits.max_force_n
    v = op.clamp(op.finite_or(v, 0.0), -vmax, vmax)
    f = op.finite_or(f, f_max)  # unknown force: no closing
    headroom = op.clamp((limits.stop_force_n - f) / limits.stopping_band_n, 0.0, 1.0)
    closing = op.where(gap <= limits.min_gap_m, 0.0, op.maximum(v, 0.0) * headroom)
    opening = op.where(gap >= limits.max_gap_m, 0.0, op.minimum(v, 0.0))
    return closing + opening


_limit_floats = float_function(_limit)  # its operations written out on floats


@dataclass
class Watchdog:
    """Trips when no command arrived for ``timeout_s``."""

    timeout_s: float = 0.05
    last_t: float = -math.inf

    def feed(self, t: float) -> None:
        """Note a command at time ``t``, s."""
        self.last_t = t

    def tripped(self, t: float) -> bool:
        """Whether no command arrived for more than ``timeout_s`` before ``t``."""
        return t - self.last_t > self.timeout_s
