"""grasp_demo's summary classifies a run as grasp_eval does (no ROS graph needed).

A harness run is replayed into the demo's :class:`Recording` the way the demo would see it:
true v, w every 10 ms (``sim/slip``: the largest of the 10 steps it covers), the forces,
the supervisor's state changes, and the simulator's ground-truth flags after the hold (its
diagnostics). The summary must reach the same outcome class, supervisor conclusion, %F_dev
and settling time as the harness.
"""

import math

import numpy as np
import pytest

from adaptive_grasp.controller import ControllerConfig
from adaptive_grasp.laws import LawConfig
from adaptive_grasp.supervisor import STATES
from grasp_bringup.demo import Recording, summarise
from grasp_eval.harness import RunConfig, simulate
from grasp_eval.scenarios import ch3_config
from gripper_sim.objects import CATALOG

# grasp_bringup.demo imports rclpy (no node is made here).
pytestmark = pytest.mark.ros

TRUTH_EVERY = 10  # sim/slip at 100 Hz


def replay(res) -> Recording:
    s, m = res.series, res.metrics[0]
    rec = Recording()
    t = list(s.t)
    for key, values in (("F_true", s.true_force), ("F_a", s.force), ("F_d", s.f_d)):
        rec.series[key] = (t, list(values[:, 0]))
    # sim/slip: every 10th step, the value of largest magnitude of the 10 steps it covers
    for key, values in (("v_true", s.true_v[:, 0]), ("w_true", s.true_w[:, 0])):
        ks = list(range(TRUTH_EVERY - 1, len(t), TRUTH_EVERY))
        peaks = [float(max(values[k + 1 - TRUTH_EVERY : k + 1], key=abs)) for k in ks]
        rec.series[key] = ([t[k] for k in ks], peaks)
    codes = s.state[:, 0].astype(int)
    change = np.flatnonzero(np.diff(codes, prepend=-1))
    rec.states = [(t[k], STATES[codes[k]].value) for k in change]
    rec.truth = [
        (
            t[-1],
            {
                "crushed": m["crushed"],
                "lost": m["lost"],
                "lifted_off": m["lifted_off"],
                "on_base": m["on_base"],
                "slip_angle_rad": m["slip_angle_rad"],
            },
        )
    ]
    return rec


@pytest.mark.parametrize("name", ["box1", "box2"])
def test_an_adaptive_hold_is_summarised_as_grasp_eval_classifies_it(name):
    obj = CATALOG[name]
    res = simulate([obj], ch3_config(), record=[0])
    m = res.metrics[0]
    # forces at the end of the run, as the harness takes them (its last recorded step)
    figures, lines = summarise(replay(res), obj, 0.0, float(res.series.t[-1]), hold_s=60.0)
    assert figures["outcome"] == m["outcome"] == "held_adaptively"
    assert figures["supervisor_outcome"] == m["supervisor_outcome"]
    assert not figures["supervisor_disagrees"]
    assert figures["final_state"] == "hold"
    assert figures["settling_supervisor_s"] == pytest.approx(m["settling_supervisor_s"], abs=2e-3)
    # 100 Hz samples of the true slip against the harness's 1 kHz steps
    assert figures["settling_s"] == pytest.approx(m["settling_s"], abs=0.02)
    assert figures["f_gt_final_n"] == pytest.approx(m["f_gt_final"])
    assert figures["pct_f_dev_final"] == pytest.approx(m["pct_f_dev_final"], abs=0.1)
    assert any(line.startswith("outcome           held_adaptively") for line in lines)


def test_a_grip_that_cannot_lift_the_object_is_not_lifted_by_both():
    obj = CATALOG["box1"]
    weak = ControllerConfig(law=LawConfig(name="fixed", fixed_force_n=2.0))
    res = simulate([obj], RunConfig(controller=weak, duration_s=12.0), record=[0])
    figures, lines = summarise(replay(res), obj, 0.0, float(res.series.t[-1]))
    # the supervisor sees the fingers slide along the standing object for the whole lift
    assert figures["final_state"] == "not_lifted"
    assert figures["supervisor_outcome"] == "not_lifted" == res.metrics[0]["outcome"]
    assert figures["outcome"] == "not_lifted" and not figures["supervisor_disagrees"]
    assert figures["settling_s"] == pytest.approx(4.0, abs=0.02)  # the 20 mm lift at 5 mm/s
    assert any(line.startswith("outcome           not_lifted") for line in lines)


def test_a_hold_the_ground_truth_contradicts_is_reported_so():
    obj = CATALOG["box1"]
    res = simulate([obj], ch3_config(), record=[0])
    rec = replay(res)
    t_end, truth = rec.truth[-1]
    rec.truth = [(t_end, {**truth, "lifted_off": False, "on_base": True})]
    figures, lines = summarise(rec, obj, 0.0, float(res.series.t[-1]), hold_s=60.0)
    assert figures["final_state"] == "hold"
    assert figures["supervisor_outcome"] == "held_adaptively"
    assert figures["outcome"] == "not_lifted" and figures["supervisor_disagrees"]
    assert any("contradicted by the ground truth" in line for line in lines)


def test_without_ground_truth_the_outcome_is_unknown_and_a_moving_object_unsettled():
    obj = CATALOG["box1"]
    weak = ControllerConfig(law=LawConfig(name="fixed", fixed_force_n=2.0))
    res = simulate([obj], RunConfig(controller=weak, duration_s=3.0), record=[0])
    rec = replay(res)
    rec.truth = []
    figures, lines = summarise(rec, obj, 0.0, float(res.series.t[-1]))
    assert figures["outcome"] is None and figures["supervisor_outcome"] == "unfinished"
    assert math.isnan(figures["settling_s"])  # still sliding when the run ends
    assert any("unknown (no ground truth" in line for line in lines)
