"""Plant: a two-finger gripper holding an object that can slip, for one object or many.

State and equations (thesis chapter 3), per object, at a fixed step ``dt``:

* Gripper (3.6), (3.7): the fingers close at velocity ``v_f`` that follows the commanded
  ``v_g`` through a first-order actuator lag, limited by the maximum speed and the travel.
  The applied force is the contact stiffness times the squeeze past contact,
  ``F_a = kappa * max(w_obj - gap, 0)`` so ``dF_a/dt = kappa v_g`` in contact. ``kappa``
  is the series stiffness of the pads and the object; the object's deformation is
  ``F_a / k_obj``.
* Translational slip (3.4): ``m dv/dt = m g cos(phi) - mu F_a`` while slipping (``mu``
  the kinetic coefficient), with Coulomb stick: a stuck object (v = 0) stays stuck while
  ``mu_s F_a >= m g cos(phi)`` (``mu_s = static_ratio mu`` the static coefficient), and
  v never goes negative.
* Rotational slip (3.5): ``I dw/dt = m g r cos(phi) cos(theta) - beta F_a`` with the same
  stick rule (``beta_s = static_ratio beta``), w >= 0, theta the slip angle.
* Lift: ``LiftMode.ARM`` raises the fingers at ``lift_speed`` by ``lift_height`` from
  where they are (so a second grasp after a release lifts again); while the
  grip cannot carry the weight the object stays on its base and the fingers slide along it
  at the lift speed (static friction, ``mu_s F_a``, decides whether the fingers start to
  slide, kinetic friction, ``mu F_a``, whether sliding fingers take the object along);
  once friction carries it, it leaves the base with the fingers and (3.4), (3.5) govern
  it; if it slips back down to the base it rests there again. An object whose weight the
  pads carry but not its gravity torque (static ``beta_s F``, or kinetic ``beta F`` while
  it turns, below ``m g r cos(phi) cos(theta)``) tips about its base edge instead, the edge
  ``b`` (``GraspObject.base_edge_m``) from the contact on the COM side: the edge stays on
  the base, which takes the rest of the torque, and the object turns in the pads at
  ``w = lift_speed / (b cos(theta))`` (the grasp height's own term of the tipping
  kinematics neglected), until the pads carry the torque and it leaves the base turning at
  that rate (an object with no base edge, ``base_edge_m`` None, rests on a stand that holds
  it level until the pads carry its weight). Otherwise the base blocks rotation.
  ``LiftMode.REMOVE_BASE`` takes the base away at once (the protocol text of chapter 3).
* Transport (:class:`TransportParams`, :meth:`GripperPlant.start_transport`): the arm
  moves the fingers up by ``distance_m`` and back down, each leg a cycloidal move (sine
  acceleration, peak ``peak_accel_m_s2``, at rest at both ends), with a pause between.
  The arm's upward acceleration ``a`` adds to gravity in the fingers' frame: the load is
  ``m (g + a) cos(phi)`` in (3.4) and (3.5). An object that slips more than the pad
  length after the transport began has left the fingers (``lost``).
* Sensors see: the surface displacement under the two mice,
  ``y_i = s + x_i theta + c`` with ``s`` the translational slip, ``x_i`` the mouse's
  offset from the rotation axis (mouse 2 on the COM side) and ``c`` the apparent motion a
  mouse reports while the surface comes into focus: during the first ``acquisition_m`` of
  squeeze the pads report ``creep_ratio`` times the closing speed (this is what makes the
  contact visible to the mice during the initial grasp); deeper in contact, none.

Positive y is along gravity (the object moving down relative to the fingers).

One implementation serves both uses (see :mod:`grasp_common.arrays`): a scalar plant
(``scalar=True``) steps one object on Python floats, an array plant steps ``n`` objects on
arrays of shape (n,) with the same numbers.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from grasp_common.arrays import (
    Value,
    any_,
    as_size,
    compiled_for_floats,
    copy,
    cos,
    falses,
    finite_or,
    float_methods,
    full,
    isfinite,
    isnan,
    maximum,
    minimum,
    not_,
    ops,
    sin,
    sizer,
    values,
    where,
)
from grasp_common.constants import SENSOR_SEPARATION_M, G
from gripper_sim.objects import GraspObject

_HALF_PI = math.pi / 2


class LiftMode(enum.StrEnum):
    """How the object leaves its base: lifted by the arm, or the base removed (module docstring)."""

    ARM = "arm"
    REMOVE_BASE = "remove_base"


_ARM, _REMOVE_BASE = LiftMode.ARM, LiftMode.REMOVE_BASE  # (a global is cheaper to look up)


@dataclass(frozen=True)
class GripperParams:
    """Hardware limits and mechanics of the gripper (UCF-MANUS-like two-finger gripper)."""

    max_speed_m_s: float = 0.05
    max_force_n: float = 40.0
    travel_m: float = 0.09
    pad_stiffness_n_per_m: float = 6000.0
    actuator_tau_s: float = 0.004
    initial_clearance_m: float = 0.004  # gap - object width at the start
    creep_ratio: float = 0.1  # apparent surface motion per unit of closing speed ...
    acquisition_m: float = 3e-4  # ... during the first 0.3 mm of squeeze
    sensor_separation_m: float = SENSOR_SEPARATION_M
    pad_length_m: float = 0.040  # slip beyond this and the object leaves the fingers

    def __post_init__(self) -> None:
        for name in (
            "max_speed_m_s",
            "max_force_n",
            "travel_m",
            "pad_stiffness_n_per_m",
            "actuator_tau_s",
            "sensor_separation_m",
            "pad_length_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"GripperParams.{name} must be > 0, got {value!r}")


@dataclass(frozen=True)
class TransportParams:
    """The transport move after the hold: up ``distance_m`` and back down.

    Each leg is a cycloidal move of duration ``T = sqrt(2 pi distance / peak_accel)``:
    ``a(tau) = +-peak_accel sin(2 pi tau / T)``, velocity ``peak_accel T / (2 pi)
    (1 - cos(2 pi tau / T))``, at rest at both ends. Going up the arm first accelerates
    upwards (the load rises to ``m (g + peak_accel)``) and then decelerates; going down it
    first accelerates downwards and then decelerates (``m (g + peak_accel)`` again at the
    end). The defaults: 0.1 m, peak 0.5 g, T = 0.36 s per leg, 0.2 s pause, 0.92 s in all.
    """

    peak_accel_m_s2: float = 0.5 * G
    distance_m: float = 0.10
    pause_s: float = 0.2

    def __post_init__(self) -> None:
        if not (0.0 < self.peak_accel_m_s2 <= 2.0 * G):
            raise ValueError(
                f"transport peak acceleration must be in (0, 2 g], got {self.peak_accel_m_s2!r}"
            )
        if not (0.0 < self.distance_m <= 1.0):
            raise ValueError(f"transport distance must be in (0, 1] m, got {self.distance_m!r}")
        if not (0.0 <= self.pause_s <= 10.0):
            raise ValueError(f"transport pause must be in [0, 10] s, got {self.pause_s!r}")

    @property
    def leg_s(self) -> float:
        """Duration T of one leg, s."""
        return math.sqrt(2.0 * math.pi * self.distance_m / self.peak_accel_m_s2)

    @property
    def total_s(self) -> float:
        """Duration of the whole move, s."""
        return 2.0 * self.leg_s + self.pause_s

    def motion(self, tau: Value) -> tuple[Value, Value]:
        """Return arm acceleration (m/s^2, up positive) and velocity (m/s) at ``tau`` s after start.

        Both are zero before the start, in the pause and after the end.
        """
        leg, a_max = self.leg_s, self.peak_accel_m_s2
        down_start = leg + self.pause_s
        up = (tau >= 0.0) & (tau < leg)
        down = (tau >= down_start) & (tau < down_start + leg)
        phase = 2.0 * math.pi / leg * where(down, tau - down_start, tau)
        sign = where(down, -1.0, 1.0)
        moving = up | down
        acc = where(moving, sign * a_max * sin(phase), 0.0)
        vel = where(moving, sign * a_max * leg / (2.0 * math.pi) * (1.0 - cos(phase)), 0.0)
        return acc, vel


@dataclass(frozen=True)
class LiftParams:
    """The lift: its mode, speed (m/s) and height (m)."""

    mode: LiftMode = LiftMode.ARM
    speed_m_s: float = 0.005
    height_m: float = 0.02

    def __post_init__(self) -> None:
        if not (0.0 < self.speed_m_s <= 0.2):
            raise ValueError(f"lift speed must be in (0, 0.2] m/s, got {self.speed_m_s!r}")
        if not (0.0 < self.height_m <= 0.5):
            raise ValueError(f"lift height must be in (0, 0.5] m, got {self.height_m!r}")


def _per_object(objects: list[GraspObject], name: str, n: int | None) -> Value:
    return values(n, [getattr(o, name) for o in objects])


def _as_mask(mask: object, n: int | None) -> object:
    """``mask`` as a bool (scalar mode) or a bool array of shape (n,)."""
    if n is None:
        return bool(mask)
    return np.broadcast_to(np.asarray(mask, dtype=bool), (n,))


@dataclass
class PlantState:
    """Explicit state, one entry per object.

    Floats and bools in scalar mode, else (n,) arrays.
    """

    gap: Value  # finger opening, m
    finger_velocity: Value  # closing velocity, m/s
    v: Value  # translational slip velocity, m/s (>= 0)
    w: Value  # rotational slip velocity, rad/s (>= 0)
    slip: Value  # cumulative translational slip s, m
    theta: Value  # slip angle, rad
    creep: Value  # tangential creep c, m
    lift_height: Value  # finger height above the start, m
    lift_target: Value  # finger height at which the current lift ends, m
    object_height: Value  # object height above its base, m
    on_base: Value  # bool
    lifting: Value  # bool: the arm is raising the fingers
    lifted_off: Value  # bool: the object has left the base at least once
    peak_force: Value
    crushed: Value  # bool, latched
    lost: Value  # bool: slipped out of the fingers
    transport_t0: Value  # when the transport started, s (NaN: not started)
    transport_slip0: Value  # translational slip at the transport's start, m
    arm_accel: Value  # upward acceleration of the arm (transport), m/s^2
    t: float = 0.0


@dataclass
class PlantOutput:
    """What the plant shows the world after a step.

    Floats in scalar mode, else arrays with one entry per object.
    """

    force: Value  # true applied force F_a, N
    surface1: Value  # surface displacement under mouse 1, m
    surface2: Value  # surface displacement under mouse 2 (COM side), m
    in_contact: Value  # bool: the pads touch the object
    v: Value
    w: Value
    deformation: Value  # m
    gap: Value
    finger_velocity: Value
    object_height: Value
    on_base: Value

    @property
    def surface(self) -> np.ndarray:
        """Surface displacement under mouse 1, 2: shape (n, 2), or (2,) in scalar mode."""
        return np.stack([self.surface1, self.surface2], axis=-1)


@dataclass
class GripperPlant:
    """The plant of (3.4), (3.5), (3.7) for ``len(objects)`` objects at once.

    ``step(v_cmd)`` advances every object by ``dt`` with closing-velocity commands
    ``v_cmd`` (m/s, positive closes). Commands beyond the speed limit are clipped and the
    fingers stop at the travel ends; the force limit is the driver's job (a safety stop),
    the plant reports ``peak_force`` so tests can check it was never exceeded.

    ``scalar=True`` (exactly one object) runs the same equations on Python floats: state,
    per-object constants, commands and outputs are floats and bools and ``n`` is None.
    Otherwise they are arrays of shape (n,).
    """

    objects: list[GraspObject]
    gripper: GripperParams = field(default_factory=GripperParams)
    lift: LiftParams = field(default_factory=LiftParams)
    dt: float = 1e-3
    g: float = G
    scalar: bool = field(default=False, kw_only=True)
    transport: TransportParams = field(default_factory=TransportParams, kw_only=True)

    def __post_init__(self) -> None:
        if not self.objects:
            raise ValueError("GripperPlant needs at least one object")
        if self.scalar and len(self.objects) != 1:
            raise ValueError(
                f"a scalar GripperPlant takes exactly one object, got {len(self.objects)}"
            )
        if not (0 < self.dt <= 0.01):
            raise ValueError(f"dt must be in (0, 0.01] s, got {self.dt!r}")
        o = self.objects
        n = self.n = None if self.scalar else len(o)
        self._op = ops(n)  # the element-wise operations for floats or for arrays
        self._size = sizer(n)  # as_size(., n)
        self.mass = _per_object(o, "mass_kg", n)
        self.mu = _per_object(o, "mu", n)  # kinetic
        self.beta = _per_object(o, "beta_m", n)
        self.mu_s = _per_object(o, "mu_s", n)  # static
        self.beta_s = _per_object(o, "beta_s_m", n)
        self.r = _per_object(o, "com_offset_m", n)
        edges = [o.base_edge_m for o in o]
        self.tips = _as_mask([e is not None for e in edges] if n else edges[0] is not None, n)
        self.base_edge = values(n, [1.0 if e is None else e for e in edges])
        self.inertia = _per_object(o, "inertia_kgm2", n)
        self.k_obj = _per_object(o, "stiffness_n_per_m", n)
        self.crush = _per_object(o, "crush_force_n", n)
        self.width = _per_object(o, "width_m", n)
        self.cos_phi = cos(_per_object(o, "roll_rad", n))
        self.g_eff = self.g * self.cos_phi
        kp = self.gripper.pad_stiffness_n_per_m
        self.kappa = 1.0 / (1.0 / kp + 1.0 / self.k_obj)
        half = self.gripper.sensor_separation_m / 2.0
        e = _per_object(o, "pivot_offset_m", n)
        self.mouse_x1 = -half + e  # offsets of the mice from the rotation axis, m
        self.mouse_x2 = half + e
        self.reset()
        # Scalar mode: the one output object that step() updates in place.
        self._reused = self.output() if self.scalar else None
        float_methods(self, n, "step")  # its operations written out on floats

    @property
    def mouse_x(self) -> np.ndarray:
        """Offsets of mouse 1, 2 from the rotation axis: shape (n, 2), or (2,)."""
        return np.stack([self.mouse_x1, self.mouse_x2], axis=-1)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Fingers open by the initial clearance, object at rest on its base."""
        n = self.n
        gap = minimum(self.width + self.gripper.initial_clearance_m, self.gripper.travel_m)
        self.state = PlantState(
            gap=gap,
            finger_velocity=full(n, 0.0),
            v=full(n, 0.0),
            w=full(n, 0.0),
            slip=full(n, 0.0),
            theta=full(n, 0.0),
            creep=full(n, 0.0),
            lift_height=full(n, 0.0),
            lift_target=full(n, 0.0),
            object_height=full(n, 0.0),
            on_base=not_(falses(n)),
            lifting=falses(n),
            lifted_off=falses(n),
            peak_force=full(n, 0.0),
            crushed=falses(n),
            lost=falses(n),
            transport_t0=full(n, math.nan),
            transport_slip0=full(n, 0.0),
            arm_accel=full(n, 0.0),
        )
        self._transporting = False  # any transport under way (skips the profile if not)

    def set_contact_force(self, force_n: Value) -> None:
        """Place the fingers so that they already squeeze with ``force_n`` (for tests)."""
        self.state.gap = self.width - as_size(force_n, self.n) / self.kappa

    def start_lift(self, mask: Value = True) -> None:
        """Start the lift (ARM mode) or remove the base (REMOVE_BASE mode).

        An ARM lift raises the fingers by ``lift.height_m`` from their current height (a
        lift still under way, from an earlier grasp, goes on to that new end).
        """
        m = _as_mask(mask, self.n)
        s = self.state
        if self.lift.mode is LiftMode.ARM:
            s.lift_target = where(m, s.lift_height + self.lift.height_m, s.lift_target)
            s.lifting = s.lifting | m
        else:
            s.on_base = s.on_base & not_(m)
            s.lifted_off = s.lifted_off | m

    def start_transport(self, mask: Value = True) -> None:
        """Start the transport move (:class:`TransportParams`) where ``mask``, once per object.

        An object whose transport has started keeps its start time.
        """
        m = _as_mask(mask, self.n)
        s = self.state
        new = m & isnan(s.transport_t0)
        if not any_(new):
            return
        s.transport_t0 = where(new, s.t, s.transport_t0)
        s.transport_slip0 = where(new, s.slip, s.transport_slip0)
        self._transporting = True

    def transport_done(self) -> Value:
        """Per object: its transport started and ended."""
        t0 = self.state.transport_t0
        return isfinite(t0) & (self.state.t - finite_or(t0, 0.0) >= self.transport.total_s)

    # ------------------------------------------------------------------ outputs
    def force(self) -> Value:
        """Return the true applied force F_a = kappa * squeeze (3.6)."""
        return self.kappa * maximum(self.width - self.state.gap, 0.0)

    def output(self) -> PlantOutput:
        """Return the outputs of the current state, a new object (arrays are copies)."""
        return self._outputs(self.force(), None)

    def _outputs(self, f: Value, out: PlantOutput | None) -> PlantOutput:
        """Return the outputs for force ``f``: written into ``out`` (scalar mode), else new."""
        s = self.state
        theta = s.theta
        base = s.slip + s.creep  # y_i = s + x_i theta + c
        surface1 = base + self.mouse_x1 * theta
        surface2 = base + self.mouse_x2 * theta
        if out is None:
            return PlantOutput(
                force=f,
                surface1=surface1,
                surface2=surface2,
                in_contact=f > 0.0,
                v=copy(s.v),
                w=copy(s.w),
                deformation=f / self.k_obj,
                gap=copy(s.gap),
                finger_velocity=copy(s.finger_velocity),
                object_height=copy(s.object_height),
                on_base=copy(s.on_base),
            )
        out.force = f
        out.surface1 = surface1
        out.surface2 = surface2
        out.in_contact = f > 0.0
        out.v = s.v
        out.w = s.w
        out.deformation = f / self.k_obj
        out.gap = s.gap
        out.finger_velocity = s.finger_velocity
        out.object_height = s.object_height
        out.on_base = s.on_base
        return out

    @property
    def f_gt(self) -> Value:
        """Ground-truth minimal force of each object, N."""
        return _per_object(self.objects, "f_gt_n", self.n)

    # ------------------------------------------------------------------ dynamics
    @compiled_for_floats
    def step(self, v_cmd: Value) -> PlantOutput:
        """Advance by ``dt`` with closing-velocity commands ``v_cmd`` (m/s).

        Array mode returns a new :class:`PlantOutput` of copies. Scalar mode returns one
        output object that every step updates in place: it is valid until the next step
        (take :meth:`output` for a snapshot that stays).
        """
        s, gp, lp, dt = self.state, self.gripper, self.lift, self.dt
        op = self._op
        width, kappa, mass, g_eff = self.width, self.kappa, self.mass, self.g_eff
        vmax = gp.max_speed_m_s
        travel = gp.travel_m
        cmd = op.finite_or(op.clamp(self._size(v_cmd), -vmax, vmax), 0.0)
        # Gripper (3.7): first-order actuator, travel limits.
        fv = s.finger_velocity
        fv += dt / (gp.actuator_tau_s + dt) * (cmd - fv)
        gap = s.gap - fv * dt
        at_end = (gap <= 0.0) | (gap >= travel)
        gap = op.clamp(gap, 0.0, travel)
        fv = op.where(at_end, 0.0, fv)
        squeeze = width - gap
        f = kappa * op.maximum(squeeze, 0.0)  # (3.6)
        acquiring = (f > 0.0) & (squeeze <= gp.acquisition_m)
        s.creep += op.where(acquiring, gp.creep_ratio * abs(fv) * dt, 0.0)
        # Lift profile.
        lifting = s.lifting
        lift_v = op.where(lifting, lp.speed_m_s, 0.0)
        s.lift_height += lift_v * dt
        done = lifting & (s.lift_height >= s.lift_target)
        s.lift_height = op.where(done, s.lift_target, s.lift_height)
        s.lifting = lifting & op.not_(done)
        arm_v = lift_v
        if self._transporting:  # the transport profile adds to the load and the height
            acc_arm, vel_arm = self.transport.motion(s.t - op.finite_or(s.transport_t0, s.t + 1.0))
            s.arm_accel = acc_arm  # (the lift's own height is not changed by it)
            arm_v = lift_v + vel_arm
            g_eff = (self.g + acc_arm) * self.cos_phi
            if not op.any_(op.isfinite(s.transport_t0) & op.not_(self.transport_done())):
                self._transporting = False
                s.arm_accel = full(self.n, 0.0)

        weight = mass * g_eff  # m (g + a) cos(phi)
        friction = self.mu * f  # kinetic
        v = s.v
        # Objects on the base: the fingers slide along them until friction carries them;
        # resting fingers start to slide past static friction, sliding ones take the
        # object along once kinetic friction carries it.
        carry_s = self.mu_s * f >= weight
        carry = op.where(v > 0.0, friction >= weight, carry_s)
        # The same for the gravity torque: an object carried but not held against rotation
        # tips about its base edge while the fingers rise (the edge takes the rest).
        theta = s.theta
        torque = weight * self.r * op.cos(theta)
        rot_friction = self.beta * f  # kinetic
        rot_carry_s = self.beta_s * f >= torque
        rot_carry = op.where(s.w > 0.0, rot_friction >= torque, rot_carry_s)
        on_base = s.on_base
        rising = on_base & (lift_v > 0) & carry
        leave = rising & (rot_carry | op.not_(self.tips))
        tip = rising & op.not_(leave)
        slide = on_base & op.not_(carry)
        on_base = on_base & op.not_(leave)
        s.lifted_off |= leave
        free = op.not_(on_base)
        # Translational slip (3.4) with Coulomb stick (static), v >= 0.
        stuck = (v <= 0.0) & carry_s
        acc = g_eff - friction / mass
        v_free = op.where(stuck, 0.0, op.maximum(v + acc * dt, 0.0))
        v = op.where(free, v_free, op.where(slide, lift_v, 0.0))
        s.slip += v * dt
        # Object height: rises with the fingers, falls by its slip; back on the base at 0.
        object_height = op.where(free, s.object_height + (arm_v - v) * dt, 0.0)
        if lp.mode is _ARM:
            land = free & (object_height <= 0.0) & s.lifted_off
            if op.any_(land):
                on_base = on_base | land
                object_height = op.where(land, 0.0, object_height)
        # Rotational slip (3.5) with Coulomb stick, w >= 0. On the base the object does not
        # turn, except while it tips about its base edge: the edge stays on the base as the
        # fingers rise, lift_v = d(b sin theta)/dt.
        rstuck = (s.w <= 0.0) & rot_carry_s
        alpha = (torque - rot_friction) / self.inertia
        w_free = op.where(rstuck, 0.0, op.maximum(s.w + alpha * dt, 0.0))
        w_tip = op.where(tip, lift_v / (self.base_edge * op.maximum(op.cos(theta), 0.1)), 0.0)
        w = op.where(on_base, w_tip, w_free)
        theta = op.minimum(theta + w * dt, _HALF_PI)
        w = op.where(theta >= _HALF_PI, 0.0, w)
        # Bookkeeping.
        s.gap, s.finger_velocity, s.v, s.w, s.theta = gap, fv, v, w, theta
        s.object_height, s.on_base = object_height, on_base
        s.peak_force = op.maximum(s.peak_force, f)
        s.crushed |= f > self.crush
        if lp.mode is _REMOVE_BASE:
            s.lost |= (s.slip > gp.pad_length_m) & free
        else:  # in transport the pads' length is what holds the object, not the base
            s.lost |= (
                op.isfinite(s.transport_t0) & free & (s.slip - s.transport_slip0 > gp.pad_length_m)
            )
        s.t += dt
        return self._outputs(f, self._reused)
