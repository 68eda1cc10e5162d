"""Closed-loop simulation of the whole system, faster than real time, many objects at once.

``simulate`` wires plant -> sensor models (FSR at 62.5 Hz, two mice at 1 kHz) -> slip
filter -> supervisor -> controller -> driver limits -> plant with the same core classes the
ROS nodes run, every one vectorised over the objects, and returns per-object metrics and,
for the objects asked for, the time series of the thesis figures.

Each object's metrics keep two views apart (see :mod:`.outcomes`): ``outcome``, the ground
truth of the plant where the grasp failed (crushed, dropped, not lifted) and else the
supervisor's conclusion, and ``supervisor_outcome``, what the supervisor alone concluded
from its final state and the fallback states it passed through; ``supervisor_disagrees``
marks a hold the ground truth contradicts. Settling (``settling_s``) runs from the first
to the last true relative slip above :data:`.outcomes.MOTION_THRESHOLD_M_S` (or its
rotational equivalent at the mice), as the thesis read it off the slip velocity of
figures 3.6-3.15; ``settling_supervisor_s`` is the supervisor's own figure, from its
detection of the slip (REGRASP) to its HOLD.

Transport (``RunConfig.transport``): ``transport_delay_s`` after an object's first HOLD,
once the lift is over and its hold force is settled (a relaxing law's search over: the
grasp is done), the arm moves it (:class:`gripper_sim.plant.TransportParams`: up
and back down, peak 0.5 g by default) while the supervisor and the controller go on as
before (slip in hold starts a regrasp); the run is longer by the delay, the move and 1 s.
Each object then reports ``transport_slip_mm`` (translational slip from the transport's
start to the end of the run), ``transport_angle_rad`` and ``dropped_in_transport``
(dropped, and it was in the fingers when the transport began); a drop in transport is a
drop in ``outcome``.

The supervisor is told the plant's lift (:func:`supervisor_for_lift`): its
``lift_speed_m_s`` (0 when the base is removed) and ``lift_duration_s`` (height / speed).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from adaptive_grasp.controller import ControllerConfig, GraspController, SampleLoop
from adaptive_grasp.laws import LawInput
from adaptive_grasp.supervisor import STATES, Inputs, State, Supervisor, SupervisorConfig, code
from fsr_driver.fsr_model import FsrModel, FsrParams
from grasp_common.arrays import (
    Value,
    any_,
    copy,
    full,
    is_array,
    isfinite,
    isnan,
    not_,
    ops,
    values,
    where,
)
from grasp_common.constants import G
from grasp_eval.outcomes import (
    DROPPED,
    MOTION_THRESHOLD_M_S,
    classify,
    fallback_of,
    minimal_force_final,
    motion_threshold_rad_s,
    pct_f_dev,
    settling_time,
    supervisor_disagrees,
    supervisor_outcome,
)
from gripper_sim.driver_core import DriverLimits, limit_command
from gripper_sim.objects import GraspObject
from gripper_sim.plant import GripperParams, GripperPlant, LiftMode, LiftParams, TransportParams
from slip_sensor.mouse_model import MousePair, MouseParams
from slip_sensor.slip_filter import SlipFilter, SlipFilterParams, slip_velocities

FSR_PERIOD_STEPS = 16  # 62.5 Hz at a 1 kHz step
SUPERVISOR_PERIOD_STEPS = 10  # the supervisor runs at 100 Hz, as its node's timer does
RECORD_BLOCK = 1000  # recorded rows are moved into the series' array every so many steps
SERIES_SIGNALS = (
    "force",
    "true_force",
    "f_d",
    "f_dv",
    "f_dw",
    "v",
    "w",
    "true_v",
    "true_w",
    "v_g",
    "state",
)  # the recorded fields of :class:`Series`, in the order of a recorded row


@dataclass(frozen=True)
class SensorConfig:
    """Realistic sensor models (default) or ideal sensors (true F_a, v, w)."""

    realistic: bool = True
    fsr: FsrParams = field(default_factory=FsrParams)
    mouse: MouseParams = field(default_factory=MouseParams)
    filter: SlipFilterParams = field(default_factory=SlipFilterParams)
    seed: int | None = 0


@dataclass(frozen=True)
class RunConfig:
    """Everything one simulated run needs besides the objects."""

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    gripper: GripperParams = field(default_factory=GripperParams)
    lift: LiftParams = field(default_factory=LiftParams)
    driver: DriverLimits = field(default_factory=DriverLimits)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    duration_s: float = 15.0
    dt: float = 1e-3
    g: float = G
    use_initial_force: bool = True  # the initial grasp ends at the experiment's force
    stop_when_settled: bool = True  # end early once every object is settled
    transport: TransportParams | None = None  # move the held objects (None: no transport)
    transport_delay_s: float = 0.5  # after the first HOLD
    fsr_timeout_s: float = 0.05  # a force older at a slip sample commands 0 (the node's)
    # The steps (within their periods) at which the FSR is sampled and the supervisor
    # updates after the click at step 0 (which the supervisor always sees): a live grasp
    # meets them at any phase. scripts/phase_spread.py measures what the phase changes.
    fsr_phase_steps: int = 0
    supervisor_phase_steps: int = 0

    def __post_init__(self) -> None:
        if not (0 < self.duration_s <= 600):
            raise ValueError("duration_s must be in (0, 600] s")
        if not (0 <= self.transport_delay_s <= 60):
            raise ValueError("transport_delay_s must be in [0, 60] s")
        if not 0 <= self.fsr_phase_steps < FSR_PERIOD_STEPS:
            raise ValueError(f"fsr_phase_steps must be in [0, {FSR_PERIOD_STEPS})")
        if not 0 <= self.supervisor_phase_steps < SUPERVISOR_PERIOD_STEPS:
            raise ValueError(f"supervisor_phase_steps must be in [0, {SUPERVISOR_PERIOD_STEPS})")
        if abs(self.dt - 1e-3) > 1e-12:
            raise ValueError("the harness runs at the sensors' 1 kHz step (dt = 1e-3 s)")


@dataclass
class Series:
    """Time series of the recorded objects, shape (steps, recorded objects)."""

    t: np.ndarray
    force: np.ndarray  # measured F_a (FSR), N
    true_force: np.ndarray
    f_d: np.ndarray
    f_dv: np.ndarray
    f_dw: np.ndarray
    v: np.ndarray  # filtered, m/s
    w: np.ndarray  # filtered, rad/s
    true_v: np.ndarray
    true_w: np.ndarray
    v_g: np.ndarray
    state: np.ndarray  # supervisor state codes
    index: list[int]  # which objects


@dataclass
class RunResult:
    """What :func:`simulate` returns.

    The objects, their metrics and transitions, the recorded series, the configuration, the step
    count and the controller.
    """

    objects: list[GraspObject]
    metrics: list[dict]
    transitions: list[list[str]]
    series: Series | None
    config: RunConfig
    steps: int
    controller: GraspController | None = None  # the controller at the end of the run


def supervisor_for_lift(sup: SupervisorConfig, lift: LiftParams) -> SupervisorConfig:
    """``sup`` told the plant's lift: its speed (0: the base is removed) and duration."""
    if lift.mode is LiftMode.REMOVE_BASE:
        return replace(sup, lift_speed_m_s=0.0)
    return replace(
        sup, lift_speed_m_s=lift.speed_m_s, lift_duration_s=lift.height_m / lift.speed_m_s
    )


