"""The per-sample rules the controller node and the evaluation harness share (SampleLoop)."""

import numpy as np
import pytest

from adaptive_grasp.controller import (
    MAX_DT_S,
    NOMINAL_DT_S,
    ControllerConfig,
    GraspController,
    SampleLoop,
)
from adaptive_grasp.laws import LawInput
from adaptive_grasp.supervisor import MODE_OF_STATE, Mode, State

CLOSE = list(Mode).index(Mode.CLOSE)
ADAPTIVE = list(Mode).index(Mode.ADAPTIVE)
MS = 1_000_000


def _loop(n=None, timeout=0.05) -> SampleLoop:
    return SampleLoop(GraspController(ControllerConfig(), n=n), timeout)


def test_dt_is_the_stamp_difference_or_one_nominal_step() -> None:
    loop = _loop()
    assert loop.dt(5 * MS) == NOMINAL_DT_S  # the first sample
    assert loop.dt(7 * MS) == pytest.approx(2e-3)
    assert loop.dt(6 * MS) == NOMINAL_DT_S  # reordered
    assert loop.dt(6 * MS + int(MAX_DT_S * 1e9) + MS) == NOMINAL_DT_S  # after a gap


def test_a_stale_force_commands_zero_and_the_law_does_not_step_on_one_object() -> None:
    loop = _loop()
    loop.step(0, CLOSE, LawInput(force=1.0, v=0.0, w=0.0), 0.0)
    before = loop.ctrl.last
    v_g, out = loop.step(MS, ADAPTIVE, LawInput(force=1.0, v=0.01, w=0.0), 0.051)
    assert v_g == 0.0 and out is None and loop.ctrl.last is before
    v_g, out = loop.step(2 * MS, ADAPTIVE, LawInput(force=1.0, v=0.01, w=0.0), 0.049)
    assert out is not None and v_g == out.v_g and v_g != 0.0


def test_theta_integrates_w_and_restarts_with_each_grasp() -> None:
    loop = _loop()
    loop.step(0, CLOSE, LawInput(force=1.0, v=0.0, w=0.5), 0.0)
    for k in range(1, 11):
        loop.step(k * MS, ADAPTIVE, LawInput(force=2.0, v=0.0, w=0.5), 0.0)
    assert loop.theta == pytest.approx(11 * 0.5e-3)
    loop.step(11 * MS, CLOSE, LawInput(force=0.0, v=0.0, w=0.5), 0.0)  # a new grasp
    assert loop.theta == pytest.approx(0.5e-3)
    assert MODE_OF_STATE[State.CLOSING] == Mode.CLOSE


def test_one_object_and_many_give_the_same_commands() -> None:
    one, many = _loop(), _loop(n=3)
    rng = np.random.default_rng(4)
    for k, mode in enumerate([CLOSE] * 20 + [ADAPTIVE] * 200):
        f, v, w = 1.0 + rng.random(), rng.normal(0, 0.003), rng.normal(0, 0.05)
        g1, _ = one.step(k * MS, mode, LawInput(force=f, v=v, w=w), 0.0)
        g3, _ = many.step(
            k * MS,
            np.full(3, mode),
            LawInput(force=np.full(3, f), v=np.full(3, v), w=np.full(3, w)),
            np.zeros(3),
        )
        np.testing.assert_allclose(g3, g1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(many.theta, one.theta, rtol=0, atol=1e-12)


def test_on_many_objects_only_the_stale_ones_get_zero() -> None:
    loop = _loop(n=2)
    loop.step(
        0, np.full(2, CLOSE), LawInput(force=np.ones(2), v=np.zeros(2), w=np.zeros(2)), np.zeros(2)
    )
    v_g, out = loop.step(
        MS,
        np.full(2, ADAPTIVE),
        LawInput(force=np.ones(2), v=np.full(2, 0.01), w=np.zeros(2)),
        np.array([0.0, 0.06]),
    )
    assert v_g[1] == 0.0 and v_g[0] == out.v_g[0] != 0.0
