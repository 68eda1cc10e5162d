"""The evaluation scenarios: thesis chapter 2, thesis chapter 3, and Monte Carlo.

Each returns plain dicts (rows and summaries) that :mod:`report` writes as Markdown,
CSV, JSON and PNG.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from adaptive_grasp.controller import ControllerConfig
from adaptive_grasp.laws import (
    BacksteppingLaw,
    LawConfig,
    Limits,
    NestedAdaptiveLaw,
    NestedGains,
)
from grasp_eval import outcomes, thesis
from grasp_eval.harness import RunConfig, RunResult, simulate, simulate_regrasp
from gripper_sim.objects import CATALOG, CH2_SIM, CHAPTER2, CHAPTER3, random_objects
from gripper_sim.plant import GripperParams, LiftParams, TransportParams

DEFAULT_LIFT_SPEED = 0.005
LIFT_SWEEP = (0.002, 0.005, 0.01, 0.02)

# Chapter-2 simulation gripper (table 2.1): kappa = 15 N/cm, an ideal fast actuator.
CH2_GRIPPER = GripperParams(pad_stiffness_n_per_m=1500.0, actuator_tau_s=1e-4, max_speed_m_s=1.0)
CH2_G = 9.8  # table 2.1


def thesis_ch2() -> dict:
    """Table 2.1/2.2: backstepping law and nested law side by side, ideal sensors."""
    limits = Limits(max_speed_m_s=1.0)
    laws = {
        "backstepping": BacksteppingLaw(1, limits=limits),
        "nested": NestedAdaptiveLaw(1, NestedGains.table_2_2(), limits=limits),
    }
    rows, runs = [], {}
    for name, law in laws.items():
        res = simulate_regrasp([CH2_SIM], law, CH2_GRIPPER, duration_s=3.0, g=CH2_G)
        m = dict(res.metrics[0], law=name)
        m["f_gt"] = CH2_SIM.mass_kg * CH2_G / CH2_SIM.mu
        rows.append(m)
        runs[name] = res
    return {
        "scenario": "thesis-ch2",
        "rows": rows,
        "runs": runs,
        "thesis": thesis.CH2_SIM,
        "kappa_hat0": laws["backstepping"].gains.kappa_hat0,
    }


def ch3_config(
    lift_speed: float = DEFAULT_LIFT_SPEED,
    law: str = "switched",
    seed: int = 0,
    duration_s: float = 15.0,
    transport: bool = False,
) -> RunConfig:
    """Return the chapter-3 run; ``transport``: the default transport move after the hold."""
    base = RunConfig()
    sensors = replace(base.sensors, seed=seed)
    return replace(
        base,
        lift=LiftParams(speed_m_s=lift_speed),
        sensors=sensors,
        duration_s=duration_s,
        transport=TransportParams() if transport else None,
        controller=ControllerConfig(law=LawConfig(name=law)),
    )


def ch2_bottles_config(lift_speed: float = DEFAULT_LIFT_SPEED, seed: int = 0) -> RunConfig:
    """Return the chapter-2 experiments: nested law (2.22) with table 2.4, 0.5 N contact."""
    cfg = ch3_config(lift_speed, law="nested", seed=seed)
    return replace(cfg, supervisor=replace(cfg.supervisor, contact_force_n=0.5))


def thesis_ch3(
    lift_speed: float = DEFAULT_LIFT_SPEED,
    sweep: Sequence[float] = LIFT_SWEEP,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
) -> dict:
    """Return every chapter-3 experiment with realistic sensors, and the chapter-2 bottles.

    The chapter-2 bottles run with the chapter-2 nested law (2.22) and its gains (table 2.4).
    """
    objects = [CATALOG[n] for n in CHAPTER3]
    main = simulate(
        objects, ch3_config(lift_speed, seed=seed), record=range(len(objects)), progress=progress
    )
    bottles = simulate(
        [CATALOG[n] for n in CHAPTER2],
        ch2_bottles_config(lift_speed, seed),
        record=range(len(CHAPTER2)),
    )
    rows = []
    for m in main.metrics:
        rows.append(dict(m, law="switched", thesis=thesis.CH3[m["object"]]))
    for m in bottles.metrics:
        rows.append(dict(m, law="nested", thesis=thesis.CH2_BOTTLES[m["object"]]))
    sweep_rows = []
    for speed in sweep:
        res = (
            main
            if math.isclose(speed, lift_speed)
            else simulate(objects, ch3_config(speed, seed=seed))
        )
        for m in res.metrics:
            sweep_rows.append(
                {
                    "object": m["object"],
                    "lift_speed_m_s": speed,
                    "pct_f_dev": m["pct_f_dev"],
                    "pct_f_dev_final": m["pct_f_dev_final"],
                    "outcome": m["outcome"],
                    "settling_s": m["settling_s"],
                    "settling_supervisor_s": m["settling_supervisor_s"],
                }
            )
    sources = [(main, i) for i in range(len(main.objects))] + [
        (bottles, i) for i in range(len(bottles.objects))
    ]
    return {
        "scenario": "thesis-ch3",
        "rows": rows,
        "sources": sources,
        "sweep": sweep_rows,
        "lift_speed_m_s": lift_speed,
        "lift_mode": main.config.lift.mode.value,
    }


RECOMMENDED_LAW = "relax"
"""The law the README recommends (``recommended`` in the Monte Carlo JSON)."""

MC_LAWS = ("switched", "switched_fn3", "relax", "nested", "backstepping", "slip_servo", "fixed")


def monte_carlo(
    n: int,
    seed: int = 0,
    laws: Sequence[str] = MC_LAWS,
    duration_s: float = 10.0,
    lift_speed: float = DEFAULT_LIFT_SPEED,
    progress: Callable[[float], None] | None = None,
    transport: bool = False,
) -> dict:
    """``n`` random novel objects, every controller with one fixed set of gains."""
    objects = random_objects(n, seed)
    summaries, per_law = {}, {}
    for i, law in enumerate(laws):
        cfg = ch3_config(lift_speed, law=law, seed=seed, duration_s=duration_s, transport=transport)

        def part(f: float, i: int = i) -> None:
            if progress is not None:
                progress((i + f) / len(laws))

        res = simulate(objects, cfg, progress=part)
        per_law[law] = res
        summaries[law] = summarise(res)
    return {
        "scenario": "monte-carlo",
        "n": n,
        "seed": seed,
        "duration_s": duration_s,
        "lift_speed_m_s": lift_speed,
        "transport": transport,
        "summaries": summaries,
        "runs": per_law,
    }


def _stats(values: np.ndarray) -> dict:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"median": None, "p95": None, "count": 0}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "count": int(v.size)}


def _pct(mask: np.ndarray) -> float:
    return float(100.0 * mask.mean()) if mask.size else math.nan


def summarise(res: RunResult) -> dict:
    """Per-controller summary with stable keys (documented in docs/evaluation.md).

    Outcome percentages are over all objects; every class of :data:`outcomes.OUTCOMES`
    is counted (zeros included). Success is ``held_adaptively_pct``: held without passing
    through a fallback state. ``supervisor_outcomes`` counts what the supervisor alone
    concluded, ``supervisor_disagrees`` the holds it declared that the ground truth
    contradicts. Force, settling and slip statistics are over the objects held adaptively
    whose hold force the law set, by a regrasp or by its own search (``relaxed``; objects
    the initial grasp already held say nothing about a thesis law, and a fallback's force
    is the fallback's, not the law's): ``pct_f_dev_final`` signed and
    ``abs_pct_f_dev_final`` absolute against F_gt of the final pose, ``pct_f_dev`` and
    ``abs_pct_f_dev`` against the initial pose (the thesis' tables), ``settling_s`` from
    the first to the last true slip above the motion threshold, ``settling_supervisor_s``
    from the supervisor's slip detection to its HOLD.
    """
    m = res.metrics
    outcome = np.array([r["outcome"] for r in m])
    concluded = np.array([r["supervisor_outcome"] for r in m])
    regrasped = np.array([r["regrasped"] for r in m])
    relaxed = np.array([r["relaxed"] for r in m], dtype=bool)
    adaptive = (outcome == outcomes.HELD_ADAPTIVELY) & (regrasped | relaxed)

    def column(key: str) -> np.ndarray:
        return np.array([r[key] for r in m], dtype=float)[adaptive]

    pct, pct_final = column("pct_f_dev"), column("pct_f_dev_final")
    share = {o: _pct(outcome == o) for o in outcomes.OUTCOMES}
    return {
        "objects": len(m),
        "regrasped": int(regrasped.sum()),
        "outcomes": {o: int((outcome == o).sum()) for o in outcomes.OUTCOMES},
        "supervisor_outcomes": {o: int((concluded == o).sum()) for o in outcomes.OUTCOMES},
        "supervisor_disagrees": int(sum(r["supervisor_disagrees"] for r in m)),
        "held_adaptively_pct": share[outcomes.HELD_ADAPTIVELY],
        "fallback_pct": share[outcomes.HELD_OPEN_LOOP] + share[outcomes.HELD_HARDWARE_LIMIT],
        "held_open_loop_pct": share[outcomes.HELD_OPEN_LOOP],
        "held_hardware_limit_pct": share[outcomes.HELD_HARDWARE_LIMIT],
        "dropped_pct": share[outcomes.DROPPED],
        "crushed_pct": share[outcomes.CRUSHED],
        "not_lifted_pct": share[outcomes.NOT_LIFTED],
        "timeout_pct": share[outcomes.TIMEOUT],
        "fault_pct": share[outcomes.FAULT],
        "unfinished_pct": share[outcomes.UNFINISHED],
        "pct_f_dev_final": _stats(pct_final),
        "abs_pct_f_dev_final": _stats(np.abs(pct_final)),
        "pct_f_dev": _stats(pct),
        "abs_pct_f_dev": _stats(np.abs(pct)),
        "settling_s": _stats(column("settling_s")),
        "settling_supervisor_s": _stats(column("settling_supervisor_s")),
        "slip_distance_m": _stats(column("slip_distance_m")),
        "peak_force_n": {"max": float(max(r["peak_force_n"] for r in m))},
        **_transport_summary(m),
    }


def _transport_summary(m: list[dict]) -> dict:
    """Return the ``transport`` summary (runs with a transport only): transported, dropped, slip.

    The objects transported, those dropped in it, and their slip in it (mm, over the objects
    transported and not dropped).
    """
    if not m or "transport_started" not in m[0]:
        return {}
    started = np.array([r["transport_started"] for r in m])
    dropped = np.array([r["dropped_in_transport"] for r in m])
    slip = np.array([r["transport_slip_mm"] for r in m], dtype=float)[started & ~dropped]
    return {
        "transport": {
            "objects": int(started.sum()),
            "dropped": int(dropped.sum()),
            "dropped_pct": _pct(dropped),
            "slip_mm": _stats(slip),
        }
    }