def simulate(
    objects: Sequence[GraspObject],
    config: RunConfig | None = None,
    record: Sequence[int] = (),
    progress=None,
) -> RunResult:
    """Run one-click grasps of ``objects`` in parallel; see the module docstring.

    ``record`` lists the object indices whose time series are kept. ``progress`` is an
    optional callable taking the fraction done (for a progress bar). One object runs every
    core in scalar mode (Python floats, as the nodes do), several in array mode; object i
    draws the same noise either way (one seeded stream per object).
    """
    cfg = config or RunConfig()
    objects = list(objects)
    scalar = len(objects) == 1
    n = None if scalar else len(objects)
    transport = cfg.transport
    plant = GripperPlant(
        objects,
        cfg.gripper,
        cfg.lift,
        cfg.dt,
        cfg.g,
        scalar=scalar,
        transport=transport or TransportParams(),
    )
    sc = cfg.sensors
    rng_seed = sc.seed
    mice = MousePair(sc.mouse, n=n, seed=None if rng_seed is None else rng_seed + 1)
    fsr = FsrModel(sc.fsr, n=n, seed=None if rng_seed is None else rng_seed + 2)
    filt = SlipFilter(sc.filter, n=n)
    contact = values(
        n,
        [
            max(cfg.supervisor.contact_force_n, o.initial_force_n)
            if cfg.use_initial_force
            else cfg.supervisor.contact_force_n
            for o in objects
        ],
    )
    sup = Supervisor(supervisor_for_lift(cfg.supervisor, cfg.lift), n=n, contact_force=contact)
    ctrl = GraspController(cfg.controller, n=n)
    # the node's per-sample rules (dt guard, stale force, slip angle); the FSR's 16 ms
    # samples are never older than fsr_timeout here
    loop = SampleLoop(ctrl, fsr_timeout_s=cfg.fsr_timeout_s)
    phi = values(n, [o.roll_rad for o in objects])
    duration = cfg.duration_s
    if transport is not None:
        duration += cfg.transport_delay_s + transport.total_s + 1.0
    steps = round(duration / cfg.dt)
    hold_code = code(State.HOLD)
    transport_theta0 = full(n, math.nan)
    transport_on_base0 = full(n, 0.0)
    rec = list(record)
    # The recorded signals: one row per step (one object: its floats packed as doubles;
    # else a tuple of arrays of the recorded objects), moved into ``buf`` (steps, signal,
    # object) every RECORD_BLOCK steps.
    buf = np.zeros((steps, len(SERIES_SIGNALS), len(rec))) if rec else None
    rows: list = []
    pack_row = struct.Struct(f"={len(SERIES_SIGNALS)}d").pack
    rows_from = 0  # the step of rows[0]
    pick = None if scalar else np.asarray(rec, dtype=np.intp)
    sup.start_all()
    out = plant.output()
    prev1, prev2 = out.surface1, out.surface2
    f_meas = full(n, 0.0)
    f_age = full(n, 0.0)
    slip_at_onset = full(n, math.nan)
    onset_code = code(State.REGRASP)
    settled_codes = {
        code(s) for s in (State.HOLD, State.TIMEOUT, State.FAULT, State.NOT_LIFTED, State.DROPPED)
    }
    dt = cfg.dt
    separation = cfg.gripper.sensor_separation_m
    # True motion for settling: the start of the first step that ends with relative slip
    # above the threshold and the end of the last one (N moving steps span N dt).
    motion_v, motion_w = MOTION_THRESHOLD_M_S, motion_threshold_rad_s(separation)
    first_motion = full(n, math.nan)
    last_motion = full(n, math.nan)
    k_end = steps
    op = ops(n)
    realistic, stop_when_settled = sc.realistic, cfg.stop_when_settled
    fsr_phase, sup_phase = cfg.fsr_phase_steps, cfg.supervisor_phase_steps
    measure_pair, update_pair = mice.measure_pair, filt.update_pair
    loop_step, plant_step, driver = loop.step, plant.step, cfg.driver
    maximum, any_ = op.maximum, op.any_
    x = LawInput(f_meas, 0.0, 0.0, 0.0, phi)  # the controller's sample, updated every step
    for k in range(steps):
        t = k * dt
        if realistic:
            p1, p2 = measure_pair(out.surface1, out.surface2, out.in_contact)
            est = update_pair(p1, p2)
            v, w, v1, v2 = est.v, est.w, est.v1, est.v2
            dist, ang = est.distance, est.angle
            if k % FSR_PERIOD_STEPS == fsr_phase:
                f_meas = fsr.measure(out.force).force_n
                f_age = full(n, 0.0)
            else:
                f_age = f_age + dt
        else:  # ideal: exact surface velocities under the mice, true force
            v1, v2 = (out.surface1 - prev1) / dt, (out.surface2 - prev2) / dt
            prev1, prev2 = out.surface1, out.surface2
            v, w = slip_velocities(v1, v2, separation)
            dist, ang = copy(plant.state.slip), copy(plant.state.theta)
            f_meas = out.force
        if k % SUPERVISOR_PERIOD_STEPS == sup_phase or k == 0:
            so = sup.update(
                t,
                Inputs(
                    force=f_meas,
                    f_d=ctrl.last.f_d,
                    v=v,
                    w=w,
                    v1=v1,
                    v2=v2,
                    slip_distance=dist,
                    slip_angle=ang,
                    force_age=f_age,
                ),
            )
            if any_(so.request_lift):
                plant.start_lift(so.request_lift)
            if transport is not None:
                due = (
                    (so.state == hold_code)
                    & (t - sup.hold_t >= cfg.transport_delay_s)
                    & not_(plant.state.lifting)
                    & not_(ctrl.relaxing)
                    & isnan(plant.state.transport_t0)
                )
                if any_(due):
                    ps = plant.state
                    transport_theta0 = where(due, ps.theta, transport_theta0)
                    transport_on_base0 = where(due, 1.0 * ps.on_base, transport_on_base0)
                    plant.start_transport(due)
            onset = (so.state == onset_code) & isnan(slip_at_onset)
            slip_at_onset = where(onset, plant.state.slip, slip_at_onset)
        x.force, x.v, x.w = f_meas, v, w  # (the cores keep no input: one sample object)
        v_g, co = loop_step(k * 1_000_000, so.mode, x, f_age)
        effort = maximum(f_meas, out.force)  # the gripper's own effort reading
        v_cmd = limit_command(v_g, effort, out.gap, driver)
        if buf is not None:  # in the order of SERIES_SIGNALS
            row = (
                f_meas,
                out.force,
                co.f_d,
                co.f_dv,
                co.f_dw,
                v,
                w,
                out.v,
                out.w,
                v_cmd,
                so.state,
            )
            rows.append(pack_row(*row) if scalar else tuple(a[pick] for a in row))
            if len(rows) == RECORD_BLOCK:
                rows_from = _flush(buf, rows, rows_from)
        out = plant_step(v_cmd)
        moving = (out.v > motion_v) | (out.w > motion_w)  # the plant keeps v, w >= 0
        if any_(moving):
            first_motion = op.where(moving & op.isnan(first_motion), t, first_motion)
            last_motion = op.where(moving, t + dt, last_motion)
        if progress is not None and k % 500 == 0:
            progress(k / steps)
        if (
            stop_when_settled
            and k % 100 == 0
            and not any_(ctrl.relaxing)
            and _settled(so.state, sup.hold_t, t, settled_codes)
            and (transport is None or _transported(so.state, plant, hold_code, t))
        ):
            k_end = k + 1
            break
    if progress is not None:
        progress(1.0)
    series = None
    if buf is not None:
        _flush(buf, rows, rows_from)
        series = Series(
            t=np.arange(k_end) * dt,
            index=rec,
            **{key: buf[:k_end, i] for i, key in enumerate(SERIES_SIGNALS)},
        )
    visited: list[set[State]] = [set() for _ in objects]
    transitions = [[] for _ in objects]
    for tr in sup.history:
        transitions[tr.index].append(f"{tr.t:7.3f} s  {tr}")
        visited[tr.index].add(tr.target)
    metrics = _metrics(
        objects,
        plant,
        sup,
        co.f_d,
        f_meas,
        slip_at_onset,
        cfg,
        visited,
        first_motion,
        last_motion,
        k_end * dt,
        getattr(ctrl.law, "relaxed", False),  # the law searched its hold force (RelaxLaw)
    )
    if transport is not None:
        _transport_metrics(metrics, plant, transport_theta0, transport_on_base0)
    return RunResult(objects, metrics, transitions, series, cfg, k_end, ctrl)


