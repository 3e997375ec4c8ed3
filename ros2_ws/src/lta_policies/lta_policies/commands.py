"""Where a robot's velocity command and gait come from, batched and ROS-free.

- ``RandomCommands``: Supplementary Table 4's sampling, for training and evaluation.
- ``ScriptedCommands``: a command script (the format the ROS stack's script player plays) with a
  gait rule, so the training env can replay exactly what the ROS stack is given.
- ``froude_gait``: the rule-based gait selector (the authors' earlier scheduler).
Each source's ``update(t)`` returns (v_cmd (N, 3) [v_x, v_y, ω_z], gait (N,)) for the times t (N,).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from lta_bgs.gaits import AUTO, NUM_GAITS, RUN, STAND, TROT, parse_gait
from lta_bgs.transitions import froude_number
from lta_core import constants as C

STILL = 0.05          # |v_cmd| [m/s] and |ω_cmd| [rad/s] below this count as "stand still"
RUN_FROUDE = 0.35     # trot -> run above this Froude number (v ~ 1.17 m/s for h = 0.4 m)


def still_rows(v_cmd: np.ndarray) -> np.ndarray:
    """(N,) every component of each row [v_x, v_y, ω_z] below STILL: a command to stand still."""
    return np.all(np.abs(v_cmd) < STILL, axis=-1)


def is_still(v_cmd: np.ndarray) -> bool:
    return bool(still_rows(np.asarray(v_cmd)))


def froude_gaits(v_cmd: np.ndarray, run_froude: float = RUN_FROUDE) -> np.ndarray:
    """(N,) the rule for rows of commands: stand at (near) zero command, trot at low Froude
    number, run above ``run_froude``."""
    fast = froude_number(v_cmd[..., :2], C.LEG_LENGTH) > run_froude
    return np.where(still_rows(v_cmd), STAND, np.where(fast, RUN, TROT))


def froude_gait(v_cmd: np.ndarray, run_froude: float = RUN_FROUDE) -> int:
    """The rule for one command."""
    return int(froude_gaits(np.asarray(v_cmd, dtype=float), run_froude))


class CommandLimits(NamedTuple):
    """The largest commands a policy was trained on: |v_x| forward, |v_y|, |ω_z|, and v_x backward."""
    vx: float
    vy: float
    wz: float
    vx_backward: float


FAST_FLOOR = 0.75   # a fast command's v_x lies in the top quarter of the range (CommandConfig.fast_share)
SIDEWAYS_FLOOR = 0.5   # a sideways step's |v_y| is in the top half of the gait's range (sideways_share)


@dataclass(frozen=True)
class CommandConfig:
    """Supplementary Table 4 command sampling, plus the resampling times it leaves open (ours)."""

    vx_range: tuple[float, float] = (0.0, 1.5)
    yaw_rate_range: tuple[float, float] = (-1.0, 1.0)
    accel_time_range: tuple[float, float] = (0.0, 0.5)    # t_acc
    command_period_range: tuple[float, float] = (2.0, 5.0)
    # Down to 0.5 s: Figure 3a switches gait every 1 s, so training must see switches that fast.
    gait_period_range: tuple[float, float] = (0.5, 2.0)
    # Share of commands with v_x = 0 (turning or stepping in place); U(0, 1.5) alone almost never
    # asks a stepping gait to stay put, and Figure 3a asks it in a fifth of its trials.
    zero_speed_share: float = 0.15
    # Backward commands (ours; 0: Table 4's v_x >= 0): v_x is drawn from U(-b x_max, x_max), so that
    # v_x = 0 lies inside the trained range rather than at its edge (a policy trained on forward
    # commands alone drifts forward at standstill, 0.12-0.29 m/s) and /cmd_vel's v_x < 0 is known.
    backward_fraction: float = 0.0
    # Share of the other commands with v_x from the top quarter of the range, U(0.75 x_max, x_max)
    # (ours; 0: uniform). Uniform draws leave few samples near a gait's top speed, and a policy
    # that meets them rarely learns that running slower costs little (top speed 1.3 of 2.5 m/s).
    fast_share: float = 0.0
    # Relative weights of the gaits when one is drawn, one per gait (ours; None: uniform, Table 4).
    # A gait that falls more often than the others (pronk on h3) gets more of the samples.
    gait_weights: tuple[float, ...] | None = None
    # Per-gait ranges (ours; None: Table 4's vx_range for every gait and no v_y). Given, a command
    # is drawn as a fraction u of the range, v_x = u_x max_x[gait], v_y = u_y max_y[gait] with
    # u_x ~ U(0, 1) and u_y ~ U(-1, 1) for a share ``lateral_share`` of the commands (else 0),
    # so that a gait switch carries the command into the new gait's range.
    vx_max_by_gait: tuple[float, ...] | None = None
    vy_max_by_gait: tuple[float, ...] | None = None
    lateral_share: float = 0.0
    # Share of commands that are sideways steps (ours; 0: none): v_x = ω_z = 0 and |u_y| ~ U(0.5, 1)
    # with either sign. The sideways target asks trot for v_y = ±0.4 at v_x = ω_z = 0; the lateral
    # share alone draws |v_y| >= 0.4 at v_x = 0 for one trot command in thirty (zero_speed_share 0.3),
    # and then with a turn (session 21).
    sideways_share: float = 0.0
    # A curriculum on the per-gait ranges (ours): they are scaled by a reach that starts at
    # ``initial_reach`` and grows by ``reach_step`` each time a generation of ending episodes tracks its
    # commands (mean velocity error below ``reach_error``), up to 1. Why: given the whole range
    # at once, π_L met errors where the velocity kernel is flat (psi(e^2 / 0.4^2) ~ 0 beyond
    # 0.8 m/s off), learnt only that moving fast falls, and stood still (session 5).
    initial_reach: float = 1.0
    reach_step: float = 0.05
    reach_error: float = 0.3

    def __post_init__(self) -> None:
        for name in ("vx_max_by_gait", "vy_max_by_gait"):
            value = getattr(self, name)
            if value is not None and (len(value) != NUM_GAITS or min(value) < 0):
                raise ValueError(f"{name} needs {NUM_GAITS} non-negative speeds, one per gait, got {value}")
        weights = self.gait_weights
        if weights is not None and (len(weights) != NUM_GAITS or not all(math.isfinite(w) and w >= 0 for w in weights)
                                    or sum(weights) <= 0):
            raise ValueError(f"gait_weights needs {NUM_GAITS} finite weights >= 0, one per gait, not all 0, "
                             f"got {weights}")
        if (self.vx_max_by_gait is None) != (self.vy_max_by_gait is None):
            raise ValueError("vx_max_by_gait and vy_max_by_gait come together")
        if not 0.0 <= self.lateral_share <= 1.0:
            raise ValueError(f"lateral_share must lie in [0, 1], got {self.lateral_share}")
        if not 0.0 <= self.sideways_share <= 1.0:
            raise ValueError(f"sideways_share must lie in [0, 1], got {self.sideways_share}")
        if self.sideways_share > 0 and self.vy_max_by_gait is None:
            raise ValueError("sideways_share needs per-gait ranges (the recipes rough and robust)")
        if not 0.0 <= self.zero_speed_share <= 1.0:
            raise ValueError(f"zero_speed_share must lie in [0, 1], got {self.zero_speed_share}")
        if not 0.0 <= self.fast_share <= 1.0:
            raise ValueError(f"fast_share must lie in [0, 1], got {self.fast_share}")
        if not 0.0 <= self.backward_fraction <= 1.0:
            raise ValueError(f"backward_fraction must lie in [0, 1], got {self.backward_fraction}")
        if not 0.0 < self.initial_reach <= 1.0:
            raise ValueError(f"initial_reach must lie in (0, 1], got {self.initial_reach}")
        if self.initial_reach < 1.0 and self.vx_max_by_gait is None:
            raise ValueError("initial_reach < 1 scales per-gait ranges; give vx_max_by_gait and vy_max_by_gait")

    @property
    def has_curriculum(self) -> bool:
        """Whether the per-gait ranges start narrowed and widen as the robots track them."""
        return self.initial_reach < 1.0

    def limits(self, reach: float = 1.0) -> CommandLimits:
        """The largest forward v_x, |v_y|, |omega_z| and backward v_x a command drawn from this config
        can ask for at ``reach`` of the per-gait ranges (the command curriculum's; ω_z is absolute):
        the range a policy trained on it knows."""
        if not 0.0 < reach <= 1.0:
            raise ValueError(f"reach must lie in (0, 1], got {reach}")
        low, high = self.vx_draw_range()
        if self.vx_max_by_gait is None:
            scale, vy = 1.0, 0.0
        else:
            scale = reach * max(self.vx_max_by_gait)
            vy = reach * max(self.vy_max_by_gait) if self.lateral_share > 0 else 0.0
        return CommandLimits(float(max(high, 0.0) * scale), float(vy), float(max(abs(w) for w in self.yaw_rate_range)),
                             float(max(-low, 0.0) * scale))

    def vx_draw_range(self) -> tuple[float, float]:
        """The range v_x is drawn from (with per-gait ranges: its fraction of the gait's range),
        backward commands included."""
        low, high = self.vx_range if self.vx_max_by_gait is None else (0.0, 1.0)
        return min(low, -self.backward_fraction * high), high


# The command ranges π_L is trained over beyond Table 4 (ours, issue 12): Figure 4's speeds up to
# 2.5 m/s in run, fast trot and bound, and v_y, which /cmd_vel users expect, up to 0.5 m/s in trot.
#                          stand trot run  bound pronk limp amble hop
WIDE_COMMANDS = CommandConfig(
    vx_max_by_gait=(0.0, 2.0, 2.5, 2.0, 1.0, 1.0, 1.0, 1.0),
    vy_max_by_gait=(0.0, 0.5, 0.3, 0.2, 0.2, 0.2, 0.2, 0.2),
    lateral_share=0.5,
    initial_reach=0.6,      # run 1.5 m/s (Table 4's top speed), trot 1.2, trot sideways 0.3
)


class RandomCommands:
    """Table 4: v_x ~ U(0, 1.5), ω_z ~ U(-1, 1) reached over t_acc ~ U(0, 0.5) s, gaits uniform
    (or weighted, and per-gait ranges, see ``CommandConfig``).

    ``held_gaits``: robot i holds gait held_gaits[i % len] instead (evaluation).
    """

    def __init__(self, num_envs: int, dt: float, rng: np.random.Generator,
                 cfg: CommandConfig = CommandConfig(), held_gaits: tuple[int, ...] | None = None) -> None:
        self.cfg, self.dt, self.rng = cfg, dt, rng
        n = num_envs
        self.v_cmd = np.zeros((n, 3))
        self.v_ramp = np.zeros((n, 3))   # the command before the per-gait ranges scale it
        self.v_from = np.zeros((n, 3))
        self.v_to = np.zeros((n, 3))
        self.ramp_start = np.zeros(n)
        self.ramp_time = np.ones(n)
        self.next_command_time = np.zeros(n)
        self.next_gait_time = np.zeros(n)
        self.gait = np.full(n, STAND)
        self.reach = cfg.initial_reach
        self._ended: list[float] = []   # mean velocity errors of the episodes since the last widening
        if held_gaits is not None:
            self.held = np.asarray(held_gaits)[np.arange(n) % len(held_gaits)]
        else:
            self.held = None

    def widen(self, velocity_error: np.ndarray) -> None:
        """Episodes just ended with these mean velocity errors. Once as many have ended as there
        are robots (a generation, about one episode length), widen the ranges if they tracked."""
        self._ended.extend(np.asarray(velocity_error, dtype=float).tolist())
        if len(self._ended) >= len(self.gait):
            if float(np.mean(self._ended)) < self.cfg.reach_error:
                self.reach = min(1.0, self.reach + self.cfg.reach_step)
            self._ended = []

    def state_dict(self) -> dict:
        return {"reach": self.reach, "ended": list(self._ended)}

    def load_state_dict(self, state: dict) -> None:
        reach = float(state["reach"])
        if not 0.0 < reach <= 1.0:
            raise ValueError(f"command curriculum state: reach must lie in (0, 1], got {reach}")
        self.reach, self._ended = reach, [float(e) for e in state["ended"]]

    def reset(self, ids: np.ndarray) -> None:
        self.v_cmd[ids] = self.v_ramp[ids] = self.v_from[ids] = self.v_to[ids] = 0.0
        self.next_command_time[ids] = self.next_gait_time[ids] = 0.0
        self.gait[ids] = STAND if self.held is None else self.held[ids]

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cc, rng = self.cfg, self.rng
        new_gait = (t >= self.next_gait_time) & (self.held is None)
        if new_gait.any():
            ids = np.flatnonzero(new_gait)
            if cc.gait_weights is None:   # a run without weights keeps its random stream
                self.gait[ids] = rng.integers(0, NUM_GAITS, len(ids))
            else:
                weights = np.asarray(cc.gait_weights, dtype=float)
                self.gait[ids] = rng.choice(NUM_GAITS, len(ids), p=weights / weights.sum())
            self.next_gait_time[ids] = t[ids] + rng.uniform(*cc.gait_period_range, len(ids))
        new_cmd = t >= self.next_command_time
        if new_cmd.any():
            ids = np.flatnonzero(new_cmd)
            target = np.zeros((len(ids), 3))
            low, high = cc.vx_draw_range()
            target[:, 0] = rng.uniform(low, high, len(ids))
            moving = rng.random(len(ids)) >= cc.zero_speed_share
            if cc.fast_share > 0:   # drawn after the rest: a run without it keeps its random stream
                fast = rng.random(len(ids)) < cc.fast_share
                target[fast, 0] = rng.uniform(FAST_FLOOR * high, high, int(fast.sum()))
            target[:, 0] *= moving
            target[:, 2] = rng.uniform(*cc.yaw_rate_range, len(ids))
            if cc.vy_max_by_gait is not None:
                target[:, 1] = rng.uniform(-1.0, 1.0, len(ids)) * (rng.random(len(ids)) < cc.lateral_share)
            if cc.sideways_share > 0:   # drawn after the rest: a run without it keeps its random stream
                side = np.flatnonzero(rng.random(len(ids)) < cc.sideways_share)
                target[side] = 0.0
                target[side, 1] = rng.choice([-1.0, 1.0], len(side)) * rng.uniform(SIDEWAYS_FLOOR, 1.0, len(side))
            self.v_from[ids] = self.v_ramp[ids]
            self.v_to[ids] = target
            self.ramp_start[ids] = t[ids]
            self.ramp_time[ids] = rng.uniform(*cc.accel_time_range, len(ids))
            self.next_command_time[ids] = t[ids] + rng.uniform(*cc.command_period_range, len(ids))
        # The command moves linearly to its target over t_acc: random accelerations (Table 4).
        progress = np.clip((t - self.ramp_start) / np.maximum(self.ramp_time, self.dt), 0.0, 1.0)[:, None]
        self.v_ramp = self.v_from + progress * (self.v_to - self.v_from)
        # Standing means standing still: the stand gait is trained with a zero command.
        self.v_ramp[self.gait == STAND] = 0.0
        self.v_cmd = self.v_ramp
        if cc.vx_max_by_gait is not None:
            # The ramp runs in fractions of the ranges in x and y; ω_z is absolute.
            self.v_cmd = self.v_ramp * np.stack([self.reach * np.asarray(cc.vx_max_by_gait)[self.gait],
                                                self.reach * np.asarray(cc.vy_max_by_gait)[self.gait],
                                                np.ones(len(self.gait))], axis=1)
        return self.v_cmd, self.gait


@dataclass(frozen=True)
class Step:
    """One entry of a command script: holds from time t [s] on."""

    t: float
    vx: float
    vy: float
    wz: float
    gait: int  # a gait id, or AUTO


SCRIPT_FIELDS = ("vx", "vy", "wz", "gait")


def parse_entries(rows: list[dict], source: str) -> list[Step]:
    """Script rows -> steps with every field filled in; ValueError naming the entry on bad input.

    Fields left out keep their previous value; ``gait`` is a gait name or ``auto``.
    """
    state = {"vx": 0.0, "vy": 0.0, "wz": 0.0, "gait": AUTO}
    steps, last_t = [], -1.0
    for i, row in enumerate(rows, 1):
        if not isinstance(row, dict) or "t" not in row:
            raise ValueError(f"{source}: entry {i} needs a time t")
        if None in row:  # csv.DictReader's key for the values beyond the header
            raise ValueError(f"{source}: entry {i} has more values than the header has fields")
        unknown = set(row) - {"t", *SCRIPT_FIELDS}
        if unknown:
            raise ValueError(f"{source}: entry {i} has unknown field(s) {', '.join(sorted(unknown))}")
        try:
            t = float(row["t"])  # TypeError (a list, a mapping, a CSV row longer than its header) below
            for key in ("vx", "vy", "wz"):
                if row.get(key) not in (None, ""):
                    state[key] = float(row[key])
            gait = row.get("gait")
            if gait not in (None, ""):
                state["gait"] = AUTO if str(gait).lower() == "auto" else parse_gait(str(gait))
        except (ValueError, TypeError) as error:
            raise ValueError(f"{source}: entry {i}: {one_line(error)}") from error
        # A NaN would be dropped by the selector tick after tick, and lockstep would wait forever.
        bad = [name for name, value in (("t", t), *((k, state[k]) for k in ("vx", "vy", "wz")))
               if not math.isfinite(value)]
        if bad:
            raise ValueError(f"{source}: entry {i}: {', '.join(bad)} must be finite")
        if t < last_t:
            raise ValueError(f"{source}: entry {i} at t = {t} comes before the previous one")
        last_t = t
        steps.append(Step(t=t, **state))
    if not steps:
        raise ValueError(f"{source}: no entries")
    return steps


def one_line(error: Exception) -> str:
    """An error's message on one line (PyYAML's span lines, with a caret under the fault)."""
    return " ".join(str(error).split())


def load_script(path: Path) -> list[Step]:
    """A command script from a YAML list or a CSV with a header row; ValueError in one line,
    naming the file, when it cannot be played."""
    if not path.is_file():
        raise ValueError(f"no such command script: {path}")
    try:
        text = path.read_text()
        if path.suffix.lower() == ".csv":
            rows = list(csv.DictReader(text.splitlines()))
        else:
            rows = yaml.safe_load(text)
    except (yaml.YAMLError, UnicodeDecodeError, OSError) as error:
        raise ValueError(f"{path}: unreadable script ({one_line(error)})") from error
    if not isinstance(rows, list):
        raise ValueError(f"{path}: a command script is a list of entries")
    return parse_entries(rows, str(path))


def step_at(steps: list[Step], t: float) -> Step:
    """The entry in force at time t (to the microsecond: a clock summed tick by tick and one read
    from the simulator differ in the last bits, and a breakpoint must fall on the same tick)."""
    t = round(t, 6)
    current = steps[0]
    for step in steps:
        if step.t > t:
            break
        current = step
    return current


class ScriptedCommands:
    """Every robot follows one script; gaits from its overrides, else from ``froude_gait``."""

    def __init__(self, num_envs: int, steps: list[Step], run_froude: float = RUN_FROUDE) -> None:
        self.steps, self.run_froude = steps, run_froude
        self.v_cmd = np.zeros((num_envs, 3))
        self.gait = np.full(num_envs, STAND)

    def reset(self, ids: np.ndarray) -> None:
        """Scripts run on the robot's clock: nothing to reset."""

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        for i, ti in enumerate(t):  # a script drives one or a few robots: no batch to vectorise
            step = step_at(self.steps, float(ti))
            self.v_cmd[i] = (step.vx, step.vy, step.wz)
            self.gait[i] = froude_gait(self.v_cmd[i], self.run_froude) if step.gait == AUTO else step.gait
        return self.v_cmd, self.gait


class GaitCycleCommands:
    """Fixed per-robot velocity commands; the commanded gait steps through ``gaits`` every
    ``period`` seconds, each robot from its own offset (the paper's Figure 3a protocol)."""

    def __init__(self, v_cmd: np.ndarray, gaits: tuple[int, ...], period: float, offsets: np.ndarray) -> None:
        self.v_cmd = np.array(v_cmd, dtype=float)
        self.cycle, self.period, self.offsets = np.asarray(gaits), period, np.asarray(offsets)
        self.gait = self.cycle[self.offsets % len(self.cycle)]

    def reset(self, ids: np.ndarray) -> None:
        """Commands are fixed and gaits follow the robot's clock: nothing to reset."""

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        slot = np.floor(np.round(t, 6) / self.period).astype(int)
        self.gait = self.cycle[(self.offsets + slot) % len(self.cycle)]
        return self.v_cmd, self.gait
