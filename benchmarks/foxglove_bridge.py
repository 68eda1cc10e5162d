"""Cost of the Foxglove bridge: its CPU, and the graph's losses with a client watching everything.

Runs the sim_grasp graph (composed by default) in real time with a box1 grasp in progress
and then held, the Foxglove bridge with it as ``grasp_graph --foxglove`` runs it (with
``--mode composed`` composed with the nodes, ``--bridge process`` as a process of its own
beside them) and one WebSocket client (``websockets``, in this process) subscribed to every
channel the bridge advertises, for ``--duration`` seconds, and prints:

* the CPU (utime + stime from /proc/<pid>/stat, % of one core) and resident memory of each
  process, as ``benchmarks/graph_latency.py`` measures them (its helpers), and the CPU of
  the composed process's threads by name (the executor's ``python``, Fast DDS's, the
  Foxglove SDK's ``tokio-runtime-w``). Composed, the bridge's cost is the composed
  process's CPU against a run ``--without-bridge`` (the script does not subtract: run both);
* the graph's loss as graph_latency.py computes it: the share of the simulator's 1 kHz steps
  whose mouse sample did not become a gripper/command, from the controller's ``commands``
  counter over the diagnostics header stamps; the mouse and slip/velocity rates; the
  controller's p99 latency per 0.5 s window (median and worst);
* what reached the client: messages per second, in total and on the busiest channels.

Targets (the issue's): the bridge <= 15 % of a core, and the graph's own targets (those of
graph_latency.py) still met. ``--layout-only`` subscribes the client only to the topics the
project's Foxglove layout reads (what the app subscribes to with that layout open);
``--without-bridge`` measures the same graph without the bridge and the client;
``--nice N`` runs a bridge process at another niceness than grasp_graph's; ``--json PATH``
writes the figures.

Usage: ``python benchmarks/foxglove_bridge.py [--duration 30] [--mode composed|processes]
[--bridge composed|process] [--layout-only] [--without-bridge] [--nice N] [--flush-rate-hz HZ]
[--json PATH]``.
Uses ROS_DOMAIN_ID (default 115), localhost only, a free TCP port.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import struct
import sys
import threading
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import websockets
from diagnostic_msgs.msg import DiagnosticArray
from graph_latency import SIM_RATE_HZ, TICK, cpu_seconds, rss_mb  # puts tests/ on the path
from rosgraph import RosClient, ros_env, wait_for
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.foxglove_bridge import SUBPROTOCOL, layout_path
from grasp_bringup.graph_runner import (
    COMPOSED,
    FOXGLOVE,
    FOXGLOVE_NICE,
    Graph,
    foxglove_process,
    start_graph,
    with_foxglove,
)
from grasp_bringup.processes import process_group_members


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def layout_paths() -> list[str]:
    """The message paths and topics the panels of the project's layout read."""
    layout = json.loads(layout_path().read_text())
    paths = []
    for cfg in layout["configById"].values():
        paths += [p["value"] for p in cfg.get("paths", [])]
        paths += [cfg[k] for k in ("topicPath", "topicToRender") if k in cfg]
    return paths


def reads(topic: str, paths: list[str]) -> bool:
    """Whether one of the message ``paths`` reads ``topic``."""
    return any(p == topic or p.startswith(topic + ".") for p in paths)


class WatchingClient:
    """A Foxglove client on its own thread that subscribes to channels and counts.

    Every channel, or with ``paths`` only those that one of these message paths reads.
    """

    def __init__(self, port: int, paths: list[str] | None = None, nice: int = 0) -> None:
        self.port = port
        self.paths = paths
        self.nice = nice
        self.counts: Counter[str] = Counter()
        self.channels: dict[int, str] = {}
        self.connected = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()

    async def _run(self) -> None:
        if self.nice:  # this thread only (Linux niceness is per thread)
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.nice)
        async with websockets.connect(
            f"ws://127.0.0.1:{self.port}",
            subprotocols=[SUBPROTOCOL],
            max_size=None,
            close_timeout=1,
        ) as ws:
            self.connected.set()
            topic_of: dict[int, str] = {}
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        new = {
                            c["id"]: c["topic"]
                            for c in msg["channels"]
                            if self.paths is None or reads(c["topic"], self.paths)
                        }
                        self.channels.update(new)
                        topic_of.update(new)  # subscription id = channel id
                        await ws.send(
                            json.dumps(
                                {
                                    "op": "subscribe",
                                    "subscriptions": [{"id": cid, "channelId": cid} for cid in new],
                                }
                            )
                        )
                elif frame[0] == 1:
                    self.counts[topic_of[struct.unpack_from("<I", frame, 1)[0]]] += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds of each thread of ``pid`` by thread name (threads of one name summed)."""
    out: dict[str, float] = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return out
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                text = f.read()
        except FileNotFoundError:
            continue
        name = text[text.index("(") + 1 : text.rindex(")")]
        fields = text.rsplit(")", 1)[1].split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / TICK
    return out


def counter_rate(reports: list[tuple[int, dict]], key: str) -> float:
    """The rate of a diagnostics counter between a node's first and last report, 1/s."""
    (ta, a), (tb, b) = reports[0], reports[-1]
    return (int(b[key]) - int(a[key])) / ((tb - ta) * 1e-9)


