"""Grasp-force control laws for one object or many, all behind one interface.

Every law is stepped once per control tick with the latest measurements and returns the
gripper closing-velocity command v_g and the force demands it used::

    out = law.step(LawInput(force=F_a, v=v, w=w, theta=theta, phi=phi), dt)

* :class:`SwitchedAdaptiveLaw` - chapter 3, (3.27): translational demand
  F_d^v = a_hat g cos(phi) + k1 v with da_hat/dt = gamma1 g cos(phi) v (3.9), (3.11);
  rotational demand F_d^w = b_hat cos(theta) + k2 w with db_hat/dt = gamma2 w cos(theta)
  (3.14), (3.16); F_d = max(F_d^v, F_d^w) (3.18); inner loop v_g = -k3 (F_a - F_d).
  ``footnote3=True`` subsumes g cos(phi) into the estimate (footnote 3 of chapter 3):
  F_d^v = a'_hat + k1 v, da'_hat/dt = gamma1 g^2 v.
* :class:`NestedAdaptiveLaw` - chapter 2, simplified nested law (2.22).
* :class:`BacksteppingLaw` - chapter 2, full adaptive backstepping (2.5), (2.11), (2.14),
  (2.19), (2.20).
* :class:`FixedForceLaw` - baseline: squeeze to a fixed (hardware-limited) force.
* :class:`SlipServoLaw` - baseline: the PR2 slip servo of Romano et al. (T-RO 2011):
  the force demand starts from the contact force and is multiplied by 1.002 on every
  1 kHz tick with slip.

Every law runs in one of two representations, chosen by its size ``n``
(:mod:`grasp_common.arrays`): ``n = None`` steps one object on Python floats (a node),
``n`` an int steps ``n`` objects at once on arrays of shape ``(n,)`` (the evaluation
harness). The equations are written once for both. A step replaces the state arrays by new
ones and never writes into them, so an output may share an array with the state.

Estimates are kept in documented bounds by projection (the update stops at a bound
when it would push past it), and every force demand is capped at ``max_force_n``; the
velocity command is capped at ``max_speed_m_s``. Units are SI (N, m, s, rad); the
inner-loop gains of the thesis are given in (cm/s)/N and converted here (``k3 = 0.95``
means 0.95 cm/s per newton of force error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from grasp_common.arrays import (
    Value,
    any_,
    as_size,
    clamp,
    compiled_for_floats,
    copy,
    cos,
    falses,
    float_methods,
    full,
    isnan,
    maximum,
    minimum,
    not_,
    ops,
    sizer,
    where,
)
from grasp_common.constants import FSR_FULL_SCALE_N, G

CM = 0.01


@dataclass
class LawInput:
    """Measurements for one control tick.

    Floats (scalar mode) or arrays of one entry per object (scalars broadcast in array mode).
    """

    force: Value  # F_a measured, N
    v: Value  # translational slip velocity, m/s
    w: Value  # rotational slip velocity, rad/s
    theta: Value = 0.0  # integrated slip angle, rad
    phi: Value = 0.0  # gripper roll, rad
    force_age: Value = 0.0  # age of the force sample at this tick, s


@dataclass
class LawOutput:
    """What a law asks for on one tick (floats in scalar mode, else arrays)."""

    v_g: Value  # closing-velocity command, m/s
    f_d: Value  # desired force F_d, N
    f_dv: Value  # translational demand F_d^v, N
    f_dw: Value  # rotational demand F_d^w, N
    a_hat_g: Value  # translational estimate in newtons (a_hat g cos phi or a'_hat)
    b_hat: Value  # rotational estimate, N


@dataclass(frozen=True)
class Limits:
    """The hardware limits a law respects: largest force demand, N, and gripper speed, m/s."""

    max_force_n: float = 25.0
    max_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        if not (0 < self.max_force_n <= FSR_FULL_SCALE_N):
            raise ValueError("max_force_n must be in (0, 111] N (the FSR range)")
        if not (0 < self.max_speed_m_s <= 1.0):
            raise ValueError("max_speed_m_s must be in (0, 1] m/s")


class ForceLaw:
    """Base: inner velocity loop and limits shared by the laws with a force demand.

    ``n`` None steps one object on floats; an int ``n >= 1`` steps ``n`` objects on arrays.
    """

    name = "law"

    def __init__(
        self, n: int | None = 1, limits: Limits | None = None, inner_gain_cm: float = 0.95
    ):
        if n is not None and n < 1:
            raise ValueError("n must be >= 1 (or None for one object on floats)")
        if not inner_gain_cm > 0:
            raise ValueError("the inner-loop gain must be > 0")
        self.n = n
        self._op = ops(n)  # the element-wise operations for floats or for arrays
        self._size = sizer(n)  # as_size(., n)
        self.limits = limits or Limits()
        self.k_inner = inner_gain_cm * CM  # (m/s)/N
        self._max_force = float(self.limits.max_force_n)
        self._max_speed = float(self.limits.max_speed_m_s)
        self.reset()
        float_methods(self, n, "step", "inner")  # their operations written out on floats

    def reset(self, force: Value | None = None, mask: Value | None = None) -> None:
        """Reset the estimates of the objects in ``mask``.

        All objects by default; ``mask`` is a bool in scalar mode.

        ``force`` is the measured force at the start, for laws that start from it.
        """
        fresh = self._initial_state(force)
        if mask is None or not hasattr(self, "_state_names"):
            for name, value in fresh.items():
                setattr(self, name, value)
            self._state_names = tuple(fresh)
            return
        for name, value in fresh.items():
            setattr(self, name, where(mask, value, getattr(self, name)))

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        """Return the initial estimates (floats or arrays of size n), by attribute name."""
        return {}

    def hold_force(self, out: LawOutput, theta: Value) -> Value:
        """Return the force to hold once slip has stopped: by default the last F_d."""
        return out.f_d

    def start_hold(self, mask: Value, force: Value, theta: Value) -> None:
        """Let the objects in ``mask`` enter a force-holding mode (HOLD, TIMEOUT).

        They hold ``force`` at slip angle ``theta``. The thesis' laws hold it as it is (nothing to
        do).
        """

    def observe(self, x: LawInput, dt: float) -> None:
        """See every tick's measurements, whatever the mode (the thesis' laws: nothing)."""

    def start_regrasp(self, mask: Value, force: Value, theta: Value) -> None:
        """Let the objects in ``mask`` enter an adaptive regrasp at the measured ``force``.

        Called on every entry into ADAPTIVE, after :meth:`reset` on a fresh one. The thesis'
        laws keep their estimates (nothing to do).
        """

    def hold_target(self, x: LawInput, hold: Value, dt: float, held: Value) -> Value:
        """Return the force to hold on this tick where ``hold``, ``held`` elsewhere and by default.

        ``hold`` marks the controller's HOLD_FORCE mode; the thesis' laws hold a frozen force.
        """
        return held

    @property
    def relaxing(self) -> Value:
        """Whether an object's hold force is still being searched for (never, by default)."""
        return falses(self.n)

    @compiled_for_floats
    def inner(self, force: Value, f_d: Value) -> Value:
        """Inner loop v_g = -k (F_a - F_d), capped at the speed limit."""
        vmax, op = self._max_speed, self._op
        return op.clamp(-self.k_inner * (force - f_d), -vmax, vmax)

    def cap(self, f: Value) -> Value:
        """Clamp a force demand to [0, max_force_n]."""
        return self._op.clamp(f, 0.0, self._max_force)

    def step(self, x: LawInput, dt: Value) -> LawOutput:  # pragma: no cover
        """One control tick. ``dt`` may be an array: 0 freezes an object's estimates."""
        raise NotImplementedError


