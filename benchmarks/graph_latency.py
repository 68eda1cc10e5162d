"""Latency, losses, CPU and memory of the live sim_grasp graph at its real rates.

Runs the graph (composed in one process, then one process per node) with a box1 grasp in
progress and then held, for ``--duration`` seconds each, and prints:

* end-to-end latency from a mouse sample's stamp to the gripper/command computed from it,
  measured inside the controller (its /diagnostics latency_p50/p99/max_ms, per 0.5 s
  window; the worst window's p99 and max are reported);
* lost samples: mouse samples published by slip_sensor vs slip/velocity pairs of the
  filter vs commands of the controller (their diagnostics counters);
* CPU (utime + stime from /proc/<pid>/stat) and resident memory (VmRSS) per process and
  in total. Targets: p99 < 2 ms, < 0.1 % lost, < 100 % CPU, < 1 GB.

Usage: ``python benchmarks/graph_latency.py [--duration 30] [--executor events|single]
[--mode composed|processes|both]``. Uses ROS_DOMAIN_ID (default 77), localhost only.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from diagnostic_msgs.msg import DiagnosticArray
from rosgraph import RosClient, ros_env, wait_for
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_bringup.processes import process_group_members

TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0


def group_pids(pids: dict[str, int]) -> dict[str, list[int]]:
    return {name: process_group_members(pid) or [pid] for name, pid in pids.items()}


def run(composed: bool, executor: str, duration: float, domain: int) -> dict:
    env = ros_env(domain, {"GRASP_EXECUTOR": executor})
    graph = start_graph("sim_grasp", composed=composed, env=env,
                        overrides={"sets": [("gripper_sim", "object", "box1")]})
    diag: dict[str, list[dict]] = {}
    lock = threading.Lock()

    def on_diag(arr: DiagnosticArray) -> None:
        with lock:
            for s in arr.status:
                diag.setdefault(s.name.rsplit("/", 1)[-1], []).append(
                    {k.key: k.value for k in s.values})

    try:
        with RosClient(domain, name="bench") as client:
            client.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
            assert wait_for(lambda: "grasp_supervisor" in diag and "slip_filter" in diag, 60)
            time.sleep(1.0)
            start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            with lock:
                first = {k: dict(v[-1]) for k, v in diag.items()}
                diag.clear()
            procs = group_pids(graph.pids)
            c0 = {n: sum(cpu_seconds(p) for p in ps) for n, ps in procs.items()}
            t0 = time.monotonic()
            time.sleep(duration)
            c1 = {n: sum(cpu_seconds(p) for p in ps) for n, ps in procs.items()}
            elapsed = time.monotonic() - t0
            rss = {n: sum(rss_mb(p) for p in ps) for n, ps in procs.items()}
            with lock:
                last = {k: dict(v[-1]) for k, v in diag.items()}
                windows = list(diag.get("grasp_controller", []))
    finally:
        graph.stop()

    def delta(node: str, key: str) -> int:
        return int(last[node][key]) - int(first[node][key])

    mice = delta("slip_sensor", "samples")
    pairs = delta("slip_filter", "pairs")
    cmds = delta("grasp_controller", "commands")
    p99s = sorted(float(w["latency_p99_ms"]) for w in windows)
    p99 = p99s[-1]
    p99_median = p99s[len(p99s) // 2]
    over = sum(x > 2.0 for x in p99s)
    worst = max(float(w["latency_max_ms"]) for w in windows)
    p50 = sorted(float(w["latency_p50_ms"]) for w in windows)[len(windows) // 2]
    cpu = {n: 100.0 * (c1[n] - c0[n]) / elapsed for n in c1}
    return {"mode": "composed" if composed else "processes", "executor": executor,
            "sim_steps_expected": round(elapsed * 1000), "mouse_samples": mice,
            "slip_pairs": pairs, "commands": cmds,
            "lost_pct": 100.0 * max(0, mice - cmds) / max(mice, 1),
            "latency_ms": (p50, p99, worst), "cpu_pct": cpu, "rss_mb": rss,
            "p99_windows": (p99_median, over, len(p99s))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--mode", choices=("composed", "processes", "both"), default="both")
    args = ap.parse_args()
    domain = int(os.environ.get("ROS_DOMAIN_ID", "77"))
    modes = {"composed": [True], "processes": [False], "both": [True, False]}[args.mode]
    for composed in modes:
        r = run(composed, args.executor, args.duration, domain)
        p50, p99, worst = r["latency_ms"]
        print(f"== {r['mode']}, {r['executor']} executor, {args.duration:g} s")
        print(f"latency mouse stamp -> gripper/command: p50 {p50:.2f} ms, p99 {p99:.2f} ms "
              f"(worst 0.5 s window), max {worst:.2f} ms")
        med, over, n = r["p99_windows"]
        print(f"p99 per 0.5 s window: median {med:.2f} ms; {over} of {n} windows above 2 ms")
        print(f"samples: {r['sim_steps_expected']} sim steps due, {r['mouse_samples']} mouse, "
              f"{r['slip_pairs']} slip/velocity, {r['commands']} commands; lost "
              f"{r['lost_pct']:.3f} %")
        for name in r["cpu_pct"]:
            print(f"  {name:18s} CPU {r['cpu_pct'][name]:6.1f} %  RSS {r['rss_mb'][name]:7.1f} MB")
        print(f"  {'total':18s} CPU {sum(r['cpu_pct'].values()):6.1f} %  RSS "
              f"{sum(r['rss_mb'].values()):7.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
