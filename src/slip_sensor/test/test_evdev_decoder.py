"""Decoding of recorded evdev event sequences, and the uinput end-to-end test."""

from __future__ import annotations

import os
import time

import pytest

from slip_sensor.evdev_decoder import (
    EV_KEY,
    EV_REL,
    EV_SYN,
    REL_X,
    REL_Y,
    SYN_DROPPED,
    SYN_REPORT,
    AxisMapping,
    LinkMonitor,
    MouseDecoder,
    PairDecoder,
)
from slip_sensor.evdev_device import DeviceInfo, SelectorError, match_device, parse_selector
from slip_sensor.mouse_model import METERS_PER_COUNT

BTN_LEFT = 0x110


def frame(sec, usec, dx=None, dy=None):
    """One kernel frame: REL events and the closing SYN_REPORT, all at (sec, usec)."""
    events = []
    if dx is not None:
        events.append((sec, usec, EV_REL, REL_X, dx))
    if dy is not None:
        events.append((sec, usec, EV_REL, REL_Y, dy))
    events.append((sec, usec, EV_SYN, SYN_REPORT, 0))
    return events


def test_counts_to_metres_at_4000_dpi():
    dec = MouseDecoder(1, AxisMapping(dpi=4000))
    samples = dec.feed_many(frame(10, 0, dy=3) + frame(10, 1000, dy=-1) + frame(10, 2000, dy=5))
    assert [s.counts_y for s in samples] == [3, 2, 7]
    # thesis: 4000 DPI = 6.35e-3 mm per count
    assert samples[-1].y_m == pytest.approx(7 * 6.35e-6, rel=1e-12)
    assert pytest.approx(6.35e-6) == METERS_PER_COUNT
    assert [(s.sec, s.usec) for s in samples] == [(10, 0), (10, 1000), (10, 2000)]
    assert samples[1].t == pytest.approx(10.001)
    assert samples[1].nanosec == 1_000_000


def test_dpi_scales_count_size():
    dec = MouseDecoder(1, AxisMapping(dpi=1000))
    (s,) = dec.feed_many(frame(0, 0, dy=10))
    assert s.y_m == pytest.approx(10 * 0.0254 / 1000)


def test_axis_and_sign_mapping():
    events = frame(1, 0, dx=4, dy=-2) + frame(1, 1000, dx=1, dy=7)
    along_x = MouseDecoder(1, AxisMapping(axis="x", sign=-1)).feed_many(events)
    assert [s.counts_y for s in along_x] == [-4, -5]
    assert [s.counts_x for s in along_x] == [-2, 5]
    along_y = MouseDecoder(2, AxisMapping(axis="y", sign=1, cross_sign=-1)).feed_many(events)
    assert [s.counts_y for s in along_y] == [-2, 5]
    assert [s.counts_x for s in along_y] == [-4, -5]
    assert {s.sensor for s in along_y} == {2}


def test_events_of_one_frame_are_summed_and_stamped_at_syn_report():
    events = [
        (5, 10, EV_REL, REL_Y, 2),
        (5, 10, EV_REL, REL_Y, 3),
        (5, 10, EV_KEY, BTN_LEFT, 1),
        (5, 20, EV_SYN, SYN_REPORT, 0),
    ]
    (s,) = MouseDecoder(1).feed_many(events)
    assert s.counts_y == 5
    assert (s.sec, s.usec) == (5, 20)


def test_frames_without_motion_give_no_sample():
    dec = MouseDecoder(1)
    events = [
        (1, 0, EV_KEY, BTN_LEFT, 1),
        (1, 0, EV_SYN, SYN_REPORT, 0),
        (1, 5, EV_SYN, SYN_REPORT, 0),
    ]
    assert dec.feed_many(events) == []
    # cross-axis motion alone is a frame: y unchanged, x moves
    (s,) = dec.feed_many(frame(2, 0, dx=3))
    assert (s.counts_y, s.counts_x) == (0, 3)


