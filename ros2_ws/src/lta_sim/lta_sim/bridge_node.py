"""The bridge node: the simulated A1 behind the topics a real robot would have.

Publishes SensorState (sigma), sensor_msgs/Imu, sensor_msgs/JointState, SimGroundTruth and
/clock; applies JointCommand (q*, Kp, Kd). Two modes:

- lockstep: the simulation advances one control period only when the command for the last
  published tick has arrived (its header stamp equals that tick's stamp). Deterministic and
  independent of machine load. ``speed`` caps it at a multiple of real time (0: no cap).
- realtime: a wall-clock timer advances the simulation every control period with the latest
  command, like hardware. A watchdog switches to damping (Kp = 0, Kd > 0) when no command has
  arrived for ``watchdog_timeout`` seconds and back when commands resume.

With ``stand_without_commands`` the bridge holds the nominal stand pose itself for as long as no
node publishes joint commands, so the simulator can be run and recorded alone.
"""

from __future__ import annotations

import math
import time

import numpy as np
from lta_msgs.msg import JointCommand, ScriptCommand, SensorState, SimGroundTruth
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from lta_sim import constants, conversions
from lta_sim.backend import MujocoBackend
from lta_sim.inputs import RejectLog, joint_command_problem, stamp_problem
from lta_sim.node_runtime import NodeConfigError, display_problem, latched_qos, reliable_qos, run_node
from lta_sim.terrain import TERRAINS
from lta_sim.tick_node import ModeFollower

MODES = ("lockstep", "realtime")
RELIABLE = reliable_qos()
HEARTBEAT_S = 0.25


class BridgeNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_bridge", **node_options)
        self.terrain = self.declare_parameter("terrain", "flat").value
        self.seed = int(self.declare_parameter("seed", 0).value)
        self.mode = self.declare_parameter("mode", "lockstep").value
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        physics_rate = float(self.declare_parameter("physics_rate", 1.0 / constants.PHYSICS_DT).value)
        self.speed = float(self.declare_parameter("speed", 1.0).value)
        self.watchdog_timeout = float(self.declare_parameter("watchdog_timeout", 0.05).value)
        self.stand_without_commands = bool(self.declare_parameter("stand_without_commands", False).value)
        viewer = bool(self.declare_parameter("viewer", False).value)
        # A line every status_period s of simulated time (0: none) showing that the robot walks.
        self.status_period = float(self.declare_parameter("status_period", 5.0).value)
        # With a command script in the stack, lockstep advances only once the script has announced
        # the next tick's command (lta_sim.conversions.VelocityCommand): a run is then reproducible
        # however late the script player starts or however busy the machine is.
        wait_for_script = bool(self.declare_parameter("wait_for_command_script", False).value)
        self.announced_until = -1.0

        if self.terrain not in TERRAINS:
            raise NodeConfigError(f"unknown terrain '{self.terrain}'; valid: {', '.join(TERRAINS)}")
        if self.mode not in MODES:
            raise NodeConfigError(f"unknown mode '{self.mode}'; valid: {', '.join(MODES)}")
        numbers = {"control_rate": control_rate, "physics_rate": physics_rate, "speed": self.speed,
                   "watchdog_timeout": self.watchdog_timeout, "status_period": self.status_period}
        if not_finite := [name for name, value in numbers.items() if not math.isfinite(value)]:
            raise NodeConfigError(f"{', '.join(not_finite)} must be finite")
        if control_rate <= 0 or physics_rate <= 0:
            raise NodeConfigError(f"rates must be positive (control_rate={control_rate}, physics_rate={physics_rate})")
        decimation = physics_rate / control_rate
        if abs(decimation - round(decimation)) > 1e-9 or round(decimation) < 1:
            raise NodeConfigError(f"physics_rate {physics_rate} is not a multiple of control_rate {control_rate}")
        if self.speed < 0:
            raise NodeConfigError(f"speed must be >= 0, got {self.speed}")
        if self.status_period < 0:
            raise NodeConfigError(f"status_period must be >= 0, got {self.status_period}")
        if viewer and (problem := display_problem()):
            raise NodeConfigError(problem)

        self.backend = MujocoBackend(
            num_envs=1, terrain=self.terrain, seed=self.seed,
            physics_dt=1.0 / physics_rate, decimation=int(round(decimation)),
        )
        self.control_dt = 1.0 / control_rate
        self.episode = 0
        self.command: JointCommand | None = None      # last valid command
        self.pending: JointCommand | None = None      # lockstep: command for the current tick
        self.last_command_wall = None
        self.damping = False
        self.fallen = False
        # Tick statistics, printed at shutdown: sensor-to-command latency, missed ticks, speed.
        self.offered_wall: dict[int, float] = {}
        self.latencies: list[float] = []
        self.ticks = self.missed = 0
        self.started_wall = time.monotonic()
        self.reject = RejectLog(self.get_logger().warning)

        self.pub_sensor = self.create_publisher(SensorState, "/lta/sensor_state", RELIABLE)
        self.pub_imu = self.create_publisher(Imu, "/lta/imu", RELIABLE)
        self.pub_joints = self.create_publisher(JointState, "/lta/joint_states", RELIABLE)
        self.pub_truth = self.create_publisher(SimGroundTruth, "/lta/sim/ground_truth", RELIABLE)
        self.pub_clock = self.create_publisher(Clock, "/clock", RELIABLE)
        self.create_subscription(JointCommand, "/lta/joint_command", self.on_command, RELIABLE)
        self.create_service(Trigger, "/lta/sim/reset", self.on_reset)
        # Whether the script drives is the player's to say (it pauses for teleop).
        self.command_mode = ModeFollower(self, self.reject, wait_for_script, on_change=self.advance_if_fast)
        if wait_for_script:
            self.create_subscription(ScriptCommand, conversions.VelocityCommand.TOPIC_SCRIPT, self.on_announced,
                                     latched_qos(conversions.VelocityCommand.QOS_DEPTH))

        self.sensor, self.truth = self.backend.reset(seed=self.seed, terrain=self.terrain)
        self.viewer = self.open_viewer() if viewer else None
        self.status_from = (self.sim_time, self.truth.base_position[0, :2].copy(), 0.0)  # t, xy, distance
        self.publish()
        if self.mode == "lockstep":
            # Re-offer a tick nobody answered: a controller that started after it was published
            # (DDS discovery) would otherwise wait for it forever.
            self.create_timer(HEARTBEAT_S, self.on_heartbeat)
        period = self.control_dt if self.mode == "realtime" else (self.control_dt / self.speed if self.speed else None)
        if period is not None:
            self.create_timer(period, self.on_timer)
        self.get_logger().info(
            f"A1 on '{self.terrain}' (seed {self.seed}), {self.mode}, control {control_rate:g} Hz, "
            f"physics {physics_rate:g} Hz" + (", holding the stand pose until commands arrive"
                                             if self.stand_without_commands else "")
        )

    # --- time ---------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return float(self.truth.time[0])

    # --- inputs -------------------------------------------------------------------------
    def on_command(self, msg: JointCommand) -> None:
        if problem := joint_command_problem(msg):
            kept = "the last valid command" if self.command is not None else "damping"
            self.reject("/lta/joint_command", problem, f"keeping {kept}")
            return
        self.command = msg
        self.last_command_wall = time.monotonic()
        # Ticks are keyed by integer nanoseconds: float seconds do not survive the stamp round trip.
        offered = self.offered_wall.pop(conversions.nanoseconds(msg.header.stamp), None)
        if offered is not None:
            self.latencies.append(self.last_command_wall - offered)
        if self.mode == "lockstep":
            if abs(conversions.seconds(msg.header.stamp) - self.sim_time) < 0.5 * self.control_dt:
                self.pending = msg
                if self.speed == 0:
                    self.advance_pending()

    def on_announced(self, msg: ScriptCommand) -> None:
        # The bridge reads only the stamp (how far the script has announced); the selector checks the rest.
        if problem := stamp_problem(msg.header.stamp):
            self.reject(conversions.VelocityCommand.TOPIC_SCRIPT, problem, "dropped")
            return
        self.announced_until = max(self.announced_until, conversions.seconds(msg.header.stamp))
        self.advance_if_fast()

    def advance_if_fast(self) -> None:
        """Without a speed cap, step as soon as what lockstep waits for is in."""
        if self.pending is not None and self.speed == 0:
            self.advance_pending()

    def script_ready(self) -> bool:
        """The next tick's scripted command is out, or no script drives the robot now."""
        return not self.command_mode.scripted or self.announced_until >= self.sim_time + 0.5 * self.control_dt

    def advance_pending(self) -> None:
        if self.pending is not None and self.script_ready():
            self.advance(*self.command_target(self.pending))

    def on_reset(self, request, response):
        self.episode += 1
        self.sensor, self.truth = self.backend.reset(seed=self.seed + self.episode, terrain=self.terrain)
        self.command = self.pending = None
        self.fallen = False
        # Time starts again at 0, a new episode for every node (docs/tick_protocol.md): the
        # script announces its ticks afresh, and old ticks' offer times would match new ticks.
        self.announced_until = -1.0
        self.offered_wall.clear()
        self.status_from = (self.sim_time, self.truth.base_position[0, :2].copy(), 0.0)
        self.publish()
        response.success, response.message = True, f"re-spawned (episode {self.episode})"
        self.get_logger().info(response.message)
        return response

    # --- stepping -----------------------------------------------------------------------
    def commanders(self) -> int:
        return self.count_publishers("/lta/joint_command")

    def on_heartbeat(self) -> None:
        if time.monotonic() - self.last_publish_wall > HEARTBEAT_S:
            self.publish()

    def on_timer(self) -> None:
        if self.mode == "lockstep":
            if self.pending is not None:
                self.advance_pending()
            elif self.stand_without_commands and self.commanders() == 0:
                self.advance(*self.stand_target())
            return
        self.advance(*self.realtime_target())

    @staticmethod
    def command_target(msg: JointCommand) -> tuple[np.ndarray, float, float]:
        return np.asarray(msg.position, dtype=float), msg.kp, msg.kd

    @staticmethod
    def stand_target() -> tuple[np.ndarray, float, float]:
        return constants.NOMINAL_Q, constants.KP, constants.KD

    def realtime_target(self) -> tuple[np.ndarray, float, float]:
        """The latest command, the stand pose before any, or damping when commands stop."""
        if self.command is None and self.stand_without_commands:
            return self.stand_target()
        stale = self.last_command_wall is None or time.monotonic() - self.last_command_wall > self.watchdog_timeout
        if stale and not self.damping:
            self.get_logger().warning(f"no JointCommand for {self.watchdog_timeout * 1e3:.0f} ms: damping mode")
        elif not stale and self.damping:
            self.get_logger().info("JointCommand resumed: leaving damping mode")
        self.damping = stale
        if stale:
            return self.sensor.q[0], 0.0, constants.DAMPING_KD
        if abs(conversions.seconds(self.command.header.stamp) - self.sim_time) > 0.5 * self.control_dt:
            self.missed += 1  # the controllers have not answered the last tick in time
        return self.command_target(self.command)

    def advance(self, q: np.ndarray, kp: float, kd: float) -> None:
        """One control period towards joint targets ``q`` with gains ``kp``, ``kd``."""
        self.pending = None
        self.ticks += 1
        self.sensor, self.truth = self.backend.step(
            np.asarray(q, dtype=float)[None], kp=np.array([kp]), kd=np.array([kd]))
        fallen = bool(self.truth.fallen[0])
        if fallen and not self.fallen:
            self.get_logger().warning(
                f"the robot has fallen (base height {self.truth.base_height[0]:.2f} m); "
                "call /lta/sim/reset to re-spawn")
        self.fallen = fallen
        self.log_status()
        self.publish()

    def log_status(self) -> None:
        t0, xy0, distance = self.status_from
        if not self.status_period or self.sim_time - t0 < self.status_period - 1e-9:
            return
        xy = self.truth.base_position[0, :2].copy()
        step = float(np.linalg.norm(xy - xy0))
        self.status_from = (self.sim_time, xy, distance + step)
        self.get_logger().info(
            f"t = {self.sim_time:.1f} s: {step / (self.sim_time - t0):.2f} m/s over the last {self.sim_time - t0:.2g} s, "
            f"{distance + step:.1f} m walked, base height {self.truth.base_height[0]:.2f} m"
            + (", fallen" if self.fallen else ""))

    def open_viewer(self):
        import mujoco
        import mujoco.viewer

        self.view_data = mujoco.MjData(self.backend.model)
        self.backend.fill_data(0, self.view_data)
        return mujoco.viewer.launch_passive(self.backend.model, self.view_data)

    def close(self) -> None:
        if self.viewer is not None:
            self.viewer.close()
        print(self.tick_report(), flush=True)

    def tick_report(self) -> str:
        wall = time.monotonic() - self.started_wall
        line = (f"tick stats: {self.ticks} ticks, {self.missed} missed, real-time factor "
                f"{self.sim_time / wall:.2f}")
        if self.latencies:
            p50, p99 = np.percentile(np.array(self.latencies) * 1e3, [50, 99])
            line += f", sensor-to-command latency p50 {p50:.2f} ms, p99 {p99:.2f} ms"
        return line

    def publish(self) -> None:
        if self.viewer is not None and self.viewer.is_running():
            self.backend.fill_data(0, self.view_data)
            self.viewer.sync()
        self.last_publish_wall = time.monotonic()
        t = self.sim_time
        clock = Clock()
        clock.clock = conversions.stamp(t)
        self.pub_clock.publish(clock)
        self.pub_truth.publish(conversions.ground_truth_msg(self.truth, t, self.terrain, self.episode))
        self.pub_imu.publish(conversions.imu_msg(self.sensor, t))
        self.pub_joints.publish(conversions.joint_state_msg(self.sensor, t))
        # SensorState last: in lockstep its arrival starts the next tick of the controllers.
        self.offered_wall.setdefault(conversions.nanoseconds(clock.clock), self.last_publish_wall)
        if len(self.offered_wall) > 100:  # ticks nobody answered
            self.offered_wall.pop(min(self.offered_wall))
        self.pub_sensor.publish(conversions.sensor_state_msg(self.sensor, t))


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
