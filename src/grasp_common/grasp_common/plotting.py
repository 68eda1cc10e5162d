"""The grasp figure in the style of thesis figures 3.6-3.15, from plain arrays.

Top panel: applied force F_a with the desired forces F_d, F_d^v and F_d^w of the switched
law (3.27), N. Middle: translational slip velocity v (3.28), mm/s. Bottom: rotational slip
velocity w (3.29), rad/s. Supervisor states are shaded phases with their names. The
evaluation harness and the bag tools draw the same figure with :func:`plot_grasp`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: Series keys of :func:`plot_grasp`: key -> (bag topic, field path, scale, legend label).
SERIES: dict[str, tuple[str, str, float, str]] = {
    "F_a": ("fsr/force", "wrench.force.z", 1.0, "$F_a$ (applied)"),
    "F_d": ("grasp/desired_force", "wrench.force.z", 1.0, "$F_d$"),
    "F_d^v": ("grasp/desired_force_v", "wrench.force.z", 1.0, "$F_d^v$"),
    "F_d^w": ("grasp/desired_force_w", "wrench.force.z", 1.0, "$F_d^w$"),
    "v": ("slip/velocity", "twist.linear.y", 1e3, "$v$"),
    "w": ("slip/velocity", "twist.angular.z", 1.0, "$\\omega$"),
}
STATE_TOPIC = "grasp/state"
_FORCE_KEYS = ("F_a", "F_d", "F_d^v", "F_d^w")
_STYLE = {
    "F_a": ("k", "-"),
    "F_d": ("tab:blue", "--"),
    "F_d^v": ("tab:green", ":"),
    "F_d^w": ("tab:red", "-."),
    "v": ("tab:blue", "-"),
    "w": ("tab:red", "-"),
}
_PHASE_COLOURS = ("#e8eef7", "#f7efe3", "#e9f5e9", "#f5e6ee", "#eeeeee", "#f3f3dc")

Series = Mapping[str, tuple[Sequence[float], Sequence[float]]]


def plot_grasp(
    series: Series,
    states: Sequence[tuple[float, str]],
    out_png: str | os.PathLike,
    title: str = "",
    notes: Sequence[str] = (),
) -> list[str]:
    """Draw the grasp figure and save it as PNG.

    Parameters
    ----------
    series
        ``key -> (t_s, y)`` for keys of :data:`SERIES`: forces in N, ``v`` in mm/s,
        ``w`` in rad/s. Missing keys are skipped and listed in the figure.
    states
        ``(t_s, state_name)`` at each supervisor transition, in time order.
    out_png
        Output file.
    title
        Figure title.
    notes
        Extra lines printed under the figure.

    Returns
    -------
    list[str]
        The notes shown (missing series included).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    missing = [k for k in SERIES if k not in series or len(series[k][0]) == 0]
    shown_notes = list(notes)
    if missing:
        shown_notes.append("not in the data: " + ", ".join(missing))
    t_end = max(
        [float(np.max(series[k][0])) for k in SERIES if k not in missing]
        + [t for t, _ in states]
        + [0.0]
    )
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.5))
    ax_f, ax_v, ax_w = axes
    for key in _FORCE_KEYS:
        if key not in missing:
            colour, style = _STYLE[key]
            t, y = series[key]
            ax_f.plot(t, y, color=colour, linestyle=style, linewidth=1.2, label=SERIES[key][3])
    for ax, key, unit in ((ax_v, "v", "v [mm/s]"), (ax_w, "w", "$\\omega$ [rad/s]")):
        if key not in missing:
            t, y = series[key]
            ax.plot(t, y, color=_STYLE[key][0], linewidth=1.0)
        else:
            ax.text(
                0.5,
                0.5,
                f"{key}: no data",
                transform=ax.transAxes,
                ha="center",
                va="center",
                color="0.4",
            )
        ax.set_ylabel(unit)
        ax.axhline(0.0, color="0.6", linewidth=0.6)
    ax_f.set_ylabel("force [N]")
    if any(k not in missing for k in _FORCE_KEYS):
        ax_f.legend(loc="upper left", fontsize=8, ncol=4)
    else:
        ax_f.text(
            0.5,
            0.5,
            "forces: no data",
            transform=ax_f.transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
    _shade_states(axes, states, t_end)
    ax_w.set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, linewidth=0.3)
        ax.set_xlim(0.0, max(t_end, 1e-3))
    if title:
        fig.suptitle(title)
    if shown_notes:
        fig.text(0.01, 0.005, "; ".join(shown_notes), fontsize=7, color="0.3")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    return shown_notes


def _shade_states(axes: Any, states: Sequence[tuple[float, str]], t_end: float) -> None:
    colours: dict[str, str] = {}
    for i, (t0, name) in enumerate(states):
        t1 = states[i + 1][0] if i + 1 < len(states) else t_end
        if t1 <= t0:
            continue
        colour = colours.setdefault(name, _PHASE_COLOURS[len(colours) % len(_PHASE_COLOURS)])
        for ax in axes:
            ax.axvspan(t0, t1, color=colour, alpha=0.8, linewidth=0, zorder=0)
        axes[0].text(
            (t0 + t1) / 2,
            1.01,
            name,
            transform=axes[0].get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=7,
            rotation=30 if t1 - t0 < 1 else 0,
        )
