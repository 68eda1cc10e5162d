"""Latency, losses, CPU and memory of the live sim_grasp graph in real time.

Runs the graph with a box1 grasp in progress and then held, for ``--duration`` seconds
per deployment, and prints (and with ``--json PATH`` writes) per mode:

* ``composed``: all seven nodes in one process;
* ``split``: two composed processes, the plant side (gripper_sim, gripper_driver,
  fsr_driver) and the slip-sensing and control side (the other four), as the contract
  tests run it;
* ``processes``: one process per node, as when the executables are run by hand.

Figures, under stable JSON keys ``{"<mode>": {...}}``:

* ``loss_pct``: the share of the simulator's 1 kHz steps whose mouse sample did not
  become a gripper/command, from the controller's ``commands`` counter against the
  simulator's step clock over the same node-clock interval (diagnostics header stamps);
* ``p50_ms``, ``p99_window_median_ms``, ``p99_worst_ms``, ``max_ms``: latency from the
  mouse sample's stamp to the publication of the command computed from it, measured in
  the controller per 0.5 s diagnostics window (median of the windows' p50; median and
  worst of their p99; the largest single value);
* ``cpu_pct`` (utime + stime of every process of the graph, % of one core) and ``rss_mb``;
* ``windows`` and ``windows_p99_over_2ms``.

``--busy`` runs a busy-loop process (``python3 -c "while True: pass"``) beside the graph,
as a busier machine would. Targets (docs/measured.md): composed loss <= 0.1 %, p50 <= 0.3 ms, window
p99 median <= 1 ms, worst <= 2 ms, CPU <= 50 %; split loss <= 0.5 %, window p99 <= 2 ms,
CPU <= 100 %; processes loss < 1 %, window p99 <= 5 ms, CPU <= 150 %; composed with the
busy loop loss <= 0.1 %, window p99 <= 3 ms.

``--platform`` adds the floor under the latency tail: how late this machine wakes a bare
1 kHz loop that does nothing else (key ``platform``).

``--probe`` runs that bare loop beside the graph, one process pinned to each CPU
(SCHED_FIFO where allowed, about 2 % of a core each), and tells each controller window
whether a CPU woke its probe 2 ms or more late in it (the target's bound): ``windows_stalled``,
``windows_p99_over_2ms_stalled`` (the windows over 2 ms that had such a stall) and
``p99_worst_unstalled_ms`` (the worst window p99 of the others). A window's p99 can only
be blamed on the machine when the machine stalled in it.

Usage: ``python benchmarks/graph_latency.py [--duration 30] [--mode composed|split|processes|all]
[--busy] [--platform] [--probe] [--json PATH]``. Uses ROS_DOMAIN_ID (default 77), localhost only.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from diagnostic_msgs.msg import DiagnosticArray
from rosgraph import RosClient, ros_env, wait_for
from std_srvs.srv import Trigger

from grasp_bringup.demo import start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_bringup.processes import process_group_members

TICK = os.sysconf("SC_CLK_TCK")
MODES = ("composed", "split", "processes")
SPLIT = (
    ("gripper_sim", "gripper_driver", "fsr_driver"),
    ("slip_sensor", "slip_filter", "grasp_controller", "grasp_supervisor"),
)
SIM_RATE_HZ = 1000.0


def cpu_seconds(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / TICK


def rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except FileNotFoundError:
        pass
    return 0.0


def start(mode: str, env: dict):
    sets = [("gripper_sim", "object", "box1")]
    if mode == "split":
        return [
            start_graph(
                "sim_grasp", composed=True, env=env, overrides={"sets": sets, "only": list(group)}
            )
            for group in SPLIT
        ]
    return [
        start_graph("sim_grasp", composed=mode == "composed", env=env, overrides={"sets": sets})
    ]


def run(mode: str, duration: float, domain: int, probe: bool = False) -> dict:
    env = ros_env(domain, {})
    graphs = start(mode, env)
    tmp = Path(tempfile.mkdtemp(prefix="graph_latency_")) if probe else None
    probes: list[tuple[subprocess.Popen, Path]] = []
    diag: dict[str, list[tuple[int, dict]]] = {}
    lock = threading.Lock()

    def on_diag(arr: DiagnosticArray) -> None:
        stamp = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
        with lock:
            for s in arr.status:
                diag.setdefault(s.name.rsplit("/", 1)[-1], []).append(
                    (stamp, {k.key: k.value for k in s.values})
                )

    try:
        with RosClient(domain, name="bench") as client:
            client.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
            assert wait_for(lambda: "grasp_supervisor" in diag and "slip_filter" in diag, 60)
            time.sleep(1.0)
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            # the probes run from before the first window to after the last
            probes = start_probes(duration + 3.0, tmp) if probe else []
            time.sleep(1.0)  # past the first diagnostics window of the grasp
            with lock:
                diag.clear()
            pids = [
                p
                for g in graphs
                for pid in g.pids.values()
                for p in (process_group_members(pid) or [pid])
            ]
            c0 = sum(cpu_seconds(p) for p in pids)
            t0 = time.monotonic()
            time.sleep(duration)
            c1 = sum(cpu_seconds(p) for p in pids)
            elapsed = time.monotonic() - t0
            rss = sum(rss_mb(p) for p in pids)
            with lock:
                got = {k: list(v) for k, v in diag.items()}
        stalls = probe_stalls(probes) if probe else None
    finally:
        for g in graphs:
            g.stop()
        for proc, _ in probes:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

    def rate(node: str, key: str) -> float:
        (ta, a), (tb, b) = got[node][0], got[node][-1]
        return (int(b[key]) - int(a[key])) / ((tb - ta) * 1e-9)

    cmd_rate = rate("grasp_controller", "commands")
    sim = [w for _, w in got["gripper_sim"][1:]]
    stamped = got["grasp_controller"][1:]
    windows = [w for _, w in stamped]
    p50s = [float(w["latency_p50_ms"]) for w in windows]
    p99s = [float(w["latency_p99_ms"]) for w in windows]
    extra = {} if stalls is None else stall_figures(stamped, p99s, stalls)
    return {
        **extra,
        "loss_pct": max(0.0, 100.0 * (1.0 - cmd_rate / SIM_RATE_HZ)),
        "p50_ms": statistics.median(p50s),
        "p99_window_median_ms": statistics.median(p99s),
        "p99_worst_ms": max(p99s),
        "max_ms": max(float(w["latency_max_ms"]) for w in windows),
        "cpu_pct": 100.0 * (c1 - c0) / elapsed,
        "rss_mb": rss,
        "windows": len(windows),
        "windows_p99_over_2ms": sum(x > 2.0 for x in p99s),
        "command_rate_hz": cmd_rate,
        "sim_step_lag_p50_ms": statistics.median(float(w["step_lag_p50_ms"]) for w in sim),
        "sim_step_lag_p99_worst_ms": max(float(w["step_lag_p99_ms"]) for w in sim),
        "slip_rate_hz": rate("slip_filter", "pairs"),
        "mouse_rate_hz": rate("slip_sensor", "samples"),
        "duration_s": elapsed,
        "window_p99_ms": p99s,
        "window_states": [w.get("state", "") for w in windows],
    }


PROBE_STALL_MS = 2.0  # a probe woken this late marks its window as stalled (the target)


def _realtime_1khz() -> None:
    """Put this process in SCHED_FIFO with 1 us timer slack, where allowed."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(29, 1000, 0, 0, 0)  # PR_SET_TIMERSLACK
    with contextlib.suppress(PermissionError, OSError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))


