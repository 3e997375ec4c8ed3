"""Full ``ros2msg`` definition text of a message type, built from the installed .msg files.

rclpy's classes carry no definition text, so the recorder assembles it the way the MCAP
registry's ROS 2 profile specifies: the type's own .msg text, then each dependency once,
after a line of 80 '=' and ``MSG: pkg/Name``.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}
_FIELD = re.compile(r"^\s*([A-Za-z0-9_/]+)")
# Types the pip wheels do not install whose definition is known, e.g. TF for Foxglove (its
# dependencies, geometry_msgs and std_msgs, are installed). Text as in ros2/geometry2 (Jazzy).
NOT_INSTALLED = {("tf2_msgs", "TFMessage"): "geometry_msgs/TransformStamped[] transforms\n"}


class DefinitionNotFound(LookupError):
    pass


def split_type(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Name' or 'pkg/Name' -> ('pkg', 'Name')."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise DefinitionNotFound(f"not a message type name: {type_name!r}")


def _prefixes() -> list[Path]:
    """Install prefixes to search: a sourced ROS 2 (AMENT_PREFIX_PATH), then this venv."""
    paths = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) for p in paths] + [Path(sys.prefix)]


@functools.lru_cache(maxsize=None)
def msg_text(package: str, name: str) -> str:
    for prefix in _prefixes():
        path = prefix / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    if (package, name) in NOT_INSTALLED:
        return NOT_INSTALLED[package, name]
    raise DefinitionNotFound(f"{package}/msg/{name}.msg not found under {', '.join(map(str, _prefixes()))}")


def _dependencies(package: str, text: str) -> list[tuple[str, str]]:
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD.match(line)
        if not match or len(line.split()) < 2:
            continue
        base = re.sub(r"\[.*", "", match.group(1))
        base = re.sub(r"<=\d+$", "", base)  # bounded string<=N
        if base in PRIMITIVES or "=" in line.split()[1]:
            continue  # primitives and constants need no definition
        if base == "Header":
            deps.append(("std_msgs", "Header"))
        elif "/" in base:
            deps.append(split_type(base))
        else:
            deps.append((package, base))
    return deps


@functools.lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The ros2msg schema text for ``type_name`` ('pkg/msg/Name'), dependencies included."""
    package, name = split_type(type_name)
    root = msg_text(package, name)
    parts = [root.rstrip("\n")]
    seen = {(package, name)}
    queue = _dependencies(package, root)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = msg_text(*dep)
        parts.append(f"{SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{text.rstrip(chr(10))}")
        queue.extend(_dependencies(dep[0], text))
    return "\n".join(parts) + "\n"
