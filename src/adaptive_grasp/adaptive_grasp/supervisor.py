"""The grasp supervisor: the flowcharts of figures 2.4 and 3.16 as a pure state machine.

One click (``start``) runs: CLOSING (initial grasp: close slowly until the FSR reads more
than ``contact_force_n`` and a mouse has seen at least ``contact_slip_m_s`` of surface
motion since the closing began: bilateral contact) -> LIFTING (the lift is requested; the
contact force is held) -> REGRASP (the adaptive law runs once slip is seen) -> HOLD (slip
has ceased, v, w -> 0, and |F_e| is small for ``settle_s``). Around it:

* TIMEOUT: the grasp did not finish within ``timeout_s`` (10 s in the thesis) of the
  lift: the force is held and the user is asked to intervene.
* Slip-limit fallbacks: if the object slips more than ``slip_limit_m`` (or turns more
  than ``angle_limit_rad``) during the adaptive regrasp, OPEN_LOOP_REGRASP closes at a
  constant speed until the force is flat (dF/dt below ``flat_rate_n_s``) or the slip
  stops; if it still slips past the limit, HARDWARE_LIMIT_REGRASP squeezes to the
  hardware-limited force.
* FAULT: a stream went stale (no sample for ``stale_s``) while the fingers work: the
  fingers stop where they are (force kept) and the reason is reported.
* RELEASING -> IDLE on ``release``.

The supervisor is driven by ``update(t, inputs)`` and returns the controller mode and
whether the lift should start; every transition is recorded with its reason. It is
vectorised: one machine per object, all stepped together (the evaluation harness runs
thousands at once; a node runs one), with every state and timer an explicit array.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from grasp_common.arrays import as_vector


class State(enum.StrEnum):
    IDLE = "idle"
    CLOSING = "closing"
    LIFTING = "lifting"
    REGRASP = "regrasp"
    OPEN_LOOP_REGRASP = "open_loop_regrasp"
    HARDWARE_LIMIT_REGRASP = "hardware_limit_regrasp"
    HOLD = "hold"
    TIMEOUT = "timeout"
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
    State.HARDWARE_LIMIT_REGRASP: Mode.HARDWARE_LIMIT,
    State.HOLD: Mode.HOLD_FORCE,
    State.TIMEOUT: Mode.HOLD_FORCE,
    State.FAULT: Mode.STOP,
    State.RELEASING: Mode.OPEN,
}

ACTIVE = frozenset({State.CLOSING, State.LIFTING, State.REGRASP, State.OPEN_LOOP_REGRASP,
                    State.HARDWARE_LIMIT_REGRASP, State.HOLD, State.TIMEOUT})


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
    timeout_s: float = 10.0
    slip_limit_m: float = 0.02
    angle_limit_rad: float = 0.6
    flat_rate_n_s: float = 0.2
    flat_window_s: float = 0.3
    stale_s: float = 0.1
    release_force_n: float = 0.2
    release_min_s: float = 0.5
    release_max_s: float = 3.0
    hardware_force_n: float = 25.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
                raise ValueError(f"SupervisorConfig.{name} must be > 0, got {value!r}")


STATES = tuple(State)
_IDX = {s: i for i, s in enumerate(STATES)}
_MODE_IDX = {m: i for i, m in enumerate(Mode)}
MODE_CODES = np.array([_MODE_IDX[MODE_OF_STATE[s]] for s in STATES], dtype=np.int8)
_ACTIVE = np.array([s in ACTIVE for s in STATES])


def code(state: State) -> int:
    """The integer code of a state in the supervisor's state array."""
    return _IDX[state]


@dataclass
class Inputs:
    """What the supervisor watches at one instant (scalars, or arrays of one per object)."""

    force: np.ndarray | float  # F_a from the FSR, N
    f_d: np.ndarray | float  # current F_d of the controller, N
    v: np.ndarray | float  # m/s
    w: np.ndarray | float  # rad/s
    v1: np.ndarray | float = math.nan  # per-mouse velocities for the contact test (nan: v)
    v2: np.ndarray | float = math.nan
    slip_distance: np.ndarray | float = 0.0  # integrated slip, m
    slip_angle: np.ndarray | float = 0.0  # integrated slip angle, rad
    force_age: np.ndarray | float = 0.0  # seconds since the last FSR sample
    slip_age: np.ndarray | float = 0.0  # seconds since the last slip sample


