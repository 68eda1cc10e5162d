"""The driver's force limit holds against the plant under any command sequence.

The driver core (:func:`limit_command`) and the plant (first-order actuator lag, contact
stiffness, (3.6), (3.7)) in a loop of 1 ms steps as the node runs them: the driver limits
each command with a force reading that is some steps old, the limited command reaches the
actuator some steps later and is executed until the next one is limited (a new command,
or the driver's tick re-limiting the held one). Every split of the driver's ``delay_s``
(10 ms) into reading age, command delay and hold time, against adversarial command
sequences (a step to full speed, chatter, random, slamming shut after opening) on box1,
the stiffest catalog object, a rigid object (the pads' stiffness alone) and a stiff novel
object: the true contact force stays at or below ``max_force_n`` at every step.
"""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from gripper_sim.driver_core import DriverLimits, limit_command
from gripper_sim.objects import CATALOG, CH2_SIM, get_object, random_objects
from gripper_sim.plant import GripperParams, GripperPlant

DT = 1e-3
LIM = DriverLimits()  # the node's defaults: 30 N, 0.05 m/s, 4 ms lag, 6000 N/m, 10 ms
STIFFEST = max(CATALOG.values(), key=lambda o: o.stiffness_n_per_m)
OBJECTS = {
    "box1": get_object("box1"),
    "stiffest_catalog": STIFFEST,
    "rigid": CH2_SIM,  # 1e9 N/m: the contact is as stiff as the pads (6000 N/m)
    "stiff_novel": replace(random_objects(1, seed=5)[0], stiffness_n_per_m=1e6),
}
DELAY_S = 0.01  # the driver's default delay_s (checked below)
DELAY_STEPS = round(DELAY_S / DT)
# (reading age, command delay, hold) in steps; age + delay + hold = the whole delay,
# the hold counting the step itself.
TIMINGS = [
    (r, c, h)
    for r, c, h in itertools.product(range(DELAY_STEPS), range(3), (1, 2, 5))
    if r + c + h == DELAY_STEPS
] + [(0, 0, 1), (1, 1, 1), (2, 1, 5)]


def sequences(steps: int) -> dict[str, np.ndarray]:
    """Requested closing velocities per step, m/s (positive closes; far beyond the limit)."""
    rng = np.random.default_rng(7)
    k = np.arange(steps)
    return {
        "step_to_full_speed": np.full(steps, 1.0),
        "chatter": np.where((k // rng.integers(1, 4, steps)) % 2 == 0, 1.0, -1.0),
        "on_off": np.where(k % 7 < 4, 1.0, 0.0),
        "random": rng.uniform(-0.3, 1.0, steps),
        "slam_after_opening": np.where(k % 400 < 60, -1.0, 1.0),
    }


def run(
    obj,
    commands: np.ndarray,
    age: int,
    delay: int,
    hold: int,
    limits=LIM,
    gripper: GripperParams | None = None,
    start_force: float | None = None,
) -> np.ndarray:
    """The true contact force after every step of the driver + plant loop, N."""
    plant = GripperPlant(
        [obj], gripper or GripperParams(max_speed_m_s=limits.max_speed_m_s), dt=DT, scalar=True
    )
    if start_force is not None:
        plant.set_contact_force(start_force)
    readings = deque([(plant.force(), plant.state.gap)] * (age + 1), maxlen=age + 1)
    pipeline = deque([0.0] * (delay + 1), maxlen=delay + 1)
    held = 0.0
    forces = np.empty(len(commands))
    for k, requested in enumerate(commands.tolist()):
        if k % hold == 0:  # a new command, or the driver's tick re-limiting the held one
            force, gap = readings[0]
            held = limit_command(requested, force, gap, limits)
        pipeline.append(held)
        out = plant.step(pipeline[0])
        readings.append((out.force, out.gap))
        forces[k] = out.force
    return forces


@pytest.mark.parametrize("name", list(OBJECTS))
def test_force_never_exceeds_the_limit_under_adversarial_commands(name):
    obj = OBJECTS[name]
    worst = 0.0
    for label, commands in sequences(1500).items():
        for age, delay, hold in TIMINGS:
            forces = run(obj, commands, age, delay, hold)
            peak = float(forces.max())
            assert peak <= LIM.max_force_n, (label, (age, delay, hold), peak)
            worst = max(worst, peak)
    # The limit was pressed against, not avoided: full speed ends at the braking line's end.
    assert worst >= LIM.stop_force_n - 0.1, worst


def test_the_limit_holds_from_inside_the_band_and_for_a_faster_gripper():
    commands = np.full(800, 1.0)
    for start in (10.0, 20.0, 25.0, 29.0, 29.99):
        for timing in TIMINGS:
            forces = run(OBJECTS["rigid"], commands, *timing, start_force=start)
            assert forces.max() <= LIM.max_force_n, (start, timing, forces.max())
    fast = replace(LIM, max_speed_m_s=0.1)
    for timing in TIMINGS:
        forces = run(OBJECTS["rigid"], np.full(1500, 1.0), *timing, limits=fast)
        assert LIM.stop_force_n - 0.1 <= forces.max() <= LIM.max_force_n, (timing, forces.max())
    quick = GripperParams(actuator_tau_s=0.002)  # the driver's 4 ms lag is an upper bound
    for timing in TIMINGS:
        forces = run(OBJECTS["rigid"], np.full(1500, 1.0), *timing, gripper=quick)
        assert forces.max() <= LIM.max_force_n, (timing, forces.max())


def test_the_braking_line_leaves_full_speed_below_the_stopping_band():
    assert LIM.delay_s == DELAY_S
    band = LIM.stopping_band_n
    assert band == pytest.approx(6000.0 * 0.05 * 4 * (0.004 + 0.01))  # 16.8 N
    assert LIM.stop_force_n == 29.5  # max_force - force_margin
    assert limit_command(1.0, LIM.stop_force_n - band, 0.05, LIM) == LIM.max_speed_m_s
    # v <= (F_stop - F) / (kappa T): proportional to the force left before F_stop
    left = 3.0
    expected = left / (LIM.contact_stiffness_n_per_m * LIM.braking_time_s)
    assert limit_command(1.0, LIM.stop_force_n - left, 0.05, LIM) == pytest.approx(expected)
    assert limit_command(1.0, LIM.stop_force_n, 0.05, LIM) == 0.0
    assert limit_command(-0.01, LIM.max_force_n, 0.05, LIM) == -0.01  # opening is free


def test_limits_validate_the_stopping_model():
    for bad in (
        dict(contact_stiffness_n_per_m=0.0),
        dict(contact_stiffness_n_per_m=np.inf),
        dict(actuator_tau_s=-0.001),
        dict(delay_s=2.0),
        dict(actuator_tau_s=0.0, delay_s=0.0),
        dict(max_force_n=0.5),
    ):
        with pytest.raises(ValueError):
            DriverLimits(**bad)
