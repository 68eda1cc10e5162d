"""The plant and the driver limits are one implementation for one object (Python floats)
and for many (arrays): the same inputs give the same outputs in both modes."""

import dataclasses
import functools
import math

import numpy as np
import pytest

from gripper_sim.driver_core import DriverLimits, limit_command
from gripper_sim.objects import CATALOG
from gripper_sim.plant import GripperPlant, LiftMode, LiftParams, PlantOutput, PlantState

RTOL, ATOL = 1e-12, 1e-15

OBJECTS = {
    "box1": CATALOG["box1"],  # translational demand
    "box3": CATALOG["box3"],  # rotational demand
    # rolled gripper (g cos(phi)) and a rotation axis off the mice's midpoint
    "rolled_offset": dataclasses.replace(CATALOG["box3_rolled30"], pivot_offset_m=-0.003),
}
LIFTS = {
    LiftMode.ARM: LiftParams(mode=LiftMode.ARM, speed_m_s=0.01, height_m=0.01),
    LiftMode.REMOVE_BASE: LiftParams(mode=LiftMode.REMOVE_BASE),
}

# The grasp, phase by phase: (first step, what the fingers do). A number is a force
# target in units of F_gt (approached at APPROACH_M_S until contact); "open" and "close"
# command beyond the speed limit.
PHASES = ((0, 0.5), (600, 1.4), (2000, 0.25), (2600, "open"), (3600, "close"), (5600, 0.8))
LIFT_STEP = 600  # + 37 * index of the object, so objects of a batch start apart
SQUEEZE_STEP = 2000  # set_contact_force(0.25 F_gt)
RESET_STEP = 5600
STEPS = 6000
APPROACH_M_S = 0.04
GAIN = 0.004  # m/s per N of force error
NAN_EVERY, INF_EVERY = 211, 307

OUTPUT_FIELDS = tuple(f.name for f in dataclasses.fields(PlantOutput))
STATE_FIELDS = tuple(f.name for f in dataclasses.fields(PlantState))
BOOL_FIELDS = {"in_contact", "on_base", "lifting", "lifted_off", "crushed", "lost"}


def _phase(k: int):
    current = PHASES[0][1]
    for first, what in PHASES:
        if k >= first:
            current = what
    return current


def _record(rec: dict, plant: GripperPlant, out: PlantOutput) -> None:
    # Array states may change in place in the next step: keep copies.
    for name in OUTPUT_FIELDS:
        rec["out." + name].append(np.copy(getattr(out, name)) if plant.n else getattr(out, name))
    for name in STATE_FIELDS:
        rec["state." + name].append(
            np.copy(getattr(plant.state, name)) if plant.n else getattr(plant.state, name)
        )


@functools.cache
def _scalar_run(name: str, mode: LiftMode, index: int = 0) -> dict:
    """A closed-loop grasp of one object in scalar mode: the commands it sent and what the
    plant showed at every step (lists of Python values)."""
    obj = OBJECTS[name]
    plant = GripperPlant([obj], lift=LIFTS[mode], scalar=True)
    jitter = np.random.default_rng(7 + index).uniform(-0.003, 0.003, STEPS).tolist()
    rec = {
        key: []
        for key in (
            "cmd",
            *("out." + f for f in OUTPUT_FIELDS),
            *("state." + f for f in STATE_FIELDS),
        )
    }
    out = plant.output()
    reused = None
    for k in range(STEPS):
        if k == LIFT_STEP + 37 * index:
            plant.start_lift()
        if k == SQUEEZE_STEP:
            plant.set_contact_force(0.25 * obj.f_gt_n)
            out = plant.output()
        if k == RESET_STEP:
            plant.reset()
            out = plant.output()
        what = _phase(k)
        if what == "open":
            cmd = -1.0
        elif what == "close":
            cmd = 1.0
        else:
            error = what * obj.f_gt_n - out.force
            cmd = (GAIN * error if out.in_contact else APPROACH_M_S) + jitter[k]
        if k % NAN_EVERY == 0:
            cmd = math.nan
        elif k % INF_EVERY == 0:
            cmd = math.inf if k % 2 else -math.inf
        rec["cmd"].append(cmd)
        out = plant.step(cmd)
        if reused is None:
            reused = out
        assert out is reused  # scalar mode updates one output in place
        _record(rec, plant, out)
    return rec


def _array_run(names: tuple[str, ...], mode: LiftMode, n: int) -> dict:
    """The commands of the scalar runs of ``names`` replayed on one array plant of size n."""
    runs = [_scalar_run(name, mode, i) for i, name in enumerate(names)]
    objs = [OBJECTS[name] for name in names]
    plant = GripperPlant(objs, lift=LIFTS[mode])
    assert plant.n == n
    cmds = np.array([run["cmd"] for run in runs]).T
    f_gt = np.array([o.f_gt_n for o in objs])
    rec = {
        key: []
        for key in (
            "cmd",
            *("out." + f for f in OUTPUT_FIELDS),
            *("state." + f for f in STATE_FIELDS),
        )
    }
    lift_steps = LIFT_STEP + 37 * np.arange(n)
    for k in range(STEPS):
        if (lift_steps == k).any():
            plant.start_lift(lift_steps == k)
        if k == SQUEEZE_STEP:
            plant.set_contact_force(0.25 * f_gt)
        if k == RESET_STEP:
            plant.reset()
        out = plant.step(cmds[k])
        _record(rec, plant, out)
    return rec


