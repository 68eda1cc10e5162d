"""``gripper_driver``: the gripper driver node, between the controller and the gripper.

Every ``gripper/command`` (TwistStamped, twist.linear.x = closing velocity v_g, m/s) passes
:func:`gripper_sim.driver_core.limit_command` (speed, force and travel limits; the force is
the larger of the backend's effort and the latest ``fsr/force``) before it reaches the
backend; closing slows down before ``max_force`` so that the fingers stop below it, from
``actuator_lag``, ``contact_stiffness`` and ``reaction_delay`` (the braking line of
:mod:`gripper_sim.driver_core`). The command being executed is limited again on every
tick with the newest state, so a command that no other follows at once cannot close past
the limit either. Both inputs pass the graph's validation policy first
(:mod:`grasp_common.sample_checks`): a ``gripper/command`` that is non-finite, beyond
1 m/s, older than ``watchdog_timeout`` by its stamp (a controller that resumes after a
stall sends commands computed from old samples) or more than 50 ms ahead of the node
clock is dropped: the backend is not commanded and the watchdog not fed. An ``fsr/force``
sample that is non-finite, outside [0, 111] N, older than 1 s or ahead is dropped too;
a valid one limits the force while its stamp is at most ``fsr_timeout`` old. Drops are
counted by reason and ``/diagnostics`` is WARN while they occur.
A :class:`~gripper_sim.driver_core.Watchdog` stops the fingers where they are when no
valid command arrived for ``watchdog_timeout`` (on the steady clock: a step of the system
clock is no silence) and says so in ``/diagnostics``. The
node publishes ``gripper/joint_states`` (finger_gap: opening m, its rate of change m/s,
effort = applied force N) at ``joint_state_rate_hz``.

The backend is a small seam (:class:`Backend`): ``sim`` talks to ``gripper_sim`` over
``sim/gripper/velocity_command`` and ``sim/gripper/state``; ``robotiq`` drives a Robotiq
2F-85 / 2F-140 over Modbus RTU on ``port`` (:mod:`gripper_sim.robotiq`: the commands
become position requests streamed by the backend's own I/O thread at ``io_rate_hz``; the
status registers become the joint state, and object detection, faults and link errors go
to ``/diagnostics``). A backend implements the same three methods without touching the
controller, and may add its own ``/diagnostics`` key/values and health.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from rclpy.node import Node

from grasp_common import contract
from grasp_common.cdr import CdrPublisher
from grasp_common.constants import FSR_FULL_SCALE_N
from grasp_common.hops import StampedPublisher, StampedReader, stamped_subscription
from grasp_common.params import (
    FRAME_PREFIX,
    ParameterError,
    ParamSpec,
    declare,
    frame_id,
    frame_id_spec,
    rename_fields,
)
from grasp_common.qos import deep, for_topic, reader_for
from grasp_common.runtime import FastClock, Health, LatestSample, every, node_main
from grasp_common.sample_checks import FSR_FORCE, GRIPPER_COMMAND, SampleGate, merge_reports
from gripper_sim.driver_core import DriverLimits, Watchdog, limit_command

SIM_VELOCITY_COMMAND = contract.SIM_VELOCITY_COMMAND.name  # TwistStamped, linear.x = v, m/s
SIM_GRIPPER_STATE = contract.SIM_GRIPPER_STATE.name  # x = gap m, y = d(gap)/dt m/s, z = force N
SIM_GRIPPER_STATE_TYPE = contract.SIM_GRIPPER_STATE.type
JOINT_NAME = "finger_gap"
BACKENDS = ("sim", "robotiq")
_TWIST = "geometry_msgs/msg/TwistStamped"
_LIMIT_PARAMS = {
    "max_speed_m_s": "max_speed",
    "max_force_n": "max_force",
    "min_gap_m": "min_gap",
    "max_gap_m": "max_gap",
    "force_margin_n": "force_margin",
    "watchdog_s": "watchdog_timeout",
    "actuator_tau_s": "actuator_lag",
    "contact_stiffness_n_per_m": "contact_stiffness",
    "delay_s": "reaction_delay",
}
"""The parameter of each field of :class:`DriverLimits`."""
_JOINT_STATE = "sensor_msgs/msg/JointState"


class Backend:
    """What the driver needs from a gripper: a velocity command and the current state."""

    name = "backend"

    def command(self, velocity_m_s: float, stamp_ns: int | None = None) -> None:
        """Command the finger closing velocity, m/s (positive closes).

        ``stamp_ns`` is the stamp of the sample the command was computed from (None: now).
        """
        raise NotImplementedError

    def state(self) -> tuple[float, float, float] | None:
        """``(gap m, d(gap)/dt m/s, effort N)``, or None before the first reading."""
        raise NotImplementedError

    def age(self, now_ns: int) -> float:
        """Seconds since the last state reading (inf before the first).

        ``now_ns`` is the driver clock's :meth:`grasp_common.runtime.FastClock.steady_ns`.
        """
        raise NotImplementedError

    def diagnostics(self) -> dict:
        """Key/values the backend adds to the driver's ``/diagnostics`` status."""
        return {}

    def health(self) -> tuple[int, str] | None:
        """``(level, message)`` of the backend itself (0 OK, 1 WARN, 2 ERROR), or None."""
        return None

    def close(self) -> None:
        """Release the backend's resources (threads, ports)."""


