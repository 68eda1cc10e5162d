"""``foxglove_bridge``: the graph's topics and grasp services live in Foxglove.

A Foxglove WebSocket server (the ``foxglove-sdk`` package, subprotocol ``foxglove.sdk.v1``)
on ``host:port``, ``127.0.0.1:8765`` by default, that

* advertises every topic of the ROS graph that has a publisher as a channel with the
  topic's ROS 2 message definition (``ros2msg`` schema, the definition the MCAP bags carry)
  and ``cdr`` message encoding; the graph's topic list is polled every
  ``discovery_period_s``, so topics that appear later are advertised when they appear;
* subscribes to a topic only while a client is subscribed to its channel, and forwards each
  message's CDR bytes as they arrived, never deserialised. The raw subscriptions live on a
  reader node that no executor spins; a ``flush_rate_hz`` periodic task (on the process's
  grid, :func:`grasp_common.runtime.every`) takes what they hold and hands the bytes to the
  SDK in one batch: no executor wake-up per message, and no Python work per message beyond
  the hand-over;
* composed with the graph's nodes (one process, ``grasp_graph --composed --foxglove``),
  takes the topics whose publishers are all in-process hops of this process
  (:class:`grasp_common.hops.StampedPublisher`) through a tap (:func:`grasp_common.hops.add_tap`)
  instead of a DDS reader: each publisher hands the bridge the CDR bytes it has packed,
  which wait with their publication time for the next flush; no DDS reception (nor DDS
  publication for the bridge) happens for them. A topic that also has a publisher outside
  the process is read over DDS. The flush and the topic poll run in the wake-up of the
  nodes' 1 kHz step, after it;
* offers the ``std_srvs/Trigger`` services ``services`` (``grasp/start``, ``grasp/release``)
  through Foxglove's services capability. A call runs on one of the SDK's worker threads,
  is sent to the ROS service with ``call_async`` and answered with the ROS response (CDR);
  the executor never waits for it.

Log times are the reception times on the graph's clock: while the graph publishes
``/clock`` (a lockstep simulator, ``grasp_bag play --clock``) the time of the newest
``/clock`` sample that had arrived when the message did (what a node on ``use_sim_time``
reads, see :class:`GraphTime`), else the system clock; a recorder on the graph's clock
logs the same times, so one layout serves the live graph and its bags. The server
broadcasts that time too (Foxglove's time capability), at most every 20 ms. The bridge
needs no ``use_sim_time``, so no ``/clock`` callback runs in it at the simulator's rate. A client
subscribing to a transient-local topic (``grasp/state``) gets the publisher's latched
history, as a new ROS subscriber would.

The layout :func:`layout_path` (plots like the thesis figures, the grasp state, the
diagnostics, grasp and release buttons) opens in the Foxglove app for the live bridge and
for a recorded bag alike.
"""

from __future__ import annotations

import os
import struct
import sys
import threading
import time
from bisect import bisect_right
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import foxglove
from foxglove import Channel, Context, MessageSchema, Schema, Service, ServiceSchema
from foxglove.websocket import Capability
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from grasp_bag.record import _find_msgdef, _message_class
from grasp_common import contract, hops
from grasp_common.params import ParameterError, ParamSpec, declare
from grasp_common.runtime import Health, every, node_main

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
SUBPROTOCOL = "foxglove.sdk.v1"
TRIGGER_TYPE = "std_srvs/srv/Trigger"
LAYOUT = "grasp.json"
CLOCK_TOPIC = "/clock"
CLOCK_TIMEOUT_S = 2.0  # without a /clock sample this long, log times are system times
# The server time goes out at most this often (system time), not at every flush: a client's
# playback clock needs no more, and each broadcast is a frame to every client.
TIME_BROADCAST_PERIOD_NS = 20_000_000
TOKIO_WORKERS_ENV = "TOKIO_WORKER_THREADS"  # read by the SDK's runtime when the server starts
#: /clock samples kept between two flushes: seconds of a starved bridge at 1 kHz, so no
#: sample that dates a message is lost.
CLOCK_DEPTH = 10000
#: CDR encapsulation kinds a request may start with (CDR and PL_CDR, big and little endian).
_CDR_KINDS = {(0, 0), (0, 1), (0, 2), (0, 3)}