def test_syn_dropped_discards_until_next_report():
    dec = MouseDecoder(1)
    events = [
        *frame(1, 0, dy=10),
        (1, 1000, EV_REL, REL_Y, 4),  # partial frame, lost by the drop
        (1, 1500, EV_SYN, SYN_DROPPED, 0),
        (1, 1600, EV_REL, REL_Y, 100),  # discarded up to the SYN_REPORT
        (1, 1700, EV_SYN, SYN_REPORT, 0),
        *frame(1, 2000, dy=1),
    ]
    samples = dec.feed_many(events)
    assert [s.counts_y for s in samples] == [10, 11]
    assert [(s.sec, s.usec) for s in samples] == [(1, 0), (1, 2000)]
    assert dec.drops == 1
    assert dec.discarded_events == 2
    assert not dec.in_drop


def test_interleaved_devices_keep_separate_positions():
    pair = PairDecoder(AxisMapping(sign=1), AxisMapping(axis="x", sign=-1))
    tagged = []
    a = frame(1, 0, dy=2)
    b = frame(1, 200, dx=5)
    # events of the two mice arrive interleaved, each frame complete per device
    tagged += [(1, a[0]), (2, b[0]), (1, a[1]), (2, b[1])]
    tagged += [(2, e) for e in frame(1, 1200, dx=1)] + [(1, e) for e in frame(1, 1000, dy=-1)]
    samples = pair.feed_many(tagged)
    assert [(s.sensor, s.counts_y) for s in samples] == [(1, 2), (2, -5), (2, -6), (1, 1)]
    assert pair.positions() == pytest.approx((1 * METERS_PER_COUNT, -6 * METERS_PER_COUNT))


def test_time_step_back_is_counted_and_still_published():
    dec = MouseDecoder(1)
    samples = dec.feed_many(frame(10, 0, dy=1) + frame(9, 999_000, dy=1))
    assert len(samples) == 2
    assert dec.time_steps_back == 1


def test_resync_keeps_position_but_drops_partial_frame():
    dec = MouseDecoder(1)
    dec.feed_many(frame(1, 0, dy=7))
    dec.feed((1, 100, EV_REL, REL_Y, 50))
    dec.resync()
    (s,) = dec.feed_many(frame(2, 0, dy=1))
    assert s.counts_y == 8


@pytest.mark.parametrize(
    "kwargs", [{"axis": "z"}, {"sign": 0}, {"cross_sign": 2}, {"dpi": 0.0}, {"dpi": float("inf")}]
)
def test_bad_mapping_is_rejected(kwargs):
    with pytest.raises(ValueError):
        AxisMapping(**kwargs)


def test_link_monitor_retry_schedule_and_status():
    link = LinkMonitor("mouse 1 (uniq:abc)", retry_s=2.0)
    assert link.due(0.0)
    assert link.status()[0] == 2 and "not found" in link.status()[1]
    link.attempt_failed(0.0, "no input device matches 'uniq:abc'")
    assert not link.due(1.9) and link.due(2.0)
    link.connected()
    assert link.status() == (0, "mouse 1 (uniq:abc) connected")
    assert not link.due(100.0)
    link.lost(10.0, "No such device")
    level, message = link.status()
    assert level == 2 and "lost: No such device" in message and "every 2 s" in message
    assert not link.due(11.0) and link.due(12.0)
    assert (link.connects, link.losses) == (1, 1)


MICE = [
    DeviceInfo(
        "/dev/input/event3",
        "Logitech MX Anywhere 2S",
        "usb-0000:00:14.0-1/input2:1",
        "aa11",
        0x46D,
        0x406A,
        ("REL_X", "REL_Y"),
    ),
    DeviceInfo(
        "/dev/input/event4",
        "Logitech MX Anywhere 2S",
        "usb-0000:00:14.0-1/input2:2",
        "bb22",
        0x46D,
        0x406A,
        ("REL_X", "REL_Y"),
    ),
    DeviceInfo(
        "/dev/input/event5",
        "Logitech USB Receiver",
        "usb-0000:00:14.0-1/input0",
        "",
        0x46D,
        0xC52B,
        (),
    ),
]