@dataclass(frozen=True)
class SwitchedGains:
    """Gains of (3.27); defaults are (3.30): k1 N/(m/s), k2 N/(rad/s), k3 (cm/s)/N."""

    k1: float = 400.0
    k2: float = 20.0
    k3: float = 0.95
    gamma1: float = 35.0
    gamma2: float = 16.0
    a_hat0_g: float = 2.5  # a_hat(0) g = 2.5 N, i.e. a_hat(0) = 2.5/g
    b_hat0: float = 2.5
    slip_deadband_m_s: float = 0.0  # adaptation ignores |v| below this
    w_deadband_rad_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3", "gamma1", "gamma2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"gain {name} must be > 0")
        if self.a_hat0_g < 0 or self.b_hat0 < 0:
            raise ValueError("initial estimates must be >= 0")


class SwitchedAdaptiveLaw(ForceLaw):
    """Switched adaptive law (3.27) with g cos(phi) (or footnote 3's subsumed variant)."""

    name = "switched"

    def __init__(
        self,
        n: int | None = 1,
        gains: SwitchedGains | None = None,
        limits: Limits | None = None,
        footnote3: bool = False,
        g: float = G,
    ):
        self.gains = gains or SwitchedGains()
        self.footnote3 = footnote3
        self.g = g
        super().__init__(n, limits, self.gains.k3)
        if footnote3:
            self.name = "switched_fn3"

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        gn, n = self.gains, self.n
        return {
            "a_hat": full(n, gn.a_hat0_g / self.g),  # a_hat(0) = 2.5/g (3.30)
            "a_sub": full(n, gn.a_hat0_g),  # footnote 3: a'_hat = a_hat g cos(phi)
            "b_hat": full(n, gn.b_hat0),
        }

    @compiled_for_floats
    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """Run one tick of (3.27): F_d = max(F_d^v, F_d^w) (3.9), (3.14), (3.18).

        The estimates are updated by (3.11), (3.16).
        """
        gn, g, fmax, op, size = self.gains, self.g, self._max_force, self._op, self._size
        v, w = size(x.v), size(x.w)
        v_ad = op.where(abs(v) > gn.slip_deadband_m_s, v, 0.0)
        w_ad = op.where(abs(w) > gn.w_deadband_rad_s, w, 0.0)
        cos_t = op.cos(size(x.theta))
        if self.footnote3:
            a_n = self.a_sub
            self.a_sub = op.clamp(a_n + gn.gamma1 * g * g * v_ad * dt, 0.0, fmax)
        else:
            g_eff = g * op.cos(size(x.phi))
            a_hat = self.a_hat
            a_n = a_hat * g_eff
            # (3.11) with g cos(phi): da_hat/dt = gamma1 g cos(phi) v, projected
            self.a_hat = op.clamp(a_hat + gn.gamma1 * g_eff * v_ad * dt, 0.0, fmax / g)
        b_hat = self.b_hat
        f_dv = op.clamp(a_n + gn.k1 * v, 0.0, fmax)  # (3.9)
        f_dw = op.clamp(b_hat * cos_t + gn.k2 * w, 0.0, fmax)  # (3.14)
        b_hat = self.b_hat = op.clamp(b_hat + gn.gamma2 * w_ad * cos_t * dt, 0.0, fmax)  # (3.16)
        f_d = op.maximum(f_dv, f_dw)  # (3.18)
        return LawOutput(self.inner(size(x.force), f_d), f_d, f_dv, f_dw, a_n, b_hat)

    def hold_force(self, out: LawOutput, theta: Value) -> Value:
        """Return (3.27) at rest (v = w = 0): max(a_hat g cos(phi), b_hat cos(theta)).

        So a noise spike of v or w at the moment of the switch is not frozen in.
        """
        return self.cap(maximum(out.a_hat_g, out.b_hat * cos(theta)))


# Phases of RelaxLaw (floats so that they live in the same arrays as the estimates).
ADAPT, RELAX, KEEP, CATCH = 0.0, 1.0, 2.0, 3.0