def wake_ups(duration: float) -> Iterator[tuple[int, int]]:
    """Sleep to 1 ms deadlines for ``duration`` s; yield each deadline and how late the
    thread woke after it (monotonic ns)."""
    t0 = time.monotonic_ns()
    for k in range(1, int(duration * 1000) + 1):
        deadline = t0 + k * 1_000_000
        delay = deadline - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
        yield deadline, time.monotonic_ns() - deadline


def probe_child(cpu: int, duration: float, path: str) -> None:
    """A bare 1 kHz loop pinned to ``cpu``: writes the wall-clock ns and the lateness (ms)
    of every wake-up later than 0.5 ms to ``path`` (JSON)."""
    os.sched_setaffinity(0, {cpu})
    _realtime_1khz()
    offset = time.time_ns() - time.monotonic_ns()  # wall = monotonic + offset (diagnostics')
    late = [(t + offset, lag * 1e-6) for t, lag in wake_ups(duration) if lag > 500_000]
    Path(path).write_text(json.dumps(late))


def start_probes(duration: float, tmp: Path) -> list[tuple[subprocess.Popen, Path]]:
    """One probe process per CPU this process may run on."""
    probes = []
    for cpu in sorted(os.sched_getaffinity(0)):
        out = tmp / f"probe{cpu}.json"
        cmd = [sys.executable, __file__, "--probe-child", f"{cpu},{duration},{out}"]
        probes.append((subprocess.Popen(cmd), out))
    return probes


def probe_stalls(probes: list[tuple[subprocess.Popen, Path]]) -> list[tuple[int, float]]:
    """Wait for the probes; every wake-up of any of them PROBE_STALL_MS or more late."""
    stalls = []
    for proc, out in probes:
        proc.wait(timeout=120)
        stalls += [(int(t), lag) for t, lag in json.loads(out.read_text())]
    return [(t, lag) for t, lag in stalls if lag >= PROBE_STALL_MS]


