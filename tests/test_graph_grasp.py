"""One-click grasps of the live sim_grasp graph over DDS (composed, EventsExecutor).

Each object is grasped twice: once with the simulator in lockstep with the graph
(``publish_clock`` + ``lockstep``, the other nodes on ``use_sim_time``: every step waits for
the command computed from the previous step's sample), and once in real time as deployed
(the simulator steps on its own 1 ms deadlines and the graph must keep up).

For a translational (box1), a rotational (box2) and the 30-degree rolled object
(box3_rolled30), in both modes: ``grasp/start`` once -> ``hold``; the final true force is
within 10 % of the object's F_gt (the thesis' %F_dev are 2.8-7.8 %, tables 3.1-3.3); the
object is off its base and in the fingers; the plant's force never exceeded the driver's
limit; ``grasp/release`` opens the fingers and the supervisor returns to ``idle``.

The relaxing law (``law:=relax``, beyond the thesis) grasps box1 and box2 in real time and,
after 6 s of hold, holds within 5 % of F_gt.

The two modes are not compared with each other: neither is reproducible from run to run
to better than a few percentage points of %F_dev, because the click falls at a different
step of the sensors' noise streams, of the FSR's 16-step sampling and of the supervisor's
10 ms timer each time (measured: box1 3.7-7.2 % in lockstep alone; in the deterministic
harness a 1-15 ms shift of one phase alone moves these objects by 1.4-6.0 points,
``scripts/phase_spread.py``).
"""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph import RosClient, ros_env
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_bringup.demo import LOCKSTEP_SETS, start_when_ready
from grasp_bringup.graph_runner import start_graph
from grasp_common.qos import SENSOR_DATA
from grasp_eval.outcomes import minimal_force_final
from gripper_sim.objects import get_object

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
DRIVER_MAX_FORCE_N = 30.0  # gripper_driver's max_force default (ros2_ws/params/driver.yaml)
F_DEV_TOL = 0.10


def grasp_overrides(name: str, lockstep: bool = True, law: str | None = None) -> dict:
    """The parameters the protocol sets per object: roll from the arm, initial grasp force
    (and the controller's law, if given)."""
    obj = get_object(name)
    return {
        "sets": [
            *(LOCKSTEP_SETS if lockstep else []),
            ("gripper_sim", "object", name),
            *([("grasp_controller", "law", law)] if law else []),
            ("grasp_controller", "roll", repr(float(obj.roll_rad))),
            ("grasp_supervisor", "contact_force_n", repr(float(max(1.5, obj.initial_force_n)))),
        ]
    }


def states_of(collector) -> list[str]:
    return [m.data for m in collector.messages]


@pytest.mark.parametrize("name", ["box1", "box2", "box3_rolled30"])
@pytest.mark.parametrize("lockstep", [True, False], ids=["lockstep", "real_time"])
def test_one_click_grasp_holds_with_near_minimal_force(
    name: str, lockstep: bool, domain_id: int
) -> None:
    one_click_grasp(name, domain_id, lockstep)


@pytest.mark.parametrize("name", ["box1", "water_bottle_113", "box2"])
def test_the_relaxing_law_holds_near_the_minimal_force_live(name: str, domain_id: int) -> None:
    """``law:=relax`` in the real-time graph, a translational object and two rotational
    ones: after its relaxation the grip is within 5 % of F_gt. In the harness over
    sensor-noise seeds 0-19 each ends within 5 % every time (box1 +0.1 to +2.7 %, the water
    bottle +0.3 to +2.3 %, box2 -0.7 to +2.8 %)."""
    one_click_grasp(name, domain_id, lockstep=False, law="relax", hold_s=6.0, tol=0.05)


def one_click_grasp(
    name: str,
    domain_id: int,
    lockstep: bool,
    law: str | None = None,
    hold_s: float = 0.5,
    tol: float = F_DEV_TOL,
) -> float:
    """Grasp, hold ``hold_s``, check the final force within ``tol`` of F_gt, release;
    returns the final true force of the hold, N."""
    obj = get_object(name)
    env = ros_env(domain_id, {"GRASP_EXECUTOR": "events"})
    graph = start_graph(
        "sim_grasp", composed=True, env=env, overrides=grasp_overrides(name, lockstep, law)
    )
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            force = client.subscribe("sim/contact_force", WrenchStamped, SENSOR_DATA)
            truth = client.subscribe("sim/slip", TwistStamped, SENSOR_DATA)
            distance = client.subscribe("slip/distance", PointStamped, SENSOR_DATA)
            joints = client.subscribe("gripper/joint_states", JointState, SENSOR_DATA)
            assert state.wait_until(lambda m: m and m[-1].data == "idle", 30), graph.output(
                "composed"
            )[-20:]
            assert force.wait_for_count(200, 10), "no sim/contact_force"
            resp = start_when_ready(lambda: client.call(Trigger, "grasp/start", timeout=10))
            assert resp.success, resp.message
            done = state.wait_until(lambda m: m[-1].data in ("hold", "fault", "timeout"), 30)
            assert done and states_of(state)[-1] == "hold", states_of(state)
            assert {"closing", "regrasp"} <= set(states_of(state)), states_of(state)
            n = len(force)
            assert force.wait_for_count(n + int(1000 * hold_s), hold_s + 5)  # the hold
            if law is not None:  # the law under test relaxed without a new regrasp
                assert states_of(state)[-1] == "hold", states_of(state)
            final = force.messages[-1].wrench.force.z
            # The thesis' laws against F_gt of the initial pose (the thesis' tables); the
            # relaxing law against F_gt of the final pose (the measure): an object
            # that turned by theta needs max(F_trans, F_rot cos(theta)), theta from the
            # filter's integrated slip angle.
            f_gt = obj.f_gt_n
            if law is not None:
                assert distance.messages, "no slip/distance"
                theta = distance.messages[-1].point.z
                f_gt = minimal_force_final(obj.f_translational_n, obj.f_rotational_n, theta)
            print(
                f"\n{name} ({law or 'switched'}, {'lockstep' if lockstep else 'real time'}):"
                f" {final:.2f} N, F_gt {f_gt:.2f} N ({100 * (final - f_gt) / f_gt:+.1f} %)"
            )
            assert abs(final - f_gt) <= tol * f_gt, (final, f_gt)
            peak = max(m.wrench.force.z for m in force.messages)
            assert peak < DRIVER_MAX_FORCE_N, peak
            height = truth.messages[-1].twist.linear.z
            assert height > 0.0, "the object is back on its base (dropped)"
            assert all(math.isfinite(m.wrench.force.z) for m in force.messages)
            # release: the fingers open and the supervisor is idle again
            gap_hold = joints.messages[-1].position[0]
            t_rel = time.monotonic()
            assert client.call(Trigger, "grasp/release", timeout=10).success
            assert state.wait_until(lambda m: m[-1].data == "idle", 10), states_of(state)
            assert time.monotonic() - t_rel < 10
            assert joints.messages[-1].position[0] > gap_hold + 0.005
            assert force.messages[-1].wrench.force.z == 0.0
    finally:
        codes = graph.stop()
    assert codes == {"composed": 0}, (codes, graph.output("composed")[-30:])
    return final
