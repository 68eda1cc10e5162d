"""The main() pattern of every node, the executor loop, and diagnostics.

Every executable is ``main = node_main(MyNode)``: init, build the node (a bad parameter
or a malformed params file exits 2 with one line naming it), spin, and on SIGINT/SIGTERM
destroy the node and shut down. Several nodes can share one process through
:func:`spin_nodes` (composition).

SIGINT and SIGTERM are handled by :class:`StopRequest`, not by rclpy's handler: rclpy's
shuts the context down and lets Python raise KeyboardInterrupt wherever the main thread
is, usually inside a subscription callback, where the EventsExecutor logs it as a FATAL
"Exception in 'subscriptions' callback" with a traceback (and a callback still running
finds its publishers' context gone). Here a signal only sets a flag; the spin loop sees it
within :data:`STOP_POLL_S`, returns, and the nodes are destroyed before the context is
shut down.

The executor is ``rclpy.experimental.EventsExecutor`` driven by a ``spin_once`` loop (its
``spin()`` hangs in rclpy 7.1.6, ``spin_once`` works): it costs about half the CPU of the
default executor per 1 kHz stream (measured, see docs/measured.md). ``GRASP_EXECUTOR=single``
selects rclpy's ``SingleThreadedExecutor`` in the same loop.
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from grasp_common.entry import forget_unhandled_interrupt
from grasp_common.params import ParameterError, check_params_file, params_files


def make_executor():
    """Return the executor chosen by ``GRASP_EXECUTOR`` (``events`` by default, or ``single``)."""
    kind = os.environ.get("GRASP_EXECUTOR", "events")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind != "single":
        raise ValueError(f"GRASP_EXECUTOR must be 'single' or 'events', not {kind!r}")
    return SingleThreadedExecutor()


_GRID_EPOCH_NS = time.monotonic_ns()
"""Every :class:`Periodic` of a process is due on multiples of its period from this instant,
so periods that divide each other (1, 5, 10, 16 ms, 0.5 s) fall on shared deadlines and
share one wake-up of the spin loop."""


class Periodic:
    """A callback on absolute deadlines of the monotonic clock, run by :func:`spin_nodes`.

    Made with :func:`every`. Calls are due on a fixed grid, ``start_ns + k * period_ns``;
    a call that runs late does not move the later deadlines (missed ones are skipped: the
    callback can see how late it is from ``time.monotonic_ns()``).
    """

    def __init__(self, period_ns: int, callback: Callable[[], None], phase_ns: int = 0) -> None:
        if period_ns <= 0:
            raise ValueError(f"period must be > 0, got {period_ns} ns")
        self.period_ns = int(period_ns)
        self.callback = callback
        now = time.monotonic_ns()
        origin = _GRID_EPOCH_NS + int(phase_ns) % self.period_ns
        k = -(-(now - origin) // self.period_ns)  # the next grid point
        self.next_ns = origin + max(k, 1) * self.period_ns
        self.start_ns = self.next_ns - self.period_ns
        self.cancelled = False

    def cancel(self) -> None:
        """Call no more."""
        self.cancelled = True

    def run_due(self, now_ns: int) -> None:
        """Call the callback if its deadline has come; missed deadlines are skipped."""
        if now_ns < self.next_ns or self.cancelled:
            return
        self.callback()
        missed = (now_ns - self.next_ns) // self.period_ns
        self.next_ns += (missed + 1) * self.period_ns


def every(node: Node, period_s: float, callback: Callable[[], None], phase_s: float = 0.0):
    """Run ``callback`` every ``period_s`` in the thread that spins ``node``.

    With wall time (no ``use_sim_time``) it is a :class:`Periodic`: absolute deadlines of
    the monotonic clock that :func:`spin_nodes` waits for itself, aligned on one grid per
    process. Two reasons, both measured here: rclpy timers drift (each period starts when
    the previous call was dispatched: 0.6-1 % late on an idle machine, 10 % on a loaded
    one), and every timer is one more wake-up of the executor thread, which costs about
    0.1 ms of CPU on this kind of machine; on the grid, the simulator's 1 kHz step and every
    slower periodic task of the process share one wake-up per millisecond.

    With simulated time the callback is an rclpy timer on the node's clock, so it follows
    ``/clock`` (the lockstep simulator's time) exactly as before. Either object has
    ``cancel()``.

    ``phase_s`` shifts the grid: slow tasks that need not share a deadline (every node's
    diagnostics) take different milliseconds.
    """
    if node.get_clock().ros_time_is_active:
        return node.create_timer(period_s, callback)
    periodic = Periodic(round(period_s * 1e9), callback, round(phase_s * 1e9))
    node.__dict__.setdefault("_grasp_periodic", []).append(periodic)
    return periodic


RT_PRIORITY = 0
"""SCHED_FIFO priority of the spin thread, from the environment ``GRASP_RT_PRIORITY``
(default 0: normal scheduling). On a robot, ``GRASP_RT_PRIORITY=10`` gives the 1 kHz loop
the CPU as soon as its deadline comes, whatever else the machine does; it sleeps the rest
of the time. Without the permission (``ulimit -r``, CAP_SYS_NICE) the node says so once and
runs with normal scheduling. Off by default: on a shared 2-core machine the FIFO class
made no measurable difference to the graph's latency (the machine's own wake-up noise
dominates, docs/measured.md) and takes the CPU from everything else, tests' clients included."""


