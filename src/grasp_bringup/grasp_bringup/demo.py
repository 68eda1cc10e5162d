"""``grasp_demo``: one simulated one-click grasp, summarised and plotted like the thesis figures.

Starts the ``sim_grasp`` graph in real time (composed in one process by default;
``--processes`` for one process per node; ``--lockstep`` runs the simulator in lockstep
with the graph, reproducibly, as the sample bags are made) with the chosen object, waits for the
supervisor to be idle, calls ``grasp/start`` once, waits for ``hold`` (or a failure
state), holds for ``--hold`` seconds, releases, waits for ``idle`` and stops the graph.
Then it prints a summary (the outcome class, F_gt, final force, %F_dev against the initial
and the final pose, settling time, slip distance, the state history) and writes
``grasp_<object>.png`` (F_a, F_d, F_d^v, F_d^w, v, w over time, states shaded; thesis
figures 3.6-3.15) and ``grasp_<object>.json``.

The outcome classes are grasp_eval's (:mod:`grasp_eval.outcomes`): the
supervisor's own conclusion (its final state before the release and the fallback states it
passed through) overridden by the simulator's ground truth (``crushed``, ``lost``,
``lifted_off``, ``on_base`` in its ``/diagnostics`` status, read after the hold) where the
grasp failed. Settling runs from the first to the last true slip above 1 mm/s (or 1 mm/s at
the mice by rotation) on ``sim/slip`` (100 Hz), beside the supervisor's regrasp -> hold.
A hold the ground truth contradicts exits 1 like a failure state.

With ``--record DIR`` the graph run is recorded to the rosbag2 MCAP bag DIR by the graph
runner's recorder (started before the nodes, stopped after them); the figure is then drawn
from the bag, and the bag's path and a one-line summary are printed. A DIR holding a
previous bag is replaced. ``--no-release`` stops the graph while it holds, so the bag ends
in ``hold``.

With ``--foxglove`` (as ``make demo`` runs it) the graph runner's Foxglove bridge runs with
the graph, on ``ws://127.0.0.1:8765`` or ``--foxglove-port``: composed with the nodes (one more
node of their process, as ``grasp_graph --composed --foxglove``), or with ``--processes`` a
process of its own. Once its server is up the address and the layout to open are printed
while the run goes on, so the grasp can be watched live in the Foxglove app. The bridge is
not required: one that cannot start (the port is taken) is reported and the demo goes on.
While no client is connected it forwards nothing.

The per-experiment settings follow the thesis protocol: the controller's roll ``phi`` is the
object's roll angle (the arm's kinematics would provide it); chapter-3 objects use the
switched law (3.27) and the experiment's initial grasp force (figure captions, at least
1.5 N) as the supervisor's contact force; the chapter-2 bottles (table 2.5) use the nested
law (2.22) and a 0.5 N contact force (figure 2.4).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from adaptive_grasp.laws import LAWS
from adaptive_grasp.supervisor import State
from grasp_common.constants import SENSOR_SEPARATION_M
from grasp_common.runtime import LatestSample
from grasp_eval import outcomes
from gripper_sim.objects import CATALOG, GraspObject, get_object

PROG = "grasp_demo"
DONE_STATES = ("hold", "fault", "timeout", "not_lifted", "dropped")
CH3_MIN_CONTACT_FORCE_N = 1.5  # figure 3.16: the initial grasp ends above 1.5 N
CH2_CONTACT_FORCE_N = 0.5  # figure 2.4: ... and above 0.5 N in the chapter-2 experiments
CH2_LAW = "nested"  # (2.22) with the gains of table 2.4
CH3_LAW = "switched"  # (3.27) with the gains (3.30)
PRE_CLICK_S = 0.5  # the streams settle this long between idle and the click


def is_chapter2(obj: GraspObject) -> bool:
    """Whether ``obj`` is one of the chapter-2 bottles (table 2.5)."""
    return obj.source.startswith("table 2.")


NOT_READY = "cannot start a grasp: no recent"  # the supervisor's refusal while streams start


def start_when_ready(call, timeout: float = 15.0):
    """Call ``grasp/start`` (``call()`` returns the Trigger response) until it is accepted.

    Right after start-up the supervisor refuses the click until it has fresh fsr/force and
    slip/velocity samples; any other answer (success or a refusal for another reason) is
    returned at once. Returns the last response.
    """
    deadline = time.monotonic() + timeout
    while True:
        resp = call()
        if resp.success or not resp.message.startswith(NOT_READY) or time.monotonic() > deadline:
            return resp
        time.sleep(0.2)


# The simulator steps in lockstep with the graph (see gripper_sim.sim_node): the others
# run on its /clock. The loop delay is then one step whatever the machine's load.
LOCKSTEP_SETS = [
    ("*", "use_sim_time", "true"),
    ("gripper_sim", "use_sim_time", "false"),
    ("gripper_sim", "publish_clock", "true"),
    ("gripper_sim", "lockstep", "true"),
]


def experiment_overrides(
    obj: GraspObject,
    lift_mode: str = "arm",
    lift_speed: float = 0.005,
    law: str | None = None,
    lockstep: bool = True,
) -> tuple[list[tuple[str, str, str]], str]:
    """Return the ``--set`` overrides of one experiment and the control law they select.

    Parameters
    ----------
    obj
        The catalog object.
    lift_mode, lift_speed
        The plant's lift (``gripper_sim`` parameters), m/s.
    law
        The controller's law; None: the experiment's (nested (2.22) for the chapter-2
        bottles, switched (3.27) otherwise).
    lockstep
        Run the simulator in lockstep with the graph (:data:`LOCKSTEP_SETS`); False: in
        real time.

    Returns
    -------
    (sets, law)
        ``(node, parameter, yaml value)`` triples for :meth:`Graph.with_overrides`, and the
        law's name.
    """
    ch2 = is_chapter2(obj)
    law = law or (CH2_LAW if ch2 else CH3_LAW)
    contact = CH2_CONTACT_FORCE_N if ch2 else max(CH3_MIN_CONTACT_FORCE_N, obj.initial_force_n)
    sets = [
        *(LOCKSTEP_SETS if lockstep else []),
        ("gripper_sim", "object", obj.name),
        ("gripper_sim", "lift_mode", lift_mode),
        ("gripper_sim", "lift_speed", repr(float(lift_speed))),
        ("grasp_controller", "law", law),
        ("grasp_controller", "roll", repr(float(obj.roll_rad))),
        ("grasp_supervisor", "contact_force_n", repr(float(contact))),
        # the supervisor's not-lifted and dropped tests need the arm's lift speed
        (
            "grasp_supervisor",
            "lift_speed_m_s",
            repr(float(lift_speed) if lift_mode == "arm" else 0.0),
        ),
    ]
    return sets, law


def prepare_bag_dir(path: Path) -> bool:
    """Make ``path`` ready for a new bag; True if a previous bag there was removed.

    Raises ValueError when ``path`` holds anything but a rosbag2 bag (``metadata.yaml``
    and ``.mcap`` files), so nothing else is ever deleted.
    """
    if not path.exists():
        return False
    if not path.is_dir():
        raise ValueError(f"--record {path}: exists and is not a directory")
    entries = list(path.iterdir())
    if not entries:
        return False
    foreign = [
        e.name
        for e in entries
        if not e.is_file() or not (e.name == "metadata.yaml" or e.suffix == ".mcap")
    ]
    if foreign:
        raise ValueError(
            f"--record {path}: exists and holds more than a bag "
            f"({', '.join(sorted(foreign)[:3])}); choose another directory"
        )
    shutil.rmtree(path)
    return True


def bag_summary(path: Path) -> str:
    """One line in the manner of ``grasp_bag info``: duration, messages, topics, size."""
    from grasp_bag.info import bag_info

    info = bag_info(path)
    size = info["size_bytes"]
    size_text = f"{size / 2**20:.1f} MiB" if size >= 2**20 else f"{size / 2**10:.0f} KiB"
    return (
        f"{info['path']}: rosbag2 MCAP ({info['compression']}), "
        f"{info['duration_s']:.1f} s, {info['message_count']} messages on "
        f"{len(info['topics'])} topics, {size_text}"
    )


class _Client:
    """A private rclpy node on its own Context, spun by a background thread."""

    def __init__(self, domain_id: int | None, sim_time: bool = False) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from grasp_common.dds_profile import use_project_profile

        use_project_profile()
        self.context = Context()
        kwargs = {} if domain_id is None else {"domain_id": domain_id}
        rclpy.init(
            args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO, **kwargs
        )
        self.node = rclpy.create_node(
            "grasp_demo",
            context=self.context,
            parameter_overrides=[Parameter("use_sim_time", value=sim_time)],
        )
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self._stop.is_set() or not self.context.ok():
                    return
                raise

    def call(self, srv_type, name: str, timeout: float = 5.0):
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"service {name} not available within {timeout:g} s")
            done = threading.Event()
            future = client.call_async(srv_type.Request())
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(timeout):
                raise TimeoutError(f"service {name} did not answer within {timeout:g} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def now(self) -> float:
        """Return the graph's time, s (simulated time in lockstep mode)."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` of graph time (at most 20x as long in wall time)."""
        start, deadline = self.now(), time.monotonic() + 20.0 * seconds
        while self.now() - start < seconds and time.monotonic() < deadline:
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        LatestSample.close(self.node)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