def _assert_same(scalar: dict, array: dict, i: int) -> None:
    for key, values in scalar.items():
        if key == "cmd":
            continue
        expected = np.array(values)
        got = np.array(array[key])
        got = got if got.ndim == 1 else got[:, i]  # t is one float per step in both modes
        if key.split(".")[1] in BOOL_FIELDS:
            np.testing.assert_array_equal(got, expected, err_msg=key)
        else:
            np.testing.assert_allclose(got, expected, rtol=RTOL, atol=ATOL, err_msg=key)


def _branches(rec: dict, lift: LiftParams) -> dict[str, bool]:
    """Which branches of the plant a scalar run went through."""
    r = {key: np.array(values) for key, values in rec.items()}
    cmd, gap, fv = r["cmd"], r["out.gap"], r["out.finger_velocity"]
    v, w, on_base = r["out.v"], r["out.w"], r["out.on_base"]
    lifting = r["state.lifting"]
    free = ~on_base
    creep_step = np.diff(r["state.creep"], prepend=0.0)
    return {
        "contact": r["out.in_contact"].any(),
        "no contact": (~r["out.in_contact"]).any(),
        "nan command": np.isnan(cmd).any(),
        "inf command": np.isinf(cmd).any(),
        "speed clipped": (np.abs(cmd[np.isfinite(cmd)]) > 0.05).any(),
        "open end": (gap == 0.09).any(),
        "closed end": (gap == 0.0).any(),
        "stopped at an end": ((fv == 0.0) & ((gap == 0.0) | (gap == 0.09))).any(),
        "acquiring": (creep_step > 0).any(),
        "deep contact": (r["out.in_contact"] & (creep_step == 0)).any(),
        "free slip": (free & (v > 0)).any(),
        "free stick": (free & (v == 0)).any(),
        "rotational slip": (free & (w > 0)).any(),
        "rotational stick": (free & (w == 0)).any(),
        "left the base": (r["state.lifted_off"] & free).any(),
        "crushed": r["state.crushed"][RESET_STEP - 1],
        "reset": not r["state.crushed"][-1],
        **(
            {
                "slides on the base": (on_base & (v > 0)).any(),
                "lift done": (lifting[:-1] & ~lifting[1:]).any(),
                "landed": (r["state.lifted_off"] & on_base).any(),
            }
            if lift.mode is LiftMode.ARM
            else {
                "lost": r["state.lost"].any(),
                "theta at its limit": (r["state.theta"] == math.pi / 2).any(),
            }
        ),
    }


@pytest.mark.parametrize("mode", list(LiftMode))
@pytest.mark.parametrize("name", list(OBJECTS))
def test_scalar_plant_equals_a_plant_of_one(name, mode):
    scalar = _scalar_run(name, mode)
    _assert_same(scalar, _array_run((name,), mode, 1), 0)
    # The run went through every branch it was designed for.
    branches = _branches(scalar, LIFTS[mode])
    assert not [branch for branch, hit in branches.items() if not hit]


@pytest.mark.parametrize("mode", list(LiftMode))
def test_element_i_of_a_batch_equals_a_scalar_run_of_object_i(mode):
    names = tuple(OBJECTS)
    array = _array_run(names, mode, 3)
    for i, name in enumerate(names):
        _assert_same(_scalar_run(name, mode, i), array, i)


def test_scalar_plant_works_on_python_floats_and_bools():
    for mode in LiftMode:
        rec = _scalar_run("box3", mode)
        for key, values in rec.items():
            if key == "cmd":
                continue
            kind = bool if key.split(".")[1] in BOOL_FIELDS else float
            assert {type(x) for x in values} == {kind}, key
    plant = GripperPlant([OBJECTS["rolled_offset"]], scalar=True)
    assert plant.n is None
    for value in (
        plant.force(),
        plant.f_gt,
        plant.kappa,
        plant.mass,
        plant.g_eff,
        plant.mouse_x1,
        plant.mouse_x2,
    ):
        assert type(value) is float
    plant.set_contact_force(np.float64(2.0))
    assert type(plant.state.gap) is float
    assert plant.force() == pytest.approx(2.0, rel=1e-12)
    out = plant.step(np.float64(0.01))
    assert type(out.force) is float and type(out.in_contact) is bool
    assert out.surface.shape == (2,) and plant.mouse_x.shape == (2,)
    np.testing.assert_array_equal(out.surface, [out.surface1, out.surface2])


def test_scalar_output_is_reused_and_output_is_a_snapshot():
    plant = GripperPlant([OBJECTS["box1"]], lift=LIFTS[LiftMode.REMOVE_BASE], scalar=True)
    plant.set_contact_force(2.0)
    plant.start_lift()
    first = plant.step(0.0)
    snapshot = plant.output()
    v_then = snapshot.v
    second = plant.step(0.0)
    assert second is first and second.v > v_then
    assert snapshot.v == v_then and snapshot is not second


