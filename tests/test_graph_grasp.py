"""One-click grasps of the live sim_grasp graph over DDS (composed, EventsExecutor).

Real time against lockstep: box1 (translational), box2 (rotational) and box3_rolled30 are
each grasped twice, once with the simulator in lockstep with the graph (``publish_clock`` +
``lockstep``, the other nodes on ``use_sim_time``: every step waits for the command computed
from the previous step's sample) and once in real time as deployed (the simulator steps on
its own 1 ms deadlines and the graph must keep up). The grasp starts by itself at the same
sample in both (``grasp_supervisor.start_at_s``; a click by hand falls at any step of the
sensors' noise streams, of the FSR's 16-step sampling and of the supervisor's 10-step
period, which alone moves one grasp by 1.4-6.0 points, ``scripts/phase_spread.py``). Both
runs are recorded to MCAP; the final %F_dev, the true force 6 s after the grasp began
(every object is in HOLD by then), of the real-time run is within 1 percentage point of the
lockstep run's, and each is within 10 % of F_gt (the thesis' %F_dev are 2.8-7.8 %, tables
3.1-3.3). Composed, real time repeats lockstep step for step unless a step is skipped (a
stall of more than ``max_catch_up_steps``): the test prints the first step at which the two
recorded force streams differ, if any.

The one-click path in real time, for the same objects: ``grasp/start`` once -> ``hold``; the
final true force within 10 % of F_gt; the object off its base and in the fingers; the
plant's force never over the driver's limit; ``grasp/release`` opens the fingers and the
supervisor returns to ``idle``.

The relaxing law (``law:=relax``, beyond the thesis) grasps box1 and box2 in real time and,
after 6 s of hold, holds within 5 % of F_gt.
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

from grasp_bag.reader import open_bag
from grasp_bringup.demo import LOCKSTEP_SETS, start_when_ready
from grasp_bringup.graph_runner import RECORDER, recorder_process, start_graph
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
def test_one_click_grasp_holds_with_near_minimal_force(name: str, domain_id: int) -> None:
    one_click_grasp(name, domain_id, lockstep=False)


START_AT_S = 2.0  # the grasp starts by itself at the 201st slip/velocity_slow sample
FINAL_AFTER_S = 6.0  # %F_dev is taken this long after the grasp began
PP_TOL = 1.0  # real time within this many percentage points of lockstep
# The simulator's gripper state at 500 Hz (gap, its rate, the true force) and the nodes' counts:
# a light recorder (one of every topic, with a busy loop beside, stalled the graph for 55-85 ms).
RECORDED = ("sim/gripper/state", "grasp/state", "/diagnostics")
DISTURBANCES = {
    "gripper_sim": ("skipped_steps", "lockstep_timeouts", "step_lag_max_ms"),
    "grasp_controller": ("stalls",),
    "grasp_supervisor": ("self_stalls", "timer_steps"),
}


@pytest.mark.parametrize("name", ["box1", "box2", "box3_rolled30"])
def test_real_time_holds_the_force_of_lockstep(name: str, domain_id: int, tmp_path) -> None:
    """Each object's final %F_dev in real time is within 1 point of its lockstep run's."""
    f_gt = get_object(name).f_gt_n
    runs = {
        mode: scheduled_grasp(name, domain_id, mode == "lockstep", tmp_path / mode)
        for mode in ("lockstep", "real_time")
    }
    dev = {mode: 100.0 * (run[0] - f_gt) / f_gt for mode, run in runs.items()}
    lock, real = runs["lockstep"][1], runs["real_time"][1]
    for mode, run in runs.items():
        print(f"\n{name} {mode}: {run[2]}")
    diverged = next((k for k in sorted(set(lock) & set(real)) if lock[k] != real[k]), None)
    print(
        f"\n{name}: lockstep {dev['lockstep']:+.2f} %, real time {dev['real_time']:+.2f} % "
        f"(F_gt {f_gt:.2f} N); force streams "
        + ("identical" if diverged is None else f"differ from {diverged} ms after the start on")
    )
    for mode, d in dev.items():
        assert abs(d) <= 100 * F_DEV_TOL, (mode, d)
    assert abs(dev["real_time"] - dev["lockstep"]) <= PP_TOL, dev


def scheduled_grasp(
    name: str, domain_id: int, lockstep: bool, bag
) -> tuple[float, dict[int, float], dict[str, float]]:
    """Run one grasp that starts by itself, recorded to ``bag``.

    Returns the true force ``FINAL_AFTER_S`` after the grasp began, N, the recorded true
    force by ms since then (the grasp begins where the fingers first move), and the
    nodes' largest counts of what a loaded machine does to the loop (:data:`DISTURBANCES`).
    """
    overrides = grasp_overrides(name, lockstep)
    overrides["sets"].append(("grasp_supervisor", "start_at_s", repr(START_AT_S)))
    env = ros_env(domain_id, {"GRASP_EXECUTOR": "events"})
    graph = start_graph(
        "sim_grasp",
        composed=True,
        env=env,
        overrides=overrides,
        recorders=[recorder_process(bag, topics=RECORDED)],
    )
    try:
        with RosClient(domain_id) as client:
            state = client.subscribe("grasp/state", String, LATCHED)
            truth = client.subscribe("sim/slip", TwistStamped, SENSOR_DATA)
            done = state.wait_until(
                lambda m: m and m[-1].data in ("hold", "fault", "timeout"), START_AT_S + 30
            )
            assert done and states_of(state)[-1] == "hold", states_of(state)
            n = len(truth)  # sim/slip at 100 Hz: 4 s of simulated time (HOLD is 2-5 s in)
            assert truth.wait_for_count(n + 400, 15), "no sim/slip"
    finally:
        codes = graph.stop()
    assert codes == {"composed": 0, RECORDER: 0}, (codes, graph.output("composed")[-30:])
    with open_bag(bag) as reader:
        gripper = [
            (stamp_of(m), m.vector.y, m.vector.z)
            for _, _, m in reader.messages(["/sim/gripper/state"])
        ]
        states = [m.data for _, _, m in reader.messages(["/grasp/state"])]
        counts = {}
        for _, _, m in reader.messages(["/diagnostics"]):
            for status in m.status:
                keys = DISTURBANCES.get(status.name.rsplit("/", 1)[-1].split(":")[-1].strip(), ())
                for kv in status.values:
                    if kv.key in keys:  # counts only grow; the lag is a window's: its worst
                        counts[kv.key] = max(counts.get(kv.key, 0.0), float(kv.value))
    assert states[-1] == "hold", states
    start_ns = next(stamp for stamp, v, _ in gripper if v != 0.0)
    by_ms = {round((stamp - start_ns) / 1e6): f for stamp, _, f in gripper}
    final_ms = round(FINAL_AFTER_S * 1e3)
    assert final_ms in by_ms, f"the bag has no sim/gripper/state {FINAL_AFTER_S} s after the start"
    return by_ms[final_ms], by_ms, counts


def stamp_of(msg) -> int:
    """A message's header stamp, ns."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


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
