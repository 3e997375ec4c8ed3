"""Several LTA nodes in one process, on one executor (``lta_bringup.run --processes``).

    python -m lta_bringup.node_group '[{"factory": "lta_estimator.node:EstimatorNode",
                                        "ros_args": ["-p", "control_rate:=100.0"]}, ...]'
                                     [--recorded] [--hold] [--ros-args --log-level info]

--recorded: once the nodes are built, wait until the recorder has matched every publisher of
theirs on a recorded topic, then announce ready and spin (``lta_bringup.record_gate``).
--hold: after the imports, build nothing until a line ``go`` arrives on stdin (end of input:
exit 2 quietly). The orchestrator releases its processes once it has checked the ROS domain.

Each node keeps its own name, topics and parameters (its ``ros_args`` apply to it alone); only
the process is shared. On 2 cores the control chain (estimator -> scheduler -> selector -> π_L)
runs one step after the other anyway, so one process for it saves the wake-ups and context
switches of four (docs/design.md, "Process layout").
"""

from __future__ import annotations

import importlib
import json
import sys
from functools import partial

from lta_core.ros.node_runtime import run_nodes

RELEASE = "go"  # the line that releases a held process (--hold)


def node_factory(spec: dict):
    """``{"factory": "module:Class", "ros_args": [...]}`` -> a callable that builds the node."""
    module_name, _, class_name = spec["factory"].partition(":")
    node_class = getattr(importlib.import_module(module_name), class_name)
    return partial(node_class, cli_args=["--ros-args", *spec.get("ros_args", [])])


def then_wait(factories: list, wait) -> list:
    """The factories, the last followed by ``wait(nodes)``: every node is built, none spins yet."""
    built = []

    def build(make, last: bool):
        built.append(make())
        if last:
            wait(built)
        return built[-1]

    return [partial(build, make, i == len(factories) - 1) for i, make in enumerate(factories)]


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    own = argv[:len(argv) - len(ros_args)]
    recorded, hold = "--recorded" in own, "--hold" in own
    own = [a for a in own if a not in ("--recorded", "--hold")]
    if len(own) != 1 or own[0] in ("-h", "--help"):
        print(__doc__, file=sys.stderr)
        return 0 if own[:1] in (["-h"], ["--help"]) else 2
    try:
        specs = json.loads(own[0])
        factories = [node_factory(spec) for spec in specs]
    except (ValueError, KeyError, TypeError, ImportError, AttributeError) as error:
        print(f"error: bad node group {own[0]!r}: {error}", file=sys.stderr)
        return 2
    if recorded and factories:
        from lta_bringup.record_gate import wait_for_recorder

        factories = then_wait(factories, wait_for_recorder)
    if hold and sys.stdin.readline().strip() != RELEASE:
        return 2
    return run_nodes(factories, [sys.argv[0], *ros_args])


if __name__ == "__main__":
    raise SystemExit(main())
