"""The grasp supervisor: the flowcharts of figures 2.4 and 3.16 as a pure state machine.

One click (``start``) runs: CLOSING (initial grasp: close slowly until the FSR reads more
than ``contact_force_n`` and a mouse has seen at least ``contact_slip_m_s`` of surface
motion since the closing began: bilateral contact) -> LIFTING (the lift is requested; the
contact force is held) -> REGRASP (the adaptive law runs once slip is seen) -> HOLD (slip
has ceased, v, w -> 0, and |F_e| is small for ``settle_s``). Around it:

* TIMEOUT: the grasp did not finish within ``timeout_s`` (10 s in the thesis) of the
  lift, or CLOSING found no bilateral contact within ``contact_timeout_s`` (nothing
  between the fingers): the force is held and the user is asked to intervene.
* Slip-limit fallbacks: if the object slips more than ``slip_limit_m`` (or turns more
  than ``angle_limit_rad``) during the adaptive regrasp, the open-loop regrasp of the
  thesis' reference [18] ("close till it detects force flatness") runs in steps:
  OPEN_LOOP_REGRASP closes at a constant slow speed, for at least ``open_loop_step_s``
  and until the slip has stopped (v, w below ``settle_slip_m_s``, ``settle_rad_s``);
  OPEN_LOOP_CHECK then stops the fingers and watches: the slip stays stopped for
  ``settle_s`` and the force is flat (the averaged force changes by less than
  ``flat_rate_n_s`` over a window of ``flat_window_s``) -> HOLD; slip again, or no flat,
  calm force within ``open_loop_check_s`` -> OPEN_LOOP_REGRASP closes another step.
  Closing at a constant speed raises the force linearly (dF/dt = kappa v), so it is flat
  only once the fingers stop: the steps make the flatness reachable on rigid and on
  compliant objects. If the object slips past the limits again (counted from the start of
  the open-loop regrasp) or the force reaches ``hardware_force_n``,
  HARDWARE_LIMIT_REGRASP squeezes to the hardware-limited force.
* NOT_LIFTED: the mice saw the surface move at the arm's lift speed (``lift_speed_m_s``,
  within ``lift_match_frac`` of it) for ``not_lifted_frac`` of the lift
  (``lift_duration_s``): the fingers slid along an object still standing on its base.
* DROPPED: the object was lost after the lift: before the first HOLD, it slipped by as
  much as the fingers rose after it had been carried above its base by twice
  ``drop_height_m`` (back on its base, within ``drop_height_m``; after a HOLD the arm may
  carry the object anywhere, so this test stops), or, at any time after the lift, it
  slipped more than ``pad_length_m`` since the lift (out of the pads). Both wait, like
  TIMEOUT and FAULT, for a release; the fingers stop.
  ``lift_speed_m_s`` = 0 says the base is removed instead of a lift (no arm motion):
  only the pad-length rule applies then.
* FAULT: a stream went stale (no sample for ``stale_s``) while the fingers work, or the
  lift could not be started (:meth:`Supervisor.lift_failed`: the lift service refused or
  did not answer, so "lifted without slip" would be a false hold): the fingers stop where
  they are (force kept) and the reason is reported. The controller's
  output stream is watched too, in every active state (TIMEOUT included: the controller
  holds the force there): no output for ``stale_s`` while the slip samples it answers
  still arrive (one within ``stale_s / 2``) means the controller is lost (killed,
  stopped, starved) and nothing commands the fingers any more; when the slip stream
  stops, the controller falls silent with it, and the fault is the slip stream's.
* RELEASING -> IDLE on ``release``.

The supervisor is driven by ``update(t, inputs)`` and returns the controller mode and
whether the lift should start; every transition is recorded with its reason. Every state
and timer is explicit, in one of the two representations of :mod:`grasp_common.arrays`:
``n = None`` runs one machine on Python floats, ints and bools (the node), ``n`` an int
runs one machine per object on arrays of shape ``(n,)``, all stepped together (the
evaluation harness runs thousands at once). The flowchart is written once for both.
"""

from __future__ import annotations

import enum
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from grasp_common.arrays import (
    Value,
    as_size,
    compiled_for_floats,
    copy,
    falses,
    float_methods,
    full,
    isnan,
    not_,
    ops,
    take,
    where,
)


