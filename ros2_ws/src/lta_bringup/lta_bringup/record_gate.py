"""A recorded node process starts only once the recorder has matched its publishers.

Publishers are volatile: what a node sends before the recorder's subscription has matched its
publisher is lost to the recording (the first 0-7 s of a ``--speed 0`` run, issue 16 item 5).
``lta_bringup.node_group --recorded`` therefore builds its nodes, then waits here, before it
announces ready and spins, until the recorder has matched every publisher of those nodes on a
topic it records. Decisions: docs/reliability.md, "Recordings lose nothing".
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

from lta_bringup.recorder import NODE_NAME as RECORDER, records

MATCH_TIMEOUT_S = 30.0  # the recorder subscribes within its discovery period (0.2 s) once it runs


@dataclass(frozen=True)
class PublisherView:
    """What the graph says about one of this process's publishers."""

    topic: str
    matched: int  # subscriptions this publisher's DDS writer has matched
    subscribers: int  # subscriptions on the topic in the ROS graph
    recorder_subscribes: bool  # the recorder's node is among them


def unmatched(views: list[PublisherView]) -> list[str]:
    """Recorded topics whose publisher the recorder has not matched yet, sorted.

    The recorder's subscription must be in the graph, and the writer must have matched at least
    as many subscriptions as the graph shows (the graph and DDS matching learn of a subscription
    separately; only both together say the recorder will get the next message)."""
    return sorted({v.topic for v in views if records(v.topic)
                   and not (v.recorder_subscribes and v.matched >= v.subscribers)})


def views_of(nodes) -> list[PublisherView]:
    views = []
    for node in nodes:
        for publisher in node.publishers:
            topic = publisher.topic_name
            if not records(topic):
                continue
            infos = node.get_subscriptions_info_by_topic(topic)
            views.append(PublisherView(topic, publisher.get_subscription_count(), len(infos),
                                       any(info.node_name == RECORDER for info in infos)))
    return views


def wait_for_recorder(nodes, timeout_s: float = MATCH_TIMEOUT_S) -> None:
    """Block until ``unmatched`` is empty; after ``timeout_s`` one error line and exit 1.

    No spinning is needed: rmw keeps the graph and the matches in its own threads."""
    deadline = time.monotonic() + timeout_s
    while missing := unmatched(views_of(nodes)):
        if time.monotonic() > deadline:
            print(f"error: the recorder ({RECORDER}) has not subscribed to {', '.join(missing)} "
                  f"after {timeout_s:g} s", file=sys.stderr, flush=True)
            raise SystemExit(1)
        time.sleep(0.02)
