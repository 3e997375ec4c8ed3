"""lta_core.topics is the one place of the stack's topic names and their QoS."""

import re
from pathlib import Path

import pytest

from lta_core import topics

SRC = Path(__file__).resolve().parents[2]
NAMES = {value for key, value in vars(topics).items() if key.isupper() and isinstance(value, str)}


def test_no_source_file_spells_a_topic_name_of_its_own():
    spelled = []
    for path in SRC.glob("lta_*/lta_*/**/*.py"):
        if path.name == "topics.py":
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if any(f'"{name}"' in line for name in NAMES):
                spelled.append(f"{path.relative_to(SRC)}:{number}: {line.strip()}")
    assert not spelled, "use lta_core.topics:\n" + "\n".join(spelled)


def test_names_are_unique_and_latched_topics_are_known():
    constants = [value for key, value in vars(topics).items() if key.isupper() and isinstance(value, str)]
    assert len(constants) == len(set(constants))
    assert all(re.fullmatch(r"/[a-z_/]+", name) for name in constants)
    assert set(topics.LATCHED_DEPTH) <= set(constants)


def test_qos_for_latches_only_the_latched_topics():
    pytest.importorskip("rclpy")
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from lta_core.ros.node_runtime import qos_for

    script = qos_for(topics.SCRIPT_COMMAND)
    assert script.durability == DurabilityPolicy.TRANSIENT_LOCAL and script.depth == 200
    control = qos_for(topics.GAIT_REFERENCE)
    assert control.durability == DurabilityPolicy.VOLATILE and control.reliability == ReliabilityPolicy.RELIABLE