SIGNALS = (
    "F_a",
    "F_d",
    "F_d^v",
    "F_d^w",
    "v",
    "w",
    "F_true",
    "distance",
    "height",
    "v_true",
    "w_true",
)
SIM_HARDWARE_ID = "sim"  # the simulator's /diagnostics status
TRUTH_KEYS = ("crushed", "lost", "lifted_off", "on_base", "slip_angle_rad")


@dataclass
class Recording:
    """What the demo saw of one run.

    ``series[key] = (times, values)`` (graph time, s; forces N, v in mm/s, v_true m/s, w and w_true
    rad/s, distance and height m), the supervisor's states and events ``(t, text)``, and the
    simulator's ground truth ``(t, values)`` from its diagnostics.
    """

    series: dict[str, tuple[list[float], list[float]]] = field(
        default_factory=lambda: {k: ([], []) for k in SIGNALS}
    )
    states: list[tuple[float, str]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    truth: list[tuple[float, dict]] = field(default_factory=list)

    def first(self, name: str) -> float | None:
        """Graph time the supervisor first entered state ``name``, or None."""
        return next((t for t, s in self.states if s == name), None)

    def truth_at(self, t: float) -> dict | None:
        """Return the newest ground-truth sample received at or before ``t``."""
        return next((values for ts, values in reversed(self.truth) if ts <= t), None)


def _truth_values(status) -> dict | None:
    """Return the ground-truth flags of the simulator's diagnostics status (None for others)."""
    kv = {v.key: v.value for v in status.values}
    if status.hardware_id != SIM_HARDWARE_ID or not all(k in kv for k in TRUTH_KEYS):
        return None
    out = {k: kv[k] == "True" for k in ("crushed", "lost", "lifted_off", "on_base")}
    out["slip_angle_rad"] = float(kv["slip_angle_rad"])
    return out


class _Signals(Recording):
    """Collects the signals of the figure, the state history and the ground truth."""

    def __init__(self, client: _Client) -> None:
        super().__init__()
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from grasp_common import contract
        from grasp_common.qos import for_topic

        # Every state change, not just the newest: a deep transient-local reader.
        latched = QoSProfile(
            depth=100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )

        self.lock = threading.Condition()
        self.object_info: dict = {}
        node = client.node

        def stamp(msg) -> float:
            return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

        def add(key: str, t: float, y: float) -> None:
            ts, ys = self.series[key]
            ts.append(t)
            ys.append(y)

        def wrench(key: str):
            return lambda m: add(key, stamp(m), m.wrench.force.z)

        # The 1 kHz streams are drained from deep readers by a 20 Hz timer: one wake-up per
        # period instead of one per message, so watching does not load the machine.
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        streams = []
        for key, topic in (
            ("F_a", contract.FSR_FORCE),
            ("F_d", contract.DESIRED_FORCE),
            ("F_d^v", contract.DESIRED_FORCE_V),
            ("F_d^w", contract.DESIRED_FORCE_W),
            ("F_true", contract.SIM_CONTACT_FORCE),
        ):
            streams.append((LatestSample(node, WrenchStamped, topic.name, deep), wrench(key)))

        def on_slip(m) -> None:
            t = stamp(m)
            add("v", t, m.twist.linear.y * 1e3)  # mm/s, as the thesis plots it
            add("w", t, m.twist.angular.z)

        def on_truth(m) -> None:
            t = stamp(m)
            add("height", t, m.twist.linear.z)
            add("v_true", t, m.twist.linear.y)
            add("w_true", t, m.twist.angular.z)

        streams += [
            (LatestSample(node, TwistStamped, contract.SLIP_VELOCITY.name, deep), on_slip),
            (
                LatestSample(node, PointStamped, contract.SLIP_DISTANCE.name, deep),
                lambda m: add("distance", stamp(m), m.point.y),
            ),
            (LatestSample(node, TwistStamped, contract.SIM_SLIP.name, deep), on_truth),
        ]

        def drain() -> None:
            for sample, handler in streams:
                for m in sample.drain():
                    handler(m)

        self.drain = drain
        node.create_timer(0.05, drain)

        def on_state(m) -> None:
            with self.lock:
                self.states.append((client.now(), m.data))
                self.lock.notify_all()

        def on_object(m) -> None:
            self.object_info = json.loads(m.data)

        def on_diagnostics(m) -> None:
            for status in m.status:
                values = _truth_values(status)
                if values is not None:
                    with self.lock:
                        self.truth.append((client.now(), values))
                        self.lock.notify_all()

        node.create_subscription(String, contract.GRASP_STATE.name, on_state, latched)
        node.create_subscription(
            String,
            contract.GRASP_EVENT.name,
            lambda m: self.events.append((client.now(), m.data)),
            latched,
        )
        node.create_subscription(
            String, contract.SIM_OBJECT.name, on_object, for_topic(contract.SIM_OBJECT)
        )
        node.create_subscription(
            DiagnosticArray,
            contract.DIAGNOSTICS.name,
            on_diagnostics,
            QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE),
        )

    def wait_state(self, names: Sequence[str], timeout: float, after: float = 0.0) -> str | None:
        """Return the first state in ``names`` entered after graph time ``after``, or None."""
        deadline = time.monotonic() + timeout
        with self.lock:
            while True:
                for t, s in self.states:
                    if s in names and t >= after:
                        return s
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self.lock.wait(remaining)

    def wait_truth(self, after: float, timeout: float) -> bool:
        """Wait for a ground-truth sample received after graph time ``after``."""
        deadline = time.monotonic() + timeout
        with self.lock:
            while not (self.truth and self.truth[-1][0] > after):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self.lock.wait(remaining)
            return True