class State(enum.StrEnum):
    """The states of the supervisor's grasp flowchart."""

    IDLE = "idle"
    CLOSING = "closing"
    LIFTING = "lifting"
    REGRASP = "regrasp"
    OPEN_LOOP_REGRASP = "open_loop_regrasp"
    OPEN_LOOP_CHECK = "open_loop_check"
    HARDWARE_LIMIT_REGRASP = "hardware_limit_regrasp"
    HOLD = "hold"
    TIMEOUT = "timeout"
    NOT_LIFTED = "not_lifted"
    DROPPED = "dropped"
    FAULT = "fault"
    RELEASING = "releasing"


class Mode(enum.StrEnum):
    """What the controller does in each state."""

    STOP = "stop"  # v_g = 0
    CLOSE = "close"  # close at the approach speed
    HOLD_FORCE = "hold_force"  # inner loop tracks a frozen F_d
    ADAPTIVE = "adaptive"  # the outer law runs
    CLOSE_SLOW = "close_slow"  # open-loop regrasp: constant closing speed
    HARDWARE_LIMIT = "hardware_limit"  # F_d = hardware-limited force
    OPEN = "open"  # open the fingers


MODE_OF_STATE = {
    State.IDLE: Mode.STOP,
    State.CLOSING: Mode.CLOSE,
    State.LIFTING: Mode.HOLD_FORCE,
    State.REGRASP: Mode.ADAPTIVE,
    State.OPEN_LOOP_REGRASP: Mode.CLOSE_SLOW,
    State.OPEN_LOOP_CHECK: Mode.STOP,
    State.HARDWARE_LIMIT_REGRASP: Mode.HARDWARE_LIMIT,
    State.HOLD: Mode.HOLD_FORCE,
    State.TIMEOUT: Mode.HOLD_FORCE,
    State.NOT_LIFTED: Mode.STOP,
    State.DROPPED: Mode.STOP,
    State.FAULT: Mode.STOP,
    State.RELEASING: Mode.OPEN,
}

ACTIVE = frozenset(
    {
        State.CLOSING,
        State.LIFTING,
        State.REGRASP,
        State.OPEN_LOOP_REGRASP,
        State.OPEN_LOOP_CHECK,
        State.HARDWARE_LIMIT_REGRASP,
        State.HOLD,
        State.TIMEOUT,
    }
)


@dataclass(frozen=True)
class SupervisorConfig:
    """Thresholds and times of the flowchart (chapter-3 values by default)."""

    contact_force_n: float = 1.5  # 0.5 N in chapter 2
    contact_slip_m_s: float = 1e-4  # 0.1 mm/s
    slip_detect_m_s: float = 1e-3  # slip that starts the adaptive regrasp (v)
    slip_detect_rad_s: float = 0.06
    settle_slip_m_s: float = 3e-4  # "v, w -> 0"
    settle_rad_s: float = 0.01
    settle_force_frac: float = 0.05  # |F_e| <= frac * F_d
    settle_s: float = 0.4
    settle_tau_s: float = 0.1  # |v|, |w| and |F_e| are averaged over this for "settled"
    lift_settle_s: float = 1.0  # after the lift with no slip -> hold
    lift_duration_s: float = 4.0  # expected lift time (height / speed)
    lift_speed_m_s: float = 0.005  # the arm's lift speed (0: the base is removed)
    lift_match_frac: float = 0.3  # |v - lift speed| within this fraction: "at the lift speed"
    not_lifted_frac: float = 0.9  # ... for this share of the lift -> not lifted
    drop_height_m: float = 0.002  # carried 2x this high, then back within it -> dropped
    pad_length_m: float = 0.04  # slip since the lift beyond this -> dropped (out of the pads)
    timeout_s: float = 10.0
    contact_timeout_s: float = 10.0  # CLOSING without bilateral contact this long -> timeout
    slip_limit_m: float = 0.02
    angle_limit_rad: float = 0.6
    flat_rate_n_s: float = 0.5  # a fifth of the slowest closing ramp (2 mm/s, 1.2 kN/m)
    flat_window_s: float = 0.3
    open_loop_step_s: float = 0.1  # shortest closing step of the open-loop regrasp
    open_loop_check_s: float = 1.5  # longest check with the fingers stopped
    stale_s: float = 0.1
    release_force_n: float = 0.2
    release_min_s: float = 0.5
    release_max_s: float = 3.0
    hardware_force_n: float = 25.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            low_ok = value >= 0 if name == "lift_speed_m_s" else value > 0
            if not (isinstance(value, float | int) and math.isfinite(value) and low_ok):
                raise ValueError(
                    f"SupervisorConfig.{name} must be > 0"
                    f"{' or 0' if name == 'lift_speed_m_s' else ''}, "
                    f"got {value!r}"
                )
        for name in ("lift_match_frac", "not_lifted_frac"):
            if getattr(self, name) > 1.0:
                raise ValueError(
                    f"SupervisorConfig.{name} must be <= 1, got {getattr(self, name)!r}"
                )
        if self.release_min_s > self.release_max_s:
            raise ValueError(
                f"release_min_s ({self.release_min_s:g} s) must not exceed "
                f"release_max_s ({self.release_max_s:g} s)"
            )
        # slip that counts as stopped must be below the slip that starts a regrasp
        for settle, detect in (
            ("settle_slip_m_s", "slip_detect_m_s"),
            ("settle_rad_s", "slip_detect_rad_s"),
        ):
            if getattr(self, settle) >= getattr(self, detect):
                raise ValueError(
                    f"{settle} ({getattr(self, settle):g}) must be below "
                    f"{detect} ({getattr(self, detect):g})"
                )


