"""BridgeCore on the fake backend, no ROS: lockstep pacing, the script's wait, the heartbeat, the
real-time watchdog and damping, the stand pose, resets, falls, status lines, the second commander
and the tick statistics. Time is a hand-moved clock."""

from __future__ import annotations

import numpy as np
import pytest

from lta_core import constants as C
from lta_sim.bridge import HEARTBEAT_S, BridgeConfig, BridgeCore, Output
from lta_core.inputs import JointTargets
from lta_core.ros.testing import FakeBackend

DT = C.CONTROL_DT
WALK = JointTargets(C.NOMINAL_Q + 0.1, 30.0, 1.5)  # a command unlike the stand pose and damping


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def make(**config) -> tuple[BridgeCore, FakeBackend, Clock]:
    backend, clock = FakeBackend(), Clock()
    return BridgeCore(backend, BridgeConfig(**config), clock=clock), backend, clock


def not_asked() -> int:
    raise AssertionError("the publishers were counted although the answer did not matter")


def applied(backend: FakeBackend) -> tuple[np.ndarray, float, float]:
    """The targets and gains of robot 0 in the backend's last step."""
    q, kp, kd = backend.steps[-1]
    assert (kp[0] == kp[0, 0]).all() and (kd[0] == kd[0, 0]).all()
    return q[0], kp[0, 0], kd[0, 0]


def test_lockstep_without_a_cap_steps_once_per_command_for_the_offered_tick():
    core, backend, _ = make(speed=0.0)
    assert core.timer_period is None and core.heartbeat
    assert core.on_command(DT, WALK) == Output()  # for the next tick, not the offered one
    assert not backend.steps
    assert core.on_command(0.0, WALK).offer
    assert core.sim_time == pytest.approx(DT) and core.ticks == 1
    q, kp, kd = applied(backend)
    np.testing.assert_array_equal(q, WALK.position)
    assert (kp, kd) == (30.0, 1.5)
    assert core.on_command(0.0, WALK) == Output()  # the old tick's command once more
    assert core.on_command(DT * 1.4, WALK).offer  # within half a tick of the offered one
    assert len(backend.steps) == 2


def test_lockstep_with_a_speed_cap_steps_the_pending_command_on_the_timer():
    core, backend, _ = make(speed=2.0)
    assert core.timer_period == pytest.approx(DT / 2)
    assert core.on_command(0.0, WALK) == Output() and not backend.steps
    assert core.on_timer(not_asked).offer and len(backend.steps) == 1
    assert core.on_timer(not_asked) == Output() and len(backend.steps) == 1  # nothing pending


def test_lockstep_waits_for_the_script_to_announce_the_next_tick_until_teleop():
    core, _, _ = make(speed=0.0, wait_for_script=True)
    core.on_announced(0.0)
    assert core.on_command(0.0, WALK) == Output()  # held: tick 1's command is not announced
    assert core.on_announced(DT).offer and core.ticks == 1
    assert core.on_command(DT, WALK) == Output() and core.ticks == 1
    assert core.on_mode(scripted=False).offer and core.ticks == 2  # teleop releases the held tick
    assert core.on_command(2 * DT, WALK).offer  # and no longer waits for the script


def test_an_extra_lockstep_condition_holds_commands_and_the_stand_pose():
    gate = [False]
    core = BridgeCore(FakeBackend(), BridgeConfig(speed=0.0), clock=Clock(), may_step=lambda: gate[0])
    assert core.on_command(0.0, WALK) == Output() and core.ticks == 0
    gate[0] = True
    assert core.retry().offer and core.ticks == 1
    standing = BridgeCore(FakeBackend(), BridgeConfig(speed=1.0, stand_without_commands=True), clock=Clock(),
                          may_step=lambda: gate[0])
    gate[0] = False
    assert standing.on_timer(lambda: 0) == Output()
    gate[0] = True
    assert standing.on_timer(lambda: 0).offer


def test_without_commands_the_bridge_holds_the_stand_pose_while_nobody_publishes_them():
    core, backend, _ = make(speed=1.0, stand_without_commands=True)
    assert core.on_timer(lambda: 0).offer
    q, kp, kd = applied(backend)
    np.testing.assert_array_equal(q, C.NOMINAL_Q)
    assert (kp, kd) == (C.KP, C.KD)
    assert core.on_timer(lambda: 1) == Output() and len(backend.steps) == 1  # a controller: wait for it
    realtime, backend, _ = make(mode="realtime", stand_without_commands=True)
    assert realtime.on_timer(not_asked).lines == []  # the stand pose, not damping, before any command
    np.testing.assert_array_equal(applied(backend)[0], C.NOMINAL_Q)


def test_a_tick_nobody_answered_is_re_offered_after_the_heartbeat_period():
    core, _, clock = make()
    clock.t += 0.9 * HEARTBEAT_S
    assert core.on_heartbeat() == Output()
    clock.t += 0.2 * HEARTBEAT_S
    assert core.on_heartbeat().offer
    clock.t += 0.9 * HEARTBEAT_S
    assert core.on_heartbeat() == Output()  # counted from the re-offer
    assert core.ticks == 0 and core.sim_time == 0.0


