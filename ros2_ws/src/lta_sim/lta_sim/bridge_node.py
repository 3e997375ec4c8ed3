"""The bridge node: the robot behind the topics a real A1 would have (ROS shell of ``lta_sim.bridge``).

Publishes /clock and SensorState (sigma) at every tick it offers, and that tick's SimGroundTruth,
sensor_msgs/Imu and sensor_msgs/JointState once the tick is answered or before the next step;
applies JointCommand (q*, Kp, Kd), clipped to the joint limits and the gain range
(``lta_core.inputs.read_joint_command``); ``/lta/sim/reset`` re-spawns the robot. When
to step and towards what (lockstep, real time, watchdog, stand pose) is ``BridgeCore``'s to
decide; the backend is built by ``make_backend`` from the node's parameters (MuJoCo by default,
injected in tests). Decisions: docs/backend.md, docs/design.md ("Bridge node").
"""

from __future__ import annotations

import math
from collections.abc import Callable

from lta_msgs.msg import JointCommand, ScriptCommand, SensorState, SimGroundTruth
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from lta_core import constants, topics
from lta_core.ros import conversions
from lta_core.backend_interface import Backend, Viewable
from lta_sim.bridge import HEARTBEAT_S, BridgeConfig, BridgeCore, Output
from lta_core.inputs import RejectLog, read_joint_command, stamp_problem
from lta_core.ros.node_runtime import NodeConfigError, display_problem, qos_for, reliable_qos, run_node
from lta_sim.terrain import TERRAINS
from lta_core.ros.tick_node import ModeFollower, publishers_of

RELIABLE = reliable_qos()
COMMANDERS_CHECK_S = 1.0   # how often the publishers of joint commands are counted [s]


def mujoco_backend(terrain: str, seed: int, control_rate: float, physics_rate: float) -> Backend:
    """The bridge's default backend: one A1 in MuJoCo. Raises ValueError on bad parameters."""
    if terrain not in TERRAINS:
        raise ValueError(f"unknown terrain '{terrain}'; valid: {', '.join(TERRAINS)}")
    if not (math.isfinite(control_rate) and math.isfinite(physics_rate)):
        raise ValueError(f"rates must be finite (control_rate={control_rate}, physics_rate={physics_rate})")
    if control_rate <= 0 or physics_rate <= 0:
        raise ValueError(f"rates must be positive (control_rate={control_rate}, physics_rate={physics_rate})")
    decimation = physics_rate / control_rate
    if abs(decimation - round(decimation)) > 1e-9 or round(decimation) < 1:
        raise ValueError(f"physics_rate {physics_rate} is not a multiple of control_rate {control_rate}")
    from lta_sim.backend import MujocoBackend  # MuJoCo only for this backend

    return MujocoBackend(num_envs=1, terrain=terrain, seed=seed, physics_dt=1.0 / physics_rate,
                         decimation=int(round(decimation)))


