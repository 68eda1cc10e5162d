"""The laws, the controller and the supervisor on floats (n = None) equal them on arrays.

Each core is driven for thousands of steps through every branch, once on Python floats and
once on arrays of one object, and the outputs and states must agree to the last few ulps;
element i of a run over three objects must equal a float run fed object i's inputs. Every
float-mode output must be a plain Python float, int or bool.
"""

import math

import numpy as np
import pytest

from adaptive_grasp.controller import ControllerConfig, ControlOutput, GraspController
from adaptive_grasp.laws import (
    LAWS,
    BacksteppingLaw,
    LawConfig,
    LawInput,
    Limits,
    SwitchedGains,
    make_law,
)
from adaptive_grasp.supervisor import STATES, Inputs, Mode, State, Supervisor, code

RTOL, ATOL = 1e-12, 1e-15
OUTPUTS = ("v_g", "f_d", "f_dv", "f_dw", "a_hat_g", "b_hat")
MODES = list(Mode)
OBJECTS = 3
DT = 1e-3


def assert_same(actual, desired):
    np.testing.assert_allclose(
        np.asarray(actual, float), np.asarray(desired, float), rtol=RTOL, atol=ATOL
    )


def assert_plain(value, kind=float):
    assert type(value) is kind, (type(value), value)


def column(runs, i):
    """Element ``i`` of every step of an array run (a list of (steps, ...) arrays)."""
    return np.asarray(runs)[..., i]