STATES = tuple(State)
TIME_EPS_S = 1e-6
"""Durations are compared to within this: the flowchart steps at sample instants 10 ms
apart, so a duration is often reached exactly, and whether ``t - t0 >= d`` holds must not
depend on the float rounding of ``t`` (simulated seconds in lockstep and the harness, the
steady clock's seconds in real time): it then holds in every mode alike."""
_IDX = {s: i for i, s in enumerate(STATES)}
_MODE_IDX = {m: i for i, m in enumerate(Mode)}
MODE_CODES = np.array([_MODE_IDX[MODE_OF_STATE[s]] for s in STATES], dtype=np.int8)
_ACTIVE = np.array([s in ACTIVE for s in STATES])
# The same tables by state code for scalar mode: Python ints and bools.
_MODE_CODE_OF = tuple(int(m) for m in MODE_CODES)
_ACTIVE_OF = tuple(bool(a) for a in _ACTIVE)

_IDLE = _IDX[State.IDLE]
_CLOSING = _IDX[State.CLOSING]
_LIFTING = _IDX[State.LIFTING]
_REGRASP = _IDX[State.REGRASP]
_OPEN_LOOP = _IDX[State.OPEN_LOOP_REGRASP]
_OL_CHECK = _IDX[State.OPEN_LOOP_CHECK]
_HW_LIMIT = _IDX[State.HARDWARE_LIMIT_REGRASP]
_HOLD = _IDX[State.HOLD]
_TIMEOUT = _IDX[State.TIMEOUT]
_NOT_LIFTED = _IDX[State.NOT_LIFTED]
_DROPPED = _IDX[State.DROPPED]
_FAULT = _IDX[State.FAULT]
_RELEASING = _IDX[State.RELEASING]

(
    R_RELEASE,
    R_START,
    R_FORCE_STALE,
    R_SLIP_STALE,
    R_NONFINITE,
    R_CONTACT,
    R_TIMEOUT,
    R_SLIP,
    R_LIFTED,
    R_LIMIT_ADAPTIVE,
    R_SETTLED,
    R_LIMIT_OPEN,
    R_FLAT,
    R_HW_SETTLED,
    R_SLIP_IN_HOLD,
    R_RELEASED,
    R_LIFT_FAILED,
    R_CONTROLLER_LOST,
    R_OL_STOPPED,
    R_OL_SLIP,
    R_OL_NOT_FLAT,
    R_NOT_LIFTED,
    R_BACK_ON_BASE,
    R_OUT_OF_PADS,
    R_NO_CONTACT,
) = range(25)

_FLOAT_MAX = sys.float_info.max


def code(state: State) -> int:
    """Return the integer code of a state in the supervisor's state array."""
    return _IDX[state]


def _state_codes(n: int | None, value: int) -> Value:
    """Return a state-code state of size ``n``: an int, or an int8 array (n,)."""
    return int(value) if n is None else np.full(n, value, dtype=np.int8)


def _item(x: Value, index: int) -> Any:
    """Element ``index`` of a per-object state (in scalar mode the value itself, index 0)."""
    if isinstance(x, np.ndarray):
        return x[index]
    if index != 0:
        raise IndexError(f"object index {index} out of range: the supervisor has one object")
    return x


def _nan_to_num(x: Value, nan: float) -> Value:
    """``np.nan_to_num(x, nan=nan)``: NaN -> ``nan``, +-inf -> the largest finite floats."""
    if isinstance(x, np.ndarray):
        return np.nan_to_num(x, nan=nan)
    if x != x:
        return nan
    return x if abs(x) != math.inf else math.copysign(_FLOAT_MAX, x)


