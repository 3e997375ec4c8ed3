"""Run the LTA stack: ``python -m lta_bringup.run sim [options]``.

Starts every node of the stack as its own process, waits until each reports ready, prefixes
each node's log lines with its name, records every topic to MCAP, and stops everything on
Ctrl-C, at --duration, or as soon as any node dies (then it exits non-zero naming the node).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from lta_bringup.orchestrator import NodeProcess, Orchestrator
from lta_sim import constants
from lta_sim.node_runtime import display_problem
from lta_sim.terrain import TERRAINS

LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")
MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class NodeSpec:
    """A node of the registry: the module whose main() runs it and how to build its parameters."""

    module: str
    help: str
    stop_last: bool = False


# The stack, in start order. Later issues add the estimator, scheduler and policies here.
REGISTRY: dict[str, NodeSpec] = {
    "bridge": NodeSpec("lta_sim.bridge_node", "MuJoCo A1 simulation: sensors out, joint commands in"),
    "estimator": NodeSpec("lta_estimator.node", "state estimator: SensorState -> RobotState"),
    "bgs": NodeSpec("lta_bgs.node", "bio-inspired gait scheduler: RobotState, /cmd_vel, gait -> GaitReference"),
    "selector": NodeSpec("lta_policies.gait_selector_node", "gait selection (π_G's home): froude or fixed rule, override"),
    "policy": NodeSpec("lta_policies.locomotion_node", "locomotion policy π_L: GaitReference + RobotState -> JointCommand"),
    "script": NodeSpec("lta_bringup.command_script", "plays a command script (/cmd_vel, gait overrides) on sim time"),
    "recorder": NodeSpec("lta_bringup.recorder", "MCAP recorder of every /lta topic, /cmd_vel and /clock",
                         stop_last=True),
}


class OneLineParser(argparse.ArgumentParser):
    """Bad input fails with one clear line (argparse's default adds the whole usage)."""

    def error(self, message: str):  # noqa: D401 - argparse's API
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="python -m lta_bringup.run",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="nodes: " + "; ".join(f"{k} ({v.help})" for k, v in REGISTRY.items()),
    )
    parser.add_argument("target", choices=["sim"], help="what to run: 'sim' = the simulated A1")
    parser.add_argument("--duration", type=positive_float, metavar="S",
                        help="stop after S seconds of wall-clock time (default: run until Ctrl-C)")
    rec = parser.add_mutually_exclusive_group()
    rec.add_argument("--record", type=Path, metavar="PATH",
                     help="MCAP file to record to (default: recordings/lta_<date>_<time>.mcap)")
    rec.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="ROS log level of every node")
    parser.add_argument("--nodes", metavar="A,B", help="run only these nodes of the registry (comma-separated)")
    stack = parser.add_argument_group("stack")
    stack.add_argument("--script", type=Path, metavar="FILE",
                       help="command script to play (YAML or CSV; default: the built-in demo, "
                            "lta_bringup/data/demo.yaml)")
    stack.add_argument("--teleop", action="store_true",
                       help="no command script: drive with `python -m lta_bringup.teleop` from another terminal "
                            "(any /cmd_vel publisher also pauses the script)")
    stack.add_argument("--selector", default="froude", metavar="NAME",
                       help="gait selector: froude, fixed:<gait> or learned (default: froude)")
    stack.add_argument("--policy", type=Path, metavar="FILE",
                       help="π_L deployment weights (default: the shipped lta_policies/data/pi_L_bio.pt)")
    sim = parser.add_argument_group("simulation")
    sim.add_argument("--terrain", choices=TERRAINS, default="flat", help="terrain to spawn on (default: flat)")
    sim.add_argument("--seed", type=int, default=0, help="seed of terrain and initial state (default: 0)")
    sim.add_argument("--mode", choices=MODES, default="lockstep",
                     help="lockstep: advance one control period per received command (reproducible); "
                          "realtime: wall clock, latest command, like hardware (default: lockstep)")
    sim.add_argument("--speed", type=float, default=1.0, metavar="X",
                     help="lockstep: at most X times real time; 0 = as fast as the nodes answer (default: 1)")
    sim.add_argument("--viewer", action="store_true",
                     help="show the robot in MuJoCo's interactive viewer (needs a display)")
    sim.add_argument("--control-rate", type=positive_float, default=1.0 / constants.CONTROL_DT, metavar="HZ",
                     help=f"control (policy) rate (default: {1.0 / constants.CONTROL_DT:g})")
    sim.add_argument("--physics-rate", type=positive_float, default=1.0 / constants.PHYSICS_DT, metavar="HZ",
                     help=f"physics and PD rate, a multiple of the control rate (default: {1.0 / constants.PHYSICS_DT:g})")
    return parser


