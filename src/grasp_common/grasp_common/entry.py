"""Console-script entry points that stop quietly when the stop comes while they start.

A node's module imports rclpy, numpy, scipy and rosbags: 0.5 s here, several seconds on a
loaded machine. Until the node's own handlers are up (:class:`grasp_common.runtime.
StopRequest`), SIGINT raises KeyboardInterrupt wherever the import is (numpy turns one in
its C extension into an ImportError) and SIGTERM kills the process, so a graph stopped
while it started printed one traceback per node and reported its nodes killed by a
signal. :func:`lazy_main` gives a ``main`` that imports the node's module only when it
runs: a stop during the import ends the process at once (:func:`exiting_on_stop_signals`),
one after it raises KeyboardInterrupt until the node takes the signals over; either way
the process exits with one line on stderr and exit code 0, as a stop of a running node
does.

This module imports only the standard library, so that importing it is instant.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any


def stop_quietly_while_starting(prog: str, start: Callable[[], Any]) -> Any:
    """Return ``start()``; a SIGINT or SIGTERM that it does not handle itself exits 0.

    Both raise KeyboardInterrupt until ``start`` installs its own handlers (in the main
    thread only: elsewhere signals cannot be handled), SIGINT also when the process was
    started with it ignored (from a shell's background job): the node's own handlers take
    it anyway once it runs.
    """
    if threading.current_thread() is threading.main_thread():
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.default_int_handler)
    try:
        return start()
    except KeyboardInterrupt:
        print(f"{prog}: stopped while starting", file=sys.stderr)
        if not forget_unhandled_interrupt():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)
        sys.exit(0)


def forget_unhandled_interrupt() -> bool:
    """Clear CPython's flag that a KeyboardInterrupt went unhandled.

    A KeyboardInterrupt raised in code run by ``exec`` of a string (dataclasses and
    namedtuples build their methods so, at import) sets the interpreter's
    ``_Py_UnhandledKeyboardInterrupt`` even when the caller catches it, and a process run
    with ``python -m`` (the composed graph) then kills itself with SIGINT at exit instead
    of exiting with its code. Call it where
    a KeyboardInterrupt is caught for good; False when the flag cannot be reached (not
    CPython, or a build that does not export it).
    """
    import ctypes

    try:
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0
    except (AttributeError, ValueError, OSError):
        return False
    return True


STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})


@contextlib.contextmanager
def exiting_on_stop_signals(prog: str) -> Iterator[None]:
    """Exit at once, with code 0 and one line on stderr, on SIGINT or SIGTERM in the block.

    For a node's imports, before it has anything to clean up (no rclpy context, no DDS
    participant, no file): a stop then ends the process at the next bytecode of the import,
    without waiting for the import to finish (several seconds for seven processes importing
    numpy, scipy and rclpy at once on two cores) and with no KeyboardInterrupt inside an
    extension module's initialisation (numpy turns one into an ImportError). The signals
    are unblocked as the block starts: a graph runner starts its nodes with them blocked
    (:attr:`grasp_bringup.processes.ProcessSpec.holds_stop_signals`), so that a stop during
    the interpreter's own start-up is delivered here. The previous handlers come back as the
    block ends. Outside the main thread the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    line = f"{prog}: stopped while starting\n".encode()

    def exit_now(_signum: int, _frame: Any) -> None:
        os.write(2, line)
        os._exit(0)

    previous = {signum: signal.signal(signum, exit_now) for signum in STOP_SIGNALS}
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def lazy_main(target: str) -> Callable[[], Any]:
    """Return a console-script ``main`` that imports and runs ``target`` (``module:func``).

    The import (with :func:`exiting_on_stop_signals`) and the run go through
    :func:`stop_quietly_while_starting`.
    """
    module_name, _, func_name = target.partition(":")
    if not module_name or not func_name:
        raise ValueError(f"entry point {target!r} is not 'module:function'")

    def main() -> Any:
        prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else module_name

        def start() -> Any:
            with exiting_on_stop_signals(prog):
                func = getattr(importlib.import_module(module_name), func_name)
            return func()

        return stop_quietly_while_starting(prog, start)

    main.__doc__ = f"Run {target} (imported when called)."
    main.releases_stop_signals = True  # type: ignore[attr-defined]  # see releases_stop_signals
    return main


def releases_stop_signals(executable: str) -> bool:
    """Whether the console script ``executable`` of this environment is a :func:`lazy_main`.

    False for a path or any other program. Such a process may be started with SIGINT and
    SIGTERM blocked: it unblocks them as its module's import starts. Any other program would
    never see them.
    """
    point = _console_scripts().get(executable)
    if point is None:
        return False
    try:
        return bool(getattr(point.load(), "releases_stop_signals", False))
    except Exception:  # an entry point that does not load is not one of these
        return False


@functools.lru_cache(maxsize=1)
def _console_scripts() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {point.name: point for point in entry_points(group="console_scripts")}