def _first_match(rules: tuple[tuple[Value, int, int], ...], n: int | None) -> tuple[Value, Value]:
    """Return target state and reason codes of the first rule whose condition holds, per object.

    The rules are ``(condition, target, reason)``; -1 where none holds.
    """
    if n is None:
        for condition, target, reason in rules:
            if condition:
                return target, reason
        return -1, -1
    conditions = [rule[0] for rule in rules]
    target = np.select(conditions, [rule[1] for rule in rules], -1).astype(np.int8)
    reason = np.select(conditions, [rule[2] for rule in rules], -1).astype(np.int8)
    return target, reason


@dataclass
class Inputs:
    """What the supervisor watches at one instant.

    Floats in scalar mode, else arrays of one per object; scalars broadcast in array mode.
    """

    force: Value  # F_a from the FSR, N
    f_d: Value  # current F_d of the controller, N
    v: Value  # m/s
    w: Value  # rad/s
    v1: Value = math.nan  # per-mouse velocities for the contact test (nan: v)
    v2: Value = math.nan
    slip_distance: Value = 0.0  # integrated slip, m
    slip_angle: Value = 0.0  # integrated slip angle, rad
    force_age: Value = 0.0  # seconds since the last FSR sample
    slip_age: Value = 0.0  # seconds since the last slip sample
    controller_age: Value = 0.0  # seconds since the last controller output (inf: none yet)


@dataclass
class Transition:
    """One state change of one object: time, object index, source and target states, reason."""

    t: float
    index: int  # which object (0 for a node)
    source: State
    target: State
    reason: str

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}: {self.reason}"


@dataclass
class Output:
    """The result of one update (an int / bool per field in scalar mode, else arrays)."""

    state: Value  # state codes (see STATES)
    mode: Value  # mode codes (see Mode)
    request_lift: Value  # bool: entered LIFTING on this update
    transitions: list[Transition]


