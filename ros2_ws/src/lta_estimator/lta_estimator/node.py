"""The estimator node: SensorState (sigma) in, RobotState (s) out, one per sensor sample.

With ``use_contact_prior`` it also hears the gait scheduler's GaitReference and passes its
reference contacts to the core as a prior for the contact detector. With ``source:=truth`` (the
``no_se`` ablation, simulation only) it estimates nothing: each tick's RobotState is the
simulator's truth (``estimator.truth_state``), built from the bridge's SimGroundTruth and SensorState of that
tick, on the same ticks and stamps.

RobotState.valid says whether π_L may act on the estimate: true when the core's estimate is
valid, and through the core's start-up window after an episode reset (``in_start_up``: the robot
spawned at rest, and π_L acts on the converging estimate in training too); false when the
estimate is lost (a failure, or no finite sample yet) until it has converged again.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from geometry_msgs.msg import Quaternion
from lta_msgs.msg import GaitReference, RobotState, SensorState, SimGroundTruth
from rclpy.node import Node

from lta_estimator.estimator import ESTIMATOR, TRUTH, EstimatedState, StateEstimator, truth_state
from lta_core import constants, topics
from lta_core.ros import conversions
from lta_core.inputs import Problem, RejectLog, stamp_problem
from lta_core.ros.node_runtime import NodeConfigError, reliable_qos, run_node
from lta_core.ros.tick_node import TickInputs

RELIABLE = reliable_qos()


def robot_state_msg(state, stamp) -> RobotState:
    msg = RobotState()
    msg.header.stamp = stamp
    msg.header.frame_id = "base"
    msg.gravity_body = state.gravity_body[0].astype(float)
    msg.q = state.q[0].astype(float)
    msg.omega_body = state.omega_body[0].astype(float)
    msg.q_dot = state.q_dot[0].astype(float)
    msg.v_body = state.v_body[0].astype(float)
    msg.base_height = float(state.base_height[0])
    msg.tau = state.tau[0].astype(float)
    msg.contact = [bool(c) for c in state.contact[0]]
    w, x, y, z = map(float, state.orientation[0])
    msg.orientation = Quaternion(w=w, x=x, y=y, z=z)
    msg.valid = bool(state.valid[0])
    return msg


def estimated_state(msg: RobotState) -> EstimatedState:
    """A batch of one from a RobotState message (the inverse of ``robot_state_msg``)."""
    o = msg.orientation
    return EstimatedState(
        gravity_body=np.asarray(msg.gravity_body)[None], q=np.asarray(msg.q)[None],
        omega_body=np.asarray(msg.omega_body)[None], q_dot=np.asarray(msg.q_dot)[None],
        v_body=np.asarray(msg.v_body)[None], base_height=np.array([msg.base_height]),
        tau=np.asarray(msg.tau)[None], contact=np.asarray(msg.contact, dtype=bool)[None],
        orientation=np.array([[o.w, o.x, o.y, o.z]]), valid=np.array([msg.valid]),
    )


def truth_state_of(sensor: SensorState, truth: SimGroundTruth) -> EstimatedState:
    """``estimator.truth_state`` (the ``no_se`` ablation) from the bridge's messages of one tick."""
    o, w, v = truth.base_pose.orientation, truth.base_twist.angular, truth.base_linear_velocity_body
    return truth_state(conversions.sensor_data(sensor), np.array([[o.w, o.x, o.y, o.z]]),
                       np.array([[w.x, w.y, w.z]]), np.array([[v.x, v.y, v.z]]), np.array([truth.base_height]),
                       np.array([truth.foot_contact], dtype=bool))


class EstimatorNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_estimator", **node_options)
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        self.use_prior = bool(self.declare_parameter("use_contact_prior", False).value)
        self.source = self.declare_parameter("source", ESTIMATOR).value
        if control_rate <= 0:
            raise NodeConfigError(f"control_rate must be positive, got {control_rate}")
        if self.source not in (ESTIMATOR, TRUTH):
            raise NodeConfigError(f"source must be {ESTIMATOR} or {TRUTH}, got {self.source!r}")
        self.core = StateEstimator(1, dt=1.0 / control_rate)
        self.prior: np.ndarray | None = None
        self.was_converged = False
        self.reject = RejectLog(self.get_logger().warning)

        self.pub = self.create_publisher(RobotState, topics.ROBOT_STATE, RELIABLE)
        if self.source == TRUTH:
            # A re-offered tick is answered again on its SensorState, which the bridge sends after
            # the ground truth in this mode (its truth_for_control, set by lta_bringup.run).
            self.ticks = TickInputs(self, self.reject, 1.0 / control_rate, ("truth", "sensor"), replay_on="sensor")
            self.create_subscription(SensorState, topics.SENSOR_STATE, self.on_truth_sensor, RELIABLE)
            self.create_subscription(SimGroundTruth, topics.GROUND_TRUTH, self.on_truth, RELIABLE)
            self.get_logger().info(f"source truth: RobotState is the simulator's {topics.GROUND_TRUTH}, "
                                   "not an estimate (the no_se ablation)")
        else:
            self.ticks = TickInputs(self, self.reject, 1.0 / control_rate, ("sensor",),
                                    on_episode=self.new_episode)
            self.create_subscription(SensorState, topics.SENSOR_STATE, self.on_sensor, RELIABLE)
            if self.use_prior:
                self.create_subscription(GaitReference, topics.GAIT_REFERENCE, self.on_reference, RELIABLE)

    def new_episode(self) -> None:
        """The bridge was reset: the robot re-spawned, so the filters start over."""
        self.core.reset()
        self.prior = None

    def on_reference(self, msg: GaitReference) -> None:
        # The estimator reads only the contacts (booleans) and the stamp, which must be a tick
        # the bridge offered: a reference from the future or the last episode is no prior.
        if problem := stamp_problem(msg.header.stamp):
            self.reject(topics.GAIT_REFERENCE, problem, "keeping the last contact prior")
            return
        if cause := self.ticks.core.clock.window_problem(conversions.nanoseconds(msg.header.stamp)):
            self.reject(topics.GAIT_REFERENCE, Problem(cause), "keeping the last contact prior")
            return
        self.prior = np.asarray(msg.contact_ref, dtype=float)[None]

    def on_sensor(self, msg: SensorState) -> None:
        # Only the stamp is checked here: the core cleans bad values and names them (a reset).
        if self.ticks.receive(topics.SENSOR_STATE, "sensor", msg) is None:
            return
        state, diagnostics = self.core.update(conversions.sensor_data(msg), contact_prior=self.prior)
        for reason in diagnostics.reasons:
            self.reject(topics.SENSOR_STATE, Problem(reason), "filter reset, estimate invalid until it converges")
        converged = bool(state.valid[0])
        valid = converged or bool(self.core.in_start_up()[0])
        if converged != self.was_converged:
            self.get_logger().info("estimate converged" if converged else
                                   "estimate converging after the reset" if valid else
                                   "estimate lost: invalid until the filter has converged again")
            self.was_converged = converged
        self.ticks.answer(robot_state_msg(dataclasses.replace(state, valid=np.array([valid])), msg.header.stamp))

    # --- source:=truth ---------------------------------------------------------------------------
    def on_truth_sensor(self, msg: SensorState) -> None:
        self.answer_from_truth(self.ticks.receive(topics.SENSOR_STATE, "sensor", msg))

    def on_truth(self, msg: SimGroundTruth) -> None:
        self.answer_from_truth(self.ticks.receive(topics.GROUND_TRUTH, "truth", msg))

    def answer_from_truth(self, tick: dict | None) -> None:
        if tick is not None:
            sensor = tick["sensor"]
            self.ticks.answer(robot_state_msg(truth_state_of(sensor, tick["truth"]), sensor.header.stamp))


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
