"""The supervisor's word between composed nodes: its state and its service calls, in-process.

Between nodes composed in one process the 1 kHz hops are direct calls
(:mod:`grasp_common.hops`); this module does the same for the two messages of the
supervisor that change what the loop does, so that they take effect at a fixed step of
the loop, in real time as in lockstep, instead of whenever DDS delivers them:

* :class:`TextPublisher` publishes a ``std_msgs/String`` on DDS as usual, and first calls
  every :func:`text_subscription` of the same topic in this process (same rclpy context,
  same resolved name) with the text, in the publishing thread. The subscriber's DDS reader
  then skips the DDS copy of each text it already had in-process, and delivers every other
  publisher's message as usual (a remote writer's text that equals one still waiting for
  its copy is taken for that copy: the graph has one supervisor).
* :func:`local_service` creates a service and lets :func:`call_local` call its callback
  directly from another node of this process; ``call_local`` returns None when no such
  service lives in the process (the caller then calls it over DDS).

``grasp/state`` (supervisor -> controller) and the lift request (supervisor -> simulator)
use them: composed, a transition made at a slip sample changes the controller's mode from
the next sample on and a lift starts at the simulator's next step, whatever the machine's
load.
"""

from __future__ import annotations

import inspect
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from std_msgs.msg import String

from grasp_common.qos import create_publisher, create_subscription

PENDING_ECHOES = 1000
"""Texts a subscriber remembers while their DDS copies are on the way (the state writer's
history, :data:`grasp_common.qos.STATE_PUBLISHER`)."""


class _Ends:
    """The in-process ends of one rclpy context, by resolved name."""

    __slots__ = ("services", "texts")

    def __init__(self) -> None:
        self.texts: dict[str, list[weakref.ref[_TextReceiver]]] = {}
        self.services: dict[str, weakref.ref] = {}


# By context: a context that is gone takes its ends with it (a new one may reuse its id).
_ENDS: weakref.WeakKeyDictionary[Any, _Ends] = weakref.WeakKeyDictionary()


def _ends(node: Node) -> _Ends:
    ends = _ENDS.get(node.context)
    if ends is None:
        ends = _ENDS[node.context] = _Ends()
    return ends


class _TextReceiver:
    """One :func:`text_subscription`: in-process texts, and DDS copies of them skipped.

    The DDS copies of this process's texts come in the order they were sent (a reliable
    writer); one that matches a text still waiting for its copy is that copy, and the texts
    before it, whose copies the reader's history replaced, are forgotten with it.
    """

    __slots__ = ("__weakref__", "callback", "echoes", "skipped")

    def __init__(self, callback: Callable[[str], None]) -> None:
        self.callback = callback
        self.echoes: deque[str] = deque(maxlen=PENDING_ECHOES)
        self.skipped = 0

    def local(self, text: str) -> None:
        self.echoes.append(text)
        self.callback(text)

    def dds(self, msg: String) -> None:
        echoes, text = self.echoes, msg.data
        if text in echoes:
            while echoes.popleft() != text:
                pass
            self.skipped += 1
            return
        self.callback(text)


class TextPublisher:
    """A ``std_msgs/String`` publisher that also calls this process's subscribers directly."""

    def __init__(self, node: Node, topic: str, qos: Any) -> None:
        self.publisher = create_publisher(node, String, topic, qos)
        self._receivers = _ends(node).texts.setdefault(self.publisher.topic_name, [])

    def publish(self, text: str) -> None:
        """Hand ``text`` to the in-process subscribers, then publish it on DDS."""
        for ref in list(self._receivers):
            receiver = ref()
            if receiver is None:
                self._receivers.remove(ref)
            else:
                receiver.local(text)
        self.publisher.publish(String(data=text))


def text_subscription(
    node: Node, topic: str, qos: Any, callback: Callable[[str], None]
) -> _TextReceiver:
    """Subscribe ``callback(text)`` to a ``std_msgs/String`` topic, in-process and over DDS.

    ``qos`` as given (a deeper history would hand a reader that was stopped the states it
    missed, oldest first). The receiver lives as long as ``node``.
    """
    receiver = _TextReceiver(callback)
    sub = create_subscription(node, String, topic, receiver.dds, qos)
    node.__dict__.setdefault("_grasp_text_receivers", []).append(receiver)
    _ends(node).texts.setdefault(sub.topic_name, []).append(weakref.ref(receiver))
    return receiver


def local_service(node: Node, srv_type: type, name: str, callback, qos: Any):
    """Create a service whose ``callback(request, response)`` :func:`call_local` can call.

    ``callback`` is held weakly (a node that is gone serves nothing).
    """
    service = node.create_service(srv_type, name, callback, qos_profile=qos)
    resolved = node.resolve_service_name(name)
    _ends(node).services[resolved] = (
        weakref.WeakMethod(callback) if inspect.ismethod(callback) else weakref.ref(callback)
    )
    node.__dict__.setdefault("_grasp_local_services", []).append(resolved)
    return service


def call_local(node: Node, srv_type: type, name: str, request: Any) -> Any | None:
    """Call the in-process :func:`local_service` ``name`` directly; None if there is none."""
    ref = _ends(node).services.get(node.resolve_service_name(name))
    callback = None if ref is None else ref()
    if callback is None:
        return None
    return callback(request, srv_type.Response())


def close(node: Node) -> None:
    """Forget ``node``'s local services (call before destroying it)."""
    services = _ends(node).services
    for resolved in node.__dict__.pop("_grasp_local_services", []):
        services.pop(resolved, None)
