"""``grasp_controller``: the grasp controller, once per slip sample.

For every ``slip/velocity`` sample it runs :class:`adaptive_grasp.controller.GraspController`
(scalar mode) in the mode of the supervisor's ``grasp/state`` (via ``MODE_OF_STATE``) with the
latest valid ``fsr/force`` and publishes ``gripper/command`` (TwistStamped, twist.linear.x =
closing velocity v_g m/s, header.stamp = the slip sample's stamp) and ``grasp/desired_force``
(F_d), and at a tenth of the rate (observers' data: the plots and the supervisor's 100 Hz
loop) ``grasp/desired_force_slow`` (F_d), ``grasp/desired_force_v`` (F_d^v),
``grasp/desired_force_w`` (F_d^w) and ``grasp/estimates`` (vector.x = a_hat g, vector.y =
b_hat, vector.z = phi).

* Law: parameter ``law`` (``laws.LAWS``; the switched law (3.27) by default) with the
  gains of (3.30) (or table 2.4 for the nested law) as parameters; ``relax`` (the
  relaxing law, :class:`adaptive_grasp.laws.RelaxLaw`) takes ``safety_margin`` and
  ``relax_rate`` and shares k3. A run-time change is
  checked as a whole (the configuration is built from the new values) and rejected with
  the reason if it is inconsistent; an accepted one applies at once while the fingers are
  stopped, else when the controller is next idle (mode ``stop``; ``config_pending`` in
  ``/diagnostics`` until then).
* Inputs pass the graph's validation policy (:mod:`grasp_common.sample_checks`):
  ``fsr/force`` samples that are non-finite, outside [0, 111] N, older than 1 s or more
  than 50 ms ahead of the node clock are dropped and counted by reason, and so are
  ``slip/velocity`` samples that are non-finite, beyond 2 m/s or 114 rad/s, older than
  1 s or ahead (no command is computed from them). Once the newest
  valid force's stamp is more than ``fsr_timeout`` (default 50 ms, about three FSR
  periods) before the slip sample's, the command is 0: the fingers hold still rather than
  act on a frozen force (both stamps on one clock: a stream delivered late is judged by
  when it was measured, and a simulator running late delays both alike).
  ``/diagnostics`` is WARN while samples are dropped.
* After a stall (the first slip sample after a silence longer than ``stall_timeout``,
  0.1 s, on the node clock: this process was stopped or starved) the command
  is 0 until ``grasp/state`` comes again: the supervisor may have left the grasp state
  meanwhile, and its message may have been lost; it re-announces the state when this
  controller answers after a silence (``stalls``, ``stalled_commands`` in ``/diagnostics``).
* theta of (3.27) is the integral of w over the slip samples since the grasp started
  (the sum ``slip/distance`` point.z carries); phi is ``roll`` or ``gripper/roll``.
* ``/diagnostics`` carries the estimates, drop counts and the latency from the slip
  sample's stamp to the command's publication (p50, p99, max).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64

from adaptive_grasp.controller import ControllerConfig, GraspController, SampleLoop
from adaptive_grasp.laws import (
    LAWS,
    LawConfig,
    LawInput,
    Limits,
    NestedGains,
    RelaxGains,
    SwitchedGains,
    make_law,
)
from adaptive_grasp.supervisor import MODE_OF_STATE, Mode, State
from grasp_common import contract
from grasp_common.constants import FSR_FULL_SCALE_N as FULL_SCALE_N
from grasp_common.hops import StampedPublisher, stamped_subscription
from grasp_common.inprocess import text_subscription
from grasp_common.params import (
    FRAME_PREFIX,
    ParameterError,
    ParamSpec,
    declare,
    frame_id,
    frame_id_spec,
    rename_fields,
)
from grasp_common.qos import create_subscription, deep, for_topic, reader_for
from grasp_common.runtime import FastClock, Health, node_main
from grasp_common.sample_checks import FSR_FORCE, SLIP_V, SLIP_W, SampleGate, merge_reports

_MODES = list(Mode)
_STOP = _MODES.index(Mode.STOP)
_SW = SwitchedGains()
_NE = NestedGains()
_RE = RelaxGains()
_LATENCY_WINDOW = 8192
_CONFIG_PARAMS = {
    "close_speed_m_s": "close_speed",
    "slow_close_speed_m_s": "slow_close_speed",
    "open_speed_m_s": "open_speed",
    "hardware_force_n": "hardware_force",
    "max_force_n": "max_force",
    "max_speed_m_s": "max_speed",
}
"""The parameter of each configuration field named in the cores' messages."""
_ESTIMATE_EVERY = 10  # F_d, F_d^v, F_d^w and the estimates at a tenth of the slip rate


