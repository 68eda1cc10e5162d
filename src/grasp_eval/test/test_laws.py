"""Control laws: the update equations, bounds, and the chapter-2 simulation of the thesis."""

import math

import numpy as np
import pytest

from adaptive_grasp.laws import (
    BacksteppingLaw,
    FixedForceLaw,
    LawConfig,
    LawInput,
    Limits,
    NestedAdaptiveLaw,
    NestedGains,
    SlipServoLaw,
    SwitchedAdaptiveLaw,
    SwitchedGains,
    make_law,
)
from grasp_common.constants import G
from grasp_eval.harness import simulate_regrasp
from grasp_eval.scenarios import CH2_G, CH2_GRIPPER
from gripper_sim.objects import CH2_SIM

DT = 1e-3


def test_switched_law_equations_3_27():
    gains = SwitchedGains()
    law = SwitchedAdaptiveLaw(1, gains)
    v, w, theta, fa = 2e-3, 0.1, 0.2, 3.0
    a0, b0 = law.a_hat.copy(), law.b_hat.copy()
    out = law.step(LawInput(force=fa, v=v, w=w, theta=theta), DT)
    assert out.f_dv[0] == pytest.approx(a0[0] * G + gains.k1 * v)  # (3.9)
    assert out.f_dw[0] == pytest.approx(b0[0] * math.cos(theta) + gains.k2 * w)  # (3.14)
    assert out.f_d[0] == max(out.f_dv[0], out.f_dw[0])  # (3.18)
    assert law.a_hat[0] - a0[0] == pytest.approx(gains.gamma1 * G * v * DT)  # (3.11)
    assert law.b_hat[0] - b0[0] == pytest.approx(gains.gamma2 * w * math.cos(theta) * DT)
    # inner loop, k3 in (cm/s)/N
    assert out.v_g[0] == pytest.approx(-0.95e-2 * (fa - out.f_d[0]))
    assert a0[0] * G == pytest.approx(2.5) and b0[0] == pytest.approx(2.5)  # (3.30)


def test_roll_enters_as_g_cos_phi_and_footnote3_subsumes_it():
    phi = math.radians(30)
    law = SwitchedAdaptiveLaw(1)
    a0 = law.a_hat[0]
    out = law.step(LawInput(force=0.0, v=0.0, w=0.0, phi=phi), DT)
    assert out.a_hat_g[0] == pytest.approx(a0 * G * math.cos(phi))
    law.step(LawInput(force=0.0, v=1e-3, w=0.0, phi=phi), DT)
    assert law.a_hat[0] - a0 == pytest.approx(35 * G * math.cos(phi) * 1e-3 * DT)
    fn3 = SwitchedAdaptiveLaw(1, footnote3=True)
    before = fn3.a_sub[0]
    out = fn3.step(LawInput(force=0.0, v=1e-3, w=0.0, phi=phi), DT)
    assert out.a_hat_g[0] == pytest.approx(before)  # phi is not used
    assert fn3.a_sub[0] - before == pytest.approx(35 * G * G * 1e-3 * DT)


def test_estimates_and_force_demand_stay_in_their_bounds():
    law = SwitchedAdaptiveLaw(3, limits=Limits(max_force_n=20.0, max_speed_m_s=0.05))
    for _ in range(2000):
        out = law.step(
            LawInput(force=np.zeros(3), v=np.array([0.5, -0.5, 0.0]), w=np.array([5.0, -5.0, 0.0])),
            DT,
        )
        assert (out.f_d <= 20.0).all() and (out.f_d >= 0).all()
        assert (np.abs(out.v_g) <= 0.05).all()
    assert law.a_hat[0] * G <= 20.0 + 1e-9 and law.a_hat[1] >= 0.0
    assert law.b_hat[0] <= 20.0 + 1e-9 and law.b_hat[1] >= 0.0


def test_zero_dt_freezes_and_masked_reset():
    law = SwitchedAdaptiveLaw(2)
    law.step(
        LawInput(force=np.zeros(2), v=np.array([1e-2, 1e-2]), w=np.zeros(2)), np.array([DT, 0.0])
    )
    assert law.a_hat[0] > law.a_hat[1] == pytest.approx(2.5 / G)
    law.reset(mask=np.array([True, False]))
    assert law.a_hat[0] == pytest.approx(2.5 / G)


def test_nested_law_2_22():
    gains = NestedGains()
    law = NestedAdaptiveLaw(1, gains)
    out = law.step(LawInput(force=2.0, v=2e-3, w=0.0), DT)
    assert out.f_d[0] == pytest.approx(1.4 + 600 * 2e-3)
    assert law.b_hat[0] == pytest.approx(1.4 + 700 * 2e-3 * DT)
    assert out.v_g[0] == pytest.approx(-5e-2 * (2.0 - out.f_d[0]))  # k2 in (cm/s)/N


def test_slip_servo_multiplies_by_1002_per_tick_with_slip():
    law = SlipServoLaw(1)
    law.reset(force=2.0)
    out = law.step(LawInput(force=2.0, v=0.0, w=0.0), DT)
    assert out.f_d[0] == 2.0
    for _ in range(10):
        out = law.step(LawInput(force=2.0, v=0.01, w=0.0), DT)
    assert out.f_d[0] == pytest.approx(2.0 * 1.002**10)


def test_fixed_force_and_unknown_law():
    out = FixedForceLaw(1, limits=Limits(max_force_n=25.0)).step(
        LawInput(force=0.0, v=0.0, w=0.0), DT
    )
    assert out.f_d[0] == 25.0
    with pytest.raises(ValueError, match="choose one of"):
        make_law(LawConfig(name="magic"))
    with pytest.raises(ValueError, match="gain k1"):
        SwitchedGains(k1=-1)


def _ch2(law):
    return simulate_regrasp([CH2_SIM], law, CH2_GRIPPER, duration_s=3.0, g=CH2_G).metrics[0]


def test_backstepping_reproduces_the_chapter2_simulation():
    """Thesis, chapter 2 simulation (figure 2.6, text): immobilised within 0.6 s of slip
    onset, slip 2.1 cm (+-0.3), peak gripper speed 2.3 cm/s (+-0.3), final force within
    5 % of W/mu = 3.27 N. kappa_hat(0) is not given by the thesis: 1000 N/m here."""
    m = _ch2(BacksteppingLaw(1, limits=Limits(max_speed_m_s=1.0)))
    w_over_mu = CH2_SIM.mass_kg * CH2_G / CH2_SIM.mu
    assert m["immobilised_s"] <= 0.6
    assert m["slip_distance_m"] == pytest.approx(0.021, abs=0.003)
    assert m["peak_gripper_speed_m_s"] == pytest.approx(0.023, abs=0.003)
    assert m["final_force_n"] == pytest.approx(w_over_mu, rel=0.05)
    assert m["final_estimate_n"] == pytest.approx(3.26, rel=0.05)  # b_hat -> W/mu


def test_nested_law_also_immobilises_the_chapter2_object():
    m = _ch2(NestedAdaptiveLaw(1, NestedGains.table_2_2(), Limits(max_speed_m_s=1.0)))
    assert m["immobilised_s"] <= 0.7
    assert m["final_force_n"] == pytest.approx(3.27, rel=0.05)
