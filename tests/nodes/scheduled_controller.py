"""``grasp_controller`` whose mode switches follow a schedule of slip stamps (test plugin).

The replay regression (tests/test_replay_sources.py) needs the replayed controller to switch
mode on the very slip samples on which the recorded one did. A ``grasp/state`` sent from
another process lands wherever the two processes happen to be scheduled (a few samples off
on a loaded machine), so this subclass ignores ``grasp/state`` and applies each state of
its ``mode_schedule`` parameter (``"<recorded slip stamp ns> <state>"`` entries) just before
the first slip sample whose stamp, moved back by the mouse replay's ``stamp_offset_ns``
(read from its ``/diagnostics``), reaches that stamp. Everything else is the real node.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String

from adaptive_grasp.controller_node import GraspControllerNode
from grasp_common import contract
from grasp_common.qos import for_topic

MICE_REPLAY_ID = "mice/replay"


class ScheduledModeController(GraspControllerNode):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        entries = self.declare_parameter("mode_schedule", [""]).value
        self.schedule = sorted(
            (int(stamp), state) for stamp, state in (entry.split() for entry in entries if entry)
        )
        self.shift_ns: int | None = None
        self.applied: list[tuple[int, str]] = []
        self.create_subscription(
            DiagnosticArray,
            contract.DIAGNOSTICS.name,
            self._on_diag,
            for_topic(contract.DIAGNOSTICS),
        )

    def _on_state(self, msg: String) -> None:
        """``grasp/state`` from outside is ignored: the schedule sets the mode."""

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.hardware_id == MICE_REPLAY_ID:
                for kv in status.values:
                    if kv.key == "stamp_offset_ns":
                        self.shift_ns = int(kv.value)

    def _on_slip(self, t_ns: int, twist: tuple[float, ...]) -> None:
        while (
            self.schedule
            and self.shift_ns is not None
            and t_ns - self.shift_ns >= self.schedule[0][0]
        ):
            stamp, state = self.schedule.pop(0)
            GraspControllerNode._on_state(self, state)
            self.applied.append((stamp, state))
        super()._on_slip(t_ns, twist)
