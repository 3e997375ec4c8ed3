"""The gait scheduler node: RobotState + GaitCommand in, GaitReference out.

One scheduler tick per RobotState (the estimator publishes one per control period), stamped
with that state's stamp: the reference stays in step with sim time in lockstep and real time.
The velocity command comes with the gait in GaitCommand: /cmd_vel enters the stack once, at the
gait selector, and the command the scheduler takes (within ``max_command``) travels on in
GaitReference to π_L.
"""

from __future__ import annotations

import math

import numpy as np
from lta_msgs.msg import GaitCommand, GaitReference, RobotState
from rclpy.node import Node

from lta_bgs.gaits import NAMES, STAND
from lta_bgs.scheduler import BGSParams, GaitScheduler
from lta_bgs.validation import gait_id_problem
from lta_core import constants, topics
from lta_core.inputs import RejectLog, stamp_problem
from lta_core.ros.node_runtime import NodeConfigError, reliable_qos, run_node
from lta_core.ros.tick_node import TickInputs

RELIABLE = reliable_qos()


def reference_msg(out, stamp) -> GaitReference:
    msg = GaitReference()
    msg.header.stamp = stamp
    msg.header.frame_id = "base_yaw"
    msg.contact_ref = [bool(c) for c in out.contact_ref[0]]
    msg.foot_x_ref = out.p_x[0].astype(float)
    msg.foot_y_ref = out.p_y[0].astype(float)
    msg.foot_z_ref = out.p_z[0].astype(float)
    msg.phase = out.phase[0].astype(float)
    msg.gait = int(out.gait[0])
    msg.target_gait = int(out.target_gait[0])
    msg.in_transition = bool(out.in_transition[0])
    msg.transition_progress = float(out.transition_progress[0])
    msg.omega_stab = float(out.omega_stab[0])
    msg.velocity_command = out.v_cmd[0].astype(float)
    return msg


class GaitSchedulerNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_bgs", **node_options)
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        defaults = BGSParams()
        max_command = self.declare_parameter("max_command", list(defaults.max_command)).value
        max_backward = self.declare_parameter("max_backward", defaults.max_backward).value
        # The π_L's own (lta_bringup.run reads it from the policy file): what its β_L means.
        stance_feet = self.declare_parameter("stance_feet", defaults.stance_feet).value
        # With a gait selector in the stack, tick t waits for its GaitCommand(t): in lockstep the
        # gait sequence then does not depend on which message arrives first.
        self.wait_for_gait = bool(self.declare_parameter("wait_for_gait_command", False).value)
        if control_rate <= 0:
            raise NodeConfigError(f"control_rate must be positive, got {control_rate}")
        try:
            params = BGSParams(max_command=tuple(float(v) for v in max_command), max_backward=float(max_backward),
                               stance_feet=str(stance_feet))
        except ValueError as error:
            raise NodeConfigError(f"bad scheduler parameters: {error}") from error
        self.scheduler = GaitScheduler(1, 1.0 / control_rate, params)
        self.gait_request = STAND
        self.v_cmd = np.zeros(3)   # the latest GaitCommand's (zero before the first)
        self.reported: set[str] = set()  # problems already logged, so each is logged once per onset
        self.reject = RejectLog(self.get_logger().warning)

        self.pub = self.create_publisher(GaitReference, topics.GAIT_REFERENCE, RELIABLE)
        # A re-offered tick is answered again when its RobotState comes back.
        self.ticks = TickInputs(self, self.reject, 1.0 / control_rate,
                                ("state", "gait") if self.wait_for_gait else ("state",), replay_on="state",
                                on_episode=self.new_episode)
        self.create_subscription(RobotState, topics.ROBOT_STATE, self.on_state, RELIABLE)
        self.create_subscription(GaitCommand, topics.GAIT_COMMAND, self.on_gait, RELIABLE)

    def new_episode(self) -> None:
        """The bridge was reset: the schedule starts over, standing."""
        self.scheduler.reset()
        self.gait_request = STAND
        self.v_cmd = np.zeros(3)
        self.reported = set()

    def on_gait(self, msg: GaitCommand) -> None:
        # A non-finite velocity command passes on: the core keeps the previous one and says so.
        if problem := stamp_problem(msg.header.stamp):
            self.reject(topics.GAIT_COMMAND, problem, "dropped")
            return
        gait = int(msg.gait)
        if gait == GaitCommand.AUTO:
            gait = self.gait_request  # AUTO releases an override at the selector: keep the gait
        elif problem := gait_id_problem(gait):
            self.reject(topics.GAIT_COMMAND, problem, f"keeping {NAMES[self.gait_request]}")
            gait = self.gait_request
        v_cmd = np.asarray(msg.velocity_command, dtype=float)
        if not self.wait_for_gait:
            self.gait_request, self.v_cmd = gait, v_cmd
        elif tick := self.ticks.receive(topics.GAIT_COMMAND, "gait", msg, (gait, v_cmd)):
            self.tick(tick["state"], *tick["gait"])  # the tick still completes, with the gait kept

    def on_state(self, msg: RobotState) -> None:
        # Bad numbers pass on: the core replaces them (``validation.check_state``) and says so.
        if tick := self.ticks.receive(topics.ROBOT_STATE, "state", msg):
            self.tick(tick["state"], *tick.get("gait", (self.gait_request, self.v_cmd)))

    def tick(self, msg: RobotState, gait: int, v_cmd: np.ndarray) -> None:
        """One scheduler tick; ``gait`` and ``v_cmd`` are the tick's GaitCommand's (joined mode),
        else the latest GaitCommand's."""
        self.gait_request = gait
        out = self.scheduler.step(
            v_cmd=v_cmd[None],
            gait_request=np.array([self.gait_request]),
            v_body=np.asarray(msg.v_body, dtype=float)[None],
            omega_body=np.asarray(msg.omega_body, dtype=float)[None],
            base_height=np.array([msg.base_height if math.isfinite(msg.base_height) else np.nan]),
        )
        self.report(out.diagnostics.messages())
        self.ticks.answer(reference_msg(out, msg.header.stamp))

    def report(self, problems: list[str]) -> None:
        for line in set(problems) - self.reported:
            self.get_logger().warning(line)
        self.reported = set(problems)


def main(args: list[str] | None = None) -> int:
    return run_node(GaitSchedulerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