def layout_path() -> Path:
    """Load the Foxglove layout of the graph (``layouts/grasp.json`` of this package)."""
    return Path(str(resources.files("grasp_bringup") / "layouts" / LAYOUT))


def is_hidden(name: str) -> bool:
    """Whether a ROS name is hidden (a token starts with ``_``)."""
    return any(part.startswith("_") for part in name.split("/"))


def message_definition(msgtype: str, typestore: Any) -> str:
    """Return the ``ros2msg`` definition of ``msgtype``, as the bag writer stores it.

    Types the typestore does not know are registered from ``share/<pkg>/msg/*.msg`` first
    (as the recorder does). Raises KeyError when no definition is found.
    """
    if msgtype not in typestore.fielddefs and not _find_msgdef(msgtype, typestore):
        raise KeyError(f"no message definition found for {msgtype}")
    msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
    return msgdef


def service_definitions(srv_type: str = TRIGGER_TYPE) -> tuple[str, str]:
    """Return the request and response parts of ``share/<pkg>/srv/<Name>.srv``.

    Looked up under each ``AMENT_PREFIX_PATH`` entry and the interpreter's prefix; raises
    KeyError when the file is not found.
    """
    pkg, kind, name = srv_type.split("/")
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in [*prefixes, sys.prefix]:
        path = Path(prefix) / "share" / pkg / kind / f"{name}.srv"
        if path.is_file():
            lines = path.read_text(encoding="utf-8").splitlines()
            cut = next((i for i, line in enumerate(lines) if line.strip() == "---"), None)
            if cut is None:
                raise KeyError(f"{path} has no '---' between request and response")
            return "\n".join(lines[:cut]).strip(), "\n".join(lines[cut + 1 :]).strip()
    raise KeyError(f"no service definition found for {srv_type}")


def subscription_qos(publishers: list[Any], depth: int) -> tuple[bool, QoSProfile]:
    """``(latched, profile)`` of a reader that matches every publisher of a topic.

    Best effort and volatile (the least load on the publishers), except for a topic whose
    publishers all offer reliable transient-local data (latched state): the reader asks for
    that too, so it receives their history.
    """
    latched = bool(publishers) and all(
        p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        and p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        for p in publishers
    )
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if latched else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
    return latched, profile


def clock_sample_ns(data: bytes) -> int | None:
    """Return the time of a serialised ``rosgraph_msgs/Clock`` (CDR), ns; None if malformed."""
    if len(data) < 12 or data[0] != 0:
        return None
    sec, nanosec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class GraphTime:
    """The graph's simulated time at a given arrival time, from the ``/clock`` samples.

    A node on ``use_sim_time`` reads the newest ``/clock`` value it has received; so does
    :meth:`at` for a message, from the samples' and the message's arrival times (system
    clock, ns): the time of the last sample that arrived before the message.
    """

    def __init__(self) -> None:
        self._arrivals: list[int] = []
        self._times: list[int] = []
        self._batch = 0

    def update(self, samples: list[tuple[int, int]]) -> None:
        """Add the samples of one flush (``(arrival ns, time ns)``, in arrival order).

        The previous flush's samples are kept in front of them (at least the newest one):
        they still date the messages that arrived before this flush's first sample.
        """
        keep = max(1, self._batch)
        self._arrivals = self._arrivals[-keep:] + [a for a, _ in samples]
        self._times = self._times[-keep:] + [t for _, t in samples]
        self._batch = len(samples)

    def at(self, arrival_ns: int) -> int:
        """Return the graph's time when something arrived at ``arrival_ns`` (0 before a sample)."""
        i = bisect_right(self._arrivals, arrival_ns) - 1
        if i >= 0:
            return self._times[i]
        return self._times[0] if self._times else 0

    @property
    def latest(self) -> int:
        """The newest sample's time, ns (0 before any)."""
        return self._times[-1] if self._times else 0

    @property
    def last_arrival(self) -> int:
        """When the newest sample arrived, ns on the system clock (0 before any)."""
        return self._arrivals[-1] if self._arrivals else 0

    def __bool__(self) -> bool:
        return bool(self._times)


