"""The grasp controller core: what the fingers do in each supervisor mode.

It turns the supervisor's mode and the latest measurements into a closing-velocity
command. In ``ADAPTIVE`` mode the chosen law (the switched law (3.27) by default) runs its
outer loop and inner velocity loop; in the other modes the inner loop tracks a force held
from the moment the mode was entered, or the fingers move at a fixed speed. Estimates are
reset when an adaptive regrasp starts from a fresh grasp and kept when slip returns
during hold. Vectorised over objects; a node runs it with ``n = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adaptive_grasp.laws import LawConfig, LawInput, LawOutput, make_law
from adaptive_grasp.supervisor import Mode
from grasp_common.arrays import as_vector

_M = {m: i for i, m in enumerate(Mode)}


@dataclass(frozen=True)
class ControllerConfig:
    """The law and the speeds of the non-adaptive modes."""

    law: LawConfig = field(default_factory=LawConfig)
    close_speed_m_s: float = 0.004  # approach speed of the initial grasp
    slow_close_speed_m_s: float = 0.002  # open-loop (force-flatness) regrasp
    open_speed_m_s: float = 0.02
    hardware_force_n: float = 25.0

    def __post_init__(self) -> None:
        lim = self.law.limits
        for name in ("close_speed_m_s", "slow_close_speed_m_s", "open_speed_m_s"):
            value = getattr(self, name)
            if not (0 < value <= lim.max_speed_m_s):
                raise ValueError(f"{name} must be in (0, {lim.max_speed_m_s}] m/s")
        if not (0 < self.hardware_force_n <= lim.max_force_n):
            raise ValueError(f"hardware_force_n must be in (0, {lim.max_force_n}] N")


@dataclass
class ControlOutput:
    v_g: np.ndarray
    f_d: np.ndarray
    f_dv: np.ndarray
    f_dw: np.ndarray
    a_hat_g: np.ndarray
    b_hat: np.ndarray


class GraspController:
    """Mode-dependent control of ``n`` grippers with one law instance (vectorised)."""

    def __init__(self, config: ControllerConfig | None = None, n: int = 1) -> None:
        self.config = config or ControllerConfig()
        self.n = n
        self.law = make_law(self.config.law, n)
        self.mode = np.full(n, _M[Mode.STOP], dtype=np.int8)
        self.held_force = np.zeros(n)
        self.last = LawOutput(*(np.zeros(n) for _ in range(6)))
        self.adapted = np.zeros(n, bool)  # the law has run since the last fresh grasp
        self.theta = np.zeros(n)  # latest slip angle
        c = self.config
        speeds = {Mode.CLOSE: c.close_speed_m_s, Mode.CLOSE_SLOW: c.slow_close_speed_m_s,
                  Mode.OPEN: -c.open_speed_m_s}
        self._mode_speed = np.array([speeds.get(m, 0.0) for m in Mode])  # by mode code

    def set_mode(self, modes: np.ndarray, force: np.ndarray) -> None:
        """Apply new mode codes; entering a force-holding mode freezes the force to hold."""
        modes = np.asarray(modes, dtype=np.int8)
        if modes.shape != (self.n,):
            modes = np.full(self.n, modes, dtype=np.int8)
        changed = modes != self.mode
        if not changed.any():
            return
        f = as_vector(force, self.n)
        hold = changed & (modes == _M[Mode.HOLD_FORCE])
        # Hold the measured force, which has just been seen to immobilise the object, and once
        # the law has run at least what it asks for at rest (its adapted estimate of the
        # minimal force, ForceLaw.hold_force). A noise spike of F_d is not frozen in.
        estimate = np.maximum(self.law.hold_force(self.last, self.theta), f)
        self.held_force[hold] = np.where(self.adapted[hold], estimate[hold], f[hold])
        fresh = changed & (modes == _M[Mode.ADAPTIVE]) & ~self.adapted
        if fresh.any():
            self.law.reset(force=f, mask=fresh)
            self.adapted |= fresh
        restart = changed & (modes == _M[Mode.CLOSE])
        self.adapted &= ~restart
        self.mode = modes.copy()

    def step(self, x: LawInput, dt: float) -> ControlOutput:
        """One control tick: the command for every object in its current mode."""
        mode = self.mode
        adaptive = mode == _M[Mode.ADAPTIVE]
        self.theta = as_vector(x.theta, self.n)
        out = self.law.step(x, np.where(adaptive, dt, 0.0))
        force = as_vector(x.force, self.n)
        hold = mode == _M[Mode.HOLD_FORCE]
        hw = mode == _M[Mode.HARDWARE_LIMIT]
        # The force each mode asks for (the measured one where a mode sets a speed instead).
        f_d = np.where(adaptive, out.f_d, np.where(
            hold, self.held_force, np.where(hw, self.config.hardware_force_n, force)))
        v_g = np.where(adaptive, out.v_g, np.where(
            hold | hw, self.law.inner(force, f_d), self._mode_speed[mode]))
        # Outside ADAPTIVE the law's demands stay at their last values (shown frozen).
        f_dv = np.where(adaptive, out.f_dv, self.last.f_dv)
        f_dw = np.where(adaptive, out.f_dw, self.last.f_dw)
        self.last = LawOutput(v_g, np.where(adaptive, out.f_d, self.last.f_d), f_dv, f_dw,
                              out.a_hat_g, out.b_hat)
        return ControlOutput(v_g, f_d, f_dv, f_dw, out.a_hat_g, out.b_hat)
