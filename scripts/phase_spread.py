"""How much one grasp's result depends on the phase at which its click meets the sampling.

In the live graph the click falls at any step of the FSR's 16 ms sampling and of the
supervisor's 10 ms timer. The harness is deterministic, so moving one phase at a time
(``RunConfig.fsr_phase_steps``, ``supervisor_phase_steps``) and nothing else shows how far
the final force moves with it: a lower bound on how far two live runs of the same object
(real time and lockstep, or two of either) can differ.

Prints, per object and law, the final %F_dev (against the initial pose for the thesis'
laws, the final pose for ``relax``) at every phase and its range, in percentage points.

    .venv/bin/python scripts/phase_spread.py --objects box1,box2,box3_rolled30 --laws switched,relax
"""

from __future__ import annotations

import argparse
import dataclasses

from grasp_eval.harness import FSR_PERIOD_STEPS, SUPERVISOR_PERIOD_STEPS, simulate
from grasp_eval.scenarios import ch3_config
from gripper_sim.objects import CATALOG


def final_dev(name: str, law: str, **phases: int) -> float:
    """The final %F_dev of one grasp of ``name`` with ``law`` at the given phases."""
    cfg = dataclasses.replace(ch3_config(law=law, seed=0, duration_s=12.0), **phases)
    m = simulate([CATALOG[name]], cfg).metrics[0]
    return m["pct_f_dev_final"] if law == "relax" else m["pct_f_dev"]


def main() -> None:
    """Run every phase of both clocks and print one line per object, law and clock."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="box1,box2,box3_rolled30")
    ap.add_argument("--laws", default="switched,relax")
    args = ap.parse_args()
    clocks = {
        "supervisor_phase_steps": SUPERVISOR_PERIOD_STEPS,
        "fsr_phase_steps": FSR_PERIOD_STEPS,
    }
    for law in args.laws.split(","):
        for name in args.objects.split(","):
            for clock, period in clocks.items():
                devs = [final_dev(name, law, **{clock: p}) for p in range(period)]
                print(
                    f"{law:9s} {name:14s} {clock:23s} range {max(devs) - min(devs):4.1f} pp: "
                    + " ".join(f"{d:+.1f}" for d in devs)
                )


if __name__ == "__main__":
    main()