def _flush(buf: np.ndarray, rows: list, first: int) -> int:
    """Move the recorded ``rows`` (from step ``first``) into ``buf``; return the next step.

    A row is a packed row of doubles (one object) or a tuple of arrays.
    """
    end = first + len(rows)
    if rows:
        if isinstance(rows[0], bytes):
            block = np.frombuffer(b"".join(rows), dtype=float)
        else:
            block = np.asarray(rows, dtype=float)
        buf[first:end] = block.reshape(len(rows), *buf.shape[1:])
        rows.clear()
    return end


def _settled(state, hold_t, t: float, settled_codes: set[int]) -> bool:
    """Every object in a final state, and the held ones held for 1 s."""
    if not is_array(state):
        return state in settled_codes and (math.isnan(hold_t) or t - hold_t >= 1.0)
    return bool(
        np.isin(state, list(settled_codes)).all()
        and (t - np.nan_to_num(hold_t, nan=t)).min() >= 1.0
    )


def _transported(state, plant: GripperPlant, hold_code: int, t: float) -> bool:
    """No held object waits for its transport or is in it, or less than 1 s after it."""
    t0 = plant.state.transport_t0
    done = isfinite(t0) & (t - np.nan_to_num(t0, nan=t) >= plant.transport.total_s + 1.0)
    return (
        not any_((state == hold_code) & ~done)
        if is_array(state)
        else (state != hold_code or bool(done))
    )


