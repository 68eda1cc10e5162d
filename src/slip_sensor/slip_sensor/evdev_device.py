"""The two laser mice as Linux evdev devices: selection, exclusive grab, reading, reconnect.

A thin seam over python-evdev (imported lazily: without it the rest of the package works,
and choosing this source raises :class:`EvdevUnavailableError` saying what to install). The
decoding lives in :mod:`slip_sensor.evdev_decoder`.

Device selectors (stable across reboots and re-plugging; see ``--list-devices``):

* ``uniq:SERIAL``  the device's unique id (USB serial or Bluetooth address; best choice),
* ``phys:TOPOLOGY`` the physical path, e.g. ``phys:usb-0000:00:14.0-2/input0``,
* ``name:NAME``    the device name (ambiguous when both mice are the same model),
* ``/dev/input/by-id/...`` or ``/dev/input/by-path/...`` (symlinks) or ``/dev/input/eventN``.

Each opened mouse is grabbed (``EVIOCGRAB``), so its motion does not move the desktop
cursor. An unplugged mouse or a read error closes that device, turns :meth:`status` to
ERROR and stops its samples (the stream goes stale); the device is looked for again every
``retry_s`` seconds and resumes from its last position when it returns.

Command line::

    python -m slip_sensor.evdev_device --list-devices
    python -m slip_sensor.evdev_device --watch uniq:4a3b2c1d uniq:5e6f7a8b
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import os
import select
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from grasp_common.threads import PollThread
from slip_sensor.evdev_decoder import (
    REL_X,
    REL_Y,
    AxisMapping,
    LinkMonitor,
    PairDecoder,
    PositionSample,
    RawEvent,
)

EVDEV_PIN = "evdev==2.0.0"
_SELECTOR_KINDS = ("uniq", "phys", "name")
_LINK_DIRS = ("/dev/input/by-id", "/dev/input/by-path")


class EvdevUnavailableError(RuntimeError):
    """python-evdev is not installed (or cannot be loaded)."""


class SelectorError(ValueError):
    """A device selector that is malformed, matches nothing usable or is ambiguous."""


def require_evdev():
    """Import ``evdev``, or raise :class:`EvdevUnavailableError` with the install command."""
    try:
        import evdev
    except ImportError as exc:
        raise EvdevUnavailableError(
            f"the evdev mouse source needs python-evdev: install evdev "
            f"(pip install {EVDEV_PIN}) ({exc})"
        ) from None
    return evdev


@dataclass(frozen=True)
class DeviceInfo:
    """What identifies one input device."""

    path: str
    name: str
    phys: str
    uniq: str
    vendor: int = 0
    product: int = 0
    rel_axes: tuple[str, ...] = ()
    links: tuple[str, ...] = field(default_factory=tuple)
    error: str = ""

    @property
    def is_mouse(self) -> bool:
        """True when the device reports both REL_X and REL_Y."""
        return {"REL_X", "REL_Y"} <= set(self.rel_axes)

    def describe(self) -> str:
        """One line for ``--list-devices``."""
        if self.error:
            return f"{self.path}: cannot open ({self.error})"
        axes = ",".join(self.rel_axes) or "no relative axes"
        links = "".join(f"\n    {link}" for link in self.links)
        return (
            f"{self.path}: name:{self.name!s} phys:{self.phys or '-'} "
            f"uniq:{self.uniq or '-'} id {self.vendor:04x}:{self.product:04x} "
            f"[{axes}]{' MOUSE' if self.is_mouse else ''}{links}"
        )


def parse_selector(selector: str) -> tuple[str, str]:
    """``(kind, value)`` of a selector: kind is ``path``, ``uniq``, ``phys`` or ``name``."""
    text = selector.strip()
    if not text:
        raise SelectorError(
            "a mouse selector is empty; use uniq:, phys:, name: or a "
            "/dev/input path (see --list-devices)"
        )
    if text.startswith("/"):
        return "path", text
    kind, sep, value = text.partition(":")
    if sep and kind in _SELECTOR_KINDS and value:
        return kind, value
    raise SelectorError(
        f"mouse selector {selector!r} must be uniq:ID, phys:PATH, name:NAME or a /dev/input path"
    )


def _links_by_target(dirs: Sequence[str] = _LINK_DIRS) -> dict[str, list[str]]:
    links: dict[str, list[str]] = {}
    for d in dirs:
        for link in sorted(glob.glob(os.path.join(d, "*"))):
            links.setdefault(os.path.realpath(link), []).append(link)
    return links


def _rel_axes(device) -> tuple[str, ...]:
    from evdev import ecodes

    codes = device.capabilities().get(ecodes.EV_REL, [])
    return tuple(name for code, name in ((REL_X, "REL_X"), (REL_Y, "REL_Y")) if code in codes)


def list_devices(input_dir: str = "/dev/input") -> list[DeviceInfo]:
    """Every ``event*`` device under ``input_dir`` with its identifiers and REL axes."""
    evdev = require_evdev()
    links = _links_by_target()
    infos = []
    for path in sorted(glob.glob(os.path.join(input_dir, "event*")), key=lambda p: (len(p), p)):
        try:
            dev = evdev.InputDevice(path, readonly=True)
        except OSError as exc:
            infos.append(DeviceInfo(path, "", "", "", error=exc.strerror or str(exc)))
            continue
        try:
            infos.append(
                DeviceInfo(
                    path,
                    dev.name,
                    dev.phys or "",
                    dev.uniq or "",
                    dev.info.vendor,
                    dev.info.product,
                    _rel_axes(dev),
                    tuple(links.get(os.path.realpath(path), ())),
                )
            )
        finally:
            dev.close()
    return infos


def match_device(selector: str, infos: Sequence[DeviceInfo]) -> DeviceInfo:
    """Return the one mouse among ``infos`` that ``selector`` names.

    Raises
    ------
    SelectorError
        Nothing matches, only devices without REL_X/REL_Y match, or several mice match.
    """
    kind, value = parse_selector(selector)
    if kind == "path":
        target = os.path.realpath(value)
        found = [i for i in infos if os.path.realpath(i.path) == target]
    else:
        found = [i for i in infos if not i.error and getattr(i, kind) == value]
    if not found:
        raise SelectorError(f"no input device matches {selector!r}")
    mice = [i for i in found if i.is_mouse]
    if not mice:
        what = found[0].error or f"it has {', '.join(found[0].rel_axes) or 'no REL axes'}"
        raise SelectorError(
            f"{selector!r} is {found[0].path}, not a mouse with REL_X and REL_Y ({what})"
        )
    if len(mice) > 1:
        paths = ", ".join(i.path for i in mice)
        raise SelectorError(
            f"{selector!r} matches {len(mice)} mice ({paths}); use uniq: or "
            f"phys: (see --list-devices)"
        )
    return mice[0]


class EvdevMouse:
    """One opened (and by default grabbed) evdev mouse."""

    def __init__(self, path: str, grab: bool = True) -> None:
        evdev = require_evdev()
        self.path = path
        self._dev = evdev.InputDevice(path)
        if grab:
            try:
                self._dev.grab()
            except OSError as exc:
                self._dev.close()
                raise OSError(
                    exc.errno,
                    f"cannot grab {path} exclusively (another program holds it: {exc.strerror})",
                ) from None

    def fileno(self) -> int:
        """File descriptor to wait on with ``select``."""
        return self._dev.fd

    def read_events(self) -> list[RawEvent]:
        """All events available now as ``(sec, usec, type, code, value)``; OSError on loss."""
        try:
            return [(e.sec, e.usec, e.type, e.code, e.value) for e in self._dev.read()]
        except BlockingIOError:
            return []

    def close(self) -> None:
        """Release the grab and close; never raises (the device may be gone)."""
        with contextlib.suppress(OSError):
            self._dev.ungrab()
        with contextlib.suppress(OSError):
            self._dev.close()


def _reason(exc: BaseException) -> str:
    if isinstance(exc, PermissionError):
        return (
            f"permission denied ({exc.filename or exc}); add the user to the 'input' "
            f"group or install a udev rule"
        )
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc)


class EvdevMousePair:
    """The finger's two mice: find, grab, read, decode, report; reconnect on loss.

    Parameters
    ----------
    selectors : (str, str)
        Selectors of mouse 1 and mouse 2 (mouse 2 is on the side of the object's COM).
    mappings : (AxisMapping, AxisMapping)
        Axis, sign and DPI of each mouse.
    on_sample : callable(PositionSample) or None
        Called once per frame with motion, from the thread that calls :meth:`poll`
        (the background thread after :meth:`start`).
    grab : bool
        Grab the devices exclusively (EVIOCGRAB) so the cursor does not move.
    retry_s : float
        Seconds between looks for a missing device.
    input_dir : str
        Directory of the ``event*`` nodes.

    Raises
    ------
    EvdevUnavailableError
        python-evdev is missing.
    SelectorError
        A selector is malformed or both name the same thing.
    """

    def __init__(
        self,
        selectors: Sequence[str],
        mappings: Sequence[AxisMapping] = (AxisMapping(), AxisMapping()),
        on_sample: Callable[[PositionSample], None] | None = None,
        grab: bool = True,
        retry_s: float = 1.0,
        input_dir: str = "/dev/input",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        require_evdev()
        if len(selectors) != 2 or len(mappings) != 2:
            raise SelectorError("two selectors and two mappings are needed (mouse 1, mouse 2)")
        parsed = [parse_selector(s) for s in selectors]
        if parsed[0] == parsed[1]:
            raise SelectorError(f"mouse 1 and mouse 2 have the same selector {selectors[0]!r}")
        self.selectors = tuple(s.strip() for s in selectors)
        self.decoder = PairDecoder(*mappings)
        self.on_sample = on_sample
        self.grab = grab
        self.input_dir = input_dir
        self.links = tuple(
            LinkMonitor(f"mouse {i + 1} ({s})", retry_s) for i, s in enumerate(self.selectors)
        )
        self._devices: list[EvdevMouse | None] = [None, None]
        self._clock = clock
        self._reader = PollThread(self.poll, "evdev_mice")
        self.samples = [0, 0]

    # --- running ---------------------------------------------------------------------------
    def poll(self, timeout_s: float = 0.1) -> int:
        """Open missing devices when due, wait up to ``timeout_s`` for events, decode them.

        Returns the number of samples delivered to ``on_sample``.
        """
        now = self._clock()
        for i, link in enumerate(self.links):
            if link.due(now):
                self._open(i, now)
        ready = [d for d in self._devices if d is not None]
        if not ready:
            self._reader.stopping.wait(timeout_s)
            return 0
        try:
            readable, _, _ = select.select(ready, [], [], timeout_s)
        except (OSError, ValueError):  # a descriptor closed under us: find out which
            readable = ready
        delivered = 0
        for dev in readable:
            i = self._devices.index(dev)
            try:
                events = dev.read_events()
            except OSError as exc:
                self._lose(i, exc)
                continue
            for event in events:
                sample = self.decoder.feed(i + 1, event)
                if sample is not None:
                    self.samples[i] += 1
                    delivered += 1
                    if self.on_sample is not None:
                        self.on_sample(sample)
        return delivered

    def start(self) -> None:
        """Read in a daemon thread until :meth:`close`."""
        self._reader.start()

    def close(self) -> None:
        """Stop the thread, release and close both devices."""
        self._reader.stop()
        for i, dev in enumerate(self._devices):
            if dev is not None:
                dev.close()
                self._devices[i] = None

    def _open(self, i: int, now: float) -> None:
        link = self.links[i]
        try:
            info = match_device(self.selectors[i], list_devices(self.input_dir))
            other = self._devices[1 - i]
            if other is not None and os.path.realpath(other.path) == os.path.realpath(info.path):
                raise SelectorError(
                    f"{self.selectors[i]!r} is {info.path}, the device of mouse {2 - i} already"
                )
            self._devices[i] = EvdevMouse(info.path, self.grab)
        except (SelectorError, OSError) as exc:
            link.attempt_failed(now, _reason(exc))
            return
        self.decoder.decoders[i].resync()
        link.connected()

    def _lose(self, i: int, exc: BaseException) -> None:
        dev = self._devices[i]
        if dev is not None:
            dev.close()
        self._devices[i] = None
        self.links[i].lost(self._clock(), _reason(exc))

    # --- health ------------------------------------------------------------------------------
    def status(self) -> tuple[int, str]:
        """``(level, message)``: ERROR while a mouse is missing, WARN after SYN_DROPPED."""
        states = [link.status() for link in self.links]
        errors = [msg for level, msg in states if level >= 2]
        if errors:
            return 2, "; ".join(errors)
        drops = sum(d.drops for d in self.decoder.decoders)
        if drops:
            return 1, f"both mice connected; {drops} kernel buffer overruns (SYN_DROPPED)"
        return 0, "both mice connected"

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        out: dict = {}
        for i, (link, dec) in enumerate(zip(self.links, self.decoder.decoders, strict=True)):
            dev = self._devices[i]
            k = f"mouse{i + 1}"
            out[f"{k}_selector"] = self.selectors[i]
            out[f"{k}_device"] = dev.path if dev is not None else ""
            out[f"{k}_state"] = link.state
            out[f"{k}_frames"] = dec.frames
            out[f"{k}_counts_y"] = dec.counts_y
            out[f"{k}_syn_dropped"] = dec.drops
            out[f"{k}_reconnects"] = max(0, link.connects - 1)
        return out


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m slip_sensor.evdev_device",
        description="List input devices, or watch two mice as the slip sensor reads them.",
    )
    parser.add_argument(
        "--list-devices",
        action="store_true",
        help="print every input device with its selectors and REL axes",
    )
    parser.add_argument(
        "--watch",
        nargs=2,
        metavar=("MOUSE1", "MOUSE2"),
        help="print positions (mm) of two mice given by selectors",
    )
    parser.add_argument("--dpi", type=float, default=4000.0, help="resolution (default 4000)")
    parser.add_argument("--no-grab", action="store_true", help="do not grab the mice")
    parser.add_argument("--input-dir", default="/dev/input", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    try:
        if args.list_devices or not args.watch:
            infos = list_devices(args.input_dir)
            for info in infos:
                print(info.describe())
            if not infos:
                print(f"no input devices under {args.input_dir}")
            return 0
        mapping = AxisMapping(dpi=args.dpi)
        pair = EvdevMousePair(
            args.watch,
            (mapping, mapping),
            on_sample=lambda s: print(
                f"{s.t:.6f} mouse{s.sensor} y={s.y_m * 1e3:+.4f} mm x={s.x_m * 1e3:+.4f} mm",
                flush=True,
            ),
            grab=not args.no_grab,
            input_dir=args.input_dir,
        )
        last = None
        try:
            while True:
                pair.poll(0.2)
                status = pair.status()
                if status != last:
                    print(
                        f"[{['OK', 'WARN', 'ERROR'][min(status[0], 2)]}] {status[1]}",
                        file=sys.stderr,
                        flush=True,
                    )
                    last = status
        except KeyboardInterrupt:
            return 0
        finally:
            pair.close()
    except (EvdevUnavailableError, SelectorError, ValueError) as exc:
        print(f"evdev_device: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(_main())