class Supervisor:
    """Figure 3.16 as ``n`` state machines stepped together; call ``update`` per sample.

    ``n`` None runs one machine on Python floats, ints and bools (the node); ``n`` an int
    runs ``n`` machines on arrays of shape (n,) (the evaluation harness).
    """

    def __init__(
        self,
        config: SupervisorConfig | None = None,
        n: int | None = 1,
        contact_force: Value | None = None,
    ) -> None:
        """``contact_force`` overrides ``config.contact_force_n`` per object (N)."""
        if n is not None and n < 1:
            raise ValueError("n must be >= 1 (or None for one machine on floats)")
        self.config = config or SupervisorConfig()
        self.n = n
        cf = self.config.contact_force_n if contact_force is None else contact_force
        self.contact_force = copy(as_size(cf, n))
        self.codes = _state_codes(n, _IDLE)
        self.entered = full(n, 0.0)
        self.lift_t = full(n, math.nan)
        self.calm_since = full(n, math.nan)
        self.ref_distance = full(n, 0.0)
        self.ref_angle = full(n, 0.0)
        self.flat_ref_t = full(n, math.nan)
        self.flat_ref_f = full(n, 0.0)
        self.flat_rate = full(n, math.inf)
        self.avg_f = full(n, 0.0)  # exponential average of F for the flatness test
        self.lift_ref_distance = full(n, 0.0)  # slip distance when the lift started
        self.lift_slide_s = full(n, 0.0)  # time of the lift with the surface at lift speed
        self.max_height = full(n, 0.0)  # highest estimated object height since the lift
        self.slip_onset_t = full(n, math.nan)
        self.hold_t = full(n, math.nan)
        self.slip_seen = falses(n)  # the mouse finger has touched (latched)
        self.avg_v = full(n, 0.0)  # exponential averages of |v|, |w|, |F_e| for settling
        self.avg_w = full(n, 0.0)
        self.avg_fe = full(n, 0.0)
        self._last_t = math.nan
        self._start = falses(n)
        self._release = falses(n)
        self._lift_failed = falses(n)
        self._lift_failure: dict[int, str] = {}  # object index -> why its lift failed
        self._index = 0 if n is None else np.arange(n)
        self._active = _ACTIVE_OF if n is None else _ACTIVE
        self._mode_code = _MODE_CODE_OF if n is None else MODE_CODES
        self.history: list[Transition] = []
        self._op = ops(n)  # the element-wise operations for floats or for arrays
        float_methods(self, n, "update")  # its operations written out on floats

    # -------------------------------------------------------------- views
    @property
    def state(self) -> State:
        """The state of object 0 (the node's single machine)."""
        return STATES[int(_item(self.codes, 0))]

    @property
    def mode(self) -> Mode:
        """The controller mode of object 0's state."""
        return MODE_OF_STATE[self.state]

    def states(self) -> list[State]:
        """Return the state of every object (one in scalar mode)."""
        codes = (self.codes,) if self.n is None else self.codes
        return [STATES[int(c)] for c in codes]

    # -------------------------------------------------------------- commands
    def start(self, index: int = 0) -> tuple[bool, str]:
        """One click: start a grasp (only from IDLE)."""
        state = int(_item(self.codes, index))
        if state != _IDLE:
            return False, f"cannot start a grasp in state '{STATES[state]}'"
        if _item(self._start, index):
            return False, "a grasp is already starting"
        self._start = self._start | (self._index == index)
        return True, "grasp started"

    def start_all(self) -> None:
        """Start a grasp on every machine that is idle."""
        self._start = self._start | (self.codes == _IDLE)

    def release(self, index: int = 0) -> tuple[bool, str]:
        """Open the gripper (from any state but IDLE)."""
        if _item(self.codes, index) == _IDLE:
            return False, "already idle"
        self._release = self._release | (self._index == index)
        return True, "releasing"

    def lift_failed(self, reason: str, index: int = 0) -> bool:
        """Report that the lift of the current grasp could not be started (refused, no answer).

        Without a lift, "lifted without slip" would report a hold of an object still on
        its base: the grasp goes to FAULT with ``reason`` at the next update. False (and
        ignored) when no grasp past the initial grasp is under way.
        """
        state = int(_item(self.codes, index))
        if state not in (_LIFTING, _REGRASP, _OPEN_LOOP, _OL_CHECK, _HW_LIMIT, _HOLD):
            return False
        self._lift_failed = self._lift_failed | (self._index == index)
        self._lift_failure[int(index)] = reason
        return True

    # -------------------------------------------------------------- machine
    @compiled_for_floats
    def update(self, t: float, x: Inputs) -> Output:
        """Advance every machine to time ``t`` with the latest inputs."""
        c, n, op = self.config, self.n, self._op
        f, fd = as_size(x.force, n), as_size(x.f_d, n)
        v, w = as_size(x.v, n), as_size(x.w, n)
        v1, v2 = as_size(x.v1, n), as_size(x.v2, n)
        v1 = op.where(op.isnan(v1), v, v1)
        v2 = op.where(op.isnan(v2), v, v2)
        dist, ang = as_size(x.slip_distance, n), as_size(x.slip_angle, n)
        f_age, s_age = as_size(x.force_age, n), as_size(x.slip_age, n)
        c_age = as_size(x.controller_age, n)
        st = self.codes
        idle, closing, lifting = st == _IDLE, st == _CLOSING, st == _LIFTING
        regrasp, open_loop, hw_regrasp = st == _REGRASP, st == _OPEN_LOOP, st == _HW_LIMIT
        ol_check = st == _OL_CHECK
        hold, releasing = st == _HOLD, st == _RELEASING
        start, release, lift_failed = self._start, self._release, self._lift_failed
        self._start = falses(n)
        self._release = falses(n)
        self._lift_failed = falses(n)
        # Stale or broken streams while the fingers work -> FAULT (fingers stop). The sensor
        # streams are watched while the fingers work; the controller's output in every
        # active state, while its input (the slip stream) flows.
        active = self._active[st]
        watched = active & (st != _TIMEOUT)
        controller_lost = active & op.not_(c_age <= c.stale_s) & (s_age <= 0.5 * c.stale_s)
        # Initial grasp: bilateral contact.
        # The FSR confirms one finger, the mice (any motion seen while closing) the other.
        slip_seen = self.slip_seen = self.slip_seen | (
            closing & (op.maximum(abs(v1), abs(v2)) >= c.contact_slip_m_s)
        )
        # Timeout after the lift (before the lift lift_t is NaN and the test false).
        since_lift = t - self.lift_t
        working = lifting | regrasp | open_loop | ol_check | hw_regrasp
        # Calm: averaged |v|, |w| ~ 0 (and |F_e| small where asked) held for settle_s. The
        # averages keep single-count glitches of the mice from resetting the timer.
        step = 0.0 if math.isnan(self._last_t) else max(t - self._last_t, 0.0)
        self._last_t = t
        k = step / (c.settle_tau_s + step)
        avg_v = self.avg_v = self.avg_v + k * (_nan_to_num(abs(v), 1.0) - self.avg_v)
        avg_w = self.avg_w = self.avg_w + k * (_nan_to_num(abs(w), 1.0) - self.avg_w)
        avg_fe = self.avg_fe = self.avg_fe + k * (_nan_to_num(abs(f - fd), 1e3) - self.avg_fe)
        avg_f = self.avg_f = self.avg_f + k * (_nan_to_num(f, 0.0) - self.avg_f)
        still = (avg_v <= c.settle_slip_m_s) & (avg_w <= c.settle_rad_s)
        tracked = avg_fe <= c.settle_force_frac * op.maximum(fd, 1e-6)
        calm_now = op.where(regrasp, still & tracked, still)
        # calm_since: when the calm began (NaN while not calm).
        calm_since = self.calm_since = op.where(
            calm_now, op.finite_or(self.calm_since, t), math.nan
        )
        calm = calm_now & (t - calm_since >= c.settle_s - TIME_EPS_S)
        slipping = (v > c.slip_detect_m_s) | (w > c.slip_detect_rad_s)
        over = (dist - self.ref_distance > c.slip_limit_m) | (
            ang - self.ref_angle > c.angle_limit_rad
        )
        # Force flatness: dF/dt of the averaged force over consecutive windows of
        # flat_window_s (the windows restart at every transition).
        flat_ref_t = self.flat_ref_t
        due = op.not_(t - flat_ref_t < c.flat_window_s - TIME_EPS_S)
        ok = due & op.isfinite(flat_ref_t)
        flat_rate = self.flat_rate = op.where(
            ok, (avg_f - self.flat_ref_f) / op.maximum(t - flat_ref_t, 1e-9), self.flat_rate
        )
        self.flat_ref_t = op.where(due, t, flat_ref_t)
        self.flat_ref_f = op.where(due, avg_f, self.flat_ref_f)
        flat = abs(flat_rate) <= c.flat_rate_n_s
        stopped_now = (abs(v) <= c.settle_slip_m_s) & (abs(w) <= c.settle_rad_s)
        in_state = t - self.entered
        # Not lifted / dropped (after the lift started; lift_t is NaN before).
        after_lift = working | hold
        lift_over_t = op.not_(since_lift < c.lift_duration_s - TIME_EPS_S)
        lift_window = after_lift & op.not_(lift_over_t)
        at_lift_speed = abs(v - c.lift_speed_m_s) <= c.lift_match_frac * c.lift_speed_m_s
        self.lift_slide_s = self.lift_slide_s + op.where(lift_window & at_lift_speed, step, 0.0)
        armed = c.lift_speed_m_s > 0.0
        not_lifted = (
            armed
            & after_lift
            & lift_over_t
            & (self.lift_slide_s >= c.not_lifted_frac * c.lift_duration_s)
        )
        slip_since_lift = dist - self.lift_ref_distance
        rise = c.lift_speed_m_s * _clip(since_lift, 0.0, c.lift_duration_s)
        height = rise - slip_since_lift
        self.max_height = op.where(after_lift, op.maximum(self.max_height, height), self.max_height)
        # Back on the base: only before the first HOLD (after it the arm may carry the
        # object anywhere, e.g. a transport the supervisor is not told of).
        back_on_base = (
            armed
            & working
            & op.isnan(self.hold_t)
            & (self.max_height >= 2.0 * c.drop_height_m)
            & (height <= c.drop_height_m)
        )
        out_of_pads = after_lift & (slip_since_lift > c.pad_length_m)
        lift_over = in_state >= c.lift_duration_s + c.lift_settle_s - TIME_EPS_S
        released = ((in_state >= c.release_min_s - TIME_EPS_S) & (f <= c.release_force_n)) | (
            in_state >= c.release_max_s - TIME_EPS_S
        )
        # The transitions of the flowchart in priority order: the first that applies wins.
        target, reason = _first_match(
            (
                (release & (st != _IDLE), _RELEASING, R_RELEASE),
                (start & idle, _CLOSING, R_START),
                (watched & op.not_(f_age <= c.stale_s), _FAULT, R_FORCE_STALE),
                (watched & op.not_(s_age <= c.stale_s), _FAULT, R_SLIP_STALE),
                (controller_lost, _FAULT, R_CONTROLLER_LOST),
                (
                    watched & op.not_(op.isfinite(f) & op.isfinite(v) & op.isfinite(w)),
                    _FAULT,
                    R_NONFINITE,
                ),
                (closing & (f > self.contact_force) & slip_seen, _LIFTING, R_CONTACT),
                (closing & (in_state > c.contact_timeout_s + TIME_EPS_S), _TIMEOUT, R_NO_CONTACT),
                ((working | hold) & lift_failed, _FAULT, R_LIFT_FAILED),
                (out_of_pads, _DROPPED, R_OUT_OF_PADS),
                (back_on_base, _DROPPED, R_BACK_ON_BASE),
                (not_lifted, _NOT_LIFTED, R_NOT_LIFTED),
                (working & (since_lift > c.timeout_s + TIME_EPS_S), _TIMEOUT, R_TIMEOUT),
                (lifting & slipping, _REGRASP, R_SLIP),
                (lifting & lift_over & calm, _HOLD, R_LIFTED),
                (regrasp & over, _OPEN_LOOP, R_LIMIT_ADAPTIVE),
                (regrasp & calm, _HOLD, R_SETTLED),
                (
                    (open_loop | ol_check) & (over | (f >= c.hardware_force_n)),
                    _HW_LIMIT,
                    R_LIMIT_OPEN,
                ),
                (
                    open_loop & (in_state >= c.open_loop_step_s - TIME_EPS_S) & stopped_now,
                    _OL_CHECK,
                    R_OL_STOPPED,
                ),
                (ol_check & slipping, _OPEN_LOOP, R_OL_SLIP),
                (ol_check & flat & calm, _HOLD, R_FLAT),
                (
                    ol_check & (in_state >= c.open_loop_check_s - TIME_EPS_S),
                    _OPEN_LOOP,
                    R_OL_NOT_FLAT,
                ),
                (hw_regrasp & calm, _HOLD, R_HW_SETTLED),
                (hold & slipping, _REGRASP, R_SLIP_IN_HOLD),
                (releasing & released, _IDLE, R_RELEASED),
            ),
            n,
        )
        changed = target >= 0
        transitions: list[Transition] = []
        if op.any_(changed):
            transitions = self._apply(
                t, changed, target, reason, f, v, w, dist, ang, f_age, s_age, c_age
            )
        codes = self.codes  # replaced on a transition, never written into: no copy needed
        return Output(codes, self._mode_code[codes], changed & (target == _LIFTING), transitions)

    def _apply(
        self,
        t: float,
        changed: Value,
        target: Value,
        reason: Value,
        f: Value,
        v: Value,
        w: Value,
        dist: Value,
        ang: Value,
        f_age: Value,
        s_age: Value,
        c_age: Value,
    ) -> list[Transition]:
        """Enter the target states where ``changed``; return the transitions.

        The transitions are also kept in :attr:`history`.
        """
        c, codes = self.config, self.codes
        out = []
        for i in take(self._index, changed):
            i = int(i)
            code_ = int(_item(reason, i))
            if code_ == R_LIFT_FAILED:
                why = f"lift failed: {self._lift_failure.pop(i, 'no reason given')}"
            else:
                why = _reason(
                    code_,
                    c,
                    _item(f, i),
                    _item(v, i),
                    _item(w, i),
                    _item(f_age, i),
                    _item(s_age, i),
                    _item(c_age, i),
                )
                why = self._detail(code_, why, i, t, _item(dist, i))
            out.append(
                Transition(t, i, STATES[int(_item(codes, i))], STATES[int(_item(target, i))], why)
            )
        nan = math.nan
        self.codes = where(changed, target, codes)
        self.entered = where(changed, t, self.entered)
        self.calm_since = where(changed, nan, self.calm_since)
        self.flat_ref_t = where(changed, nan, self.flat_ref_t)
        self.flat_rate = where(changed, math.inf, self.flat_rate)
        # The open-loop regrasp's slip limits count from its start, across its steps.
        ol_step = changed & (
            ((target == _OL_CHECK) & (codes == _OPEN_LOOP))
            | ((target == _OPEN_LOOP) & (codes == _OL_CHECK))
        )
        new_ref = changed & not_(ol_step)
        self.ref_distance = where(new_ref, dist, self.ref_distance)
        self.ref_angle = where(new_ref, ang, self.ref_angle)
        # A fresh grasp (CLOSING) forgets the times of the previous one.
        restart = changed & (target == _CLOSING)
        to_lifting = changed & (target == _LIFTING)
        self.lift_t = where(to_lifting, t, where(restart, nan, self.lift_t))
        self.lift_ref_distance = where(to_lifting, dist, self.lift_ref_distance)
        self.lift_slide_s = where(to_lifting, 0.0, self.lift_slide_s)
        self.max_height = where(to_lifting, 0.0, self.max_height)
        onset = changed & (target == _REGRASP) & isnan(self.slip_onset_t)
        self.slip_onset_t = where(onset, t, where(restart, nan, self.slip_onset_t))
        to_hold = changed & (target == _HOLD)
        self.hold_t = where(to_hold, t, where(restart, nan, self.hold_t))
        self.slip_seen = self.slip_seen & not_(restart)
        self.history.extend(out)
        return out

    def _detail(self, code_: int, why: str, i: int, t: float, dist: float) -> str:
        """Return the reasons that need the machine's own records (lift, slide time)."""
        c = self.config
        slip = (dist - float(_item(self.lift_ref_distance, i))) * 1e3
        if code_ == R_NOT_LIFTED:
            return (
                f"not lifted: the surface moved at the lift speed "
                f"({c.lift_speed_m_s * 1e3:g} mm/s) for "
                f"{float(_item(self.lift_slide_s, i)):.2f} s of the "
                f"{c.lift_duration_s:g} s lift: the fingers slid along a standing object"
            )
        if code_ == R_BACK_ON_BASE:
            rise = (
                c.lift_speed_m_s
                * min(max(t - float(_item(self.lift_t, i)), 0.0), c.lift_duration_s)
                * 1e3
            )
            return (
                f"dropped: slipped {slip:.1f} mm since the lift while the fingers rose "
                f"{rise:.1f} mm (carried up to "
                f"{float(_item(self.max_height, i)) * 1e3:.1f} mm): back on its base"
            )
        if code_ == R_OUT_OF_PADS:
            return (
                f"dropped: slipped {slip:.1f} mm since the lift, beyond the "
                f"{c.pad_length_m * 1e3:g} mm pads"
            )
        return why


