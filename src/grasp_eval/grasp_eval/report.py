"""Writers for the evaluation: Markdown table, CSV, JSON and PNG figures."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from adaptive_grasp.supervisor import STATES
from grasp_eval.outcomes import HELD, MOTION_THRESHOLD_M_S
from grasp_eval.thesis import deformation_label


def _num(x, fmt: str = ".2f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def _clean(obj):
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON (NaN and inf as null, sorted keys)."""
    path.write_text(json.dumps(_clean(data), indent=2, sort_keys=True) + "\n")


def write_csv(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` as CSV; nested dict values are left out."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys and not isinstance(r[k], dict)]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in keys})


def _outcome_cell(r: dict) -> str:
    """Format the outcome, and the supervisor's own conclusion where it differs."""
    if r["supervisor_outcome"] == r["outcome"]:
        return r["outcome"]
    return f"{r['outcome']} (supervisor: {r['supervisor_outcome']})"


def ch3_markdown(result: dict) -> str:
    """Format the chapter-3 table, one row per object, ours beside the thesis' values."""
    lines = [
        f"Chapter-3 experiments, switched law (3.27) with gains (3.30) (the chapter-2 "
        "bottles: nested law (2.22), table 2.4); lift mode "
        f"`{result['lift_mode']}` at {result['lift_speed_m_s'] * 1e3:g} mm/s; realistic "
        "sensors (FSR 62.5 Hz, two mice 1 kHz, slip filter). %F_dev is signed; settling: "
        f"from the first to the last true slip above {MOTION_THRESHOLD_M_S * 1e3:g} mm/s "
        "(or the same surface speed at the mice by rotation), beside the thesis' bound and "
        "the supervisor's own figure (its slip detection to its HOLD).",
        "",
        "| object | F_d | F_a | F_gt | F_dev | %F_dev | thesis %F_dev | %F_dev final pose "
        "| settling s (thesis) | supervisor settling s | slip mm | angle rad | peak N "
        "| deformation mm | outcome |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        th = r.get("thesis", {})
        within = th.get("settle_within_s")
        deform_mm = r["deformation_m"] * 1e3
        lines.append(
            f"| {r['object']} | {_num(r['f_d'])} | {_num(r['f_a'])} | {_num(r['f_gt'])} | "
            f"{_num(r['f_dev'])} | {_num(r['pct_f_dev'], '.1f')} | "
            f"{_num(th.get('pct'), '.2f')} | {_num(r['pct_f_dev_final'], '.1f')} | "
            f"{_num(r['settling_s'])} "
            f"({'<= ' + format(within, 'g') if within else '-'}) | "
            f"{_num(r['settling_supervisor_s'])} | "
            f"{_num(r['slip_distance_m'] * 1e3, '.1f')} | {_num(r['slip_angle_rad'], '.3f')} | "
            f"{_num(r['peak_force_n'])} | {_num(deform_mm, '.1f')} "
            f"({deformation_label(deform_mm)}; thesis {th.get('deformation', '-')}) | "
            f"{_outcome_cell(r)} |"
        )
    return "\n".join(lines) + "\n"


def ch2_markdown(result: dict) -> str:
    """Format the chapter-2 table, one row per law, and the thesis' values in a last row."""
    th = result["thesis"]
    lines = [
        "Chapter-2 simulation (tables 2.1, 2.2; ideal sensors, the base gone at t = 0, "
        f"F_a(0) = 2 N; initial kappa_hat = {result['kappa_hat0']:g} N/m, not given by the "
        "thesis).",
        "",
        "| law | immobilised s | slip cm | peak gripper speed cm/s | final F_a N | "
        "final estimate N | W/mu N |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['law']} | {r['immobilised_s']:.3f} | {r['slip_distance_m'] * 100:.2f} | "
            f"{r['peak_gripper_speed_m_s'] * 100:.2f} | {r['final_force_n']:.3f} | "
            f"{r['final_estimate_n']:.3f} | {r['f_gt']:.3f} |"
        )
    lines.append(
        f"| thesis (backstepping) | {th['immobilised_s']} | "
        f"{th['slip_distance_m'] * 100:.1f} | {th['peak_gripper_speed_m_s'] * 100:.1f}"
        f" | - | {th['f_gt']} | - |"
    )
    return "\n".join(lines) + "\n"


def mc_markdown(result: dict) -> str:
    """Format two tables: the outcome classes of every controller, then the adaptive holds.

    The second gives force, settling and slip of the objects each controller held adaptively after a
    regrasp.
    """
    lines = [
        f"Monte Carlo: {result['n']} random novel objects (seed {result['seed']}), "
        f"{result['duration_s']:g} s each, lift {result['lift_speed_m_s'] * 1e3:g} mm/s; one "
        "fixed set of gains per controller.",
        "",
        "Outcomes, % of the objects. Success = held adaptively (hold reached without a "
        "fallback state); dropped, crushed and not lifted are the plant's ground truth, "
        "whatever the supervisor said; unfinished: the supervisor was still working when the "
        'run ended. "Supervisor: held" is how many it declared held; "disagrees" counts '
        "its holds that the ground truth contradicts.",
        "",
        "| controller | held adaptively | held open-loop | held hardware limit | dropped "
        "| crushed | not lifted | timeout | fault | unfinished | supervisor: held % "
        "| disagrees |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for law, s in result["summaries"].items():
        said_held = sum(s["supervisor_outcomes"][o] for o in HELD)
        cells = [
            f"{s[key]:.1f}"
            for key in (
                "held_adaptively_pct",
                "held_open_loop_pct",
                "held_hardware_limit_pct",
                "dropped_pct",
                "crushed_pct",
                "not_lifted_pct",
                "timeout_pct",
                "fault_pct",
                "unfinished_pct",
            )
        ]
        lines.append(
            f"| {law} | {' | '.join(cells)} | "
            f"{100.0 * said_held / s['objects']:.1f} | {s['supervisor_disagrees']} |"
        )
    lines += [
        "",
        "Objects held adaptively after a regrasp (count): %F_dev against F_gt of the final "
        "pose (rotation lowers the demand by cos(theta)), the median signed and the median "
        "and p95 absolute, and the signed median against the initial pose (the thesis' "
        f"tables); settling from the first to the last true slip above "
        f"{MOTION_THRESHOLD_M_S * 1e3:g} mm/s (or the same surface speed at the mice by "
        "rotation), and the supervisor's own figure (slip detection to HOLD); peak force "
        "over all objects.",
        "",
        "| controller | count | median %F_dev final (signed) | median abs %F_dev final "
        "| p95 abs %F_dev final | median %F_dev initial (signed) | median settling s "
        "| p95 settling s | median supervisor settling s | p95 supervisor settling s "
        "| median slip mm | p95 slip mm | peak force N |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for law, s in result["summaries"].items():
        f, af, p0 = s["pct_f_dev_final"], s["abs_pct_f_dev_final"], s["pct_f_dev"]
        st, sv, sl = s["settling_s"], s["settling_supervisor_s"], s["slip_distance_m"]
        lines.append(
            f"| {law} | {af['count']} | {_num(f['median'], '.1f')} | "
            f"{_num(af['median'], '.1f')} | {_num(af['p95'], '.1f')} | "
            f"{_num(p0['median'], '.1f')} | {_num(st['median'])} | {_num(st['p95'])} | "
            f"{_num(sv['median'])} | {_num(sv['p95'])} | "
            f"{_num(_mm(sl['median']), '.1f')} | {_num(_mm(sl['p95']), '.1f')} | "
            f"{s['peak_force_n']['max']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def _mm(x: float | None) -> float | None:
    return None if x is None else x * 1e3


def plot_run(result, index: int, out_png: Path, title: str) -> None:
    """Thesis-style figure of one recorded object of a :class:`RunResult`."""
    from grasp_common.plotting import plot_grasp

    s = result.series
    col = s.index.index(index)
    t = s.t
    series = {
        "F_a": (t, s.force[:, col]),
        "F_d": (t, s.f_d[:, col]),
        "F_d^v": (t, s.f_dv[:, col]),
        "F_d^w": (t, s.f_dw[:, col]),
        "v": (t, s.v[:, col] * 1e3),
        "w": (t, s.w[:, col]),
    }
    codes = s.state[:, col].astype(int)
    change = np.flatnonzero(np.diff(codes, prepend=-1))
    states = [(float(t[k]), STATES[codes[k]].value) for k in change]
    plot_grasp(series, states, out_png, title)


def plot_sweep(rows: list[dict], out_png: Path) -> None:
    """%F_dev against lift speed, one line per object."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name in dict.fromkeys(r["object"] for r in rows):
        pts = sorted(
            (r["lift_speed_m_s"] * 1e3, r["pct_f_dev"]) for r in rows if r["object"] == name
        )
        ax.plot(*zip(*pts, strict=True), marker="o", label=name)
    ax.axhline(0, color="0.5", linewidth=0.6)
    ax.set_xlabel("lift speed [mm/s]")
    ax.set_ylabel("%F_dev")
    ax.set_title("Force deviation against lift speed (switched law, gains (3.30))")
    ax.grid(True, linewidth=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def plot_ch2(result: dict, out_png: Path) -> None:
    """Figure 2.6 style: F_a, F_d, estimate, v and v_g for both chapter-2 laws."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for name, run in result["runs"].items():
        axes[0].plot(run.t, run.force[:, 0], label=f"F_a ({name})")
        axes[0].plot(run.t, run.f_d[:, 0], "--", label=f"F_d ({name})")
        axes[1].plot(run.t, run.v[:, 0] * 100, label=f"v ({name})")
        axes[2].plot(run.t, run.v_g[:, 0] * 100, label=f"v_g ({name})")
    axes[0].set_ylabel("force [N]")
    axes[1].set_ylabel("v [cm/s]")
    axes[2].set_ylabel("v_g [cm/s]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Chapter-2 simulation: backstepping (2.14) and nested (2.22) laws")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
