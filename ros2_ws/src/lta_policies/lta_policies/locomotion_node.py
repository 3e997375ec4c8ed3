"""The π_L node: RobotState + GaitReference in, JointCommand out.

One action per GaitReference (the scheduler answers each RobotState with one), computed from
the RobotState of the same stamp and stamped with it, so the lockstep bridge can match it to
its tick. The velocity command is the one the scheduler built the reference for (it travels in
GaitReference), so π_L and the scheduler never disagree about it. The observation and the action mapping are ``lta_policies.observation``'s, the same
functions the training env uses.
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
from lta_policies.observation import VARIANTS, joint_targets, locomotion_observation, observation_dim
from lta_policies.ppo_config import load_actor
from lta_sim import constants, conversions
from lta_sim.node_runtime import NodeConfigError, reliable_qos, run_node

RELIABLE = reliable_qos()


class LocomotionPolicyNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_locomotion_policy", **node_options)
        path = Path(self.declare_parameter("policy", str(SHIPPED_LOCOMOTION_POLICY)).value)
        self.variant = self.declare_parameter("variant", "bio").value
        if self.variant not in VARIANTS:
            raise NodeConfigError(f"unknown variant '{self.variant}'; valid: {', '.join(VARIANTS)}")
        if not path.is_file():
            raise NodeConfigError(f"no policy file {path}")
        # One thread: a 69-input MLP gains nothing from more, and idle OpenMP workers spin.
        torch.set_num_threads(1)
        self.actor = load_actor(path)
        if self.actor.obs_dim != observation_dim(self.variant):
            raise NodeConfigError(f"{path} takes {self.actor.obs_dim} inputs; variant '{self.variant}' "
                                  f"gives {observation_dim(self.variant)}")
        self.ticks = conversions.TickJoin(("state", "reference"))
        self.gate = conversions.StampGate()
        self.pub = self.create_publisher(JointCommand, "/lta/joint_command", RELIABLE)
        self.create_subscription(RobotState, "/lta/robot_state", self.on_state, RELIABLE)
        self.create_subscription(GaitReference, "/lta/gait_reference", self.on_reference, RELIABLE)
        self.get_logger().info(f"π_L ({self.variant}) from {path}")

    def on_state(self, msg: RobotState) -> None:
        self.join(msg.header.stamp, state=msg)

    def on_reference(self, msg: GaitReference) -> None:
        self.join(msg.header.stamp, reference=msg)

    def join(self, stamp, state: RobotState | None = None, reference: GaitReference | None = None) -> None:
        """Act once both messages of a tick are here; answer a re-offered tick again."""
        if self.gate.seen(stamp):
            if self.gate.answer is not None and reference is not None:
                self.pub.publish(self.gate.answer)
            return
        tick = self.ticks.add(stamp, "state" if state is not None else "reference", state or reference)
        if tick is None:
            return
        self.gate.fresh(stamp)
        self.gate.answer = self.act(tick["state"], tick["reference"], conversions.seconds(stamp))
        self.pub.publish(self.gate.answer)

    def act(self, state: RobotState, ref: GaitReference, t: float) -> JointCommand:
        beta = beta_l(np.asarray(ref.contact_ref)[None], np.asarray(ref.foot_x_ref)[None],
                      np.asarray(ref.foot_y_ref)[None], np.asarray(ref.foot_z_ref)[None])
        v_cmd = np.asarray(ref.velocity_command, dtype=float)[None]  # what the scheduler used
        obs = locomotion_observation(beta, estimated_state(state).vector(), v_cmd, self.variant)
        with torch.inference_mode():
            action = self.actor(torch.as_tensor(obs, dtype=torch.float32)).numpy().astype(float)
        return conversions.joint_command_msg(joint_targets(action)[0], constants.KP, constants.KD, t)


def main(args: list[str] | None = None) -> int:
    return run_node(LocomotionPolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