_SLIP_SUMS = (
    *(k + part for k in ("v", "w", "vs", "ws") for part in ("_sum", "_span", "_top")),
    "f_small",
)


def _whole_slip_mean(
    speed: Value,
    limit: float,
    total: Value,
    span: Value,
    top: Value,
    force: Value,
    dt: float,
    min_s: float,
    top_ratio: float,
) -> tuple[Value, Value, Value, Value]:
    """Advance a slip's force integral by one tick; the slip is ``speed > limit``.

    Returns the new integral, duration and top speed, and the mean force where a slip of at
    least ``min_s`` that reached ``top_ratio`` times ``limit`` has just ended (0 elsewhere).
    """
    slipping = speed > limit
    ended = not_(slipping) & (span >= min_s) & (top >= top_ratio * limit)
    mean = where(ended, total / maximum(span, 1e-9), 0.0)
    return (
        where(slipping, total + force * dt, 0.0),
        where(slipping, span + dt, 0.0),
        where(slipping, maximum(top, speed), 0.0),
        mean,
    )


@dataclass(frozen=True)
class RelaxGains:
    """Gains of :class:`RelaxLaw` (SI; k3 in (cm/s)/N as in (3.30)).

    The outer loop is (3.27) with the gains of (3.30) for translation; ``rot_rate_per_s``
    replaces gamma2 (the rotational estimate grows by this fraction of itself per second
    while the object turns at ``w_ref_rad_s`` or faster). ``safety_margin`` is the
    fraction added to the slip force found by the relaxation; ``relax_rate_per_s`` the
    fraction of the hold force taken off per second while relaxing. Micro-slip is
    ``slip_step_m`` of translation or ``angle_step_rad`` of rotation since the last
    reference (one mouse count is 6.35 um; one count on one mouse turns the estimate
    by 6.35 um / 35 mm = 0.18 mrad).
    """

    k1: float = 400.0
    k2: float = 40.0
    k3: float = 0.95
    gamma1: float = 35.0
    a_hat0_g: float = 2.5
    b_hat0: float = 2.5
    rot_rate_per_s: float = 12.0
    w_ref_rad_s: float = 0.06
    safety_margin: float = 0.012
    relax_rate_per_s: float = 2.5
    slip_step_m: float = 5e-6
    angle_step_rad: float = 2.8e-4
    min_force_n: float = 0.3
    rest_s: float = 0.2
    window_s: float = 0.3
    fast_rate_per_s: float = 2.0
    low_margin: float = 0.3
    peak_v_m_s: float = 1e-3
    peak_w_rad_s: float = 0.06
    accel_ratio: float = 0.5
    hold_damping: float = 0.3
    catch_rate_per_s: float = 14.0
    catch_window_s: float = 0.03
    peak_lag_s: float = 0.012
    mean_min_s: float = 0.02
    mean_v_m_s: float = 1e-3
    mean_w_rad_s: float = 0.06
    mean_top_ratio: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "k1",
            "k2",
            "k3",
            "gamma1",
            "rot_rate_per_s",
            "w_ref_rad_s",
            "relax_rate_per_s",
            "slip_step_m",
            "angle_step_rad",
            "min_force_n",
            "rest_s",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"RelaxGains.{name} must be > 0")
        if self.a_hat0_g < 0 or self.b_hat0 < 0:
            raise ValueError("initial estimates must be >= 0")
        if not 0.0 <= self.safety_margin <= 1.0:
            raise ValueError("safety_margin must be in [0, 1] (a fraction of the slip force)")


