"""The bridge's decisions, without ROS: when the robot steps and towards which targets.

``BridgeCore`` drives one robot of an injected ``Backend`` (docs/backend.md). Its shell,
``lta_sim.bridge_node``, turns messages into calls and the returned ``Output`` into messages and
log lines. Time comes from an injected ``clock`` (wall seconds, ``time.monotonic``), so tests
replace it. Two modes:

- lockstep: one control period per JointCommand stamped with the offered tick; ``speed`` caps
  the rate at a multiple of real time (0: step as soon as the command is in). With a command
  script driving, a tick also waits until the script has announced the next tick's command.
  A tick nobody answered is re-offered every ``HEARTBEAT_S``.
- realtime: the shell's timer steps every control period with the latest command; after
  ``watchdog_timeout`` without one, damping (Kp = 0, Kd = DAMPING_KD), one line each way.

``stand_without_commands``: hold NOMINAL_Q under KP, KD while nobody commands the joints.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lta_core import constants
from lta_core.backend_interface import Backend
from lta_core.inputs import JointTargets

LOCKSTEP, REALTIME = "lockstep", "realtime"
MODES = (LOCKSTEP, REALTIME)
HEARTBEAT_S = 0.25     # re-offer a tick nobody answered after this long [s]
OFFERS_KEPT = 100      # offer times kept for the latency statistics (ticks nobody answered drop out)
STAND = JointTargets(constants.NOMINAL_Q, constants.KP, constants.KD)


@dataclass(frozen=True)
class BridgeConfig:
    """The bridge's parameters (the node's, less the backend's); checked on construction."""

    mode: str = LOCKSTEP
    speed: float = 1.0               # lockstep: at most this multiple of real time; 0: no cap
    watchdog_timeout: float = 0.05   # realtime: damping after this long without a command [s]
    stand_without_commands: bool = False
    wait_for_script: bool = False    # a command script is in the stack (lockstep waits for it)
    status_period: float = 5.0       # a status line every this many simulated seconds; 0: none
    terrain: str = "flat"            # passed to every reset
    seed: int = 0                    # episode k spawns with seed + k

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown mode '{self.mode}'; valid: {', '.join(MODES)}")
        numbers = {"speed": self.speed, "watchdog_timeout": self.watchdog_timeout,
                   "status_period": self.status_period}
        if not_finite := [name for name, value in numbers.items() if not math.isfinite(value)]:
            raise ValueError(f"{', '.join(not_finite)} must be finite")
        for name, value in numbers.items():
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")


@dataclass
class Output:
    """What the shell does after a call: offer the current tick (publish it) and log ``lines``,
    each (level, text) with level "info" or "warning"."""

    offer: bool = False
    lines: list[tuple[str, str]] = field(default_factory=list)


