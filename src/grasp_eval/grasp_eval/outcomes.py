"""Outcome classes of one grasp and the settling threshold, shared by grasp_eval and the demo.

Two views of every grasp are kept apart:

* what the **supervisor** concluded (figure 3.16): its final state and the fallback states
  it passed through. It sees only the FSR and the mice; from them it concludes "not
  lifted" (the fingers slid along a standing object for the whole lift) and "dropped"
  (the object slipped back down to its base, or out of the pads) too.
* what the **ground truth** of the plant says: crushed (the force once exceeded the
  object's crush force), dropped (out of the fingers, or lifted off and back on its base),
  not lifted (the object never left its base), whatever the supervisor said.

The outcome class is the ground truth's where it says the grasp failed, else the
supervisor's conclusion. "Success" is :data:`SUCCESS` only: held without a fallback.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from adaptive_grasp.supervisor import State

HELD_ADAPTIVELY = "held_adaptively"  # HOLD reached without passing through a fallback state
HELD_OPEN_LOOP = "held_open_loop"  # held after OPEN_LOOP_REGRASP (force flatness)
HELD_HARDWARE_LIMIT = "held_hardware_limit"  # held after HARDWARE_LIMIT_REGRASP (25 N)
DROPPED = "dropped"
CRUSHED = "crushed"
NOT_LIFTED = "not_lifted"
TIMEOUT = "timeout"
FAULT = "fault"
UNFINISHED = "unfinished"  # the run ended while the supervisor was still working

OUTCOMES = (
    HELD_ADAPTIVELY,
    HELD_OPEN_LOOP,
    HELD_HARDWARE_LIMIT,
    DROPPED,
    CRUSHED,
    NOT_LIFTED,
    TIMEOUT,
    FAULT,
    UNFINISHED,
)
HELD = (HELD_ADAPTIVELY, HELD_OPEN_LOOP, HELD_HARDWARE_LIMIT)
FALLBACKS = (HELD_OPEN_LOOP, HELD_HARDWARE_LIMIT)
SUCCESS = HELD_ADAPTIVELY
GROUND_TRUTH_FAILURES = (DROPPED, CRUSHED, NOT_LIFTED)

# Settling ends with the last true relative slip faster than this (m/s), or turning faster
# than MOTION_THRESHOLD_M_S / (d / 2) (rad/s, the same surface speed at a mouse, d the
# mouse separation of (3.29)). 1 mm/s is the slip the supervisor starts a regrasp on
# (slip_detect_m_s; its 0.06 rad/s is the rotational equivalent at d / 2 = 17.5 mm), about
# one mouse count (6.35 um) per 6 ms, and a visible step on the mm/s axes of the thesis'
# figures 3.6-3.15, from which the thesis read "slip converged to zero within X s".
MOTION_THRESHOLD_M_S = 1e-3


def pct_f_dev(force_n: float, f_gt_n: float) -> float:
    """%F_dev, signed: the grip force's deviation from the minimal force ``f_gt_n``, %."""
    return 100.0 * (force_n - f_gt_n) / f_gt_n


def minimal_force_final(
    f_translational_n: float, f_rotational_n: float, slip_angle_rad: float
) -> float:
    """Return F_gt of the final pose, N.

    The gravity torque falls with cos(theta), so an object that turned by ``slip_angle_rad`` needs
    ``max(F_trans, F_rot cos(theta))``.
    """
    return max(f_translational_n, f_rotational_n * math.cos(slip_angle_rad))


def settling_time(first_motion_s: float, last_motion_s: float, still_moving: bool) -> float:
    """Return the settling time, s: first to last instant of true slip above the motion threshold.

    nan for a run that ends with the object still moving (or that never moved: nan bounds).
    """
    return math.nan if still_moving else last_motion_s - first_motion_s


def motion_threshold_rad_s(sensor_separation_m: float) -> float:
    """Return the rotational equivalent of :data:`MOTION_THRESHOLD_M_S` at the mice, rad/s."""
    return MOTION_THRESHOLD_M_S / (sensor_separation_m / 2.0)


def fallback_of(visited: Iterable[State]) -> str:
    """Return the deepest fallback state among ``visited``: its value, or ``"none"``."""
    seen = set(visited)
    for state in (State.HARDWARE_LIMIT_REGRASP, State.OPEN_LOOP_REGRASP):
        if state in seen:
            return state.value
    return "none"


def supervisor_outcome(final_state: State, visited: Iterable[State]) -> str:
    """Return the outcome class the supervisor alone concludes from its final state and path."""
    if final_state is State.HOLD:
        return {
            State.HARDWARE_LIMIT_REGRASP.value: HELD_HARDWARE_LIMIT,
            State.OPEN_LOOP_REGRASP.value: HELD_OPEN_LOOP,
        }.get(fallback_of(visited), HELD_ADAPTIVELY)
    if final_state is State.TIMEOUT:
        return TIMEOUT
    if final_state is State.NOT_LIFTED:
        return NOT_LIFTED
    if final_state is State.DROPPED:
        return DROPPED
    if final_state is State.FAULT:
        return FAULT
    return UNFINISHED


def classify(supervisor: str, *, crushed: bool, lost: bool, lifted_off: bool, on_base: bool) -> str:
    """Return the outcome class: the ground truth where the grasp failed, else ``supervisor``.

    ``crushed``, ``lost`` (slipped out of the fingers), ``lifted_off`` (left the base at
    least once) and ``on_base`` (resting on the base at the end) are the plant's flags.
    """
    if crushed:
        return CRUSHED
    if lost or (lifted_off and on_base):
        return DROPPED
    if not lifted_off:
        return NOT_LIFTED
    return supervisor


def supervisor_disagrees(supervisor: str, outcome: str) -> bool:
    """Tell whether the supervisor concluded a hold while the ground truth says the grasp failed."""
    return supervisor in HELD and outcome not in HELD