@dataclass
class Transition:
    t: float
    index: int  # which object (0 for a node)
    source: State
    target: State
    reason: str

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}: {self.reason}"


@dataclass
class Output:
    state: np.ndarray  # state codes (see STATES)
    mode: np.ndarray  # mode codes (see Mode)
    request_lift: np.ndarray  # bool: entered LIFTING on this update
    transitions: list[Transition]


class Supervisor:
    """Figure 3.16 as ``n`` state machines stepped together; call ``update`` per sample."""

    def __init__(self, config: SupervisorConfig | None = None, n: int = 1,
                 contact_force: np.ndarray | float | None = None) -> None:
        """``contact_force`` overrides ``config.contact_force_n`` per object (N)."""
        if n < 1:
            raise ValueError("n must be >= 1")
        self.config = config or SupervisorConfig()
        self.n = n
        cf = self.config.contact_force_n if contact_force is None else contact_force
        self.contact_force = np.broadcast_to(np.asarray(cf, float), (n,)).copy()
        nan = np.full(n, math.nan)
        self.codes = np.full(n, _IDX[State.IDLE], dtype=np.int8)
        self.entered = np.zeros(n)
        self.lift_t = nan.copy()
        self.calm_since = nan.copy()
        self.ref_distance = np.zeros(n)
        self.ref_angle = np.zeros(n)
        self.flat_ref_t = nan.copy()
        self.flat_ref_f = np.zeros(n)
        self.flat_rate = np.full(n, math.inf)
        self.slip_onset_t = nan.copy()
        self.hold_t = nan.copy()
        self.slip_seen = np.zeros(n, bool)  # the mouse finger has touched (latched)
        self.avg_v = np.zeros(n)  # exponential averages of |v|, |w|, |F_e| for settling
        self.avg_w = np.zeros(n)
        self.avg_fe = np.zeros(n)
        self._last_t = math.nan
        self._start = np.zeros(n, bool)
        self._release = np.zeros(n, bool)
        self.history: list[Transition] = []

    # -------------------------------------------------------------- views
    @property
    def state(self) -> State:
        """The state of object 0 (the node's single machine)."""
        return STATES[int(self.codes[0])]

    @property
    def mode(self) -> Mode:
        return MODE_OF_STATE[self.state]

    def states(self) -> list[State]:
        return [STATES[int(c)] for c in self.codes]

    # -------------------------------------------------------------- commands
    def start(self, index: int = 0) -> tuple[bool, str]:
        """One click: start a grasp (only from IDLE)."""
        if self.codes[index] != _IDX[State.IDLE]:
            return False, f"cannot start a grasp in state '{STATES[int(self.codes[index])]}'"
        if self._start[index]:
            return False, "a grasp is already starting"
        self._start[index] = True
        return True, "grasp started"

    def start_all(self) -> None:
        self._start[self.codes == _IDX[State.IDLE]] = True

    def release(self, index: int = 0) -> tuple[bool, str]:
        """Open the gripper (from any state but IDLE)."""
        if self.codes[index] == _IDX[State.IDLE]:
            return False, "already idle"
        self._release[index] = True
        return True, "releasing"

    # -------------------------------------------------------------- machine
    def update(self, t: float, x: Inputs) -> Output:
        """Advance every machine to time ``t`` with the latest inputs."""
        c, n = self.config, self.n
        f, fd = as_vector(x.force, n), as_vector(x.f_d, n)
        v, w = as_vector(x.v, n), as_vector(x.w, n)
        v1, v2 = as_vector(x.v1, n), as_vector(x.v2, n)
        v1 = np.where(np.isnan(v1), v, v1)
        v2 = np.where(np.isnan(v2), v, v2)
        dist, ang = as_vector(x.slip_distance, n), as_vector(x.slip_angle, n)
        f_age, s_age = as_vector(x.force_age, n), as_vector(x.slip_age, n)
        st = self.codes
        target = np.full(n, -1, dtype=np.int8)
        reason = np.zeros(n, dtype=np.int8)

        def go(mask: np.ndarray, state: State, why: int) -> None:
            m = mask & (target < 0)
            target[m] = _IDX[state]
            reason[m] = why

        is_ = {s: st == _IDX[s] for s in STATES}
        go(self._release & ~is_[State.IDLE], State.RELEASING, R_RELEASE)
        go(self._start & is_[State.IDLE], State.CLOSING, R_START)
        self._start[:] = False
        self._release[:] = False
        # Stale or broken streams while the fingers work -> FAULT (fingers stop).
        watched = _ACTIVE[st] & ~is_[State.TIMEOUT]
        go(watched & ~(f_age <= c.stale_s), State.FAULT, R_FORCE_STALE)
        go(watched & ~(s_age <= c.stale_s), State.FAULT, R_SLIP_STALE)
        go(watched & ~(np.isfinite(f) & np.isfinite(v) & np.isfinite(w)), State.FAULT,
           R_NONFINITE)
        # Initial grasp: bilateral contact.
        # The FSR confirms one finger, the mice (any motion seen while closing) the other.
        closing = is_[State.CLOSING]
        self.slip_seen |= closing & (np.maximum(np.abs(v1), np.abs(v2)) >= c.contact_slip_m_s)
        go(closing & (f > self.contact_force) & self.slip_seen, State.LIFTING, R_CONTACT)
        # Timeout after the lift.
        since_lift = np.where(np.isfinite(self.lift_t), t - self.lift_t, 0.0)
        working = (is_[State.LIFTING] | is_[State.REGRASP] | is_[State.OPEN_LOOP_REGRASP]
                   | is_[State.HARDWARE_LIMIT_REGRASP])
        go(working & (since_lift > c.timeout_s), State.TIMEOUT, R_TIMEOUT)
        # Calm: averaged |v|, |w| ~ 0 (and |F_e| small where asked) held for settle_s. The
        # averages keep single-count glitches of the mice from resetting the timer.
        step = 0.0 if math.isnan(self._last_t) else max(t - self._last_t, 0.0)
        self._last_t = t
        k = step / (c.settle_tau_s + step)
        self.avg_v += k * (np.nan_to_num(np.abs(v), nan=1.0) - self.avg_v)
        self.avg_w += k * (np.nan_to_num(np.abs(w), nan=1.0) - self.avg_w)
        self.avg_fe += k * (np.nan_to_num(np.abs(f - fd), nan=1e3) - self.avg_fe)
        still = (self.avg_v <= c.settle_slip_m_s) & (self.avg_w <= c.settle_rad_s)
        tracked = self.avg_fe <= c.settle_force_frac * np.maximum(fd, 1e-6)
        calm_now = np.where(is_[State.REGRASP], still & tracked, still)
        self.calm_since = np.where(calm_now, np.where(np.isnan(self.calm_since), t,
                                                      self.calm_since), math.nan)
        calm = calm_now & (t - self.calm_since >= c.settle_s)
        slipping = (v > c.slip_detect_m_s) | (w > c.slip_detect_rad_s)
        over = ((dist - self.ref_distance > c.slip_limit_m)
                | (ang - self.ref_angle > c.angle_limit_rad))
        # Force flatness: dF/dt over consecutive windows of flat_window_s.
        due = ~(t - self.flat_ref_t < c.flat_window_s)
        ok = due & np.isfinite(self.flat_ref_t)
        self.flat_rate = np.where(ok, (f - self.flat_ref_f) / np.maximum(
            t - self.flat_ref_t, 1e-9), self.flat_rate)
        self.flat_ref_t = np.where(due, t, self.flat_ref_t)
        self.flat_ref_f = np.where(due, f, self.flat_ref_f)
        flat = np.abs(self.flat_rate) <= c.flat_rate_n_s

        lifting = is_[State.LIFTING]
        go(lifting & slipping, State.REGRASP, R_SLIP)
        lift_over = t - self.entered >= c.lift_duration_s + c.lift_settle_s
        go(lifting & lift_over & calm, State.HOLD, R_LIFTED)
        go(is_[State.REGRASP] & over, State.OPEN_LOOP_REGRASP, R_LIMIT_ADAPTIVE)
        go(is_[State.REGRASP] & calm, State.HOLD, R_SETTLED)
        ol = is_[State.OPEN_LOOP_REGRASP]
        go(ol & (over | (f >= c.hardware_force_n)), State.HARDWARE_LIMIT_REGRASP, R_LIMIT_OPEN)
        go(ol & flat & calm, State.HOLD, R_FLAT)
        go(is_[State.HARDWARE_LIMIT_REGRASP] & calm, State.HOLD, R_HW_SETTLED)
        go(is_[State.HOLD] & slipping, State.REGRASP, R_SLIP_IN_HOLD)
        rel_t = t - self.entered
        released = ((rel_t >= c.release_min_s) & (f <= c.release_force_n)) | (
            rel_t >= c.release_max_s)
        go(is_[State.RELEASING] & released, State.IDLE, R_RELEASED)

        changed = target >= 0
        transitions: list[Transition] = []
        lift = np.zeros(n, bool)
        if changed.any():
            transitions = self._apply(t, changed, target, reason, f, v, w, v1, v2, dist, ang,
                                      f_age, s_age)
            lift = changed & (target == _IDX[State.LIFTING])
        return Output(self.codes.copy(), MODE_CODES[self.codes], lift, transitions)

    def _apply(self, t, changed, target, reason, f, v, w, v1, v2, dist, ang, f_age, s_age):
        idx = np.flatnonzero(changed)
        new = target[idx]
        out = []
        for i, tgt in zip(idx, new, strict=True):
            why = _reason(int(reason[i]), self.config, f[i], v[i], w[i], v1[i], v2[i],
                          f_age[i], s_age[i])
            out.append(Transition(t, int(i), STATES[int(self.codes[i])], STATES[int(tgt)], why))
        self.codes[idx] = new
        self.entered[idx] = t
        self.calm_since[idx] = math.nan
        self.flat_ref_t[idx] = math.nan
        self.flat_rate[idx] = math.inf
        self.ref_distance[idx] = dist[idx]
        self.ref_angle[idx] = ang[idx]
        to = {s: idx[new == _IDX[s]] for s in (State.LIFTING, State.REGRASP, State.HOLD,
                                              State.CLOSING)}
        self.lift_t[to[State.LIFTING]] = t
        onset = to[State.REGRASP]
        onset = onset[np.isnan(self.slip_onset_t[onset])]
        self.slip_onset_t[onset] = t
        self.hold_t[to[State.HOLD]] = t
        for arr in (self.lift_t, self.slip_onset_t, self.hold_t):
            arr[to[State.CLOSING]] = math.nan
        self.slip_seen[to[State.CLOSING]] = False
        self.history.extend(out)
        return out


