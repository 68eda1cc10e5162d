"""The interface contract: topic and service names (relative), message types, rates and QoS.

Other robot stacks code against these names. The tables of docs/interface.md are rendered
from this module (``python -m grasp_bringup.docs_gen``). Only names and numbers live here,
so the module imports no ROS and bag tools, tests and nodes share one source of truth.
"""

from __future__ import annotations

from dataclasses import dataclass

from grasp_common.constants import FSR_RATE_HZ, MOUSE_RATE_HZ

__all__ = ["FSR_RATE_HZ", "MOUSE_RATE_HZ"]  # re-exported: the contract's rates
CONTROL_RATE_HZ = 1000.0
DIAGNOSTICS_RATE_HZ = 2.0


@dataclass(frozen=True)
class Topic:
    """One topic of the contract."""

    name: str
    type: str  # ROS 2 type name, e.g. "geometry_msgs/msg/WrenchStamped"
    # The profile the publisher offers (grasp_common.qos.BY_NAME): "stream" (reliable,
    # volatile, keep last 5; the graph's own readers take it best effort), "reliable" or
    # "transient_local". Every publisher is reliable: a default (reliable) reader gets all.
    qos: str
    rate_hz: float | None  # nominal rate, None when published on change
    meaning: str  # fields and units, as docs/interface.md shows them
    publisher: str = ""  # the node (or other party) that publishes it
    # KEEP_LAST depth where it differs from the named profile's (grasp_common.qos): for a
    # transient_local topic, how many of the latest messages a late joiner can get.
    depth: int | None = None


@dataclass(frozen=True)
class Service:
    """One service of the contract (served with ``grasp_common.qos.SERVICE``)."""

    name: str
    type: str  # ROS 2 type name, e.g. "std_srvs/srv/Trigger"
    meaning: str
    server: str  # the node that serves it


