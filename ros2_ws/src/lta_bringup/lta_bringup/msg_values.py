"""Deterministic, fully populated message instances: for round-trip and recorder tests."""

from __future__ import annotations

import array
import importlib
import random

import numpy as np

LTA_MESSAGES = (
    "SensorState", "RobotState", "GaitReference", "GaitCommand",
    "JointCommand", "LocomotionMetrics", "SimGroundTruth", "ScriptCommand",
)

_INTS = {"int8": (-128, 127), "uint8": (0, 255), "int16": (-2**15, 2**15 - 1), "uint16": (0, 2**16 - 1),
         "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
         "uint64": (0, 2**64 - 1)}


def message_class(type_name: str):
    """'pkg/msg/Name' -> the rclpy message class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _scalar(kind: str, rng: random.Random):
    if kind in ("double", "float"):
        return rng.uniform(-100.0, 100.0)
    if kind == "boolean":
        return rng.random() < 0.5
    if kind == "string":
        return f"s{rng.randint(0, 10**6)}"
    if kind == "octet":
        return bytes([rng.randint(0, 255)])
    bits = kind.replace("u", "").replace("int", "")
    key = ("u" if kind.startswith("u") else "") + "int" + bits
    low, high = _INTS[key]
    return rng.randint(low, high)


def _value(kind: str, rng: random.Random):
    base, _, rest = kind.partition("[")
    if kind.startswith("sequence<"):
        inner = kind[len("sequence<"):-1].split(",")[0]
        return [_value(inner, rng) for _ in range(12)]
    if rest:  # fixed-size array "double[3]"
        return [_value(base, rng) for _ in range(int(rest.rstrip("]")))]
    if "/" in kind:
        return filled(message_class(kind.replace("/", "/msg/", 1)), rng)
    return _scalar(kind, rng)


def filled(cls, rng: random.Random):
    """An instance of ``cls`` with every field set from ``rng``."""
    msg = cls()
    for name, kind in cls.get_fields_and_field_types().items():
        value = _value(kind, rng)
        if isinstance(value, list) and value and isinstance(value[0], float):
            value = np.array(value)
        setattr(msg, name, value)
    return msg


def as_plain(msg):
    """Nested plain Python values of a message, for equality checks: an rclpy message, or one
    decoded from an MCAP by mcap_ros2 (slots) or rosbags (a dataclass)."""
    if hasattr(msg, "get_fields_and_field_types"):
        names = msg.get_fields_and_field_types()
    elif hasattr(msg, "__dataclass_fields__"):
        names = [n for n in msg.__dataclass_fields__ if n != "__msgtype__"]
    elif hasattr(msg, "__slots__") and not isinstance(msg, (str, bytes)):
        names = [n for n in msg.__slots__ if not n.startswith("_")]
    else:
        names = None
    if names is not None:
        return {name: as_plain(getattr(msg, name)) for name in names}
    if isinstance(msg, (np.ndarray, array.array)):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [as_plain(v) for v in msg]
    return msg
