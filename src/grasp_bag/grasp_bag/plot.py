"""``grasp_bag plot``: the force and slip figure of a grasp, laid out like thesis figs 3.6-3.15.

Top panel: applied force F_a (``fsr/force``) with the desired forces F_d, F_d^v and F_d^w
of the switched law (3.27) (``grasp/desired_force``, ``_v``, ``_w``), N. Middle: the
translational slip velocity v (3.28) (``slip/velocity`` linear.y), mm/s. Bottom: the
rotational slip velocity w (3.29) (angular.z), rad/s. The supervisor states
(``grasp/state``) are shaded phases with their names.

:func:`grasp_common.plotting.plot_grasp` draws it from plain arrays (the evaluation
harness uses it too); :func:`series_from_bag` extracts those arrays from a bag.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from grasp_bag.reader import BagReader, open_bag
from grasp_common.plotting import SERIES, STATE_TOPIC, Series, plot_grasp

__all__ = ["SERIES", "STATE_TOPIC", "Series", "plot_bag", "plot_grasp", "series_from_bag"]


def _find_topic(reader: BagReader, relative: str) -> str | None:
    names = reader.topics()
    if "/" + relative in names:
        return "/" + relative
    return next((n for n in sorted(names) if n.endswith("/" + relative)), None)


def _get(msg: Any, path: str) -> float:
    for part in path.split("."):
        msg = getattr(msg, part)
    return float(msg)


def series_from_bag(
    reader: BagReader,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], list[tuple[float, str]], list[str]]:
    """Load the arrays of :func:`plot_grasp` from a bag (time from the bag start, s)."""
    t0 = reader.start_ns
    wanted: dict[str, list[str]] = {}
    for key, (rel, _, _, _) in SERIES.items():
        name = _find_topic(reader, rel)
        if name is not None:
            wanted.setdefault(name, []).append(key)
    state_topic = _find_topic(reader, STATE_TOPIC)
    data: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in SERIES}
    states: list[tuple[float, str]] = []
    topics = list(wanted) + ([state_topic] if state_topic else [])
    if topics:
        for topic, stamp, msg in reader.messages(topics):
            t = (stamp - t0) * 1e-9
            if topic == state_topic:
                if not states or states[-1][1] != msg.data:
                    states.append((t, msg.data))
                continue
            for key in wanted[topic]:
                _, path, scale, _ = SERIES[key]
                data[key][0].append(t)
                data[key][1].append(_get(msg, path) * scale)
    series = {k: (np.asarray(t), np.asarray(y)) for k, (t, y) in data.items() if t}
    notes = [] if state_topic else [f"no {STATE_TOPIC} topic: phases not shown"]
    return series, states, notes


def plot_bag(
    bag: str | os.PathLike[str], out_png: str | os.PathLike[str], title: str | None = None
) -> list[str]:
    """Plot a bag with :func:`plot_grasp`; returns the notes (missing topics)."""
    reader = open_bag(bag)
    series, states, notes = series_from_bag(reader)
    return plot_grasp(
        series, states, out_png, title if title is not None else str(reader.path), notes
    )
