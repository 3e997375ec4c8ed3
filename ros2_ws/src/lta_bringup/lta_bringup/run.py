"""Run the LTA stack: ``python -m lta_bringup.run sim [options]``.

Starts the nodes of the stack (each in its own process, or some sharing one: --processes),
waits until each process reports ready, prefixes each log line with its process's name, records
every topic to MCAP, and stops everything on Ctrl-C, at --duration, at the script's end with
--until-script-end, or as soon as any process dies (then it exits non-zero naming it and the nodes it hosted).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from lta_bringup.orchestrator import REFUSED, STOP_SIGNALS, NodeProcess, Orchestrator
from lta_core import constants
from lta_core.ros.node_runtime import display_problem
from lta_estimator.estimator import ESTIMATOR, STATE_SOURCES, TRUTH
from lta_sim.terrain import TERRAINS

if TYPE_CHECKING:
    from lta_policies.commands import CommandLimits
    from lta_policies.policy_file import PolicyVariant

LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")
MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class NodeSpec:
    """A node of the registry: the module whose main() runs it, its class, and its role."""

    module: str
    node_class: str
    help: str
    stop_last: bool = False

    @property
    def factory(self) -> str:
        return f"{self.module}:{self.node_class}"


# The stack, in start order.
REGISTRY: dict[str, NodeSpec] = {
    # The bridge with the recorder's lockstep condition (lta_bringup.recorded_bridge).
    "bridge": NodeSpec("lta_bringup.recorded_bridge", "RecordedBridgeNode",
                       "MuJoCo A1 simulation: sensors out, joint commands in"),
    "estimator": NodeSpec("lta_estimator.node", "EstimatorNode", "state estimator: SensorState -> RobotState"),
    "bgs": NodeSpec("lta_bgs.node", "GaitSchedulerNode",
                    "bio-inspired gait scheduler: RobotState, GaitCommand (gait and velocity command) -> GaitReference"),
    "selector": NodeSpec("lta_policies.gait_selector_node", "GaitSelectorNode",
                         "gait selection (π_G's home): froude or fixed rule, override"),
    "policy": NodeSpec("lta_policies.locomotion_node", "LocomotionPolicyNode",
                       "locomotion policy π_L: GaitReference + RobotState -> JointCommand"),
    "script": NodeSpec("lta_bringup.command_script", "CommandScriptNode",
                       "plays a command script (/cmd_vel, gait overrides) on sim time"),
    "recorder": NodeSpec("lta_bringup.recorder", "Recorder", "MCAP recorder of every /lta topic, /cmd_vel and /clock",
                         stop_last=True),
}

# How the nodes share processes (--processes): process name -> its nodes; nodes a layout does not
# name run alone. All nodes stay separate rclpy nodes on their topics; only the process is shared.
# Why the default: docs/design.md, "Process layout".
PROCESS_LAYOUTS: dict[str, dict[str, list[str]]] = {
    "per-node": {},
    # The serial chain of one tick together; the simulator (hardware's stand-in) apart.
    "control": {"control": ["estimator", "bgs", "selector", "policy"]},
    "single": {"stack": [name for name, spec in REGISTRY.items() if not spec.stop_last]},
}
DEFAULT_LAYOUT = "single"


class OneLineParser(argparse.ArgumentParser):
    """Bad input fails with one clear line (argparse's default adds the whole usage)."""

    def error(self, message: str):  # noqa: D401 - argparse's API
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def seed(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**63:  # numpy's generators take no negative seed; ROS integers are int64
        raise argparse.ArgumentTypeError(f"must be an integer in 0 .. 2^63 - 1, got {text}")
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
    parser.add_argument("--share-domain", action="store_true",
                        help="start even if another LTA stack (its bridge or recorder) runs on this "
                             "ROS_DOMAIN_ID; the two then hear each other and each recording holds both "
                             "(default: refuse; or set another ROS_DOMAIN_ID)")
    parser.add_argument("--processes", choices=PROCESS_LAYOUTS, default=DEFAULT_LAYOUT,
                        help="per-node: every node its own process; control: estimator, scheduler, selector "
                             "and π_L share one; single: all but the recorder share one, 'stack' "
                             f"(default: {DEFAULT_LAYOUT})")
    stack = parser.add_argument_group("stack")
    stack.add_argument("--script", type=Path, metavar="FILE",
                       help="command script to play (YAML or CSV; default: the built-in demo, "
                            "lta_bringup/data/demo.yaml)")
    stack.add_argument("--teleop", action="store_true",
                       help="no command script: drive with `python -m lta_bringup.teleop` from another terminal "
                            "(any /cmd_vel publisher also pauses the script)")
    stack.add_argument("--until-script-end", action="store_true",
                       help="stop when the command script ends (its last entry's time, in simulated time), "
                            "so the run's length does not depend on the machine's speed; --duration, "
                            "wall-clock, still applies if it comes first")
    # π_G^uni beat the froude rule on the paper's Figure 4 command (docs/results/fig4_gait.md).
    stack.add_argument("--selector", default="learned", metavar="NAME",
                       help="gait selector: learned (the shipped π_G^uni, or --gait-policy; the default), "
                            "froude (the Froude-number rule) or fixed:<gait>")
    stack.add_argument("--gait-policy", type=Path, metavar="FILE",
                       help="π_G deployment weights for --selector learned "
                            "(default: the shipped lta_policies/data/pi_G_uni.pt)")
    stack.add_argument("--policy", type=Path, metavar="FILE",
                       help="π_L deployment weights, run as the variant (bio, no_beta, no_se) the file or its "
                            "records name (default: the shipped lta_policies/data/pi_L_bio.pt)")
    stack.add_argument("--state-source", choices=STATE_SOURCES, default=ESTIMATOR,
                       help="what π_L observes as s: the state estimator's (default, as on the robot, for "
                            "every variant) or the simulator's truth (what the no_se ablation trained on)")
    sim = parser.add_argument_group("simulation")
    sim.add_argument("--terrain", choices=TERRAINS, default="flat", help="terrain to spawn on (default: flat)")
    sim.add_argument("--seed", type=seed, default=0, help="seed of terrain and initial state (default: 0)")
    sim.add_argument("--mode", choices=MODES, default="lockstep",
                     help="lockstep: advance one control period per received command (reproducible); "
                          "realtime: wall clock, latest command, like hardware (default: lockstep)")
    sim.add_argument("--speed", type=non_negative_float, default=1.0, metavar="X",
                     help="lockstep: at most X times real time; 0 = as fast as the nodes answer (default: 1)")
    sim.add_argument("--viewer", action="store_true",
                     help="show the robot in MuJoCo's interactive viewer (needs a display)")
    sim.add_argument("--control-rate", type=positive_float, default=1.0 / constants.CONTROL_DT, metavar="HZ",
                     help=f"control (policy) rate (default: {1.0 / constants.CONTROL_DT:g})")
    sim.add_argument("--physics-rate", type=positive_float, default=1.0 / constants.PHYSICS_DT, metavar="HZ",
                     help=f"physics and PD rate, a multiple of the control rate (default: {1.0 / constants.PHYSICS_DT:g})")
    # Read from the π_L's record and file in main, not given on the command line.
    parser.set_defaults(command_limits=None, stance_feet=None)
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
            # Lockstep never runs ahead of the recording (docs/reliability.md).
            "wait_for_recorder": "recorder" in names,
            # An estimator that answers from the ground truth needs it with SensorState.
            "truth_for_control": args.state_source == TRUTH,
        }
    if name == "estimator":
        return {"control_rate": args.control_rate, **({"source": TRUTH} if args.state_source == TRUTH else {})}
    if name == "bgs":
        return {"control_rate": args.control_rate, "wait_for_gait_command": "selector" in names,
                **({"stance_feet": args.stance_feet} if args.stance_feet else {}),
                **({"max_command": list(args.command_limits[:3]), "max_backward": args.command_limits.vx_backward}
                   if args.command_limits else {})}
    if name == "selector":
        return {"selector": args.selector, "control_rate": args.control_rate,
                "wait_for_command_script": "script" in names,
                # Lockstep: π_G's gait of tick t + 1 comes from GaitReference(t); wait for it.
                "wait_for_gait_reference": args.mode == "lockstep" and "bgs" in names,
                **({"gait_policy": str(args.gait_policy)} if args.gait_policy else {})}
    if name == "policy":
        return {"control_rate": args.control_rate, **({"policy": str(args.policy)} if args.policy else {}),
                **({"variant": args.variant} if args.variant else {})}
    if name == "script":
        return {"control_rate": args.control_rate, "end_run": args.until_script_end,
                **({"script": str(args.script)} if args.script else {})}
    if name == "recorder":
        return {"path": str(record)}
    raise KeyError(name)


def ros_param(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def node_ros_args(name: str, args: argparse.Namespace, record: Path | None, names: list[str]) -> list[str]:
    out = []
    for key, value in node_parameters(name, args, record, names).items():
        out += ["-p", f"{key}:={ros_param(value)}"]
    return out


def process_groups(layout: str, names: list[str]) -> dict[str, list[str]]:
    """The selected nodes split into processes (name -> nodes), in start order."""
    groups = {process: [n for n in nodes if n in names] for process, nodes in PROCESS_LAYOUTS[layout].items()}
    out: dict[str, list[str]] = {}
    for name in names:
        process = next((p for p, nodes in groups.items() if name in nodes), name)
        out.setdefault(process, groups.get(process, [name]))
    return out


def process_command(group: list[str], args: argparse.Namespace, record: Path | None, names: list[str]) -> list[str]:
    """Every process is a ``node_group``: held until the domain is checked (unless
    --share-domain), and, when the recorder runs, started only once it has matched the group's
    publishers (the recorder's own group waits for nothing)."""
    specs = [{"factory": REGISTRY[n].factory, "ros_args": node_ros_args(n, args, record, names)} for n in group]
    own = [*([] if args.share_domain else ["--hold"]),
           *(["--recorded"] if "recorder" in names and "recorder" not in group else [])]
    return [sys.executable, "-m", "lta_bringup.node_group", json.dumps(specs), *own,
            "--ros-args", "--log-level", args.log_level]


def other_stack_problem() -> str | None:
    """Why this stack must not start (another runs on the ROS domain), or None."""
    from lta_bringup.domain import domain_id, other_stack

    if found := other_stack():
        return (f"another LTA stack runs on ROS_DOMAIN_ID {domain_id()} ({', '.join(found)}); stop it, "
                "set another ROS_DOMAIN_ID, or pass --share-domain")
    return None


def check_input_files(args: argparse.Namespace, names: list[str],
                      parser: argparse.ArgumentParser) -> PolicyVariant | None:
    """Load the given script and policies as their nodes will, so a bad file fails here, in one
    line, before any node starts (the default files are checked by the tests; the default π_G
    too, since none may be shipped yet). Returns the π_L variant of --policy, read from its records
    (``policy_file.PolicyVariant``; None without --policy: the node's default, the shipped bio)."""
    variant = None
    try:
        if args.script is not None and "script" in names:
            from lta_policies.commands import load_script

            load_script(args.script)
        if args.policy is not None and "policy" in names:
            from lta_policies.policy_file import load_policy, policy_variant

            variant = policy_variant(args.policy)
            load_policy(args.policy, variant.variant)
        if args.selector == "learned" and "selector" in names:
            from lta_policies import SHIPPED_LOCOMOTION_POLICY
            from lta_policies.policy_file import DEFAULT_GAIT_POLICY, load_gait_policy_file, partner_mismatch

            gait_policy = args.gait_policy or DEFAULT_GAIT_POLICY
            load_gait_policy_file(gait_policy)
            if problem := partner_mismatch(gait_policy, args.policy or SHIPPED_LOCOMOTION_POLICY):
                print(f"[run] warning: {problem}", flush=True)
    except ValueError as error:
        parser.error(str(error))
    return variant


def command_limits(policy: Path, parser: argparse.ArgumentParser) -> CommandLimits | None:
    """The /cmd_vel limits for π_L ``policy``: the command range of the recipe its record says it
    was trained with, as far as its command curriculum had widened it (issue 16), backward only as
    far as it was trained to walk backward (none on Table 4's commands), so the scheduler
    never asks it for what it has not learnt. None
    (the scheduler's own limits) when the policy has no record beside it."""
    from lta_bgs.scheduler import BGSParams
    from lta_policies.recipes import trained_recipe

    try:
        found = trained_recipe(policy)
    except ValueError as error:
        parser.error(str(error))
    if found is None:
        print(f"[run] warning: no training record beside {policy} (a .json or provenance.json); /cmd_vel "
              f"keeps the scheduler's limits {BGSParams().max_command}", flush=True)
        return None
    limits = found.limits()
    reach = f" at reach {found.reach:.2f} of its ranges" if found.reach < 1.0 else ""
    backward = f"-{limits.vx_backward:g}" if limits.vx_backward > 0 else "0"
    print(f"[run] /cmd_vel limits v_x {backward} to {limits.vx:g} m/s, |v_y| {limits.vy:g} m/s, "
          f"|ω_z| {limits.wz:g} rad/s: "
          f"the commands π_L was trained on ({found.record.name}, recipe {found.recipe}{reach})", flush=True)
    return limits


def policy_stance_feet(policy: Path, parser: argparse.ArgumentParser) -> str:
    """The scheduler's stance-foot references π_L ``policy`` was trained with (its file records them),
    which the scheduler node must then produce."""
    from lta_policies.ppo_config import load_actor

    try:
        return load_actor(policy).stance_feet
    except (OSError, ValueError, RuntimeError) as error:
        parser.error(f"{policy}: {error}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    ratio = args.physics_rate / args.control_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        parser.error(f"--physics-rate {args.physics_rate:g} is not a multiple of --control-rate {args.control_rate:g}")
    for option, path in (("--script", args.script), ("--policy", args.policy), ("--gait-policy", args.gait_policy)):
        if path is not None and not path.is_file():
            parser.error(f"{option}: no such file {path}")
    if args.gait_policy is not None and args.selector != "learned":
        parser.error(f"--gait-policy is π_G's file, for --selector learned (the selector is '{args.selector}')")
    if args.viewer and (problem := display_problem()):
        parser.error(problem)
    names = selected_nodes(args, parser)
    if args.until_script_end and "script" not in names:
        parser.error("--until-script-end needs the command script (not --teleop, and 'script' in --nodes)")
    variant = check_input_files(args, names, parser)
    args.variant = variant.variant if variant else None
    if variant is not None:
        print(f"[run] {'warning: ' if variant.assumed else ''}π_L variant {variant.variant} ({variant.source})",
              flush=True)
    record = record_path(args, parser) if "recorder" in names else None
    if "bgs" in names:
        from lta_policies import SHIPPED_LOCOMOTION_POLICY

        args.command_limits = command_limits(args.policy or SHIPPED_LOCOMOTION_POLICY, parser)
        args.stance_feet = policy_stance_feet(args.policy or SHIPPED_LOCOMOTION_POLICY, parser)

    nodes = [NodeProcess(process, process_command(group, args, record, names),
                         stop_last=any(REGISTRY[n].stop_last for n in group), nodes=group)
             for process, group in process_groups(args.processes, names).items()]
    code = Orchestrator(nodes, check=None if args.share_domain else other_stack_problem).run(args.duration)
    # The nodes are stopped and the recording finished: a Ctrl-C now would only cut the summary.
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    if record is not None and code != REFUSED:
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
