"""How every LTA node process starts, reports ready and stops.

The orchestrator (``lta_bringup.run``) waits for ``READY_LINE`` on a node's stdout before it
starts the clock of the run, and ends the run at ``FINISHED_LINE``; lta_core.ros holds them
because every node shares them.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import time
from typing import Callable

READY_LINE = "[lta] node ready"
# A node prints it once the run's work is done (the command script at its end, with its
# ``end_run`` parameter); the orchestrator then stops the run as it does at --duration.
FINISHED_LINE = "[lta] run finished"
# Set by the orchestrator to its PID: its node processes die with it (``die_with_parent``).
PARENT_PID_ENV = "LTA_ORCHESTRATOR_PID"
PR_SET_PDEATHSIG = 1  # linux/prctl.h

# Keep DDS discovery on this machine unless the user chose otherwise: the stack is one robot's
# processes, and multicast beyond loopback is neither needed nor welcome on shared networks.
DISCOVERY_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def display_problem() -> str | None:
    """Why no interactive window can open here, or None when a display exists."""
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    return ("no display (DISPLAY and WAYLAND_DISPLAY are unset), so the MuJoCo viewer cannot open; "
            "run without --viewer and watch the recording (Foxglove) or render it offline")


def reliable_qos(depth: int = 10):
    """The QoS of LTA's control topics: reliable (a lost tick would stall lockstep), volatile."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def latched_qos(depth: int):
    """Reliable and transient-local: a subscriber that joins late still gets the last ``depth``."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_for(topic: str):
    """The QoS of one of LTA's topics (lta_core.topics): latched where it says so, else reliable."""
    from lta_core.topics import LATCHED_DEPTH

    return latched_qos(LATCHED_DEPTH[topic]) if topic in LATCHED_DEPTH else reliable_qos()


class NodeConfigError(ValueError):
    """A node's parameters are invalid: the process prints one line and exits with code 2."""


def apply_discovery_defaults() -> None:
    for key, value in DISCOVERY_ENV.items():
        os.environ.setdefault(key, value)


EXECUTORS = ("events", "single")


def make_executor():
    """rclpy's executor named by LTA_EXECUTOR: "events" (EventsExecutor, the default: the faster
    here, see docs/design.md) or "single" (SingleThreadedExecutor)."""
    name = os.environ.get("LTA_EXECUTOR", "events")
    if name == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if name != "single":
        raise NodeConfigError(f"LTA_EXECUTOR={name!r}; valid: {', '.join(EXECUTORS)}")
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def die_with_parent() -> bool:
    """Under the orchestrator, have the kernel send SIGTERM when it dies, even by SIGKILL
    (Linux's parent-death signal); False when it is gone already, before the request.

    Elsewhere, or run by hand (no PARENT_PID_ENV), this does nothing and returns True.
    """
    parent = os.environ.get(PARENT_PID_ENV)
    if parent is None or not sys.platform.startswith("linux"):
        return True
    import ctypes

    if ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    # A parent that died before the request sends nothing: this process now has another one.
    return os.getppid() == int(parent)


class StopRequest:
    """Set by SIGINT and SIGTERM. A plain attribute, not a ``threading.Event``: ``Event.set`` takes
    a lock, and a second signal that lands while the first handler holds it deadlocks the process.
    That happens: a killed orchestrator's nodes get SIGTERM once for each of its threads that they
    pass to as it dies (the parent-death signal)."""

    def __init__(self) -> None:
        self.requested = False

    def request(self, signum=None, frame=None) -> None:
        self.requested = True


def run_node(make_node: Callable[[], object], args: list[str] | None = None) -> int:
    """One node in this process: ``run_nodes([make_node], args)``."""
    return run_nodes([make_node], args)


def run_nodes(factories: list[Callable[[], object]], args: list[str] | None = None) -> int:
    """rclpy.init, build the nodes, announce readiness, spin them on one executor until SIGINT / SIGTERM.

    The signals only set a flag (the orchestrator's death sends SIGTERM, ``die_with_parent``):
    the nodes then keep spinning for the longest ``drain_seconds`` among them (the recorder uses
    this to write what is already queued), and each node's ``close()`` runs before rclpy shuts
    down, while the node can still publish and log.
    """
    apply_discovery_defaults()
    import rclpy
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop.request)
    # The orchestrator starts its nodes with SIGINT blocked: one that came during the imports
    # is delivered now, to the handler, and stops the node cleanly once it is built.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if not die_with_parent():
        stop.request()
    nodes = []
    try:
        try:
            executor = make_executor()
            for make in factories:
                nodes.append(make())
        # A parameter of the wrong type (``-p speed:=fast``) is rclpy's to detect, the user's to fix.
        except (NodeConfigError, InvalidParameterTypeException, InvalidParameterValueException) as error:
            print(f"error: {' '.join(str(error).split())}", file=sys.stderr, flush=True)
            return 2
        # Everything built so far lives as long as the process: keep it out of the collector's
        # sweeps, whose full passes over torch's and rclpy's objects stall a tick for tens of ms.
        gc.collect()
        gc.freeze()
        print(READY_LINE, flush=True)
        for node in nodes:
            executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        drain_until = time.monotonic() + max(getattr(node, "drain_seconds", 0.0) for node in nodes)
        while time.monotonic() < drain_until and rclpy.ok():
            executor.spin_once(timeout_sec=0.01)
    finally:
        for node in reversed(nodes):
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
