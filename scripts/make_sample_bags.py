#!/usr/bin/env python3
"""Regenerate the sample bags in ``bags/``: one simulated one-click grasp per experiment.

For every chapter-3 experiment (tables 3.1-3.3) and both chapter-2 bottles (table 2.5) it
runs ``grasp_demo --lockstep --object NAME --record bags/NAME --record-zstd --no-release --hold 1``:
the composed ``sim_grasp`` graph with the experiment's settings (roll, contact force, law:
switched (3.27) for chapter 3, nested (2.22) with a 0.5 N contact for chapter 2), one
``grasp/start``, and the graph stopped about 1 s after ``hold``. Every topic is recorded
(``--all``: the contract topics and the sim's internal ones), zstd-compressed.

Then it writes ``bags/README.md`` from the bags themselves (duration, size, final force
against F_gt, law and lift as the bags' ``sim/object`` and ``/diagnostics`` record them).

Usage::

    .venv/bin/python scripts/make_sample_bags.py                    # all ten
    .venv/bin/python scripts/make_sample_bags.py --only box2 box3   # some; README of all
    .venv/bin/python scripts/make_sample_bags.py --readme-only      # just the README

Set ``ROS_DOMAIN_ID`` to keep the runs apart from other graphs on the machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from grasp_bag.reader import BagError, open_bag
from gripper_sim.objects import CATALOG, get_object

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = (
    "box1",
    "sand_bottle_284",
    "box2",
    "box3",
    "sand_bottle_113",
    "water_bottle_113",
    "water_bottle_cyl",
    "box3_rolled30",  # chapter 3
    "half_bottle",
    "full_bottle",  # chapter 2
)
HOLD_S = 1.0
SIZE_BUDGET_BYTES = 20 * 2**20
ATTEMPTS = 2


def record(name: str, out: Path, timeout_s: float = 120.0) -> int:
    """Run the demo for ``name`` into the bag ``out/name``; its exit code (0: hold reached)."""
    with tempfile.TemporaryDirectory(prefix="grasp_sample_") as tmp:
        cmd = [
            sys.executable,
            "-m",
            "grasp_bringup.demo",
            "--object",
            name,
            "--out",
            tmp,
            "--record",
            str(out / name),
            "--record-zstd",
            "--no-release",
            "--hold",
            str(HOLD_S),
            "--lockstep",
        ]
        env = dict(os.environ)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        try:
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            print(f"  {name}: no result within {timeout_s:g} s", file=sys.stderr)
            return 1
        for line in done.stdout.splitlines():
            if line.startswith(("%F_dev", "final force", "grasp_demo: bag", "grasp_demo: rec")):
                print(f"  {line}")
        if done.returncode != 0:
            print(done.stdout[-2000:] + done.stderr[-2000:], file=sys.stderr)
        return done.returncode


def _value_at(ts: list[float], ys: list[float], t: float) -> float:
    value = math.nan
    for ti, yi in zip(ts, ys, strict=True):
        if ti > t:
            break
        value = yi
    return value


def summarise_bag(path: Path) -> dict[str, Any]:
    """Key figures of one sample bag, read from the bag only."""
    reader = open_bag(path)
    topics = reader.topics()
    obj: dict[str, Any] = {}
    law = "?"
    states: list[tuple[float, str]] = []
    force: tuple[list[float], list[float]] = ([], [])
    fsr: tuple[list[float], list[float]] = ([], [])
    peak_v = peak_w = 0.0
    wanted = [
        t
        for t in (
            "/sim/object",
            "/diagnostics",
            "/grasp/state",
            "/sim/contact_force",
            "/fsr/force",
            "/slip/velocity",
        )
        if t in topics
    ]
    for topic, stamp, msg in reader.messages(wanted):
        t = stamp * 1e-9
        if topic == "/sim/object":
            obj = json.loads(msg.data)
        elif topic == "/diagnostics":
            for status in msg.status:
                if status.name.endswith("grasp_controller"):
                    law = next((kv.value for kv in status.values if kv.key == "law"), law)
        elif topic == "/grasp/state":
            if not states or states[-1][1] != msg.data:
                states.append((t, msg.data))
        elif topic == "/sim/contact_force":
            force[0].append(t)
            force[1].append(msg.wrench.force.z)
        elif topic == "/fsr/force":
            fsr[0].append(t)
            fsr[1].append(msg.wrench.force.z)
        elif topic == "/slip/velocity":
            peak_v = max(peak_v, abs(msg.twist.linear.y))
            peak_w = max(peak_w, abs(msg.twist.angular.z))
    t_hold = next((t for t, s in states if s == "hold"), None)
    t_final = reader.end_ns * 1e-9 if t_hold is None else min(reader.end_ns * 1e-9, t_hold + HOLD_S)
    f_gt = float(obj.get("f_gt_n", math.nan))
    final = _value_at(*force, t_final)
    size = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    return {
        "name": path.name,
        "object": obj,
        "law": law,
        "duration_s": reader.duration_s,
        "size_bytes": size,
        "messages": reader.count(),
        "topics": len(topics),
        "f_gt_n": f_gt,
        "final_force_n": final,
        "final_fsr_n": _value_at(*fsr, t_final),
        "pct_f_dev": 100.0 * (final - f_gt) / f_gt,
        "peak_v_mm_s": peak_v * 1e3,
        "peak_w_rad_s": peak_w,
        "states": [s for _, s in states],
        "hold_after_s": None if t_hold is None else reader.end_ns * 1e-9 - t_hold,
        "compression": reader.compression,
    }


def _shows(name: str, law: str) -> str:
    obj = get_object(name)
    if obj.source.startswith("table 2."):
        return f"chapter-2 {law} law (2.22), 0.5 N contact; translational slip"
    if abs(obj.roll_rad) > 0:
        return (
            f"gripper rolled {math.degrees(obj.roll_rad):.0f} deg (g cos(phi) in (3.27)); "
            f"{obj.motion} slip"
        )
    return f"{obj.motion} slip, {law} law (3.27)"


def _size(n: int) -> str:
    return f"{n / 2**20:.2f} MiB" if n >= 2**20 else f"{n / 2**10:.0f} KiB"


def write_readme(out: Path, rows: list[dict[str, Any]]) -> str:
    """``out/README.md`` listing every bag of ``rows``; returns the text."""
    total = sum(r["size_bytes"] for r in rows)
    lift = next((r["object"] for r in rows if r["object"]), {})
    lines = [
        "# Sample bags",
        "",
        "One simulated one-click grasp per thesis experiment, recorded from the composed "
        "`sim_grasp` graph: the chapter-3 objects (tables 3.1-3.3, switched law (3.27), "
        "contact force = the figure caption's initial grasp force, at least 1.5 N) and the "
        "chapter-2 bottles (table 2.5, nested law (2.22), 0.5 N contact). Each bag starts "
        "with the graph, holds one `grasp/start`, and ends about 1 s after `hold` (the "
        "fingers are not released). Every topic is recorded (`grasp_bag record --all`: the "
        "contract topics of docs/interface.md, the sim ground truth and the "
        "sim's internal `sim/gripper/*` topics); chunks are zstd-compressed. The lift is "
        f"`{lift.get('lift_mode', '?')}` at {lift.get('lift_speed_m_s', math.nan) * 1e3:g} "
        "mm/s.",
        "",
        "Regenerate them all (about 10 s each) with",
        "",
        "    .venv/bin/python scripts/make_sample_bags.py            # or --only box2 box3",
        "",
        "Use them with `grasp_bag info bags/box1`, `grasp_bag plot bags/box1 -o box1.png`, "
        "`grasp_bag play bags/box1 --topics /fsr/force /slip_sensor/sensor1/position "
        "/slip_sensor/sensor2/position` (replay into the filter and controller), or any "
        "MCAP reader (Foxglove, `mcap`, `ros2 bag` with the MCAP plugin).",
        "",
        "Final force: the plant's true grip force (`sim/contact_force`) 1 s after `hold` "
        "(FSR reading in brackets); F_gt is the object's true minimal force, the thesis' "
        "published value. Peaks of the filtered slip velocities over the whole bag.",
        "",
        "| bag | experiment | shows | duration | size | final force (FSR) | F_gt | %F_dev "
        "| peak v, w | states |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        obj = r["object"]
        lines.append(
            f"| `{r['name']}` | {obj.get('source', '?')} | {_shows(r['name'], r['law'])} "
            f"| {r['duration_s']:.1f} s | {_size(r['size_bytes'])} "
            f"| {r['final_force_n']:.2f} N ({r['final_fsr_n']:.2f} N) | {r['f_gt_n']:.2f} N "
            f"| {r['pct_f_dev']:+.1f} % "
            f"| {r['peak_v_mm_s']:.1f} mm/s, {r['peak_w_rad_s']:.2f} rad/s "
            f"| {' > '.join(r['states'])} |"
        )
    lines += ["", f"Total: {_size(total)} in {len(rows)} bags.", ""]
    text = "\n".join(lines)
    (out / "README.md").write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--only", nargs="+", metavar="NAME", choices=EXPERIMENTS, help="regenerate only these bags"
    )
    parser.add_argument("--out", type=Path, default=REPO / "bags", help="bag folder")
    parser.add_argument(
        "--readme-only",
        action="store_true",
        help="do not record; rewrite the README from the bags present",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    failed = []
    if not args.readme_only:
        for name in args.only or EXPERIMENTS:
            for attempt in range(1, ATTEMPTS + 1):
                print(f"{name}: recording (attempt {attempt})", flush=True)
                if record(name, args.out) == 0:
                    break
            else:
                failed.append(name)
    rows = []
    for name in EXPERIMENTS:
        if (args.out / name).is_dir():
            try:
                rows.append(summarise_bag(args.out / name))
            except BagError as exc:
                print(f"{name}: {exc}", file=sys.stderr)
                failed.append(name)
    print(write_readme(args.out, rows))
    total = sum(r["size_bytes"] for r in rows)
    if total > SIZE_BUDGET_BYTES:
        print(
            f"the bags take {_size(total)}, more than {_size(SIZE_BUDGET_BYTES)}", file=sys.stderr
        )
        return 1
    if failed:
        print(f"no hold reached for: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    assert set(EXPERIMENTS) <= set(CATALOG)
    sys.exit(main())