def run(
    composed: bool,
    duration: float,
    domain: int,
    bridge: bool,
    nice: int = FOXGLOVE_NICE,
    layout_only: bool = False,
    bridge_composed: bool = True,
    client_nice: int = 0,
    flush_rate_hz: float | None = None,
) -> dict:
    load_before = os.getloadavg()[0]
    port = free_port()
    bridge_composed = bridge and composed and bridge_composed
    description = Graph.load("sim_grasp").with_overrides(sets=[("gripper_sim", "object", "box1")])
    if bridge_composed:
        description = with_foxglove(description, port=port)
        if flush_rate_hz is not None:
            description = description.with_overrides(
                sets=[(FOXGLOVE, "flush_rate_hz", repr(float(flush_rate_hz)))]
            )
    extra = [foxglove_process(port=port, nice=nice)] if bridge and not bridge_composed else []
    graph = start_graph(description, composed=composed, env=ros_env(domain), extra_processes=extra)
    bridge_output = COMPOSED if bridge_composed else FOXGLOVE
    diag: dict[str, list[tuple[int, dict]]] = {}
    lock = threading.Lock()

    def on_diag(arr: DiagnosticArray) -> None:
        stamp = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
        with lock:
            for s in arr.status:
                diag.setdefault(s.name.rsplit("/", 1)[-1], []).append(
                    (stamp, {k.key: k.value for k in s.values})
                )

    watcher = None
    try:
        if bridge:
            line = graph.output_lines[bridge_output].wait_for("Foxglove WebSocket server on", 30)
            assert line is not None, graph.output(bridge_output)[-20:]
            watcher = WatchingClient(port, layout_paths() if layout_only else None, client_nice)
            assert watcher.connected.wait(10), "the client could not connect"
        with RosClient(domain, name="bench_foxglove") as client:
            client.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
            assert wait_for(lambda: "grasp_supervisor" in diag and "slip_filter" in diag, 60)
            time.sleep(1.0)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            time.sleep(1.0)  # past the first diagnostics window of the grasp
            with lock:
                diag.clear()
            procs = {n: process_group_members(pid) or [pid] for n, pid in graph.pids.items()}
            c0 = {n: sum(cpu_seconds(p) for p in ps) for n, ps in procs.items()}
            # by thread: the composed process, or the bridge's own process
            by_thread = graph.pids.get(COMPOSED if composed else FOXGLOVE)
            threads0 = thread_cpu(by_thread) if by_thread else {}
            self0 = os.times()
            seen0 = Counter(watcher.counts) if watcher else Counter()
            t0 = time.monotonic()
            time.sleep(duration)
            elapsed = time.monotonic() - t0
            c1 = {n: sum(cpu_seconds(p) for p in ps) for n, ps in procs.items()}
            threads1 = thread_cpu(by_thread) if by_thread else {}
            self1 = os.times()
            seen = (Counter(watcher.counts) if watcher else Counter()) - seen0
            rss = {n: sum(rss_mb(p) for p in ps) for n, ps in procs.items()}
            with lock:
                got = {k: list(v) for k, v in diag.items()}
            channels = len(watcher.channels) if watcher else 0
            forwarded = got[FOXGLOVE][-1][1]["forwarded"] if FOXGLOVE in got else None
            in_process = got[FOXGLOVE][-1][1].get("in_process") if FOXGLOVE in got else None
    finally:
        if watcher is not None:
            watcher.stop()
        graph.stop()
    cmd_rate = counter_rate(got["grasp_controller"], "commands")
    cpu = {n: 100.0 * (c1[n] - c0[n]) / elapsed for n in c1}
    client_cpu = 100.0 * ((self1.user - self0.user) + (self1.system - self0.system)) / elapsed
    p99s = [float(w["latency_p99_ms"]) for _, w in got["grasp_controller"][1:]]
    p50s = [float(w["latency_p50_ms"]) for _, w in got["grasp_controller"][1:]]
    threads = {n: 100.0 * (t - threads0.get(n, 0.0)) / elapsed for n, t in threads1.items()}
    return {
        "mode": "composed" if composed else "processes",
        "bridge": bridge,
        "bridge_composed": bridge_composed,
        "threads_cpu_pct": threads,
        "load_before": load_before,
        "client_nice": client_nice,
        "elapsed": elapsed,
        "cpu_pct": cpu,
        "rss_mb": rss,
        "mouse_rate_hz": counter_rate(got["slip_sensor"], "samples"),
        "slip_rate_hz": counter_rate(got["slip_filter"], "pairs"),
        "command_rate_hz": cmd_rate,
        "loss_pct": max(0.0, 100.0 * (1.0 - cmd_rate / SIM_RATE_HZ)),
        "p50_ms": statistics.median(p50s),  # the median of the windows' p50 (graph_latency's)
        "p99_worst_ms": max(p99s),
        "p99_median_ms": statistics.median(p99s),
        "window_p99_ms": p99s,
        "sim_step_lag_p99_median_ms": statistics.median(
            float(w["step_lag_p99_ms"]) for _, w in got["gripper_sim"][1:]
        ),
        "client_rate": sum(seen.values()) / elapsed,
        "client_cpu_pct": client_cpu,
        "channels": channels,
        "busiest": seen.most_common(4),
        "forwarded": forwarded,
        "in_process": in_process,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--mode", choices=("composed", "processes"), default="composed")
    ap.add_argument(
        "--without-bridge",
        action="store_true",
        help="the same measurement without the bridge and the client",
    )
    ap.add_argument(
        "--layout-only",
        action="store_true",
        help="subscribe only to the topics the layout grasp.json reads",
    )
    ap.add_argument(
        "--bridge",
        choices=("composed", "process"),
        default="composed",
        help="with --mode composed: the bridge composed with the nodes (default, "
        "as grasp_graph --composed --foxglove) or a process of its own",
    )
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument(
        "--flush-rate-hz",
        type=float,
        default=None,
        help="the composed bridge's flush_rate_hz (default: the bridge's default)",
    )
    ap.add_argument(
        "--client-nice",
        type=int,
        default=0,
        metavar="N",
        help="niceness of the client's thread (default 0; 19: a viewer that "
        "yields the CPU to the graph, as one on another machine would)",
    )
    ap.add_argument(
        "--nice",
        type=int,
        default=FOXGLOVE_NICE,
        help=f"niceness of the bridge process (default {FOXGLOVE_NICE}, as "
        "grasp_graph --foxglove runs it)",
    )
    args = ap.parse_args()
    domain = int(os.environ.get("ROS_DOMAIN_ID", "115"))
    r = run(
        args.mode == "composed",
        args.duration,
        domain,
        bridge=not args.without_bridge,
        nice=args.nice,
        layout_only=args.layout_only,
        bridge_composed=args.bridge == "composed",
        client_nice=args.client_nice,
        flush_rate_hz=args.flush_rate_hz,
    )
    if not r["bridge"]:
        bridge = "without the Foxglove bridge"
    elif r["bridge_composed"]:
        bridge = "with the Foxglove bridge composed with the nodes"
    else:
        bridge = f"with the Foxglove bridge in its own process (nice {args.nice})"
    print(
        f"== {r['mode']}, {bridge}, {r['elapsed']:.1f} s (load average before: "
        f"{r['load_before']:.2f})"
    )
    print(
        f"rates: mouse {r['mouse_rate_hz']:.1f} Hz, slip/velocity {r['slip_rate_hz']:.1f} Hz, "
        f"commands {r['command_rate_hz']:.1f} Hz; loss {r['loss_pct']:.3f} % of the "
        f"{SIM_RATE_HZ:g} Hz steps"
    )
    print(
        f"controller latency p50 {r['p50_ms']:.2f} ms; p99 per 0.5 s window: median "
        f"{r['p99_median_ms']:.2f} ms, worst "
        f"{r['p99_worst_ms']:.2f} ms; the simulator's step lag p99 per window: median "
        f"{r['sim_step_lag_p99_median_ms']:.2f} ms"
    )
    for name in r["cpu_pct"]:
        print(f"  {name:18s} CPU {r['cpu_pct'][name]:6.1f} %  RSS {r['rss_mb'][name]:7.1f} MB")
    graph_cpu = sum(v for n, v in r["cpu_pct"].items() if n != FOXGLOVE)
    print(f"  {'graph total':18s} CPU {graph_cpu:6.1f} %")
    if r["threads_cpu_pct"]:
        print(
            f"  {'composed' if r['mode'] == 'composed' else 'bridge'} process by thread: "
            + ", ".join(
                f"{n} {v:.1f} %"
                for n, v in sorted(r["threads_cpu_pct"].items(), key=lambda kv: -kv[1])
                if v >= 0.05
            )
        )
    if r["bridge"]:
        if r["bridge_composed"]:
            print(
                "bridge: composed (its CPU is the composed process's against a run "
                f"--without-bridge); {r['forwarded']} messages forwarded, "
                f"{r['in_process']} topics taken in-process (its diagnostics)"
            )
        else:
            print(
                f"bridge: CPU {r['cpu_pct'][FOXGLOVE]:.1f} % of a core (target <= 15 %); "
                f"{r['forwarded']} messages forwarded (its diagnostics)"
            )
        print(
            f"client: {r['channels']} channels subscribed, {r['client_rate']:.0f} messages/s "
            f"received, CPU of this process (the client) {r['client_cpu_pct']:.1f} %; busiest: "
            + ", ".join(f"{t} {n / r['elapsed']:.0f}/s" for t, n in r["busiest"])
        )
    if args.json:
        args.json.write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
