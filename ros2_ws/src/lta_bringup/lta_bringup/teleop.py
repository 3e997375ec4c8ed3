"""Keyboard teleop for the LTA stack: /cmd_vel and gait overrides.

    python -m lta_bringup.teleop                 # keyboard, in a terminal
    python -m lta_bringup.teleop --script FILE   # play a command script instead (YAML or CSV)

Keys: w/s forward/back, a/d left/right, q/e turn left/right (steps of --step), space stop,
0-7 force a gait (0 stand, 1 trot, 2 run, 3 bound, 4 pronk, 5 limp, 6 amble, 7 hop), x AUTO
(hand the gait back to the selector), Esc or Ctrl-C quit. The current command is shown on screen
and published at 20 Hz. Start the stack with `python -m lta_bringup.run sim --teleop`.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace

from lta_bgs.gaits import AUTO, NAMES, NUM_GAITS
from lta_bgs.scheduler import BGSParams
from lta_core import topics

PUBLISH_HZ = 20.0


@dataclass(frozen=True)
class TeleopState:
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    gait: int = AUTO
    quit: bool = False


MOTION_KEYS = {"w": ("vx", 1), "s": ("vx", -1), "a": ("vy", 1), "d": ("vy", -1), "q": ("wz", 1), "e": ("wz", -1)}
LIMITS = dict(zip(("vx", "vy", "wz"), BGSParams().max_command))  # the gait scheduler's command limits


def apply_key(state: TeleopState, key: str, step: float) -> TeleopState:
    """The state after one key press; unknown keys change nothing."""
    if key in MOTION_KEYS:
        field, sign = MOTION_KEYS[key]
        value = round(getattr(state, field) + sign * step, 3)
        return replace(state, **{field: max(-LIMITS[field], min(LIMITS[field], value))})
    if key == " ":
        return replace(state, vx=0.0, vy=0.0, wz=0.0)
    if key.isdigit() and int(key) < NUM_GAITS:
        return replace(state, gait=int(key))
    if key == "x":
        return replace(state, gait=AUTO)
    if key in ("\x1b", "\x03"):
        return replace(state, quit=True)
    return state


def describe(state: TeleopState) -> str:
    gait = "AUTO (selector)" if state.gait == AUTO else NAMES[state.gait]
    return f"v_x {state.vx:+.2f} m/s   v_y {state.vy:+.2f} m/s   ω_z {state.wz:+.2f} rad/s   gait {gait}"


def run_keyboard(step: float) -> int:
    import curses

    import rclpy
    from geometry_msgs.msg import Twist
    from lta_msgs.msg import GaitCommand

    from lta_core.ros.conversions import twist_msg
    from lta_core.ros.node_runtime import apply_discovery_defaults, reliable_qos

    apply_discovery_defaults()
    rclpy.init()
    node = rclpy.create_node("lta_teleop")
    pub_cmd = node.create_publisher(Twist, topics.CMD_VEL, reliable_qos())
    pub_gait = node.create_publisher(GaitCommand, topics.GAIT_OVERRIDE, reliable_qos())

    def loop(screen) -> None:
        curses.curs_set(0)
        screen.timeout(int(1000 / PUBLISH_HZ))
        state = TeleopState()
        while not state.quit:
            screen.erase()
            screen.addstr(0, 0, "LTA teleop: w/s a/d q/e move, space stop, 0-7 gait, x AUTO, Esc quit")
            screen.addstr(2, 0, describe(state))
            screen.refresh()
            code = screen.getch()
            if code != -1:
                new = apply_key(state, chr(code) if code < 256 else "", step)
                if new.gait != state.gait:
                    pub_gait.publish(GaitCommand(gait=new.gait, source=GaitCommand.SOURCE_OVERRIDE))
                state = new
            pub_cmd.publish(twist_msg(state.vx, state.vy, state.wz))
            rclpy.spin_once(node, timeout_sec=0)
        pub_cmd.publish(Twist())  # leave the robot with a stop command

    try:
        curses.wrapper(loop)
    except KeyboardInterrupt:
        pub_cmd.publish(Twist())
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_bringup.teleop", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--script", help="play this command script (on sim time) instead of the keyboard")
    parser.add_argument("--step", type=float, default=0.1, help="velocity change per key press (default: 0.1)")
    args = parser.parse_args(argv)
    if args.script:
        from lta_bringup.command_script import main as play

        return play(["--ros-args", "-p", f"script:={args.script}"])
    if not sys.stdin.isatty():
        parser.error("keyboard teleop needs a terminal; use --script FILE to play commands without one")
    return run_keyboard(args.step)


if __name__ == "__main__":
    raise SystemExit(main())
