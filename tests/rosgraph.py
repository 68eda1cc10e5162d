"""Helpers for tests that run real ROS 2 processes talking over DDS.

- :func:`ros_env`: a child environment on a private ``ROS_DOMAIN_ID``, localhost discovery,
  unbuffered Python output.
- :func:`start_process` / :class:`Proc`: a child in its own process group with captured
  output and a PID-based staged stop (SIGINT, SIGTERM, SIGKILL); :func:`running` stops
  every process it is given, whatever happens in the block.
- :func:`wait_for`: poll a condition with a timeout (never a bare sleep).
- :class:`RosClient`: an in-test rclpy node on its own ``Context`` and domain, spun by a
  background thread, to collect messages and call services with timeouts.
- :func:`shm_snapshot` / :func:`cleanup_shm`: Fast DDS shared-memory files (the product's
  :mod:`grasp_bringup.shm`); :meth:`Proc.stop` cleans what a process killed by a signal left.

Shared memory: with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` this rmw_fastrtps (Jazzy,
Fast DDS 2.14) uses the shared-memory transport even when a UDP-only profile is given
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` or ``FASTRTPS_DEFAULT_PROFILES_FILE`` remove it only
for the other discovery ranges), so a SIGKILLed node leaves ``/dev/shm/fastrtps_*`` files.
:func:`cleanup_shm` removes the ones created since a snapshot whose owner is gone: the
``_el``/``_sl`` lock file is free (the check Fast DDS' own ``fastdds shm clean`` makes),
or, for a port left without a lock file, no live process maps it. :meth:`Proc.stop` runs
it for a process that ended by a signal, ``tests/conftest.py`` at the end of the session,
and the graph runner for its own graphs.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from grasp_bringup.processes import (
    LineBuffer,
    ManagedProcess,
    ProcessSpec,
    process_group_members,
)
from grasp_bringup.shm import SHM_DIR, clean_stale, fastdds_files, is_locked

__all__ = [
    "Collector",
    "Proc",
    "RosClient",
    "cleanup_shm",
    "is_locked",
    "leftover_pids",
    "ros_env",
    "running",
    "shm_snapshot",
    "start_process",
    "wait_for",
]
STOP_TIMEOUT_S = 5.0


# --------------------------------------------------------------------------- environment
def ros_env(domain_id: int, extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``os.environ`` for a child on ``domain_id``, discovering on localhost only."""
    if not 0 <= int(domain_id) <= 232:
        raise ValueError(f"ROS_DOMAIN_ID {domain_id} outside 0..232")
    env = dict(os.environ)
    env.update(
        {
            "ROS_DOMAIN_ID": str(int(domain_id)),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "PYTHONUNBUFFERED": "1",
            "RCUTILS_COLORIZED_OUTPUT": "0",
        }
    )
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; would conflict with the range
    env.pop("ROS_STATIC_PEERS", None)
    # the project's Fast DDS profile, if this process chose it, is the child's own choice
    from grasp_common.dds_profile import LOCALHOST_PROFILE, PROFILE, PROFILES_ENV

    if env.get(PROFILES_ENV) in (str(PROFILE), str(LOCALHOST_PROFILE)):
        del env[PROFILES_ENV]
    env.update(extra or {})
    return env


# --------------------------------------------------------------------------- shared memory
def shm_snapshot() -> set[str]:
    """Names of the Fast DDS files in /dev/shm now."""
    return fastdds_files(SHM_DIR)


def cleanup_shm(before: set[str]) -> list[str]:
    """Remove the Fast DDS files created since ``before`` whose owners are gone
    (:func:`grasp_bringup.shm.clean_stale`: a free lock file, or for a file without one,
    no live process mapping it)."""
    return clean_stale(SHM_DIR, only=shm_snapshot() - before, wait=True)