class RelaxLaw(ForceLaw):
    """Beyond the thesis: the minimal force approached from both sides.

    * Regrasp (ADAPTIVE): (3.27) with the gains of (3.30) for translation, F_d^v =
      a_hat g cos(phi) + k1 v, da_hat/dt = gamma1 g cos(phi) v (3.9), (3.11). Rotation:
      F_d^w = b_hat cos(theta) + k2 w (3.14), but the estimate grows at a rate set by the
      rotation speed, not by the angle turned: db_hat/dt = rho max(b_hat, b_hat(0))
      min(w / w_ref, 1) for w > 0 (in (3.16) b_hat - b_hat(0) = gamma2 sin(theta), so
      within the supervisor's angle limit no object needing more than b_hat(0) + gamma2
      sin(0.6 rad) = 11.5 N could be held). F_d = max(F_d^v, F_d^w) (3.18), inner loop
      v_g = -k3 (F_a - F_d).
    * Search (RELAX, the first HOLD of a grasp): the hold force F_h starts at the held
      force and falls by ``relax_rate_per_s`` of itself per second until micro-slip
      (``slip_step_m`` of integrated v, or ``angle_step_rad`` of theta): where static
      friction lets go, at or below the kinetic minimum (mu_s >= mu_k).
    * Catch (CATCH): F_h ramps up by ``catch_rate_per_s`` of itself per second while the
      object slides. The mean force over the whole slip is the kinetic minimum
      (:meth:`_slip_means`, from (3.4) and (3.5) integrated over it; over a micro-slip that
      stays below the slip thresholds, the same with thresholds a third as high); without a
      whole slip the force at the peak slip velocity, where kinetic friction balances the
      load (the samples' value ``peak_lag_s`` before the filtered peak, :meth:`observe`). At rest
      again F_h is that minimum, never below the break force, times (1 + safety_margin)
      (KEEP). A supervisor's regrasp out of the
      search ramps the same way and its hold is taken the same way. The estimates follow
      F_h down (a_hat g cos(phi) <= F_h, b_hat cos(theta) <= F_h).
    * Hold (KEEP): a micro-slip that goes on (it accelerates) raises F_h by the margin;
      faster slip is the supervisor's (HOLD -> REGRASP), and that regrasp is the full law
      (transport); the search after it stops at the minimum found, one margin higher.
      While searching and holding, ``hold_damping`` times the damping terms of (3.9) and
      (3.14) act on top (k1 v + k2 w for v, w > 0): slip raises the force at once.
    """

    name = "relax"

    def __init__(
        self,
        n: int | None = 1,
        gains: RelaxGains | None = None,
        limits: Limits | None = None,
        g: float = G,
    ):
        self.gains = gains or RelaxGains()
        self.g = g
        super().__init__(n, limits, self.gains.k3)

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        gn, n = self.gains, self.n
        return {
            "a_hat": full(n, gn.a_hat0_g / self.g),
            "b_hat": full(n, gn.b_hat0),
            "phase": full(n, ADAPT),
            "f_h": full(n, 0.0),
            "moved": full(n, 0.0),  # integrated v since the micro-slip reference, m
            "theta_ref": full(n, 0.0),
            "relaxed": falses(n),  # the relaxation has run in this grasp
            "rest": full(n, 0.0),  # time without micro-slip, s
            "interval": full(n, 0.0),  # time between the last two micro-slip steps
            "window": full(n, 0.0),  # time since the micro-slip reference was taken, s
            "v_peak": full(n, 0.0),  # the regrasp's peak slip velocities and the force
            "w_peak": full(n, 0.0),  # measured at them: there the acceleration is zero,
            "f_low": full(n, 0.0),  # so the force is the minimal one (a lower estimate)
            "v_sum": full(n, 0.0),  # integral of the force over the slip so far, N s
            "v_span": full(n, 0.0),  # ... and its duration, s (translational slip)
            "w_sum": full(n, 0.0),
            "w_span": full(n, 0.0),  # (rotational slip)
            "v_top": full(n, 0.0),  # the slips' top speeds so far
            "w_top": full(n, 0.0),
            **{k + part: full(n, 0.0) for k in ("vs", "ws") for part in ("_sum", "_span", "_top")},
            "f_small": full(n, 0.0),  # the estimate of a micro-slip below those (0: none)
            "f_mean": full(n, 0.0),  # the slip's estimate of the minimum (0: none)
            "f_break": full(n, 0.0),  # where static friction let go in the search, N
            "clock": full(n, 0.0),  # s, for the force samples' times
            "s_last": full(n, 0.0),  # the last two force samples and their times
            "s_prev": full(n, 0.0),
            "t_last": full(n, 0.0),
            "t_prev": full(n, -1.0),
            "age": full(n, math.inf),  # the last tick's force age
            "f_lagged": full(n, 0.0),  # the force peak_lag_s ago, from the samples
            "f_slip": full(n, 0.0),  # the slip force the relaxation found (0: none yet)
            "lowering": falses(n),  # the relaxation has begun to lower the force
            "f_c": full(n, 0.0),  # the force of a regrasp out of the relaxation (a ramp)
            "searched": falses(n),  # this regrasp came out of the relaxation
            "gentle": falses(n),  # ... and ramps (the first search of the grasp)
        }

    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """Run one regrasp tick: F_d of (3.9), (3.14), (3.18), a_hat by (3.11).

        b_hat is updated at a rotation-speed rate; the slip-velocity peaks and the force at them are
        noted.
        """
        gn, n, g, fmax = self.gains, self.n, self.g, self._max_force
        v, w = as_size(x.v, n), as_size(x.w, n)
        cos_t = cos(as_size(x.theta, n))
        g_eff = g * cos(as_size(x.phi, n))
        a_hat, b_hat = self.a_hat, self.b_hat
        a_n = a_hat * g_eff
        self.a_hat = clamp(a_hat + gn.gamma1 * g_eff * v * dt, 0.0, fmax / g)  # (3.11)
        f_dv = clamp(a_n + gn.k1 * v, 0.0, fmax)  # (3.9)
        f_dw = clamp(b_hat * cos_t + gn.k2 * w, 0.0, fmax)  # (3.14)
        turning = clamp(w / gn.w_ref_rad_s, 0.0, 1.0)
        b_hat = self.b_hat = clamp(
            b_hat + gn.rot_rate_per_s * maximum(b_hat, gn.b_hat0) * turning * dt, 0.0, fmax
        )
        f_d = maximum(f_dv, f_dw)  # (3.18)
        force = as_size(x.force, n)
        # At the peak of the slip velocity the slip stops accelerating: friction balances
        # the load, and the force measured there is the minimal one (seen from below).
        running = dt > 0
        new_v = running & (v > self.v_peak) & (v > gn.peak_v_m_s)
        new_w = running & (w > self.w_peak) & (w > gn.peak_w_rad_s)
        self._note_peaks(new_v, new_w, v, w)
        # A regrasp out of the relaxation (static friction let go at a force close to the
        # minimum): the force ramps up by catch_rate_per_s of itself per second while the
        # slip goes on, so the force at the peak slip velocity is measured while it changes
        # slowly.
        gentle = self.gentle
        if any_(gentle):
            slipping = running & ((v > gn.peak_v_m_s) | (w > gn.peak_w_rad_s))
            f_c = self.f_c = where(
                gentle & slipping, self.cap(self.f_c * (1.0 + gn.catch_rate_per_s * dt)), self.f_c
            )
            f_d = where(gentle, f_c, f_d)
            f_dv = where(gentle, f_c, f_dv)
            f_dw = where(gentle, f_c, f_dw)
            self.a_hat = where(gentle, f_c / g_eff, self.a_hat)
            b_hat = self.b_hat = where(gentle, f_c / maximum(cos_t, 1e-3), b_hat)
            a_n = where(gentle, f_c, a_n)
        return LawOutput(self.inner(force, f_d), f_d, f_dv, f_dw, a_n, b_hat)

    def hold_force(self, out: LawOutput, theta: Value) -> Value:
        """(3.27) at rest (v = w = 0): max(a_hat g cos(phi), b_hat cos(theta))."""
        return self.cap(maximum(out.a_hat_g, out.b_hat * cos(theta)))

    def start_hold(self, mask: Value, force: Value, theta: Value) -> None:
        """Relax the first hold after a regrasp from ``force``; keep it for a later one."""
        n = self.n
        if not any_(mask):
            return
        f = as_size(force, n)
        # After a regrasp out of the relaxation: the force at that regrasp's peak slip
        # velocity plus the margin. There kinetic friction balanced the load, so it is the
        # minimal force of the sliding object; the relaxation's own slip force is where
        # static friction let go, which is lower when mu_s > mu_k and would slip again.
        found = mask & self.gentle & ((self.f_low > 0) | (self.f_mean > 0) | (self.f_small > 0))
        searched = mask & self.searched
        self.gentle = self.gentle & not_(mask)
        self.searched = self.searched & not_(mask)
        kinetic = self._kinetic_hold(f)
        # A slip out of a kept hold: the minimum found was too low for what came since (a
        # creep, a transport); the search that follows stops one margin higher each time.
        again = mask & self.relaxed & not_(searched) & (self.f_slip > 0)
        self.f_slip = where(
            again, self.cap(self.f_slip * (1.0 + self.gains.safety_margin)), self.f_slip
        )
        self.f_slip = where(found, kinetic, self.f_slip)
        f = where(found, minimum(f, kinetic), f)
        self.f_h = where(mask, f, self.f_h)
        # After the relaxation's own regrasp the search is over: keep the hold. After any
        # other (the first grasp, a slip out of a kept hold: transport) search again, not
        # below the minimum found before.
        self.phase = where(mask, where(searched, KEEP, RELAX), self.phase)
        self.relaxed = self.relaxed | mask
        self.moved = where(mask, 0.0, self.moved)
        self.theta_ref = where(mask, as_size(theta, n), self.theta_ref)
        self.rest = where(mask, 0.0, self.rest)
        self.window = where(mask, 0.0, self.window)
        self.interval = where(mask, 0.0, self.interval)
        self.lowering = self.lowering & not_(mask)

    def _forget_peaks(self, mask: Value) -> None:
        """Start the peak slip velocities and the force at them afresh where ``mask``."""
        for name in ("v_peak", "w_peak", "f_low", "f_mean", *_SLIP_SUMS):
            setattr(self, name, where(mask, 0.0, getattr(self, name)))

    def _note_peaks(self, new_v: Value, new_w: Value, v: Value, w: Value) -> None:
        """Note new peak slip velocities and the force at the true peak (``f_lagged``)."""
        self.v_peak = where(new_v, v, self.v_peak)
        self.w_peak = where(new_w, w, self.w_peak)
        self.f_low = where(new_v | new_w, self.f_lagged, self.f_low)

    def _kinetic_hold(self, without_peak: Value) -> Value:
        """Return the hold from the force at the peak: the minimum plus the margin.

        Never below the break force (mu_s >= mu_k); ``without_peak`` where none was noted.
        """
        at_peak = where(
            self.f_mean > 0.0,
            self.f_mean,
            where(
                self.f_small > 0.0,
                self.f_small,
                where(self.f_low > 0.0, self.f_low, without_peak),
            ),
        )
        return self.cap(maximum(at_peak, self.f_break) * (1.0 + self.gains.safety_margin))

    def observe(self, x: LawInput, dt: float) -> None:
        """Track the force samples: ``f_lagged`` is the force ``peak_lag_s`` ago.

        The force sensor's samples come every 16 ms; between them the value read is older
        than the slip velocity. The filtered slip velocity peaks ``peak_lag_s`` after the
        true one, so the force at the true peak is the last sample moved along the line
        through the last two samples to that instant.
        """
        n = self.n
        clock = self.clock = self.clock + dt
        age = as_size(x.force_age, n)
        new = age < self.age + 0.5 * dt  # a fresh sample (its age went down)
        self.age = age
        f = as_size(x.force, n)
        self.s_prev = where(new, self.s_last, self.s_prev)
        self.t_prev = where(new, self.t_last, self.t_prev)
        self.s_last = where(new, f, self.s_last)
        self.t_last = where(new, clock - age, self.t_last)
        span = self.t_last - self.t_prev
        known = (self.t_prev >= 0.0) & (span > 1e-4)
        rate = where(known, (self.s_last - self.s_prev) / maximum(span, 1e-4), 0.0)
        f_lagged = self.f_lagged = self.s_last + rate * (
            clock - self.gains.peak_lag_s - self.t_last
        )
        # The slip means are read only after a catch or a regrasp out of the search, and both
        # start them afresh (_forget_peaks): elsewhere they are not kept (1 kHz path).
        if any_(self.gentle | (self.phase == CATCH)):
            self._slip_means(as_size(x.v, n), as_size(x.w, n), f_lagged, dt)

    def _slip_means(self, v: Value, w: Value, f_lagged: Value, dt: float) -> None:
        """Estimate the minimum from each whole slip, translational and rotational.

        From the slip velocity's rise past a threshold to its fall below it, (3.4)
        integrated gives 0 = g cos(phi) T - (mu / m) int F dt: the mean force over the slip
        is m g cos(phi) / mu, the kinetic minimum; (3.5) gives the same for rotation. The
        force is taken ``peak_lag_s`` back, as the filtered velocity lags the true one.
        """
        gn = self.gains
        top = (gn.mean_min_s, gn.mean_top_ratio)
        self.v_sum, self.v_span, self.v_top, v_mean = _whole_slip_mean(
            v, gn.mean_v_m_s, self.v_sum, self.v_span, self.v_top, f_lagged, dt, *top
        )
        self.w_sum, self.w_span, self.w_top, w_mean = _whole_slip_mean(
            w, gn.mean_w_rad_s, self.w_sum, self.w_span, self.w_top, f_lagged, dt, *top
        )
        self.f_mean = maximum(self.f_mean, maximum(v_mean, w_mean))
        # The same over a micro-slip that stays below those thresholds (past a third of
        # them, and half of them at its top: not the sensors' noise).
        small = (gn.mean_min_s, 1.5)
        self.vs_sum, self.vs_span, self.vs_top, v_mean = _whole_slip_mean(
            v, gn.mean_v_m_s / 3, self.vs_sum, self.vs_span, self.vs_top, f_lagged, dt, *small
        )
        self.ws_sum, self.ws_span, self.ws_top, w_mean = _whole_slip_mean(
            w, gn.mean_w_rad_s / 3, self.ws_sum, self.ws_span, self.ws_top, f_lagged, dt, *small
        )
        self.f_small = maximum(self.f_small, maximum(v_mean, w_mean))

    def start_regrasp(self, mask: Value, force: Value, theta: Value) -> None:
        """Start a regrasp at the measured ``force``: it is a lower bound of the minimum.

        The force failed to hold, so the estimates start no lower (a_hat g >= F,
        b_hat cos(theta) >= F) and the slip-velocity peaks are taken afresh.
        """
        n = self.n
        if not any_(mask):
            return
        f = as_size(force, n)
        self.a_hat = where(mask, maximum(self.a_hat, f / self.g), self.a_hat)
        c = maximum(cos(as_size(theta, n)), 1e-3)
        self.b_hat = where(mask, maximum(self.b_hat, f / c), self.b_hat)
        self._forget_peaks(mask)
        self.f_c = where(mask, f, self.f_c)
        # A regrasp out of the search (RELAX, CATCH) ramps to measure the minimum; out of a
        # kept hold (transport, a knock) the full law reacts.
        self.searched = where(mask, self.relaxed & self.relaxing, self.searched)
        self.gentle = where(mask, self.searched & (self.f_slip <= 0.0), self.gentle)

    def hold_target(self, x: LawInput, hold: Value, dt: float, held: Value) -> Value:
        """Return the relaxing, then kept hold force where ``hold``, ``held`` elsewhere.

        See the class docstring for the relaxing and kept hold force.
        """
        gn, n = self.gains, self.n
        phase = self.phase
        active = hold & (phase != ADAPT)
        if not any_(active):
            return held
        theta = as_size(x.theta, n)
        moved = self.moved + as_size(x.v, n) * dt
        slipped = active & (
            (abs(moved) > gn.slip_step_m) | (abs(theta - self.theta_ref) > gn.angle_step_rad)
        )
        relaxing = active & (phase == RELAX)
        # The force is lowered only once the object has been at rest for rest_s (the
        # creep after the regrasp is not the micro-slip of a too low force).
        rest = where(slipped, 0.0, where(active, self.rest + dt, self.rest))
        lowering = self.lowering & relaxing
        found = relaxing & lowering & slipped  # the slip force
        lower = relaxing & not_(slipped) & (rest >= gn.rest_s)
        f_h = self.f_h
        # Fast towards the regrasp's lower estimate (f_low (1 + low_margin)), slowly below.
        # (Without a lower estimate, f_low = 0, only slowly.)
        floor_fast = where(self.f_low > 0.0, self.f_low * (1.0 + gn.low_margin), math.inf)
        rate = gn.relax_rate_per_s * f_h + gn.fast_rate_per_s * maximum(f_h - floor_fast, 0.0)
        # Not below the minimum an earlier search found (plus its margin): after a slip out
        # of a kept hold the search only takes back what that regrasp added.
        floor = maximum(self.f_slip, gn.min_force_n)
        lowered = maximum(f_h - rate * dt, floor)
        # A micro-slip step that comes sooner after the previous one than accel_ratio of
        # the interval before it: the slip accelerates, the force is too low. A lone step
        # after rest (the hold force dipping by its noise) and a decelerating creep (the
        # force already raised) do not raise it.
        since = self.rest + dt
        accelerating = slipped & (since < gn.accel_ratio * self.interval)
        self.interval = where(slipped, since, self.interval)
        bump = active & (phase == KEEP) & accelerating
        # The first micro-slip while lowering is where static friction let go. The object
        # then slides (kinetic friction is lower when mu_s > mu_k): CATCH raises the force
        # by catch_rate_per_s of itself per second while the slip goes on and notes the
        # force at the peak slip velocity, where kinetic friction balances the load: the
        # minimal force of the sliding object. Once at rest for rest_s the hold is that
        # force plus the margin.
        catching = active & (phase == CATCH)
        v, w = as_size(x.v, n), as_size(x.w, n)
        self._forget_peaks(found)  # found (RELAX) and catching (CATCH) exclude each other
        self._note_peaks(catching & (v > self.v_peak), catching & (w > self.w_peak), v, w)
        ramp = catching & (rest < gn.catch_window_s)
        caught = catching & not_(ramp) & (rest >= gn.rest_s)
        f_h = where(
            bump | ramp,
            self.cap(f_h * (1.0 + where(bump, gn.safety_margin, gn.catch_rate_per_s * dt))),
            where(lower, lowered, f_h),
        )
        self.f_break = where(found, f_h, self.f_break)
        f_h = where(caught, self._kinetic_hold(f_h), f_h)
        self.f_slip = where(caught, f_h, self.f_slip)
        # The relaxation ends at the catch after the first micro-slip (or at the floor).
        at_floor = lower & (lowered <= floor)
        self.phase = where(found, CATCH, where(caught | at_floor, KEEP, phase))
        self.lowering = (self.lowering | lower) & not_(found | at_floor)
        self.rest = rest
        self.f_h = f_h
        # The micro-slip reference is renewed every window_s without slip: mouse glitches
        # (single counts) do not add up over a long hold.
        window = where(active, self.window + dt, self.window)
        renew = slipped | (window >= gn.window_s)
        self.window = where(renew, 0.0, window)
        self.moved = where(renew, 0.0, moved)
        self.theta_ref = where(renew, theta, self.theta_ref)
        # The estimates follow the hold force down (never up: slip raises them in REGRASP).
        g_eff = self.g * cos(as_size(x.phi, n))
        self.a_hat = where(active, minimum(self.a_hat, f_h / g_eff), self.a_hat)
        self.b_hat = where(active, minimum(self.b_hat, f_h / maximum(cos(theta), 1e-3)), self.b_hat)
        # The damping terms of (3.9) and (3.14) on top: slip raises the force at once.
        damp = gn.hold_damping * (
            gn.k1 * maximum(as_size(x.v, n), 0.0) + gn.k2 * maximum(as_size(x.w, n), 0.0)
        )
        return where(active, self.cap(f_h + damp), held)

    @property
    def relaxing(self) -> Value:
        """Whether an object's hold force is still being lowered towards micro-slip."""
        return (self.phase == RELAX) | (self.phase == CATCH)


