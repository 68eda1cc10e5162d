"""``gripper_sim``: the simulated gripper and object, in real time (or publishing /clock).

A 1 ms timer steps :class:`gripper_sim.plant.GripperPlant` (scalar mode) as many 1 ms steps as
the steady clock says are due since the first tick, so the simulation keeps real time
despite timer jitter and stalls of the process (at most ``max_catch_up_steps`` per tick; a
longer stall is skipped and counted, and an FSR sample instant skipped with it is taken at
the first step run after the skip, so the force stream never lags the mice's across a
skip). The velocity command is read before every step: composed with the controller, whose
command for a step's sample is computed inside that step's publish, a step that catches up
gets the command of the step before it, as in lockstep, and the composed graph repeats a
lockstep run step for step unless a stall is skipped. Each
step is stamped ``t0 + k dt`` (``t0`` moves with a step of the system clock, an NTP
correction, so the stamps keep to the node clocks that judge their age; counted as
``clock_steps``) and publishes the ground truth (``sim/contact_force``,
``sim/surface``; ``sim/slip`` every 10th step); the gripper backend state ``sim/gripper/state``
(Vector3Stamped: x = gap m, y = d(gap)/dt m/s, z = true force N) goes out every
``1000 / state_rate_hz`` steps. The finger velocity comes from the gripper driver on
``sim/gripper/velocity_command`` (linear.x, m/s, positive closes), read before every step;
without a command for ``command_timeout`` the simulated gripper stops by itself.

With ``publish_clock: true`` the stamps are simulated time from 0 and ``/clock`` is
published every step, for nodes running with ``use_sim_time``. With ``lockstep: true`` as
well, the simulation is synchronous: step k+1 runs as soon as the velocity command computed
from step k's sample arrives (the driver carries the sample's stamp through), so the loop
delay is exactly one step whatever the machine's load, as in the evaluation harness; if
no such command arrives within ``lockstep_timeout`` (wall time) the step runs anyway with
the last command, so the graph never stalls. The simulation then runs as fast as the graph
closes the loop (about real time on two cores), and every node that uses ``use_sim_time``
sees the same, reproducible time.

Services: ``sim/lift`` (std_srvs/Trigger: the arm raises the fingers by ``lift_height``
from where they are, a lift still under way included, or the base is removed, per
``lift_mode``; refused, success false with the reason, once the base is gone) and
``sim/reset`` (object back on its base, fingers open).
"""

from __future__ import annotations

import json
import math
import time
from typing import ClassVar

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_common import contract, inprocess
from grasp_common.clock_step import ClockStepWatch
from grasp_common.hops import StampedPublisher, StampedReader, stamped_subscription
from grasp_common.params import (
    FRAME_PREFIX,
    ParameterError,
    ParamSpec,
    declare,
    frame_id,
    frame_id_spec,
)
from grasp_common.qos import RELIABLE, SERVICE, create_publisher, for_topic, reader_for
from grasp_common.runtime import Health, LatestSample, every, node_main
from gripper_sim.driver_node import (
    SIM_GRIPPER_STATE,
    SIM_GRIPPER_STATE_TYPE,
    SIM_VELOCITY_COMMAND,
)
from gripper_sim.objects import CATALOG, GraspObject, get_object, random_objects
from gripper_sim.plant import GripperParams, GripperPlant, LiftMode, LiftParams

DT_S = 1e-3
DT_NS = 1_000_000
TRUTH_EVERY = 10  # sim/slip at 100 Hz (sim/contact_force and sim/surface every step)
OBJECT_CHOICES = (*CATALOG, "random")
_TWIST = "geometry_msgs/msg/TwistStamped"


def _stamp(header, ns: int) -> None:
    header.stamp.sec, header.stamp.nanosec = divmod(ns, 1_000_000_000)


def choose_object(name: str, seed: int) -> GraspObject:
    """Return a catalog object, or a random novel object drawn with ``seed``."""
    if name == "random":
        return random_objects(1, seed=seed)[0]
    return get_object(name)


