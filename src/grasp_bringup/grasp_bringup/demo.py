"""``grasp_demo``: one simulated one-click grasp, summarised and plotted like the thesis figures.

Starts the ``sim_grasp`` graph (composed in one process with rclpy's EventsExecutor by
default; ``--processes`` for one process per node) with the chosen object, waits for the
supervisor to be idle, calls ``grasp/start`` once, waits for ``hold`` (or a failure
state), prints a summary (F_gt, final force, %F_dev, settling time, slip distance, the
state history) and writes ``grasp_<object>.png`` (F_a, F_d, F_d^v, F_d^w, v, w over time,
states shaded), then releases, waits for ``idle`` and stops the graph.

The controller's roll ``phi`` is set to the object's roll angle (the arm's kinematics would
provide it) and the supervisor's contact force to the experiment's initial grasp force
(figure captions of chapter 3), as the thesis protocol does.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from grasp_common.runtime import LatestSample
from gripper_sim.objects import CATALOG, get_object

PROG = "grasp_demo"
DONE_STATES = ("hold", "fault", "timeout")


class _Client:
    """A private rclpy node on its own Context, spun by a background thread."""

    def __init__(self, domain_id: int | None) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        kwargs = {} if domain_id is None else {"domain_id": domain_id}
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO, **kwargs)
        self.node = rclpy.create_node("grasp_demo", context=self.context)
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

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        LatestSample.close(self.node)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()


class _Recorder:
    """Collects the signals of the figure and the state history."""

    def __init__(self, client: _Client) -> None:
        from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        from grasp_common import contract
        from grasp_common.qos import for_topic

        # Every state change, not just the newest: a deep transient-local reader.
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)

        self.lock = threading.Condition()
        self.series: dict[str, tuple[list[float], list[float]]] = {
            k: ([], []) for k in ("F_a", "F_d", "F_d^v", "F_d^w", "v", "w", "F_true",
                                  "distance", "height")}
        self.states: list[tuple[float, str]] = []
        self.events: list[tuple[float, str]] = []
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
        for key, topic in (("F_a", contract.FSR_FORCE), ("F_d", contract.DESIRED_FORCE),
                           ("F_d^v", contract.DESIRED_FORCE_V),
                           ("F_d^w", contract.DESIRED_FORCE_W),
                           ("F_true", contract.SIM_CONTACT_FORCE)):
            streams.append((LatestSample(node, WrenchStamped, topic.name, deep), wrench(key)))

        def on_slip(m) -> None:
            t = stamp(m)
            add("v", t, m.twist.linear.y * 1e3)  # mm/s, as the thesis plots it
            add("w", t, m.twist.angular.z)

        def on_truth(m) -> None:
            add("height", stamp(m), m.twist.linear.z)

        streams += [
            (LatestSample(node, TwistStamped, contract.SLIP_VELOCITY.name, deep), on_slip),
            (LatestSample(node, PointStamped, contract.SLIP_DISTANCE.name, deep),
             lambda m: add("distance", stamp(m), m.point.y)),
            (LatestSample(node, TwistStamped, contract.SIM_SLIP.name, deep), on_truth)]

        def drain() -> None:
            for sample, handler in streams:
                for m in sample.drain():
                    handler(m)

        self.drain = drain
        node.create_timer(0.05, drain)

        def on_state(m) -> None:
            with self.lock:
                self.states.append((time.time(), m.data))
                self.lock.notify_all()

        def on_object(m) -> None:
            self.object_info = json.loads(m.data)

        node.create_subscription(String, contract.GRASP_STATE.name, on_state, latched)
        node.create_subscription(String, contract.GRASP_EVENT.name,
                                 lambda m: self.events.append((time.time(), m.data)), latched)
        node.create_subscription(String, contract.SIM_OBJECT.name, on_object,
                                 for_topic(contract.SIM_OBJECT))

    def wait_state(self, names: Sequence[str], timeout: float, after: float = 0.0) -> str | None:
        """The first state in ``names`` entered after wall time ``after``, or None."""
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

    def first(self, name: str) -> float | None:
        return next((t for t, s in self.states if s == name), None)


def _value_at(series: tuple[list[float], list[float]], t: float) -> float:
    """The last sample at or before ``t`` (nan if none)."""
    ts, ys = series
    value = math.nan
    for ti, yi in zip(ts, ys, strict=False):
        if ti > t:
            break
        value = yi
    return value


def summarise(rec: _Recorder, obj_name: str, f_gt: float, t0: float) -> tuple[dict, list[str]]:
    """Key figures of the run and the printed lines."""
    t_hold = rec.first("hold")
    t_regrasp = rec.first("regrasp")
    t_end = rec.series["F_true"][0][-1] if rec.series["F_true"][0] else t0
    t_final = t_end if t_hold is None else min(t_end, t_hold + 1.0)
    f_true = _value_at(rec.series["F_true"], t_final)
    f_fsr = _value_at(rec.series["F_a"], t_final)
    f_d = _value_at(rec.series["F_d"], t_final)
    settling = (t_hold - t_regrasp) if t_hold is not None and t_regrasp is not None \
        else math.nan
    slip = math.nan
    if t_regrasp is not None:
        slip = _value_at(rec.series["distance"], t_final) - _value_at(rec.series["distance"],
                                                                         t_regrasp)
    peak = max(rec.series["F_true"][1], default=math.nan)
    height = _value_at(rec.series["height"], t_final)
    figures = {"object": obj_name, "f_gt_n": f_gt, "final_force_n": f_true,
               "final_fsr_force_n": f_fsr, "final_f_d_n": f_d,
               "pct_f_dev": 100.0 * (f_true - f_gt) / f_gt, "settling_s": settling,
               "slip_distance_m": slip, "peak_force_n": peak, "object_height_m": height,
               "final_state": rec.states[-1][1] if rec.states else "none"}
    lines = [
        f"object            {obj_name}",
        f"F_gt              {f_gt:.2f} N",
        f"final force       {f_true:.2f} N (plant), {f_fsr:.2f} N (FSR), F_d {f_d:.2f} N",
        f"%F_dev            {figures['pct_f_dev']:+.1f} %",
        f"peak force        {peak:.2f} N",
        f"settling time     {settling:.2f} s (regrasp -> hold)",
        f"slip distance     {slip * 1e3:.2f} mm (during the regrasp)",
        f"object height     {height * 1e3:.1f} mm above its base",
        "states:",
    ]
    for t, s in rec.states:
        lines.append(f"  {t - t0:7.3f} s  {s}")
    for t, e in rec.events:
        lines.append(f"  {t - t0:7.3f} s  event: {e}")
    return figures, lines


def _plot(rec: _Recorder, figures: dict, t0: float, out_png: Path, lift: str) -> str:
    keys = ("F_a", "F_d", "F_d^v", "F_d^w", "v", "w")
    series = {k: ([t - t0 for t in rec.series[k][0]], list(rec.series[k][1])) for k in keys}
    states = [(t - t0, s) for t, s in rec.states]
    title = (f"{figures['object']}: F_gt {figures['f_gt_n']:.2f} N, final "
             f"{figures['final_force_n']:.2f} N ({figures['pct_f_dev']:+.1f} %)")
    try:
        from grasp_bringup.bag.plot import plot_grasp
    except ImportError:  # pragma: no cover - the bag tools are part of this package
        return "plot skipped: grasp_bringup.bag.plot is not available"
    plot_grasp(series, states, out_png, title=title, notes=[lift])
    return f"plot: {out_png}"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--object", default="box1", choices=sorted(CATALOG),
                   help="object of the catalog (default box1)")
    p.add_argument("--out", default="out/demo", help="directory for the plot and summary")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--composed", dest="composed", action="store_true", default=True,
                      help="all nodes in one process (default)")
    mode.add_argument("--processes", dest="composed", action="store_false",
                      help="one process per node")
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor of the nodes (default events)")
    p.add_argument("--timeout", type=float, default=40.0,
                   help="seconds to wait for the grasp to finish (default 40)")
    p.add_argument("--lift-mode", choices=("arm", "remove_base"), default="arm")
    p.add_argument("--lift-speed", type=float, default=0.005, help="arm lift speed, m/s")
    p.add_argument("--record", metavar="DIR", help="record an MCAP bag (not available yet)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The ``grasp_demo`` console script."""
    args = build_parser().parse_args(argv)
    if not 0 < args.timeout <= 600:
        print(f"{PROG}: --timeout must be in (0, 600] s", file=sys.stderr)
        return 2
    from std_srvs.srv import Trigger

    from grasp_bringup.graph_runner import GraphError, start_graph

    obj = get_object(args.object)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.record:
        print(f"{PROG}: --record is not available yet; running without a bag")
    env = dict(os.environ, GRASP_EXECUTOR=args.executor)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = int(env["ROS_DOMAIN_ID"]) if env.get("ROS_DOMAIN_ID", "").isdigit() else None
    contact = max(1.5, obj.initial_force_n)
    sets = [("gripper_sim", "object", obj.name), ("gripper_sim", "lift_mode", args.lift_mode),
            ("gripper_sim", "lift_speed", repr(args.lift_speed)),
            ("grasp_controller", "roll", repr(float(obj.roll_rad))),
            ("grasp_supervisor", "contact_force_n", repr(float(contact)))]
    mode = "composed" if args.composed else "one process per node"
    print(f"{PROG}: {obj.name} ({obj.source}); graph sim_grasp, {mode}, "
          f"{args.executor} executor")
    try:
        graph = start_graph("sim_grasp", composed=args.composed, env=env,
                            overrides={"sets": sets})
    except GraphError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    client = None
    code = 0
    try:
        client = _Client(domain)
        rec = _Recorder(client)
        if rec.wait_state(("idle",), timeout=30.0) is None or not graph.alive():
            raise RuntimeError("the graph did not come up (no grasp/state 'idle' in 30 s)")
        time.sleep(0.5)  # let the streams settle before the click
        t0 = time.time()
        resp = client.call(Trigger, "grasp/start", timeout=10.0)
        print(f"{PROG}: grasp/start -> {resp.message}")
        final = rec.wait_state(DONE_STATES, timeout=args.timeout, after=t0)
        if final is None:
            print(f"{PROG}: no hold within {args.timeout:g} s", file=sys.stderr)
            code = 1
        elif final != "hold":
            code = 1
        time.sleep(1.0)  # one second of hold in the figure
        figures, lines = summarise(rec, obj.name, obj.f_gt_n, t0)
        lift = f"lift {args.lift_mode} at {args.lift_speed * 1e3:g} mm/s"
        print("\n".join(lines))
        print(_plot(rec, figures, t0, out_dir / f"grasp_{obj.name}.png", lift))
        (out_dir / f"grasp_{obj.name}.json").write_text(json.dumps(
            {**figures, "lift": lift, "states": [(t - t0, s) for t, s in rec.states]},
            indent=2))
        t_rel = time.time()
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
        codes = graph.stop()
        print(f"{PROG}: graph stopped ({', '.join(f'{n} {c}' for n, c in codes.items())})")
    return code


if __name__ == "__main__":
    sys.exit(main())