@dataclass(frozen=True)
class NestedGains:
    """Gains of (2.22): k1 N/(m/s), gamma1 N/m, inner gain k2 in (cm/s)/N.

    Defaults are table 2.4 (the experiments); table 2.2 gives the simulation values.
    """

    k1: float = 600.0
    k2: float = 5.0
    gamma1: float = 700.0
    b_hat0: float = 1.4

    @classmethod
    def table_2_2(cls) -> NestedGains:
        """Return the simulation gains of table 2.2."""
        return cls(k1=8.0, k2=20.0, gamma1=60.0, b_hat0=2.0)


class NestedAdaptiveLaw(ForceLaw):
    """Simplified nested adaptive law (2.22) for translational slip only (chapter 2).

    F_d = b_hat + k1 v, db_hat/dt = gamma1 v, v_g = -k2 (F_a - F_d).
    """

    name = "nested"

    def __init__(
        self, n: int | None = 1, gains: NestedGains | None = None, limits: Limits | None = None
    ):
        self.gains = gains or NestedGains()
        super().__init__(n, limits, self.gains.k2)

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        return {"b_hat": full(self.n, self.gains.b_hat0)}

    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """One tick of (2.22): F_d = b_hat + k1 v, db_hat/dt = gamma1 v."""
        gn, n, fmax = self.gains, self.n, self._max_force
        v = as_size(x.v, n)
        b_hat = self.b_hat
        f_d = clamp(b_hat + gn.k1 * v, 0.0, fmax)  # (2.22) / (2.5)
        b_hat = self.b_hat = clamp(b_hat + gn.gamma1 * v * dt, 0.0, fmax)
        zero = full(n, 0.0)
        return LawOutput(self.inner(as_size(x.force, n), f_d), f_d, f_d, zero, b_hat, zero)

    def hold_force(self, out: LawOutput, theta: Value) -> Value:
        """(2.22) at rest (v = 0): b_hat."""
        return self.cap(out.a_hat_g)