def selected_nodes(args: argparse.Namespace, parser: argparse.ArgumentParser) -> list[str]:
    names = list(REGISTRY)
    if args.nodes:
        wanted = [n.strip() for n in args.nodes.split(",") if n.strip()]
        unknown = [n for n in wanted if n not in REGISTRY]
        if unknown:
            parser.error(f"unknown node(s) {', '.join(unknown)}; known: {', '.join(REGISTRY)}")
        names = [n for n in names if n in wanted]
    for flag, node in ((args.no_record, "recorder"), (args.teleop, "script")):
        if flag and node in names:
            names.remove(node)
    return names


def record_path(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Path:
    path = args.record or Path("recordings") / time.strftime("lta_%Y%m%d_%H%M%S.mcap")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as error:
        parser.error(f"cannot write the recording {path}: {error.strerror}")
    return path


def node_parameters(name: str, args: argparse.Namespace, record: Path | None, names: list[str]) -> dict[str, object]:
    if name == "bridge":
        return {
            "terrain": args.terrain, "seed": args.seed, "mode": args.mode,
            "control_rate": args.control_rate, "physics_rate": args.physics_rate,
            # With no controller in the stack, the bridge holds the nominal stand pose itself.
            "stand_without_commands": True, "viewer": args.viewer, "speed": args.speed,
            "wait_for_command_script": "script" in names,
        }
    if name == "estimator":
        return {"control_rate": args.control_rate}
    if name == "bgs":
        return {"control_rate": args.control_rate, "wait_for_gait_command": "selector" in names}
    if name == "selector":
        return {"selector": args.selector, "wait_for_command_script": "script" in names}
    if name == "policy":
        return {"policy": str(args.policy)} if args.policy else {}
    if name == "script":
        return {"control_rate": args.control_rate, **({"script": str(args.script)} if args.script else {})}
    if name == "recorder":
        return {"path": str(record)}
    raise KeyError(name)


def ros_param(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def node_command(name: str, args: argparse.Namespace, record: Path | None, names: list[str]) -> list[str]:
    command = [sys.executable, "-m", REGISTRY[name].module, "--ros-args", "--log-level", args.log_level]
    for key, value in node_parameters(name, args, record, names).items():
        command += ["-p", f"{key}:={ros_param(value)}"]
    return command


def _interrupt(signum, frame) -> None:
    """`kill` and CI time-outs send SIGTERM: stop the nodes as on Ctrl-C."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    ratio = args.physics_rate / args.control_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        parser.error(f"--physics-rate {args.physics_rate:g} is not a multiple of --control-rate {args.control_rate:g}")
    for option, path in (("--script", args.script), ("--policy", args.policy)):
        if path is not None and not path.is_file():
            parser.error(f"{option}: no such file {path}")
    if args.speed < 0:
        parser.error(f"--speed must be >= 0, got {args.speed:g}")
    if args.viewer and display_problem():
        parser.error(display_problem())
    names = selected_nodes(args, parser)
    record = record_path(args, parser) if "recorder" in names else None

    nodes = [NodeProcess(n, node_command(n, args, record, names), REGISTRY[n].stop_last) for n in names]
    signal.signal(signal.SIGTERM, _interrupt)
    code = Orchestrator(nodes).run(args.duration)
    if record is not None:
        print_summary(record)
    return code


def print_summary(record: Path) -> None:
    """The one-screen summary of a run, computed from its recording."""
    from lta_bringup.analyze import compute_metrics, format_table, read_recording

    print(f"[run] recording: {record}", flush=True)
    try:
        print(format_table(compute_metrics(read_recording(record))["table"]), flush=True)
    except ValueError as error:
        print(f"[run] no summary: {error}", flush=True)
    print(f"[run] analyse: python -m lta_bringup.analyze {record} -o {record.with_suffix('')}_analysis"
          f"   inspect: python -m lta_bringup.bag info {record}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