def _clip(x: Value, lo: float, hi: float) -> Value:
    """``x`` limited to [lo, hi]; NaN stays NaN."""
    if isinstance(x, np.ndarray):
        return np.clip(x, lo, hi)
    return x if x != x else min(max(x, lo), hi)


def _reason(code_: int, c: SupervisorConfig, f, v, w, f_age, s_age, c_age) -> str:
    if code_ == R_CONTACT:
        return f"bilateral contact: F = {f:.2f} N and surface motion seen by the mice"
    if code_ == R_SLIP:
        return f"slip detected: v = {v * 1e3:.2f} mm/s, w = {w:.3f} rad/s"
    if code_ == R_FORCE_STALE:
        return f"force stream stale ({f_age * 1e3:.0f} ms without a sample)"
    if code_ == R_SLIP_STALE:
        return f"slip stream stale ({s_age * 1e3:.0f} ms without a sample)"
    if code_ == R_CONTROLLER_LOST:
        silent = "no output yet" if c_age == math.inf else f"{c_age * 1e3:.0f} ms without an output"
        return f"controller stream stale: grasp_controller lost ({silent}, slip samples arrive)"
    if code_ == R_TIMEOUT:
        return f"grasp not settled {c.timeout_s:g} s after the lift: user intervention needed"
    if code_ == R_NO_CONTACT:
        return (
            f"no contact {c.contact_timeout_s:g} s after the closing began: "
            "user intervention needed"
        )
    return _FIXED_REASONS[code_]


_FIXED_REASONS = {
    R_RELEASE: "release requested",
    R_START: "grasp requested",
    R_NONFINITE: "non-finite measurement",
    R_LIFTED: "lifted without slip",
    R_LIMIT_ADAPTIVE: "slip limit exceeded in the adaptive regrasp",
    R_SETTLED: "slip stopped and force error settled",
    R_LIMIT_OPEN: "slip limit exceeded in the open-loop regrasp",
    R_FLAT: "force flat and slip stopped with the fingers stopped",
    R_OL_STOPPED: "slip stopped: fingers stopped to check the force",
    R_OL_SLIP: "slip again: closing another step",
    R_OL_NOT_FLAT: "force not flat or slip not stopped: closing another step",
    R_NOT_LIFTED: "not lifted",
    R_BACK_ON_BASE: "dropped: back on its base",
    R_OUT_OF_PADS: "dropped: out of the pads",
    R_HW_SETTLED: "slip stopped at the hardware-limited force",
    R_SLIP_IN_HOLD: "slip in hold",
    R_RELEASED: "released",
}