class SimBackend(Backend):
    """The simulated gripper of ``gripper_sim``."""

    name = "sim"

    def __init__(self, node: Node) -> None:
        self._node = node
        self._pub = StampedPublisher(
            node,
            _TWIST,
            SIM_VELOCITY_COMMAND,
            for_topic(contract.SIM_VELOCITY_COMMAND),
            frame_id(node.params),
        )
        self._state = StampedReader(
            node, SIM_GRIPPER_STATE_TYPE, SIM_GRIPPER_STATE, reader_for(contract.SIM_GRIPPER_STATE)
        )
        self._last: tuple[float, float, float] | None = None
        self._last_ns = None

    def command(self, velocity_m_s: float, stamp_ns: int | None = None) -> None:
        """Publish the velocity on the simulator's command topic."""
        if stamp_ns is None:
            stamp_ns = self._node.clock.now_ns()
        # the sample's stamp travels on, so a lockstep simulator can match it
        self._pub.publish(stamp_ns, (velocity_m_s, 0.0, 0.0, 0.0, 0.0, 0.0))

    def state(self) -> tuple[float, float, float] | None:
        """Return the newest simulator state ``(gap, d(gap)/dt, effort)``, or None before the first.

        The last one is returned if none is new.
        """
        sample = self._state.take()
        if sample is not None:
            self._last = sample[1]
            self._last_ns = self._node.clock.steady_ns()
        return self._last

    def age(self, now_ns: int) -> float:
        """Seconds since a new state sample was last taken (inf before the first)."""
        return math.inf if self._last_ns is None else (now_ns - self._last_ns) * 1e-9


class RobotiqBackend(Backend):
    """A Robotiq 2F-85 / 2F-140 on a serial port (:class:`gripper_sim.robotiq.RobotiqGripper`).

    The node's limits are read by the backend's I/O thread every cycle, so a run-time
    change of ``max_speed`` or ``max_force`` reaches the SPEED and FORCE registers.
    Staleness is judged on the backend's monotonic clock (``now_ns`` is not used).
    """

    name = "robotiq"

    def __init__(self, node: GripperDriverNode) -> None:
        try:
            import pymodbus  # noqa: F401
        except ImportError:
            raise ParameterError(
                "parameter 'backend' = 'robotiq' needs pymodbus (pip install pymodbus)"
            ) from None
        from gripper_sim.robotiq import RobotiqGripper, RobotiqSettings

        p = node.params
        if not p["port"]:
            raise ParameterError(
                "parameter 'port' must name the gripper's serial port for backend 'robotiq'"
            )
        settings = RobotiqSettings(
            port=p["port"],
            baud_rate=p["baud_rate"],
            slave_id=p["slave_id"],
            stroke_m=p["stroke"],
            current_to_force_n_per_ma=p["current_to_force"],
            io_rate_hz=p["io_rate_hz"],
            reconnect_s=p["reconnect_s"],
        )
        logger = node.get_logger()

        def log(level: int, text: str) -> None:  # one call site per severity (rclpy)
            if level >= 40:
                logger.error(text)
            elif level >= 30:
                logger.warning(text)
            else:
                logger.info(text)

        self._gripper = RobotiqGripper(settings, lambda: node.limits, log=log)
        self._gripper.start()

    def command(self, velocity_m_s: float, stamp_ns: int | None = None) -> None:
        """Store the velocity for the gripper's next I/O cycle (``stamp_ns`` is not used)."""
        self._gripper.command(velocity_m_s)

    def state(self) -> tuple[float, float, float] | None:
        """Return the gripper's state, or None.

        None before the first reading, while the port is closed or when stale.
        """
        return self._gripper.state()

    def age(self, now_ns: int) -> float:
        """Seconds since the gripper's last status reading (``now_ns`` is not used)."""
        return self._gripper.age()

    def diagnostics(self) -> dict:
        """Return the gripper's diagnostics key/values."""
        return self._gripper.diagnostics()

    def health(self) -> tuple[int, str] | None:
        """Return the gripper's own health, or None."""
        return self._gripper.health()

    def close(self) -> None:
        """Stop the I/O thread, ask the fingers to stay where they are, close the port."""
        self._gripper.close()


