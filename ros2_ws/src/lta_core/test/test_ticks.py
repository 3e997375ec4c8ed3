"""The tick protocol's core (``lta_core.ticks``): the bridge's clock, episodes, re-offers, drops."""

from __future__ import annotations

from lta_core.ticks import LATE_TICKS, SCRIPT, TELEOP, CommandMode, TickClock, TickProtocol

DT = 10_000_000  # 10 ms in ns


def tick(k: int) -> int:
    return k * DT


def test_the_clock_admits_the_offered_tick_the_one_after_and_recent_late_ones_only():
    clock = TickClock(DT)
    assert clock.window_problem(tick(0)) == "no /clock from the bridge yet"
    assert not clock.on_clock(tick(10))
    assert clock.window_problem(tick(10)) is None
    assert clock.window_problem(tick(11)) is None
    assert clock.window_problem(tick(12)) == "ahead of the bridge's clock"
    assert clock.window_problem(tick(10) + 10**15) == "ahead of the bridge's clock"  # 1e6 s
    assert clock.window_problem(tick(10 - LATE_TICKS)) is None
    assert clock.window_problem(tick(10 - LATE_TICKS - 1)) == "behind the bridge's clock"
    # Half a tick either way, the bridge's own tolerance: its stamps are MuJoCo's summed time.
    assert clock.window_problem(tick(11) + DT // 2 - 1) is None
    assert clock.window_problem(tick(11) + DT // 2) == "ahead of the bridge's clock"


def test_the_clock_going_back_starts_a_new_episode_and_a_repeat_does_not():
    clock = TickClock(DT)
    assert not clock.on_clock(tick(0))  # the first clock is no new episode
    assert not clock.on_clock(tick(1))
    assert not clock.on_clock(tick(1))  # a re-offer
    assert clock.on_clock(tick(0)) and clock.episode == 1
    assert not clock.on_clock(tick(1)) and clock.episode == 1


def test_a_tick_is_computed_once_and_a_re_offer_is_answered_with_the_last_answer():
    protocol = TickProtocol(DT, ("sensor",))
    protocol.on_clock(tick(3))
    assert protocol.receive(tick(3), "sensor", "s3").inputs == {"sensor": "s3"}
    protocol.answered(tick(3), "answer 3")
    step = protocol.receive(tick(3), "sensor", "s3 again")
    assert step.replay == "answer 3" and not step.inputs  # nothing advances twice
    assert protocol.receive(tick(4), "sensor", "s4").inputs == {"sensor": "s4"}  # before its /clock
    protocol.answered(tick(4), "answer 4")
    protocol.on_clock(tick(4))
    assert protocol.receive(tick(3), "sensor", "s3").drop == "a tick before the one already answered"


def test_a_joined_tick_completes_in_either_order_and_replays_on_its_replay_part():
    protocol = TickProtocol(DT, ("state", "reference"), replay_on="reference")
    protocol.on_clock(tick(0))
    assert protocol.receive(tick(0), "reference", "r0").inputs == {}
    assert protocol.receive(tick(0), "state", "x0").inputs == {"state": "x0", "reference": "r0"}
    protocol.answered(tick(0), "command 0")
    assert protocol.receive(tick(0), "state", "x0").replay is None  # once per re-offer, not per part
    assert protocol.receive(tick(0), "reference", "r0").replay == "command 0"
    protocol.on_clock(tick(1))
    assert protocol.receive(tick(1), "state", "x1").inputs == {}
    assert protocol.receive(tick(1), "reference", "r1").inputs == {"state": "x1", "reference": "r1"}
    assert protocol.pending == {}


def test_future_stamps_never_enter_and_the_join_stays_within_the_window():
    """Issue 16: one message 1e6 s ahead, or 20 future-stamped ones, used to stop the chain."""
    protocol = TickProtocol(DT, ("state", "gait"))
    protocol.on_clock(tick(5))
    assert protocol.receive(tick(5) + 10**15, "state", "bad").drop == "ahead of the bridge's clock"
    drops = [protocol.receive(tick(5 + k), "gait", f"bad {k}").drop for k in range(1, 21)]
    assert drops[0] == "" and all(d == "ahead of the bridge's clock" for d in drops[1:])
    assert set(protocol.pending) == {tick(6)}  # the one after the offered tick, nothing further
    assert protocol.receive(tick(5), "gait", "g5").inputs == {}
    assert protocol.receive(tick(5), "state", "x5").inputs == {"state": "x5", "gait": "g5"}  # unharmed
    protocol.answered(tick(5), "reference 5")
    for k in range(6, 6 + LATE_TICKS + 2):
        protocol.on_clock(tick(k))
    assert protocol.pending == {}  # tick 6 never completed and has left the window


def test_a_new_episode_forgets_the_last_ones_answer_and_pending_parts():
    protocol = TickProtocol(DT, ("state", "gait"))
    protocol.on_clock(tick(500))
    protocol.receive(tick(500), "gait", "g")
    protocol.receive(tick(500), "state", "x")
    protocol.answered(tick(500), "reference 500")
    protocol.receive(tick(501), "gait", "g501")
    assert protocol.receive(tick(0), "state", "x0").drop == "behind the bridge's clock"  # before its /clock
    assert protocol.on_clock(tick(0))
    assert protocol.pending == {} and protocol.answer is None
    assert protocol.receive(tick(0), "gait", "g0").inputs == {}
    assert protocol.receive(tick(0), "state", "x0").inputs == {"state": "x0", "gait": "g0"}


def test_the_command_mode_is_teleop_when_another_node_publishes_cmd_vel():
    assert CommandMode.decide(0) == SCRIPT and CommandMode.decide(2) == TELEOP
    mode = CommandMode(script_in_stack=True)
    assert mode.scripted
    assert mode.on_announced(TELEOP) and not mode.scripted
    assert not mode.on_announced("joystick") and mode.mode == TELEOP
    assert not CommandMode(script_in_stack=False).scripted
