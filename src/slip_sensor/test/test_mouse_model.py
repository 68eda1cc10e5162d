"""Tests of the darkfield laser-mouse pair model."""

import numpy as np
import pytest

from grasp_common.constants import MOUSE_RATE_HZ, SENSOR_SEPARATION_M
from slip_sensor.mouse_model import (
    DPI,
    METERS_PER_COUNT,
    MousePair,
    MouseParams,
)

CLEAN = MouseParams(spurious_count_prob=0.0)


def test_thesis_constants():
    # Thesis ch. 3: 4000 DPI = 6.35e-3 mm per count, 1000 Hz polling, sensors 35 mm apart.
    assert DPI == 4000
    assert abs(METERS_PER_COUNT - 6.35e-6) < 1e-18
    assert MOUSE_RATE_HZ == 1000.0
    assert SENSOR_SEPARATION_M == 0.035
    assert MouseParams().meters_per_count == METERS_PER_COUNT


def test_constant_velocity_counts_within_half_a_count():
    # 5 mm/s and -12 mm/s under the two mice, 2000 samples at 1 kHz.
    t = np.arange(2000) / MOUSE_RATE_HZ
    true = np.stack([5e-3 * t, -12e-3 * t], axis=1) + np.array([0.01, -0.02])
    pair = MousePair(CLEAN)
    for k, surface in enumerate(true):
        reported = pair.measure(surface, True)
        expected = (surface - true[0]) / METERS_PER_COUNT
        assert np.all(np.abs(pair.counts()[0] - expected) <= 0.5 + 1e-9)
        np.testing.assert_array_equal(reported, pair.counts()[0] * METERS_PER_COUNT)
        assert k > 0 or np.all(reported == 0.0)


def test_glitches_are_the_only_error_and_occur_at_the_stated_rate():
    p, steps, n = 0.01, 2000, 200
    pair = MousePair(MouseParams(spurious_count_prob=p), n=n, seed=5)
    surface = np.zeros((n, 2))
    last = pair.counts()
    events = 0
    for k in range(steps):
        surface[:] = 1e-3 * k / MOUSE_RATE_HZ  # 1 mm/s
        pair.measure(surface, np.ones(n, bool))
        exact = np.rint((surface - 0.0) / METERS_PER_COUNT)
        # Counts are the exact rounded motion plus the injected glitches, nothing else.
        np.testing.assert_array_equal(pair.counts() - pair.glitches(), exact)
        events += np.count_nonzero(pair.glitches() != last)
        last = pair.glitches()
    # Events per report and sensor: binomial, 5 standard deviations.
    trials = steps * n * 2
    assert abs(events - p * trials) < 5 * np.sqrt(trials * p * (1 - p))


def test_glitches_are_single_counts():
    pair = MousePair(MouseParams(spurious_count_prob=0.05), n=100, seed=9)
    previous = pair.counts()
    for _ in range(500):
        pair.measure(np.zeros((100, 2)), np.ones(100, bool))
        step = pair.counts() - previous
        assert set(np.unique(step)) <= {-1, 0, 1}
        previous = pair.counts()
    assert np.any(previous != 0)


def test_lift_off_gives_no_counts_and_resumes_cleanly():
    pair = MousePair(CLEAN)
    for k in range(100):  # 10 um per sample in contact
        pair.measure([1e-5 * k, 1e-5 * k], True)
    held = pair.counts().copy()
    for k in range(100, 300):  # lifted: the surface keeps moving, nothing is counted
        reported = pair.measure([1e-5 * k, 1e-5 * k], False)
        np.testing.assert_array_equal(pair.counts(), held)
        np.testing.assert_array_equal(reported, held[0] * METERS_PER_COUNT)
    for k in range(300, 400):  # back in contact: counting resumes from the held value
        pair.measure([1e-5 * k, 1e-5 * k], True)
    resumed_motion = 1e-5 * (399 - 299)
    np.testing.assert_array_equal(pair.counts(), held + np.rint(resumed_motion / METERS_PER_COUNT))