def make_backend(name: str, node: Node) -> Backend:
    """Build the backend called ``name`` (ParameterError naming the parameter if unknown)."""
    if name == "sim":
        return SimBackend(node)
    if name == "robotiq":
        return RobotiqBackend(node)
    raise ParameterError(f"parameter 'backend' = {name!r} is not one of {list(BACKENDS)}")


class GripperDriverNode(Node):
    """Gripper driver: limits every gripper/command, watchdog, gripper/joint_states."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec("backend", "sim", "gripper backend", choices=BACKENDS, read_only=True),
        ParamSpec("max_speed", 0.05, "finger speed limit", 1e-4, 1.0, unit="m/s"),
        ParamSpec(
            "max_force", 30.0, "grip force limit, never exceeded", 0.5, FSR_FULL_SCALE_N, unit="N"
        ),
        ParamSpec(
            "force_margin",
            0.5,
            "closing stops this far below max_force: the "
            "braking line ends here, a reserve for what it does not model",
            0.01,
            10.0,
            unit="N",
        ),
        ParamSpec(
            "actuator_lag",
            0.004,
            "first-order lag of the finger speed behind the "
            "command (the braking line: closing <= (max_force - force_margin - F) / "
            "(contact_stiffness * 4 (actuator_lag + reaction_delay)))",
            0.0,
            1.0,
            unit="s",
        ),
        ParamSpec(
            "contact_stiffness",
            6000.0,
            "stiffest contact the fingers may meet (the pads on a rigid object)",
            10.0,
            1e7,
            unit="N/m",
        ),
        ParamSpec(
            "reaction_delay",
            0.01,
            "worst time from a force reading to the command "
            "in effect, including how long a command is held (one tick)",
            0.0,
            1.0,
            unit="s",
        ),
        ParamSpec("min_gap", 0.0, "closed end of the travel", 0.0, 0.2, unit="m"),
        ParamSpec("max_gap", 0.09, "open end of the travel", 0.001, 0.2, unit="m"),
        ParamSpec(
            "watchdog_timeout",
            0.05,
            "no command for this long stops the fingers",
            0.005,
            5.0,
            unit="s",
        ),
        ParamSpec(
            "joint_state_rate_hz",
            200.0,
            "gripper/joint_states rate (and the watchdog check)",
            100.0,
            1000.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "fsr_timeout",
            0.1,
            "an fsr/force sample older than this (by its stamp) is ignored",
            0.01,
            5.0,
            unit="s",
        ),
        ParamSpec(
            "state_timeout", 0.02, "backend state older than this: no closing", 0.002, 1.0, unit="s"
        ),
        ParamSpec(
            "port",
            "",
            "robotiq backend: the gripper's serial port (/dev/serial/by-id/... or /dev/ttyUSB0)",
            read_only=True,
        ),
        ParamSpec(
            "baud_rate",
            115200,
            "robotiq backend: line speed, 8N1",
            9600,
            115200,
            unit="baud",
            read_only=True,
        ),
        ParamSpec("slave_id", 9, "robotiq backend: Modbus slave address", 1, 247, read_only=True),
        ParamSpec(
            "stroke",
            0.085,
            "robotiq backend: finger travel of POSITION 0..255 (0.085 2F-85, 0.14 2F-140)",
            0.01,
            0.3,
            unit="m",
            read_only=True,
        ),
        ParamSpec(
            "current_to_force",
            0.1,
            "robotiq backend: effort per mA of motor current, a rough estimate to calibrate",
            0.0,
            10.0,
            unit="N/mA",
            read_only=True,
        ),
        ParamSpec(
            "io_rate_hz",
            100.0,
            "robotiq backend: write + read cycles per second",
            10.0,
            100.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "reconnect_s",
            1.0,
            "robotiq backend: retry period of reopening the port and of resetting a gripper fault",
            0.05,
            60.0,
            unit="s",
            read_only=True,
        ),
        frame_id_spec(
            contract.GRIPPER_FRAME,
            what="gripper/joint_states and the sim backend's velocity command",
        ),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("gripper_driver", **kwargs)
        self.params = declare(self, self.PARAMS, validate=self._limits, on_change=self._reconfigure)
        self.clock = FastClock(self)
        self.malformed = 0
        self.limits = self._limits(self.params)
        self.backend = make_backend(self.params["backend"], self)
        self.watchdog = Watchdog(self.limits.watchdog_s)
        self.trips = 0
        self.tripped = False
        self.commands = 0
        self._cmd_gate = SampleGate(GRIPPER_COMMAND)
        self._cmd_age_s = 0.0
        self._fsr_gate = SampleGate(FSR_FORCE)
        self.limited = 0
        self.relimited = 0
        self.stale_state = 0
        self._executing: tuple[float, int, float] | None = None  # requested, stamp, sent
        self._fsr = math.nan
        self._fsr_ns = 0
        self._js_pub = CdrPublisher(
            self,
            _JOINT_STATE,
            contract.GRIPPER_JOINT_STATES.name,
            for_topic(contract.GRIPPER_JOINT_STATES),
        )
        self._js = self._js_pub.new(
            name=[JOINT_NAME], position=np.zeros(1), velocity=np.zeros(1), effort=np.zeros(1)
        )
        self._js.header.frame_id = frame_id(self.params)
        stamped_subscription(
            self,
            contract.GRIPPER_COMMAND.type,
            contract.GRIPPER_COMMAND.name,
            deep(reader_for(contract.GRIPPER_COMMAND)),
            self._on_command,
            self._on_malformed,
        )
        stamped_subscription(
            self,
            contract.FSR_FORCE.type,
            contract.FSR_FORCE.name,
            reader_for(contract.FSR_FORCE),
            self._on_fsr,
            self._on_malformed,
        )
        every(self, 1.0 / self.params["joint_state_rate_hz"], self._tick)
        self.health = Health(
            self,
            self._report,
            rate_hz=contract.DIAGNOSTICS_RATE_HZ,
            hardware_id=f"gripper/{self.backend.name}",
        )

    @staticmethod
    def _limits(values: dict) -> DriverLimits:
        """Return the limits of a parameter snapshot.

        ParameterError, naming the parameters, if they are inconsistent.
        """
        try:
            return DriverLimits(**{field: values[param] for field, param in _LIMIT_PARAMS.items()})
        except ValueError as exc:
            raise ParameterError(
                f"gripper_driver limits: {rename_fields(str(exc), _LIMIT_PARAMS)}"
            ) from None

    def _reconfigure(self, values: dict) -> None:
        """Apply an accepted change (``declare`` validated it with :meth:`_limits`)."""
        self.limits = self._limits(values)
        self.params = values
        self.watchdog.timeout_s = self.limits.watchdog_s

    def _now_s(self) -> float:
        """Return the watchdog's time, s: the steady clock (a system clock step is no silence)."""
        return self.clock.steady_ns() * 1e-9

    def _on_malformed(self, _exc: ValueError) -> None:
        self.malformed += 1

    @property
    def nonfinite(self) -> int:
        """Non-finite gripper/command samples dropped."""
        return self._cmd_gate.dropped["nonfinite"]

    def _on_fsr(self, stamp_ns: int, wrench: tuple[float, ...]) -> None:
        f = wrench[2]
        if self._fsr_gate.check(stamp_ns, self.clock.now_ns(), f) is None:
            self._fsr = f
            self._fsr_ns = stamp_ns  # its age is judged by its stamp

    def _force(self, now_ns: int, effort: float) -> float:
        fresh = (now_ns - self._fsr_ns) * 1e-9 <= self.params["fsr_timeout"]
        return max(effort, self._fsr) if fresh and math.isfinite(self._fsr) else effort

    def _on_command(self, stamp_ns: int, twist: tuple[float, ...]) -> None:
        now_ns = self.clock.now_ns()
        self.commands += 1
        v = twist[0]
        gate = self._cmd_gate
        watchdog_s = self.limits.watchdog_s
        if watchdog_s != self._cmd_age_s:  # a command older than the watchdog is stale
            gate.max_age_s = self._cmd_age_s = watchdog_s
        if gate.check(stamp_ns, now_ns, v) is not None:
            return  # not acted on; the watchdog stops the fingers if no valid one follows
        steady_ns = self.clock.steady_ns()
        self.watchdog.feed(steady_ns * 1e-9)
        self.tripped = False
        state = self.backend.state()
        if state is None:  # no reading of the gripper yet: do not move it
            self.backend.command(0.0, stamp_ns)
            return
        gap, _, effort = state
        if self.backend.age(steady_ns) > self.params["state_timeout"]:
            v = min(v, 0.0)  # the force is not known: opening only
            self.stale_state += 1
        out = limit_command(v, self._force(now_ns, effort), gap, self.limits)
        if out != v:
            self.limited += 1
        self._executing = (v, stamp_ns, out)
        self.backend.command(out, stamp_ns)

    def _tick(self) -> None:
        now = self._now_s()
        state = self.backend.state()
        if self.watchdog.last_t > -math.inf and self.watchdog.tripped(now):
            if not self.tripped:
                self.trips += 1
                self.tripped = True
                self.get_logger().warning(
                    f"watchdog: no {contract.GRIPPER_COMMAND.name} for "
                    f"{self.limits.watchdog_s * 1e3:.0f} ms; fingers stopped"
                )
            self.backend.command(0.0)
        elif self._executing is not None and state is not None:
            self._limit_again(self._executing, state)
        if state is not None:
            js = self._js
            js.position[0], js.velocity[0], js.effort[0] = state
            js.header.stamp.sec, js.header.stamp.nanosec = divmod(
                self.clock.now_ns(), 1_000_000_000
            )
            self._js_pub.publish(js)

    def _limit_again(
        self, executing: tuple[float, int, float], state: tuple[float, float, float]
    ) -> None:
        """Limit the closing command being executed again with the newest state.

        The braking line's ``reaction_delay`` counts at most one tick of hold. A command
        held for the watchdog's 50 ms instead (a sender at 20 Hz) would take a rigid
        contact to 30.8 N against the 30 N limit (the plant loop of the driver tests).
        """
        requested, stamp_ns, sent = executing
        if sent <= 0.0:
            return
        now_ns = self.clock.now_ns()
        gap, _, effort = state
        if self.backend.age(self.clock.steady_ns()) > self.params["state_timeout"]:
            out = 0.0  # the force is not known: no closing
        else:
            out = limit_command(requested, self._force(now_ns, effort), gap, self.limits)
        if out < sent:
            self.relimited += 1
            self._executing = (requested, stamp_ns, out)
            self.backend.command(out, stamp_ns)

    def _report(self) -> tuple[int, str, dict]:
        steady_ns = self.clock.steady_ns()
        values = {
            "commands": self.commands,
            "watchdog_trips": self.trips,
            "nonfinite_commands": self.nonfinite,
            "limited_commands": self.limited,
            "relimited_commands": self.relimited,
            "stale_state_commands": self.stale_state,
            "malformed_dropped": self.malformed,
            "backend": self.backend.name,
            "max_force_n": self.limits.max_force_n,
            "max_speed_m_s": self.limits.max_speed_m_s,
            "min_gap_m": self.limits.min_gap_m,
            "max_gap_m": self.limits.max_gap_m,
            "backend_state_age_s": self.backend.age(steady_ns),
            **self._cmd_gate.values("command"),
            **self._fsr_gate.values("fsr"),
        }
        values.update(self.backend.diagnostics())
        level, text = merge_reports(*self._status(steady_ns), [self._cmd_gate, self._fsr_gate])
        return level, text, values

    def _status(self, steady_ns: int) -> tuple[int, str]:
        health = self.backend.health()
        if self.tripped:
            age = steady_ns * 1e-9 - self.watchdog.last_t
            return 2, (
                f"watchdog tripped: no gripper/command for {age:.2f} s, fingers "
                f"stopped ({self.trips} trips)"
            )
        if health is not None and health[0] >= 2:
            return health[0], health[1]
        if self.backend.age(steady_ns) > 0.5:
            return 2, "no state from the gripper backend"
        if health is not None and health[0] == 1:
            return 1, health[1]
        if self.watchdog.last_t == -math.inf:
            return 0, "waiting for the first gripper/command"
        return 0, "ok"

    def close(self) -> None:
        """Close the backend and destroy the node's LatestSample readers."""
        self.backend.close()
        LatestSample.close(self)


main = node_main(GripperDriverNode)