def _real_time_scheduling(logger=None) -> bool:
    """Put the calling thread in SCHED_FIFO at :data:`RT_PRIORITY`; False if not allowed."""
    text = os.environ.get("GRASP_RT_PRIORITY", str(RT_PRIORITY))
    try:
        priority = int(text)
    except ValueError:
        raise ValueError(f"GRASP_RT_PRIORITY must be an integer, not {text!r}") from None
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        if logger is not None:
            logger.info(
                f"real-time scheduling (SCHED_FIFO {priority}) not allowed ({exc}); "
                "running with normal scheduling"
            )
        return False
    return True


def _reduce_timer_slack() -> None:
    """Ask Linux for 1 us timer slack on this thread; harmless where unsupported.

    The default 50 us adds to every wake-up of the spin loop.
    """
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


MIN_SPIN_S = 1e-4
"""Shortest spin between two rounds of periodic work (an overloaded loop still serves
events and sleeps)."""


STOP_POLL_S = 0.1
"""Longest time a stop request (SIGINT, SIGTERM) waits for the spin loop to see it."""


class StopRequest:
    """SIGINT and SIGTERM as a flag for the spin loop (use as ``until``), while installed.

    Before :meth:`spinning` a signal raises KeyboardInterrupt as Python's default handler
    does (start-up code can be interrupted anywhere); once spinning it only sets the flag,
    so no exception is raised inside an executor callback. :meth:`restore` puts the
    previous handlers back. Installed only in the main thread (elsewhere signals cannot be
    handled, and rclpy's default handling stays).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self.signum: int | None = None
        self._spinning = False
        self._previous: dict[int, Any] = {}
        self.installed = threading.current_thread() is threading.main_thread()
        if self.installed:
            self._previous = {s: signal.signal(s, self._on_signal) for s in self.SIGNALS}

    def _on_signal(self, signum: int, _frame: object) -> None:
        self.requested = True
        self.signum = signum
        if not self._spinning:
            raise KeyboardInterrupt

    def spinning(self) -> None:
        """From now on a signal only sets the flag."""
        self._spinning = True

    def __call__(self) -> bool:
        """Whether SIGINT or SIGTERM has been received."""
        return self.requested

    def restore(self) -> None:
        """Reinstall the handlers that were there before."""
        if self.installed:
            for s, handler in self._previous.items():
                signal.signal(s, handler)
            self.installed = False


def init_for_stop_request(args: list[str] | None = None, **kwargs: Any) -> StopRequest:
    """Call ``rclpy.init`` without rclpy's signal handlers, with a :class:`StopRequest` instead.

    The :class:`StopRequest` takes their place in the main thread; elsewhere rclpy's handlers apply
    as usual. The project's Fast DDS profile applies unless the user configured Fast DDS
    (:mod:`grasp_common.dds_profile`).
    """
    from rclpy.signals import SignalHandlerOptions

    from grasp_common.dds_profile import use_project_profile

    use_project_profile()
    stop = StopRequest()
    options = SignalHandlerOptions.NO if stop.installed else SignalHandlerOptions.ALL
    try:
        rclpy.init(args=args, signal_handler_options=options, **kwargs)
    except BaseException:
        stop.restore()
        raise
    return stop


def spin_nodes(
    nodes: Iterable[Node],
    timeout_sec: float = 0.5,
    until: Callable[[], bool] | None = None,
    real_time: bool = True,
) -> None:
    """Spin ``nodes`` in one executor until shutdown, running their :func:`every` callbacks on time.

    The loop hands the executor a future that never completes, with a timeout up to the
    next periodic deadline: the executor dispatches every event of that interval in its own
    loop (about half the cost per event of one ``spin_once`` call each, measured), then
    the due periodic callbacks run, and ``rclpy.ok()`` is checked. Shutdown wakes the
    executor at once. ``until`` (checked every round, and by a steady-clock timer every
    :data:`STOP_POLL_S`) ends spinning early; ``real_time`` False keeps normal scheduling
    (a recorder, a tool).
    """
    from rclpy.clock import Clock, ClockType
    from rclpy.task import Future

    nodes = list(nodes)
    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    periodic = [p for node in nodes for p in node.__dict__.get("_grasp_periodic", [])]
    if periodic:
        _reduce_timer_slack()
    if nodes and real_time:
        _real_time_scheduling(nodes[0].get_logger())
    never = Future()
    watch = None
    if until is not None and nodes:
        # The EventsExecutor returns from a timed spin only once its event queue is empty or
        # the future completes; a graph that is never idle (lockstep) keeps the queue full,
        # so a timer completes the future once ``until`` holds.
        def check() -> None:
            if until() and not never.done():
                never.set_result(True)

        watch = nodes[0].create_timer(
            STOP_POLL_S, check, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
    try:
        while rclpy.ok() and not (until is not None and until()):
            wait = timeout_sec
            if periodic:
                now = time.monotonic_ns()
                wait = min(wait, (min(p.next_ns for p in periodic) - now) * 1e-9)
            try:
                # Always spin a little: events are served and the thread yields the CPU
                # even when the periodic work falls behind.
                executor.spin_until_future_complete(never, timeout_sec=max(wait, MIN_SPIN_S))
                if periodic:
                    now = time.monotonic_ns()
                    for p in periodic:
                        p.run_due(now)
            except Exception:
                # A callback caught mid-shutdown (after SIGINT/SIGTERM the context is
                # already shut down) can raise from a handle that is gone (RuntimeError of
                # the EventsExecutor, rclpy's InvalidHandle): that is the end of spinning,
                # not an error. While the context is alive, re-raise.
                if rclpy.ok():
                    raise
                return
    finally:
        executor.shutdown(timeout_sec=1.0)
        if watch is not None:
            with contextlib.suppress(Exception):  # the node may be gone with the context
                nodes[0].destroy_timer(watch)


def _rcl_error() -> type[Exception]:
    from rclpy.impl.implementation_singleton import rclpy_implementation

    return rclpy_implementation.RCLError


def _rcl_reason(exc: Exception) -> str:
    """Return the rcl error message without the C source locations it ends with."""
    return re.sub(r", at [^,]+:\d+", "", str(exc)).strip()


def check_ros_args(args: Sequence[str]) -> None:
    """Check every ``--params-file`` of the ROS arguments in ``args`` before rcl reads it.

    Raises ParameterError naming the file, see :func:`grasp_common.params.check_params_file`.
    """
    for path in params_files(args):
        check_params_file(path)


def init_ros(args: list[str] | None = None) -> StopRequest:
    """:func:`init_for_stop_request` after :func:`check_ros_args`.

    Raises ParameterError naming the file when a params file is unreadable, not YAML or
    not shaped like a parameter file, and with rcl's reason (one line) when rcl rejects the
    arguments.
    """
    check_ros_args(sys.argv if args is None else args)
    try:
        return init_for_stop_request(args)
    except _rcl_error() as exc:
        raise ParameterError(f"invalid ROS arguments: {_rcl_reason(exc)}") from None


def run_nodes(
    factories: Sequence[Callable[[], Node]], args: list[str] | None = None, prog: str = "node"
) -> int:
    """Init rclpy, build each node, spin them together, clean up; return an exit code.

    A factory may return None (an optional node that did not start and said why): the
    others run on without it.

    A bad parameter, a malformed ``--params-file`` or ROS arguments rcl cannot parse give
    one line on stderr and exit code 2. SIGINT and SIGTERM end the spinning cleanly (see
    :class:`StopRequest`): the nodes are closed and destroyed, then the context is shut
    down; the exit code stays 0.
    """
    try:
        stop = init_ros(args)
    except ParameterError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    code = 0
    try:
        for factory in factories:
            try:
                node = factory()
            except _rcl_error() as exc:  # a node's own ROS arguments (composed mode)
                raise ParameterError(f"invalid ROS arguments: {_rcl_reason(exc)}") from None
            if node is not None:  # None: an optional node that did not start (composed)
                nodes.append(node)
        # Everything built so far lives as long as the process: keep it out of the
        # garbage collector's passes, which then stay short while the graph runs.
        gc.collect()
        gc.freeze()
        stop.spinning()
        if not stop.requested:
            spin_nodes(nodes, timeout_sec=STOP_POLL_S, until=stop)
    except ParameterError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        forget_unhandled_interrupt()  # the stop is handled: exit with the code, not SIGINT
    finally:
        stop.spinning()  # a signal during the clean-up only sets the flag
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return code


def node_main(node_class: type[Node], **kwargs: Any) -> Callable[[list[str] | None], None]:
    """Return a console-script ``main`` that runs one ``node_class``."""

    def main(args: list[str] | None = None) -> None:
        prog = os.path.basename(sys.argv[0]) if sys.argv else node_class.__name__
        if args is None and any(a in ("-h", "--help") for a in sys.argv[1:2]):
            print(f"usage: {prog} [--ros-args ...]\n\n{(node_class.__doc__ or '').strip()}")
            print("\nParameters (set with -p name:=value or --params-file FILE):")
            for spec in getattr(node_class, "PARAMS", ()):
                rng = ""
                if spec.min is not None or spec.max is not None:
                    rng = f" [{spec.min}, {spec.max}]"
                if spec.choices:
                    rng = f" {{{', '.join(spec.choices)}}}"
                print(f"  {spec.name} (default {spec.default!r}){rng}: {spec.description}")
            sys.exit(0)
        sys.exit(run_nodes([lambda: node_class(**kwargs)], args=args, prog=prog))

    return main


class FastClock:
    """``now_ns()`` of a node's clock, at the cost of ``time.time_ns()`` without sim time.

    rclpy's ``Clock.now()`` builds a Time object (~2.6 us); a 1 kHz node asks for the time
    several times a sample. While the node does not use simulated time its ROS clock is the
    system clock, which ``time.time_ns()`` reads in ~0.06 us. Whether simulated time is on
    is read at construction and again every ``refresh_s`` (:func:`every`), so
    ``use_sim_time`` set at run time takes effect within that period.
    """

    def __init__(self, node: Node, refresh_s: float = 0.5) -> None:
        self._clock = node.get_clock()
        self.sim_time = self._clock.ros_time_is_active
        self._timer = every(node, refresh_s, self._refresh)

    def _refresh(self) -> None:
        self.sim_time = self._clock.ros_time_is_active

    def now_ns(self) -> int:
        """Return the node clock's time, ns (the system clock unless simulated time is on)."""
        if self.sim_time:
            return self._clock.now().nanoseconds
        return time.time_ns()

    def steady_ns(self) -> int:
        """Return the time to measure timeouts on, ns: the steady clock, or simulated time.

        A step of the system clock (:mod:`grasp_common.clock_step`) moves ``now_ns()`` and
        every stamp, not the time between two arrivals on this clock. Only differences of
        its values mean anything.
        """
        if self.sim_time:
            return self._clock.now().nanoseconds
        return time.monotonic_ns()


