"""Tests of the FlexiForce A201 model and its nominal calibration."""

import numpy as np
import pytest

from fsr_driver.fsr_model import (
    FSR_RATE_HZ,
    FULL_SCALE_N,
    FsrModel,
    FsrParams,
    force_resolution,
    force_to_voltage,
    voltage_to_force,
)

P = FsrParams()


def test_thesis_constants():
    # Thesis ch. 3: FlexiForce A201 with a 0-111 N range, read at 62.5 Hz.
    assert FULL_SCALE_N == 111.0
    assert FSR_RATE_HZ == 62.5
    assert P.full_scale_n == 111.0 and P.rate_hz == 62.5


def test_calibration_is_exact_inverse_over_range():
    force = np.linspace(0.0, FULL_SCALE_N, 100_001)
    np.testing.assert_allclose(voltage_to_force(force_to_voltage(force)), force, rtol=0, atol=1e-9)
    voltage = np.linspace(0.0, P.supply_v, 100_001)
    np.testing.assert_allclose(force_to_voltage(voltage_to_force(voltage)), voltage, atol=1e-9)


def test_curve_is_monotonic_nonlinear_and_spans_the_adc():
    force = np.linspace(0.0, FULL_SCALE_N, 10_001)
    voltage = force_to_voltage(force)
    assert np.all(np.diff(voltage) > 0)
    assert voltage[0] == 0.0 and voltage[-1] == P.supply_v
    # Non-linear: the mid-range force is far from the mid-range voltage (linear would be 0.5).
    assert force_to_voltage(FULL_SCALE_N / 2) / P.supply_v == pytest.approx(0.5**P.exponent)
    assert abs(force_to_voltage(FULL_SCALE_N / 2) / P.supply_v - 0.5) > 0.02


def test_curve_saturates_outside_range():
    assert force_to_voltage(500.0) == P.supply_v
    assert force_to_voltage(-3.0) == 0.0
    assert voltage_to_force(P.supply_v + 1.0) == FULL_SCALE_N
    assert voltage_to_force(-0.2) == 0.0


@pytest.mark.parametrize("force", [1.0, 5.0, 10.0, 50.0])
def test_resolution_matches_curve_slope(force):
    # One code is lsb * dF/dV with dF/dV = F / (n V) for the power law; 1 % covers the
    # curvature over one code.
    slope = force / (P.exponent * force_to_voltage(force))
    assert force_resolution(force) == pytest.approx(P.lsb_v * slope, rel=0.01)


def test_resolution_grows_with_force():
    res = force_resolution([1.0, 5.0, 10.0, 50.0])
    assert np.all(np.diff(res) > 0)
    # Documented figures (README): 0.063, 0.080, 0.089, 0.113 N at 10 bits.
    np.testing.assert_allclose(res, [0.063, 0.080, 0.089, 0.113], atol=0.0015)


# Stated error budget near the working range, default parameters (10-bit ADC, 2 mV noise):
# standard deviation sigma_F = dF/dV * sqrt(noise^2 + lsb^2 / 12) is 0.032, 0.040 and
# 0.044 N at 1, 5 and 10 N; the worst case over the sample is bounded by half a code plus
# six noise sigmas through the calibration: 0.19, 0.24 and 0.26 N.
STD_LIMIT_N = {1.0: 0.035, 5.0: 0.045, 10.0: 0.050}
MAX_LIMIT_N = {1.0: 0.20, 5.0: 0.25, 10.0: 0.28}


