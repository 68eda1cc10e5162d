"""An emulator of the Robotiq 2F-85 / 2F-140 register map, served with pymodbus over a pty.

:class:`GripperPhysics` is the gripper (no I/O): the action bits of the output registers
(activation, reset, go-to, automatic release), fingers that move toward the position
request at the SPEED register's speed, an object of a stated width and stiffness on which
they stall once the squeeze force ``k * (width - gap)`` reaches the FORCE register's force
(gOBJ = 2, object detected), a motor current that grows with the squeeze, and the faults
of the manual (0x05 and 0x07 for a go-to before the activation, 0x09 after 1 s without a
request, injected ones such as 0x0E overcurrent, which stop the fingers until a reset).
Register scales are those of :mod:`gripper_sim.robotiq` (linear SPEED and FORCE, POSITION
0 open .. 255 closed across the stroke); the activation takes ``activation_s`` and opens
the fingers. The real gripper's calibration stroke, deceleration and finger compliance
are not modelled.

:class:`RobotiqEmulator` serves it as Modbus RTU slave ``slave_id`` with pymodbus's
serial server (register blocks from 0x03E8 and 0x07D0, the status block read-only,
function codes 3, 4, 6, 16 and 23) on one pseudo-terminal pair, and copies bytes between
that pair and a second one whose slave end is the port it offers: the "cable". The copy
paces the bytes at the baud rate (10 bits a byte), can cut the cable (no replies), corrupt
the CRC of replies, replace them with noise or drop them, and can unplug the port (its pty
closes, like a USB adapter pulled out) and plug in a new one behind the same ``link``
path (a symlink, like ``/dev/serial/by-id/...``).

Run it by hand to try the driver without hardware::

    python -m gripper_sim.robotiq_emulator --link /tmp/robotiq
    gripper_driver --ros-args -p backend:=robotiq -p port:=/tmp/robotiq
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import os
import random
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gripper_sim.robotiq import (
    ACTIVATION_COMPLETED,
    DEFAULT_BAUD_RATE,
    DEFAULT_SLAVE_ID,
    INPUT_ADDRESS,
    MAJOR_FAULT,
    MODEL_2F85,
    OUTPUT_ADDRESS,
    REGISTER_COUNT,
    GripperModel,
    Request,
    Status,
    gap_of_position,
    position_of_gap,
    register_value,
)

COMM_TIMEOUT_S = 1.0  # fault 0x09 after this long without a request
BLOCK_REGISTERS = 8  # bytes 0-15 of each map


@dataclass
class EmulatorConfig:
    """The emulated gripper and what it holds."""

    model: GripperModel = MODEL_2F85
    object_width_m: float | None = 0.04  # None: nothing between the fingers
    object_stiffness_n_m: float = 10000.0
    current_per_newton_ma: float = 10.0  # squeeze current
    motion_current_ma: float = 50.0  # while the fingers move
    activation_s: float = 1.0
    start_position: float = 0.0

    def __post_init__(self) -> None:
        if self.object_width_m is not None and not self.object_width_m > 0:
            raise ValueError("object_width_m must be > 0 (or None)")
        if not (self.object_stiffness_n_m > 0 and self.activation_s >= 0):
            raise ValueError("object_stiffness_n_m must be > 0 and activation_s >= 0")


class GripperPhysics:
    """The 2F gripper behind the registers (module docstring), stepped on time ``t`` (s)."""

    def __init__(self, config: EmulatorConfig | None = None, t: float = 0.0) -> None:
        self.config = config or EmulatorConfig()
        self.request = Request()
        self.position = float(self.config.start_position)  # counts, 0 open .. 255 closed
        self.activated = False
        self.state = 0  # gSTA
        self.object = 0  # gOBJ
        self.fault = 0
        self.moving = False
        self.releasing = False
        self._activation_end = math.inf
        self._t = t
        self._last_comm = t

    # --- the registers ----------------------------------------------------------------------
    def write(self, t: float, request: Request) -> None:
        """Handle the robot writing the output registers at time ``t``."""
        self.advance(t)
        self.touch(t)
        if not request.activate:  # reset: clears the faults, stops everything
            self.activated = False
            self.state = 0
            self.fault = 0
            self.releasing = False
            self._activation_end = math.inf
        elif not self.activated:  # rising edge of rACT: activation
            self.activated = True
            self.state = 1
            self.fault = 0
            self._activation_end = t + self.config.activation_s
        if request.activate and request.auto_release and not self.releasing:
            self.releasing = True
            self.fault = 0x0B
        self.request = request
        if request.go_to and self.fault < MAJOR_FAULT:  # the priority faults
            if self.state == 1:
                self.fault = 0x05
            elif not self.activated:
                self.fault = 0x07
            elif self.fault in (0x05, 0x07):
                self.fault = 0

    def status(self, t: float) -> Status:
        """Return the input registers at time ``t``."""
        self.advance(t)
        if t - self._last_comm > COMM_TIMEOUT_S and self.activated and self.fault == 0:
            self.fault = 0x09
        going = self.request.go_to and self.activated
        return Status(
            activated=self.activated,
            going=going,
            state=self.state,
            object=self.object if going else 0,
            fault=self.fault,
            position_echo=self.request.position,
            position=min(255, max(0, round(self.position))),
            current=min(255, max(0, round(self.current_ma() / 10.0))),
        )

    def touch(self, t: float) -> None:
        """Note that a request of any kind arrived (it resets the 1 s communication timer)."""
        self._last_comm = t
        if self.fault == 0x09:
            self.fault = 0

    def inject_fault(self, code: int, t: float) -> None:
        """Raise gripper fault ``code`` (a major one stops the fingers until a reset)."""
        self.advance(t)
        self.fault = int(code)

    # --- physics ----------------------------------------------------------------------------
    def gap_m(self) -> float:
        """Finger opening, m."""
        return gap_of_position(self.position, self.config.model.stroke_m)

    def squeeze_n(self) -> float:
        """Force on the object, N (0 without contact)."""
        w = self.config.object_width_m
        if w is None:
            return 0.0
        return self.config.object_stiffness_n_m * max(0.0, w - self.gap_m())

    def current_ma(self) -> float:
        """Motor current, mA: motion plus squeeze."""
        motion = self.config.motion_current_ma if self.moving else 0.0
        return motion + self.config.current_per_newton_ma * self.squeeze_n()

    def advance(self, t: float) -> None:
        """Move the fingers up to time ``t``."""
        dt = max(0.0, t - self._t)
        if dt == 0.0:
            return
        self._t = t
        model = self.config.model
        counts_per_m = 255.0 / model.stroke_m
        self.moving = False
        if self.state == 1:  # activation: the fingers open at full speed
            self._move_toward(0.0, model.speed_m_s[1] * counts_per_m * dt, 0)
            if t >= self._activation_end:
                self.state = ACTIVATION_COMPLETED
                self._activation_end = math.inf
        elif self.releasing and self.fault == 0x0B:
            goal = 0.0 if self.request.release_opening else 255.0
            self._move_toward(goal, model.speed_m_s[0] * counts_per_m * dt, 0)
            if self.position == goal:
                self.fault = 0x0F
        elif (
            self.activated
            and self.state == ACTIVATION_COMPLETED
            and self.request.go_to
            and self.fault < MAJOR_FAULT
        ):
            speed = register_value(self.request.speed, model.speed_m_s) * counts_per_m
            self._move_toward(float(self.request.position), speed * dt, self.request.force)

    def _stall_position(self, force_register: int) -> float:
        """Where the squeeze reaches the FORCE register's force (inf without an object)."""
        w = self.config.object_width_m
        if w is None:
            return math.inf
        force = register_value(force_register, self.config.model.force_n)
        gap = w - force / self.config.object_stiffness_n_m
        return position_of_gap(gap, self.config.model.stroke_m)

    def _move_toward(self, goal: float, step: float, force_register: int) -> None:
        stall = self._stall_position(force_register)
        limit = min(goal, stall) if goal > self.position or self.position > stall else goal
        if self.position < limit:
            self.position = min(limit, self.position + step)
        elif self.position > limit:
            self.position = max(limit, self.position - step)
        self.moving = self.position != limit
        if self.position == limit and limit == stall and goal > stall:
            self.object = 2  # stopped by a contact while closing
        elif self.position == goal:
            self.object = 3
        else:
            self.object = 0


