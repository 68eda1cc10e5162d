"""Cost of one controller step on the 1 kHz path (prints its figures; not a test).

One ``GraspController.step`` on floats (one object, as the controller node runs it) per law
and mode: ADAPTIVE (the regrasp) and HOLD_FORCE (the hold; for ``relax`` its search:
lowering, then catching a slip, then kept). Best of ``--repeats`` runs of ``--calls``
steps each, microseconds per step.
"""

from __future__ import annotations

import argparse
import time

from adaptive_grasp.controller import ControllerConfig, GraspController
from adaptive_grasp.laws import LawConfig, LawInput
from adaptive_grasp.supervisor import Mode

CODE = {m: i for i, m in enumerate(Mode)}
DT = 1e-3


def _controller(law: str, mode: Mode) -> GraspController:
    ctrl = GraspController(ControllerConfig(law=LawConfig(name=law)), n=None)
    ctrl.set_mode(CODE[Mode.CLOSE], 2.0)
    ctrl.set_mode(CODE[Mode.HOLD_FORCE], 2.0)
    ctrl.set_mode(CODE[Mode.ADAPTIVE], 2.0)
    if mode is Mode.HOLD_FORCE:
        ctrl.set_mode(CODE[Mode.HOLD_FORCE], 5.0)
    return ctrl


def _per_step_us(law: str, mode: Mode, calls: int, repeats: int) -> float:
    best = float("inf")
    # a slow slip with a micro-slip every 50 steps: the search lowers, catches, keeps
    inputs = [
        LawInput(force=5.0, v=(1e-2 if k % 50 == 0 else 1e-4), w=0.0, theta=0.0)
        for k in range(calls)
    ]
    for _ in range(repeats):
        ctrl = _controller(law, mode)
        t0 = time.perf_counter()
        for x in inputs:
            ctrl.step(x, DT)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--calls", type=int, default=20000)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    for law in ("switched", "relax"):
        for mode in (Mode.ADAPTIVE, Mode.HOLD_FORCE):
            us = _per_step_us(law, mode, args.calls, args.repeats)
            print(f"{law:9s} {mode.value:11s} {us:5.2f} us per step")


if __name__ == "__main__":
    main()
