"""The relaxing law (RelaxLaw, 'relax'): its parts on their own, the catalog objects in the
closed loop, and the keys of grasp_eval's JSON that name it."""

import json
import math

import numpy as np
import pytest

from adaptive_grasp.laws import (
    CATCH,
    KEEP,
    RELAX,
    LawInput,
    RelaxGains,
    RelaxLaw,
    SwitchedAdaptiveLaw,
)
from grasp_eval import outcomes, scenarios
from grasp_eval.cli import main as eval_main
from grasp_eval.harness import simulate
from gripper_sim.objects import CATALOG, CHAPTER3

DT = 1e-3


def test_rotational_estimate_grows_with_time_turning_not_with_the_angle():
    """Equal rotation speeds, different angles: the same b_hat; and it passes the 11.5 N
    that (3.16) reaches at the 0.6 rad angle limit long before that angle is turned."""
    gains = RelaxGains()
    at_zero, at_half = RelaxLaw(None, gains), RelaxLaw(None, gains)
    for _ in range(100):
        at_zero.step(LawInput(force=3.0, v=0.0, w=0.1, theta=0.0), DT)
        at_half.step(LawInput(force=3.0, v=0.0, w=0.1, theta=0.5), DT)
    assert at_zero.b_hat == at_half.b_hat
    relax, switched = RelaxLaw(None), SwitchedAdaptiveLaw(None)
    theta = 0.0
    for _ in range(300):  # 1 rad/s for 0.3 s: 0.3 rad
        relax.step(LawInput(force=3.0, v=0.0, w=1.0, theta=theta), DT)
        switched.step(LawInput(force=3.0, v=0.0, w=1.0, theta=theta), DT)
        theta += 1.0 * DT
    assert relax.b_hat > 11.5
    assert switched.b_hat == pytest.approx(2.5 + 16.0 * math.sin(0.3), rel=0.02)


def tick(law: RelaxLaw, x: LawInput, hold: bool, held: float) -> float:
    """One controller tick of the law: it observes the input (a fresh force sample every
    tick here), then holds (``hold``) or steps."""
    law.observe(x, DT)
    if hold:
        return law.hold_target(x, True, DT, held)
    return law.step(x, DT).f_d


def hold_until(law: RelaxLaw, steps: int, v: float = 0.0, theta: float = 0.0) -> float:
    f = law.f_h
    for _ in range(steps):
        f = tick(law, LawInput(force=f, v=v, w=0.0, theta=theta), True, f)
    return f


def lagged(forces: list[float], i: int, lag_s: float) -> float:
    """The force lag_s before sample i, on the line through samples i - 1 and i."""
    return forces[i] - (forces[i] - forces[i - 1]) / DT * lag_s


def test_relaxation_lowers_until_micro_slip_then_holds_the_slip_force_plus_the_margin():
    gains = RelaxGains()
    law = RelaxLaw(None, gains)
    law.start_hold(True, 8.0, 0.0)
    assert law.relaxing
    # At rest for rest_s first: the force is not lowered yet.
    assert hold_until(law, int(gains.rest_s / DT) - 5) == 8.0
    lowered = hold_until(law, 1000)
    # lowered by relax_rate_per_s of itself per second for at least half a second
    assert lowered < 8.0 * math.exp(-0.5 * gains.relax_rate_per_s)
    assert law.relaxing
    # Micro-slip: a little more than slip_step_m of translation in one tick. Static
    # friction let go here; the force is not lowered further and the damping term acts.
    kick = 1.2 * gains.slip_step_m / DT
    during = hold_until(law, 1, v=kick)
    assert law.phase == CATCH and law.relaxing
    f_break = law.f_h
    assert during == pytest.approx(f_break + gains.hold_damping * gains.k1 * kick)
    # The object slides (kinetic friction is lower): the force ramps up by catch_rate_per_s
    # while the slip goes on, and the force at the peak slip velocity is noted.
    forces, speeds = [], [kick * (1 + k) for k in range(5)] + [kick * (5 - k) for k in range(5)]
    f = f_break
    for v in speeds:
        forces.append(f)
        f = tick(law, LawInput(force=f, v=v, w=0.0), True, f) - gains.hold_damping * gains.k1 * v
        law.moved = 0.0  # every tick a micro-slip step: the slip goes on
    assert law.f_h > f_break * (1.0 + 0.5 * gains.catch_rate_per_s * 10 * DT)
    # At rest for rest_s: the hold is the force peak_lag_s before the filtered peak (where
    # the true slip velocity peaked), plus the margin ...
    f_peak = lagged(forces, speeds.index(max(speeds)), gains.peak_lag_s)
    f = hold_until(law, int(gains.rest_s / DT) + 5)
    assert not law.relaxing and law.phase == KEEP
    # ... and never below the force where static friction let go (mu_s >= mu_k).
    at_peak = max(f_peak, f_break)
    assert f == pytest.approx(at_peak * (1.0 + gains.safety_margin))
    assert f > f_break
    assert law.f_slip == f
    # The estimates followed the force down.
    assert law.a_hat * law.g <= f + 1e-9 and law.b_hat <= f + 1e-9
    # Held from now on: at rest nothing changes ...
    assert hold_until(law, 2000) == f
    # ... a lone micro-slip step after a rest (the force dipping by its noise) changes
    # nothing ...
    hold_until(law, 1, v=kick)
    assert hold_until(law, 3000) == f  # longer than half the rest before: a lone step again
    # ... and a slip that goes on (transport: a second step 10 ms after the first) raises
    # it by the margin.
    hold_until(law, 1, v=kick)
    hold_until(law, 9)
    hold_until(law, 1, v=kick)
    raised = hold_until(law, 1)
    assert raised == pytest.approx(f * (1.0 + gains.safety_margin))