# ---------------------------------------------------------------------------- inputs
def law_inputs(seed: int, steps: int, with_nan: bool) -> dict[str, np.ndarray]:
    """Piecewise regimes of slip, rotation, rest and saturation, with a drifting force."""
    rng = np.random.default_rng(seed)
    out = {k: np.zeros(steps) for k in ("force", "v", "w", "theta", "phi", "dt")}
    out["reset"] = np.zeros(steps, bool)
    out["reset_force"] = np.zeros(steps, bool)
    k = 0
    force = 2.0
    while k < steps:
        length = min(int(rng.integers(20, 200)), steps - k)
        sl = slice(k, k + length)
        regime = rng.choice(
            ["rest", "slip", "back", "saturate", "turn", "deadband", "nan"]
            if with_nan
            else ["rest", "slip", "back", "saturate", "turn", "deadband"]
        )
        noise = rng.normal(size=length)
        v = {
            "rest": 0.0 * noise,
            "slip": rng.uniform(1e-3, 0.02) + 1e-3 * noise,
            "back": -rng.uniform(0.01, 0.05) + 1e-3 * noise,
            "saturate": 0.5 + 0.01 * noise,
            "turn": 1e-3 * noise,
            "deadband": 1e-4 * noise,
            "nan": 1e-3 * noise,
        }[regime]
        w = {
            "turn": rng.choice([-1, 1]) * rng.uniform(0.1, 3.0) + 0.1 * noise,
            "back": -rng.uniform(0.5, 5.0) + 0.1 * noise,
            "saturate": -5.0 + 0.1 * noise,
            "deadband": 5e-3 * noise,
        }.get(regime, 0.02 * noise)
        out["v"][sl], out["w"][sl] = v, w
        force = float(np.clip(force + rng.normal(0.0, 3.0), 0.0, 30.0))
        out["force"][sl] = np.clip(force + 0.2 * np.cumsum(noise) / math.sqrt(length), 0.0, 40.0)
        out["theta"][sl] = rng.uniform(-1.2, 1.2) + 0.01 * np.cumsum(noise) / length
        out["phi"][sl] = rng.uniform(-0.7, 0.7)
        out["dt"][sl] = rng.choice([DT, DT, DT, 0.0, 4e-3])
        if regime == "nan":
            hole = rng.integers(k, k + length, size=max(length // 5, 1))
            channel = rng.choice(["v", "w", "force"])
            out[channel][hole] = math.nan
        out["reset"][k] = rng.random() < 0.3
        out["reset_force"][k] = rng.random() < 0.5
        k += length
    return out


LAW_LIMITS = Limits(max_force_n=20.0, max_speed_m_s=0.04)
LAW_CONFIG = dict(
    switched=SwitchedGains(slip_deadband_m_s=2e-4, w_deadband_rad_s=0.01), limits=LAW_LIMITS
)
HANDLES_NAN = ("switched", "switched_fn3", "fixed", "slip_servo")
STATE_OF_LAW = {
    "switched": ("a_hat", "a_sub", "b_hat"),
    "switched_fn3": ("a_hat", "a_sub", "b_hat"),
    "nested": ("b_hat",),
    "backstepping": ("b_hat", "kappa_hat", "theta_hat_1", "theta_hat_2"),
    "fixed": (),
    "slip_servo": ("f_d",),
    "relax": (
        "a_hat",
        "b_hat",
        "phase",
        "f_h",
        "moved",
        "theta_ref",
        "rest",
        "interval",
        "window",
        "v_peak",
        "w_peak",
        "f_low",
        "f_slip",
    ),
}


def run_law(name: str, n: int | None, inputs: list[dict], steps: int):
    """Step law ``name`` of size ``n`` over ``inputs`` (one dict per object)."""
    law = make_law(LawConfig(name=name, **LAW_CONFIG), n)
    pick = (
        (lambda key, k: inputs[0][key][k].item())
        if n is None
        else (lambda key, k: np.array([inp[key][k] for inp in inputs]))
    )
    record = {"outputs": [], "hold_force": [], "state": []}
    for k in range(steps):
        if k == steps // 2:
            law.reset()  # every object at once
        reset = pick("reset", k)
        if np.any(reset):
            force = pick("force", k) if inputs[0]["reset_force"][k] else None
            law.reset(force=force, mask=reset)
        x = LawInput(
            force=pick("force", k),
            v=pick("v", k),
            w=pick("w", k),
            theta=pick("theta", k),
            phi=pick("phi", k),
        )
        out = law.step(x, pick("dt", k))
        hold = law.hold_force(out, x.theta)
        outputs = [getattr(out, f) for f in OUTPUTS]
        state = [getattr(law, attribute) for attribute in STATE_OF_LAW[name]]
        record["outputs"].append(outputs)
        record["hold_force"].append(hold)
        record["state"].append(state)
        if n is None:
            for value in (*outputs, hold, *state):
                assert_plain(value)
    return record


@pytest.mark.parametrize("name", LAWS)
def test_each_law_on_floats_equals_it_on_arrays(name):
    steps = 4000
    nan = name in HANDLES_NAN
    inputs = [law_inputs(seed, steps, nan) for seed in range(OBJECTS)]
    # Each object has its own resets and time steps; whether a reset starts from the
    # measured force is one choice per call, so it is shared.
    for inp in inputs[1:]:
        inp["reset_force"] = inputs[0]["reset_force"]
    one = run_law(name, 1, inputs[:1], steps)
    many = run_law(name, OBJECTS, inputs, steps)
    for i in range(OBJECTS):
        scalar = run_law(name, None, inputs[i : i + 1], steps)
        for part in (
            ("outputs", "hold_force", "state") if STATE_OF_LAW[name] else ("outputs", "hold_force")
        ):
            if i == 0:
                assert_same(scalar[part], column(one[part], 0))
            assert_same(scalar[part], column(many[part], i))
    outs = np.asarray(one["outputs"])[:, :, 0]
    v_g, f_d = outs[:, 0], outs[:, 1]
    # The runs went through the limits: the speed cap, the force cap and (for the laws
    # whose demand falls with a negative slip velocity) zero.
    assert np.nanmax(np.abs(v_g)) == pytest.approx(LAW_LIMITS.max_speed_m_s)
    if name != "fixed":
        assert np.nanmax(f_d) == pytest.approx(LAW_LIMITS.max_force_n)
    if name in ("switched", "switched_fn3", "nested"):
        assert np.nanmin(f_d) == 0.0
    if nan and name.startswith("switched"):
        assert np.isnan(f_d).any()  # NaN inputs were seen ...
        assert np.isfinite(np.asarray(one["state"], float)).all()  # ... and left the state clean


def test_backstepping_theta_hat_in_both_modes():
    scalar, array = BacksteppingLaw(None), BacksteppingLaw(2)
    for _ in range(50):
        scalar.step(LawInput(force=1.0, v=2e-3, w=0.0), DT)
        array.step(LawInput(force=np.array([1.0, 3.0]), v=np.array([2e-3, 0.0]), w=0.0), DT)
    assert len(scalar.theta_hat) == 2 and all(type(t) is float for t in scalar.theta_hat)
    assert array.theta_hat.shape == (2, 2)
    assert_same(scalar.theta_hat, array.theta_hat[0])
    assert not np.allclose(array.theta_hat[0], array.theta_hat[1])


# ---------------------------------------------------------------------------- controller
def mode_schedule(seed: int, steps: int) -> np.ndarray:
    """Mode codes in segments; every mode, entered from several others, CLOSE restarts."""
    rng = np.random.default_rng(seed)
    modes = np.zeros(steps, dtype=int)
    k = 0
    order = [
        Mode.CLOSE,
        Mode.HOLD_FORCE,
        Mode.ADAPTIVE,
        Mode.HOLD_FORCE,
        Mode.ADAPTIVE,
        Mode.CLOSE_SLOW,
        Mode.HARDWARE_LIMIT,
        Mode.OPEN,
        Mode.STOP,
        Mode.ADAPTIVE,
        Mode.CLOSE,
        Mode.HOLD_FORCE,
    ]
    while k < steps:
        length = min(int(rng.integers(30, 250)), steps - k)
        mode = order.pop(0) if order else MODES[int(rng.integers(len(MODES)))]
        modes[k : k + length] = MODES.index(mode)
        k += length
    return modes


def run_controller(
    law: str, n: int | None, inputs: list[dict], modes: list[np.ndarray], steps: int
):
    config = ControllerConfig(law=LawConfig(name=law, **LAW_CONFIG), hardware_force_n=18.0)
    ctrl = GraspController(config, n)
    pick = (
        (lambda key, k: float(inputs[0][key][k]))
        if n is None
        else (lambda key, k: np.array([inp[key][k] for inp in inputs]))
    )
    record = []
    entries = {
        "hold_adapted": 0,
        "hold_fresh": 0,
        "adaptive_fresh": 0,
        "adaptive_kept": 0,
        "close_restart": 0,
    }
    for k in range(steps):
        mode = int(modes[0][k]) if n is None else np.array([m[k] for m in modes])
        force = pick("force", k)
        before_mode, before_adapted = ctrl.mode, ctrl.adapted
        ctrl.set_mode(mode, force)
        if n is None and mode != before_mode:
            if mode == MODES.index(Mode.HOLD_FORCE):
                entries["hold_adapted" if before_adapted else "hold_fresh"] += 1
            if mode == MODES.index(Mode.ADAPTIVE):
                entries["adaptive_kept" if before_adapted else "adaptive_fresh"] += 1
            if mode == MODES.index(Mode.CLOSE) and before_adapted:
                entries["close_restart"] += 1
                assert not ctrl.adapted
        x = LawInput(
            force=force, v=pick("v", k), w=pick("w", k), theta=pick("theta", k), phi=pick("phi", k)
        )
        out = ctrl.step(x, DT)
        last = ctrl.last
        floats = [
            *(getattr(out, f) for f in OUTPUTS),
            *(getattr(last, f) for f in OUTPUTS),
            ctrl.held_force,
            ctrl.theta,
        ]
        record.append([*floats, ctrl.mode, ctrl.adapted])
        if n is None:
            assert isinstance(out, ControlOutput)
            for value in floats:
                assert_plain(value)
            assert_plain(ctrl.mode, int)
            assert_plain(ctrl.adapted, bool)
    return np.asarray(record, float), entries


@pytest.mark.parametrize("law", LAWS)
def test_controller_on_floats_equals_it_on_arrays(law):
    steps = 5000
    inputs = [law_inputs(10 + seed, steps, with_nan=False) for seed in range(OBJECTS)]
    modes = [mode_schedule(20 + seed, steps) for seed in range(OBJECTS)]
    one, _ = run_controller(law, 1, inputs[:1], modes[:1], steps)
    many, _ = run_controller(law, OBJECTS, inputs, modes, steps)
    for i in range(OBJECTS):
        scalar, entries = run_controller(law, None, inputs[i : i + 1], modes[i : i + 1], steps)
        if i == 0:
            assert_same(scalar, one[..., 0])
        assert_same(scalar, many[..., i])
        # Every branch of set_mode was taken: holds with and without an adapted estimate,
        # adaptive regrasps from a fresh grasp (reset) and with the estimate kept, and a
        # new grasp (CLOSE) after an adaptive one.
        assert min(entries.values()) >= 1, entries


def test_set_mode_accepts_a_mode_code_of_any_integer_type():
    ctrl = GraspController(n=None)
    ctrl.set_mode(np.int8(MODES.index(Mode.CLOSE)), 1.0)
    assert_plain(ctrl.mode, int)
    ctrl.set_mode(MODES.index(Mode.ADAPTIVE), np.float64(2.0))
    out = ctrl.step(LawInput(force=2.0, v=1e-3, w=0.0), DT)
    for f in OUTPUTS:
        assert_plain(getattr(out, f))


# ---------------------------------------------------------------------------- supervisor
SUP_DT = 0.005
QUIET = dict(
    force=0.0,
    f_d=0.0,
    v=0.0,
    w=0.0,
    v1=math.nan,
    v2=math.nan,
    slip_distance=0.0,
    slip_angle=0.0,
    force_age=0.0,
    slip_age=0.0,
    controller_age=0.0,
)


def grasp_to_regrasp():
    """Segments (seconds, inputs, command) from a click to the adaptive regrasp."""
    return [
        (0.1, {}, "start"),
        (0.2, dict(force=0.6, v1=2e-4, v2=0.0), None),  # the mice see the surface
        (0.1, dict(force=1.7, f_d=1.7), None),  # contact -> LIFTING
        (0.3, dict(force=1.7, f_d=1.7, v=5e-3, w=0.02, slip_distance=0.002), None),
    ]


PLANS = {
    # Regrasp -> hold, slip in hold -> regrasp -> hold, release on a falling force.
    "nominal": [
        *grasp_to_regrasp(),
        (1.0, dict(force=4.0, f_d=4.02), None),
        (0.2, dict(force=4.0, f_d=4.0, v=4e-3, slip_distance=0.004), None),
        (1.0, dict(force=4.5, f_d=4.5, slip_distance=0.004), None),
        (0.1, dict(force=4.5, v=4e-3), "release"),  # the release wins over the slip
        (1.0, dict(force=0.1), None),
    ],
    # No slip after the lift: hold once the lift is over; a release that times out.
    "lifted": [
        (0.1, {}, "start"),
        (0.1, dict(force=0.6, v1=math.nan, v2=3e-4), None),  # v1 NaN: v stands in
        (0.1, dict(force=2.0, f_d=2.0), None),
        (5.5, dict(force=2.0, f_d=2.0), None),  # -> HOLD after lift + settle
        (0.1, dict(force=2.0), "release"),
        (3.5, dict(force=2.0), None),  # never below release_force: release_max_s
    ],
    # Slip limit -> open-loop regrasp -> slip stops -> check -> slip again -> another
    # step -> check -> force flat and calm -> hold; a rotation limit.
    "open_loop": [
        *grasp_to_regrasp(),
        (0.2, dict(force=3.0, f_d=4.0, v=2e-3, slip_distance=0.03), None),
        (0.2, dict(force=4.0, f_d=4.0, slip_distance=0.03), None),  # stopped -> check
        (0.1, dict(force=4.0, f_d=4.0, v=2e-3, slip_distance=0.031), None),  # -> step
        (1.5, dict(force=6.0, f_d=6.0, slip_distance=0.031), None),  # flat, calm -> HOLD
        (0.2, dict(force=6.0, f_d=6.0, w=0.1, slip_angle=0.1), None),  # rotation -> REGRASP
        (0.3, dict(force=6.0, f_d=7.0, w=0.1, slip_angle=0.9), None),  # angle limit
        (0.3, dict(force=26.0, f_d=26.0, w=0.1, slip_angle=0.9), None),  # F >= hardware
        (1.0, dict(force=25.0, f_d=25.0, slip_angle=0.9), None),  # calm -> HOLD
    ],
    # Open loop -> turns past the limit again -> hardware limit -> hold.
    "hardware": [
        *grasp_to_regrasp(),
        (0.2, dict(force=3.0, f_d=4.0, w=0.1, slip_angle=0.7), None),
        (0.3, dict(force=5.0, f_d=5.0, w=0.1, slip_angle=1.4), None),
        (1.0, dict(force=25.0, f_d=25.0, slip_angle=1.4), None),
        (0.1, dict(force=25.0), "release"),
        (0.6, dict(force=0.0), None),
    ],
    # The surface at the lift speed for the whole lift -> not lifted; release.
    "not_lifted": [
        *grasp_to_regrasp(),
        (4.5, dict(force=2.0, f_d=3.0, v=5e-3, slip_distance=0.01), None),
        (0.1, dict(force=2.0), "release"),
        (0.7, {}, None),
    ],
    # Lifted 10 mm without slip, then it slips back onto its base -> dropped; release;
    # again, slip beyond the pads after a hold -> dropped.
    "dropped": [
        (0.1, {}, "start"),
        (0.2, dict(force=0.6, v1=2e-4, v2=0.0), None),
        (0.1, dict(force=1.7, f_d=1.7), None),  # contact -> LIFTING
        (2.0, dict(force=2.0, f_d=2.0), None),
        (0.2, dict(force=2.0, f_d=3.0, v=0.05, slip_distance=0.009), None),
        (0.1, dict(force=2.0), "release"),
        (0.7, {}, None),
        *grasp_to_regrasp(),
        (1.0, dict(force=4.0, f_d=4.02, slip_distance=0.002), None),  # -> HOLD
        (0.2, dict(force=4.0, f_d=4.0, v=0.05, slip_distance=0.045), None),
        (0.1, dict(force=2.0), "release"),
        (0.7, {}, None),
    ],
    # Slip that never stops -> timeout 10 s after the lift; a release from there.
    "timeout": [
        *grasp_to_regrasp(),
        (10.5, dict(force=3.0, f_d=4.0, v=2e-3), None),
        (0.1, dict(force=3.0), "release"),
        (0.7, {}, None),
    ],
    # Stale force stream -> fault (before the slip limit); release; again: stale slip
    # (before the non-finite w); again: a non-finite sample; again: a lost controller.
    "faults": [
        *grasp_to_regrasp(),
        (0.2, dict(force=3.0, f_d=4.0, v=2e-3, slip_distance=0.05, force_age=0.3), None),
        (0.1, {}, "release"),
        (0.7, {}, None),
        *grasp_to_regrasp(),
        (0.2, dict(force=3.0, f_d=4.0, v=2e-3, w=math.nan, slip_age=math.inf), None),
        (0.1, {}, "release"),
        (0.7, {}, None),
        *grasp_to_regrasp(),
        (0.1, dict(force=math.nan, f_d=4.0, v=math.inf, w=math.nan), None),
        (0.1, dict(force=3.0, f_d=4.0, v=math.inf), None),
        (0.1, {}, "release"),
        (0.7, {}, None),
        # The controller falls silent while slip samples arrive (before the slip limit).
        *grasp_to_regrasp(),
        (0.2, dict(force=3.0, f_d=4.0, v=2e-3, slip_distance=0.05, controller_age=0.3), None),
        (0.1, {}, "release"),
        (0.7, {}, None),
    ],
}
REQUIRED = {
    (State.IDLE, State.CLOSING),
    (State.CLOSING, State.LIFTING),
    (State.LIFTING, State.REGRASP),
    (State.LIFTING, State.HOLD),
    (State.REGRASP, State.HOLD),
    (State.HOLD, State.REGRASP),
    (State.REGRASP, State.OPEN_LOOP_REGRASP),
    (State.OPEN_LOOP_REGRASP, State.OPEN_LOOP_CHECK),
    (State.OPEN_LOOP_CHECK, State.HOLD),
    (State.OPEN_LOOP_CHECK, State.OPEN_LOOP_REGRASP),
    (State.REGRASP, State.NOT_LIFTED),
    (State.LIFTING, State.DROPPED),
    (State.HOLD, State.DROPPED),
    (State.NOT_LIFTED, State.RELEASING),
    (State.DROPPED, State.RELEASING),
    (State.OPEN_LOOP_REGRASP, State.HARDWARE_LIMIT_REGRASP),
    (State.HARDWARE_LIMIT_REGRASP, State.HOLD),
    (State.REGRASP, State.TIMEOUT),
    (State.REGRASP, State.FAULT),
    (State.HOLD, State.RELEASING),
    (State.TIMEOUT, State.RELEASING),
    (State.FAULT, State.RELEASING),
    (State.RELEASING, State.IDLE),
}


def plan_inputs(plan: str, seed: int, steps: int) -> tuple[dict, list]:
    """Per-step inputs of a plan (noisy, padded with quiet samples) and its commands."""
    rng = np.random.default_rng(seed)
    series = {key: np.full(steps, value) for key, value in QUIET.items()}
    commands = [None] * steps
    k = 0
    for seconds, values, command in PLANS[plan]:
        length = round(seconds / SUP_DT)
        commands[k] = command
        for key, value in values.items():
            series[key][k : k + length] = value
        k += length
    assert k <= steps
    for key, scale in (("v", 5e-5), ("w", 1e-3), ("force", 1e-3), ("slip_distance", 1e-5)):
        series[key] = series[key] + scale * rng.normal(size=steps)
    series["force"] = np.abs(series["force"])
    return series, commands


SUP_FLOATS = (
    "entered",
    "lift_t",
    "calm_since",
    "ref_distance",
    "ref_angle",
    "flat_ref_t",
    "flat_ref_f",
    "flat_rate",
    "slip_onset_t",
    "hold_t",
    "avg_v",
    "avg_w",
    "avg_fe",
    "contact_force",
)


def run_supervisor(n: int | None, plans: list[tuple[dict, list]], steps: int):
    sup = Supervisor(n=n, contact_force=None if n is None else np.full(n, 1.5))
    pick = (
        (lambda key, k: float(plans[0][0][key][k]))
        if n is None
        else (lambda key, k: np.array([p[0][key][k] for p in plans]))
    )
    record, transitions = [], []
    for k in range(steps):
        for i, (_, commands) in enumerate(plans):
            index = 0 if n is None else i
            if commands[k] == "start":
                assert sup.start(index)[0]
            elif commands[k] == "release":
                assert sup.release(index)[0]
        t = k * SUP_DT
        out = sup.update(t, Inputs(**{key: pick(key, k) for key in QUIET}))
        state_values = [getattr(sup, name) for name in SUP_FLOATS]
        record.append(
            [out.state, out.mode, out.request_lift, sup.codes, sup.slip_seen, *state_values]
        )
        transitions += [(tr.t, tr.index, tr.source, tr.target, tr.reason) for tr in out.transitions]
        if n is None:
            assert_plain(out.state, int)
            assert_plain(out.mode, int)
            assert_plain(out.request_lift, bool)
            assert_plain(sup.codes, int)
            assert_plain(sup.slip_seen, bool)
            for value in state_values:
                assert_plain(value)
            assert out.mode == MODES.index(sup.mode)
    assert transitions == [(tr.t, tr.index, tr.source, tr.target, tr.reason) for tr in sup.history]
    return np.asarray(record, float), transitions


def test_supervisor_on_floats_equals_it_on_arrays():
    steps = 3000  # 15 s at 200 Hz
    names = list(PLANS)
    seen = set()
    for first in range(0, len(names), OBJECTS):
        group = [
            plan_inputs(name, seed, steps)
            for seed, name in enumerate(names[first : first + OBJECTS], start=first)
        ]
        many, many_tr = run_supervisor(len(group), group, steps)
        for i, plan in enumerate(group):
            scalar, scalar_tr = run_supervisor(None, [plan], steps)
            one, one_tr = run_supervisor(1, [plan], steps)
            assert_same(scalar, one[..., 0])
            assert_same(scalar, many[..., i])
            assert scalar_tr == one_tr
            assert scalar_tr == [(t, 0, *rest) for t, j, *rest in many_tr if j == i]
            seen |= {(source, target) for _, _, source, target, _ in scalar_tr}
            reasons = " | ".join(tr[-1] for tr in scalar_tr)
            if names[first + i] == "faults":
                for text in (
                    "force stream stale",
                    "slip stream stale",
                    "non-finite measurement",
                    "controller stream stale",
                ):
                    assert text in reasons
    assert seen >= REQUIRED, REQUIRED - seen


def test_supervisor_commands_in_float_mode():
    sup = Supervisor(n=None)
    assert sup.states() == [State.IDLE]
    assert sup.release() == (False, "already idle")
    assert sup.start() == (True, "grasp started")
    assert sup.start()[0] is False
    with pytest.raises(IndexError):
        sup.start(1)
    out = sup.update(0.0, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0))
    assert out.state == code(State.CLOSING) and STATES[out.state] is State.CLOSING
    assert sup.state is State.CLOSING and not out.request_lift
    vectorised = Supervisor(n=2)
    vectorised.start_all()
    sup_all = Supervisor(n=None)
    sup_all.start_all()
    vectorised.update(0.0, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0))
    sup_all.update(0.0, Inputs(force=0.0, f_d=0.0, v=0.0, w=0.0))
    assert vectorised.states() == [State.CLOSING] * 2 and sup_all.states() == [State.CLOSING]