@pytest.mark.parametrize("force", [1.0, 5.0, 10.0])
def test_measured_force_error_near_working_range(force):
    n = 20_000
    reading = FsrModel(n=n, seed=7).measure(np.full(n, force))
    error = reading.force_n - force
    slope = force / (P.exponent * force_to_voltage(force))
    sigma = slope * np.hypot(P.noise_std_v, P.lsb_v / np.sqrt(12.0))
    # Unbiased to within 4 standard errors of the mean (plus 1 mN for curvature bias).
    assert abs(error.mean()) < 4 * sigma / np.sqrt(n) + 1e-3
    # Spread as predicted by noise plus quantisation (10 % covers the sample estimate
    # and the curvature over the noise band).
    assert error.std() == pytest.approx(sigma, rel=0.10)
    assert error.std() < STD_LIMIT_N[force]
    worst_v = force_to_voltage(force) + 0.5 * P.lsb_v + 6 * P.noise_std_v
    assert np.abs(error).max() <= voltage_to_force(worst_v) - force
    assert np.abs(error).max() < MAX_LIMIT_N[force]
    assert not reading.saturated.any()


def test_voltage_is_quantised_to_adc_codes():
    reading = FsrModel(n=1000, seed=3).measure(np.linspace(0.0, 100.0, 1000))
    codes = reading.voltage_v / P.lsb_v
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-9)
    np.testing.assert_allclose(reading.force_n, voltage_to_force(reading.voltage_v))


def test_over_range_reads_full_scale_and_is_flagged():
    forces = np.array([FULL_SCALE_N, 111.5, 120.0, 1000.0, 100.0, 10.0])
    reading = FsrModel(n=forces.size, seed=1).measure(forces)
    np.testing.assert_array_equal(reading.force_n[:4], FULL_SCALE_N)
    np.testing.assert_array_equal(reading.saturated, [True, True, True, True, False, False])
    assert np.all(reading.force_n[4:] < FULL_SCALE_N)


def test_negative_or_zero_force_reads_zero():
    reading = FsrModel(n=4, seed=2).measure([-5.0, -1e-3, 0.0, -100.0])
    np.testing.assert_array_equal(reading.force_n, 0.0)
    np.testing.assert_array_equal(reading.voltage_v, 0.0)
    assert not reading.saturated.any()


def test_noise_free_reading_is_within_half_a_code():
    params = FsrParams(noise_std_v=0.0)
    force = np.linspace(0.5, 110.0, 500)
    reading = FsrModel(params, n=force.size).measure(force)
    assert np.all(np.abs(reading.force_n - force) <= 0.5 * force_resolution(force, params) * 1.01)


def test_shapes():
    single = FsrModel(seed=0).measure(5.0)
    assert single.force_n.shape == single.voltage_v.shape == single.saturated.shape == (1,)
    assert single.saturated.dtype == bool
    many = FsrModel(n=1000, seed=0).measure(np.full(1000, 5.0))
    assert many.force_n.shape == (1000,)
    broadcast = FsrModel(n=3, seed=0).measure(2.0)
    assert broadcast.force_n.shape == (3,)


def test_seeded_reproducibility():
    force = np.linspace(1.0, 10.0, 50)
    a = FsrModel(n=50, seed=42).measure(force).force_n
    b = FsrModel(n=50, seed=42).measure(force).force_n
    c = FsrModel(n=50, seed=43).measure(force).force_n
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("bad", [np.nan, np.inf, [1.0, np.nan]])
def test_non_finite_force_is_rejected(bad):
    model = FsrModel(n=np.size(bad), seed=0)
    with pytest.raises(ValueError, match="finite"):
        model.measure(bad)


def test_wrong_shape_is_rejected():
    with pytest.raises(ValueError, match="shape"):
        FsrModel(n=3).measure([1.0, 2.0])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"full_scale_n": 0.0},
        {"supply_v": -5.0},
        {"exponent": 0.0},
        {"adc_bits": 0},
        {"adc_bits": 10.5},
        {"noise_std_v": -1e-3},
        {"rate_hz": np.nan},
    ],
)
def test_bad_params_are_rejected(kwargs):
    with pytest.raises(ValueError, match="FsrParams"):
        FsrParams(**kwargs)


def test_bad_object_count_is_rejected():
    with pytest.raises(ValueError, match="n must be"):
        FsrModel(n=0)