def config_from_params(p: dict) -> ControllerConfig:
    """Return the controller configuration of a parameter snapshot (ParameterError if invalid)."""
    try:
        switched = SwitchedGains(
            k1=p["k1"],
            k2=p["k2"],
            k3=p["k3"],
            gamma1=p["gamma1"],
            gamma2=p["gamma2"],
            a_hat0_g=p["a_hat0_g"],
            b_hat0=p["b_hat0"],
            slip_deadband_m_s=p["slip_deadband"],
            w_deadband_rad_s=p["w_deadband"],
        )
        nested = NestedGains(
            k1=p["nested_k1"],
            k2=p["nested_k2"],
            gamma1=p["nested_gamma1"],
            b_hat0=p["nested_b_hat0"],
        )
        relax = RelaxGains(
            k3=p["k3"], safety_margin=p["safety_margin"], relax_rate_per_s=p["relax_rate"]
        )
        law = LawConfig(
            name=p["law"],
            switched=switched,
            nested=nested,
            relax=relax,
            fixed_force_n=p["fixed_force"] if p["fixed_force"] > 0 else None,
            limits=Limits(max_force_n=p["max_force"], max_speed_m_s=p["max_speed"]),
        )
        config = ControllerConfig(
            law=law,
            close_speed_m_s=p["close_speed"],
            slow_close_speed_m_s=p["slow_close_speed"],
            open_speed_m_s=p["open_speed"],
            hardware_force_n=p["hardware_force"],
        )
        make_law(law, n=None)  # the law's own checks (the fixed force, ...)
        return config
    except ValueError as exc:
        raise ParameterError(
            f"grasp_controller parameters: {rename_fields(str(exc), _CONFIG_PARAMS)}"
        ) from None