def _value_at(series: tuple[list[float], list[float]], t: float) -> float:
    """Return the last sample at or before ``t`` (nan if none)."""
    ts, ys = series
    value = math.nan
    for ti, yi in zip(ts, ys, strict=False):
        if ti > t:
            break
        value = yi
    return value


def _settling(rec: Recording, t0: float, t_final: float) -> tuple[float, float, float]:
    """Return first and last sample of true slip above the motion threshold in ``[t0, t_final]``.

    Also the settling time between them (nan without motion or while still moving).
    """
    w_threshold = outcomes.motion_threshold_rad_s(SENSOR_SEPARATION_M)
    (ts, vs), (_, ws) = rec.series["v_true"], rec.series["w_true"]
    window = [
        (t, v > outcomes.MOTION_THRESHOLD_M_S or w > w_threshold)
        for t, v, w in zip(ts, vs, ws, strict=False)
        if t0 <= t <= t_final
    ]
    moving = [t for t, m in window if m]
    if not moving:
        return math.nan, math.nan, math.nan
    still_moving = window[-1][1]
    return moving[0], moving[-1], outcomes.settling_time(moving[0], moving[-1], still_moving)


def summarise(
    rec: Recording, obj: GraspObject, t0: float, t_end: float, hold_s: float = 1.0
) -> tuple[dict, list[str]]:
    """Key figures of the run and the printed lines.

    Forces are taken ``hold_s`` after ``hold`` (or at ``t_end``, the graph time before the
    release, without a hold); the supervisor's conclusion is its last state up to then and
    the ground truth the simulator's newest diagnostics up to ``t_end``.
    """
    t_hold = rec.first("hold")
    t_regrasp = rec.first("regrasp")
    t_final = t_end if t_hold is None else min(t_end, t_hold + hold_s)
    f_true = _value_at(rec.series["F_true"], t_final)
    f_fsr = _value_at(rec.series["F_a"], t_final)
    f_d = _value_at(rec.series["F_d"], t_final)
    settling_supervisor = (
        (t_hold - t_regrasp) if t_hold is not None and t_regrasp is not None else math.nan
    )
    start, stop, settling = _settling(rec, t0, t_final)
    slip = math.nan
    if t_regrasp is not None:
        slip = _value_at(rec.series["distance"], t_final) - _value_at(
            rec.series["distance"], t_regrasp
        )
    peak = max(rec.series["F_true"][1], default=math.nan)
    height = _value_at(rec.series["height"], t_final)
    # The supervisor's conclusion, and the ground truth of the simulator.
    run_states = [(t, s) for t, s in rec.states if t0 <= t <= t_final]
    final_state = run_states[-1][1] if run_states else "none"
    known = {s.value for s in State}
    visited = [State(s) for _, s in run_states if s in known]
    concluded = outcomes.supervisor_outcome(
        State(final_state) if final_state in known else State.IDLE, visited
    )
    truth = rec.truth_at(t_end)
    f_gt = obj.f_gt_n
    f_gt_final = math.nan
    if truth is None:
        outcome = None
    else:
        outcome = outcomes.classify(
            concluded,
            crushed=truth["crushed"],
            lost=truth["lost"],
            lifted_off=truth["lifted_off"],
            on_base=truth["on_base"],
        )
        f_gt_final = outcomes.minimal_force_final(
            obj.f_translational_n, obj.f_rotational_n, truth["slip_angle_rad"]
        )
    disagrees = outcome is not None and outcomes.supervisor_disagrees(concluded, outcome)
    figures = {
        "object": obj.name,
        "f_gt_n": f_gt,
        "f_gt_final_n": f_gt_final,
        "final_force_n": f_true,
        "final_fsr_force_n": f_fsr,
        "final_f_d_n": f_d,
        "pct_f_dev": outcomes.pct_f_dev(f_true, f_gt),
        "pct_f_dev_final": outcomes.pct_f_dev(f_true, f_gt_final),
        "settling_s": settling,
        "settling_supervisor_s": settling_supervisor,
        "motion_start_s": start - t0,
        "motion_end_s": stop - t0,
        "slip_distance_m": slip,
        "peak_force_n": peak,
        "object_height_m": height,
        "final_state": final_state,
        "supervisor_outcome": concluded,
        "outcome": outcome,
        "supervisor_disagrees": disagrees,
        "ground_truth": truth,
    }
    said = (
        ""
        if outcome == concluded
        else f" (supervisor: {concluded}"
        + (", contradicted by the ground truth)" if disagrees else ")")
    )
    threshold = f"true slip > {outcomes.MOTION_THRESHOLD_M_S * 1e3:g} mm/s"
    lines = [
        f"object            {obj.name}",
        f"outcome           {outcome or 'unknown (no ground truth from gripper_sim)'}{said}",
        f"F_gt              {f_gt:.2f} N (initial pose), {f_gt_final:.2f} N (final pose)",
        f"final force       {f_true:.2f} N (plant), {f_fsr:.2f} N (FSR), F_d {f_d:.2f} N",
        f"%F_dev            {figures['pct_f_dev']:+.1f} % (initial pose), "
        f"{figures['pct_f_dev_final']:+.1f} % (final pose)",
        f"peak force        {peak:.2f} N",
        f"settling time     {settling:.2f} s ({threshold}); supervisor "
        f"{settling_supervisor:.2f} s (regrasp -> hold)",
        f"slip distance     {slip * 1e3:.2f} mm (during the regrasp)",
        f"object height     {height * 1e3:.1f} mm above its base",
        "states:",
    ]
    for t, s in rec.states:
        lines.append(f"  {t - t0:7.3f} s  {s}")
    for t, e in rec.events:
        lines.append(f"  {t - t0:7.3f} s  event: {e}")
    return figures, lines


