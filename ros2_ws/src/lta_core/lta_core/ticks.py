"""The lockstep tick protocol of every tick-driven node, without ROS (docs/tick_protocol.md).

Ticks are integer nanoseconds (``conversions.nanoseconds`` of a header stamp): every message of
a tick carries the bridge's stamp, copied, so equal ticks compare equal exactly.

- ``TickClock``: the bridge's clock as a node hears it on /clock: the tick it offered, and the
  episode (the clock going back, a ``/lta/sim/reset``, starts a new one).
- ``TickProtocol``: what a node does with a message of a tick: compute it (once every part of the
  tick is in), answer it again with the last answer (a re-offered tick), wait, or drop it.
- ``CommandMode``: whether a command script or the latest /cmd_vel (teleop) drives the ticks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# Ticks behind the bridge's clock still answered. In lockstep none ever is (the bridge waits for
# every answer); in real time the bridge does not wait, and an answer up to 50 ms late (the
# watchdog's default) is still the newest command it can get.
LATE_TICKS = 5

SCRIPT, TELEOP = "script", "teleop"


class TickClock:
    """The tick the bridge offered last (None before its first /clock) and the episode number."""

    def __init__(self, dt_ns: int, late_ticks: int = LATE_TICKS) -> None:
        self.dt, self.late = dt_ns, late_ticks
        self.offered: int | None = None
        self.episode = 0

    def on_clock(self, t: int) -> bool:
        """The bridge offers tick ``t``; True when that starts a new episode (its clock went back)."""
        new_episode = self.offered is not None and t < self.offered
        self.episode += new_episode
        self.offered = t
        return new_episode

    def window_problem(self, t: int) -> str | None:
        """Why tick ``t`` is neither the offered tick, nor the one after it, nor a recent late one
        (fixed words); None when it is one of them (each within half a tick, the bridge's own
        tolerance)."""
        if self.offered is None:
            return "no /clock from the bridge yet"
        ahead = (t - self.offered) / self.dt
        if ahead >= 1.5:
            return "ahead of the bridge's clock"
        if ahead <= -self.late - 0.5:
            return "behind the bridge's clock"
        return None


@dataclass(frozen=True)
class Step:
    """What a node does with one message: ``inputs`` (part -> message) to compute the tick from,
    ``replay`` the last answer again, or ``drop`` it for the reason given; nothing to do when all
    are empty (a part of a tick that is not complete yet, or a repeat already answered)."""

    inputs: dict = field(default_factory=dict)
    replay: object = None
    drop: str = ""


class TickProtocol:
    """One node's side of the protocol: the bridge's clock, the tick it answered last and that
    answer, and the parts of the ticks not complete yet (at most the window's ticks).

    ``parts`` name the messages a tick needs (``("sensor",)``, ``("state", "reference")``); a
    repeat of the answered tick is answered again when its ``replay_on`` part comes back, so a
    re-offered tick is answered once per re-offer and no filter or clock advances twice.
    """

    def __init__(self, dt_ns: int, parts: tuple[str, ...], replay_on: str | None = None,
                 late_ticks: int = LATE_TICKS) -> None:
        self.clock = TickClock(dt_ns, late_ticks)
        self.parts, self.replay_on = parts, replay_on or parts[0]
        self.answered_tick: int | None = None
        self.answer = None
        self.pending: dict[int, dict[str, object]] = {}

    def on_clock(self, t: int) -> bool:
        """The bridge offers tick ``t``; True on a new episode, which forgets every tick before."""
        new_episode = self.clock.on_clock(t)
        if new_episode:
            self.answered_tick = self.answer = None
            self.pending.clear()
        for old in [k for k in self.pending if self.clock.window_problem(k)]:
            del self.pending[old]  # the bridge has moved on: that tick will not complete
        return new_episode

    def receive(self, t: int, part: str, msg) -> Step:
        """The ``part`` of tick ``t`` has arrived as ``msg``."""
        if problem := self.clock.window_problem(t):
            return Step(drop=problem)
        if self.answered_tick is not None and t <= self.answered_tick:
            if t < self.answered_tick:
                return Step(drop="a tick before the one already answered")
            return Step(replay=self.answer) if part == self.replay_on else Step()
        if len(self.parts) == 1:
            return Step(inputs={part: msg})
        tick = self.pending.setdefault(t, {})
        tick[part] = msg
        if len(tick) < len(self.parts):
            return Step()
        for done in [k for k in self.pending if k <= t]:
            del self.pending[done]
        return Step(inputs=tick)

    def answered(self, t: int, answer) -> None:
        """The node answered tick ``t`` with ``answer`` (the message it published)."""
        self.answered_tick, self.answer = t, answer


class CommandMode:
    """Whether a command script drives the ticks (``SCRIPT``) or the latest /cmd_vel (``TELEOP``).

    The script player decides (``decide``): only it can tell another /cmd_vel publisher from
    itself. It announces the mode; the bridge and the selector follow the announcement, so the
    three never disagree about who drives a tick. A stack without a script is always teleop.
    """

    def __init__(self, script_in_stack: bool) -> None:
        self.mode = SCRIPT if script_in_stack else TELEOP

    @staticmethod
    def decide(other_cmd_vel_publishers: int) -> str:
        return TELEOP if other_cmd_vel_publishers > 0 else SCRIPT

    @property
    def scripted(self) -> bool:
        return self.mode == SCRIPT

    def on_announced(self, mode: str) -> bool:
        """Follow the player's announcement; False (and the mode kept) when it names no mode."""
        if mode not in (SCRIPT, TELEOP):
            return False
        self.mode = mode
        return True
