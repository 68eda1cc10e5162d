"""Plant: a two-finger gripper holding an object that can slip, vectorised over objects.

State and equations (thesis chapter 3), per object, at a fixed step ``dt``:

* Gripper (3.6), (3.7): the fingers close at velocity ``v_f`` that follows the commanded
  ``v_g`` through a first-order actuator lag, limited by the maximum speed and the travel.
  The applied force is the contact stiffness times the squeeze past contact,
  ``F_a = kappa * max(w_obj - gap, 0)`` so ``dF_a/dt = kappa v_g`` in contact. ``kappa``
  is the series stiffness of the pads and the object; the object's deformation is
  ``F_a / k_obj``.
* Translational slip (3.4): ``m dv/dt = m g cos(phi) - mu F_a`` while slipping, with
  Coulomb stick: a stuck object (v = 0) stays stuck while ``mu F_a >= m g cos(phi)``, and
  v never goes negative.
* Rotational slip (3.5): ``I dw/dt = m g r cos(phi) cos(theta) - beta F_a`` with the same
  stick rule, w >= 0, theta the slip angle.
* Lift: ``LiftMode.ARM`` raises the fingers at ``lift_speed`` for ``lift_height``; while the
  grip cannot carry the weight (``mu F_a < m g cos(phi)``) the object stays on its base and
  the fingers slide along it at the lift speed; once friction carries it, it leaves the
  base with the fingers and (3.4), (3.5) govern it; if it slips back down to the base it
  rests there again. ``LiftMode.REMOVE_BASE`` takes the base away at once (the protocol
  text of chapter 3). The base blocks rotation.
* Sensors see: the surface displacement under the two mice,
  ``y_i = s + x_i theta + c`` with ``s`` the translational slip, ``x_i`` the mouse's
  offset from the rotation axis (mouse 2 on the COM side) and ``c`` the apparent motion a
  mouse reports while the surface comes into focus: during the first ``acquisition_m`` of
  squeeze the pads report ``creep_ratio`` times the closing speed (this is what makes the
  contact visible to the mice during the initial grasp); deeper in contact, none.

Positive y is along gravity (the object moving down relative to the fingers).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from grasp_common.arrays import as_vector, clamp
from gripper_sim.objects import G, GraspObject

SENSOR_SEPARATION_M = 0.035


class LiftMode(enum.StrEnum):
    ARM = "arm"
    REMOVE_BASE = "remove_base"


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
        for name in ("max_speed_m_s", "max_force_n", "travel_m", "pad_stiffness_n_per_m",
                     "actuator_tau_s", "sensor_separation_m", "pad_length_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"GripperParams.{name} must be > 0, got {value!r}")


@dataclass(frozen=True)
class LiftParams:
    mode: LiftMode = LiftMode.ARM
    speed_m_s: float = 0.005
    height_m: float = 0.02

    def __post_init__(self) -> None:
        if not (0.0 < self.speed_m_s <= 0.2):
            raise ValueError(f"lift speed must be in (0, 0.2] m/s, got {self.speed_m_s!r}")
        if not (0.0 < self.height_m <= 0.5):
            raise ValueError(f"lift height must be in (0, 0.5] m, got {self.height_m!r}")


def _stack(objects: list[GraspObject], name: str) -> np.ndarray:
    return np.array([getattr(o, name) for o in objects], dtype=float)


@dataclass
class PlantState:
    """Explicit state arrays, one entry per object."""

    gap: np.ndarray  # finger opening, m
    finger_velocity: np.ndarray  # closing velocity, m/s
    v: np.ndarray  # translational slip velocity, m/s (>= 0)
    w: np.ndarray  # rotational slip velocity, rad/s (>= 0)
    slip: np.ndarray  # cumulative translational slip s, m
    theta: np.ndarray  # slip angle, rad
    creep: np.ndarray  # tangential creep c, m
    lift_height: np.ndarray  # finger height above the start, m
    object_height: np.ndarray  # object height above its base, m
    on_base: np.ndarray  # bool
    lifting: np.ndarray  # bool: the arm is raising the fingers
    lifted_off: np.ndarray  # bool: the object has left the base at least once
    peak_force: np.ndarray
    crushed: np.ndarray  # bool, latched
    lost: np.ndarray  # bool: slipped out of the fingers
    t: float = 0.0


@dataclass
class PlantOutput:
    """What the plant shows the world after a step (arrays, one entry per object)."""

    force: np.ndarray  # true applied force F_a, N
    surface: np.ndarray  # (n, 2) surface displacement under mouse 1, 2, m
    in_contact: np.ndarray  # bool: the pads touch the object
    v: np.ndarray
    w: np.ndarray
    deformation: np.ndarray  # m
    gap: np.ndarray
    finger_velocity: np.ndarray
    object_height: np.ndarray
    on_base: np.ndarray


@dataclass
class GripperPlant:
    """The plant of (3.4), (3.5), (3.7) for ``len(objects)`` objects at once.

    ``step(v_cmd)`` advances every object by ``dt`` with closing-velocity commands
    ``v_cmd`` (m/s, positive closes). Commands beyond the speed limit are clipped and the
    fingers stop at the travel ends; the force limit is the driver's job (a safety stop),
    the plant reports ``peak_force`` so tests can check it was never exceeded.
    """

    objects: list[GraspObject]
    gripper: GripperParams = field(default_factory=GripperParams)
    lift: LiftParams = field(default_factory=LiftParams)
    dt: float = 1e-3
    g: float = G

    def __post_init__(self) -> None:
        if not self.objects:
            raise ValueError("GripperPlant needs at least one object")
        if not (0 < self.dt <= 0.01):
            raise ValueError(f"dt must be in (0, 0.01] s, got {self.dt!r}")
        o = self.objects
        self.n = len(o)
        self.mass = _stack(o, "mass_kg")
        self.mu = _stack(o, "mu")
        self.beta = _stack(o, "beta_m")
        self.r = _stack(o, "com_offset_m")
        self.inertia = _stack(o, "inertia_kgm2")
        self.k_obj = _stack(o, "stiffness_n_per_m")
        self.crush = _stack(o, "crush_force_n")
        self.width = _stack(o, "width_m")
        self.g_eff = self.g * np.cos(_stack(o, "roll_rad"))
        kp = self.gripper.pad_stiffness_n_per_m
        self.kappa = 1.0 / (1.0 / kp + 1.0 / self.k_obj)
        half = self.gripper.sensor_separation_m / 2.0
        e = _stack(o, "pivot_offset_m")
        self.mouse_x = np.stack([-half + e, half + e], axis=1)  # offsets from the axis
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        n = self.n
        z = np.zeros(n)
        gap = np.minimum(self.width + self.gripper.initial_clearance_m, self.gripper.travel_m)
        self.state = PlantState(
            gap=gap, finger_velocity=z.copy(), v=z.copy(), w=z.copy(), slip=z.copy(),
            theta=z.copy(), creep=z.copy(), lift_height=z.copy(), object_height=z.copy(),
            on_base=np.ones(n, bool), lifting=np.zeros(n, bool), lifted_off=np.zeros(n, bool),
            peak_force=z.copy(), crushed=np.zeros(n, bool), lost=np.zeros(n, bool))

    def set_contact_force(self, force_n: np.ndarray | float) -> None:
        """Place the fingers so that they already squeeze with ``force_n`` (for tests)."""
        f = np.broadcast_to(np.asarray(force_n, float), (self.n,))
        self.state.gap = self.width - f / self.kappa

    def start_lift(self, mask: np.ndarray | bool = True) -> None:
        """Start the lift (ARM mode) or remove the base (REMOVE_BASE mode)."""
        m = np.broadcast_to(np.asarray(mask, bool), (self.n,))
        s = self.state
        if self.lift.mode is LiftMode.ARM:
            s.lifting = s.lifting | m
        else:
            s.on_base = s.on_base & ~m
            s.lifted_off = s.lifted_off | m

    # ------------------------------------------------------------------ outputs
    def force(self) -> np.ndarray:
        """True applied force F_a = kappa * squeeze (3.6)."""
        return self.kappa * np.maximum(self.width - self.state.gap, 0.0)

    def output(self) -> PlantOutput:
        s = self.state
        f = self.force()
        surface = (s.slip + s.creep)[:, None] + self.mouse_x * s.theta[:, None]
        return PlantOutput(force=f, surface=surface, in_contact=f > 0.0, v=s.v.copy(),
                           w=s.w.copy(), deformation=f / self.k_obj, gap=s.gap.copy(),
                           finger_velocity=s.finger_velocity.copy(),
                           object_height=s.object_height.copy(), on_base=s.on_base.copy())

    @property
    def f_gt(self) -> np.ndarray:
        return np.array([o.f_gt_n for o in self.objects])

    # ------------------------------------------------------------------ dynamics
    def step(self, v_cmd: np.ndarray | float) -> PlantOutput:
        """Advance by ``dt`` with closing-velocity commands ``v_cmd`` (m/s)."""
        s, gp, dt = self.state, self.gripper, self.dt
        cmd = clamp(as_vector(v_cmd, self.n), -gp.max_speed_m_s, gp.max_speed_m_s)
        cmd = np.where(np.isfinite(cmd), cmd, 0.0)
        # Gripper (3.7): first-order actuator, travel limits.
        a = dt / (gp.actuator_tau_s + dt)
        s.finger_velocity += a * (cmd - s.finger_velocity)
        gap = s.gap - s.finger_velocity * dt
        at_end = (gap <= 0.0) | (gap >= gp.travel_m)
        s.gap = clamp(gap, 0.0, gp.travel_m)
        s.finger_velocity[at_end] = 0.0
        f = self.force()
        in_contact = f > 0.0
        acquiring = in_contact & (self.width - s.gap <= gp.acquisition_m)
        s.creep += np.where(acquiring, gp.creep_ratio * np.abs(s.finger_velocity) * dt, 0.0)
        # Lift profile.
        lift_v = np.where(s.lifting, self.lift.speed_m_s, 0.0)
        s.lift_height += lift_v * dt
        done = s.lifting & (s.lift_height >= self.lift.height_m)
        s.lift_height[done] = self.lift.height_m
        s.lifting = s.lifting & ~done

        weight = self.mass * self.g_eff  # m g cos(phi)
        friction = self.mu * f
        # Objects on the base: the fingers slide along them until friction carries them.
        carry = friction >= weight
        leave = s.on_base & (lift_v > 0) & carry
        slide = s.on_base & ~carry
        s.on_base = s.on_base & ~leave
        s.lifted_off |= leave
        free = ~s.on_base
        # Translational slip (3.4) with Coulomb stick, v >= 0.
        stuck = (s.v <= 0.0) & carry
        acc = self.g_eff - friction / self.mass
        v_free = np.where(stuck, 0.0, np.maximum(s.v + acc * dt, 0.0))
        s.v = np.where(free, v_free, np.where(slide, lift_v, 0.0))
        s.slip += s.v * dt
        # Object height: rises with the fingers, falls by its slip; back on the base at 0.
        s.object_height = np.where(free, s.object_height + (lift_v - s.v) * dt, 0.0)
        land = free & (s.object_height <= 0.0) & s.lifted_off
        if self.lift.mode is LiftMode.ARM and land.any():
            s.on_base = s.on_base | land
            s.object_height[land] = 0.0
        # Rotational slip (3.5) with Coulomb stick, w >= 0; the base blocks rotation.
        torque = weight * self.r * np.cos(s.theta)
        rot_friction = self.beta * f
        rstuck = (s.w <= 0.0) & (rot_friction >= torque)
        alpha = (torque - rot_friction) / self.inertia
        w_free = np.where(rstuck, 0.0, np.maximum(s.w + alpha * dt, 0.0))
        s.w = np.where(s.on_base, 0.0, w_free)
        s.theta = np.minimum(s.theta + s.w * dt, math.pi / 2)
        s.w[s.theta >= math.pi / 2] = 0.0
        # Bookkeeping.
        s.peak_force = np.maximum(s.peak_force, f)
        s.crushed |= f > self.crush
        s.lost |= (s.slip > gp.pad_length_m) & free & (self.lift.mode is LiftMode.REMOVE_BASE)
        s.t += dt
        return self.output()
