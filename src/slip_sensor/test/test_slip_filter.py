"""Tests of the streaming slip filter (smoothing, derivative, Butterworth, (3.28), (3.29))."""

import numpy as np
import pytest
from scipy import optimize, signal

from slip_sensor.mouse_model import METERS_PER_COUNT
from slip_sensor.slip_filter import (
    SlipEstimate,
    SlipFilter,
    SlipFilterParams,
    chain_frequency_response,
    design_lowpass,
    group_delay_s,
    slip_velocities,
)

P = SlipFilterParams()
FS = P.rate_hz
FIELDS = ("v1", "v2", "v", "w", "distance", "angle")


def _random_positions(T, n, seed=0):
    """Cumulative count positions of a random slip, m."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(-3, 8, size=(T, n, 2))
    return np.cumsum(steps, axis=0) * METERS_PER_COUNT + rng.normal(0, 0.05, (n, 2))


def _assert_estimates_close(a: SlipEstimate, b: SlipEstimate, atol=1e-12):
    for name in FIELDS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=atol)


def _stack(estimates):
    return SlipEstimate(*(np.stack([getattr(e, f) for e in estimates]) for f in FIELDS))


def _concat(parts):
    return SlipEstimate(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))


def test_thesis_defaults_and_design():
    # Thesis ch. 3: third-order Butterworth, 45 Hz cut-off, 1000 Hz polling, d = 35 mm.
    assert (P.order, P.cutoff_hz, P.rate_hz, P.separation_m) == (3, 45.0, 1000.0, 0.035)
    sos = design_lowpass(P)
    np.testing.assert_array_equal(sos, signal.butter(3, 45.0, fs=1000.0, output="sos"))
    _, h = signal.sosfreqz(sos, worN=[0.0, 45.0], fs=FS)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    assert abs(h[1]) == pytest.approx(2**-0.5, abs=1e-9)


def test_slip_velocities_equations():
    v, w = slip_velocities([1e-3, -2e-3], [3e-3, -2e-3])
    np.testing.assert_allclose(v, [2e-3, -2e-3])  # (3.28)
    np.testing.assert_allclose(w, [2e-3 / 0.035, 0.0])  # (3.29)


def test_chunks_equal_whole_block_and_update_loop():
    T, n = 3000, 3
    x = _random_positions(T, n)
    whole = SlipFilter(n=n).filter(x)
    rng = np.random.default_rng(11)
    for _ in range(3):
        f = SlipFilter(n=n)
        cuts = np.sort(rng.choice(np.arange(1, T), size=12, replace=False))
        parts = [f.filter(chunk) for chunk in np.split(x, cuts)]
        _assert_estimates_close(_concat(parts), whole)
    f = SlipFilter(n=n)
    steps = [f.update(sample) for sample in x]
    _assert_estimates_close(_stack(steps), whole)


def test_block_with_sample_times_equals_update_with_dt():
    T, n = 500, 2
    x = _random_positions(T, n, seed=4)
    dt = np.random.default_rng(2).uniform(0.8e-3, 1.3e-3, T)
    block = SlipFilter(n=n).filter(x, dt=dt)
    f = SlipFilter(n=n)
    looped = [f.update(sample, dt=step) for sample, step in zip(x, dt, strict=True)]
    _assert_estimates_close(_stack(looped), block)


def test_mixing_update_and_filter():
    x = _random_positions(400, 2, seed=8)
    whole = SlipFilter(n=2).filter(x)
    f = SlipFilter(n=2)
    first = f.filter(x[:150])
    middle = _stack([f.update(s) for s in x[150:160]])
    last = f.filter(x[160:])
    _assert_estimates_close(_concat([first, middle, last]), whole)


def _independent_chain_response(freqs):
    """Product of the three stages' responses, each from scipy on its own."""
    alpha = P.smoothing_alpha
    _, smoother = signal.freqz([alpha], [1.0, alpha - 1.0], worN=freqs, fs=FS)
    _, difference = signal.freqz([FS, -FS], [1.0], worN=freqs, fs=FS)
    _, butter = signal.sosfreqz(design_lowpass(P), worN=freqs, fs=FS)
    return smoother * difference * butter