class BridgeCore:
    """One robot (robot 0 of ``backend``) stepped by lockstep or real-time rules. Spawns it on
    construction: the shell offers tick 0 then."""

    def __init__(self, backend: Backend, config: BridgeConfig, clock: Callable[[], float] = time.monotonic,
                 may_step: Callable[[], bool] = lambda: True,
                 before_step: Callable[[], None] = lambda: None) -> None:
        """``may_step()``: one more lockstep condition, asked before every lockstep step (a command
        or the stand pose); while False the tick waits, its command pending, until ``retry`` or
        the timer finds it True (``lta_bringup.recorded_bridge`` waits for the recorder so).
        ``before_step()`` is called before every step, while the offered tick is still current
        (the shell sends what it held back of that tick)."""
        self.backend, self.config, self.clock, self.may_step = backend, config, clock, may_step
        self.before_step = before_step
        self.dt = backend.control_dt
        self.scripted = config.wait_for_script   # the script drives until the player says teleop
        self.ticks = self.missed = 0
        self.latencies: list[float] = []         # sensor-to-command, wall seconds
        self.started = clock()
        self.damping = False
        self.several_commanders = False
        self.episode = -1
        self.reset()

    # --- state --------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return float(self.truth.time[0])

    @property
    def timer_period(self) -> float | None:
        """How often the shell calls ``on_timer`` [wall s]; None: never (lockstep, no cap)."""
        if self.config.mode == REALTIME:
            return self.dt
        return self.dt / self.config.speed if self.config.speed else None

    @property
    def heartbeat(self) -> bool:
        """Whether the shell calls ``on_heartbeat`` (every HEARTBEAT_S): lockstep only."""
        return self.config.mode == LOCKSTEP

    # --- events -------------------------------------------------------------------------
    def reset(self) -> Output:
        """A new episode: the robot re-spawned (seed + episode), time back to 0; every command,
        announcement and offer time of the old episode forgotten (docs/tick_protocol.md)."""
        self.episode += 1
        self.sensor, self.truth = self.backend.reset(seed=self.config.seed + self.episode,
                                                     terrain=self.config.terrain)
        self.command: tuple[float, JointTargets] | None = None   # last valid (stamp, targets)
        self.last_command_at: float | None = None
        self.pending: JointTargets | None = None                 # lockstep: for the offered tick
        self.announced_until = -math.inf
        self.offered_at: dict[int, float] = {}                   # tick index -> wall time
        self.fallen = False
        self.status_from = (self.sim_time, self.truth.base_position[0, :2].copy(), 0.0)  # t, xy, distance
        return self._offer()

    def on_command(self, stamp: float, targets: JointTargets) -> Output:
        """A valid (clipped) JointCommand stamped ``stamp`` [s]."""
        now = self.clock()
        self.command, self.last_command_at = (stamp, targets), now
        offered = self.offered_at.pop(self.tick_index(stamp), None)
        if offered is not None:
            self.latencies.append(now - offered)
        if self.config.mode == LOCKSTEP and self._is_offered(stamp):
            self.pending = targets
            if not self.config.speed:
                return self._advance_pending()
        return Output()

    def on_announced(self, stamp: float) -> Output:
        """The script player has announced its command for the tick at ``stamp`` [s]."""
        self.announced_until = max(self.announced_until, stamp)
        return self.retry()

    def on_mode(self, scripted: bool) -> Output:
        """The player announced whether its script drives the ticks (else teleop)."""
        self.scripted = scripted
        return self.retry()

    def on_heartbeat(self) -> Output:
        """Re-offer the tick when nothing was offered for HEARTBEAT_S: a controller that started
        after it was offered (DDS discovery) would otherwise wait for it forever."""
        return self._offer() if self.clock() - self.last_offer > HEARTBEAT_S else Output()

    def on_timer(self, commanders: Callable[[], int]) -> Output:
        """The shell's timer (``timer_period``); ``commanders()`` counts the publishers of joint
        commands (asked only when the answer matters)."""
        if self.config.mode == REALTIME:
            return self._advance(*self._realtime_targets())
        if self.pending is not None:
            return self._advance_pending()
        if self.config.stand_without_commands and commanders() == 0 and self.may_step():
            return self._advance(STAND)
        return Output()

    def retry(self) -> Output:
        """Without a speed cap, step now if the pending command waits for nothing any more (call
        it when a condition of ``_lockstep_ready`` may have become true)."""
        return self._advance_pending() if self.pending is not None and not self.config.speed else Output()

    def on_commanders(self, count: int, source: Callable[[], str]) -> Output:
        """``count`` nodes publish joint commands now; one line when a second one appears
        (``source()`` names them; asked only then), and again after they are down to one."""
        several = count > 1
        out = Output()
        if several and not self.several_commanders:
            out.lines.append(("warning", f"{count} publishers on /lta/joint_command ({source()}): the bridge "
                                         "applies whichever command comes last for a tick"))
        self.several_commanders = several
        return out

    def report(self) -> str:
        """The tick statistics line printed at shutdown."""
        wall = self.clock() - self.started
        line = (f"tick stats: {self.ticks} ticks, {self.missed} missed, real-time factor "
                f"{self.sim_time / wall:.2f}")
        if self.latencies:
            p50, p99 = np.percentile(np.array(self.latencies) * 1e3, [50, 99])
            line += f", sensor-to-command latency p50 {p50:.2f} ms, p99 {p99:.2f} ms"
        return line

    # --- decisions ----------------------------------------------------------------------
    def tick_index(self, t: float) -> int:
        """The control tick at simulated time ``t`` [s]."""
        return round(t / self.dt)

    def _is_offered(self, stamp: float) -> bool:
        return abs(stamp - self.sim_time) < 0.5 * self.dt

    def _script_ready(self) -> bool:
        """The next tick's scripted command is out, or no script drives the robot now."""
        return not self.scripted or self.announced_until >= self.sim_time + 0.5 * self.dt

    def _lockstep_ready(self) -> bool:
        return self._script_ready() and self.may_step()

    def _advance_pending(self) -> Output:
        if self.pending is None or not self._lockstep_ready():
            return Output()
        return self._advance(self.pending)

    def _realtime_targets(self) -> tuple[JointTargets, list[tuple[str, str]]]:
        """The latest command, the stand pose before any, or damping when commands stop."""
        if self.command is None and self.config.stand_without_commands:
            return STAND, []
        timeout = self.config.watchdog_timeout
        stale = self.last_command_at is None or self.clock() - self.last_command_at > timeout
        lines = []
        if stale and not self.damping:
            lines.append(("warning", f"no JointCommand for {timeout * 1e3:.0f} ms: damping mode"))
        elif not stale and self.damping:
            lines.append(("info", "JointCommand resumed: leaving damping mode"))
        self.damping = stale
        if stale:
            return JointTargets(self.sensor.q[0], 0.0, constants.DAMPING_KD), lines
        stamp, targets = self.command
        if not self._is_offered(stamp):
            self.missed += 1  # the controllers have not answered the last tick in time
        return targets, lines

    def _advance(self, targets: JointTargets, lines: list[tuple[str, str]] = ()) -> Output:
        """One control period towards ``targets``; then the tick reached is offered."""
        self.before_step()
        self.pending = None
        self.ticks += 1
        self.sensor, self.truth = self.backend.step(
            np.asarray(targets.position, dtype=float)[None], kp=np.array([targets.kp]), kd=np.array([targets.kd]))
        out = self._offer()
        out.lines.extend(lines)
        fallen = bool(self.truth.fallen[0])
        if fallen and not self.fallen:
            out.lines.append(("warning", f"the robot has fallen (base height {self.truth.base_height[0]:.2f} m); "
                                         "call /lta/sim/reset to re-spawn"))
        self.fallen = fallen
        out.lines.extend(self._status())
        return out

    def _offer(self) -> Output:
        self.last_offer = now = self.clock()
        self.offered_at.setdefault(self.tick_index(self.sim_time), now)  # a re-offer keeps the first time
        if len(self.offered_at) > OFFERS_KEPT:
            self.offered_at.pop(min(self.offered_at))
        return Output(offer=True)

    def _status(self) -> list[tuple[str, str]]:
        """Every status_period of simulated time: speed and distance, to show that it walks."""
        t0, xy0, distance = self.status_from
        t, period = self.sim_time, self.config.status_period
        if not period or t - t0 < period - 1e-9:
            return []
        xy = self.truth.base_position[0, :2].copy()
        step = float(np.linalg.norm(xy - xy0))
        self.status_from = (t, xy, distance + step)
        return [("info", f"t = {t:.1f} s: {step / (t - t0):.2f} m/s over the last {t - t0:.2g} s, "
                         f"{distance + step:.1f} m walked, base height {self.truth.base_height[0]:.2f} m"
                         + (", fallen" if self.fallen else ""))]
