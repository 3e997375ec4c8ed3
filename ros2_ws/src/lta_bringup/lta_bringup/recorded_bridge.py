"""The bridge of a recorded lockstep run: it never offers a tick far ahead of the recorder.

``lta_sim.bridge_node.BridgeNode`` with one more lockstep condition (``wait_for_recorder``): the
bridge steps from tick t only once the recorder has written a /clock no more than
``RECORDER_LAG_TICKS`` ticks before t (the recorder echoes each /clock it writes on
``lta_core.topics.RECORDER_PROGRESS``). At ``--speed 0`` the run then goes as fast as the
recorder as well as the controllers; at any speed a stalled recorder stalls the run instead of
losing its messages. Tick 0 is published before the recorder can have matched the bridge; it is
not answered until the recorder has it, so the bridge's heartbeat re-offers it. Real time never
waits (a robot does not wait for its logger). Why here and not in the bridge: docs/reliability.md,
"Recordings lose nothing".
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock

from lta_core import topics
from lta_core.ros import conversions
from lta_sim.bridge_node import BridgeNode
from lta_core.ros.node_runtime import qos_for, run_node

# How far the bridge may run ahead of what the recorder has written. Every LTA publisher keeps
# its last 10 messages for a subscriber that has not acknowledged them (node_runtime.reliable_qos),
# so a lag well below 10 ticks loses nothing; a lag above 0 lets the recorder's answer come while
# the controllers work on the next tick.
RECORDER_LAG_TICKS = 2


def recorder_keeps_up(recorded_ns: int | None, tick_ns: int, control_dt_ns: int,
                      lag_ticks: int = RECORDER_LAG_TICKS) -> bool:
    """May the bridge step from tick ``tick_ns``, the recorder having written ``recorded_ns``
    (None: nothing yet)? Within half a tick: the bridge's stamps are MuJoCo's summed time."""
    return recorded_ns is not None and recorded_ns >= tick_ns - lag_ticks * control_dt_ns - control_dt_ns // 2


class RecordedBridgeNode(BridgeNode):
    """``BridgeNode`` whose ``may_step`` (the core's extra lockstep condition) is the recorder's."""

    def __init__(self, **node_options) -> None:
        super().__init__(**node_options)
        self.wait_for_recorder = (bool(self.declare_parameter("wait_for_recorder", False).value)
                                  and self.core.heartbeat)  # lockstep only: real time never waits
        self.recorded_ns: int | None = None  # the newest /clock the recorder has written
        if self.wait_for_recorder:
            self.create_subscription(Clock, topics.RECORDER_PROGRESS, self.on_progress,
                                     qos_for(topics.RECORDER_PROGRESS))

    def on_progress(self, msg: Clock) -> None:
        # The latest, not the largest: after /lta/sim/reset the recorder's clock goes back with ours.
        self.recorded_ns = conversions.nanoseconds(msg.clock)
        self.emit(self.core.retry())

    def may_step(self) -> bool:
        """Asked before every lockstep step (a command or the stand pose); while False the
        command stays pending until ``on_progress`` or the speed timer steps."""
        return not self.wait_for_recorder or recorder_keeps_up(
            self.recorded_ns, conversions.nanoseconds(conversions.stamp(self.sim_time)),
            int(round(self.core.dt * 1e9)))


def main(args: list[str] | None = None) -> int:
    return run_node(RecordedBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