@dataclass(frozen=True)
class BacksteppingGains:
    """Gains of the chapter-2 backstepping law, table 2.2 (SI: N, m, s).

    ``kappa_hat0`` (the initial stiffness estimate, N/m) is not given by the thesis; the
    default is 1000 N/m, two thirds of the true 15 N/cm of table 2.1.
    """

    k1: float = 8.0
    k2: float = 20.0
    gamma1: float = 60.0
    gamma2: float = 2.0
    gamma3: float = 2.0
    b_hat0: float = 2.0
    theta_hat0: tuple[float, float] = (1.0, 0.5)
    kappa_hat0: float = 1000.0
    kappa_min: float = 100.0  # projection floor of kappa_hat (it is divided by)
    kappa_max: float = 1e5
    theta_bound: float = 1e3


class BacksteppingLaw(ForceLaw):
    """Adaptive backstepping, chapter 2: (2.5), (2.11), (2.14), (2.19), (2.20).

    F_d = b_hat + k1 v;  db_hat/dt = gamma1 v;  F_e = F_a - F_d;  Y = [k1, -k1 F_a];
    u = v - k2 F_e + db_hat/dt + Y theta_hat;  v_g = u / kappa_hat;
    dkappa_hat/dt = gamma2 u F_e / kappa_hat;  dtheta_hat/dt = -gamma3 Y^T F_e.

    The two components of theta_hat are the states ``theta_hat_1`` and ``theta_hat_2``
    (:attr:`theta_hat` stacks them).
    """

    name = "backstepping"

    def __init__(
        self,
        n: int | None = 1,
        gains: BacksteppingGains | None = None,
        limits: Limits | None = None,
    ):
        self.gains = gains or BacksteppingGains()
        super().__init__(n, limits, 1.0)

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        gn, n = self.gains, self.n
        theta1, theta2 = gn.theta_hat0
        return {
            "b_hat": full(n, gn.b_hat0),
            "kappa_hat": full(n, gn.kappa_hat0),
            "theta_hat_1": full(n, theta1),
            "theta_hat_2": full(n, theta2),
        }

    @property
    def theta_hat(self) -> np.ndarray | tuple[float, float]:
        """theta_hat of (2.20): shape (n, 2), or a pair of floats in scalar mode."""
        if self.n is None:
            return (self.theta_hat_1, self.theta_hat_2)
        return np.stack([self.theta_hat_1, self.theta_hat_2], axis=1)

    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """One tick of the backstepping law: (2.5), (2.11), (2.14), (2.19), (2.20)."""
        gn, n, fmax, vmax = self.gains, self.n, self._max_force, self._max_speed
        k1, bound = gn.k1, gn.theta_bound
        v, fa = as_size(x.v, n), as_size(x.force, n)
        kappa_hat = self.kappa_hat
        b_dot = gn.gamma1 * v  # (2.11)
        f_d = clamp(self.b_hat + k1 * v, 0.0, fmax)  # (2.5)
        f_e = fa - f_d  # (2.7)
        y2 = -k1 * fa  # Y = [k1, -k1 F_a] of (2.13)
        u = v - gn.k2 * f_e + b_dot + (k1 * self.theta_hat_1 + y2 * self.theta_hat_2)
        v_g = clamp(u / kappa_hat, -vmax, vmax)  # (2.14)
        k_dot = gn.gamma2 * u * f_e / kappa_hat  # (2.19)
        th1_dot = -gn.gamma3 * k1 * f_e  # (2.20)
        th2_dot = -gn.gamma3 * y2 * f_e
        b_hat = self.b_hat = clamp(self.b_hat + b_dot * dt, 0.0, fmax)
        self.kappa_hat = clamp(kappa_hat + k_dot * dt, gn.kappa_min, gn.kappa_max)
        self.theta_hat_1 = clamp(self.theta_hat_1 + th1_dot * dt, -bound, bound)
        self.theta_hat_2 = clamp(self.theta_hat_2 + th2_dot * dt, -bound, bound)
        zero = full(n, 0.0)
        return LawOutput(v_g, f_d, f_d, zero, b_hat, zero)

    def hold_force(self, out: LawOutput, theta: Value) -> Value:
        """(2.5) at rest (v = 0): b_hat."""
        return self.cap(out.a_hat_g)


