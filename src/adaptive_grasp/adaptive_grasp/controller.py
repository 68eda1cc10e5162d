"""The grasp controller core: what the fingers do in each supervisor mode.

It turns the supervisor's mode and the latest measurements into a closing-velocity
command. In ``ADAPTIVE`` mode the chosen law (the switched law (3.27) by default) runs its
outer loop and inner velocity loop; in the other modes the inner loop tracks a force held
from the moment the mode was entered, or the fingers move at a fixed speed. Estimates are
reset when an adaptive regrasp starts from a fresh grasp and kept when slip returns
during hold.

One implementation for both representations of :mod:`grasp_common.arrays`: ``n = None``
controls one gripper on Python floats (the controller node), ``n`` an int controls ``n``
grippers on arrays of shape ``(n,)`` (the evaluation harness).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adaptive_grasp.laws import LawConfig, LawInput, LawOutput, make_law
from adaptive_grasp.supervisor import Mode
from grasp_common.arrays import (
    Value,
    as_size,
    compiled_for_floats,
    falses,
    float_methods,
    full,
    ops,
    sizer,
)

_M = {m: i for i, m in enumerate(Mode)}
_STOP = _M[Mode.STOP]
_CLOSE = _M[Mode.CLOSE]
_HOLD_FORCE = _M[Mode.HOLD_FORCE]
_ADAPTIVE = _M[Mode.ADAPTIVE]
_HARDWARE_LIMIT = _M[Mode.HARDWARE_LIMIT]


def _as_codes(modes: Value, n: int | None) -> Value:
    """Mode codes in the representation of size ``n``: an int, or an int8 array (n,)."""
    if n is None:
        return int(modes)
    codes = np.asarray(modes, dtype=np.int8)
    return codes if codes.shape == (n,) else np.full(n, codes, dtype=np.int8)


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
                raise ValueError(
                    f"{name} must be in (0, max_speed_m_s = "
                    f"{lim.max_speed_m_s:g}] m/s, got {value:g}"
                )
        if not (0 < self.hardware_force_n <= lim.max_force_n):
            raise ValueError(
                f"hardware_force_n must be in (0, max_force_n = "
                f"{lim.max_force_n:g}] N, got {self.hardware_force_n:g}"
            )


@dataclass
class ControlOutput:
    """The command of one tick (floats in scalar mode, else arrays)."""

    v_g: Value  # closing-velocity command, m/s
    f_d: Value  # the force the current mode asks for, N
    f_dv: Value  # the law's translational demand F_d^v (frozen outside ADAPTIVE), N
    f_dw: Value  # the law's rotational demand F_d^w (frozen outside ADAPTIVE), N
    a_hat_g: Value  # translational estimate, N
    b_hat: Value  # rotational estimate, N


class GraspController:
    """Mode-dependent control of ``n`` grippers with one law instance.

    ``n`` None controls one gripper on floats: :meth:`set_mode` takes an int mode code and
    a float force, :meth:`step` returns floats and :attr:`mode` is an int. ``n`` an int
    controls ``n`` grippers on arrays of shape (n,).
    """

    def __init__(self, config: ControllerConfig | None = None, n: int | None = 1) -> None:
        self.config = config or ControllerConfig()
        self.n = n
        self._op = ops(n)  # the element-wise operations for floats or for arrays
        self._size = sizer(n)  # as_size(., n)
        self.law = make_law(self.config.law, n)
        self.mode = _as_codes(_STOP, n)
        self.held_force = full(n, 0.0)
        self.last = LawOutput(*(full(n, 0.0) for _ in range(6)))
        self.adapted = falses(n)  # the law has run since the last fresh grasp
        self.theta = full(n, 0.0)  # latest slip angle
        c = self.config
        self._hardware_force = float(c.hardware_force_n)
        speeds = {
            Mode.CLOSE: c.close_speed_m_s,
            Mode.CLOSE_SLOW: c.slow_close_speed_m_s,
            Mode.OPEN: -c.open_speed_m_s,
        }
        by_code = [float(speeds.get(m, 0.0)) for m in Mode]
        self._mode_speed = tuple(by_code) if n is None else np.array(by_code)  # by mode code
        float_methods(self, n, "step")  # its operations written out on floats

    def set_mode(self, modes: Value, force: Value) -> None:
        """Apply new mode codes; entering a force-holding mode freezes the force to hold."""
        n, op = self.n, self._op
        modes = _as_codes(modes, n)
        changed = modes != self.mode
        if not op.any_(changed):
            return
        f = as_size(force, n)
        adapted = self.adapted
        hold = changed & (modes == _HOLD_FORCE)
        # Hold the measured force, which has just been seen to immobilise the object, and once
        # the law has run at least what it asks for at rest (its adapted estimate of the
        # minimal force, ForceLaw.hold_force). A noise spike of F_d is not frozen in.
        estimate = op.maximum(self.law.hold_force(self.last, self.theta), f)
        self.held_force = op.where(hold, op.where(adapted, estimate, f), self.held_force)
        # A law that searches for its hold force (RelaxLaw) starts from the held one, after
        # its own regrasp or the initial grasp; a fallback's force is held as it is.
        searched = hold & ((self.mode == _ADAPTIVE) | (self.mode == _CLOSE))
        self.law.start_hold(searched, self.held_force, self.theta)
        regrasp = changed & (modes == _ADAPTIVE)
        fresh = regrasp & op.not_(adapted)
        if op.any_(fresh):
            self.law.reset(force=f, mask=fresh)
            adapted = adapted | fresh
        self.law.start_regrasp(regrasp, f, self.theta)
        restart = changed & (modes == _CLOSE)
        if op.any_(restart):  # a new grasp: the law starts afresh
            self.law.reset(force=f, mask=restart)
        self.adapted = adapted & op.not_(restart)
        self.mode = op.copy(modes)

    @property
    def relaxing(self) -> Value:
        """Whether a hold force is still being searched for (RelaxLaw's relaxation)."""
        return self.law.relaxing & (self.mode == _HOLD_FORCE)

    @compiled_for_floats
    def step(self, x: LawInput, dt: float) -> ControlOutput:
        """One control tick: the command for every object in its current mode."""
        mode, last, op, size, law = self.mode, self.last, self._op, self._size, self.law
        adaptive = mode == _ADAPTIVE
        self.theta = size(x.theta)
        law.observe(x, dt)
        out = law.step(x, op.where(adaptive, dt, 0.0))
        force = size(x.force)
        hold = mode == _HOLD_FORCE
        hw = mode == _HARDWARE_LIMIT
        if op.any_(hold):  # the thesis' laws hold the frozen force; RelaxLaw lowers it
            self.held_force = law.hold_target(x, hold, dt, self.held_force)
        # The force each mode asks for (the measured one where a mode sets a speed instead).
        f_d = op.where(
            adaptive,
            out.f_d,
            op.where(hold, self.held_force, op.where(hw, self._hardware_force, force)),
        )
        v_g = op.where(
            adaptive, out.v_g, op.where(hold | hw, law.inner(force, f_d), self._mode_speed[mode])
        )
        # Outside ADAPTIVE the law's demands stay at their last values (shown frozen).
        f_dv = op.where(adaptive, out.f_dv, last.f_dv)
        f_dw = op.where(adaptive, out.f_dw, last.f_dw)
        a_hat_g, b_hat = out.a_hat_g, out.b_hat
        self.last = LawOutput(
            v_g, op.where(adaptive, out.f_d, last.f_d), f_dv, f_dw, a_hat_g, b_hat
        )
        return ControlOutput(v_g, f_d, f_dv, f_dw, a_hat_g, b_hat)


NOMINAL_DT_S = 1e-3
"""The sample period of the slip stream (1 kHz), s: the step taken after a gap."""
MAX_DT_S = 0.05
"""The longest time between two slip samples taken as their dt, s; longer is a gap."""


class SampleLoop:
    """What the controller does with each slip sample, for the node and the harness alike.

    * **dt guard**: dt is the time since the previous sample, or one nominal step
      (:data:`NOMINAL_DT_S`) when that is not in (0, :data:`MAX_DT_S`] (a reordered sample,
      a gap, the first sample);
    * **stale force**: a force sample older than ``fsr_timeout_s`` at the slip sample
      commands 0 for that sample (the law does not step on one object, is masked per object
      on many);
    * **slip angle**: theta, the integral of w over the samples ((3.29) integrated), from 0
      at the start of each grasp (when the mode becomes ``CLOSE``).

    ``step`` returns the command ``v_g`` and the controller's output (None on one object
    whose force was stale).
    """

    def __init__(self, ctrl: GraspController, fsr_timeout_s: float) -> None:
        self.ctrl = ctrl
        self.fsr_timeout_s = fsr_timeout_s
        self.theta: Value = as_size(0.0, ctrl.n)
        self._op = ops(ctrl.n)
        float_methods(self, ctrl.n, "step")
        self._last_t_ns: int | None = None

    def dt(self, t_ns: int) -> float:
        """Return the guarded dt of a sample stamped ``t_ns`` (integer ns), s, and remember it."""
        last, self._last_t_ns = self._last_t_ns, t_ns
        dt = NOMINAL_DT_S if last is None else (t_ns - last) * 1e-9
        return dt if 0.0 < dt <= MAX_DT_S else NOMINAL_DT_S

    @compiled_for_floats
    def step(
        self, t_ns: int, mode: Value, x: LawInput, force_age_s: Value
    ) -> tuple[Value, ControlOutput | None]:
        """Process one slip sample stamped ``t_ns`` (integer ns) in ``mode``.

        ``x`` is the sample, with the force's age at the sample, s. Its theta is integrated here:
        ``x.theta`` is set to the slip angle the controller steps with (``x`` is updated in
        place, a sample object per call).
        """
        ctrl = self.ctrl
        n = ctrl.n
        dt = self.dt(t_ns)
        fresh = force_age_s <= self.fsr_timeout_s
        if n is None and not fresh:
            return 0.0, None
        codes = _as_codes(mode, n)
        entering = (codes == _CLOSE) & (ctrl.mode != _CLOSE)
        op = self._op
        self.theta = op.where(entering, 0.0, self.theta)
        if op.any_(codes != ctrl.mode):  # (set_mode does nothing on the same modes)
            ctrl.set_mode(codes, x.force)
        x.theta = self.theta = self.theta + x.w * dt
        x.force_age = force_age_s
        out = ctrl.step(x, dt)
        return (out.v_g if n is None else op.where(fresh, out.v_g, 0.0)), out