FSR_FORCE = Topic(
    "fsr/force",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    FSR_RATE_HZ,
    "wrench.force.z = measured normal grip force F_a, N; frame fsr_finger "
    "(fsr_driver's frame_prefix + frame_id); stamp = node clock at sampling",
    "fsr_driver",
)
MOUSE1_POSITION = Topic(
    "slip_sensor/sensor1/position",
    "geometry_msgs/msg/PointStamped",
    "stream",
    MOUSE_RATE_HZ,
    "point.y = cumulative surface displacement under mouse 1, m (+y along "
    "gravity); frame slip_finger (slip_sensor's frame_prefix + "
    "frame_id); stamp = sample time",
    "slip_sensor",
)
MOUSE2_POSITION = Topic(
    "slip_sensor/sensor2/position",
    "geometry_msgs/msg/PointStamped",
    "stream",
    MOUSE_RATE_HZ,
    "point.y = cumulative surface displacement under mouse 2, m (+y along "
    "gravity); frame slip_finger (slip_sensor's frame_prefix + "
    "frame_id); stamp = sample time",
    "slip_sensor",
)
SLIP_VELOCITY = Topic(
    "slip/velocity",
    "geometry_msgs/msg/TwistStamped",
    "stream",
    MOUSE_RATE_HZ,
    "twist.linear.y = v (3.28), m/s; twist.angular.z = w (3.29), rad/s; stamp = the mouse sample's",
    "slip_filter",
)
SLIP_VELOCITY_SLOW = Topic(
    "slip/velocity_slow",
    "geometry_msgs/msg/TwistStamped",
    "stream",
    MOUSE_RATE_HZ / 10,
    "every 10th slip/velocity sample, same fields: for 100 Hz readers "
    "(the supervisor, plots), which then take no 1 kHz stream",
    "slip_filter",
)
SLIP_DISTANCE = Topic(
    "slip/distance",
    "geometry_msgs/msg/PointStamped",
    "stream",
    MOUSE_RATE_HZ / 10,
    "point.y = integrated translational slip, m; point.z = slip angle, rad",
    "slip_filter",
)
GRIPPER_COMMAND = Topic(
    "gripper/command",
    "geometry_msgs/msg/TwistStamped",
    "reliable",
    CONTROL_RATE_HZ,
    "twist.linear.x = finger closing velocity v_g, m/s; header.stamp = "
    "stamp of the slip sample it was computed from",
    "grasp_controller",
)
GRIPPER_JOINT_STATES = Topic(
    "gripper/joint_states",
    "sensor_msgs/msg/JointState",
    "stream",
    200.0,
    "name finger_gap: position = opening m, velocity = "
    "d(opening)/dt m/s (negative while closing), effort = applied "
    "force N",
    "gripper_driver",
)
DESIRED_FORCE = Topic(
    "grasp/desired_force",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    CONTROL_RATE_HZ,
    "wrench.force.z = F_d of (3.27), N; stamp = the slip sample's",
    "grasp_controller",
)
DESIRED_FORCE_SLOW = Topic(
    "grasp/desired_force_slow",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    CONTROL_RATE_HZ / 10,
    "every 10th grasp/desired_force sample: for 100 Hz readers (the "
    "supervisor, which also watches the controller by it; plots)",
    "grasp_controller",
)
DESIRED_FORCE_V = Topic(
    "grasp/desired_force_v",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    CONTROL_RATE_HZ / 10,
    "wrench.force.z = F_d^v, translational demand (3.27), N",
    "grasp_controller",
)
DESIRED_FORCE_W = Topic(
    "grasp/desired_force_w",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    CONTROL_RATE_HZ / 10,
    "wrench.force.z = F_d^w, rotational demand (3.27), N",
    "grasp_controller",
)
ESTIMATES = Topic(
    "grasp/estimates",
    "geometry_msgs/msg/Vector3Stamped",
    "stream",
    100.0,
    "vector.x = a_hat*g (N), vector.y = b_hat (N), vector.z = phi (rad)",
    "grasp_controller",
)
GRASP_STATE = Topic(
    "grasp/state",
    "std_msgs/msg/String",
    "transient_local",
    None,
    "supervisor state name: idle, closing, lifting, regrasp, "
    "open_loop_regrasp, open_loop_check, hardware_limit_regrasp, hold, "
    "timeout, not_lifted, dropped, fault, releasing; a depth-1 reader "
    "joining late gets the current state last (it may take an earlier one "
    "first while the history arrives), and the "
    "writer's history re-sends every transition to a reader that fell behind "
    "(a recorder under load)",
    "grasp_supervisor",
)
EVENT_HISTORY = 10
"""Transitions the ``grasp/event`` writer keeps for late joiners (its KEEP_LAST depth)."""
GRASP_EVENT = Topic(
    "grasp/event",
    "std_msgs/msg/String",
    "transient_local",
    None,
    "each supervisor transition, 'from -> to: reason'; the writer keeps the "
    "last ones for late joiners",
    "grasp_supervisor",
    depth=EVENT_HISTORY,
)
ROLL = Topic(
    "gripper/roll",
    "std_msgs/msg/Float64",
    "reliable",
    None,
    "gripper roll angle phi, rad (optional input of the controller, used with "
    "roll_from_topic: true)",
    "the arm or the user",
)
SIM_CONTACT_FORCE = Topic(
    "sim/contact_force",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    MOUSE_RATE_HZ,
    "true F_a of the plant, N (force.z)",
    "gripper_sim",
)
SIM_FSR_FORCE = Topic(
    "sim/fsr_force",
    "geometry_msgs/msg/WrenchStamped",
    "stream",
    FSR_RATE_HZ,
    "true F_a at the FSR's sampling steps (every 16th step): "
    "what the simulated FSR measures, N (force.z)",
    "gripper_sim",
)
SIM_SURFACE = Topic(
    "sim/surface",
    "geometry_msgs/msg/PointStamped",
    "stream",
    MOUSE_RATE_HZ,
    "true surface displacement under the mice: point.x = mouse 1, point.y = "
    "mouse 2 (m); point.z = 1 when the pads touch the object, else 0",
    "gripper_sim",
)
SIM_SLIP = Topic(
    "sim/slip",
    "geometry_msgs/msg/TwistStamped",
    "stream",
    100.0,
    "true v (linear.y, m/s), w (angular.z, rad/s), each the value of largest "
    "magnitude in the 10 steps the sample covers; object height above its base "
    "(linear.z, m), deformation (linear.x, m)",
    "gripper_sim",
)
SIM_OBJECT = Topic(
    "sim/object",
    "std_msgs/msg/String",
    "transient_local",
    None,
    "JSON: object parameters, f_gt_n, lift mode/speed/height, gripper limits; "
    "published at start-up and on sim/reset",
    "gripper_sim",
)
SIM_GRIPPER_STATE = Topic(
    "sim/gripper/state",
    "geometry_msgs/msg/Vector3Stamped",
    "stream",
    500.0,
    "internal: vector.x = gap m, vector.y = d(gap)/dt m/s, vector.z = "
    "true force N (rate: gripper_sim's state_rate_hz)",
    "gripper_sim",
)
SIM_VELOCITY_COMMAND = Topic(
    "sim/gripper/velocity_command",
    "geometry_msgs/msg/TwistStamped",
    "stream",
    CONTROL_RATE_HZ,
    "internal: twist.linear.x = limited closing velocity, m/s; stamp = the slip sample's",
    "gripper_driver",
)
DIAGNOSTICS = Topic(
    "/diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    "reliable",
    DIAGNOSTICS_RATE_HZ,
    "one status per node, at this rate each (level, "
    "message, key/values; controller: estimates, drop counts, latency "
    "p50/p99/max)",
    "every node",
)
CLOCK = Topic(
    "/clock",
    "rosgraph_msgs/msg/Clock",
    "reliable",
    MOUSE_RATE_HZ,
    "simulated time, one message per 1 ms step (only with publish_clock: true, lockstep)",
    "gripper_sim",
)