def stall_figures(
    stamped: list[tuple[int, dict]], p99s: list[float], stalls: list[tuple[int, float]]
) -> dict:
    """Which controller windows (the 0.5 s before each diagnostics stamp) had a stall."""
    hit = [any(t - 500_000_000 < s <= t for s, _ in stalls) for t, _ in stamped]
    unstalled = [p for p, h in zip(p99s, hit, strict=True) if not h]
    return {
        "windows_stalled": sum(hit),
        "windows_p99_over_2ms_stalled": sum(p > 2.0 and h for p, h in zip(p99s, hit, strict=True)),
        "p99_worst_unstalled_ms": max(unstalled, default=float("nan")),
        "probe_stall_max_ms": max((lag for _, lag in stalls), default=0.0),
    }


def platform_floor(duration: float) -> dict:
    """How late this machine wakes a bare 1 kHz loop (SCHED_FIFO if allowed, 1 us timer
    slack, nothing else to do): the floor under the graph's latency tail."""
    _realtime_1khz()
    late = [lag * 1e-6 for _, lag in wake_ups(duration)]
    with contextlib.suppress(PermissionError, OSError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    windows = [sorted(late[i : i + 500])[int(0.99 * 500)] for i in range(0, len(late) - 499, 500)]
    ordered = sorted(late)
    n = len(ordered)
    return {
        "p50_ms": ordered[n // 2],
        "p99_ms": ordered[int(0.99 * n)],
        "p999_ms": ordered[int(0.999 * n)],
        "max_ms": ordered[-1],
        "p99_window_median_ms": statistics.median(windows),
        "p99_worst_ms": max(windows),
        "windows": len(windows),
        "windows_p99_over_2ms": sum(w > 2.0 for w in windows),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--mode", choices=(*MODES, "all"), default="all")
    ap.add_argument("--busy", action="store_true", help="run a busy-loop process beside the graph")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument(
        "--platform",
        action="store_true",
        help="also measure how late the machine wakes a bare 1 kHz loop",
    )
    ap.add_argument(
        "--probe",
        action="store_true",
        help="run a bare 1 kHz loop on each CPU beside the graph and tell the stalled windows",
    )
    ap.add_argument("--probe-child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe_child:
        cpu, duration, path = args.probe_child.split(",", 2)
        probe_child(int(cpu), float(duration), path)
        return 0
    domain = int(os.environ.get("ROS_DOMAIN_ID", "77"))
    modes = MODES if args.mode == "all" else (args.mode,)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.busy else None
    results = {}
    try:
        for mode in modes:
            r = results[mode] = run(mode, args.duration, domain, args.probe)
            print(f"== {mode}{' + busy loop' if busy else ''}, {r['duration_s']:.0f} s")
            print(
                f"latency mouse stamp -> gripper/command: p50 {r['p50_ms']:.3f} ms; p99 per "
                f"0.5 s window: median {r['p99_window_median_ms']:.3f} ms, worst "
                f"{r['p99_worst_ms']:.3f} ms ({r['windows_p99_over_2ms']} of {r['windows']} "
                f"above 2 ms); max {r['max_ms']:.2f} ms"
            )
            print(
                f"rates: mice {r['mouse_rate_hz']:.1f} Hz, slip/velocity "
                f"{r['slip_rate_hz']:.1f} Hz, gripper/command {r['command_rate_hz']:.1f} Hz; "
                f"lost {r['loss_pct']:.3f} % of the 1 kHz steps"
            )
            print(
                f"simulator step lag behind its clock: p50 {r['sim_step_lag_p50_ms']:.3f} ms, "
                f"worst window p99 {r['sim_step_lag_p99_worst_ms']:.3f} ms"
            )
            print(f"CPU {r['cpu_pct']:.1f} % of one core, RSS {r['rss_mb']:.0f} MB")
            if args.probe:
                print(
                    f"machine stalls (a bare 1 kHz loop on a CPU >= {PROBE_STALL_MS:g} ms late, "
                    f"worst {r['probe_stall_max_ms']:.1f} ms) in {r['windows_stalled']} of "
                    f"{r['windows']} windows; of the {r['windows_p99_over_2ms']} windows above "
                    f"2 ms, {r['windows_p99_over_2ms_stalled']} had one; worst p99 of the "
                    f"windows without: {r['p99_worst_unstalled_ms']:.3f} ms"
                )
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    if args.platform:
        r = results["platform"] = platform_floor(args.duration)
        print(
            f"== platform: a bare 1 kHz loop wakes late by p50 {r['p50_ms']:.3f} ms, p99 "
            f"{r['p99_ms']:.3f} ms, p99.9 {r['p999_ms']:.3f} ms, max {r['max_ms']:.2f} ms; "
            f"p99 per 0.5 s window: median {r['p99_window_median_ms']:.3f} ms, worst "
            f"{r['p99_worst_ms']:.3f} ms ({r['windows_p99_over_2ms']} of {r['windows']} "
            f"above 2 ms)"
        )
    if args.json:
        key = {m: (f"{m}_busy" if busy else m) for m in results}
        args.json.write_text(json.dumps({key[m]: r for m, r in results.items()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
