"""The relaxing law (or another) at every lift: the catalog and novel objects, one seed.

Prints one line per lift (arm 5, 20, 50 mm/s and the base removed at once): the median
abs %F_dev against the final pose over the 10 catalog objects (the chapter-3 eight in
brackets) and the worst of them, and the Monte Carlo summary of ``N`` novel objects.

    .venv/bin/python scripts/lift_sweep.py --seed 101 --n 1000 --law relax
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from grasp_eval.harness import simulate
from grasp_eval.scenarios import ch3_config, summarise
from gripper_sim.objects import CATALOG, CHAPTER2, CHAPTER3, random_objects
from gripper_sim.plant import LiftMode, LiftParams

LIFTS = {
    "arm 5 mm/s": LiftParams(speed_m_s=0.005),
    "arm 20 mm/s": LiftParams(speed_m_s=0.02),
    "arm 50 mm/s": LiftParams(speed_m_s=0.05),
    "base removed at once": LiftParams(mode=LiftMode.REMOVE_BASE),
}


def main() -> None:
    """Run the sweep and print its lines."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--n", type=int, default=1000, help="novel objects")
    ap.add_argument("--law", default="relax")
    args = ap.parse_args()
    catalog = [CATALOG[n] for n in (*CHAPTER3, *CHAPTER2)]
    novel = random_objects(args.n, args.seed)
    for label, lift in LIFTS.items():
        cfg = dataclasses.replace(
            ch3_config(law=args.law, seed=args.seed, duration_s=15.0), lift=lift
        )
        cat = simulate(catalog, cfg).metrics
        dev = np.array([abs(m["pct_f_dev_final"]) for m in cat])
        worst = int(np.argmax(dev))
        outcomes = sorted({m["outcome"] for m in cat})
        s = summarise(simulate(novel, dataclasses.replace(cfg, duration_s=10.0)))
        print(
            f"{label}: catalog median {np.median(dev):.2f} % (chapter 3 "
            f"{np.median(dev[: len(CHAPTER3)]):.2f} %), worst {cat[worst]['object']} "
            f"{cat[worst]['pct_f_dev_final']:+.2f} %, outcomes {outcomes} | novel: held "
            f"adaptively {s['held_adaptively_pct']:.1f} %, fallbacks {s['fallback_pct']:.1f} %,"
            f" dropped {s['dropped_pct']:.1f} %, crushed {s['crushed_pct']:.1f} %, abs %F_dev "
            f"median {s['abs_pct_f_dev_final']['median']:.2f} p95 "
            f"{s['abs_pct_f_dev_final']['p95']:.2f}, settling median "
            f"{s['settling_s']['median']:.2f} s p95 {s['settling_s']['p95']:.2f} s"
        )


if __name__ == "__main__":
    main()