def test_streaming_response_matches_designed_chain():
    # Sinusoidal positions at 1, 10, 45, 100 Hz (one object each, both sensors). After the
    # transient (poles inside radius 0.9: gone to < 1e-60 after 2000 samples) the filter is
    # LTI, so the fitted complex gain equals the designed chain's up to rounding: 1e-9.
    freqs = np.array([1.0, 10.0, 45.0, 100.0])
    T, amp = 6000, 1e-3
    t = np.arange(T) / FS
    x = amp * np.sin(2 * np.pi * freqs[None, :] * t[:, None])
    est = SlipFilter(n=freqs.size).filter(np.repeat(x[:, :, None], 2, axis=2))
    keep = slice(2000, T)
    expected = _independent_chain_response(freqs)
    for i, f in enumerate(freqs):
        basis = np.stack([np.sin(2 * np.pi * f * t[keep]), np.cos(2 * np.pi * f * t[keep])], 1)
        (s, c), *_ = np.linalg.lstsq(basis, est.v1[keep, i], rcond=None)
        measured = (s + 1j * c) / amp  # response to sin: Im part of H e^{jwt} -> s=Re, c=Im
        assert measured == pytest.approx(expected[i], rel=1e-9), f
        np.testing.assert_allclose(est.v2[keep, i], est.v1[keep, i], atol=1e-15)
    np.testing.assert_allclose(chain_frequency_response(freqs), expected, rtol=1e-12)


def test_group_delay_matches_phase_slope():
    # Independent estimate: phase lag of the chain at 0.5 Hz relative to an ideal
    # differentiator (+90 deg), divided by the angular frequency; 0.5 % covers the change
    # of group delay between DC and 0.5 Hz.
    f = 0.5
    h = _independent_chain_response(np.array([f]))[0]
    delay = -(np.angle(h) - np.pi / 2) / (2 * np.pi * f)
    assert group_delay_s(P) == pytest.approx(delay, rel=5e-3)
    # Documented figure: smoother (1 - alpha) / alpha samples + 0.5 (difference) + 7.03
    # (Butterworth) samples at 1 kHz: 8.5 ms with the default alpha = 0.5.
    smoother = (1 - P.smoothing_alpha) / P.smoothing_alpha
    assert group_delay_s(P) == pytest.approx((smoother + 0.5 + 7.03) * 1e-3, abs=0.01e-3)
    assert group_delay_s(SlipFilterParams(smoothing_alpha=1.0)) < group_delay_s(P)


def _chain_bandwidth_hz(params: SlipFilterParams) -> float:
    """-3 dB frequency of the chain relative to an ideal differentiator."""

    def excess(f: float) -> float:
        gain = abs(chain_frequency_response(np.array([f]), params)[0]) / (2 * np.pi * f)
        return gain - 1 / np.sqrt(2)

    return optimize.brentq(excess, 1.0, params.rate_hz / 2 - 1.0, xtol=1e-6)


@pytest.mark.parametrize(
    ("alpha", "delay_ms", "bandwidth_hz"), [(0.5, 8.5, 42.8), (0.2, 11.5, 31.6)]
)
def test_the_documented_delay_and_bandwidth_are_the_codes(alpha, delay_ms, bandwidth_hz):
    # The module docstring's figures: the default alpha = 0.5 (8.5 ms, 42.8 Hz) and the
    # smaller alpha = 0.2 it compares (11.5 ms, 31.6 Hz).
    params = SlipFilterParams(smoothing_alpha=alpha)
    assert group_delay_s(params) * 1e3 == pytest.approx(delay_ms, abs=0.05)
    assert _chain_bandwidth_hz(params) == pytest.approx(bandwidth_hz, abs=0.05)


def test_the_default_smoothing_is_the_documented_one():
    assert P.smoothing_alpha == 0.5
    # the smoother's own -3 dB corner, 115 Hz: above the 45 Hz Butterworth
    z = np.exp(-2j * np.pi * 115.0 / FS)
    gain = abs(P.smoothing_alpha / (1 - (1 - P.smoothing_alpha) * z))
    assert gain == pytest.approx(1 / np.sqrt(2), abs=1e-3)


def test_ramp_gives_velocity_and_equations():
    # Mouse 2 (centre-of-mass side) slips faster: translation plus a rotation lowering
    # the centre of mass, so w > 0 by the sign convention.
    v1_true, v2_true = 2e-3, 5e-3
    T = 1000
    t = np.arange(T) / FS
    x = np.stack([0.1 + v1_true * t, -0.2 + v2_true * t], axis=1)
    est = SlipFilter().filter(x)
    late = slice(300, T)  # transient below 1e-12 relative after 300 samples
    np.testing.assert_allclose(est.v1[late], v1_true, rtol=1e-9)
    np.testing.assert_allclose(est.v2[late], v2_true, rtol=1e-9)
    np.testing.assert_allclose(est.v[late], (v1_true + v2_true) / 2, rtol=1e-9)  # (3.28)
    np.testing.assert_allclose(est.w[late], (v2_true - v1_true) / 0.035, rtol=1e-9)  # (3.29)
    assert np.all(est.w[late] > 0)


