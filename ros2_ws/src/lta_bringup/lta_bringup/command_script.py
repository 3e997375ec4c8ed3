"""Command scripts: a time series of velocity commands and gait overrides, played on sim time.

A script is a YAML list (or a CSV with a header row) of entries ``{t, vx, vy, wz, gait}``; each
holds from its time ``t`` [s] on and fields left out keep their previous value. ``gait`` is a
gait name or ``auto``. The node publishes /cmd_vel every /clock tick and a GaitCommand on
/lta/gait_override whenever the scripted gait changes, so a run is reproducible.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import yaml
from geometry_msgs.msg import Twist
from lta_msgs.msg import GaitCommand
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from lta_bgs.gaits import NAMES, parse_gait
from lta_sim import conversions
from lta_sim.node_runtime import NodeConfigError, reliable_qos, run_node

DEMO = Path(__file__).parent / "data" / "demo.yaml"
FIELDS = ("vx", "vy", "wz", "gait")
RELIABLE = reliable_qos()


@dataclass(frozen=True)
class Step:
    t: float
    vx: float
    vy: float
    wz: float
    gait: int  # a gait id, or GaitCommand.AUTO


def parse_entries(rows: list[dict], source: str) -> list[Step]:
    """Rows -> steps with every field filled in; ValueError naming the row on bad input."""
    state = {"vx": 0.0, "vy": 0.0, "wz": 0.0, "gait": GaitCommand.AUTO}
    steps, last_t = [], -1.0
    for i, row in enumerate(rows, 1):
        if not isinstance(row, dict) or "t" not in row:
            raise ValueError(f"{source}: entry {i} needs a time t")
        unknown = set(row) - {"t", *FIELDS}
        if unknown:
            raise ValueError(f"{source}: entry {i} has unknown field(s) {', '.join(sorted(unknown))}")
        try:
            t = float(row["t"])
            for key in ("vx", "vy", "wz"):
                if row.get(key) not in (None, ""):
                    state[key] = float(row[key])
            gait = row.get("gait")
            if gait not in (None, ""):
                state["gait"] = GaitCommand.AUTO if str(gait).lower() == "auto" else parse_gait(str(gait))
        except ValueError as error:
            raise ValueError(f"{source}: entry {i}: {error}") from error
        if t < last_t:
            raise ValueError(f"{source}: entry {i} at t = {t} comes before the previous one")
        last_t = t
        steps.append(Step(t=t, **state))
    if not steps:
        raise ValueError(f"{source}: no entries")
    return steps


def load_script(path: Path) -> list[Step]:
    if not path.is_file():
        raise ValueError(f"no such command script: {path}")
    text = path.read_text()
    if path.suffix.lower() == ".csv":
        rows = list(csv.DictReader(text.splitlines()))
    else:
        rows = yaml.safe_load(text)
        if not isinstance(rows, list):
            raise ValueError(f"{path}: a command script is a list of entries")
    return parse_entries(rows, str(path))


def step_at(steps: list[Step], t: float) -> Step:
    current = steps[0]
    for step in steps:
        if step.t > t:
            break
        current = step
    return current


class CommandScriptNode(Node):
    def __init__(self) -> None:
        super().__init__("lta_command_script")
        path = Path(self.declare_parameter("script", str(DEMO)).value)
        try:
            self.steps = load_script(path)
        except ValueError as error:
            raise NodeConfigError(str(error)) from error
        self.gait: int | None = None
        self.yielded = False
        self.pub_cmd = self.create_publisher(Twist, "/cmd_vel", RELIABLE)
        self.pub_gait = self.create_publisher(GaitCommand, "/lta/gait_override", RELIABLE)
        self.create_subscription(Clock, "/clock", self.on_clock, RELIABLE)
        self.get_logger().info(f"playing {path} ({self.steps[-1].t:g} s)")

    def on_clock(self, msg: Clock) -> None:
        others = self.count_publishers("/cmd_vel") > 1
        if others != self.yielded:
            self.yielded = others
            self.get_logger().info("another node publishes /cmd_vel: following it, script paused" if others
                                   else "no other /cmd_vel publisher: script resumed")
        if others:
            return
        step = step_at(self.steps, conversions.seconds(msg.clock))
        cmd = Twist()
        cmd.linear.x, cmd.linear.y, cmd.angular.z = step.vx, step.vy, step.wz
        self.pub_cmd.publish(cmd)
        if step.gait != self.gait:
            self.gait = step.gait
            override = GaitCommand(gait=step.gait, source=GaitCommand.SOURCE_OVERRIDE)
            override.header.stamp = msg.clock
            self.pub_gait.publish(override)
            self.get_logger().info(f"t = {step.t:g} s: v = ({step.vx:g}, {step.vy:g}, {step.wz:g}), "
                                   f"gait {'auto' if step.gait == GaitCommand.AUTO else NAMES[step.gait]}")


def main(args: list[str] | None = None) -> int:
    return run_node(CommandScriptNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