def _crop(
    series: dict, states: list[tuple[float, str]], t_end: float
) -> tuple[dict, list[tuple[float, str]]]:
    """Keep ``0 <= t <= t_end`` (times relative to the click); the state at 0 starts at 0."""
    cropped = {}
    for key, (ts, ys) in series.items():
        pairs = [(t, y) for t, y in zip(ts, ys, strict=True) if 0.0 <= t <= t_end]
        cropped[key] = ([t for t, _ in pairs], [y for _, y in pairs])
    before = [s for t, s in states if t < 0.0]
    kept = [(0.0, before[-1])] if before else []
    kept += [(t, s) for t, s in states if 0.0 <= t <= t_end]
    return cropped, kept


def _plot(
    rec: _Signals,
    figures: dict,
    t0: float,
    t_end: float,
    out_png: Path,
    notes: list[str],
    bag: Path | None,
) -> str:
    """Draw the figure from the bag (if recorded) or from the collected series."""
    from grasp_common.plotting import SERIES, plot_grasp

    if bag is not None:
        from grasp_bag.plot import series_from_bag
        from grasp_bag.reader import open_bag

        reader = open_bag(bag)
        shift = reader.start_ns * 1e-9 - t0  # bag time -> time since the click
        raw, raw_states, bag_notes = series_from_bag(reader)
        series = {k: ([t + shift for t in ts], list(ys)) for k, (ts, ys) in raw.items()}
        states = [(t + shift, s) for t, s in raw_states]
        notes = [*notes, *bag_notes]
    else:
        series = {k: ([t - t0 for t in rec.series[k][0]], list(rec.series[k][1])) for k in SERIES}
        states = [(t - t0, s) for t, s in rec.states]
    series, states = _crop(series, states, t_end - t0)
    title = (
        f"{figures['object']}: F_gt {figures['f_gt_n']:.2f} N, final "
        f"{figures['final_force_n']:.2f} N ({figures['pct_f_dev']:+.1f} %)"
    )
    plot_grasp(series, states, out_png, title=title, notes=notes)
    return f"plot: {out_png}" + (f" (from the bag {bag})" if bag is not None else "")