class FixedForceLaw(ForceLaw):
    """Baseline: squeeze to a fixed force (default the hardware limit) regardless of slip."""

    name = "fixed"

    def __init__(
        self,
        n: int | None = 1,
        force_n: float | None = None,
        limits: Limits | None = None,
        inner_gain_cm: float = 0.95,
    ):
        super().__init__(n, limits, inner_gain_cm)
        self.force_n = self._max_force if force_n is None else float(force_n)
        if not 0 < self.force_n <= self.limits.max_force_n:
            raise ValueError(
                f"the fixed force must be in (0, max_force_n = "
                f"{self.limits.max_force_n:g}] N, got {self.force_n:g}"
            )

    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """One tick: the inner loop towards the fixed force."""
        n = self.n
        f_d, zero = full(n, self.force_n), full(n, 0.0)
        return LawOutput(self.inner(as_size(x.force, n), f_d), f_d, f_d, zero, zero, zero)


@dataclass(frozen=True)
class SlipServoGains:
    """PR2 slip servo (Romano et al. 2011): x1.002 per 1 kHz tick with slip."""

    factor_per_tick: float = 1.002
    tick_s: float = 1e-3
    slip_threshold_m_s: float = 5e-4
    w_threshold_rad_s: float = 0.02
    k_inner_cm: float = 0.95