class Health:
    """Publishes one node's ``/diagnostics`` status at a fixed rate.

    ``report()`` returns ``(level, message, {key: value})`` with level 0 OK, 1 WARN,
    2 ERROR, 3 STALE (diagnostic_msgs/DiagnosticStatus).
    """

    _count = 0

    def __init__(
        self,
        node: Node,
        report: Callable[[], tuple[int, str, dict[str, Any]]],
        rate_hz: float = 2.0,
        hardware_id: str = "",
    ) -> None:
        from grasp_common.cdr import CdrPublisher, message
        from grasp_common.qos import RELIABLE

        self._node = node
        self._report = report
        self._hardware_id = hardware_id
        self._message = message
        self._pub = CdrPublisher(
            node, "diagnostic_msgs/msg/DiagnosticArray", "/diagnostics", RELIABLE
        )
        self._name = node.get_fully_qualified_name().lstrip("/")
        # Each node's diagnostics on a millisecond of its own (not all on one wake-up).
        Health._count += 1
        self._timer = every(
            node, 1.0 / rate_hz, self.publish, phase_s=(7 * Health._count % 97) * 1e-3 + 0.5e-3
        )

    def publish(self) -> None:
        """Publish the node's ``/diagnostics`` status now (nothing while no reader is matched)."""
        if not self._pub.has_readers():
            return
        new = self._message
        level, text, values = self._report()
        status = new(
            "diagnostic_msgs/msg/DiagnosticStatus",
            level=int(level),
            name=self._name,
            message=text,
            hardware_id=self._hardware_id,
            values=[
                new("diagnostic_msgs/msg/KeyValue", key=str(k), value=_fmt(v))
                for k, v in values.items()
            ],
        )
        msg = new("diagnostic_msgs/msg/DiagnosticArray", status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
            self._node.get_clock().now().nanoseconds, 1_000_000_000
        )
        self._pub.publish(msg)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