def test_a_single_mouse_glitch_does_not_end_the_relaxation():
    """A spurious count of one mouse turns the angle by 6.35 um / 35 mm = 0.18 mrad and
    moves the mean by half a count: below both micro-slip steps."""
    gains = RelaxGains()
    assert gains.angle_step_rad > 6.35e-6 / 0.035 and gains.slip_step_m > 0.5 * 6.35e-6
    law = RelaxLaw(None, gains)
    law.start_hold(True, 8.0, 0.0)
    hold_until(law, 500)
    hold_until(law, 1, theta=6.35e-6 / 0.035)
    assert law.phase == RELAX


def test_array_mode_relaxes_each_object_on_its_own():
    law = RelaxLaw(3)
    law.start_hold(np.array([True, True, False]), np.array([5.0, 6.0, 7.0]), 0.0)
    held = np.array([5.0, 6.0, 7.0])
    hold = np.array([True, True, False])
    for _ in range(1000):
        held = law.hold_target(LawInput(force=held, v=0.0, w=0.0), hold, DT, held)
    assert held[0] < 5.0 and held[1] < 6.0 and held[2] == 7.0
    assert list(law.relaxing) == [True, True, False]


@pytest.fixture(scope="module")
def catalog_relax():
    objects = [CATALOG[n] for n in CHAPTER3]
    return simulate(objects, scenarios.ch3_config(law="relax"))


def test_catalog_objects_are_held_adaptively_close_to_their_minimal_force(catalog_relax):
    """The thesis' chapter-3 objects with the relaxing law: every one held adaptively with
    the supervisor agreeing, within 5 % of the final pose's F_gt (median within 3 %: the
    lift-speed target; 2.4 % measured here, 1.5-2.0 % over the lift sweep of
    docs/evaluation.md), never below it by more than 1 %, and its relaxation over (a slip
    force found)."""
    res = catalog_relax
    dev = np.array([m["pct_f_dev_final"] for m in res.metrics])
    for m in res.metrics:
        assert m["outcome"] == outcomes.HELD_ADAPTIVELY, m["object"]
        assert not m["supervisor_disagrees"]
        assert m["peak_force_n"] <= 25.0 + 0.5
    assert np.all(np.abs(dev) <= 5.0), dev
    assert np.all(dev >= -1.0), dev
    assert np.median(np.abs(dev)) <= 3.0, dev
    law = res.controller.law
    assert not np.any(law.relaxing)
    assert np.all(law.f_slip > 0)


def test_grasp_eval_json_names_the_recommended_law_and_its_summary_keys(tmp_path):
    js = tmp_path / "mc.json"
    rc = eval_main(
        [
            "--monte-carlo",
            "6",
            "--seed",
            "3",
            "--duration",
            "8",
            "--laws",
            "relax,switched",
            "--out",
            str(tmp_path / "mc"),
            "--json",
            str(js),
            "--quiet",
            "--no-plots",
        ]
    )
    assert rc == 0
    data = json.loads(js.read_text())
    assert data["recommended"] == scenarios.RECOMMENDED_LAW == "relax"
    assert data["recommended"] in data["summaries"]
    for law in ("relax", "switched"):
        s = data["summaries"][law]
        for key in ("held_adaptively_pct", "fallback_pct", "dropped_pct"):
            assert isinstance(s[key], float) and 0.0 <= s[key] <= 100.0
        for key in ("abs_pct_f_dev_final", "settling_s"):
            assert {"median", "p95"} <= set(s[key])
            if s[key]["count"]:
                assert s[key]["median"] <= s[key]["p95"]
        assert s["abs_pct_f_dev_final"]["count"] <= s["outcomes"]["held_adaptively"]


