"""The FSR model and its conversions give the same numbers on floats and on arrays."""

import numpy as np
import pytest

from fsr_driver.fsr_model import (
    FULL_SCALE_N,
    FsrModel,
    FsrParams,
    force_resolution,
    force_to_voltage,
    voltage_to_force,
)

TOL = {"rtol": 1e-12, "atol": 1e-15}
STEPS = 4000
NOISE_FREE = FsrParams(noise_std_v=0.0)


def _forces(seed: int) -> np.ndarray:
    """True forces, N: a ramp from below zero to above full scale and back, exact zero and
    exact full scale, and random loads in the working range."""
    rng = np.random.default_rng(seed)
    ramp = np.linspace(-5.0, 1.2 * FULL_SCALE_N, STEPS // 2)
    forces = np.concatenate([ramp, ramp[::-1]])
    forces[rng.choice(STEPS, 200, replace=False)] = rng.uniform(0.0, 20.0, 200)
    forces[100:110] = 0.0
    forces[200:210] = FULL_SCALE_N
    return forces


def _run_scalar(params, seed, forces):
    model = FsrModel(params, n=None, seed=seed)
    rows = []
    for f in forces.tolist():
        r = model.measure(f)
        assert type(r.force_n) is float and type(r.voltage_v) is float
        assert type(r.saturated) is bool
        rows.append((r.force_n, r.voltage_v, r.saturated))
    force, voltage, saturated = zip(*rows, strict=True)
    return np.array(force), np.array(voltage), np.array(saturated)


def _run_array(params, seed, forces):
    """forces of shape (STEPS, n)."""
    n = forces.shape[1]
    model = FsrModel(params, n=n, seed=seed)
    readings = [model.measure(f) for f in forces]
    for r in readings:
        assert r.force_n.shape == r.voltage_v.shape == r.saturated.shape == (n,)
    return tuple(
        np.array([getattr(r, k) for r in readings]) for k in ("force_n", "voltage_v", "saturated")
    )


@pytest.mark.parametrize("params", [FsrParams(), NOISE_FREE, FsrParams(noise_std_v=0.05)])
def test_scalar_equals_one_element_arrays(params):
    forces = _forces(1)
    force_s, voltage_s, saturated_s = _run_scalar(params, 9, forces)
    force_a, voltage_a, saturated_a = _run_array(params, 9, forces[:, None])
    np.testing.assert_allclose(force_s, force_a[:, 0], **TOL)
    np.testing.assert_allclose(voltage_s, voltage_a[:, 0], **TOL)
    np.testing.assert_array_equal(saturated_s, saturated_a[:, 0])
    # The run covers the branches: rails (zero, saturated, no noise there) and the range.
    assert saturated_s.any() and not saturated_s.all()
    assert np.all(force_s[forces <= 0.0] == 0.0)
    assert np.all(force_s[forces >= FULL_SCALE_N] == FULL_SCALE_N)
    inside = (forces > 1.0) & (forces < 100.0)
    assert np.all((force_s[inside] > 0.0) & (force_s[inside] < FULL_SCALE_N))


def test_elements_of_a_batch_equal_scalar_runs():
    forces = np.stack([_forces(seed) for seed in (2, 3, 4)], axis=1)
    force_a, voltage_a, saturated_a = _run_array(NOISE_FREE, None, forces)
    for i in range(3):
        force_s, voltage_s, saturated_s = _run_scalar(NOISE_FREE, None, forces[:, i])
        np.testing.assert_allclose(force_s, force_a[:, i], **TOL)
        np.testing.assert_allclose(voltage_s, voltage_a[:, i], **TOL)
        np.testing.assert_array_equal(saturated_s, saturated_a[:, i])
    # With noise, a scalar model draws the numbers of object 0 of the batch.
    force_a, voltage_a, _ = _run_array(FsrParams(), 21, forces)
    force_s, voltage_s, _ = _run_scalar(FsrParams(), 21, forces[:, 0])
    np.testing.assert_allclose(force_s, force_a[:, 0], **TOL)
    np.testing.assert_allclose(voltage_s, voltage_a[:, 0], **TOL)
    same_load = forces[:, 0] == forces[:, 1]
    assert np.any(voltage_a[same_load, 0] != voltage_a[same_load, 1])  # independent streams


@pytest.mark.parametrize("n", [None, 1])
def test_non_finite_force_raises_and_draws_nothing(n):
    forces = _forces(5)[:500]
    model, reference = FsrModel(n=n, seed=4), FsrModel(n=n, seed=4)
    for k, f in enumerate(forces.tolist()):
        if k % 50 == 25:
            for bad in (np.nan, np.inf, -np.inf):
                with pytest.raises(ValueError, match="finite"):
                    model.measure(bad)
        assert model.measure(f).force_n == reference.measure(f).force_n


@pytest.mark.parametrize("function", [force_to_voltage, voltage_to_force, force_resolution])
def test_conversions_take_floats_and_arrays(function):
    values = np.concatenate([np.linspace(-2.0, 130.0, 1500), np.linspace(-0.5, 6.0, 1500)])
    params = FsrParams(exponent=0.7, supply_v=3.3)
    for p in (FsrParams(), params):
        as_array = function(values, p)
        assert isinstance(as_array, np.ndarray) and as_array.shape == values.shape
        as_floats = [function(v, p) for v in values.tolist()]
        assert all(type(x) is float for x in as_floats)
        np.testing.assert_allclose(as_floats, as_array, **TOL)
    assert type(function(5)) is float  # an int is a number too
    assert type(function(np.float64(5.0))) is float
    with pytest.raises(ValueError, match="finite"):
        function(float("nan"))
    with pytest.raises(ValueError, match="finite"):
        function([1.0, float("inf")])


def test_scalar_model_rejects_bad_size():
    with pytest.raises(ValueError, match="n must be"):
        FsrModel(n=-1)
    with pytest.raises(ValueError, match="n must be"):
        FsrModel(n=2.0)