class LatestSample:
    """The newest message of a topic, taken on demand instead of one callback per message.

    A fast stream read by a slow loop (a 1 kHz topic sampled at 62.5 or 100 Hz) costs an
    executor wake-up per message with a plain subscription. This one is a subscription of
    ``node`` itself (its reader is listed under the node, with the node's namespace and
    remappings) that is not registered with the node's entities, so no executor waits on
    it: :meth:`take` drains the reader and returns the newest message (or None). No helper
    node shows in the graph. Unless ``overrides`` is False it declares rclpy's QoS override
    parameters on ``node`` (``qos_overrides./<topic>.subscription.<policy>``, see
    :func:`grasp_common.qos.overriding`), as a subscription made by ``create_subscription``
    does. :meth:`close` (``LatestSample.close(node)``) destroys the readers of ``node``;
    call it before the node is destroyed.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos, overrides: bool = True) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.qos_overriding_options import _declare_qos_parameters
        from rclpy.subscription import Subscription
        from rclpy.type_support import check_is_valid_msg_type

        from grasp_common.qos import copy, overriding

        self.topic = node.resolve_topic_name(topic)
        self.qos = copy(qos)
        if overrides:
            # What Node.create_subscription does for its QoSOverridingOptions (rclpy has no
            # public function for an entity it does not create).
            _declare_qos_parameters(Subscription, node, self.topic, self.qos, overriding())
        check_is_valid_msg_type(msg_type)  # imports the type support
        self._type = msg_type
        with node.handle:
            # The name as given: rcl expands and remaps it as for create_subscription.
            self._handle = _rclpy.Subscription(
                node.handle, msg_type, topic, self.qos.get_c_qos_profile()
            )
        node.__dict__.setdefault("_latest_samples", []).append(self)
        self.received = 0

    def take(self):
        """Return the newest message since the last call, or None when none arrived.

        Older messages are taken as serialized bytes and dropped without being turned into
        Python objects; only the newest one is deserialized.
        """
        from rclpy.serialization import deserialize_message

        newest = self.take_raw()
        return None if newest is None else deserialize_message(newest, self._type)

    def take_raw(self) -> bytes | None:
        """Return the newest message since the last call as CDR bytes, or None when none arrived."""
        newest = None
        handle = self._handle
        with handle:
            while True:
                got = handle.take_message(self._type, True)
                if got is None:
                    return newest
                newest = got[0]
                self.received += 1

    def drain(self) -> list:
        """Every message since the last call, oldest first (up to the reader's depth)."""
        return self._drain(False)

    def drain_raw(self) -> list[bytes]:
        """Every message since the last call as CDR bytes, oldest first."""
        return self._drain(True)

    def _drain(self, raw: bool) -> list:
        out = []
        handle = self._handle
        with handle:
            while True:
                got = handle.take_message(self._type, raw)
                if got is None:
                    self.received += len(out)
                    return out
                out.append(got[0])

    def destroy(self) -> None:
        """Destroy the reader (once nothing uses it)."""
        self._handle.destroy_when_not_in_use()

    @staticmethod
    def close(node: Node) -> None:
        """Destroy every :class:`LatestSample` reader of ``node`` (if it made any)."""
        for sample in node.__dict__.pop("_latest_samples", []):
            sample.destroy()