def build_parser() -> argparse.ArgumentParser:
    """Build the command-line parser of the demo."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--object",
        default="box1",
        choices=sorted(CATALOG),
        help="object of the catalog (default box1)",
    )
    p.add_argument("--out", default="out/demo", help="directory for the plot and summary")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--composed",
        dest="composed",
        action="store_true",
        default=True,
        help="all nodes in one process (default)",
    )
    mode.add_argument(
        "--processes", dest="composed", action="store_false", help="one process per node"
    )
    p.add_argument(
        "--executor",
        choices=("events", "single"),
        default="events",
        help="rclpy executor of the nodes (default events)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=40.0,
        help="seconds to wait for the grasp to finish (default 40)",
    )
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="run the simulator in lockstep with the graph (reproducible, as the "
        "sample bags) instead of in real time",
    )
    p.add_argument("--lift-mode", choices=("arm", "remove_base"), default="arm")
    p.add_argument("--lift-speed", type=float, default=0.005, help="arm lift speed, m/s")
    p.add_argument(
        "--law",
        default=None,
        choices=LAWS,
        help="control law (default: nested for the chapter-2 bottles, else switched)",
    )
    p.add_argument(
        "--hold",
        type=float,
        default=1.0,
        metavar="S",
        help="seconds of hold before the release (default 1)",
    )
    p.add_argument(
        "--no-release",
        dest="release",
        action="store_false",
        help="stop the graph while holding (the bag ends in hold)",
    )
    p.add_argument(
        "--record",
        metavar="DIR",
        type=Path,
        help="record the run to the rosbag2 MCAP bag DIR (replaces a bag there)",
    )
    p.add_argument("--record-zstd", action="store_true", help="zstd-compress the bag")
    p.add_argument(
        "--foxglove",
        action="store_true",
        help="run the Foxglove bridge beside the graph and print where to connect",
    )
    p.add_argument(
        "--foxglove-port",
        type=int,
        default=None,
        metavar="PORT",
        help="TCP port of the Foxglove bridge (with --foxglove; default 8765)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``grasp_demo`` console script."""
    args = build_parser().parse_args(argv)
    if not 0 < args.timeout <= 600:
        print(f"{PROG}: --timeout must be in (0, 600] s", file=sys.stderr)
        return 2
    if not 0 <= args.hold <= 600:
        print(f"{PROG}: --hold must be in [0, 600] s", file=sys.stderr)
        return 2
    if args.record_zstd and args.record is None:
        print(f"{PROG}: --record-zstd needs --record DIR", file=sys.stderr)
        return 2
    if args.foxglove_port is not None and not args.foxglove:
        print(f"{PROG}: --foxglove-port needs --foxglove", file=sys.stderr)
        return 2
    from std_srvs.srv import Trigger

    from grasp_bringup.graph_runner import (
        COMPOSED,
        FOXGLOVE,
        Graph,
        GraphError,
        recorder_process,
        start_graph,
        with_bridge,
    )

    obj = get_object(args.object)
    out_dir = Path(args.out)
    sets, law = experiment_overrides(
        obj, args.lift_mode, args.lift_speed, args.law, lockstep=args.lockstep
    )
    env = dict(os.environ, GRASP_EXECUTOR=args.executor)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = int(env["ROS_DOMAIN_ID"]) if env.get("ROS_DOMAIN_ID", "").isdigit() else None
    recorders = []
    bridges = []
    graph_desc = Graph.load("sim_grasp")
    try:
        if args.foxglove:
            graph_desc, bridges = with_bridge(graph_desc, args.composed, args.foxglove_port)
        out_dir.mkdir(parents=True, exist_ok=True)
        if args.record is not None:
            if prepare_bag_dir(args.record):
                print(f"{PROG}: replacing the previous bag in {args.record}")
            recorders = [
                recorder_process(
                    args.record,
                    compression="zstd" if args.record_zstd else "none",
                    use_sim_time=args.lockstep,
                )
            ]
    except (OSError, ValueError, GraphError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    mode = "composed" if args.composed else "one process per node"
    lift = f"lift {args.lift_mode} at {args.lift_speed * 1e3:g} mm/s"
    print(
        f"{PROG}: {obj.name} ({obj.source}); graph sim_grasp, {mode}, "
        f"{args.executor} executor; {law} law, {lift}"
    )
    try:
        graph = start_graph(
            graph_desc,
            composed=args.composed,
            env=env,
            overrides={"sets": sets},
            recorders=recorders,
            extra_processes=bridges,
        )
    except GraphError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    if args.foxglove:
        _say_where_foxglove(graph, COMPOSED if args.composed else FOXGLOVE, args.foxglove_port)
    client = rec = None
    code = 0
    t0 = t_end = 0.0
    try:
        client = _Client(domain, sim_time=args.lockstep)
        rec = _Signals(client)
        if rec.wait_state(("idle",), timeout=30.0) is None or not all(
            graph.alive(p) for p in graph.pids if p != FOXGLOVE
        ):
            raise RuntimeError("the graph did not come up (no grasp/state 'idle' in 30 s)")
        time.sleep(PRE_CLICK_S)  # let the streams settle before the click
        t0 = t_end = client.now()
        resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10.0))
        print(f"{PROG}: grasp/start -> {resp.message}")
        final = rec.wait_state(DONE_STATES, timeout=args.timeout, after=t0)
        if final is None:
            print(f"{PROG}: no hold within {args.timeout:g} s", file=sys.stderr)
            code = 1
        elif final != "hold":
            code = 1
        client.sleep(args.hold)  # the hold in the figure (graph time)
        # The ground truth after the hold, before the release lets the object go.
        if not rec.wait_truth(after=client.now(), timeout=2.0):
            print(f"{PROG}: no fresh ground truth from gripper_sim's diagnostics", file=sys.stderr)
        t_end = client.now()
        if args.release:
            t_rel = client.now()
            print(f"{PROG}: grasp/release -> {client.call(Trigger, 'grasp/release').message}")
            if rec.wait_state(("idle",), timeout=10.0, after=t_rel) is None:
                print(f"{PROG}: the supervisor did not return to idle", file=sys.stderr)
                code = 1
    except (RuntimeError, TimeoutError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        code = 130
    finally:
        if client is not None:
            client.close()
        codes = graph.stop()  # the recorder last: the bag is closed when this returns
        print(f"{PROG}: graph stopped ({', '.join(f'{n} {c}' for n, c in codes.items())})")
        for name, exit_code in codes.items():
            if exit_code != 0:
                tail = "\n".join(f"  [{name}] {line}" for line in graph.output(name)[-15:])
                print(
                    f"{PROG}: {name} exited with {exit_code}; its last output:\n{tail}",
                    file=sys.stderr,
                )
    if rec is None or code == 130:
        return code
    return _report(args, obj, rec, graph, t0, t_end, lift, law, code)


BRIDGE_UP = "Foxglove WebSocket server on"  # the bridge's log line once it listens
BRIDGE_START_S = 20.0  # the longest wait for it


def _say_where_foxglove(graph, output: str, port: int | None) -> None:
    """Print where to point Foxglove once the bridge (in process ``output``) listens.

    A bridge that did not start (the port is taken) is reported with its last words; the
    demo goes on without it.
    """
    from grasp_bringup.foxglove_bridge import DEFAULT_PORT, layout_path
    from grasp_bringup.graph_runner import FOXGLOVE

    # Its log line once it listens, or its failure to listen (its own words, or the composed
    # runner's for a node that did not start); nothing another node might say.
    outcome = re.compile(
        f"{BRIDGE_UP}|cannot listen on|'{FOXGLOVE}' \\(not required\\) did not start"
    )
    line = graph.output_lines[output].wait_for(outcome, BRIDGE_START_S)
    if line is not None and BRIDGE_UP in line:
        port = DEFAULT_PORT if port is None else port
        print(
            f"{PROG}: Foxglove: open a connection to ws://127.0.0.1:{port} in the Foxglove "
            f"app and import the layout {layout_path()}"
        )
        return
    print(
        f"{PROG}: the Foxglove bridge is not running; the demo goes on without it: "
        f"{line or f'no word from it in {BRIDGE_START_S:g} s'}",
        file=sys.stderr,
    )


def _report(
    args: argparse.Namespace,
    obj: GraspObject,
    rec: _Signals,
    graph,
    t0: float,
    t_end: float,
    lift: str,
    law: str,
    code: int,
) -> int:
    """Print the summary and the bag line, write the figure and the JSON; the exit code."""
    from grasp_bag.reader import BagError

    figures, lines = summarise(rec, obj, t0, t_end, args.hold)
    print("\n".join(lines))
    if figures["outcome"] in outcomes.GROUND_TRUTH_FAILURES:
        code = 1
    out_dir = Path(args.out)
    bag = None
    if args.record is not None:
        said = graph.output_lines["recorder"].find("grasp_bag record:")
        print(f"{PROG}: recorder: {said or 'no summary line (see its output)'}")
        try:
            print(f"{PROG}: bag {bag_summary(args.record)}")
            bag = args.record
        except BagError as exc:
            print(f"{PROG}: the bag cannot be read: {exc}", file=sys.stderr)
            code = 1
    print(
        _plot(rec, figures, t0, t_end, out_dir / f"grasp_{obj.name}.png", [f"{law} law", lift], bag)
    )
    (out_dir / f"grasp_{obj.name}.json").write_text(
        json.dumps(
            {
                **figures,
                "lift": lift,
                "law": law,
                "bag": str(bag) if bag else None,
                "states": [(t - t0, s) for t, s in rec.states],
            },
            indent=2,
        )
    )
    return code


if __name__ == "__main__":
    sys.exit(main())
