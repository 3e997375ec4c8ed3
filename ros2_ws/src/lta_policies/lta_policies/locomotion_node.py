"""The π_L node: RobotState + GaitReference in, JointCommand out.

One action per GaitReference (the scheduler answers each RobotState with one), computed from
the RobotState of the same stamp and stamped with it, so the lockstep bridge can match it to
its tick. The velocity command is the one the scheduler built the reference for (it travels in
GaitReference), so π_L and the scheduler never disagree about it. The observation and the action
mapping are ``lta_policies.observation``'s, the same functions the training env uses. While the
state estimate is lost (RobotState.valid false: lta_policies.stand_hold), the node holds the
nominal stand pose instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from lta_msgs.msg import GaitReference, JointCommand, RobotState
from rclpy.node import Node

from lta_bgs.scheduler import beta_l
from lta_estimator.node import estimated_state
from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_bgs.validation import gait_reference_problem
from lta_policies.observation import joint_targets, locomotion_observation, non_finite_terms
from lta_policies.policy_file import DEFAULT_VARIANT, load_policy
from lta_policies.stand_hold import holds_stand
from lta_core import constants, topics
from lta_core.ros import conversions
from lta_core.inputs import Problem, RejectLog, robot_state_problem
from lta_core.ros.node_runtime import NodeConfigError, reliable_qos, run_node
from lta_core.ros.tick_node import TickInputs

RELIABLE = reliable_qos()


class LocomotionPolicyNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_locomotion_policy", **node_options)
        path = Path(self.declare_parameter("policy", str(SHIPPED_LOCOMOTION_POLICY)).value)
        self.variant = self.declare_parameter("variant", DEFAULT_VARIANT).value
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        if control_rate <= 0:
            raise NodeConfigError(f"control_rate must be positive, got {control_rate}")
        # One thread: a 69-input MLP gains nothing from more, and idle OpenMP workers spin.
        torch.set_num_threads(1)
        try:
            self.actor = load_policy(path, self.variant)
        except ValueError as error:
            raise NodeConfigError(str(error)) from error
        self.reject = RejectLog(self.get_logger().warning)
        self.holding = False
        self.pub = self.create_publisher(JointCommand, topics.JOINT_COMMAND, RELIABLE)
        # A re-offered tick is answered again when its GaitReference, the later of the two, comes back.
        self.ticks = TickInputs(self, self.reject, 1.0 / control_rate,
                                ("state", "reference"), replay_on="reference")
        self.create_subscription(RobotState, topics.ROBOT_STATE, self.on_state, RELIABLE)
        self.create_subscription(GaitReference, topics.GAIT_REFERENCE, self.on_reference, RELIABLE)
        self.get_logger().info(f"π_L ({self.variant}) from {path}")

    def on_state(self, msg: RobotState) -> None:
        self.act_when_complete(self.ticks.receive(topics.ROBOT_STATE, "state", msg))

    def on_reference(self, msg: GaitReference) -> None:
        self.act_when_complete(self.ticks.receive(topics.GAIT_REFERENCE, "reference", msg))

    def act_when_complete(self, tick: dict | None) -> None:
        if tick is not None:
            stamp = tick["state"].header.stamp
            command = self.act(tick["state"], tick["reference"], conversions.seconds(stamp))
            command.header.stamp = stamp  # exactly the tick's, which seconds -> stamp might round
            self.ticks.answer(command)

    def act(self, state: RobotState, ref: GaitReference, t: float) -> JointCommand:
        """π_L's command for the tick; damping when an input or the action is unusable (the tick
        is still answered, so lockstep goes on and the bridge never holds a stale target)."""
        for topic, problem in ((topics.ROBOT_STATE, robot_state_problem(state)),
                               (topics.GAIT_REFERENCE, gait_reference_problem(ref))):
            if problem:
                self.reject(topic, problem, "damping this tick")
                return damping_command(t)
        hold = holds_stand(state.valid)
        if hold != self.holding:
            self.holding = hold
            if hold:
                self.get_logger().warning("the state estimate was lost: holding the stand pose until it is back")
            else:
                self.get_logger().info("the state estimate is back: π_L walks on")
        if hold:
            return conversions.joint_command_msg(constants.NOMINAL_Q, constants.KP, constants.KD, t)
        beta = beta_l(np.asarray(ref.contact_ref)[None], np.asarray(ref.foot_x_ref)[None],
                      np.asarray(ref.foot_y_ref)[None], np.asarray(ref.foot_z_ref)[None])
        v_cmd = np.asarray(ref.velocity_command, dtype=float)[None]  # what the scheduler used
        obs = locomotion_observation(beta, estimated_state(state).vector(), v_cmd, self.variant)
        with torch.inference_mode():
            action = self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy().astype(float)
        if not np.isfinite(action).all():  # finite inputs far outside training overflow the MLP
            self.reject(topics.JOINT_COMMAND, Problem("non-finite action", ", ".join(non_finite_terms(obs, self.variant))
                                                      or "finite observation"), "damping this tick")
            return damping_command(t)
        return conversions.joint_command_msg(joint_targets(action)[0], constants.KP, constants.KD, t)


def damping_command(t: float) -> JointCommand:
    """The bridge's safe mode as a command: no stiffness (the targets do not matter), damping only."""
    return conversions.joint_command_msg(constants.NOMINAL_Q, 0.0, constants.DAMPING_KD, t)


def main(args: list[str] | None = None) -> int:
    return run_node(LocomotionPolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