def valid_cdr_request(payload: bytes) -> bool:
    """Whether ``payload`` starts with a CDR encapsulation header (4 bytes)."""
    return len(payload) >= 4 and (payload[0], payload[1]) in _CDR_KINDS


class _Topic:
    """One advertised topic: its channel and, while a client subscribes, its raw reader."""

    __slots__ = (
        "channel",
        "forwarded",
        "latched",
        "msg_class",
        "name",
        "pending",
        "publishers",
        "subscription",
        "tap",
        "type",
    )

    def __init__(self, name: str, msgtype: str, msg_class: type, channel: Channel) -> None:
        self.name = name
        self.type = msgtype
        self.msg_class = msg_class
        self.channel = channel
        self.subscription: Any = None
        self.tap: Any = None  # the in-process tap instead of a reader (composed)
        # Tapped (bytes, arrival ns) until the next flush, which takes the list.
        self.pending: list[tuple[bytes, int]] = []
        self.latched = False
        self.publishers = 0  # publishers when the reader or tap was made (or last checked)
        self.forwarded = 0

    @property
    def read(self) -> bool:
        """Whether the topic is read (a DDS reader or an in-process tap)."""
        return self.subscription is not None or self.tap is not None


class _ClientSubscriptions:
    """Which clients subscribe to which channel; written by the SDK's threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._clients: dict[int, set[int]] = {}
        self._joined: set[int] = set()  # channels that gained a client since the last read
        self.changed = False

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._clients.setdefault(channel.id, set()).add(client.id)
            self._joined.add(channel.id)
            self.changed = True

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._clients.get(channel.id, set()).discard(client.id)
            self.changed = True

    def read(self) -> tuple[set[int], set[int]]:
        """``(channels with a client, channels that gained one since the last read)``."""
        with self._lock:
            self.changed = False
            joined, self._joined = self._joined, set()
            return {c for c, ids in self._clients.items() if ids}, joined

    def clients(self) -> int:
        with self._lock:
            return len(set().union(*self._clients.values())) if self._clients else 0


class FoxgloveBridgeNode(Node):
    """A Foxglove WebSocket server for the graph's topics and its Trigger services."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec(
            "host",
            DEFAULT_HOST,
            "address the WebSocket server listens on (0.0.0.0: every interface)",
            read_only=True,
        ),
        ParamSpec(
            "port",
            DEFAULT_PORT,
            "TCP port of the WebSocket server (0: any free port)",
            0,
            65535,
            read_only=True,
        ),
        ParamSpec(
            "services",
            [contract.GRASP_START, contract.GRASP_RELEASE],
            "std_srvs/Trigger services offered to the clients",
            read_only=True,
        ),
        ParamSpec(
            "exclude_topics",
            ["/parameter_events"],
            "topics never advertised (hidden topics never are)",
            read_only=True,
        ),
        ParamSpec(
            "flush_rate_hz",
            500.0,
            "rate at which received messages are handed to the server (smaller "
            "batches more often: at 50 Hz a client on every channel raised the "
            "controller's window p99 median to 1.7-2.7 ms)",
            1.0,
            1000.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "discovery_period_s",
            1.0,
            "period of the poll for new topics",
            0.05,
            60.0,
            unit="s",
            read_only=True,
        ),
        ParamSpec(
            "depth",
            200,
            "history depth of each reader (messages kept between two flushes)",
            1,
            100000,
            read_only=True,
        ),
        ParamSpec(
            "service_timeout_s",
            5.0,
            "a forwarded service call fails after this long",
            0.1,
            600.0,
            unit="s",
            read_only=True,
        ),
        ParamSpec(
            "nice",
            0,
            "niceness added to the whole process at start-up (in a process "
            "of its own: when the CPU is short the graph's nodes run first and the "
            "viewer lags; leave 0 when composed with the nodes)",
            0,
            19,
            read_only=True,
        ),
        ParamSpec(
            "server_nice",
            10,
            "niceness added to the WebSocket server's threads (the "
            "SDK's) on top of the process's: composed with the nodes, sending to the "
            "viewer waits when the CPU is short, the nodes do not",
            0,
            19,
            read_only=True,
        ),
    ]

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        self.params = declare(self, self.PARAMS)
        for key in ("services", "exclude_topics"):
            value = self.params[key]
            if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
                raise ParameterError(f"parameter '{key}' must be a list of names, got {value!r}")
        if not self.params["host"]:
            raise ParameterError("parameter 'host' must name an address")
        if self.params["nice"]:
            os.nice(self.params["nice"])
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._excluded = {self.resolve_topic_name(n) for n in self.params["exclude_topics"]}
        self._advertised: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._active: list[_Topic] = []
        self._failed: set[str] = set()
        self.service_calls = 0
        self.service_failures = 0
        self._closed = False
        # Raw readers on a node that no executor spins: the flush takes their messages.
        self._reader = Node(
            f"{self.get_name()}_reader",
            namespace=self.get_namespace(),
            context=self.context,
            cli_args=[],
            use_global_arguments=False,
            enable_rosout=False,
            start_parameter_services=False,
        )
        self._clock_reader: Any = None
        self._graph_time = GraphTime()
        self._time_sent_ns = 0  # when the server time was last broadcast (system time)
        self._clients_of = _ClientSubscriptions()
        # The SDK's sender on one tokio worker thread (unless the user chose a number): each
        # message handed over costs 2.2 us instead of 4.6-5.0 us, and the sender 4.3-4.5 %
        # of a core instead of 6.3-7.0 % at 9.5k messages/s (measured; the service handlers
        # do not run on it: a handler blocked for 0.5 s left no gap in the data).
        os.environ.setdefault(TOKIO_WORKERS_ENV, "1")
        self._fox_context = Context()
        self._ros_services: dict[str, Any] = {}
        services = self._trigger_services()
        threads_before = _thread_ids()
        try:
            self.server = foxglove.start_server(
                name=self.get_fully_qualified_name(),
                host=self.params["host"],
                port=self.params["port"],
                capabilities=[Capability.Services, Capability.Time],
                server_listener=self._clients_of,
                supported_encodings=["cdr"],
                services=services,
                context=self._fox_context,
            )
        except Exception as exc:  # address in use, bad host: a start-up error, said plainly
            self._reader.destroy_node()
            self.destroy_node()  # composed, the other nodes run on without it
            raise ParameterError(
                f"parameters 'host'/'port': cannot listen on "
                f"{self.params['host']}:{self.params['port']}: {exc}"
            ) from None
        self.server_threads = _renice(_thread_ids() - threads_before, self.params["server_nice"])
        self._discover()
        # On the process's grid of periodic tasks (grasp_common.runtime.every): composed
        # with the nodes, the topic poll and the flush run in the wake-up of their 1 kHz
        # step, after it, never between a mouse sample and its command.
        every(self, self.params["discovery_period_s"], self._discover)
        every(self, 1.0 / self.params["flush_rate_hz"], self._flush)
        self.health = Health(self, self._report, rate_hz=1.0, hardware_id="foxglove_bridge")
        self.get_logger().info(
            f"Foxglove WebSocket server on {self.url} ({SUBPROTOCOL}); services "
            f"{', '.join(s.name for s in services) or 'none'}; layout {layout_path()}"
        )

    @property
    def url(self) -> str:
        """The address clients connect to, ``ws://host:port``."""
        return f"ws://{self.params['host']}:{self.server.port}"

    # ------------------------------------------------------------------ topics
    def _discover(self) -> None:
        """Advertise the topics that gained a publisher; re-match readers to new publishers."""
        if self._closed:
            return
        try:
            graph = self.get_topic_names_and_types()
        except Exception:  # the context is shutting down
            return
        for name, types in graph:
            if (
                name in self._advertised
                or name in self._failed
                or not types
                or is_hidden(name)
                or name in self._excluded
                or self.count_publishers(name) == 0
            ):
                continue
            self._advertise(name, types[0])
        if self._clock_reader is None and self.count_publishers(CLOCK_TOPIC) > 0:
            self._clock_reader = self._reader.create_subscription(
                Clock,
                CLOCK_TOPIC,
                _never_called,
                QoSProfile(depth=CLOCK_DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT),
                raw=True,
            )
        for topic in self._active:
            # Only a topic whose publishers changed in number is looked at again (the
            # publishers' QoS is a query of ~30 us per topic; their count ~4 us).
            if self.count_publishers(topic.name) == topic.publishers:
                continue
            if topic.tap is not None:
                if not self._all_in_process(topic.name):  # a publisher elsewhere: DDS
                    self._subscribe(topic)
                else:
                    topic.publishers = self.count_publishers(topic.name)
                continue
            publishers = self.get_publishers_info_by_topic(topic.name)
            latched, _ = subscription_qos(publishers, 1)
            if latched != topic.latched:  # a new publisher the reader could not match
                self._subscribe(topic)
            else:
                topic.publishers = len(publishers)

    def _advertise(self, name: str, msgtype: str) -> None:
        try:
            msg_class = _message_class(msgtype)
            msgdef = message_definition(msgtype, self._typestore)
        except (ImportError, AttributeError, ValueError, KeyError) as exc:
            self.get_logger().warning(f"not advertising {name} ({msgtype}): {exc}")
            self._failed.add(name)
            return
        channel = Channel(
            name,
            message_encoding="cdr",
            context=self._fox_context,
            schema=Schema(name=msgtype, encoding="ros2msg", data=msgdef.encode()),
        )
        topic = _Topic(name, msgtype, msg_class, channel)
        self._advertised[name] = topic
        self._by_channel[channel.id()] = topic

    def _all_in_process(self, name: str) -> bool:
        """Whether every publisher of ``name`` is an in-process hop of this process."""
        local = hops.local_publishers(self, name)
        return local > 0 and self.count_publishers(name) <= local

    def _subscribe(self, topic: _Topic) -> None:
        """(Re)start reading ``topic``: a tap or a raw reader.

        A tap when all its publishers are in-process hops, else a raw reader with QoS matching its
        publishers.
        """
        self._unsubscribe(topic)
        if self._all_in_process(topic.name):
            topic.latched = False  # hop topics are volatile
            topic.publishers = self.count_publishers(topic.name)
            topic.tap = self._make_tap(topic)
            hops.add_tap(self, topic.name, topic.tap)
            return
        publishers = self.get_publishers_info_by_topic(topic.name)
        topic.publishers = len(publishers)
        topic.latched, profile = subscription_qos(publishers, self.params["depth"])
        topic.subscription = self._reader.create_subscription(
            topic.msg_class, topic.name, _never_called, profile, raw=True
        )

    def _unsubscribe(self, topic: _Topic) -> None:
        if topic.subscription is not None:
            self._reader.destroy_subscription(topic.subscription)
            topic.subscription = None
        if topic.tap is not None:
            hops.remove_tap(self, topic.name, topic.tap)
            topic.tap = None

    @staticmethod
    def _make_tap(topic: _Topic) -> hops.Tap:
        """Make the in-process reader of ``topic``, which keeps the publisher's CDR bytes.

        The bytes are kept with the time of publication (their reception) for the next flush, which
        hands them to the SDK in one batch (an SDK call per message as it is published cost 11 us
        each, with a wake-up of the SDK's sender each time; in batches of 160, 2 us: measured).
        """
        now = time.time_ns

        def tap(data: bytes) -> None:
            topic.pending.append((data, now()))  # until the next flush (same thread)

        return tap

    def _apply_subscriptions(self) -> None:
        wanted, joined = self._clients_of.read()
        for channel_id, topic in self._by_channel.items():
            if channel_id in wanted:
                # A new client of a latched topic gets the history: a fresh reader asks for it.
                if topic.subscription is None or (topic.latched and channel_id in joined):
                    self._subscribe(topic)
            else:
                self._unsubscribe(topic)
        self._active = [t for t in self._advertised.values() if t.read]

    # ------------------------------------------------------------------ forwarding
    def _read_clock(self) -> bool:
        """Add the ``/clock`` samples that arrived since the last flush.

        Returns whether the graph runs on ``/clock``: a sample arrived within
        ``CLOCK_TIMEOUT_S`` (after that, as when the simulator is gone, the system clock).
        """
        if self._clock_reader is None:
            return False
        handle = self._clock_reader.handle
        samples = []
        with handle:
            while (got := handle.take_message(Clock, True)) is not None:
                sim_ns = clock_sample_ns(got[0])
                if sim_ns is not None:
                    samples.append((got[1]["received_timestamp"], sim_ns))
        self._graph_time.update(samples)
        age_ns = time.time_ns() - self._graph_time.last_arrival
        return bool(self._graph_time) and age_ns < CLOCK_TIMEOUT_S * 1e9

    def _flush(self) -> None:
        """Hand every message the readers and taps hold to the server, with its reception time.

        In the executor, on the process's grid of periodic tasks: composed with the nodes,
        in the wake-up of their 1 kHz step, after it. Tapped topics' messages wait in their
        pending lists until then.
        """
        if self._closed:
            return
        if self._clients_of.changed:
            self._apply_subscriptions()
        if self._clock_reader is None:
            self._broadcast_time(None)
            for topic in self._active:
                if topic.subscription is None:
                    batch, topic.pending = topic.pending, []
                    log = topic.channel.base.log
                    for data, arrival in batch:
                        log(data, arrival)
                    topic.forwarded += len(batch)
                    continue
                handle = topic.subscription.handle
                take = handle.take_message
                log = topic.channel.base.log
                msg_class = topic.msg_class
                count = 0
                with handle:
                    while (got := take(msg_class, True)) is not None:
                        log(got[0], got[1]["received_timestamp"])
                        count += 1
                topic.forwarded += count
            return
        # On /clock: take the messages first, then the clock samples, so every sample that
        # arrived before a message is there to date it (however long this flush was delayed).
        taken = []
        for topic in self._active:
            if topic.subscription is None:
                batch, topic.pending = topic.pending, []
                taken.append((topic, batch))
                continue
            handle = topic.subscription.handle
            take = handle.take_message
            msg_class = topic.msg_class
            with handle:
                messages = []
                while (got := take(msg_class, True)) is not None:
                    messages.append((got[0], got[1]["received_timestamp"]))
            taken.append((topic, messages))
        simulated = self._read_clock()
        self._broadcast_time(self._graph_time.latest if simulated else None)
        at = self._graph_time.at if simulated else int
        for topic, messages in taken:
            log = topic.channel.base.log
            for data, arrival in messages:
                log(data, at(arrival))
            topic.forwarded += len(messages)

    def _broadcast_time(self, graph_ns: int | None) -> None:
        """Broadcast the graph's time (``None``: the system time) if its period is over."""
        now = time.time_ns()
        if now - self._time_sent_ns >= TIME_BROADCAST_PERIOD_NS:
            self._time_sent_ns = now
            self.server.broadcast_time(now if graph_ns is None else graph_ns)

    # ------------------------------------------------------------------ services
    def _trigger_services(self) -> list[Service]:
        names = self.params["services"]
        if not names:
            return []
        try:
            request_def, response_def = service_definitions(TRIGGER_TYPE)
        except KeyError as exc:
            self.get_logger().warning(f"offering no services: {exc}")
            return []
        schema = ServiceSchema(
            TRIGGER_TYPE,
            request=MessageSchema(
                encoding="cdr",
                schema=Schema(
                    name=f"{TRIGGER_TYPE}_Request", encoding="ros2msg", data=request_def.encode()
                ),
            ),
            response=MessageSchema(
                encoding="cdr",
                schema=Schema(
                    name=f"{TRIGGER_TYPE}_Response", encoding="ros2msg", data=response_def.encode()
                ),
            ),
        )
        services = []
        for name in names:
            resolved = self.resolve_service_name(name)
            client = self.create_client(Trigger, resolved)
            self._ros_services[resolved] = client
            services.append(Service(resolved, schema=schema, handler=self._call_handler(client)))
        return services

    def _call_handler(self, client: Any):
        timeout = self.params["service_timeout_s"]

        def handle(request: Any) -> bytes:
            # On an SDK worker thread: waiting here never blocks the executor.
            self.service_calls += 1
            try:
                if request.encoding != "cdr" or not valid_cdr_request(request.payload):
                    raise ValueError(
                        f"{request.service_name}: expected a CDR-encoded std_srvs/Trigger request"
                    )
                if not client.service_is_ready():
                    raise RuntimeError(f"{request.service_name}: the ROS service is not available")
                done = threading.Event()
                future = client.call_async(Trigger.Request())
                future.add_done_callback(lambda _f: done.set())
                if not done.wait(timeout):
                    future.cancel()
                    raise TimeoutError(f"{request.service_name}: no answer within {timeout:g} s")
                response = future.result()
                if response is None:
                    raise RuntimeError(f"{request.service_name}: the call failed")
            except Exception:
                self.service_failures += 1
                raise
            self.get_logger().info(
                f"{request.service_name} (client {request.client_id}): "
                f"success={response.success}, {response.message!r}"
            )
            return serialize_message(response)

        return handle

    # ------------------------------------------------------------------ status
    def _report(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {
            "url": self.url,
            "advertised": len(self._advertised),
            "forwarding": len(self._active),
            "in_process": sum(t.tap is not None for t in self._active),
            "subscribing_clients": self._clients_of.clients(),
            "forwarded": sum(t.forwarded for t in self._advertised.values()),
            "service_calls": self.service_calls,
            "service_failures": self.service_failures,
        }
        values.update({f"forwarded {t.name}": t.forwarded for t in self._active})
        return 0, f"{len(self._active)} of {len(self._advertised)} topics forwarded", values

    def close(self) -> None:
        """Stop the server and drop the readers (called before ``destroy_node``)."""
        if self._closed:
            return
        self._closed = True
        for topic in self._advertised.values():
            self._unsubscribe(topic)
        self.server.stop()
        for topic in self._advertised.values():
            topic.channel.close()
        self._reader.destroy_node()


def _thread_ids() -> set[int]:
    """Return the ids of this process's threads (empty where /proc is not there)."""
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:
        return set()


def _renice(threads: set[int], nice: int) -> int:
    """Add ``nice`` to the niceness of each thread; return how many were reniced.

    Threads they start inherit it.
    """
    done = 0
    for tid in threads:
        try:
            current = os.getpriority(os.PRIO_PROCESS, tid)
            os.setpriority(os.PRIO_PROCESS, tid, min(19, current + nice))
            done += 1
        except OSError:  # the thread is gone, or lowering is refused: leave it
            pass
    return done if nice else 0


def _never_called(_msg: Any) -> None:  # pragma: no cover - the reader node is never spun
    pass


main = node_main(FoxgloveBridgeNode)