(R_RELEASE, R_START, R_FORCE_STALE, R_SLIP_STALE, R_NONFINITE, R_CONTACT, R_TIMEOUT, R_SLIP,
 R_LIFTED, R_LIMIT_ADAPTIVE, R_SETTLED, R_LIMIT_OPEN, R_FLAT, R_HW_SETTLED, R_SLIP_IN_HOLD,
 R_RELEASED) = range(16)


def _reason(code_: int, c: SupervisorConfig, f, v, w, v1, v2, f_age, s_age) -> str:
    if code_ == R_CONTACT:
        return f"bilateral contact: F = {f:.2f} N and surface motion seen by the mice"
    if code_ == R_SLIP:
        return f"slip detected: v = {v * 1e3:.2f} mm/s, w = {w:.3f} rad/s"
    if code_ == R_FORCE_STALE:
        return f"force stream stale ({f_age * 1e3:.0f} ms without a sample)"
    if code_ == R_SLIP_STALE:
        return f"slip stream stale ({s_age * 1e3:.0f} ms without a sample)"
    if code_ == R_TIMEOUT:
        return f"grasp not settled {c.timeout_s:g} s after the lift: user intervention needed"
    return _FIXED_REASONS[code_]


_FIXED_REASONS = {
    R_RELEASE: "release requested",
    R_START: "grasp requested",
    R_NONFINITE: "non-finite measurement",
    R_LIFTED: "lifted without slip",
    R_LIMIT_ADAPTIVE: "slip limit exceeded in the adaptive regrasp",
    R_SETTLED: "slip stopped and force error settled",
    R_LIMIT_OPEN: "slip limit exceeded in the open-loop regrasp",
    R_FLAT: "force flat and slip stopped",
    R_HW_SETTLED: "slip stopped at the hardware-limited force",
    R_SLIP_IN_HOLD: "slip in hold",
    R_RELEASED: "released",
}
