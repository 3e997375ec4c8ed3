"""Teleop's key handling: values, limits, stop, gaits and AUTO."""

from lta_bringup.teleop import AUTO, LIMITS, TeleopState, apply_key, describe
from lta_msgs.msg import GaitCommand


def press(keys: str, state: TeleopState = TeleopState()) -> TeleopState:
    for key in keys:
        state = apply_key(state, key, 0.1)
    return state


def test_keys_move_stop_and_choose_gaits():
    s = press("wwwaqq")
    assert (s.vx, s.vy, s.wz) == (0.3, 0.1, 0.2)
    stopped = press(" ", s)
    assert (stopped.vx, stopped.vy, stopped.wz) == (0.0, 0.0, 0.0)
    assert press("3", s).gait == 3 and press("3x", s).gait == AUTO == GaitCommand.AUTO
    assert press("9z?", s) == s  # no such gait, unknown keys: nothing changes
    assert press("\x1b").quit


def test_commands_stay_within_the_scheduler_limits():
    s = press("w" * 40 + "e" * 40)
    assert s.vx == LIMITS["vx"] and s.wz == -LIMITS["wz"]
    assert "v_x +2.50 m/s" in describe(s) and "gait AUTO" in describe(s)
