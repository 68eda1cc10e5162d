"""Speed and memory of the evaluation harness (prints its figures; not a test).

* one detailed object (realistic sensors, every signal recorded): simulated seconds per
  wall second, the median of ``--repeat`` runs (the first one included) with the slowest
  and the fastest;
* ``--monte-carlo 1000`` with 10 s of simulated time per object at the 1 kHz step, one
  controller (the switched law) vectorised over the objects: wall time;
* the peak resident memory of this process after the Monte Carlo run.

Targets on a 2-core machine: one object >= 100x real time; 1000 objects x 10 s < 30 s;
peak memory < 2 GB.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from dataclasses import replace

from grasp_eval.harness import simulate
from grasp_eval.scenarios import ch3_config
from gripper_sim.objects import CATALOG, random_objects


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--objects", type=int, default=1000)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--repeat", type=int, default=7, help="runs of the detailed object")
    args = p.parse_args()

    cfg = replace(ch3_config(duration_s=args.duration), stop_when_settled=False)
    walls = []
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        simulate([CATALOG["box3"]], cfg, record=[0])
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    print(
        f"one detailed object: {args.duration:g} s simulated in {wall:.3f} s wall (median of "
        f"{len(walls)}) = {args.duration / wall:.1f}x real time (slowest "
        f"{args.duration / max(walls):.1f}x, fastest {args.duration / min(walls):.1f}x; "
        f"target >= 100x)"
    )

    objects = random_objects(args.objects, seed=0)
    t0 = time.perf_counter()
    res = simulate(objects, cfg)
    wall = time.perf_counter() - t0
    held = sum(m["outcome"] == "held_adaptively" for m in res.metrics)
    print(
        f"monte carlo: {args.objects} objects x {args.duration:g} s at 1 kHz in {wall:.1f} s "
        f"wall (target < 30 s); {args.objects * args.duration / wall:.0f} object-seconds per "
        f"second; {held}/{args.objects} held adaptively"
    )
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory: {peak_mb:.0f} MB (target < 2048 MB)")


if __name__ == "__main__":
    main()