class GraspControllerNode(Node):
    """The switched adaptive law (3.27) and the supervisor's modes, at the slip rate."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec("law", "switched", "control law", choices=LAWS),
        ParamSpec("k1", _SW.k1, "translational gain k1 of (3.27)", 1e-3, 1e5, unit="N/(m/s)"),
        ParamSpec("k2", _SW.k2, "rotational gain k2 of (3.27)", 1e-3, 1e4, unit="N/(rad/s)"),
        ParamSpec("k3", _SW.k3, "inner-loop gain k3 of (3.27)", 1e-3, 100.0, unit="(cm/s)/N"),
        ParamSpec("gamma1", _SW.gamma1, "adaptation gain gamma1 of (3.27)", 1e-3, 1e5),
        ParamSpec("gamma2", _SW.gamma2, "adaptation gain gamma2 of (3.27)", 1e-3, 1e5),
        ParamSpec(
            "a_hat0_g",
            _SW.a_hat0_g,
            "initial estimate a_hat(0) g (3.30)",
            0.0,
            FULL_SCALE_N,
            unit="N",
        ),
        ParamSpec(
            "b_hat0", _SW.b_hat0, "initial estimate b_hat(0) (3.30)", 0.0, FULL_SCALE_N, unit="N"
        ),
        ParamSpec("slip_deadband", 0.0, "adaptation ignores |v| below this", 0.0, 0.1, unit="m/s"),
        ParamSpec("w_deadband", 0.0, "adaptation ignores |w| below this", 0.0, 10.0, unit="rad/s"),
        ParamSpec("nested_k1", _NE.k1, "nested law (2.22) gain k1", 1e-3, 1e5, unit="N/(m/s)"),
        ParamSpec(
            "nested_k2", _NE.k2, "nested law (2.22) inner gain", 1e-3, 100.0, unit="(cm/s)/N"
        ),
        ParamSpec(
            "nested_gamma1", _NE.gamma1, "nested law (2.22) adaptation gain", 1e-3, 1e6, unit="N/m"
        ),
        ParamSpec(
            "nested_b_hat0",
            _NE.b_hat0,
            "nested law (2.22) initial estimate",
            0.0,
            FULL_SCALE_N,
            unit="N",
        ),
        ParamSpec(
            "safety_margin",
            _RE.safety_margin,
            "'relax' law: fraction added to the "
            "slip force its relaxation finds (and to the hold force on each slip in "
            "hold)",
            0.0,
            1.0,
        ),
        ParamSpec(
            "relax_rate",
            _RE.relax_rate_per_s,
            "'relax' law: fraction of the hold force taken off per second while relaxing",
            1e-3,
            10.0,
            unit="1/s",
        ),
        ParamSpec(
            "fixed_force",
            0.0,
            "force of the 'fixed' baseline (0: hardware_force)",
            0.0,
            FULL_SCALE_N,
            unit="N",
        ),
        ParamSpec("max_force", 25.0, "cap on every force demand", 0.1, FULL_SCALE_N, unit="N"),
        ParamSpec("max_speed", 0.05, "cap on the velocity command", 1e-4, 1.0, unit="m/s"),
        ParamSpec(
            "close_speed", 0.004, "approach speed of the initial grasp", 1e-5, 1.0, unit="m/s"
        ),
        ParamSpec(
            "slow_close_speed",
            0.002,
            "closing speed of the open-loop regrasp",
            1e-5,
            1.0,
            unit="m/s",
        ),
        ParamSpec("open_speed", 0.02, "opening speed of the release", 1e-5, 1.0, unit="m/s"),
        ParamSpec(
            "hardware_force",
            25.0,
            "force of the hardware-limited regrasp",
            0.1,
            FULL_SCALE_N,
            unit="N",
        ),
        ParamSpec("roll", 0.0, "gripper roll phi (g cos(phi) in (3.27))", -1.55, 1.55, unit="rad"),
        ParamSpec(
            "roll_from_topic",
            False,
            "take phi from gripper/roll (std_msgs/Float64)",
            read_only=True,
        ),
        ParamSpec(
            "fsr_timeout",
            0.05,
            "fsr/force stamped this long before the slip sample: command 0",
            0.01,
            5.0,
            unit="s",
        ),
        ParamSpec(
            "stall_timeout",
            0.1,
            "a slip sample this long after the previous one: "
            "the controller was not running; command 0 until grasp/state comes again "
            "(the supervisor re-sends it after a 50 ms gap in this node's answers)",
            0.06,
            10.0,
            unit="s",
        ),
        frame_id_spec(contract.GRIPPER_FRAME, what="gripper/command and the grasp/* streams"),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("grasp_controller", **kwargs)
        self.params = declare(
            self, self.PARAMS, validate=config_from_params, on_change=self._on_params
        )
        self.ctrl = GraspController(config_from_params(self.params), n=None)
        self.loop = SampleLoop(self.ctrl, self.params["fsr_timeout"])
        self._pending_config: ControllerConfig | None = None
        self.phi = self.params["roll"]
        self.state = State.IDLE
        self.mode_code = _STOP
        self.force = math.nan
        self._force_ns: int | None = None
        self._fsr_gate = SampleGate(FSR_FORCE)
        self._slip_gate = SampleGate(SLIP_V, SLIP_W)
        self.stale_commands = 0
        self.stalled = False  # since a slip sample older than stall_timeout, until a state
        self._slip_arrival_ns: int | None = None  # steady clock of the last slip sample taken
        self.stalls = 0
        self.stalled_commands = 0
        self.unknown_states = 0
        self.commands = 0
        self._lat = np.zeros(_LATENCY_WINDOW)
        self._lat_n = 0
        self._latency = (math.nan, math.nan, math.nan)
        self._out = None
        self.malformed = 0
        self.clock = FastClock(self)
        frame = frame_id(self.params)
        (
            self._pub_cmd,
            self._pub_fd,
            self._pub_fd_slow,
            self._pub_fdv,
            self._pub_fdw,
            self._pub_est,
        ) = (
            StampedPublisher(self, t.type, t.name, for_topic(t), frame)
            for t in (
                contract.GRIPPER_COMMAND,
                contract.DESIRED_FORCE,
                contract.DESIRED_FORCE_SLOW,
                contract.DESIRED_FORCE_V,
                contract.DESIRED_FORCE_W,
                contract.ESTIMATES,
            )
        )
        stamped_subscription(
            self,
            contract.FSR_FORCE.type,
            contract.FSR_FORCE.name,
            reader_for(contract.FSR_FORCE),
            self._on_fsr,
            self._on_malformed,
        )
        # In-process from a composed supervisor: its mode applies from the next sample on.
        text_subscription(
            self, contract.GRASP_STATE.name, reader_for(contract.GRASP_STATE), self._on_state
        )
        if self.params["roll_from_topic"]:
            create_subscription(
                self, Float64, contract.ROLL.name, self._on_roll, reader_for(contract.ROLL)
            )
        stamped_subscription(
            self,
            contract.SLIP_VELOCITY.type,
            contract.SLIP_VELOCITY.name,
            deep(reader_for(contract.SLIP_VELOCITY)),
            self._on_slip,
            self._on_malformed,
        )
        self.health = Health(
            self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ, hardware_id="grasp_controller"
        )

    # ------------------------------------------------------------------ inputs
    def _on_params(self, values: dict) -> None:
        """Apply an accepted change: at once while the fingers are stopped, else when next idle.

        ``declare`` validated the change with config_from_params; it applies at once while the
        fingers are stopped, else when the controller is next idle.
        """
        self.params = values
        if not values["roll_from_topic"]:
            self.phi = values["roll"]
        self.loop.fsr_timeout_s = values["fsr_timeout"]
        config = config_from_params(values)
        if self.mode_code == _STOP:
            self._set_controller(GraspController(config, n=None))
            self._pending_config = None
        else:
            self._pending_config = config

    def _set_controller(self, ctrl: GraspController) -> None:
        """Build a new controller core (a new configuration), on the same sample loop."""
        self.ctrl = self.loop.ctrl = ctrl

    @property
    def theta(self) -> float:
        """The slip angle integrated since the grasp started, rad."""
        return self.loop.theta

    def _on_malformed(self, _exc: ValueError) -> None:
        self.malformed += 1

    @property
    def fsr_dropped(self) -> int:
        """Force samples dropped by the sample checks so far."""
        return self._fsr_gate.total_dropped

    def _on_fsr(self, stamp_ns: int, wrench: tuple[float, ...]) -> None:
        f = wrench[2]
        gate = self._fsr_gate
        if gate.check(stamp_ns, self.clock.now_ns(), f) is not None:
            return
        self.force = f
        self._force_ns = stamp_ns  # its age is judged by its stamp

    def _on_roll(self, msg: Float64) -> None:
        if math.isfinite(msg.data) and abs(msg.data) < math.pi / 2:
            self.phi = msg.data

    def _on_state(self, text: str) -> None:
        try:
            state = State(text)
        except ValueError:
            self.unknown_states += 1
            self.get_logger().warning(f"unknown grasp state {text!r}; fingers stop")
            state, mode = None, Mode.STOP
        else:
            mode = MODE_OF_STATE[state]
        self.state = state
        self.mode_code = _MODES.index(mode)
        self.stalled = False  # the supervisor's word after a stall: its mode applies again

    # ------------------------------------------------------------------ control
    def _on_slip(self, t_ns: int, twist: tuple[float, ...]) -> None:
        now_ns = self.clock.now_ns()
        v, w = twist[1], twist[5]
        if self._slip_gate.check2(t_ns, now_ns, v, w) is not None:
            return
        limit_ns = self.params["stall_timeout"] * 1e9
        arrival_ns = self.clock.steady_ns()  # a step of the system clock is no silence
        last_arrival_ns, self._slip_arrival_ns = self._slip_arrival_ns, arrival_ns
        if (
            not self.stalled
            and last_arrival_ns is not None
            and arrival_ns - last_arrival_ns > limit_ns
        ):
            # The first sample after a silence: this process was stopped or starved (its
            # backlog, if any, arrives now; it may have been dropped on the way; the first
            # samples after start-up are not a stall, whatever their age). The supervisor may
            # have left the grasp state meanwhile, and a FAULT sent then may be lost: no
            # command in the old mode, 0 until grasp/state comes again (the supervisor
            # re-announces it when this controller answers after a silence).
            self.stalled = True
            self.stalls += 1
        if self.mode_code == _STOP and self._pending_config is not None:
            self._set_controller(GraspController(self._pending_config, n=None))
            self._pending_config = None
        if self.stalled:
            self.loop.dt(t_ns)  # the sample still sets the next one's dt
            self.stalled_commands += 1
            v_g = 0.0
        else:
            # the force's age at the slip sample (none yet: stale)
            age_s = math.inf if self._force_ns is None else (t_ns - self._force_ns) * 1e-9
            v_g, out = self.loop.step(
                t_ns, self.mode_code, LawInput(force=self.force, v=v, w=w, phi=self.phi), age_s
            )
            if out is None:
                self.stale_commands += 1
            else:
                self._out = out
        # The latency is taken as the command is handed to the publisher (an in-process
        # driver then runs inside the publish call).
        lat = (self.clock.now_ns() - t_ns) * 1e-9
        self._pub_cmd.publish(t_ns, (v_g, 0.0, 0.0, 0.0, 0.0, 0.0))
        self.commands += 1
        self._lat[self._lat_n % _LATENCY_WINDOW] = lat
        self._lat_n += 1
        out = self._out
        if out is not None:  # F_d and the others after the command: off the loop's path
            f_d = (0.0, 0.0, out.f_d, 0.0, 0.0, 0.0)
            self._pub_fd.publish(t_ns, f_d)
            if self.commands % _ESTIMATE_EVERY == 0:
                self._pub_fd_slow.publish(t_ns, f_d)
                self._publish_demands(t_ns, out)

    def _publish_demands(self, t_ns: int, out) -> None:
        """F_d^v, F_d^w and the estimates."""
        self._pub_fdv.publish(t_ns, (0.0, 0.0, out.f_dv, 0.0, 0.0, 0.0))
        self._pub_fdw.publish(t_ns, (0.0, 0.0, out.f_dw, 0.0, 0.0, 0.0))
        self._pub_est.publish(t_ns, (out.a_hat_g, out.b_hat, float(self.phi)))

    # ------------------------------------------------------------------ health
    def latency(self) -> tuple[float, float, float]:
        """p50, p99 and max of the slip-stamp-to-command latency since the last call, s."""
        n = min(self._lat_n, _LATENCY_WINDOW)
        if n:
            lat = self._lat[:n]
            self._latency = (
                float(np.percentile(lat, 50)),
                float(np.percentile(lat, 99)),
                float(lat.max()),
            )
        self._lat_n = 0
        return self._latency

    def _report(self) -> tuple[int, str, dict]:
        p50, p99, worst = self.latency()
        out = self._out
        values = {
            "state": self.state.value if self.state is not None else "unknown",
            "law": self.ctrl.law.name,
            "commands": self.commands,
            "fsr_dropped": self.fsr_dropped,
            "stale_fsr_commands": self.stale_commands,
            "unknown_states": self.unknown_states,
            "force_n": self.force,
            "stalled": self.stalled,
            "stalls": self.stalls,
            "stalled_commands": self.stalled_commands,
            "latency_p50_ms": p50 * 1e3,
            "latency_p99_ms": p99 * 1e3,
            "latency_max_ms": worst * 1e3,
            "phi_rad": self.phi,
            "theta_rad": self.theta,
            "malformed_dropped": self.malformed,
            "max_force_n": self.ctrl.config.law.limits.max_force_n,
            "hardware_force_n": self.ctrl.config.hardware_force_n,
            "config_pending": self._pending_config is not None,
            **self._fsr_gate.values("fsr"),
            **self._slip_gate.values("slip"),
        }
        if out is not None:
            values.update(
                {
                    "f_d_n": out.f_d,
                    "f_dv_n": out.f_dv,
                    "f_dw_n": out.f_dw,
                    "a_hat_g_n": out.a_hat_g,
                    "b_hat_n": out.b_hat,
                    "v_g_m_s": out.v_g,
                }
            )
        level, text = 0, "ok"
        if self._force_ns is None:
            level, text = 1, "no valid fsr/force yet: commands are 0"
        else:
            age = (self.clock.now_ns() - self._force_ns) * 1e-9
            if age > self.params["fsr_timeout"]:
                level, text = 2, f"fsr/force stale ({age:.2f} s): commands are 0"
        level, text = merge_reports(level, text, [self._fsr_gate, self._slip_gate])
        return level, text, values


main = node_main(GraspControllerNode)