# --------------------------------------------------------------------------- processes
class Proc:
    """A child process (own process group) with captured output and a staged stop."""

    def __init__(
        self,
        cmd: Sequence[str],
        env: Mapping[str, str],
        name: str | None = None,
        cwd: str | None = None,
    ) -> None:
        self.cmd = [str(c) for c in cmd]
        self.name = name or Path(self.cmd[0]).name
        self._shm_before = shm_snapshot()
        self._proc = ManagedProcess(ProcessSpec(self.name, self.cmd, cwd=cwd), env=env)
        self.pid = self._proc.pid

    @property
    def output(self) -> LineBuffer:
        return self._proc.output

    @property
    def returncode(self) -> int | None:
        return self._proc.returncode

    def alive(self) -> bool:
        return self._proc.alive()

    def text(self) -> str:
        """All captured output so far (stdout and stderr merged)."""
        return self._proc.output.text()

    def wait_for_output(self, pattern: Any, timeout: float) -> str | None:
        """The first output line containing ``pattern`` (str or regex), or None on timeout."""
        return self._proc.output.wait_for(pattern, timeout)

    def send_signal(self, sig: int) -> None:
        """Signal the process itself (not its group), as a terminal or supervisor would."""
        if self.alive():
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def wait(self, timeout: float) -> int | None:
        """The exit code, or None if still running after ``timeout`` s."""
        return self._proc.wait(timeout)

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, after ``timeout`` s SIGTERM, then SIGKILL; the exit code. A process that
        ended by a signal leaves Fast DDS files: those created since it started whose
        owner is gone are removed."""
        code = self._proc.stop(timeout)
        if code < 0:
            cleanup_shm(self._shm_before)
        return code

    def __repr__(self) -> str:
        return f"Proc({self.name!r}, pid={self.pid}, returncode={self.returncode})"


def start_process(
    cmd: Sequence[str], env: Mapping[str, str], name: str | None = None, cwd: str | None = None
) -> Proc:
    """Start ``cmd`` in its own process group with output captured."""
    return Proc(cmd, env, name=name, cwd=cwd)


@contextlib.contextmanager
def running(*procs: Proc, timeout: float = STOP_TIMEOUT_S) -> Iterator[tuple[Proc, ...]]:
    """Yield ``procs`` and stop every one of them on exit, even after a failure."""
    try:
        yield procs
    finally:
        for p in procs:
            p.stop(timeout)


def leftover_pids(pids: Sequence[int]) -> list[int]:
    """Of ``pids`` (each a process-group leader), those with any live process in the group."""
    return [pid for pid in pids if process_group_members(pid)]


def wait_for(predicate: Callable[[], Any], timeout: float, interval: float = 0.05) -> Any:
    """Call ``predicate`` until it returns something truthy; that value, or the last one."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(interval)


# --------------------------------------------------------------------------- rclpy client
class Collector:
    """Messages received on one subscription, in arrival order (thread-safe)."""

    def __init__(self) -> None:
        self._messages: list[Any] = []
        self._cond = threading.Condition()

    def __call__(self, msg: Any) -> None:
        with self._cond:
            self._messages.append(msg)
            self._cond.notify_all()

    @property
    def messages(self) -> list[Any]:
        with self._cond:
            return list(self._messages)

    def __len__(self) -> int:
        with self._cond:
            return len(self._messages)

    def wait_for_count(self, n: int, timeout: float) -> bool:
        """Whether at least ``n`` messages arrived within ``timeout`` s."""
        return self.wait_until(lambda msgs: len(msgs) >= n, timeout)

    def wait_until(self, predicate: Callable[[list[Any]], bool], timeout: float) -> bool:
        """Whether ``predicate(messages)`` became true within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while not predicate(self._messages):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)
            return True


class RosClient:
    """An rclpy node of the test process on its own Context and ``domain_id``.

    Use as a context manager; a background thread spins it until :meth:`close`.
    """

    def __init__(self, domain_id: int, name: str = "test_client") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        # rcl reads the discovery range from the environment at init time
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.domain_id = int(domain_id)
        self.context = Context()
        rclpy.init(
            args=[],
            context=self.context,
            domain_id=self.domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node(name, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"spin-{name}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down while waiting
                if self._stop.is_set() or not self.context.ok():
                    return
                raise

    def subscribe(self, topic: str, msg_type: type, qos: Any = None) -> Collector:
        """Collect every ``msg_type`` message on ``topic`` (default: reliable, depth 1000)."""
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        if qos is None:
            qos = QoSProfile(
                depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
            )
        collector = Collector()
        self.node.create_subscription(msg_type, topic, collector, qos)
        return collector

    def publishers(self, topic: str) -> int:
        """How many publishers of ``topic`` this node has discovered."""
        return self.node.count_publishers(topic)

    def call(self, srv_type: type, name: str, request: Any = None, timeout: float = 5.0) -> Any:
        """Call service ``name`` and return the response; TimeoutError if none comes."""
        deadline = time.monotonic() + timeout
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"service {name} not available within {timeout:g} s")
            done = threading.Event()
            future = client.call_async(request if request is not None else srv_type.Request())
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(max(0.0, deadline - time.monotonic())):
                future.cancel()
                raise TimeoutError(f"service {name} did not answer within {timeout:g} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self) -> RosClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