def test_a_regrasp_starts_no_lower_than_the_force_that_failed():
    law = RelaxLaw(None)
    law.start_regrasp(True, 7.0, 0.3)
    assert law.a_hat * law.g >= 7.0 - 1e-12
    assert law.b_hat * math.cos(0.3) >= 7.0 - 1e-12
    assert law.v_peak == law.w_peak == law.f_low == 0.0
    out = law.step(LawInput(force=7.0, v=0.0, w=0.0, theta=0.3), DT)
    assert out.f_d >= 7.0 - 1e-9  # F_d does not drop below the force that failed


def _searching_law(gains: RelaxGains) -> RelaxLaw:
    """A law whose relaxation is lowering the hold force (phase RELAX, no minimum known)."""
    law = RelaxLaw(None, gains)
    law.start_hold(True, 8.0, 0.0)
    hold_until(law, 500)
    assert law.phase == RELAX and law.f_slip == 0.0
    return law


def test_a_regrasp_out_of_the_relaxation_ramps_and_holds_the_force_at_the_peak():
    """The supervisor's regrasp during the search: F_d ramps by catch_rate_per_s from the
    force that failed (not the full law's k1 v jump); the next hold is the force measured at
    the peak slip velocity plus the margin, and the search is over (KEEP)."""
    gains = RelaxGains()
    law = _searching_law(gains)
    f0 = 5.0
    law.start_regrasp(True, f0, 0.0)
    speeds = [0.002 * (1 + k) for k in range(20)] + [0.002 * (20 - k) for k in range(20)]
    forces, f = [], f0
    for v in speeds:
        forces.append(f)
        f = tick(law, LawInput(force=f, v=v, w=0.0), False, f)
    # a ramp of catch_rate_per_s per second while slipping, nothing of k1 v
    assert f == pytest.approx(f0 * (1.0 + gains.catch_rate_per_s * DT) ** len(speeds))
    f_peak = lagged(forces, speeds.index(max(speeds)), gains.peak_lag_s)
    law.start_hold(True, f, 0.0)
    assert law.phase == KEEP
    assert law.f_h == pytest.approx(f_peak * (1.0 + gains.safety_margin))


def test_a_slip_out_of_a_kept_hold_gets_the_full_law_then_a_search_above_the_minimum():
    """Transport: out of KEEP the regrasp is (3.27) with its k1 v term, and the hold after
    it is searched again, never below the minimum found before (f_slip), which this slip
    has shown too low by at least one margin."""
    gains = RelaxGains()
    law = RelaxLaw(None, gains)
    law.start_hold(True, 5.0, 0.0)
    law.phase, law.f_slip, law.f_h = KEEP, 5.0, 5.0
    law.start_regrasp(True, 5.0, 0.0)
    assert not law.gentle
    out = law.step(LawInput(force=5.0, v=0.05, w=0.0), DT)
    assert out.f_d >= 5.0 + 0.9 * gains.k1 * 0.05
    law.start_hold(True, 9.0, 0.0)
    assert law.phase == RELAX
    f = hold_until(law, 20000)
    assert f == pytest.approx(5.0 * (1.0 + gains.safety_margin)) and law.phase == KEEP


def test_a_fallbacks_hold_is_not_relaxed():
    """HOLD after the open-loop check (mode STOP) holds the force the fallback found."""
    from adaptive_grasp.controller import ControllerConfig, GraspController
    from adaptive_grasp.laws import LawConfig
    from adaptive_grasp.supervisor import Mode

    code = {m: i for i, m in enumerate(Mode)}
    ctrl = GraspController(ControllerConfig(law=LawConfig(name="relax")), n=None)
    for mode in (Mode.CLOSE, Mode.HOLD_FORCE, Mode.ADAPTIVE, Mode.CLOSE_SLOW, Mode.STOP):
        ctrl.set_mode(code[mode], 6.0)
    ctrl.set_mode(code[Mode.HOLD_FORCE], 9.0)
    x = LawInput(force=9.0, v=0.0, w=0.0)
    for _ in range(3000):
        out = ctrl.step(x, DT)
    assert out.f_d == 9.0 and not ctrl.relaxing