class GripperSimNode(Node):
    """The plant of (3.4), (3.5), (3.7) in real time, with its ground truth on sim/*."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec(
            "object",
            "box1",
            "object from the catalog, or 'random'",
            choices=OBJECT_CHOICES,
            read_only=True,
        ),
        ParamSpec("seed", 0, "seed of the random object", 0, 2**31 - 1, read_only=True),
        ParamSpec(
            "lift_mode",
            "arm",
            "arm: the fingers rise at lift_speed; remove_base: the base is taken away at once",
            choices=tuple(m.value for m in LiftMode),
            read_only=True,
        ),
        ParamSpec("lift_speed", 0.005, "arm lift speed", 1e-4, 0.2, unit="m/s", read_only=True),
        ParamSpec("lift_height", 0.02, "arm lift height", 1e-3, 0.5, unit="m", read_only=True),
        ParamSpec(
            "max_speed",
            0.05,
            "finger speed limit of the simulated gripper",
            1e-3,
            1.0,
            unit="m/s",
            read_only=True,
        ),
        ParamSpec(
            "travel", 0.09, "finger travel (largest opening)", 0.01, 0.3, unit="m", read_only=True
        ),
        ParamSpec(
            "publish_clock",
            False,
            "publish /clock (simulated time from 0) every step",
            read_only=True,
        ),
        ParamSpec(
            "state_rate_hz",
            500.0,
            "rate of sim/gripper/state",
            10.0,
            1000.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "fsr_rate_hz",
            contract.FSR_RATE_HZ,
            "sampling rate of the simulated FSR: sim/fsr_force every 1000/rate steps",
            1.0,
            1000.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "command_timeout",
            0.1,
            "the simulated gripper stops without a velocity command for this long",
            0.01,
            5.0,
            unit="s",
        ),
        ParamSpec(
            "max_catch_up_steps",
            40,
            "most 1 ms steps per timer tick; a longer stall is skipped (keep it below the "
            "driver's watchdog_timeout: a simulation further behind has its commands dropped)",
            1,
            1000,
        ),
        ParamSpec(
            "lockstep",
            False,
            "step on the command of the previous step (needs "
            "publish_clock; the others run with use_sim_time)",
            read_only=True,
        ),
        ParamSpec(
            "lockstep_timeout",
            0.1,
            "lockstep: step anyway after this long without the command",
            0.001,
            1.0,
            unit="s",
        ),
        frame_id_spec(contract.FSR_FRAME, "fsr_frame_id", "sim/fsr_force and sim/contact_force"),
        frame_id_spec(contract.FINGER_FRAME, "finger_frame_id", "sim/surface and sim/slip"),
        frame_id_spec(contract.GRIPPER_FRAME, "gripper_frame_id", "sim/gripper/state"),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("gripper_sim", **kwargs)
        p = self.params = declare(self, self.PARAMS, on_change=self._on_params)
        try:
            self.object = choose_object(p["object"], p["seed"])
            lift = LiftParams(LiftMode(p["lift_mode"]), p["lift_speed"], p["lift_height"])
            gripper = GripperParams(max_speed_m_s=p["max_speed"], travel_m=p["travel"])
            self.plant = GripperPlant([self.object], gripper, lift, dt=DT_S, scalar=True)
        except (KeyError, ValueError) as exc:
            raise ParameterError(f"parameter 'object' ({p['object']}): {exc}") from None
        self.sim_time = p["publish_clock"]
        self.lockstep = p["lockstep"]
        if self.lockstep and not self.sim_time:
            raise ParameterError("parameter 'lockstep' needs publish_clock: true")
        self.state_every = max(1, round(1000.0 / p["state_rate_hz"]))
        self.fsr_every = max(1, round(1000.0 / p["fsr_rate_hz"]))
        fsr_frame, finger_frame = frame_id(p, "fsr_frame_id"), frame_id(p, "finger_frame_id")
        self._pub_fsr = StampedPublisher(
            self,
            contract.SIM_FSR_FORCE.type,
            contract.SIM_FSR_FORCE.name,
            for_topic(contract.SIM_FSR_FORCE),
            fsr_frame,
        )
        self._pub_force = StampedPublisher(
            self,
            contract.SIM_CONTACT_FORCE.type,
            contract.SIM_CONTACT_FORCE.name,
            for_topic(contract.SIM_CONTACT_FORCE),
            fsr_frame,
        )
        self._pub_surface = StampedPublisher(
            self,
            contract.SIM_SURFACE.type,
            contract.SIM_SURFACE.name,
            for_topic(contract.SIM_SURFACE),
            finger_frame,
        )
        self._pub_slip = StampedPublisher(
            self,
            contract.SIM_SLIP.type,
            contract.SIM_SLIP.name,
            for_topic(contract.SIM_SLIP),
            finger_frame,
        )
        self._pub_state = StampedPublisher(
            self,
            SIM_GRIPPER_STATE_TYPE,
            SIM_GRIPPER_STATE,
            for_topic(contract.SIM_GRIPPER_STATE),
            frame_id(p, "gripper_frame_id"),
        )
        self._m_clock = Clock()
        self._pub_object = create_publisher(
            self, String, contract.SIM_OBJECT.name, for_topic(contract.SIM_OBJECT)
        )
        self._pub_clock = (
            create_publisher(self, Clock, "/clock", RELIABLE) if self.sim_time else None
        )
        if self.lockstep:
            # Over DDS even in one process: the next step then runs from the executor,
            # after the other nodes' callbacks of this one (in-process, the steps would
            # follow each other inside the first publish).
            stamped_subscription(
                self,
                _TWIST,
                SIM_VELOCITY_COMMAND,
                reader_for(contract.SIM_VELOCITY_COMMAND),
                self._on_command,
                in_process=False,
            )
        else:
            self._command = StampedReader(
                self, _TWIST, SIM_VELOCITY_COMMAND, reader_for(contract.SIM_VELOCITY_COMMAND)
            )
        # A composed supervisor calls it directly: the lift starts at the next step.
        inprocess.local_service(self, Trigger, contract.SIM_LIFT, self._on_lift, SERVICE)
        self.create_service(Trigger, contract.SIM_RESET, self._on_reset, qos_profile=SERVICE)
        self.v_cmd = 0.0
        self._cmd_ns = -1
        self.skipped_steps = 0
        self._lags: list[int] = []
        self._lag = (math.nan, math.nan, math.nan)
        self.lockstep_timeouts = 0
        self._clock_steps: ClockStepWatch | None = None
        self.steps = 0
        self._peak_v = self._peak_w = 0.0  # sim/slip: the largest |v|, |w| since its last
        self._next_fsr_step = self.fsr_every  # the step of the FSR's next sample
        self._t0_ns = 0 if self.sim_time else self.get_clock().now().nanoseconds
        self._mono0 = time.monotonic_ns()
        self._stepped_mono = self._mono0
        self._publish_object()
        if self.lockstep:  # a wall-clock timer: sim time only moves when we step
            self.create_timer(
                self.params["lockstep_timeout"] / 4,
                self._lockstep_tick,
                clock=RosClock(clock_type=ClockType.STEADY_TIME),
            )
        else:
            # Steps on absolute deadlines of the monotonic clock (an rclpy timer's period
            # drifts, which would make every step late by up to a period).
            periodic = every(self, DT_S, self._tick)
            # Step k is due at start_ns + k ms (monotonic); its stamp is that instant on
            # the node clock.
            self._mono0 = periodic.start_ns
            self._t0_ns = self.get_clock().now().nanoseconds - (
                time.monotonic_ns() - periodic.start_ns
            )
            if not self.sim_time:  # the stamps follow a step of the system clock
                self._clock_steps = ClockStepWatch()
        self.health = Health(
            self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ, hardware_id="sim"
        )
        self.get_logger().info(
            f"object {self.object.name}: F_gt = {self.object.f_gt_n:.2f} N, lift "
            f"{lift.mode.value} at {lift.speed_m_s * 1e3:g} mm/s"
            f"{', publishing /clock' if self.sim_time else ''}"
        )

    # ------------------------------------------------------------------ set-up
    def _on_params(self, values: dict) -> None:
        self.params = values

    def _publish_object(self) -> None:
        lift = self.plant.lift
        info = {
            **self.object.to_dict(),
            "lift_mode": lift.mode.value,
            "lift_speed_m_s": lift.speed_m_s,
            "lift_height_m": lift.height_m,
            "max_speed_m_s": self.plant.gripper.max_speed_m_s,
            "travel_m": self.plant.gripper.travel_m,
        }
        self._pub_object.publish(String(data=json.dumps(info)))

    # ------------------------------------------------------------------ services
    def _on_lift(self, _req, resp):
        s = self.plant.state
        if not s.on_base and self.plant.lift.mode is LiftMode.REMOVE_BASE:
            resp.success = False
            resp.message = "the base is already removed: call sim/reset to put the object back"
            return resp
        self.plant.start_lift()
        lift = self.plant.lift
        resp.success = True
        resp.message = (
            f"lift started ({lift.mode.value}, {lift.speed_m_s * 1e3:g} mm/s)"
            if lift.mode is LiftMode.ARM
            else "base removed"
        )
        self.get_logger().info(resp.message)
        return resp

    def _on_reset(self, _req, resp):
        self.plant.reset()
        self.v_cmd = 0.0
        self._publish_object()
        resp.success, resp.message = True, "object back on its base, fingers open"
        self.get_logger().info(resp.message)
        return resp

    # ------------------------------------------------------------------ loop
    def _read_command(self, now_ns: int) -> None:
        sample = self._command.take()
        if sample is not None:
            v = sample[1][0]
            self.v_cmd = v if math.isfinite(v) else 0.0
            self._cmd_ns = now_ns
        elif self._cmd_ns < 0 or (now_ns - self._cmd_ns) * 1e-9 > self.params["command_timeout"]:
            self.v_cmd = 0.0

    def _on_command(self, stamp_ns: int, twist: tuple[float, ...]) -> None:
        """Lockstep: the command of the latest step's sample lets the next step run."""
        v = twist[0]
        self.v_cmd = v if math.isfinite(v) else 0.0
        if stamp_ns >= self._t0_ns + self.steps * DT_NS:
            self._lockstep_step()

    def _lockstep_tick(self) -> None:
        waited = (time.monotonic_ns() - self._stepped_mono) * 1e-9
        if waited >= self.params["lockstep_timeout"]:
            if self.steps:
                self.lockstep_timeouts += 1
            self._lockstep_step()

    def _lockstep_step(self) -> None:
        self._stepped_mono = time.monotonic_ns()
        self._step()

    def _tick(self) -> None:
        now = time.monotonic_ns()
        due = (now - self._mono0) // DT_NS - self.steps
        if due <= 0:
            return
        if self.steps == 0 and due > 1:
            # The simulation starts at its first tick: the time the process took from
            # building this node to spinning is no stall. Step 1 is due now, on the grid.
            shift = (due - 1) * DT_NS
            self._mono0 += shift
            self._t0_ns += shift
            due = 1
        watch = self._clock_steps
        if watch is not None and (step_ns := watch.check()):
            self._follow_clock_step(step_ns)
        # How late the oldest due step runs after its own time (timer and executor delay).
        self._lags.append(now - self._mono0 - (self.steps + 1) * DT_NS)
        limit = self.params["max_catch_up_steps"]
        if due > limit:  # a stall longer than the catch-up budget: skip it
            self.skipped_steps += due - limit
            self.steps += due - limit
            due = limit
        for _ in range(due):
            # Before every step: composed with the controller, the command computed from
            # the previous step's sample is there even when steps catch up, as in lockstep.
            self._read_command(time.monotonic_ns())
            self._step()

    def _follow_clock_step(self, step_ns: int) -> None:
        """Move the step stamps with a step of the system clock, and sample the FSR at once.

        The node clocks that judge the stamps' ages moved by ``step_ns``; the stamps move
        with them, and the next step is also an FSR sample, so that the force's stamp moves
        over the step with the mice's (as after a skipped stall).
        """
        self._t0_ns += step_ns
        self._next_fsr_step = self.steps + 1
        self.get_logger().warning(
            f"the system clock stepped {step_ns * 1e-6:+.1f} ms; step stamps follow it"
        )

    def _step(self) -> None:
        out = self.plant.step(self.v_cmd)
        self.steps += 1
        ns = self._t0_ns + self.steps * DT_NS
        if self._pub_clock is not None:
            self._m_clock.clock.sec, self._m_clock.clock.nanosec = divmod(ns, 1_000_000_000)
            self._pub_clock.publish(self._m_clock)
        force = out.force
        if self.steps >= self._next_fsr_step:  # the FSR's sample first, as in the harness
            # (every fsr_every-th step; at once after a skipped stall): the controller then
            # uses it from this step's slip sample on
            self._next_fsr_step = (self.steps // self.fsr_every + 1) * self.fsr_every
            self._pub_fsr.publish(ns, (0.0, 0.0, force, 0.0, 0.0, 0.0))
        # The mice's truth: the loop's next hop waits on it.
        self._pub_surface.publish(ns, (out.surface1, out.surface2, 1.0 if out.in_contact else 0.0))
        self._pub_force.publish(ns, (0.0, 0.0, force, 0.0, 0.0, 0.0))
        # sim/slip carries the largest |v| and |w| of the steps since its last sample, so a
        # motion shorter than its 10 ms period is not lost to a settling measurement
        if abs(out.v) > abs(self._peak_v):
            self._peak_v = out.v
        if abs(out.w) > abs(self._peak_w):
            self._peak_w = out.w
        if self.steps % TRUTH_EVERY == 0:
            self._pub_slip.publish(
                ns, (out.deformation, self._peak_v, out.object_height, 0.0, 0.0, self._peak_w)
            )
            self._peak_v = self._peak_w = 0.0
        if self.steps % self.state_every == 0:
            self._pub_state.publish(ns, (out.gap, -out.finger_velocity, force))

    def step_lag(self) -> tuple[float, float, float]:
        """p50, p99 and max of how late a step ran after its time, s, since the last call."""
        lags = sorted(self._lags)
        self._lags = []
        if lags:
            n = len(lags)
            self._lag = (
                lags[n // 2] * 1e-9,
                lags[min(n - 1, int(0.99 * n))] * 1e-9,
                lags[-1] * 1e-9,
            )
        return self._lag

    def _report(self) -> tuple[int, str, dict]:
        s = self.plant.state
        lag_p50, lag_p99, lag_max = self.step_lag()
        values = {
            "object": self.object.name,
            "f_gt_n": self.object.f_gt_n,
            "force_n": self.plant.force(),
            "peak_force_n": s.peak_force,
            "sim_time_s": self.steps * DT_S,
            "skipped_steps": self.skipped_steps,
            "lockstep": self.lockstep,
            "lockstep_timeouts": self.lockstep_timeouts,
            "clock_steps": 0 if self._clock_steps is None else self._clock_steps.steps,
            "step_lag_p50_ms": lag_p50 * 1e3,
            "step_lag_p99_ms": lag_p99 * 1e3,
            "step_lag_max_ms": lag_max * 1e3,
            "on_base": s.on_base,
            "lifting": s.lifting,
            "lifted_off": s.lifted_off,
            "object_height_m": s.object_height,
            "slip_angle_rad": s.theta,
            "crushed": s.crushed,
            "lost": s.lost,
            "velocity_command_m_s": self.v_cmd,
        }
        if s.crushed:
            return 1, "object crushed", values
        if s.lost:
            return 1, "object slipped out of the fingers", values
        return 0, "ok", values

    def close(self) -> None:
        """Destroy the node's LatestSample readers."""
        LatestSample.close(self)  # no-op in lockstep mode (no helper node)
        inprocess.close(self)


main = node_main(GripperSimNode)
