"""The gait-selection node (π_G's home): picks Γ each control tick and publishes GaitCommand.

Selectors (parameter ``selector``):
- ``froude``: the rule of the authors' earlier scheduler, driven by the commanded speed's Froude
  number Fr = |v_cmd|^2 / (g h): stand at (near) zero command, trot below ``run_froude``, run above.
- ``fixed:<gait>``: always that gait (e.g. ``fixed:bound``); stand at zero command.
- ``learned``: π_G (parameter ``gait_policy``, default the shipped lta_policies/data/pi_G_uni.pt),
  in GaitEnv's order (lta_policies.gait_observation.DeployedGaitChoice): once the scheduler's
  GaitReference(t) is in, π_G chooses from o_G(t) = [s(t), β_G(t), v_cmd(t), v̇_cmd(t), Γ*_{t−1}],
  and that choice is the gait of tick t + 1; every ``policy_ratio`` ticks (its .json). v_cmd is
  this node's command of the tick, v̇_cmd its step from the tick before (``command_rate``). With
  ``wait_for_gait_reference`` (lockstep) tick t + 1 waits for GaitReference(t), so the gait
  sequence is the env's whatever the message order; without it (real time) the latest choice holds.
A lost state estimate wins over everything: while RobotState.valid is false, the selector
requests stand (lta_policies.stand_hold). Then a GaitCommand on /lta/gait_override wins while
set; one with gait AUTO releases it. A command script's gait
(lta_msgs/ScriptCommand) comes next. The selector is where the velocity command enters the stack,
once: GaitCommand carries it on to the scheduler, and GaitReference to π_L.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from geometry_msgs.msg import Twist
from lta_msgs.msg import GaitCommand, GaitReference, RobotState, ScriptCommand
from rclpy.node import Node

from lta_bgs.gaits import NAMES, STAND, parse_gait
from lta_bgs.scheduler import beta_g
from lta_bgs.validation import gait_id_problem
from lta_estimator.node import estimated_state
from lta_policies.commands import RUN_FROUDE, froude_gait, is_still
from lta_policies.gait_observation import DeployedGaitChoice
from lta_policies.policy_file import DEFAULT_GAIT_POLICY, load_gait_policy_file
from lta_policies.stand_hold import holds_stand
from lta_core import constants, topics
from lta_core.ros import conversions
from lta_core.inputs import Problem, RejectLog, non_finite_problem, stamp_problem
from lta_core.ros.node_runtime import NodeConfigError, qos_for, reliable_qos, run_node
from lta_core.ros.tick_node import ModeFollower, TickInputs

RELIABLE = reliable_qos()


class GaitSelectorNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_gait_selector", **node_options)
        selector = self.declare_parameter("selector", "froude").value
        self.run_froude = float(self.declare_parameter("run_froude", RUN_FROUDE).value)
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        # With a command script in the stack, tick t waits for the script's command for t (sent
        # ahead), unless the player says teleop drives: then the latest Twist drives the robot.
        wait_for_script = bool(self.declare_parameter("wait_for_command_script", False).value)
        gait_policy = Path(self.declare_parameter("gait_policy", str(DEFAULT_GAIT_POLICY)).value)
        # Lockstep: tick t + 1 waits for GaitReference(t), from which π_G chooses its gait.
        self.wait_for_reference = bool(self.declare_parameter("wait_for_gait_reference", False).value)
        if control_rate <= 0:
            raise NodeConfigError(f"control_rate must be positive, got {control_rate}")
        self.held: RobotState | None = None
        self.reported_timeout = False
        self.fixed: int | None = None
        self.learned: DeployedGaitChoice | None = None
        if selector.startswith("fixed:"):
            try:
                self.fixed = parse_gait(selector.split(":", 1)[1])
            except ValueError as error:
                raise NodeConfigError(str(error)) from error
        elif selector == "learned":
            torch.set_num_threads(1)   # a 74-input MLP, as π_L's node: idle OpenMP workers spin
            try:
                actor, ratio = load_gait_policy_file(gait_policy)
            except ValueError as error:
                raise NodeConfigError(f"selector 'learned': {error}") from error
            self.learned = DeployedGaitChoice(actor, ratio, int(round(1e9 / control_rate)))
        elif selector != "froude":
            raise NodeConfigError(f"unknown selector '{selector}'; valid: froude, fixed:<gait>, learned")
        self.selector = selector
        self.command = conversions.VelocityCommand()
        self.override: int | None = None
        self.last: int | None = None
        self.reject = RejectLog(self.get_logger().warning)
        self.pub = self.create_publisher(GaitCommand, topics.GAIT_COMMAND, RELIABLE)
        self.ticks = TickInputs(self, self.reject, 1.0 / control_rate, ("state",),
                                on_episode=self.new_episode)
        self.command_mode = ModeFollower(self, self.reject, wait_for_script, on_change=self.release_held)
        self.create_subscription(RobotState, topics.ROBOT_STATE, self.on_state, RELIABLE)
        self.create_subscription(Twist, topics.CMD_VEL, self.on_cmd_vel, RELIABLE)
        self.create_subscription(ScriptCommand, topics.SCRIPT_COMMAND, self.on_script,
                                 qos_for(topics.SCRIPT_COMMAND))
        self.create_subscription(GaitCommand, topics.GAIT_OVERRIDE, self.on_override, RELIABLE)
        if self.learned is not None:
            self.create_subscription(GaitReference, topics.GAIT_REFERENCE, self.on_reference, RELIABLE)
            waits = ", each tick waiting for the GaitReference of the one before" if self.wait_for_reference else ""
            self.get_logger().info(f"gait selector 'learned': π_G from {gait_policy}, choosing every "
                                   f"{self.learned.ratio} tick(s){waits}")
        else:
            self.get_logger().info(f"gait selector '{selector}'")

    def on_cmd_vel(self, msg: Twist) -> None:
        if problem := self.command.on_twist(msg):
            self.reject(topics.CMD_VEL, problem, "keeping the last command")

    def on_script(self, msg: ScriptCommand) -> None:
        """A bad field is replaced, not the message dropped: lockstep waits for every scripted tick."""
        topic = topics.SCRIPT_COMMAND
        if problem := stamp_problem(msg.header.stamp):
            self.reject(topic, problem, "dropped")
            return
        v_cmd, gait = np.asarray(msg.velocity_command, dtype=float), int(msg.gait)
        if problem := non_finite_problem(velocity_command=v_cmd):
            self.reject(topic, problem, "zero velocity on its tick")
            v_cmd = np.zeros(3)
        if problem := gait_id_problem(gait, (GaitCommand.AUTO,)):
            self.reject(topic, problem, f"'{self.selector}' chooses the gait of its tick")
            gait = GaitCommand.AUTO
        self.command.on_script(msg.header.stamp, v_cmd, gait)
        if self.held is not None and self.command.has_script(self.held.header.stamp):
            self.release_held()

    def on_reference(self, msg: GaitReference) -> None:
        """β_G of the tick answered last: π_G chooses the gait of the next tick (``learned``)."""
        if problem := stamp_problem(msg.header.stamp):
            self.reject(topics.GAIT_REFERENCE, problem, "dropped")
            return
        beta = beta_g(np.asarray(msg.contact_ref)[None], np.asarray(msg.foot_z_ref, dtype=float)[None],
                      np.array([msg.omega_stab]), np.array([msg.in_transition]))[0]
        try:
            self.learned.observe(conversions.nanoseconds(msg.header.stamp), beta)
        except FloatingPointError as error:
            self.reject(topics.GAIT_REFERENCE, Problem("non-finite π_G observation", str(error).partition(": ")[2]),
                        f"π_G keeps {NAMES[self.learned.gait]}")
        if self.held is not None:
            self.release_held()

    def release_held(self) -> None:
        """Answer the held tick if it can be now (its script command came or teleop took over; its
        π_G choice was made); else it is held again."""
        held, self.held = self.held, None
        if held is not None:
            self.on_state(held)

    def new_episode(self) -> None:
        """The bridge was reset: a held tick belongs to the last episode (the override stays)."""
        self.held = self.last = None
        if self.learned is not None:
            self.learned.new_episode()

    def on_override(self, msg: GaitCommand) -> None:
        if problem := gait_id_problem(msg.gait, (GaitCommand.AUTO,)):
            self.reject(topics.GAIT_OVERRIDE, problem, "the override is unchanged")
        elif msg.gait == GaitCommand.AUTO:
            if self.override is not None:
                self.get_logger().info(f"override released: back to '{self.selector}'")
            self.override = None
        else:
            self.override = int(msg.gait)
            self.get_logger().info(f"override: {NAMES[msg.gait]}")

    def choose(self, v_cmd: np.ndarray, scripted: int, hold_stand: bool) -> tuple[int, int]:
        if hold_stand:
            return STAND, GaitCommand.SOURCE_RULE
        if self.override is not None:
            return self.override, GaitCommand.SOURCE_OVERRIDE
        if scripted != GaitCommand.AUTO:
            return scripted, GaitCommand.SOURCE_OVERRIDE
        if self.learned is not None:
            return self.learned.gait, GaitCommand.SOURCE_POLICY
        if self.fixed is not None:
            return (STAND if is_still(v_cmd) else self.fixed), GaitCommand.SOURCE_RULE
        return froude_gait(v_cmd, self.run_froude), GaitCommand.SOURCE_RULE

    def on_state(self, msg: RobotState) -> None:
        # The rules read only the stamp and the validity of the state (its other fields are the
        # scheduler's and π_L's to check); π_G reads s too, and a non-finite o_G keeps its choice.
        if self.ticks.receive(topics.ROBOT_STATE, "state", msg) is None:
            return
        if self.command_mode.scripted and not self.command.has_script(msg.header.stamp):
            self.held = msg  # answered when the script's command for this tick arrives
            return
        tick = conversions.nanoseconds(msg.header.stamp)
        if self.learned is not None and self.wait_for_reference and self.learned.waiting_for(tick):
            self.held = msg  # answered once π_G has chosen from the last tick's GaitReference
            return
        timed_out = self.command.twist_timed_out()
        if timed_out and not self.reported_timeout:
            self.get_logger().warning(f"no /cmd_vel for {self.command.TWIST_TIMEOUT_S:g} s: commanding zero velocity")
        self.reported_timeout = timed_out
        v_cmd, scripted = self.command.at(msg.header.stamp, self.command_mode.scripted)
        hold_stand = holds_stand(msg.valid)
        gait, source = self.choose(v_cmd, scripted, hold_stand)
        if self.learned is not None:
            self.learned.answered(tick, estimated_state(msg).vector()[0], v_cmd, gait)
        if gait != self.last:
            self.get_logger().info(f"gait: {NAMES[gait]}{' (the state estimate was lost)' if hold_stand else ''}")
            self.last = gait
        command = GaitCommand(gait=gait, source=source, velocity_command=v_cmd.astype(float))
        command.header.stamp = msg.header.stamp
        self.command.forget_before(msg.header.stamp)
        self.ticks.answer(command)


def main(args: list[str] | None = None) -> int:
    return run_node(GaitSelectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