def test_realtime_damps_after_the_watchdog_timeout_and_recovers_one_line_each_way():
    core, backend, clock = make(mode="realtime", watchdog_timeout=0.05)
    assert core.timer_period == DT and not core.heartbeat
    q_before = core.sensor.q[0].copy()
    assert core.on_timer(not_asked).lines == [("warning", "no JointCommand for 50 ms: damping mode")]
    q, kp, kd = applied(backend)
    np.testing.assert_array_equal(q, q_before)  # damping holds no pose: Kp = 0 at the measured q
    assert (kp, kd) == (0.0, C.DAMPING_KD)
    assert core.on_timer(not_asked).lines == []  # still damping: no second line
    core.on_command(core.sim_time, WALK)
    assert core.on_timer(not_asked).lines == [("info", "JointCommand resumed: leaving damping mode")]
    assert applied(backend)[1:] == (30.0, 1.5)
    clock.t += 0.04
    assert core.on_timer(not_asked).lines == [] and applied(backend)[1:] == (30.0, 1.5)  # the last command holds
    clock.t += 0.02  # 60 ms since the command
    assert core.on_timer(not_asked).lines == [("warning", "no JointCommand for 50 ms: damping mode")]
    assert applied(backend)[1:] == (0.0, C.DAMPING_KD)


def test_realtime_counts_the_ticks_whose_command_did_not_come_in_time():
    core, _, _ = make(mode="realtime")
    core.on_command(0.0, WALK)
    core.on_timer(not_asked)
    assert core.missed == 0  # tick 0 answered
    core.on_timer(not_asked)
    assert core.missed == 1  # tick 1 not: its step used tick 0's command


def test_a_reset_is_a_new_episode_with_the_next_seed_and_forgets_the_old_one():
    core, backend, _ = make(mode="realtime", seed=5, terrain="h2")
    assert backend.resets[-1] == {"seed": 5, "terrain": "h2", "env_ids": None}
    core.on_command(0.0, WALK)
    core.on_timer(not_asked)
    assert core.reset().offer
    assert backend.resets[-1] == {"seed": 6, "terrain": "h2", "env_ids": None}
    assert core.episode == 1 and core.sim_time == 0.0 and core.command is None
    # The old episode's command does not drive the new one: damping until a command comes.
    assert core.on_timer(not_asked).lines == [("warning", "no JointCommand for 50 ms: damping mode")]


def test_a_fall_is_reported_once():
    core, backend, _ = make(speed=0.0)
    backend.set_base_height(0, 0.05)
    assert core.on_command(0.0, WALK).lines == [
        ("warning", "the robot has fallen (base height 0.05 m); call /lta/sim/reset to re-spawn")]
    assert core.on_command(DT, WALK).lines == []


def test_status_lines_report_speed_and_distance_every_period_of_simulated_time():
    core, backend, _ = make(speed=0.0, status_period=1.0)
    backend.push(0, np.array([[0.5, 0.0, 0.0]]))
    lines = []
    for _ in range(200):
        lines += core.on_command(core.sim_time, WALK).lines
    assert lines == [("info", "t = 1.0 s: 0.50 m/s over the last 1 s, 0.5 m walked, base height 0.31 m"),
                     ("info", "t = 2.0 s: 0.50 m/s over the last 1 s, 1.0 m walked, base height 0.31 m")]


def test_a_second_publisher_of_joint_commands_is_reported_once_when_it_appears():
    core, _, _ = make()
    asked = []

    def source() -> str:
        asked.append(1)
        return "published by /lta_locomotion, /rogue"

    line = ("warning", "2 publishers on /lta/joint_command (published by /lta_locomotion, /rogue): "
                       "the bridge applies whichever command comes last for a tick")
    assert core.on_commanders(1, source) == Output()
    assert core.on_commanders(2, source).lines == [line]
    assert core.on_commanders(2, source) == Output() and core.on_commanders(3, source) == Output()
    assert core.on_commanders(1, source) == Output()
    assert core.on_commanders(2, source).lines == [line]  # a new second one
    assert len(asked) == 2  # the graph is asked only for a line that is logged


def test_the_report_gives_ticks_missed_speed_and_sensor_to_command_latency():
    core, _, clock = make(speed=0.0)
    for k in range(4):  # tick k is answered (k + 1) * 2 ms after it was offered
        clock.t += 0.002 * (k + 1)
        core.on_command(core.sim_time, WALK)
    clock.t = 100.08  # 0.04 s simulated in 0.08 s
    assert core.report() == ("tick stats: 4 ticks, 0 missed, real-time factor 0.50, "
                             "sensor-to-command latency p50 5.00 ms, p99 7.94 ms")


@pytest.mark.parametrize("config, message", [
    ({"mode": "turbo"}, "unknown mode 'turbo'; valid: lockstep, realtime"),
    ({"speed": float("nan")}, "speed must be finite"),
    ({"speed": -1.0}, "speed must be >= 0, got -1.0"),
    ({"watchdog_timeout": -0.1}, "watchdog_timeout must be >= 0, got -0.1"),
    ({"status_period": float("inf")}, "status_period must be finite"),
])
def test_bad_parameters_are_refused_with_their_name(config, message):
    with pytest.raises(ValueError) as error:
        BridgeConfig(**config)
    assert str(error.value) == message