def test_the_force_at_the_true_peak_comes_from_the_16_ms_samples():
    """The force sensor's samples come every 16 ms and are older than the slip velocity;
    the law moves the last sample along the line through the last two to peak_lag_s before
    now (where the true slip velocity peaked when the filtered one does). On a ramp that
    is exact; in array mode each object has its own samples."""
    gains = RelaxGains()
    law, laws = RelaxLaw(None, gains), RelaxLaw(2, gains)
    period = 16
    for k in range(200):
        t = (k + 1) * DT
        t_sample = (k // period) * period * DT
        x = LawInput(force=2.0 + 10.0 * t_sample, v=0.0, w=0.0, force_age=t - t_sample)
        law.observe(x, DT)
        xs = LawInput(
            force=np.array([2.0 + 10.0 * t_sample, 3.0]),
            v=0.0,
            w=0.0,
            force_age=np.array([t - t_sample, 0.0]),
        )
        laws.observe(xs, DT)
        if k >= 2 * period:
            assert law.f_lagged == pytest.approx(2.0 + 10.0 * (t - gains.peak_lag_s), abs=1e-9)
            assert laws.f_lagged[0] == pytest.approx(law.f_lagged, abs=1e-12)
            assert laws.f_lagged[1] == pytest.approx(3.0)


def _slide_and_catch(gains: RelaxGains, phase: int) -> tuple[RelaxLaw, float, list[float]]:
    """A free object (m 0.5 kg, mu 0.5: m g / mu = 9.81 N) slides from rest at 80 % of its
    minimum while the supervisor's regrasp out of the search ramps the force. The law sees
    the force as 16 ms samples (the first ``phase`` ms into a period) and the slip velocity
    ``peak_lag_s`` late, as the filter delivers it. Returns the law, the force and the
    true slip velocities."""
    mass, mu = 0.5, 0.5
    law = _searching_law(gains)
    f = 0.8 * mass * 9.81 / mu
    law.start_regrasp(True, f, 0.0)
    lag = round(gains.peak_lag_s / DT)
    true_v = [0.0] * lag
    sample, t_sample = f, 0.0
    for k in range(3000):
        true_v.append(max(true_v[-1] + (9.81 - mu * f / mass) * DT, 0.0))
        if (k + phase) % 16 == 0:
            sample, t_sample = f, k * DT
        x = LawInput(force=sample, v=true_v[-1 - lag], w=0.0, force_age=k * DT - t_sample)
        f = tick(law, x, False, f)
    return law, f, true_v


def test_a_whole_slip_gives_the_kinetic_minimum_as_its_mean_force():
    """Integrated over a whole slip, (3.4) gives 0 = g T - (mu/m) int F dt: the mean force
    over it is m g / mu whatever the force did. Stated tolerance: the median over the 16
    phases of the force samples within 0.5 % of it, every phase within 6 % (the force
    between samples is a line through the last two, off where the ramp starts). The hold
    after it is that mean plus the margin."""
    gains = RelaxGains()
    f_gt = 9.81
    means = []
    for phase in range(16):
        law, f, true_v = _slide_and_catch(gains, phase)
        assert true_v[-1] == 0.0 and max(true_v) > 0.01  # it slid and stopped
        assert f > 1.1 * f_gt  # the force that stopped it was well above the minimum
        means.append(law.f_mean)
        law.start_hold(True, f, 0.0)
        assert law.phase == KEEP
        assert law.f_h == pytest.approx(law.f_mean * (1.0 + gains.safety_margin))
    assert np.median(means) == pytest.approx(f_gt, rel=0.005)
    assert max(abs(m / f_gt - 1.0) for m in means) < 0.06


def test_a_micro_slip_below_the_slip_thresholds_gives_its_mean_too():
    """A rotational micro-slip whose speed never reaches the 0.06 rad/s slip threshold (a
    bump of 0.05 rad/s at its top, 60 ms long): its mean force is taken between thresholds
    a third as high, and the hold is that mean plus the margin, not the force at its peak.
    The same bump at a tenth of the size is the sensors' noise and gives none."""
    gains = RelaxGains()
    for top, expected in ((0.05, True), (0.005, False)):
        law = _searching_law(gains)
        law.start_regrasp(True, 3.0, 0.0)
        forces = [3.0 + 0.02 * k for k in range(100)]
        for k, f in enumerate(forces):
            w = top * math.sin(math.pi * (k - 20) / 60) if 20 <= k < 80 else 0.0
            law.observe(LawInput(force=f, v=0.0, w=w), DT)
        assert law.f_mean == 0.0  # below the slip threshold: no whole slip
        if expected:
            # the mean of the force peak_lag_s back over the span above 0.02 rad/s
            span = [
                k
                for k in range(20, 80)
                if top * math.sin(math.pi * (k - 20) / 60) > gains.mean_w_rad_s / 3
            ]
            mean = np.mean([forces[k] - 0.02 * gains.peak_lag_s / DT for k in span])
            assert law.f_small == pytest.approx(mean, rel=1e-3)
            law.start_hold(True, forces[-1], 0.0)
            assert law.f_h == pytest.approx(law.f_small * (1.0 + gains.safety_margin))
        else:
            assert law.f_small == 0.0