class SlipServoLaw(ForceLaw):
    """Baseline: F_d starts at the contact force and grows x1.002 per 1 kHz tick of slip."""

    name = "slip_servo"

    def __init__(
        self, n: int | None = 1, gains: SlipServoGains | None = None, limits: Limits | None = None
    ):
        self.gains = gains or SlipServoGains()
        super().__init__(n, limits, self.gains.k_inner_cm)

    def _initial_state(self, force: Value | None) -> dict[str, Value]:
        n = self.n
        return {"f_d": full(n, math.nan) if force is None else copy(as_size(force, n))}

    def step(self, x: LawInput, dt: Value) -> LawOutput:
        """One tick: F_d grows by ``factor_per_tick`` per ``tick_s`` while slipping, else holds."""
        gn, n = self.gains, self.n
        fa = as_size(x.force, n)
        f_d = where(isnan(self.f_d), fa, self.f_d)
        slipping = (abs(as_size(x.v, n)) > gn.slip_threshold_m_s) | (
            abs(as_size(x.w, n)) > gn.w_threshold_rad_s
        )
        grow = gn.factor_per_tick ** (dt / gn.tick_s)
        f_d = self.f_d = clamp(where(slipping, f_d * grow, f_d), 0.0, self._max_force)
        zero = full(n, 0.0)
        return LawOutput(self.inner(fa, f_d), f_d, f_d, zero, zero, zero)


LAWS = ("switched", "switched_fn3", "relax", "nested", "backstepping", "fixed", "slip_servo")


@dataclass(frozen=True)
class LawConfig:
    """Which law and its gains, as the controller node and the harness build it."""

    name: str = "switched"
    switched: SwitchedGains = field(default_factory=SwitchedGains)
    relax: RelaxGains = field(default_factory=RelaxGains)
    nested: NestedGains = field(default_factory=NestedGains)
    backstepping: BacksteppingGains = field(default_factory=BacksteppingGains)
    fixed_force_n: float | None = None
    limits: Limits = field(default_factory=Limits)


def make_law(config: LawConfig, n: int | None = 1) -> ForceLaw:
    """Build the law named by ``config.name`` for ``n`` objects (None: one, on floats)."""
    if config.name == "switched":
        return SwitchedAdaptiveLaw(n, config.switched, config.limits)
    if config.name == "switched_fn3":
        return SwitchedAdaptiveLaw(n, config.switched, config.limits, footnote3=True)
    if config.name == "relax":
        return RelaxLaw(n, config.relax, config.limits)
    if config.name == "nested":
        return NestedAdaptiveLaw(n, config.nested, config.limits)
    if config.name == "backstepping":
        return BacksteppingLaw(n, config.backstepping, config.limits)
    if config.name == "fixed":
        return FixedForceLaw(n, config.fixed_force_n, config.limits, config.switched.k3)
    if config.name == "slip_servo":
        return SlipServoLaw(n, SlipServoGains(k_inner_cm=config.switched.k3), config.limits)
    raise ValueError(f"unknown law '{config.name}'; choose one of {', '.join(LAWS)}")