def test_selectors_match_one_mouse_or_explain():
    assert match_device("uniq:bb22", MICE).path == "/dev/input/event4"
    assert match_device("phys:usb-0000:00:14.0-1/input2:1", MICE).path == "/dev/input/event3"
    with pytest.raises(SelectorError, match="matches 2 mice"):
        match_device("name:Logitech MX Anywhere 2S", MICE)
    with pytest.raises(SelectorError, match="not a mouse"):
        match_device("name:Logitech USB Receiver", MICE)
    with pytest.raises(SelectorError, match="no input device"):
        match_device("uniq:cc33", MICE)
    assert parse_selector("/dev/input/by-id/usb-x-event-mouse") == (
        "path",
        "/dev/input/by-id/usb-x-event-mouse",
    )
    for bad in ("", "serial:1", "name:", "Logitech"):
        with pytest.raises(SelectorError):
            parse_selector(bad)


# --- end to end over /dev/uinput ----------------------------------------------------------
def _uinput_problem() -> str:
    try:
        import evdev  # noqa: F401
    except ImportError:
        return "python-evdev is not installed"
    if not os.path.exists("/dev/uinput"):
        return "/dev/uinput does not exist (no uinput module in this kernel/container)"
    if not os.access("/dev/uinput", os.W_OK):
        return "/dev/uinput is not writable"
    return ""


@pytest.mark.skipif(bool(_uinput_problem()), reason=_uinput_problem() or "uinput usable")
def test_two_virtual_mice_end_to_end():
    from evdev import UInput, ecodes

    from slip_sensor.evdev_device import EvdevMousePair

    caps = {ecodes.EV_REL: [ecodes.REL_X, ecodes.REL_Y], ecodes.EV_KEY: [ecodes.BTN_LEFT]}
    tag = f"{os.getpid()}"

    def make(i):
        return UInput(caps, name=f"slip-test-mouse{i}-{tag}", phys=f"slip-test/{tag}/{i}")

    mice = [make(1), make(2)]
    got = []
    pair = EvdevMousePair(
        [f"name:slip-test-mouse1-{tag}", f"name:slip-test-mouse2-{tag}"],
        (AxisMapping(), AxisMapping(sign=-1)),
        on_sample=got.append,
        retry_s=0.2,
    )

    def wait_for(cond, timeout=5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not cond():
            pair.poll(0.05)
        return cond()

    try:
        assert wait_for(lambda: pair.status()[0] == 0), pair.status()
        mice[0].write(ecodes.EV_REL, ecodes.REL_Y, 40)
        mice[0].syn()
        mice[1].write(ecodes.EV_REL, ecodes.REL_Y, 10)
        mice[1].syn()
        assert wait_for(lambda: len(got) >= 2)
        last = {s.sensor: s for s in got}
        assert last[1].y_m == pytest.approx(40 * METERS_PER_COUNT)
        assert last[2].y_m == pytest.approx(-10 * METERS_PER_COUNT)
        assert abs(last[1].t - time.time()) < 5.0  # kernel realtime stamps
        # unplug mouse 2: error status, no samples; plug it back: resumes from -10 counts
        mice[1].close()
        assert wait_for(lambda: pair.status()[0] == 2)
        assert "mouse 2" in pair.status()[1]
        mice[1] = make(2)
        assert wait_for(lambda: pair.status()[0] == 0)
        n = len(got)
        mice[1].write(ecodes.EV_REL, ecodes.REL_Y, 1)
        mice[1].syn()
        assert wait_for(lambda: len(got) > n)
        assert got[-1].counts_y == -11
        assert pair.describe()["mouse2_reconnects"] == 1
    finally:
        pair.close()
        for m in mice:
            m.close()
