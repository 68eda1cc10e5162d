"""Child processes with captured, line-prefixed output and a PID-based staged stop.

Each child runs in its own session (so its own process group): a Ctrl-C in the terminal
reaches only the runner, which forwards SIGINT to every group, waits a grace period,
then sends SIGTERM and finally SIGKILL. stdout and stderr are merged and read line by
line by one thread per child into a bounded, thread-safe :class:`LineBuffer`.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from grasp_common.entry import STOP_SIGNALS

LineSink = Callable[[str, str], None]


class LineBuffer:
    """The last ``maxlen`` output lines of one process; safe to read while it is written."""

    def __init__(self, maxlen: int = 5000) -> None:
        self._lines: deque[str] = deque(maxlen=maxlen)
        self._total = 0
        self._cond = threading.Condition()

    def append(self, line: str) -> None:
        """Buffer one line and wake the waiters."""
        with self._cond:
            self._lines.append(line)
            self._total += 1
            self._cond.notify_all()

    def lines(self) -> list[str]:
        """Return a snapshot of the buffered lines, oldest first."""
        with self._cond:
            return list(self._lines)

    @property
    def total(self) -> int:
        """How many lines were ever appended (including those dropped from the ring)."""
        with self._cond:
            return self._total

    def text(self) -> str:
        """Return the buffered lines joined by newlines."""
        return "\n".join(self.lines())

    def find(self, pattern: str | re.Pattern[str]) -> str | None:
        """Return the first buffered line containing ``pattern`` (a substring or a regex)."""
        match = _matcher(pattern)
        with self._cond:
            return next((line for line in self._lines if match(line)), None)

    def wait_for(self, pattern: str | re.Pattern[str], timeout: float) -> str | None:
        """Block until a line matching ``pattern`` is buffered; the line, or None on timeout."""
        match = _matcher(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                fresh = list(self._lines)[-(self._total - seen) :] if self._total > seen else []
                seen = self._total
                for line in fresh:
                    if match(line):
                        return line
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def __len__(self) -> int:
        with self._cond:
            return len(self._lines)


def _matcher(pattern: str | re.Pattern[str]) -> Callable[[str], bool]:
    if isinstance(pattern, re.Pattern):
        return lambda line: pattern.search(line) is not None
    return lambda line: pattern in line


@dataclass(frozen=True)
class ProcessSpec:
    """A process to start: a name for its output prefix, the command, whether it is required.

    ``env`` entries are added to (and override) the environment the process is started with.
    ``holds_stop_signals``: the process starts with SIGINT and SIGTERM blocked and unblocks
    them itself once it can take a stop (:func:`grasp_common.entry.exiting_on_stop_signals`),
    so that a stop during its interpreter's start-up waits instead of printing a traceback;
    only for programs known to do so, as any other would never see them.
    """

    name: str
    cmd: Sequence[str]
    required: bool = True
    env: Mapping[str, str] | None = None
    cwd: str | None = None
    holds_stop_signals: bool = False


class ManagedProcess:
    """One child process in its own process group, its output read into a LineBuffer."""

    def __init__(
        self,
        spec: ProcessSpec,
        env: Mapping[str, str] | None = None,
        sink: LineSink | None = None,
        buffer_lines: int = 5000,
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.required = spec.required
        self.output = LineBuffer(buffer_lines)
        full_env = dict(os.environ if env is None else env)
        full_env.update(spec.env or {})
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        self._sink = sink
        # the child inherits the signal mask of the thread that starts it
        held = spec.holds_stop_signals and hasattr(signal, "pthread_sigmask")
        if held:
            previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            self.popen = subprocess.Popen(
                list(spec.cmd),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env=full_env,
                cwd=spec.cwd,
                start_new_session=True,
            )
        finally:
            if held:
                signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        self.pid = self.popen.pid
        self._reader = threading.Thread(target=self._read, name=f"output-{spec.name}", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        stream = self.popen.stdout
        assert stream is not None
        for raw in iter(stream.readline, b""):
            line = raw.decode("utf-8", errors="replace").rstrip("\r\n")
            self.output.append(line)
            if self._sink is not None:
                self._sink(self.name, line)
        stream.close()

    @property
    def returncode(self) -> int | None:
        """The exit code (negative: killed by that signal), or None while running."""
        return self.popen.poll()

    def alive(self) -> bool:
        """Whether the process is still running."""
        return self.popen.poll() is None

    def send_signal(self, sig: int) -> None:
        """Send ``sig`` to the process group (the node and anything it started)."""
        if self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.pid, sig)

    def wait(self, timeout: float | None = None) -> int | None:
        """Wait for exit; the exit code, or None on timeout. Output is drained on exit."""
        try:
            code = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            return None
        self._reader.join(timeout=2.0)
        return code

    def stop(self, grace: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; return the exit code."""
        return stop_all([self], grace)[self.name]


def describe_exit(code: int | None) -> str:
    """'code 3', 'signal SIGKILL' or 'running'."""
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"code {code}"


def stop_all(
    procs: Iterable[ManagedProcess],
    grace: float = 5.0,
    term_grace: float = 2.0,
    abort: threading.Event | None = None,
) -> dict[str, int]:
    """Stop every process: SIGINT to all, wait up to ``grace`` s, SIGTERM, wait, SIGKILL.

    Setting ``abort`` (e.g. on a second Ctrl-C) cuts the remaining waits short. Processes
    left in a child's process group after it exits are killed too. Returns exit codes.
    """
    procs = list(procs)
    for sig, wait_s in (
        (signal.SIGINT, grace),
        (signal.SIGTERM, term_grace),
        (signal.SIGKILL, 5.0),
    ):
        running = [p for p in procs if p.alive()]
        if not running:
            break
        for p in running:
            p.send_signal(sig)
        deadline = time.monotonic() + wait_s
        while any(p.alive() for p in running) and time.monotonic() < deadline:
            if abort is not None and abort.is_set() and sig != signal.SIGKILL:
                break
            time.sleep(0.02)
    codes: dict[str, int] = {}
    for p in procs:
        code = p.wait(timeout=5.0)
        kill_group(p.pid)
        codes[p.name] = code if code is not None else -signal.SIGKILL
    return codes


def process_group_members(pgid: int) -> list[int]:
    """PIDs of live (not zombie) processes whose process group is ``pgid`` (Linux /proc)."""
    members: list[int] = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()
        if len(fields) > 2 and fields[0] != "Z" and int(fields[2]) == pgid:
            members.append(int(entry))
    return members


def kill_group(pgid: int) -> None:
    """SIGKILL whatever is left in process group ``pgid`` (after its leader was reaped)."""
    for pid in process_group_members(pgid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
