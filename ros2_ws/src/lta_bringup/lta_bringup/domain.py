"""Is another LTA stack on this ROS domain? Asked once by ``lta_bringup.run`` before it starts.

Two stacks on one ROS_DOMAIN_ID hear each other: one bridge's /clock resets the other's nodes,
the two lockstep chains answer each other's ticks, and each recorder records both robots
(issue 16 item 5). A stack is recognised by its simulator or its recorder; other nodes (teleop,
Foxglove, a probe like this one) are welcome to join. Decisions: docs/reliability.md,
"Recordings lose nothing".
"""

from __future__ import annotations

import os
import time

# The nodes that make a stack: one clock (the bridge) and one recording per domain.
STACK_NODES = ("lta_bridge", "lta_recorder")
# DDS discovery on loopback lists the nodes already running after 0.3-0.6 s, or, when the first
# announcements are missed, at the next periodic one (Fast DDS: every 3 s; measured 1.8-2.7 s on
# this VM under load, and past 3 s twice running under the full test suite, session 12): a whole
# period and half another. The probe runs while the stack's processes import (~3 s), so it costs
# little of the start.
PROBE_S = 4.5


def stack_nodes(names_and_namespaces: list[tuple[str, str]]) -> list[str]:
    """The fully qualified names among the graph's nodes that belong to a running stack, sorted."""
    return sorted({f"{ns.rstrip('/')}/{name}" for name, ns in names_and_namespaces if name in STACK_NODES})


def domain_id() -> str:
    return os.environ.get("ROS_DOMAIN_ID", "0") or "0"


def other_stack(probe_s: float = PROBE_S) -> list[str]:
    """The stack nodes already on this domain (empty: none), listening for up to ``probe_s``."""
    from lta_core.ros.node_runtime import apply_discovery_defaults

    apply_discovery_defaults()  # the same discovery range as the stack's own nodes
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("lta_stack_probe", context=context, start_parameter_services=False)
        deadline = time.monotonic() + probe_s
        while not (found := stack_nodes(node.get_node_names_and_namespaces())) and time.monotonic() < deadline:
            time.sleep(0.05)
        node.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=context)
