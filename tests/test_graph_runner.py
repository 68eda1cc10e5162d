"""The graph runner ``grasp_graph``: description checks, commands, and real runs over DDS.

The runs use tests/graphs/chatter.yaml: a talker (tests/nodes/talker.py, ``message`` from
tests/graphs/talker_params.yaml) and a listener, both remapped from ``chatter`` onto
``/remapped/chatter``.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from rosgraph import RosClient, leftover_pids, running, start_process, wait_for

from grasp_bringup.graph import Graph, GraphError, join_namespace, yaml_value
from grasp_bringup.graph_runner import start_graph

REPO = Path(__file__).resolve().parents[1]
CHATTER = REPO / "tests" / "graphs" / "chatter.yaml"
RUNNER = [sys.executable, "-m", "grasp_bringup.graph_runner"]
GRACE_S = 5.0  # the runner's default SIGINT-to-SIGTERM grace period
PID_ROW = re.compile(r"^\s+(\w+)\s+(\d+)\s+\S")


def run_cli(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*RUNNER, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO
    )


def pid_table(text: str) -> dict[str, int]:
    """The NAME/PID rows of the runner's start-up table."""
    rows: dict[str, int] = {}
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if "NAME" in line and "PID" in line)
    for line in lines[start + 1 :]:
        m = PID_ROW.match(line)
        if not m:
            break
        rows[m.group(1)] = int(m.group(2))
    return rows


# --------------------------------------------------------------------------- no processes
def test_dry_run_prints_the_exact_commands() -> None:
    out = run_cli(
        str(CHATTER), "--dry-run", "--set", "talker.rate_hz=50.0", "--namespace", "robot1"
    )
    assert out.returncode == 0, out.stderr
    cmds = {
        name: line
        for name, line in zip(
            out.stdout.splitlines()[::2], out.stdout.splitlines()[1::2], strict=True
        )
    }
    talker = cmds["# talker"]
    assert talker.startswith(f"{sys.executable} {REPO}/tests/nodes/talker.py --ros-args")
    for part in (
        "-r __node:=talker",
        "-r __ns:=/robot1",
        f"--params-file {REPO}/tests/graphs/talker_params.yaml",
        "-p rate_hz:=20.0",
        "-p rate_hz:=50.0",
        "-r chatter:=/remapped/chatter",
    ):
        assert part in talker
    # the command-line value comes after the description's, so it wins
    assert talker.index("rate_hz:=50.0") > talker.index("rate_hz:=20.0")
    assert "__node:=listener" in cmds["# listener"]


def test_dry_run_composed_is_one_command_with_every_plugin() -> None:
    out = run_cli(str(CHATTER), "--dry-run", "--composed")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "# composed" and len(lines) == 2
    assert "-m grasp_bringup.composed" in lines[1]
    assert "talker.py:TalkerNode" in lines[1] and "listener.py:ListenerNode" in lines[1]


def test_list_shows_nodes_and_known_graphs() -> None:
    out = run_cli(str(CHATTER), "--list")
    assert out.returncode == 0, out.stderr
    assert "talker" in out.stdout and "listener" in out.stdout
    known = run_cli("--list")
    assert known.returncode == 0
    assert re.search(r"^sim_grasp\t.*ros2_ws/graphs/sim_grasp.yaml$", known.stdout, re.M)


BAD_DESCRIPTIONS = {
    "unknown node key": (
        "nodes:\n  - {name: a, executable: x, colour: red}\n",
        "unknown key(s) colour",
    ),
    "unknown top key": ("nodez: []\n", "unknown key(s) nodez"),
    "missing executable": ("nodes:\n  - {name: a}\n", "node 'a': missing 'executable'"),
    "executable not found": (
        "nodes:\n  - {name: a, executable: no_such_exe_4711}\n",
        "executable 'no_such_exe_4711' not found",
    ),
    "params file not found": (
        "nodes:\n  - {name: a, executable: python3, parameters: [nope.yaml]}\n",
        "parameter file 'nope.yaml' not found",
    ),
    "not yaml": ("nodes: [\n", "is not valid YAML"),
    "bad node name": ("nodes:\n  - {name: 'a-b', executable: x}\n", "must be a ROS node name"),
    "duplicate names": (
        "nodes:\n  - {name: a, executable: x}\n  - {name: a, executable: y}\n",
        "repeated: a",
    ),
    "required not bool": (
        "nodes:\n  - {name: a, executable: x, required: maybe}\n",
        "'required' must be true or false",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_DESCRIPTIONS))