TOPICS: tuple[Topic, ...] = (
    FSR_FORCE,
    MOUSE1_POSITION,
    MOUSE2_POSITION,
    SLIP_VELOCITY,
    SLIP_VELOCITY_SLOW,
    SLIP_DISTANCE,
    GRIPPER_COMMAND,
    GRIPPER_JOINT_STATES,
    DESIRED_FORCE,
    DESIRED_FORCE_SLOW,
    DESIRED_FORCE_V,
    DESIRED_FORCE_W,
    ESTIMATES,
    GRASP_STATE,
    GRASP_EVENT,
    SIM_CONTACT_FORCE,
    SIM_FSR_FORCE,
    SIM_SURFACE,
    SIM_SLIP,
    SIM_OBJECT,
    DIAGNOSTICS,
)

EXTRA_TOPICS: tuple[Topic, ...] = (ROLL, SIM_GRIPPER_STATE, SIM_VELOCITY_COMMAND, CLOCK)
"""Topics outside :data:`TOPICS` (not recorded by default): the controller's optional roll
input, the simulator's internal link with the gripper driver, and /clock."""

# Services
GRASP_START = "grasp/start"
GRASP_RELEASE = "grasp/release"
SIM_LIFT = "sim/lift"  # removes the resting base / starts the arm lift
SIM_RESET = "sim/reset"

SERVICES: tuple[Service, ...] = (
    Service(
        GRASP_START,
        "std_srvs/srv/Trigger",
        "one-click grasp (from idle); every call is answered, a refusal with its reason",
        "grasp_supervisor",
    ),
    Service(
        GRASP_RELEASE,
        "std_srvs/srv/Trigger",
        "release (from any other state); every call is answered, a refusal with its reason",
        "grasp_supervisor",
    ),
    Service(
        SIM_LIFT,
        "std_srvs/srv/Trigger",
        "raise the fingers by lift_height from where "
        "they are (a lift under way included), or remove the base (refused once it is "
        "gone)",
        "gripper_sim",
    ),
    Service(SIM_RESET, "std_srvs/srv/Trigger", "object back on its base", "gripper_sim"),
)

# Frames: the default frame ids. Each node stamps frame_prefix + frame_id (its parameters;
# gripper_sim has one per frame), so namespaced grippers stamp frames of their own.
FINGER_FRAME = "slip_finger"  # frame of the finger carrying the mice (y along gravity)
FSR_FRAME = "fsr_finger"  # frame of the finger carrying the FSR
GRIPPER_FRAME = "gripper"  # frame of the gripper: commands, joint states, demands


def topic(name: str) -> Topic:
    """Return the contract entry of a topic name."""
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError(f"'{name}' is not a contract topic")
