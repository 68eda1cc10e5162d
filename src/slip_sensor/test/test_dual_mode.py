"""The mouse model and the slip filter give the same numbers on floats and on arrays."""

import numpy as np
import pytest
from scipy import signal

from slip_sensor.mouse_model import METERS_PER_COUNT, MousePair, MouseParams
from slip_sensor.slip_filter import SlipFilter, SlipFilterParams

TOL = {"rtol": 1e-12, "atol": 1e-15}
STEPS = 4000
RESET_AT = 3000
NOISY = MouseParams(spurious_count_prob=0.02, scale_std=0.03)
CLEAN = MouseParams(spurious_count_prob=0.0, scale_std=0.0)
FIELDS = ("v1", "v2", "v", "w", "distance", "angle")


def _surface(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True surface motion under both mice and the contact flag, STEPS samples.

    Still, sub-count, slow, fast and reversing segments; a long lift-off, a short one and
    single-sample lift-offs.
    """
    rng = np.random.default_rng(seed)
    speeds = np.repeat(rng.choice([0.0, 0.37, -0.8, 2.5, -6.0, 9.0], size=40), STEPS // 40)
    v1 = speeds * METERS_PER_COUNT * rng.uniform(0.5, 1.5)
    v2 = (speeds + rng.normal(0.0, 0.5, STEPS)) * METERS_PER_COUNT
    y1 = rng.normal(0.0, 0.01) + np.cumsum(v1)
    y2 = rng.normal(0.0, 0.01) + np.cumsum(v2)
    contact = np.ones(STEPS, dtype=bool)
    start = rng.integers(500, 900)
    contact[start : start + 200] = False
    contact[2400 : 2400 + rng.integers(3, 12)] = False
    contact[rng.choice(STEPS, size=30, replace=False)] = False
    return y1, y2, contact


def _run_mice_scalar(params, seed, y1, y2, contact):
    pair = MousePair(params, n=None, seed=seed)
    out = np.empty((STEPS, 2))
    for k, (a, b, c) in enumerate(zip(y1.tolist(), y2.tolist(), contact.tolist(), strict=True)):
        if k == RESET_AT:
            pair.reset()
        p1, p2 = pair.measure_pair(a, b, c)
        assert type(p1) is float and type(p2) is float
        out[k] = p1, p2
    return out, pair


def _run_mice_array(params, seed, y1, y2, contact):
    """y1, y2, contact of shape (STEPS, n)."""
    n = y1.shape[1]
    pair = MousePair(params, n=n, seed=seed)
    out = np.empty((STEPS, n, 2))
    for k in range(STEPS):
        if k == RESET_AT:
            pair.reset()
        p1, p2 = pair.measure_pair(y1[k], y2[k], contact[k])
        assert p1.shape == p2.shape == (n,)
        out[k, :, 0] = p1
        out[k, :, 1] = p2
    return out, pair


def test_mouse_scalar_equals_one_element_arrays():
    y1, y2, contact = _surface(1)
    scalar, pair_s = _run_mice_scalar(NOISY, 7, y1, y2, contact)
    array, pair_a = _run_mice_array(NOISY, 7, y1[:, None], y2[:, None], contact[:, None])
    np.testing.assert_allclose(scalar, array[:, 0], **TOL)
    np.testing.assert_array_equal(pair_s.counts(), pair_a.counts()[0])
    np.testing.assert_array_equal(pair_s.glitches(), pair_a.glitches()[0])
    # The run covers the branches: glitches of both signs, lift-off (no counts), motion.
    glitch_steps = np.diff(_glitch_history(NOISY, 7, y1, y2, contact), axis=0)
    assert np.any(glitch_steps > 0) and np.any(glitch_steps < 0)
    lifted = np.flatnonzero(~contact[1:RESET_AT]) + 1
    np.testing.assert_array_equal(scalar[lifted], scalar[lifted - 1])
    assert np.ptp(scalar[:, 0]) > 100 * METERS_PER_COUNT


def _glitch_history(params, seed, y1, y2, contact):
    pair = MousePair(params, n=None, seed=seed)
    history = []
    for k in range(RESET_AT):
        pair.measure_pair(float(y1[k]), float(y2[k]), bool(contact[k]))
        history.append(pair.glitches())
    return np.array(history)


def test_mouse_elements_of_a_batch_equal_scalar_runs():
    inputs = [_surface(seed) for seed in (2, 3, 4)]
    y1, y2, contact = (np.stack(parts, axis=1) for parts in zip(*inputs, strict=True))
    # Noise-free: every object is independent of the others.
    batch, _ = _run_mice_array(CLEAN, None, y1, y2, contact)
    for i in range(3):
        alone, _ = _run_mice_scalar(CLEAN, None, y1[:, i], y2[:, i], contact[:, i])
        np.testing.assert_allclose(alone, batch[:, i], **TOL)
    # With noise, a scalar run draws the numbers of object 0.
    batch, _ = _run_mice_array(NOISY, 11, y1, y2, contact)
    alone, _ = _run_mice_scalar(NOISY, 11, y1[:, 0], y2[:, 0], contact[:, 0])
    np.testing.assert_allclose(alone, batch[:, 0], **TOL)
    assert not np.allclose(batch[:, 1], batch[:, 0])


def test_mouse_measure_wraps_measure_pair_in_both_modes():
    y1, y2, contact = _surface(5)
    scalar, _ = _run_mice_scalar(NOISY, 3, y1, y2, contact)
    for n in (None, 1):
        pair = MousePair(NOISY, n=n, seed=3)
        for k in range(STEPS):
            if k == RESET_AT:
                pair.reset()
            out = pair.measure(np.array([y1[k], y2[k]]), contact[k])
            assert out.shape == (2,)
            np.testing.assert_allclose(out, scalar[k], **TOL)
    # NumPy scalars in, Python floats out.
    p1, p2 = MousePair(CLEAN, n=None).measure_pair(np.float64(1e-3), np.float64(2e-3), True)
    assert type(p1) is float and type(p2) is float


@pytest.mark.parametrize("n", [None, 1])
def test_mouse_non_finite_input_raises_and_keeps_state(n):
    y1, y2, contact = _surface(6)
    pair, reference = MousePair(NOISY, n=n, seed=2), MousePair(NOISY, n=n, seed=2)

    def sample(k, a=None):
        a = y1[k] if a is None else a
        if n is None:
            return float(a), float(y2[k]), bool(contact[k])
        return np.array([a]), y2[k : k + 1], contact[k : k + 1]

    for k in range(STEPS):
        if k % 500 == 250:
            with pytest.raises(ValueError, match="finite"):
                pair.measure_pair(*sample(k, np.nan))
            with pytest.raises(ValueError, match="finite"):
                pair.measure_pair(*sample(k, np.inf))
        np.testing.assert_allclose(
            pair.measure_pair(*sample(k)), reference.measure_pair(*sample(k)), **TOL
        )


def _positions(seed: int, n: int = 1) -> np.ndarray:
    """Cumulative count positions of both sensors, shape (STEPS, n, 2), m: random slips,
    reversals, a still stretch and a jump of a thousand counts."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(-3, 8, size=(STEPS, n, 2)).astype(float)
    steps[1200:1500] = 0.0
    steps[2200] += 1000.0
    steps[2600:2800] *= -2.0
    return np.cumsum(steps, axis=0) * METERS_PER_COUNT + rng.normal(0, 0.05, (n, 2))


def _sample_times(seed: int) -> list:
    """Time since the previous sample: mostly nominal (None), some jittered, some late."""
    rng = np.random.default_rng(seed)
    dt = [None] * STEPS
    for k in rng.choice(STEPS, size=600, replace=False).tolist():
        dt[k] = float(rng.uniform(0.5e-3, 3e-3))
    return dt


def _run_filter(n, x, dt, resets=()):
    """Per-step estimates of a filter of size n fed x[:, i, :] (all objects in scalar mode:
    x[:, 0, :]); ``resets`` lists (step, objects) of partial resets."""
    f = SlipFilter(n=n)
    out = {name: [] for name in FIELDS}
    reset_at = dict(resets)
    for k in range(STEPS):
        if k in reset_at and n is None:
            f.reset()
        elif k in reset_at:
            f.reset(reset_at[k])
        if n is None:
            est = f.update_pair(float(x[k, 0, 0]), float(x[k, 0, 1]), dt[k])
            for name in FIELDS:
                assert type(getattr(est, name)) is float
        else:
            est = f.update_pair(x[k, :, 0], x[k, :, 1], dt[k])
            for name in FIELDS:
                assert getattr(est, name).shape == (n,)
        for name in FIELDS:
            out[name].append(getattr(est, name))
    return {name: np.array(values) for name, values in out.items()}, f


def test_filter_scalar_equals_one_element_arrays():
    x = _positions(1)
    dt = _sample_times(2)
    scalar, fs = _run_filter(None, x, dt, resets=[(RESET_AT, None)])
    array, fa = _run_filter(1, x, dt, resets=[(RESET_AT, [0])])
    for name in FIELDS:
        np.testing.assert_allclose(scalar[name], array[name][:, 0], **TOL, err_msg=name)
    for key, value in fs.state.items():
        np.testing.assert_allclose(value, fa.state[key], **TOL, err_msg=key)
    # The run covers the branches: initialisation (0 at the first samples), a reset,
    # motion in both directions and rotation.
    assert scalar["v"][0] == 0.0 and scalar["v"][RESET_AT] == 0.0
    assert scalar["distance"][RESET_AT] == 0.0 and scalar["distance"][RESET_AT - 1] != 0.0
    assert scalar["v"].min() < 0 < scalar["v"].max()
    assert scalar["w"].min() < 0 < scalar["w"].max()


def test_filter_elements_of_a_batch_equal_scalar_runs():
    x = _positions(3, n=3)
    dt = _sample_times(4)
    resets = [(1700, [1]), (RESET_AT, np.array([True, False, True]))]
    batch, _ = _run_filter(3, x, dt, resets=resets)
    for i, reset_steps in ((0, [RESET_AT]), (1, [1700]), (2, [RESET_AT])):
        alone, _ = _run_filter(None, x[:, i : i + 1], dt, resets=[(k, None) for k in reset_steps])
        for name in FIELDS:
            np.testing.assert_allclose(alone[name], batch[name][:, i], **TOL, err_msg=name)


def test_scalar_stream_equals_sosfilt_of_the_derivative():
    # The derivative of the smoothed positions (stages 1 and 2 of the chain), from the
    # definitions, then scipy's filter of it; the streaming Butterworth must give the same.
    params = SlipFilterParams()
    x = _positions(5)[:, 0, :]
    dt = 1.0 / params.rate_hz
    alpha = params.smoothing_alpha
    derivative = np.zeros_like(x)
    smoothed = x[0].tolist()
    for k in range(1, STEPS):
        for j in range(2):
            step = (float(x[k, j]) - smoothed[j]) * alpha
            smoothed[j] += step
            derivative[k, j] = step / dt
    expected = signal.sosfilt(SlipFilter(params).sos, derivative, axis=0)
    f = SlipFilter(params, n=None)
    streamed = np.array([[e.v1, e.v2] for e in (f.update_pair(*pair) for pair in x.tolist())])
    np.testing.assert_allclose(streamed, expected, **TOL)
    assert np.abs(expected).max() > 1e-3  # the comparison sees real slip


def test_scalar_update_filter_and_state():
    x = _positions(6)[:, 0, :]
    dt = _sample_times(7)
    reference, _ = _run_filter(None, x[:, None, :], dt)
    f = SlipFilter(n=None)
    first = [f.update(x[k], dt[k]) for k in range(100)]  # the (2,) wrapper
    for name in FIELDS:
        assert all(type(getattr(e, name)) is float for e in first)
        np.testing.assert_allclose([getattr(e, name) for e in first], reference[name][:100], **TOL)
    saved = f.state
    assert saved["sos_zi"].shape == (2, 2, 1, 2) and saved["smoothed"].shape == (1, 2)
    g = SlipFilter(n=None)
    g.set_state(saved)
    nominal = [d or 1.0 / f.params.rate_hz for d in dt]
    # The block version in scalar mode: rounding of lfilter against the recursion only.
    block = g.filter(x[100:], dt=nominal[100:])
    for name in FIELDS:
        np.testing.assert_allclose(getattr(block, name), reference[name][100:], rtol=0, atol=1e-12)
    assert type(g.update_pair(0.0, 0.0).v) is float  # the block left floats behind


@pytest.mark.parametrize("n", [None, 1])
def test_filter_bad_input_raises_and_keeps_state(n):
    x = _positions(8)
    f, reference = SlipFilter(n=n), SlipFilter(n=n)

    def pair(k, first=None):
        a = x[k, 0, 0] if first is None else first
        return (float(a), float(x[k, 0, 1])) if n is None else (np.array([a]), x[k, :, 1])

    for k in range(STEPS):
        if k % 400 == 200:
            with pytest.raises(ValueError, match="finite"):
                f.update_pair(*pair(k, np.nan))
            with pytest.raises(ValueError, match="dt"):
                f.update_pair(*pair(k), dt=0.0)
            with pytest.raises(ValueError, match="dt"):
                f.update_pair(*pair(k), dt=np.nan)
        a, b = f.update_pair(*pair(k)), reference.update_pair(*pair(k))
        for name in FIELDS:
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), **TOL)


def test_scalar_reset_takes_no_object_selection():
    f = SlipFilter(n=None)
    with pytest.raises(ValueError, match="array mode"):
        f.reset([0])
    with pytest.raises(ValueError, match="n must be"):
        SlipFilter(n=0)
    with pytest.raises(ValueError, match="n must be"):
        MousePair(n=True)