def test_bad_description_gives_a_clear_error_and_exit_2(tmp_path: Path, case: str) -> None:
    text, message = BAD_DESCRIPTIONS[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = run_cli(str(path), "--dry-run")
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr + out.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["no_such_graph_4711"], "graph 'no_such_graph_4711' not found"),
        ([str(CHATTER), "--set", "talker.rate_hz"], "expected NODE.PARAM=VALUE"),
        ([str(CHATTER), "--set", "nobody.x=1"], "has no node 'nobody'"),
        ([str(CHATTER), "--only", "nobody"], "has no node 'nobody'"),
        ([str(CHATTER), "--param-file", "talker=missing.yaml"], "'missing.yaml' not found"),
    ],
)
def test_bad_command_line_gives_exit_2(args: list[str], message: str) -> None:
    out = run_cli(*args, "--dry-run")
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr


def test_parameter_sources_apply_in_precedence_order(tmp_path: Path) -> None:
    (tmp_path / "node.yaml").write_text("/**:\n  ros__parameters: {x: 1}\n")
    (tmp_path / "g.yaml").write_text(
        textwrap.dedent("""\
        parameters: [{x: 0, use_sim_time: true}]
        nodes:
          - {name: a, executable: x, parameters: [node.yaml, {y: '1.0'}]}
        """)
    )
    graph = Graph.load(tmp_path / "g.yaml").with_overrides(sets=[("a", "x", "2")], namespace="/r")
    args = graph.nodes[0].ros_args(graph.namespace)
    assert args == [
        "--ros-args",
        "-r",
        "__node:=a",
        "-r",
        "__ns:=/r",
        "-p",
        "x:=0",
        "-p",
        "use_sim_time:=true",
        "--params-file",
        str(tmp_path / "node.yaml"),
        "-p",
        "y:='1.0'",
        "-p",
        "x:=2",
    ]
    assert graph.nodes[0].param_values == {"x": 2, "use_sim_time": True, "y": "1.0"}


def test_namespace_and_value_helpers() -> None:
    assert join_namespace("", "") == "/"
    assert join_namespace("robot", "sensors") == "/robot/sensors"
    assert join_namespace("/robot/", "/abs") == "/abs"
    assert yaml_value("1.0") == "'1.0'"  # stays a string for rcl
    assert yaml_value(1.0) == "1.0" and yaml_value(True) == "true"
    assert yaml_value([1, 2]) == "[1, 2]"


def test_sim_grasp_description_names_every_node_and_parameter_file() -> None:
    graph = Graph.load("sim_grasp")
    expected = {
        "gripper_sim": ("gripper_sim", "gripper_sim.sim_node:GripperSimNode", "sim.yaml"),
        "gripper_driver": (
            "gripper_sim",
            "gripper_sim.driver_node:GripperDriverNode",
            "driver.yaml",
        ),
        "fsr_driver": ("fsr_driver", "fsr_driver.driver_node:FsrDriverNode", "fsr.yaml"),
        "slip_sensor": (
            "slip_sensor",
            "slip_sensor.sensor_node:SlipSensorNode",
            "slip_sensor.yaml",
        ),
        "slip_filter": (
            "slip_sensor",
            "slip_sensor.filter_node:SlipFilterNode",
            "slip_filter.yaml",
        ),
        "grasp_controller": (
            "adaptive_grasp",
            "adaptive_grasp.controller_node:GraspControllerNode",
            "controller.yaml",
        ),
        "grasp_supervisor": (
            "adaptive_grasp",
            "adaptive_grasp.supervisor_node:GraspSupervisorNode",
            "supervisor.yaml",
        ),
    }
    assert [n.name for n in graph.nodes] == list(expected)
    for node in graph.nodes:
        package, plugin, params = expected[node.name]
        assert (node.package, node.plugin, node.executable) == (package, plugin, node.name)
        assert [f.name for f in node.param_files] == [params]
        assert node.param_files[0].parent == REPO / "ros2_ws" / "params"
        assert node.required


