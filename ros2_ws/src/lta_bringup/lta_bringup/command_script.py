"""The command-script player: a time series of velocity commands and gait overrides on sim time.

A script is a YAML list (or a CSV with a header row) of entries ``{t, vx, vy, wz, gait}``; each
holds from its time ``t`` [s] on and fields left out keep their previous value. ``gait`` is a
gait name or ``auto``. The format lives in ``lta_policies.commands``, which the training env
replays too. Every tick's command and gait go out ahead of time as lta_msgs/ScriptCommand
(latched, stamped with their tick) to the gait selector, and the lockstep bridge waits for them,
so a run is reproducible; /cmd_vel carries the current command for tools and recordings.
The player alone decides whether the script drives (it pauses while another node publishes
/cmd_vel) and announces it on /lta/command_mode; a reset of the bridge (its clock going back)
plays the script again from its start. With ``end_run`` the player ends the run when the
script ends (its last entry's time, in simulated time), so a scripted run's length does not
depend on how fast the machine is.
"""

from __future__ import annotations

from pathlib import Path

from geometry_msgs.msg import Twist
from lta_msgs.msg import GaitCommand, ScriptCommand
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from lta_bgs.gaits import NAMES
from lta_policies.commands import load_script, step_at
from lta_core import constants, topics
from lta_core.ros import conversions
from lta_core.inputs import RejectLog, stamp_problem
from lta_core.ros.node_runtime import FINISHED_LINE, NodeConfigError, qos_for, reliable_qos, run_node
from lta_core.ticks import SCRIPT, CommandMode, TickClock

DEMO = Path(__file__).parent / "data" / "demo.yaml"
LOOKAHEAD_S = 1.0
RELIABLE = reliable_qos()


class CommandScriptNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("lta_command_script", **node_options)
        path = Path(self.declare_parameter("script", str(DEMO)).value)
        control_rate = float(self.declare_parameter("control_rate", 1.0 / constants.CONTROL_DT).value)
        self.end_run = bool(self.declare_parameter("end_run", False).value)
        self.finished = False
        if control_rate <= 0:
            raise NodeConfigError(f"control_rate must be positive, got {control_rate}")
        self.control_dt = 1.0 / control_rate
        try:
            self.steps = load_script(path)
        except ValueError as error:
            raise NodeConfigError(str(error)) from error
        self.gait: int | None = None
        self.mode: str | None = None  # as last announced
        self.clock = TickClock(int(round(self.control_dt * 1e9)))
        self.reject = RejectLog(self.get_logger().warning)
        self.pub_cmd = self.create_publisher(Twist, topics.CMD_VEL, RELIABLE)
        self.pub_script = self.create_publisher(ScriptCommand, topics.SCRIPT_COMMAND,
                                                qos_for(topics.SCRIPT_COMMAND))
        self.pub_mode = self.create_publisher(String, topics.COMMAND_MODE, qos_for(topics.COMMAND_MODE))
        self.next_tick = 0  # index of the first tick no stamped command has gone out for
        self.create_subscription(Clock, topics.CLOCK, self.on_clock, RELIABLE)
        self.get_logger().info(f"playing {path} ({self.steps[-1].t:g} s)")

    def on_clock(self, msg: Clock) -> None:
        if problem := stamp_problem(msg.clock):
            self.reject(topics.CLOCK, problem, "dropped")
            return
        if self.clock.on_clock(conversions.nanoseconds(msg.clock)):
            self.get_logger().info("the bridge was reset: playing the script from its start")
            self.next_tick, self.gait = 0, None
        # count_publishers counts this node's own /cmd_vel publisher too.
        mode = CommandMode.decide(self.count_publishers(topics.CMD_VEL) - 1)
        if mode != self.mode:
            if self.mode is not None:
                self.get_logger().info("script resumed: no other /cmd_vel publisher" if mode == SCRIPT
                                       else "another node publishes /cmd_vel: following it, script paused")
            self.mode = mode
            self.pub_mode.publish(String(data=mode))
        if mode != SCRIPT:
            return
        t = conversions.seconds(msg.clock)
        if self.end_run and not self.finished and t >= self.steps[-1].t:
            self.finished = True
            self.get_logger().info(f"script ended at t = {t:g} s of simulated time")
            print(FINISHED_LINE, flush=True)
        step = step_at(self.steps, t)
        self.pub_cmd.publish(conversions.twist_msg(step.vx, step.vy, step.wz))
        # The script is known in advance: send each tick's command once, LOOKAHEAD_S ahead, so a
        # busy machine cannot make a node meet a tick before its command (see VelocityCommand).
        # Ticks already past (the script was paused for teleop) are never asked for again.
        first = max(self.next_tick, int(round(t / self.control_dt)))
        last = int(round((t + LOOKAHEAD_S) / self.control_dt))
        for k in range(first, last + 1):
            tick = k * self.control_dt
            step_k = step_at(self.steps, tick)
            command = ScriptCommand(velocity_command=[step_k.vx, step_k.vy, step_k.wz], gait=step_k.gait)
            command.header.stamp = conversions.stamp(tick)
            self.pub_script.publish(command)
        self.next_tick = max(self.next_tick, last + 1)
        if step.gait != self.gait:
            self.gait = step.gait
            self.get_logger().info(f"t = {step.t:g} s: v = ({step.vx:g}, {step.vy:g}, {step.wz:g}), "
                                   f"gait {'auto' if step.gait == GaitCommand.AUTO else NAMES[step.gait]}")


def main(args: list[str] | None = None) -> int:
    return run_node(CommandScriptNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
