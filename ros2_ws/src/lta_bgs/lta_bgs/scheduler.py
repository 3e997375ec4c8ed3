"""The bio-inspired gait scheduler (BGS) for a batch of N robots: no ROS, time passed as dt.

Paper, Methods "Bio-inspired Gait Scheduler" and Supplementary Section 5; the authors'
deployment code for what the text leaves open (DESIGN section 7). Each tick:

1. Inputs are validated (``lta_bgs.validation``); what was rejected or clamped comes back as
   ``GaitOutput.diagnostics``.
2. A transition that reached its length B on the previous tick ends: its target becomes the
   current gait. A requested gait different from the current one starts a transition, unless one
   is running: then the request is held and starts when the running one ends. A request for
   stand while the robot moves faster than ``stand_entry_speed`` is served as trot until it
   has slowed down (ours: a stop from a run then does not skid).
3. A running transition advances its counter by delta; with progress w = counter / B the period,
   duty factor and phase offsets blend linearly from the current gait to the target. Offsets
   blend along the shorter way round the phase circle.
4. Per leg, phi_i = (clock + theta_i) mod 1, stance while phi_i < d (Supplementary Section 5).
   The clock advances by dt / T each tick, which is phi = (t - t_0) / T with T held continuous
   while it blends. In a settled stand the clock holds (as in the authors' code): stand has no
   cycle.
5. Foot references: a swing foot moves on a smoothstep from where it lifted off to its Raibert
   foothold, recomputed every tick, and rises to the swing apex at mid-swing; a stance foot has
   height 0 and keeps its reference, either relative to the base (``stance_feet="base"``) or on
   the ground (``"ground"``: it moves back by the estimated base motion, as the paper's world-frame
   references do); in a settled stand the references are the nominal feet.

Transition timing (from the commanded speed when the transition starts, held until it ends):
Fr = |v_cmd_xy|^2 / (g h); C = exp(-2 Fr) cycles; B = round(C x mean cycle ticks of the two
gaits), 1 if either is stand; delta = 1 + Omega_stab / Omega_stab_next, clipped to [1, B]. The
transition shows kappa = True for ceil(B / delta) ticks, the last with progress 1.

Where this differs from the authors' code, on purpose: B and delta are fixed when a transition
starts (they recompute B from the current speed each tick and round delta to an integer), so a
transition's length is known in advance; the period blends linearly (they blend the phase rate
1 / T); Omega_stab uses f = 1 / T as the paper says (they use 1 / (T d)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lta_core import constants
from lta_core.state import advance_only

from lta_bgs import footholds, transitions
from lta_bgs.gaits import DUTY, NUM_GAITS, OFFSETS, PERIOD, STAND, TROT
from lta_bgs.validation import InputDiagnostics, check_command, check_gait_request, check_state


STANCE_FEET = ("base", "ground")   # BGSParams.stance_feet
# Every π_L's before the option existed: a policy or run that records none was trained with it.
DEFAULT_STANCE_FEET = "base"


def check_stance_feet(value: str) -> str:
    """``value`` if it is one of STANCE_FEET; ValueError naming them otherwise."""
    if value not in STANCE_FEET:
        raise ValueError(f"stance_feet must be one of {', '.join(STANCE_FEET)}, got {value!r}")
    return value


@dataclass(frozen=True)
class BGSParams:
    """Scheduler parameters; defaults are the paper's and the authors' code's (DESIGN 5, 7)."""

    # |vx|, |vy| [m/s], |wz| [rad/s]: vx up to the paper's Figure 4 sweep (2.5 m/s), wz the
    # training range of Table S4; vy is not commanded in the paper.
    max_command: tuple[float, float, float] = (2.5, 0.5, 1.0)
    # Ours: the largest backward v_x [m/s], at most max_command's v_x (a π_L trained on forward
    # commands only is given none: it drifts forward when asked to back up).
    max_backward: float = 2.5
    raibert_gain: float = 0.03              # k [s]
    foothold_limit_x: float = 0.3           # |p_x - nominal| limit [m]
    foothold_limit_y: float = 0.2           # |p_y - nominal| limit [m]
    swing_height_limit: float = 0.1         # p_z limit [m]
    # Authors' code: 0.3 x their nominal base height 0.2926 m = 0.088 m; the paper's text says
    # 25 % of the base height.
    swing_apex: float = 0.09                # [m]
    # Ours: stand is entered only below this planar speed [m/s]; a robot asked to stand while
    # faster trots in place (zero command) until it has slowed, since stopping from a run in one
    # tick made it skid and fall.
    stand_entry_speed: float = 0.3
    # Where a stance foot's x, y reference holds still. "ground": it stays where the foot landed
    # while the base moves on (Methods: beta_L's references are in the world frame), so a foot
    # that does not slip tracks it at any speed. "base" (every π_L before session 11): it holds
    # still relative to the base, so a stance foot that does not slip is off its reference by
    # the distance the base moved, and r_f charges a trot v^2 T_st^2 / 3 per stance foot: a
    # brake on speed.
    stance_feet: str = DEFAULT_STANCE_FEET
    leg_length: float = constants.LEG_LENGTH  # h of the Froude number and Omega_stab [m]

    def __post_init__(self):
        if len(self.max_command) != 3 or min(self.max_command) < 0.0:
            raise ValueError(f"max_command must be 3 non-negative limits, got {self.max_command}")
        if not self.max_backward >= 0.0:
            raise ValueError(f"max_backward must be a non-negative speed, got {self.max_backward}")
        for name in ("raibert_gain", "foothold_limit_x", "foothold_limit_y",
                     "swing_height_limit", "leg_length", "stand_entry_speed"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        check_stance_feet(self.stance_feet)
        if not 0.0 <= self.swing_apex <= self.swing_height_limit:
            raise ValueError(f"swing_apex {self.swing_apex} must lie in "
                             f"[0, swing_height_limit={self.swing_height_limit}]")


def beta_l(contact_ref: np.ndarray, p_x: np.ndarray, p_y: np.ndarray, p_z: np.ndarray) -> np.ndarray:
    """(N, 16) = [c_ref, p_x, p_y, p_z], the observation of pi_L (Methods)."""
    return np.concatenate([np.asarray(contact_ref, dtype=float), p_x, p_y, p_z], axis=1)


def beta_g(contact_ref: np.ndarray, p_z: np.ndarray, omega_stab: np.ndarray, in_transition: np.ndarray) -> np.ndarray:
    """(N, 10) = [c_ref, p_z, Omega_stab, kappa], the observation of pi_G (Methods); (N, 4), (N, 4), (N,), (N,)."""
    return np.concatenate([np.asarray(contact_ref, dtype=float), p_z, np.asarray(omega_stab, dtype=float)[:, None],
                           np.asarray(in_transition, dtype=float)[:, None]], axis=1)


@dataclass(frozen=True)
class GaitOutput:
    """One tick of the scheduler for N robots. Leg order FL, FR, RL, RR."""

    phase: np.ndarray                  # (N, 4) phi_i in [0, 1)
    contact_ref: np.ndarray            # (N, 4) bool, c_ref: True = stance
    p_x: np.ndarray                    # (N, 4) foot x ref, base-yaw frame, from the base [m]
    p_y: np.ndarray                    # (N, 4) foot y ref, base-yaw frame, from the base [m]
    p_z: np.ndarray                    # (N, 4) foot height above the stance ground [m]
    gait: np.ndarray                   # (N,) current gait id
    target_gait: np.ndarray            # (N,) gait being blended to (== gait when settled)
    in_transition: np.ndarray          # (N,) bool, kappa
    transition_progress: np.ndarray    # (N,) w in [0, 1]; 0 when settled
    omega_stab: np.ndarray             # (N,) Omega_stab of the blended gait [-]
    v_cmd: np.ndarray                  # (N, 3) the command the references were built for (validated)
    diagnostics: InputDiagnostics

    @property
    def beta_L(self) -> np.ndarray:
        """(N, 16) = [c_ref, p_x, p_y, p_z], the observation of pi_L (Methods)."""
        return beta_l(self.contact_ref, self.p_x, self.p_y, self.p_z)

    @property
    def beta_G(self) -> np.ndarray:
        """(N, 10) = [c_ref, p_z, Omega_stab, kappa], the observation of pi_G (Methods)."""
        return beta_g(self.contact_ref, self.p_z, self.omega_stab, self.in_transition)


def _batch(x, shape: tuple[int, ...], name: str, dtype=float) -> np.ndarray:
    try:
        return np.broadcast_to(np.asarray(x, dtype=dtype), shape)
    except ValueError:
        raise ValueError(f"{name} has shape {np.shape(x)}, expected {shape}") from None


# What the scheduler carries from one tick to the next, per robot.
_STATE = ("_gait", "_target", "_requested", "_in_transition", "_counter", "_length", "_delta",
          "_clock", "_v_cmd", "_prev_contact", "_foot_xy", "_swing_start")


class GaitScheduler:
    """Batched BGS core; see the module docstring for what one ``step`` does."""

    def __init__(self, num_envs: int, dt: float, params: BGSParams = BGSParams()):
        if num_envs < 1 or not dt > 0.0:
            raise ValueError(f"need num_envs >= 1 and dt > 0, got {num_envs}, {dt}")
        self.num_envs, self.dt, self.params = num_envs, dt, params
        self._max_command = np.array(params.max_command, dtype=float)
        self._min_command = -self._max_command
        self._min_command[0] = -min(params.max_backward, params.max_command[0])
        self._foothold_limit = np.array([params.foothold_limit_x, params.foothold_limit_y])

        # Per (gait, next gait) pair: everything about a transition but the speed.
        ids = np.arange(NUM_GAITS)
        cycle_ticks = PERIOD / dt
        self._mean_cycle_ticks = 0.5 * (cycle_ticks[:, None] + cycle_ticks[None, :])
        self._involves_stand = (ids[:, None] == STAND) | (ids[None, :] == STAND)
        self._resolution = transitions.transition_resolution(
            PERIOD[:, None], PERIOD[None, :], params.leg_length)
        diff = OFFSETS[None, :, :] - OFFSETS[:, None, :]
        self._offset_shift = diff - np.round(diff)    # shortest signed way round, in [-.5, .5]

        n = num_envs
        self._gait = np.full(n, STAND, dtype=np.int64)  # current gait (the one blended from)
        self._target = self._gait.copy()                # gait blended to; == _gait when settled
        self._requested = self._gait.copy()             # latest valid request, held mid-transition
        self._in_transition = np.zeros(n, dtype=bool)
        self._counter = np.zeros(n)                     # transition progress in ticks
        self._length = np.ones(n)                       # B
        self._delta = np.ones(n)                        # progress per tick
        self._clock = np.zeros(n)                       # phase of a leg with offset 0
        self._v_cmd = np.zeros((n, 3))                  # last valid command
        self._prev_contact = np.ones((n, 4), dtype=bool)
        self._foot_xy = np.zeros((n, 4, 2))             # last foot x, y references
        self._swing_start = np.zeros((n, 4, 2))         # foot x, y references at liftoff
        self.reset()

    def reset(self, env_ids=None, gait=STAND) -> None:
        """Restart robots ``env_ids`` (default all) settled in ``gait`` (id or one per robot)."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids)
        gait = np.broadcast_to(np.asarray(gait), ids.shape)
        if not np.isin(gait, np.arange(NUM_GAITS)).all():
            raise ValueError(f"unknown gait id in {gait}; valid ids are 0..{NUM_GAITS - 1}")
        # Assign into copies: earlier GaitOutputs may share arrays with this state.
        values = {
            "_gait": gait, "_target": gait, "_requested": gait, "_in_transition": False,
            "_counter": 0.0, "_length": 1.0, "_delta": 1.0, "_clock": 0.0, "_v_cmd": 0.0,
            "_prev_contact": True, "_foot_xy": footholds.NOMINAL_FOOT_XY,
            "_swing_start": footholds.NOMINAL_FOOT_XY,
        }
        for name, value in values.items():
            array = getattr(self, name).copy()
            array[ids] = value
            setattr(self, name, array)

    def step(self, v_cmd, gait_request, v_body, omega_body, base_height, active=None) -> GaitOutput:
        """Advance one tick of dt.

        v_cmd (N, 3) = [vx, vy, wz] commanded in the base frame; gait_request (N,) gait ids;
        v_body, omega_body (N, 3) estimated base velocities in the base frame (roll and pitch are
        taken as small, so they serve as the yaw-frame velocities); base_height (N,) [m].
        Arrays broadcast to these shapes. ``active`` (N,) bool: only these robots advance; the
        output's other rows are to be discarded (a training env's first tick after a reset).
        """
        if active is not None:
            return advance_only(active, [(self, name) for name in _STATE],
                                lambda: self.step(v_cmd, gait_request, v_body, omega_body, base_height))
        n, p = self.num_envs, self.params
        cmd, cmd_rejected, cmd_clamped = check_command(
            _batch(v_cmd, (n, 3), "v_cmd"), self._v_cmd, self._min_command, self._max_command)
        requested, gait_rejected = check_gait_request(
            _batch(gait_request, (n,), "gait_request", dtype=None), self._requested)
        v_body, omega_body, base_height, state_rejected = check_state(
            _batch(v_body, (n, 3), "v_body"), _batch(omega_body, (n, 3), "omega_body"),
            _batch(base_height, (n,), "base_height"))
        self._v_cmd, self._requested = cmd, requested
        braking = (requested == STAND) & (np.linalg.norm(v_body[:, :2], axis=1) > p.stand_entry_speed)
        progress = self._update_transitions(cmd, np.where(braking, TROT, requested))

        # Blend the gait parameters (Methods, BGS); settled robots have progress 0 and g1 == g0.
        g0, g1 = self._gait, self._target
        period = PERIOD[g0] + progress * (PERIOD[g1] - PERIOD[g0])
        duty = DUTY[g0] + progress * (DUTY[g1] - DUTY[g0])
        offsets = OFFSETS[g0] + progress[:, None] * self._offset_shift[g0, g1]
        phase = (self._clock[:, None] + offsets) % 1.0
        contact = phase < duty[:, None]
        settled_stand = (g0 == STAND) & ~self._in_transition
        self._clock = np.where(settled_stand, self._clock, (self._clock + self.dt / period) % 1.0)

        target_xy = footholds.NOMINAL_FOOT_XY + footholds.raibert_offset(
            v_body[:, :2], omega_body[:, 2], cmd, period * duty, base_height,
            p.raibert_gain, self._foothold_limit)
        swing_phase = np.clip((phase - duty[:, None]) / np.maximum(1.0 - duty[:, None], 1e-9),
                              0.0, 1.0)
        if p.stance_feet == "ground":
            self._foot_xy = self._stance_feet_on_ground(v_body[:, :2], omega_body[:, 2])
        self._update_foot_xy(contact, swing_phase, target_xy, settled_stand)
        p_z = np.where(contact, 0.0,
                       footholds.swing_height(swing_phase, p.swing_apex, p.swing_height_limit))

        return GaitOutput(
            phase=phase, contact_ref=contact, p_x=self._foot_xy[..., 0], p_y=self._foot_xy[..., 1],
            p_z=p_z, gait=self._gait, target_gait=self._target,
            in_transition=self._in_transition, transition_progress=progress,
            omega_stab=transitions.omega_stab(period, p.leg_length), v_cmd=cmd.copy(),
            diagnostics=InputDiagnostics(gait_rejected, cmd_rejected, cmd_clamped, state_rejected),
        )

    def _update_transitions(self, cmd: np.ndarray, requested: np.ndarray) -> np.ndarray:
        """End, start and advance transitions toward ``requested``; returns the progress w (N,)."""
        # A transition ends one tick after reaching B, so its last tick reports kappa with w = 1.
        done = self._in_transition & (self._counter >= self._length)
        self._gait = np.where(done, self._target, self._gait)
        self._in_transition = self._in_transition & ~done
        # Only settled robots start one: a request made mid-transition waits in _requested.
        start = ~self._in_transition & (requested != self._gait)
        if start.any():
            length, delta = self.transition_plan(self._gait, requested, cmd[:, :2])
            self._target = np.where(start, requested, self._target)
            self._length = np.where(start, length, self._length)
            self._delta = np.where(start, delta, self._delta)
            self._counter = np.where(start, 0.0, self._counter)
            self._in_transition = self._in_transition | start
        self._counter = np.where(
            self._in_transition, np.minimum(self._counter + self._delta, self._length), 0.0)
        return self._counter / self._length

    def _stance_feet_on_ground(self, v_xy, yaw_rate) -> np.ndarray:
        """The last foot references moved as points fixed on the ground are over one tick, seen from a
        base moving at v_xy and turning at yaw_rate: dp/dt = -v - omega_z x p; within the foothold limits."""
        p = self._foot_xy
        turn = yaw_rate[:, None, None] * np.stack([-p[..., 1], p[..., 0]], axis=-1)
        moved = p - self.dt * (v_xy[:, None, :] + turn)
        nominal = footholds.NOMINAL_FOOT_XY
        return np.clip(moved, nominal - self._foothold_limit, nominal + self._foothold_limit)

    def _update_foot_xy(self, contact, swing_phase, target_xy, settled_stand) -> None:
        """Swing feet head from their liftoff point to the foothold; stance feet hold theirs."""
        liftoff = self._prev_contact & ~contact
        self._swing_start = np.where(liftoff[..., None], self._foot_xy, self._swing_start)
        swing_xy = self._swing_start + footholds.smoothstep(swing_phase)[..., None] * (
            target_xy - self._swing_start)
        foot_xy = np.where(contact[..., None], self._foot_xy, swing_xy)
        self._foot_xy = np.where(settled_stand[:, None, None], footholds.NOMINAL_FOOT_XY, foot_xy)
        self._prev_contact = contact

    def transition_plan(self, gait, next_gait, v_xy) -> tuple[np.ndarray, np.ndarray]:
        """(B, delta) of a transition gait -> next_gait started at horizontal command v_xy (..., 2).

        The transition then shows kappa for ceil(B / delta) ticks. Arrays broadcast.
        """
        g0, g1 = np.asarray(gait), np.asarray(next_gait)
        cycles = transitions.transition_cycles(
            transitions.froude_number(v_xy, self.params.leg_length))
        length = transitions.transition_length(
            cycles, self._mean_cycle_ticks[g0, g1], self._involves_stand[g0, g1])
        return length, np.clip(self._resolution[g0, g1], 1.0, length)