def test_unknown_override_node_raises_graph_error() -> None:
    with pytest.raises(GraphError, match="no node 'ghost'"):
        Graph.load(CHATTER).with_overrides(sets=[("ghost", "x", "1")])


# --------------------------------------------------------------------------- plain processes
def _python_node(name: str, code: str, required: bool = True) -> dict:
    """A graph node that is a plain Python snippet (the runner runs any executable)."""
    return {
        "name": name,
        "executable": Path(sys.executable).name,
        "args": ["-c", code],
        "required": required,
    }


STUBBORN = (
    "import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "signal.signal(signal.SIGTERM, signal.SIG_IGN); print('ready', flush=True); "
    "time.sleep(120)"
)
POLITE = (
    "import signal, sys, time; signal.signal(signal.SIGINT, lambda *a: sys.exit(0)); "
    "print('up', flush=True); time.sleep(120)"
)


@pytest.mark.graph
@pytest.mark.timeout(60)
def test_stop_escalates_to_sigkill_for_a_node_that_ignores_sigint_and_sigterm() -> None:
    graph = Graph.from_dict({"nodes": [_python_node("stubborn", STUBBORN)]}, name="t")
    handle = start_graph(graph, grace=0.5)
    with handle:
        assert handle.output_lines["stubborn"].wait_for("ready", 20.0)
        t0 = time.monotonic()
        codes = handle.stop()
        elapsed = time.monotonic() - t0
    assert codes == {"stubborn": -signal.SIGKILL}
    # 0.5 s SIGINT grace + 2 s SIGTERM grace, plus 1 s for the kill and the polling
    assert 2.5 <= elapsed < 3.5, elapsed
    assert leftover_pids(list(handle.pids.values())) == []


@pytest.mark.graph
@pytest.mark.timeout(60)
def test_a_node_that_is_not_required_may_exit_without_stopping_the_graph() -> None:
    said: list[str] = []
    graph = Graph.from_dict(
        {
            "nodes": [
                _python_node("quitter", "import sys; sys.exit(4)", required=False),
                _python_node("worker", POLITE),
            ]
        },
        name="t",
    )
    handle = start_graph(graph, sink=lambda name, line: said.append(f"[{name}] {line}"))
    with handle:
        assert handle.output_lines["worker"].wait_for("up", 20.0)
        assert wait_for(lambda: handle.returncode("quitter") is not None, 20.0)
        assert handle.wait(timeout=0.5) is None  # the graph is still running
        assert handle.alive("worker") and not handle.alive()
    assert handle.exit_codes == {"quitter": 4, "worker": 0}
    assert (
        "[grasp_graph] node 'quitter' exited with code 4 (not required; the graph keeps running)"
    ) in said


# --------------------------------------------------------------------------- real runs
@pytest.mark.graph
@pytest.mark.timeout(90)
def test_runner_runs_the_graph_and_sigint_stops_everything(
    ros_env: dict[str, str], domain_id: int
) -> None:
    from std_msgs.msg import String

    runner = start_process(
        [*RUNNER, str(CHATTER), "--set", "talker.rate_hz=50.0"],
        ros_env,
        name="grasp_graph",
        cwd=str(REPO),
    )
    with RosClient(domain_id) as client, running(runner):
        remapped = client.subscribe("/remapped/chatter", String)
        # output is prefixed with node names; the params file and --set reached the talker
        assert runner.wait_for_output(
            re.compile(r"^\[talker\] .*params: message='from_file' rate_hz=50.0"), 30.0
        ), runner.text()
        # the listener, remapped like the talker, hears it
        assert runner.wait_for_output(re.compile(r"^\[listener\] .*heard: from_file \d+$"), 30.0), (
            runner.text()
        )
        # the remapped topic carries the messages; nothing is left on the original name
        assert remapped.wait_for_count(5, 30.0)
        assert client.publishers("/chatter") == 0
        nodes = pid_table(runner.text())
        assert set(nodes) == {"talker", "listener"}
        t0 = time.monotonic()
        runner.send_signal(signal.SIGINT)
        code = runner.wait(GRACE_S + 10.0)
        stop_s = time.monotonic() - t0
    assert code == 0, runner.text()
    assert stop_s < GRACE_S, f"stop took {stop_s:.2f} s"
    assert "[grasp_graph] stopped (talker code 0, listener code 0)" in runner.text()
    assert leftover_pids(list(nodes.values())) == []


