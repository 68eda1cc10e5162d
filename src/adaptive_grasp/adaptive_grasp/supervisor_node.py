"""``grasp_supervisor``: the flowchart of figure 3.16 as a node.

Steps :class:`adaptive_grasp.supervisor.Supervisor` (scalar mode) on every
``slip/velocity_slow`` sample (every 10th slip sample: 100 Hz, at fixed samples of the
loop as in the evaluation harness), with the newest ``fsr/force``, ``slip/distance`` and
``grasp/desired_force_slow``, and on a ``rate_hz`` timer whenever that stream is late.
The controller is watched by its ``grasp/desired_force_slow`` (published right after every 10th
``gripper/command``, in the same callback): no sample of it for ``stale_s`` while
``slip/velocity_slow`` still arrives means the controller is lost (killed, stopped,
starved) and the grasp goes to FAULT. The supervisor reads F_d from that stream anyway, so
the watch costs no extra subscription and no 1 kHz stream (``gripper/command``) over DDS.
``fsr/force`` and ``slip/velocity_slow`` samples pass the graph's validation policy
(:mod:`grasp_common.sample_checks`): non-finite, out-of-range, older than 1 s or more
than 50 ms ahead of the node clock, they are dropped and counted by reason and never
reach the flowchart (``/diagnostics`` is WARN while samples are dropped). At a slip
sample the ages of the force and controller streams are judged by stamps, against that
sample's stamp, and by arrival (every stream is stamped when its data was taken, on one clock): a
backlog that a stalled or starved process delivers late, slip samples ahead of the force
samples queued behind them, is not a stale stream; a stream that stops while slip samples
go on is, within ``stale_s`` of data time. When slip samples stop, the timer steps the
flowchart with every age measured since the newest valid arrival, so a
stream that stops, or that carries only invalid samples, drives an active grasp to FAULT
within ``stale_s`` plus one timer period (two when this process itself did not run for
``stale_s / 2`` or 25 ms before it: the first timer run after such a gap, in which it may
not yet have taken the samples that waited, is held back and counted as ``self_stalls``).
Arrival ages and the flowchart's time are on the steady clock (simulated time under
``use_sim_time``); at a slip sample the flowchart's time is that sample's own instant (its
stamp on the steady clock), so its durations count samples whatever the delivery's
jitter, and a stream is stale
only when it is by stamp and by arrival, so a step of the system clock (an NTP correction,
:mod:`grasp_common.clock_step`), which moves every stamp after it, is not a stale stream.
Publishes
``grasp/state`` (std_msgs/String, reliable + transient local) on every change and
``grasp/event`` ("from -> to: reason", latched with the contract's history of the last
:data:`grasp_common.contract.EVENT_HISTORY`); every transition is logged. The state writer keeps
the last 1000 states (:data:`grasp_common.qos.STATE_PUBLISHER`), so a recorder that falls
behind still gets every transition.

Services (std_srvs/Trigger): ``grasp/start`` (one click: close, detect contact, lift,
regrasp, hold) and ``grasp/release``; with ``start_at_s`` the grasp starts by itself at the
slip/velocity_slow sample that long after the first one (a fixed phase of the loop, for
runs that must repeat each other). Composed with the controller and the simulator, the
state reaches the controller and the lift request the simulator in-process
(:mod:`grasp_common.inprocess`). On entering LIFTING it calls the Trigger service
``lift_service`` (``sim/lift`` by default; a real arm's service works the same)
asynchronously, never blocking the executor. A lift that cannot be started (the service
is missing, refuses, or gives no answer within ``LIFT_ANSWER_S``) turns the grasp into
FAULT with the service's reason: the object was never lifted, so the time-based "lifted
without slip -> hold" would be a false hold.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from adaptive_grasp.supervisor import Inputs, State, Supervisor, SupervisorConfig
from grasp_common import contract
from grasp_common.clock_step import ClockStepWatch
from grasp_common.constants import FSR_FULL_SCALE_N
from grasp_common.hops import StampedReader, stamped_subscription
from grasp_common.inprocess import TextPublisher, call_local
from grasp_common.params import ParameterError, ParamSpec, declare
from grasp_common.qos import SERVICE, STATE_PUBLISHER, create_publisher, for_topic, reader_for
from grasp_common.runtime import FastClock, Health, LatestSample, every, node_main
from grasp_common.sample_checks import FSR_FORCE, SLIP_V, SLIP_W, SampleGate, merge_reports

REANNOUNCE_GAP_S = 0.05
"""A gap in the controller's answers (``grasp/desired_force_slow``, every 10 ms) longer than
this: the state is published again. Below the controller's shortest ``stall_timeout``
(0.06 s), whatever ``stale_s`` is: a controller that saw itself stall commands 0 until it
hears the state, so a stall this node did not answer would stop the grasp for good."""

_DEFAULTS = SupervisorConfig()
_DESCRIPTIONS = {
    "contact_force_n": ("initial grasp ends above this force (1.5 N in ch. 3)", "N"),
    "contact_slip_m_s": ("... and with this much surface motion seen (0.1 mm/s)", "m/s"),
    "slip_detect_m_s": ("translational slip that starts the adaptive regrasp", "m/s"),
    "slip_detect_rad_s": ("rotational slip that starts the adaptive regrasp", "rad/s"),
    "settle_slip_m_s": ("v below this counts as stopped", "m/s"),
    "settle_rad_s": ("w below this counts as stopped", "rad/s"),
    "settle_force_frac": ("|F_e| <= this fraction of F_d counts as settled", ""),
    "settle_s": ("calm for this long -> hold", "s"),
    "settle_tau_s": ("averaging time of |v|, |w|, |F_e| for the settle test", "s"),
    "lift_settle_s": ("calm this long after the lift without slip -> hold", "s"),
    "lift_duration_s": ("expected lift time", "s"),
    "lift_speed_m_s": (
        "the arm's lift speed (the simulator's lift_speed; 0: the base is "
        "removed, no not-lifted test)",
        "m/s",
    ),
    "lift_match_frac": ("|v - lift speed| within this fraction of it: at the lift speed", ""),
    "not_lifted_frac": ("... for this share of the lift -> not lifted", ""),
    "drop_height_m": ("carried twice this high, then back within it -> dropped", "m"),
    "pad_length_m": ("slip since the lift beyond this -> dropped (out of the pads)", "m"),
    "timeout_s": ("grasp not settled this long after the lift -> timeout (10 s)", "s"),
    "contact_timeout_s": ("no bilateral contact this long after the closing began -> timeout", "s"),
    "slip_limit_m": ("slip beyond this -> the next fallback regrasp", "m"),
    "angle_limit_rad": ("rotation beyond this -> the next fallback regrasp", "rad"),
    "flat_rate_n_s": ("|dF/dt| of the averaged force below this counts as force-flat", "N/s"),
    "flat_window_s": ("window of the force-flatness test", "s"),
    "open_loop_step_s": ("shortest closing step of the open-loop regrasp", "s"),
    "open_loop_check_s": ("longest force-flatness check, fingers stopped", "s"),
    "stale_s": ("a stream without a sample this long -> fault", "s"),
    "release_force_n": ("release ends below this force", "N"),
    "release_min_s": ("shortest release", "s"),
    "release_max_s": ("longest release", "s"),
    "hardware_force_n": ("force of the hardware-limited regrasp", "N"),
}
_MAX_BY_UNIT = {
    "N": FSR_FULL_SCALE_N,
    "m/s": 1.0,
    "rad/s": 100.0,
    "s": 600.0,
    "m": 1.0,
    "rad": 3.2,
    "N/s": 1000.0,
    "": 1.0,
}


def _config_specs() -> list[ParamSpec]:
    specs = []
    for f in dataclasses.fields(SupervisorConfig):
        text, unit = _DESCRIPTIONS[f.name]
        default = float(getattr(_DEFAULTS, f.name))
        low = 0.0 if f.name == "lift_speed_m_s" else 1e-6
        specs.append(ParamSpec(f.name, default, text, low, _MAX_BY_UNIT[unit], unit=unit))
    return specs


def config_from_params(p: dict) -> SupervisorConfig:
    """Return the supervisor configuration of a parameter snapshot (ParameterError if invalid)."""
    try:
        return SupervisorConfig(**{f.name: p[f.name] for f in dataclasses.fields(SupervisorConfig)})
    except ValueError as exc:
        raise ParameterError(f"grasp_supervisor parameters: {exc}") from None


def check_params(p: dict) -> None:
    """Cross-check a parameter snapshot for the node (ParameterError if it cannot run)."""
    if not p["lift_service"]:
        raise ParameterError("parameter 'lift_service' must name a service")
    config_from_params(p)


EVENT_PUBLISHER = for_topic(contract.GRASP_EVENT)
"""The writer of ``grasp/event``: the contract's profile, latched with the last
:data:`grasp_common.contract.EVENT_HISTORY` transitions."""
LIFT_ANSWER_S = 2.0
"""The lift service must answer within this time (well before the lift's own
``lift_duration_s``), else the grasp faults."""


STREAM_LATE_S = 2.5 / contract.SLIP_VELOCITY_SLOW.rate_hz
"""The timer steps the flowchart only when no slip/velocity_slow sample stepped it for this
long (2.5 of its periods): never in a race with a sample that is merely due."""


class GraspSupervisorNode(Node):
    """Figure 3.16: one-click grasp, fallbacks, timeout, fault and release."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec(
            "rate_hz", 200.0, "supervisor step rate", 10.0, 1000.0, unit="Hz", read_only=True
        ),
        ParamSpec(
            "start_at_s",
            0.0,
            "start a grasp by itself this long after the first slip/velocity_slow sample, "
            "counted in its samples (0: only on grasp/start)",
            0.0,
            600.0,
            unit="s",
            read_only=True,
        ),
        ParamSpec(
            "lift_service",
            contract.SIM_LIFT,
            "Trigger service that starts the lift",
            read_only=True,
        ),
        *_config_specs(),
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("grasp_supervisor", **kwargs)
        self.params = declare(self, self.PARAMS, validate=check_params, on_change=self._on_params)
        self.sup = Supervisor(config_from_params(self.params), n=None)
        # Every transition reaches a reader that falls behind (a recorder under load).
        # In-process to a composed controller (grasp_common.inprocess), and on DDS.
        self._pub_state = TextPublisher(self, contract.GRASP_STATE.name, STATE_PUBLISHER)
        # The contract's latched history: a late joiner asking for depth N gets the last N
        # transitions (N <= contract.EVENT_HISTORY).
        self._pub_event = create_publisher(self, String, contract.GRASP_EVENT.name, EVENT_PUBLISHER)
        # The flowchart steps on each slip/velocity_slow sample (every 10th slip sample, so
        # at fixed samples of the loop, in real time as in lockstep, as in the evaluation
        # harness); the rate_hz timer steps it when that stream is late (a stale stream
        # must still reach FAULT).
        stamped_subscription(
            self,
            contract.SLIP_VELOCITY_SLOW.type,
            contract.SLIP_VELOCITY_SLOW.name,
            reader_for(contract.SLIP_VELOCITY_SLOW),
            self._on_slip,
        )
        self._dist, self._fd = (
            StampedReader(self, t.type, t.name, reader_for(t))
            for t in (contract.SLIP_DISTANCE, contract.DESIRED_FORCE_SLOW)
        )
        # Ages by arrival and the flowchart's time are on the steady clock, stamps on the
        # node clock (which an NTP correction may step).
        self.clock = FastClock(self)
        self._stepped_ns: int | None = None
        self._timer_ns: int | None = None  # steady clock of the last timer run
        self._held_back = False
        self.self_stalls = 0  # timer runs held back after this process did not run
        self.timer_steps = 0  # flowchart steps from the timer (slip/velocity_slow late)
        stamped_subscription(
            self,
            contract.FSR_FORCE.type,
            contract.FSR_FORCE.name,
            reader_for(contract.FSR_FORCE),
            self._on_fsr,
        )
        self._lift = self.create_client(Trigger, self.params["lift_service"])
        self.create_service(Trigger, contract.GRASP_START, self._on_start, qos_profile=SERVICE)
        self.create_service(Trigger, contract.GRASP_RELEASE, self._on_release, qos_profile=SERVICE)
        self.force = math.nan
        self._force_ns: int | None = None  # steady clock of the newest valid arrival
        self._force_stamp_ns: int | None = None  # and its stamp
        self._answer_stamp_ns: int | None = None  # stamp of the newest controller output
        self._answer_ns: int | None = None  # steady clock of the last controller output taken
        self._fsr_gate = SampleGate(FSR_FORCE)
        self._slip_gate = SampleGate(SLIP_V, SLIP_W)
        self.v = self.w = 0.0
        self.distance = self.angle = 0.0
        self.f_d = 0.0
        self._slip_ns: int | None = None
        self._clock_steps: ClockStepWatch | None = None
        self._slow_samples = 0  # valid slip/velocity_slow samples so far
        self._start_pending = self.params["start_at_s"] > 0.0
        self.last_event = ""
        self.lift_calls = 0
        self.lift_failures = 0
        self._lift_future = None
        self._lift_sent_ns = 0
        self.transition_ns = 0
        self._publish_state(self.sup.state)
        every(self, 1.0 / self.params["rate_hz"], self._on_timer)
        self.health = Health(
            self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ, hardware_id="grasp_supervisor"
        )

    # ------------------------------------------------------------------ inputs
    def _on_params(self, values: dict) -> None:
        """Apply an accepted change (``declare`` validated it with config_from_params)."""
        self.params = values
        self.sup.config = config_from_params(values)

    def _on_fsr(self, stamp_ns: int, wrench: tuple[float, ...]) -> None:
        if self._fsr_gate.check(stamp_ns, self.clock.now_ns(), wrench[2]) is None:
            self.force = wrench[2]
            self._force_ns = self.clock.steady_ns()
            self._force_stamp_ns = stamp_ns

    def _on_slip(self, stamp_ns: int, twist: tuple[float, ...]) -> None:
        v, w = twist[1], twist[5]
        if self._slip_gate.check2(stamp_ns, self.clock.now_ns(), v, w) is not None:
            return  # the timer steps the flowchart if valid samples stop
        self.v, self.w = v, w
        self._slip_ns = self.clock.steady_ns()
        if self._start_pending:
            self._start_on_schedule()
        self._tick(stamp_ns)

    def _start_on_schedule(self) -> None:
        """``start_at_s``: the click at a fixed sample of the loop, counted in samples.

        The grasp then meets the FSR's sampling, the supervisor's steps and the sensors'
        noise streams at the same phase in every run (a click by hand falls at any step).
        """
        self._slow_samples += 1
        rate = contract.SLIP_VELOCITY_SLOW.rate_hz
        if self._slow_samples < round(self.params["start_at_s"] * rate) + 1:
            return
        self._start_pending = False
        ok, text = self._start(self.clock.steady_ns())
        (self.get_logger().info if ok else self.get_logger().warning)(f"start_at_s: {text}")

    def _on_timer(self) -> None:
        now_ns = self.clock.steady_ns()
        last_ns, self._timer_ns = self._timer_ns, now_ns
        if (
            last_ns is not None
            and (now_ns - last_ns) * 1e-9 > min(0.5 * self.sup.config.stale_s, STREAM_LATE_S)
            and not self._held_back
        ):
            # This process did not run for a while (paused, starved), maybe right after
            # taking the newest samples: the samples that waited meanwhile are taken before
            # any age by arrival is judged (once; the next period judges whatever came).
            # Composed with the simulator, its steps then catch up first, and the flowchart
            # steps on their samples as in lockstep, not on this timer.
            self._held_back = True
            self.self_stalls += 1
            return
        self._held_back = False
        if self._stepped_ns is None or (now_ns - self._stepped_ns) * 1e-9 > STREAM_LATE_S:
            self.timer_steps += 1
            self._tick()

    def _read_streams(self, now_ns: int) -> None:
        dist = self._dist.take()
        if dist is not None:
            self.distance, self.angle = dist[1][1], dist[1][2]
        fd = self._fd.take()
        if fd is not None:
            self.f_d = fd[1][2]
            self._answer_stamp_ns = fd[0]
            last_ns, self._answer_ns = self._answer_ns, now_ns
            if last_ns is not None and (now_ns - last_ns) * 1e-9 > REANNOUNCE_GAP_S:
                self._reannounce((now_ns - last_ns) * 1e-9)

    def _reannounce(self, silent_s: float) -> None:
        """Handle the controller answering again after a silence: publish the state once more.

        A controller that was not running (a backlog of old slip samples) commands 0 until
        it hears the state again, whether or not the state changed meanwhile.

        A grasp/state sample sent while the controller's process was stopped may have been
        dropped on the way and wait for a DDS heartbeat to be repaired (measured: about
        1.1-1.5 s after SIGCONT following a 1.6 s stop, the controller meanwhile computing
        commands in the mode it had before the FAULT); a new sample reaches it at once.
        """
        self.get_logger().info(
            f"{contract.DESIRED_FORCE_SLOW.name} back after "
            f"{silent_s:.2f} s; state '{self.sup.state}' re-announced"
        )
        self._publish_state(self.sup.state)

    # ------------------------------------------------------------------ services
    def _on_start(self, _req, resp):
        ok, text = self._start(self.clock.steady_ns())
        resp.success, resp.message = ok, text
        if ok:
            self.get_logger().info(f"grasp/start: {text}")
        else:
            self.get_logger().warning(f"grasp/start: {text}")
        return resp

    def _start(self, now_ns: int) -> tuple[bool, str]:
        """Start a grasp if every stream it needs is recent; (started, why)."""
        self._read_streams(now_ns)
        limit = self.sup.config.stale_s
        for name, ns in (
            (contract.FSR_FORCE.name, self._force_ns),
            (contract.SLIP_VELOCITY_SLOW.name, self._slip_ns),
            (contract.DESIRED_FORCE_SLOW.name, self._answer_ns),
        ):
            if ns is None or (now_ns - ns) * 1e-9 > limit:
                return False, f"cannot start a grasp: no recent {name} sample"
        ok, text = self.sup.start()
        return bool(ok), text

    def _on_release(self, _req, resp):
        ok, text = self.sup.release()
        resp.success, resp.message = bool(ok), text
        self.get_logger().info(f"grasp/release: {text}")
        return resp

    def _request_lift(self) -> None:
        self.lift_calls += 1
        name = self.params["lift_service"]
        self._lift_future = None
        resp = call_local(self, Trigger, name, Trigger.Request())
        if resp is not None:  # composed with the simulator: the lift starts at its next step
            self._lift_answered(resp)
            return
        if not self._lift.service_is_ready():
            self._lift_failed(f"lift service '{name}' is not available")
            return
        future = self._lift_future = self._lift.call_async(Trigger.Request())
        self._lift_sent_ns = self.clock.steady_ns()
        future.add_done_callback(self._lift_done)

    def _lift_done(self, future) -> None:
        if future is not self._lift_future:  # the answer to an earlier grasp's request
            return
        self._lift_future = None
        self._lift_answered(future.result())

    def _lift_answered(self, resp) -> None:
        if resp is None or not resp.success:
            self._lift_failed("no answer" if resp is None else resp.message)
        else:
            self.get_logger().info(f"lift: {resp.message}")

    def _check_lift_answer(self, now_ns: int) -> None:
        future = self._lift_future
        if future is not None and (now_ns - self._lift_sent_ns) * 1e-9 > LIFT_ANSWER_S:
            self._lift_future = None
            future.cancel()
            self._lift_failed(
                f"no answer from '{self.params['lift_service']}' within {LIFT_ANSWER_S:g} s"
            )

    def _lift_failed(self, why: str) -> None:
        """Handle a lift that was not started: the grasp faults at the next step."""
        self.lift_failures += 1
        self.get_logger().error(f"lift request failed: {why}")
        if not self.sup.lift_failed(why):
            self._event(f"lift request failed: {why}")

    # ------------------------------------------------------------------ loop
    def _tick(self, slip_stamp_ns: int | None = None) -> None:
        """Step the flowchart at a slip sample or from the timer.

        At a slip sample stamped ``slip_stamp_ns`` the force and controller streams are stale
        only when they are by stamp and by arrival: a backlog delivered late is fresh by
        stamp, and a step of the system clock moves stamps, not arrivals. From the timer every
        age is by arrival.
        """
        now_ns = self._stepped_ns = self.clock.steady_ns()
        self._read_streams(now_ns)
        self._check_lift_answer(now_ns)
        # The flowchart's time: at a slip sample, the sample's own instant on the steady
        # clock (its stamp less the system clock's offset from it), so that its durations
        # are counted in samples, whatever the delivery's jitter; from the timer, now.
        t = (now_ns if slip_stamp_ns is None else slip_stamp_ns - self._stamp_offset_ns()) * 1e-9

        def age(ns: int | None) -> float:
            return math.inf if ns is None else (now_ns - ns) * 1e-9

        def data_age(stamp_ns: int | None) -> float:
            return math.inf if stamp_ns is None else max(0.0, (slip_stamp_ns - stamp_ns) * 1e-9)

        if slip_stamp_ns is None:
            force_age, controller_age = age(self._force_ns), age(self._answer_ns)
        else:
            force_age = min(data_age(self._force_stamp_ns), age(self._force_ns))
            controller_age = min(data_age(self._answer_stamp_ns), age(self._answer_ns))
        out = self.sup.update(
            t,
            Inputs(
                force=self.force,
                f_d=self.f_d,
                v=self.v,
                w=self.w,
                slip_distance=self.distance,
                slip_angle=self.angle,
                force_age=force_age,
                slip_age=age(self._slip_ns),
                controller_age=controller_age,
            ),
        )
        for tr in out.transitions:
            text = str(tr)
            self.get_logger().info(text)
            self._event(text)
        if out.transitions:
            self.transition_ns = self.clock.now_ns()
            self._publish_state(self.sup.state)
        if out.request_lift:
            self._request_lift()

    def _stamp_offset_ns(self) -> int:
        """Return the node clock (the stamps') minus :meth:`FastClock.steady_ns`, ns.

        0 under simulated time; else read once and moved only by a step of the system
        clock (:class:`grasp_common.clock_step.ClockStepWatch`), so that slewing does not
        make the flowchart's time jitter.
        """
        if self.clock.sim_time:
            return 0
        watch = self._clock_steps
        if watch is None:
            watch = self._clock_steps = ClockStepWatch()
        else:
            watch.check()
        return watch.offset_ns

    def _age_s(self, ns: int | None) -> float:
        """Seconds since steady-clock time ``ns`` (inf for None)."""
        return math.inf if ns is None else (self.clock.steady_ns() - ns) * 1e-9

    def _publish_state(self, state: State) -> None:
        self._pub_state.publish(state.value)

    def _event(self, text: str) -> None:
        self.last_event = text
        self._pub_event.publish(String(data=text))

    def _report(self) -> tuple[int, str, dict]:
        state, config = self.sup.state, self.sup.config
        values = {
            "state": state.value,
            "last_event": self.last_event,
            "transitions": len(self.sup.history),
            "lift_calls": self.lift_calls,
            "lift_failures": self.lift_failures,
            "self_stalls": self.self_stalls,
            "timer_steps": self.timer_steps,
            "force_n": self.force,
            "v_m_s": self.v,
            "w_rad_s": self.w,
            "f_d_n": self.f_d,
            "controller_age_s": self._age_s(self._answer_ns),
            "last_transition_ns": self.transition_ns,
            "stale_s": config.stale_s,
            "timeout_s": config.timeout_s,
            "release_min_s": config.release_min_s,
            "release_max_s": config.release_max_s,
            **self._fsr_gate.values("fsr"),
            **self._slip_gate.values("slip"),
        }
        level, text = 0, state.value
        if state is State.FAULT:
            level, text = 2, f"fault: {self.last_event}"
        elif state is State.TIMEOUT:
            level, text = 1, "grasp timed out: user intervention needed"
        level, text = merge_reports(level, text, [self._fsr_gate, self._slip_gate])
        return level, text, values

    def close(self) -> None:
        """Destroy the node's LatestSample readers."""
        LatestSample.close(self)


main = node_main(GraspSupervisorNode)