def test_integrated_distance_and_angle_of_a_ramp():
    v_true, w_true = 4e-3, 0.2
    T = 1500
    t = np.arange(T) / FS
    half = 0.5 * w_true * 0.035
    x = np.stack([v_true * t - half * t, v_true * t + half * t], axis=1)
    est = SlipFilter().filter(x)
    # Stated tolerance: the reported distance lags the displacement by at most the
    # chain's group delay (it is the displacement passed through smoother and Butterworth).
    displacement = v_true * t
    assert np.all(np.abs(est.distance - displacement) <= v_true * group_delay_s(P) + 1e-15)
    # After the transient the lag is exactly the group delay minus half a sample.
    lag = group_delay_s(P) - 0.5 / FS
    late = slice(300, T)
    np.testing.assert_allclose(est.distance[late], v_true * (t[late] - lag), rtol=1e-9)
    np.testing.assert_allclose(est.angle[late], w_true * (t[late] - lag), rtol=1e-9)


def test_first_sample_initialises_without_spike():
    f = SlipFilter(n=2)
    est = f.update([[0.371, -12.5], [3.0, 0.0]])
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(est, name), 0.0)
    est = SlipFilter().filter(np.full((50, 2), 0.25))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(est, name), 0.0)


def test_nan_raises_and_leaves_state_unchanged():
    x = _random_positions(200, 2, seed=1)
    f, reference = SlipFilter(n=2), SlipFilter(n=2)
    f.filter(x[:100])
    reference.filter(x[:100])
    before = f.state
    bad = x[100].copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        f.update(bad)
    with pytest.raises(ValueError, match="finite"):
        f.filter(np.concatenate([x[100:110], bad[None]]))
    with pytest.raises(ValueError, match="dt"):
        f.update(x[100], dt=0.0)
    with pytest.raises(ValueError, match="shape"):
        f.update(x[100, 0])
    after = f.state
    for key in before:
        np.testing.assert_array_equal(after[key], before[key])
    _assert_estimates_close(f.filter(x[100:]), reference.filter(x[100:]), atol=0.0)


def test_update_uses_actual_dt():
    # A ramp sampled every 2 ms with dt given reads the true velocity; the Butterworth
    # runs at the nominal rate, but its DC gain is 1.
    v_true = 3e-3
    f = SlipFilter()
    for k in range(500):
        est = f.update([v_true * 2e-3 * k, v_true * 2e-3 * k], dt=2e-3)
    assert float(est.v) == pytest.approx(v_true, rel=1e-9)
    assert est.v.shape == ()


def test_vectorised_update_matches_single_objects():
    n, T = 1000, 200
    x = _random_positions(T, n, seed=3)
    f = SlipFilter(n=n)
    for sample in x:
        est = f.update(sample)
    for name in FIELDS:
        assert getattr(est, name).shape == (n,)
    for i in (0, 417, 999):
        single = SlipFilter().filter(x[:, i, :])
        for name in FIELDS:
            assert getattr(single, name).shape == (T,)
            assert getattr(est, name)[i] == pytest.approx(getattr(single, name)[-1], abs=1e-12)


def test_state_round_trip_and_partial_reset():
    x = _random_positions(300, 3, seed=6)
    f = SlipFilter(n=3)
    f.filter(x[:100])
    saved = f.state
    continued = f.filter(x[100:])
    g = SlipFilter(n=3)
    g.set_state(saved)
    _assert_estimates_close(g.filter(x[100:]), continued, atol=0.0)
    g.reset([False, True, False])
    est = g.update(x[0])
    assert est.v[1] == 0.0 and est.distance[1] == 0.0
    assert est.distance[0] != 0.0
    with pytest.raises(ValueError, match="sos_zi"):
        g.set_state({**saved, "sos_zi": np.zeros((2, 2, 3, 1))})
    with pytest.raises(ValueError, match="missing"):
        g.set_state({"smoothed": saved["smoothed"]})


@pytest.mark.parametrize(
    "kwargs",
    [
        {"smoothing_alpha": 0.0},
        {"smoothing_alpha": 1.5},
        {"cutoff_hz": 600.0},
        {"order": 0},
        {"rate_hz": -1.0},
        {"separation_m": 0.0},
    ],
)
def test_bad_params_are_rejected(kwargs):
    with pytest.raises(ValueError, match="SlipFilterParams"):
        SlipFilterParams(**kwargs)