def test_array_plant_keeps_its_surface_layout_and_fresh_outputs():
    names = tuple(OBJECTS)
    plant = GripperPlant([OBJECTS[n] for n in names], lift=LIFTS[LiftMode.REMOVE_BASE])
    plant.set_contact_force(np.array([2.0, 3.0, 1.0]))
    plant.start_lift(np.array([True, False, True]))
    first = plant.step(np.zeros(3))
    v_then = first.v.copy()
    for _ in range(50):
        out = plant.step(np.zeros(3))
    assert out is not first
    np.testing.assert_array_equal(first.v, v_then)
    assert out.surface.shape == (3, 2) and plant.mouse_x.shape == (3, 2)
    np.testing.assert_array_equal(out.surface[:, 0], out.surface1)
    np.testing.assert_array_equal(out.surface[:, 1], out.surface2)
    assert out.surface2[1] == out.surface1[1]  # object 1 is still on its base


def test_a_scalar_plant_takes_exactly_one_object():
    with pytest.raises(ValueError, match="exactly one object"):
        GripperPlant([OBJECTS["box1"], OBJECTS["box3"]], scalar=True)


# ---------------------------------------------------------------------- driver limits
LIM = DriverLimits(
    max_speed_m_s=0.05, max_force_n=30.0, min_gap_m=0.002, max_gap_m=0.09, force_margin_n=0.5
)


def _driver_inputs(count: int = 4000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    v = rng.uniform(-0.1, 0.1, count)
    force = np.where(
        rng.random(count) < 0.5, rng.uniform(29.3, 30.2, count), rng.uniform(0.0, 40.0, count)
    )
    gap = rng.uniform(-0.005, 0.1, count)
    special = rng.integers(0, 12, count)
    v = np.where(special == 0, np.nan, np.where(special == 1, np.inf, v))
    v = np.where(special == 2, -np.inf, v)
    force = np.where(special == 3, np.nan, np.where(special == 4, np.inf, force))
    force = np.where(special == 5, 30.0, force)
    gap = np.where(special == 6, LIM.min_gap_m, np.where(special == 7, LIM.max_gap_m, gap))
    return v, force, gap


def test_limit_command_is_the_same_on_floats_and_arrays():
    v, force, gap = _driver_inputs()
    batch = limit_command(v, force, gap, LIM)
    assert batch.shape == v.shape
    scalar = [
        limit_command(a, b, c, LIM)
        for a, b, c in zip(v.tolist(), force.tolist(), gap.tolist(), strict=True)
    ]
    assert {type(x) for x in scalar} == {float}
    ones = np.concatenate(
        [limit_command(v[i : i + 1], force[i : i + 1], gap[i : i + 1], LIM) for i in range(len(v))]
    )
    np.testing.assert_allclose(batch, scalar, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(ones, scalar, rtol=RTOL, atol=ATOL)
    # Mixed arguments: one force and one gap for every command.
    mixed = limit_command(v, 29.8, 0.05, LIM)
    np.testing.assert_allclose(
        mixed, [limit_command(a, 29.8, 0.05, LIM) for a in v.tolist()], rtol=RTOL, atol=ATOL
    )
    # Every branch was taken.
    out = np.array(scalar)
    finite_v = np.isfinite(v)
    clipped = np.clip(np.where(finite_v, v, 0.0), -0.05, 0.05)
    band = (
        (force > LIM.stop_force_n - LIM.stopping_band_n)
        & (force < LIM.stop_force_n)
        & (gap > LIM.min_gap_m)
    )
    assert (out[~finite_v] == 0.0).all() and (~finite_v).any()
    assert (out[(~np.isfinite(force)) & (out > 0)].size == 0) and (~np.isfinite(force)).any()
    assert ((out > 0) & (out < clipped) & band).any()  # closing slowed in the band
    assert (out == 0.05).any() and (out == -0.05).any()  # speed capped both ways
    assert ((clipped > 0) & (gap <= LIM.min_gap_m) & (out == 0.0)).any()
    assert ((clipped < 0) & (gap >= LIM.max_gap_m) & (out == 0.0)).any()
    assert ((clipped > 0) & (force >= 30.0) & (out == 0.0)).any()
    assert ((clipped < 0) & (force >= 30.0) & (gap < LIM.max_gap_m) & (out < 0)).any()


def test_limit_command_returns_python_floats_for_numpy_scalars_and_ints():
    assert type(limit_command(np.float64(0.01), np.float32(5.0), 0.05, LIM)) is float
    assert type(limit_command(0, 5, 0.05, LIM)) is float
    assert limit_command(1, 5, 0.05, LIM) == 0.05
    # Sequences are arrays; the middle of the stopping band: half the speed.
    mid = LIM.stop_force_n - LIM.stopping_band_n / 2
    np.testing.assert_allclose(
        limit_command([0.01, 1.0], [5.0, mid], 0.05, LIM), [0.01, 0.025], rtol=RTOL
    )
