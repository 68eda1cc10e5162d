"""Console-script entry points: a stop while the node's module is imported exits 0 quietly
and at once, the target's exit code passes through, a malformed target is refused; the
interrupt flag of CPython cleared."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from grasp_common.entry import lazy_main

# A node module that takes its time to import, and tells the test when it is inside an
# ``exec`` of a string (where dataclasses and namedtuples build their methods: a
# KeyboardInterrupt there would set CPython's flag that kills the process with SIGINT at
# exit) and when its import is done; a stop ends the process before that.
SLOW_MODULE = """
import pathlib, sys, time
pathlib.Path(sys.argv[1]).write_text("importing")
exec("import time\\nt0 = time.monotonic()\\nwhile time.monotonic() < t0 + 3:\\n  time.sleep(0.01)")
pathlib.Path(sys.argv[1]).write_text("imported")


def main():
    return 5  # not reached: the stop came first
"""
RUNNING_MODULE = """
def main():
    return 3
"""
# Run with ``python -m`` (as the composed graph is): on that path CPython honours the flag.
LAUNCHER = "import sys\nfrom grasp_common.entry import lazy_main\nsys.exit(lazy_main({!r})())\n"


def _start(tmp_path: Path, module: str, source: str) -> tuple[subprocess.Popen, Path]:
    (tmp_path / f"{module}.py").write_text(source)
    (tmp_path / "launch_node.py").write_text(LAUNCHER.format(f"{module}:main"))
    marker = tmp_path / "marker"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "launch_node", str(marker)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, marker


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_node_module_imports_exits_0_with_one_line(tmp_path, signum):
    proc, marker = _start(tmp_path, "slow_node", SLOW_MODULE)
    try:
        deadline = time.monotonic() + 30
        while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert marker.exists(), proc.communicate(timeout=5)
        time.sleep(0.05)  # inside the exec'd loop
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert err.strip().endswith("stopped while starting"), err
    assert marker.read_text() == "importing"  # it did not wait for the import to end


def test_the_targets_exit_code_passes_through(tmp_path):
    proc, _ = _start(tmp_path, "running_node", RUNNING_MODULE)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 3, err


@pytest.mark.parametrize("target", ["no_colon", ":main", "module:"])
def test_a_malformed_target_is_refused(target):
    with pytest.raises(ValueError, match="module:function"):
        lazy_main(target)


CAUGHT_IN_EXEC = """
import sys
from grasp_common.entry import forget_unhandled_interrupt
try:
    exec("raise KeyboardInterrupt")
except KeyboardInterrupt:
    if sys.argv[1] == "forget":
        forget_unhandled_interrupt()
    sys.exit(4)
"""


def test_a_caught_interrupt_from_exec_exits_with_its_code_once_forgotten(tmp_path):
    (tmp_path / "caught_in_exec.py").write_text(CAUGHT_IN_EXEC)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}

    def run(how: str) -> int:
        cmd = [sys.executable, "-m", "caught_in_exec", how]
        return subprocess.run(cmd, env=env, capture_output=True, timeout=30).returncode

    # CPython's behaviour the function exists for: killed by SIGINT despite the except
    assert run("keep") == -signal.SIGINT
    assert run("forget") == 4