class BridgeNode(Node):
    def __init__(self, make_backend: Callable[[str, int, float, float], Backend] = mujoco_backend,
                 **node_options) -> None:
        super().__init__("lta_bridge", **node_options)
        terrain = self.declare_parameter("terrain", "flat").value
        seed = int(self.declare_parameter("seed", 0).value)
        mode = self.declare_parameter("mode", "lockstep").value
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        physics_rate = float(self.declare_parameter("physics_rate", 1.0 / constants.PHYSICS_DT).value)
        speed = float(self.declare_parameter("speed", 1.0).value)
        watchdog_timeout = float(self.declare_parameter("watchdog_timeout", 0.05).value)
        stand_without_commands = bool(self.declare_parameter("stand_without_commands", False).value)
        viewer = bool(self.declare_parameter("viewer", False).value)
        # A line every status_period s of simulated time (0: none) showing that the robot walks.
        status_period = float(self.declare_parameter("status_period", 5.0).value)
        # With a command script in the stack, lockstep advances only once the script has announced
        # the next tick's command (lta_core.ros.conversions.VelocityCommand): a run is then reproducible
        # however late the script player starts or however busy the machine is.
        wait_for_script = bool(self.declare_parameter("wait_for_command_script", False).value)
        # The tools' topics (ground truth, Imu, JointState) go out after the tick's answer, so that
        # the controllers' tick waits for none of them; unless a controller reads the ground truth
        # (the no_se ablation's estimator), which then goes out with SensorState.
        self.truth_for_control = bool(self.declare_parameter("truth_for_control", False).value)
        try:
            config = BridgeConfig(mode=mode, speed=speed, watchdog_timeout=watchdog_timeout,
                                  stand_without_commands=stand_without_commands, wait_for_script=wait_for_script,
                                  status_period=status_period, terrain=terrain, seed=seed)
            if viewer and (problem := display_problem()):
                raise ValueError(problem)
            backend = make_backend(terrain, seed, control_rate, physics_rate)
        except ValueError as error:
            raise NodeConfigError(str(error)) from error
        if viewer and not isinstance(backend, Viewable):
            raise NodeConfigError(f"a {type(backend).__name__} cannot be shown in the viewer")
        self.tools_key: tuple | None = None    # the (episode, tick) whose tools were held back last
        self.tools_due: tuple | None = None    # that tick's (t, sensor, truth), while not yet sent
        self.core = BridgeCore(backend, config, may_step=self.may_step, before_step=self.publish_tools)
        self.reject = RejectLog(self.get_logger().warning)

        self.pub_sensor = self.create_publisher(SensorState, topics.SENSOR_STATE, RELIABLE)
        self.pub_imu = self.create_publisher(Imu, topics.IMU, RELIABLE)
        self.pub_joints = self.create_publisher(JointState, topics.JOINT_STATES, RELIABLE)
        self.pub_truth = self.create_publisher(SimGroundTruth, topics.GROUND_TRUTH, RELIABLE)
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, RELIABLE)
        self.create_subscription(JointCommand, topics.JOINT_COMMAND, self.on_command, RELIABLE)
        self.create_service(Trigger, topics.SIM_RESET, self.on_reset)
        # Whether the script drives is the player's to say (it pauses for teleop).
        self.command_mode = ModeFollower(self, self.reject, wait_for_script,
                                         on_change=lambda: self.emit(self.core.on_mode(self.command_mode.scripted)))
        if wait_for_script:
            self.create_subscription(ScriptCommand, topics.SCRIPT_COMMAND, self.on_announced,
                                     qos_for(topics.SCRIPT_COMMAND))

        self.viewer = None
        if viewer:
            from lta_sim.viewer import Viewer  # MuJoCo's viewer only when asked for

            self.viewer = Viewer(backend)
        self.publish()  # tick 0, spawned by the core
        if self.core.heartbeat:
            self.create_timer(HEARTBEAT_S, lambda: self.emit(self.core.on_heartbeat()))
        if (period := self.core.timer_period) is not None:
            self.create_timer(period, lambda: self.emit(self.core.on_timer(self.commanders)))
        self.create_timer(COMMANDERS_CHECK_S,
                          lambda: self.emit(self.core.on_commanders(self.commanders(), self.command_sources)))
        self.get_logger().info(
            f"A1 on '{terrain}' (seed {seed}), {mode}, control {control_rate:g} Hz, "
            f"physics {physics_rate:g} Hz" + (", holding the stand pose until commands arrive"
                                             if stand_without_commands else "")
        )

    # --- for tests and tools in the same process ---------------------------------------
    @property
    def sim_time(self) -> float:
        return self.core.sim_time

    @property
    def truth(self):
        return self.core.truth

    @property
    def episode(self) -> int:
        return self.core.episode

    # --- inputs -------------------------------------------------------------------------
    def on_command(self, msg: JointCommand) -> None:
        targets, problems = read_joint_command(msg)
        if targets is None:
            kept = "the last valid command" if self.core.command is not None else "damping"
            self.reject(topics.JOINT_COMMAND, problems[0], f"keeping {kept}", source=self.command_sources)
            return
        for problem in problems:
            self.reject(topics.JOINT_COMMAND, problem, "applied clipped", source=self.command_sources, verb="clipped")
        stamp = conversions.seconds(msg.header.stamp)
        self.emit(self.core.on_command(stamp, targets))
        if self.tools_due is not None and self.tools_key[1] == self.core.tick_index(stamp):
            self.publish_tools()  # its tick is answered (real time; a lockstep step sent them already)

    def command_sources(self) -> str:
        return publishers_of(self, topics.JOINT_COMMAND)

    def on_announced(self, msg: ScriptCommand) -> None:
        # The bridge reads only the stamp (how far the script has announced); the selector checks the rest.
        if problem := stamp_problem(msg.header.stamp):
            self.reject(topics.SCRIPT_COMMAND, problem, "dropped")
            return
        self.emit(self.core.on_announced(conversions.seconds(msg.header.stamp)))

    def on_reset(self, request, response):
        out = self.core.reset()
        response.success, response.message = True, f"re-spawned (episode {self.core.episode})"
        self.get_logger().info(response.message)
        self.emit(out)
        return response

    def commanders(self) -> int:
        return self.count_publishers(topics.JOINT_COMMAND)

    def may_step(self) -> bool:
        """One more lockstep condition, for a subclass to add (``BridgeCore``'s ``may_step``)."""
        return True

    # --- outputs ------------------------------------------------------------------------
    def emit(self, out: Output) -> None:
        """Log the core's lines, then publish the tick it offers."""
        logger = self.get_logger()
        for level, line in out.lines:
            # One call site per level: rclpy refuses a call site whose severity changes.
            if level == "warning":
                logger.warning(line)
            else:
                logger.info(line)
        if out.offer:
            self.publish()

    def publish(self) -> None:
        """Offer the current tick: /clock, then SensorState, whose arrival starts the controllers'
        tick; its tools' topics are held back (``publish_tools``), once per tick. With
        ``truth_for_control`` they go out before SensorState instead, on every offer."""
        if self.viewer is not None:
            self.viewer.sync()
        core = self.core
        t = core.sim_time
        key = (core.episode, core.tick_index(t))
        if self.tools_due is not None and self.tools_key != key:
            self.publish_tools()  # an earlier tick's, never answered nor stepped from (a reset)
        clock = Clock()
        clock.clock = conversions.stamp(t)
        self.pub_clock.publish(clock)
        if key != self.tools_key or self.truth_for_control:  # a late estimator needs the re-offer
            self.tools_key, self.tools_due = key, (t, core.sensor, core.truth)
            if self.truth_for_control:
                self.publish_tools()  # before SensorState, on which the no_se estimator answers
        self.pub_sensor.publish(conversions.sensor_state_msg(core.sensor, t))

    def publish_tools(self) -> None:
        """The held-back tick's ground truth, Imu and JointState, if any is due."""
        if self.tools_due is None:
            return
        t, sensor, truth = self.tools_due
        episode = self.tools_key[0]
        self.tools_due = None
        self.pub_truth.publish(conversions.ground_truth_msg(truth, t, self.core.config.terrain, episode))
        self.pub_imu.publish(conversions.imu_msg(sensor, t))
        self.pub_joints.publish(conversions.joint_state_msg(sensor, t))

    def close(self) -> None:
        self.publish_tools()
        if self.viewer is not None:
            self.viewer.close()
        print(self.core.report(), flush=True)


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