def test_lift_off_is_per_object():
    pair = MousePair(CLEAN, n=2)
    contact = np.array([True, False])
    pair.measure(np.zeros((2, 2)), contact)
    pair.measure(np.full((2, 2), 1e-3), contact)
    counts = pair.counts()
    np.testing.assert_array_equal(counts[0], np.rint(1e-3 / METERS_PER_COUNT))
    np.testing.assert_array_equal(counts[1], 0)


def test_sub_count_motion_accumulates_without_drift():
    # 0.37 count per sample for 10 000 samples: rounding each report alone would never
    # move; carrying the remainder gives exactly round(total motion) at every sample.
    step = 0.37 * METERS_PER_COUNT
    pair = MousePair(CLEAN)
    for k in range(10_000):
        pair.measure([k * step, -k * step], True)
        if k % 997 == 0:
            np.testing.assert_array_equal(pair.counts()[0], np.rint([0.37 * k, -0.37 * k]))
    np.testing.assert_array_equal(pair.counts()[0], [3700, -3700])


def test_shapes_single_and_vectorised():
    single = MousePair(seed=0)
    assert single.measure([0.0, 0.0], True).shape == (2,)
    assert single.counts().shape == (1, 2) and single.counts().dtype == np.int64
    n = 1000
    many = MousePair(n=n, seed=0)
    rng = np.random.default_rng(1)
    contact = rng.random(n) < 0.5
    many.measure(np.zeros((n, 2)), contact)
    out = many.measure(np.full((n, 2), 1e-3), contact)
    assert out.shape == (n, 2)
    assert np.all(out[contact] > 0) and np.all(out[~contact] == 0)


def test_resolution_spread_is_per_sensor_and_seeded():
    params = MouseParams(spurious_count_prob=0.0, scale_std=0.02)
    a, b = MousePair(params, n=50, seed=3), MousePair(params, n=50, seed=3)
    for pair in (a, b):
        pair.measure(np.zeros((50, 2)), True)
        pair.measure(np.full((50, 2), 0.01), True)
    np.testing.assert_array_equal(a.counts(), b.counts())
    ratio = a.counts() * METERS_PER_COUNT / 0.01
    assert ratio.std() == pytest.approx(0.02, rel=0.3)  # 100 draws: sample std within 30 %


def test_reset_forgets_motion():
    pair = MousePair(CLEAN)
    pair.measure([0.0, 0.0], True)
    pair.measure([1e-3, 1e-3], True)
    pair.reset()
    np.testing.assert_array_equal(pair.counts(), 0)
    assert np.all(pair.measure([5e-3, 5e-3], True) == 0.0)  # first sample after reset
    pair.measure([5e-3 + 10 * METERS_PER_COUNT, 5e-3], True)
    np.testing.assert_array_equal(pair.counts(), [[10, 0]])


def test_bad_input_is_rejected():
    pair = MousePair(n=2)
    with pytest.raises(ValueError, match="finite"):
        pair.measure([[0.0, np.nan], [0.0, 0.0]], True)
    with pytest.raises(ValueError, match="shape"):
        pair.measure([0.0, 0.0], True)
    with pytest.raises(ValueError, match="in_contact"):
        pair.measure(np.zeros((2, 2)), [True, True, False])


@pytest.mark.parametrize(
    "kwargs", [{"dpi": 0.0}, {"rate_hz": -1.0}, {"spurious_count_prob": 1.5}, {"scale_std": -0.1}]
)
def test_bad_params_are_rejected(kwargs):
    with pytest.raises(ValueError, match="MouseParams"):
        MouseParams(**kwargs)


def test_validation_policy_uses_the_sensor_geometry():
    from grasp_common import sample_checks

    assert sample_checks.THESIS_SEPARATION_M == SENSOR_SEPARATION_M
    assert abs(sample_checks.MOUSE_SLACK_M - 3 * METERS_PER_COUNT) < 1e-15