def _transport_metrics(
    rows: list[dict], plant: GripperPlant, theta0: Value, on_base0: Value
) -> None:
    """Add the transport's metrics to each object's row (see the module docstring)."""
    s = plant.state
    done = plant.transport_done()
    for i, row in enumerate(rows):
        started = math.isfinite(float(_at(s.transport_t0, i)))
        slip = (float(_at(s.slip, i)) - float(_at(s.transport_slip0, i))) if started else math.nan
        row.update(
            {
                "transport_started": started,
                "transport_done": bool(_at(done, i)),
                "transport_slip_mm": 1e3 * slip,
                "transport_angle_rad": (
                    float(_at(s.theta, i)) - float(_at(theta0, i)) if started else math.nan
                ),
                "dropped_in_transport": bool(
                    started and row["outcome"] == DROPPED and not _at(on_base0, i)
                ),
                "transport_peak_accel_m_s2": plant.transport.peak_accel_m_s2,
            }
        )


def _at(x, i: int):
    """Element ``i`` of an array state, or the scalar state itself."""
    return x[i] if is_array(x) else x


def _metrics(
    objects: list[GraspObject],
    plant: GripperPlant,
    sup: Supervisor,
    f_d: Value,
    f_meas: Value,
    slip_at_onset: Value,
    cfg: RunConfig,
    visited: list[set[State]],
    first_motion: Value,
    last_motion: Value,
    t_end: float,
    relaxed: Value,
) -> list[dict]:
    """Per-object metrics at the end of a run (``t_end``, s); see the module docstring."""
    s = plant.state
    f_true = plant.force()
    rows = []
    for i, obj in enumerate(objects):
        state = STATES[int(_at(sup.codes, i))]
        concluded = supervisor_outcome(state, visited[i])
        truth = {
            "crushed": bool(_at(s.crushed, i)),
            "lost": bool(_at(s.lost, i)),
            "lifted_off": bool(_at(s.lifted_off, i)),
            "on_base": bool(_at(s.on_base, i)),
        }
        outcome = classify(concluded, **truth)
        f_gt = obj.f_gt_n
        onset, hold = _at(sup.slip_onset_t, i), _at(sup.hold_t, i)
        slip0 = _at(slip_at_onset, i)
        slip = _at(s.slip, i) - slip0 if math.isfinite(slip0) else 0.0
        f_gt_final = minimal_force_final(
            obj.f_translational_n, obj.f_rotational_n, float(_at(s.theta, i))
        )
        start, stop = float(_at(first_motion, i)), float(_at(last_motion, i))
        still_moving = stop >= t_end - 0.5 * cfg.dt  # moving in the last step: not settled
        rows.append(
            {
                "object": obj.name,
                "f_d": float(_at(f_d, i)),
                "f_a": float(_at(f_true, i)),
                "f_a_measured": float(_at(f_meas, i)),
                "f_gt": f_gt,
                "f_dev": float(_at(f_true, i) - f_gt),
                "pct_f_dev": pct_f_dev(float(_at(f_true, i)), f_gt),
                "f_gt_final": f_gt_final,
                "pct_f_dev_final": pct_f_dev(float(_at(f_true, i)), f_gt_final),
                "regrasped": bool(math.isfinite(onset)),
                "relaxed": bool(_at(relaxed, i)),
                "settling_s": settling_time(start, stop, still_moving),
                "settling_supervisor_s": float(hold - onset)
                if math.isfinite(onset + hold)
                else math.nan,
                "motion_start_s": start,
                "motion_end_s": stop,
                "slip_onset_s": float(onset),
                "hold_s": float(hold),
                "slip_distance_m": float(slip),
                "slip_angle_rad": float(_at(s.theta, i)),
                "peak_force_n": float(_at(s.peak_force, i)),
                "deformation_m": float(_at(f_true, i) / _at(plant.k_obj, i)),
                "final_state": state.value,
                "fallback": fallback_of(visited[i]),
                "supervisor_outcome": concluded,
                "outcome": outcome,
                "supervisor_disagrees": supervisor_disagrees(concluded, outcome),
                **truth,  # the plant's ground-truth flags
                "lift_mode": cfg.lift.mode.value,
                "lift_speed_m_s": cfg.lift.speed_m_s,
            }
        )
    return rows