# --------------------------------------------------------------------------- the serial side
@dataclass
class _Pair:
    """One pseudo-terminal pair: the master we copy through, the slave's path."""

    master: int
    slave: int  # held open so the master never reads EIO while nobody else has it
    path: str

    @classmethod
    def open(cls) -> _Pair:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        return cls(master, slave, os.ttyname(slave))

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


@dataclass
class _Line:
    """One direction of the cable: when it is free again (pacing at the baud rate)."""

    free_at: float = 0.0


class RobotiqEmulator:
    """:class:`GripperPhysics` as a Modbus RTU slave behind a pseudo-terminal (module doc).

    Parameters
    ----------
    config : EmulatorConfig, optional
        The gripper and its object.
    slave_id : int
        Modbus slave address (the gripper's default is 9).
    link : path, optional
        A symlink made to point at the port, kept across :meth:`unplug` / :meth:`replug`.
    baud_rate : int
        Pacing of the copied bytes; 0 copies them at once.
    clock : callable
        Seconds for the physics (monotonic).
    """

    def __init__(
        self,
        config: EmulatorConfig | None = None,
        slave_id: int = DEFAULT_SLAVE_ID,
        link: str | os.PathLike | None = None,
        baud_rate: int = DEFAULT_BAUD_RATE,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.physics = GripperPhysics(config, clock())
        self.slave_id = int(slave_id)
        self.link = Path(link) if link is not None else None
        self.baud_rate = int(baud_rate)
        self._clock = clock
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._server = None
        self._inner: _Pair | None = None  # pymodbus' side
        self._outer: _Pair | None = None  # the port offered to the driver
        self._cut = False
        self._mangle: list[str] = []
        self._lines = {"request": _Line(), "reply": _Line()}
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.writes: list[tuple[float, Request]] = []
        self._noise = random.Random(0)
        self.requests = 0
        self.replies_mangled = 0

    # --- control from any thread ------------------------------------------------------------
    @property
    def port(self) -> str:
        """The path to give the driver (the link, or the pty's slave path)."""
        if self.link is not None:
            return str(self.link)
        if self._outer is None:
            raise RuntimeError("the emulator is not started")
        return self._outer.path

    def start(self, timeout_s: float = 5.0) -> str:
        """Start serving in a background thread; the port's path."""
        if self.link is not None and self.link.exists() and not self.link.is_symlink():
            raise FileExistsError(f"{self.link} exists and is not a symlink: not replacing it")
        self._inner = _Pair.open()
        self._plug()
        self._thread = threading.Thread(target=self._run, name="robotiq_emulator", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s) or self._error is not None:
            self.stop()
            raise RuntimeError(f"the emulator did not start: {self._error!r}")
        return self.port

    def stop(self) -> None:
        """Stop serving and close both pty pairs (and remove the link)."""
        loop = self._loop
        if loop is not None and self._thread is not None and self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._shutdown(), loop).result(5.0)
            loop.call_soon_threadsafe(loop.stop)
            self._thread.join(5.0)
        self._thread = None
        for pair in (self._outer, self._inner):
            if pair is not None:
                pair.close()
        self._outer = self._inner = None
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                if self.link.is_symlink():
                    self.link.unlink()

    def __enter__(self) -> RobotiqEmulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def unplug(self) -> None:
        """Pull the USB adapter out: the port's pty closes (the link dangles)."""
        self._call(self._unplug)

    def replug(self) -> str:
        """Plug an adapter back in: a new pty behind the link; its path."""
        self._call(self._plug_in_loop)
        return self.port

    def cut(self, cut: bool = True) -> None:
        """Cut (or mend) the RS-485 cable: requests get no reply while it is cut."""
        self._cut = bool(cut)

    def mangle_replies(self, how: str, count: int = 1) -> None:
        """Spoil the next ``count`` replies: ``crc``, ``noise`` or ``drop``.

        ``crc``: last byte flipped, ``noise``: random bytes of the same length, ``drop``: no reply.
        """
        if how not in ("crc", "noise", "drop"):
            raise ValueError(f"how must be crc, noise or drop, not {how!r}")
        with self._lock:
            self._mangle += [how] * int(count)

    def inject_fault(self, code: int) -> None:
        """Raise a gripper fault (see :meth:`GripperPhysics.inject_fault`)."""
        with self._lock:
            self.physics.inject_fault(code, self._clock())

    def snapshot(self) -> Status:
        """Return the input registers now."""
        with self._lock:
            return self.physics.status(self._clock())

    def gap_m(self) -> float:
        """Return the fingers' opening now, m."""
        with self._lock:
            self.physics.advance(self._clock())
            return self.physics.gap_m()

    def written(self) -> list[tuple[float, Request]]:
        """Every request written so far: ``(time, Request)``."""
        with self._lock:
            return list(self.writes)

    # --- the event loop ---------------------------------------------------------------------
    def _call(self, fn: Callable[[], object]) -> None:
        if self._loop is None:
            raise RuntimeError("the emulator is not started")
        done = threading.Event()

        def run() -> None:
            try:
                fn()
            finally:
                done.set()

        self._loop.call_soon_threadsafe(run)
        done.wait(5.0)

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported by start()
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            loop.close()

    async def _serve(self) -> None:
        from pymodbus import FramerType
        from pymodbus.server import ModbusSerialServer
        from pymodbus.simulator import DataType, SimData, SimDevice

        device = SimDevice(
            self.slave_id,
            simdata=[
                SimData(
                    OUTPUT_ADDRESS, count=BLOCK_REGISTERS, values=0, datatype=DataType.REGISTERS
                ),
                SimData(
                    INPUT_ADDRESS,
                    count=BLOCK_REGISTERS,
                    values=0,
                    datatype=DataType.REGISTERS,
                    readonly=True,
                ),
            ],
            action=self._action,
        )
        self._server = ModbusSerialServer(
            device,
            framer=FramerType.RTU,
            port=self._inner.path,
            baudrate=self.baud_rate or DEFAULT_BAUD_RATE,
            trace_packet=self._trace,
        )
        await self._server.serve_forever(background=True)
        loop = asyncio.get_running_loop()
        loop.add_reader(self._inner.master, self._copy, "reply")
        self._watch_outer()

    async def _shutdown(self) -> None:
        loop = asyncio.get_running_loop()
        for pair in (self._inner, self._outer):
            if pair is not None:
                with contextlib.suppress(ValueError, OSError):
                    loop.remove_reader(pair.master)
        if self._server is not None:
            await self._server.shutdown()

    def _watch_outer(self) -> None:
        if self._outer is not None and self._loop is not None:
            self._loop.add_reader(self._outer.master, self._copy, "request")

    def _plug(self) -> None:
        self._outer = _Pair.open()
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".new")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self._outer.path)
            os.replace(tmp, self.link)

    def _plug_in_loop(self) -> None:
        if self._outer is not None:
            return
        self._plug()
        self._watch_outer()

    def _unplug(self) -> None:
        if self._outer is None:
            return
        with contextlib.suppress(ValueError, OSError):
            self._loop.remove_reader(self._outer.master)
        self._outer.close()
        self._outer = None

    def _copy(self, direction: str) -> None:
        """Bytes arrived on one side: deliver them to the other after their wire time."""
        source = self._outer if direction == "request" else self._inner
        if source is None:
            return
        try:
            data = os.read(source.master, 4096)
        except BlockingIOError:
            return
        except OSError:
            return
        if not data or (direction == "request" and self._cut):
            return
        line = self._lines[direction]
        now = self._loop.time()
        wire_s = len(data) * 10.0 / self.baud_rate if self.baud_rate else 0.0
        line.free_at = max(now, line.free_at) + wire_s
        self._loop.call_at(line.free_at, self._deliver, direction, data)

    def _deliver(self, direction: str, data: bytes) -> None:
        target = self._inner if direction == "request" else self._outer
        if target is None or (direction == "reply" and self._cut):
            return
        with contextlib.suppress(OSError):
            os.write(target.master, data)

    # --- pymodbus hooks (in the loop) -------------------------------------------------------
    def _trace(self, sending: bool, data: bytes) -> bytes:
        """Spoil outgoing replies as :meth:`mangle_replies` asked; skip requests for another slave.

        A request for another slave gets no reply (on RS-485 another device would answer, or none).
        """
        if not sending or not data:
            return data
        if data[0] != self.slave_id:
            return b""
        with self._lock:
            how = self._mangle.pop(0) if self._mangle else None
        if how is None:
            return data
        self.replies_mangled += 1
        if how == "drop":
            return b""
        if how == "noise":
            return bytes(self._noise.getrandbits(8) for _ in data)
        return data[:-1] + bytes([data[-1] ^ 0xFF])

    async def _action(
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> None:
        """Every access: step the physics, take the written request, refresh the status."""
        now = self._clock()
        out = OUTPUT_ADDRESS - start_address
        status_at = INPUT_ADDRESS - start_address
        with self._lock:
            self.requests += 1
            self.physics.touch(now)
            if set_values:
                written = list(registers[out : out + REGISTER_COUNT])
                for i, value in enumerate(set_values):
                    k = address - OUTPUT_ADDRESS + i
                    if 0 <= k < REGISTER_COUNT:
                        written[k] = int(value)
                request = Request.from_registers(written)
                self.physics.write(now, request)
                self.writes.append((now, request))
            registers[status_at : status_at + REGISTER_COUNT] = self.physics.status(now).registers()
        return None


# --------------------------------------------------------------------------- command line
def main(argv: list[str] | None = None) -> int:
    """Serve an emulated gripper until Ctrl-C; print the port's path."""
    parser = argparse.ArgumentParser(
        prog="python -m gripper_sim.robotiq_emulator", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--link", help="make this symlink point at the port")
    parser.add_argument("--slave-id", type=int, default=DEFAULT_SLAVE_ID)
    parser.add_argument(
        "--baud-rate",
        type=int,
        default=DEFAULT_BAUD_RATE,
        help="pace the bytes at this rate (0: no pacing)",
    )
    parser.add_argument(
        "--object-width",
        type=float,
        default=0.04,
        help="width of the object between the fingers, m (0: none)",
    )
    parser.add_argument("--stiffness", type=float, default=10000.0, help="object stiffness, N/m")
    parser.add_argument("--activation-s", type=float, default=1.0)
    args = parser.parse_args(argv)
    config = EmulatorConfig(
        object_width_m=args.object_width or None,
        object_stiffness_n_m=args.stiffness,
        activation_s=args.activation_s,
    )
    emulator = RobotiqEmulator(
        config, slave_id=args.slave_id, link=args.link, baud_rate=args.baud_rate
    )
    port = emulator.start()
    print(port, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