@pytest.mark.graph
@pytest.mark.timeout(90)
def test_required_node_exit_code_3_stops_the_graph_and_fails_the_runner(
    ros_env: dict[str, str],
) -> None:
    runner = start_process(
        [*RUNNER, str(CHATTER), "--set", "talker.count=5", "--set", "talker.exit_code=3"],
        ros_env,
        cwd=str(REPO),
    )
    with running(runner):
        code = runner.wait(60.0)
    text = runner.text()
    assert code == 1, text
    assert "required node 'talker' exited with code 3; stopping the graph" in text
    assert "grasp_graph: required node 'talker' failed with code 3" in text
    assert leftover_pids(list(pid_table(text).values())) == []


@pytest.mark.graph
@pytest.mark.timeout(90)
def test_composed_runs_both_nodes_in_one_process(ros_env: dict[str, str], domain_id: int) -> None:
    from std_msgs.msg import String

    runner = start_process([*RUNNER, str(CHATTER), "--composed"], ros_env, cwd=str(REPO))
    with RosClient(domain_id) as client, running(runner):
        remapped = client.subscribe("/remapped/chatter", String)
        assert runner.wait_for_output(
            re.compile(r"^\[composed\] .*\[listener\]: heard: from_file \d+$"), 30.0
        ), runner.text()
        assert remapped.wait_for_count(5, 30.0)
        table = pid_table(runner.text())
        assert list(table) == ["composed"]
        children = _children(runner.pid)
        assert children == [table["composed"]]
        runner.send_signal(signal.SIGINT)
        code = runner.wait(GRACE_S + 10.0)
    assert code == 0, runner.text()
    assert "[grasp_graph] stopped (composed code 0)" in runner.text()
    assert leftover_pids(list(table.values())) == []


@pytest.mark.graph
@pytest.mark.timeout(90)
def test_python_api_start_graph_output_and_stop(ros_env: dict[str, str], domain_id: int) -> None:
    from rcl_interfaces.srv import GetParameters

    graph = Graph.load(CHATTER)
    handle = start_graph(graph, env=ros_env, overrides={"sets": [("listener", "tag", "got")]})
    with handle:
        assert set(handle.pids) == {"talker", "listener"}
        assert handle.output_lines["listener"].wait_for("got: from_file", 30.0), handle.output(
            "listener"
        )
        assert handle.alive()
        assert handle.poll() is None
        # the talker's own parameter service reports the values the runner passed
        with RosClient(domain_id) as client:
            reply = client.call(
                GetParameters,
                "/talker/get_parameters",
                GetParameters.Request(names=["message", "rate_hz"]),
                20.0,
            )
            assert [v.string_value for v in reply.values][:1] == ["from_file"]
            assert reply.values[1].double_value == 20.0
            with pytest.raises(TimeoutError, match="not available"):
                client.call(GetParameters, "/nobody/get_parameters", timeout=0.5)
    assert handle.exit_codes == {"talker": 0, "listener": 0}
    assert handle.poll() == 0 and handle.failure is None  # a stop asked for
    assert not handle.alive("talker") and not handle.alive("listener")
    assert leftover_pids(list(handle.pids.values())) == []


@pytest.mark.graph
@pytest.mark.timeout(60)
def test_duration_stops_the_graph_cleanly_with_exit_0(ros_env: dict[str, str]) -> None:
    # 3 s: both nodes have finished starting (importing rclpy can take over a second on a
    # busy machine) when the stop comes, so each exits through its own SIGINT handling.
    out = subprocess.run(
        [*RUNNER, str(CHATTER), "--duration", "3"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=45,
        cwd=REPO,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "[grasp_graph] --duration 3 s elapsed; stopping" in out.stdout
    assert "[grasp_graph] stopped (talker code 0, listener code 0)" in out.stdout
    assert leftover_pids(list(pid_table(out.stdout).values())) == []


def _children(pid: int) -> list[int]:
    """Live child PIDs of ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rfind(")") + 2 :].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry.name))
    return sorted(out)