@dataclass
class RegraspResult:
    """Chapter-2 style run: the law alone from the moment the object starts to slip."""

    t: np.ndarray
    force: np.ndarray  # (steps, n) true F_a
    f_d: np.ndarray
    v: np.ndarray  # true slip velocity
    v_g: np.ndarray
    b_hat: np.ndarray
    metrics: list[dict]


def simulate_regrasp(
    objects: Sequence[GraspObject],
    law,
    gripper: GripperParams,
    duration_s: float = 3.0,
    dt: float = 1e-3,
    g: float = G,
    initial_force: Sequence[float] | None = None,
) -> RegraspResult:
    """Chapter-2 simulation (figure 2.6): ideal sensors, the base gone at t = 0.

    The fingers start squeezing with ``initial_force`` (F_a(0), table 2.1) and ``law``
    (any :class:`~adaptive_grasp.laws.ForceLaw`) acts on the true F_a and v from t = 0.
    """
    from gripper_sim.plant import LiftMode

    objects = list(objects)
    plant = GripperPlant(objects, gripper, LiftParams(mode=LiftMode.REMOVE_BASE), dt, g)
    f0 = [o.initial_force_n for o in objects] if initial_force is None else initial_force
    plant.set_contact_force(np.asarray(f0, float))
    plant.start_lift()
    steps = round(duration_s / dt)
    n = len(objects)
    rec = {k: np.zeros((steps, n)) for k in ("force", "f_d", "v", "v_g", "b_hat")}
    out = plant.output()
    for k in range(steps):
        lo = law.step(LawInput(force=out.force, v=out.v, w=out.w), dt)
        rec["f_d"][k], rec["v_g"][k], rec["b_hat"][k] = lo.f_d, lo.v_g, lo.a_hat_g
        out = plant.step(lo.v_g)
        rec["force"][k], rec["v"][k] = out.force, out.v
    t = (np.arange(steps) + 1) * dt
    metrics = []
    for i, obj in enumerate(objects):
        moving = np.flatnonzero(rec["v"][:, i] > 1e-6)
        stop = float(t[moving[-1]] + dt) if moving.size else 0.0
        metrics.append(
            {
                "object": obj.name,
                "immobilised_s": stop,
                "slip_distance_m": float(plant.state.slip[i]),
                "peak_gripper_speed_m_s": float(np.abs(rec["v_g"][:, i]).max()),
                "final_force_n": float(rec["force"][-1, i]),
                "final_estimate_n": float(rec["b_hat"][-1, i]),
                "f_gt": obj.f_gt_n,
            }
        )
    return RegraspResult(t, rec["force"], rec["f_d"], rec["v"], rec["v_g"], rec["b_hat"], metrics)
