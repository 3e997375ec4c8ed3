"""Input checks of the gait scheduler: pure functions that return cleaned arrays and masks.

Nothing here logs. The scheduler gathers the masks in an ``InputDiagnostics`` record that a node
turns into log lines (DESIGN section 6: every node validates what it receives and says so).
The checks of the gait-carrying messages (``*_problem``, in the style of ``lta_core.inputs``) are
here too, beside the gait table they check against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lta_core import constants
from lta_core.inputs import Problem, non_finite_problem, stamp_problem

from lta_bgs.gaits import NAMES, NUM_GAITS


@dataclass(frozen=True)
class InputDiagnostics:
    """What one tick's validation found, per robot (each field (N,) bool)."""

    gait_rejected: np.ndarray       # unknown gait id: the previous request is kept
    command_rejected: np.ndarray    # non-finite v_cmd: the previous command is kept
    command_clamped: np.ndarray     # v_cmd beyond the limits: clamped to them
    state_rejected: np.ndarray      # bad state (non-finite, height <= 0): zero velocity, nominal z

    def any(self) -> bool:
        return bool(
            self.gait_rejected.any() or self.command_rejected.any()
            or self.command_clamped.any() or self.state_rejected.any()
        )

    def messages(self) -> list[str]:
        """One human-readable line per kind of problem, naming the robots (env ids)."""
        checks = (
            (self.gait_rejected, f"unknown gait id (valid 0..{NUM_GAITS - 1}: "
                                 f"{', '.join(NAMES)}), kept the previous request"),
            (self.command_rejected, "non-finite velocity command, kept the previous command"),
            (self.command_clamped, "velocity command beyond the limits, clamped"),
            (self.state_rejected, "non-finite base velocity or bad base height, "
                                  "used zero velocity and the nominal height"),
        )
        return [f"{text}: envs {np.flatnonzero(mask).tolist()}" for mask, text in checks
                if mask.any()]


def check_gait_request(request, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ids, rejected): requests that are not a known integer gait id keep ``previous``."""
    request = np.asarray(request)
    valid = (request >= 0) & (request < NUM_GAITS) & (request == np.trunc(request))
    return np.where(valid, request, previous).astype(np.int64), ~valid


def check_command(v_cmd: np.ndarray, previous: np.ndarray, min_command: np.ndarray, max_command: np.ndarray):
    """(v_cmd, rejected, clamped) for commands (N, 3) = [vx, vy, wz] and limits (3,).

    A row with a NaN or inf keeps ``previous``; finite rows are clamped to [min_command, max_command].
    """
    rejected = ~np.isfinite(v_cmd).all(axis=1)
    v_cmd = np.where(rejected[:, None], previous, v_cmd)
    clipped = np.clip(v_cmd, min_command, max_command)
    clamped = (clipped != v_cmd).any(axis=1)
    return clipped, rejected, clamped


def check_state(v_body: np.ndarray, omega_body: np.ndarray, base_height: np.ndarray):
    """(v_body, omega_body, base_height, rejected): bad rows get zero velocity, nominal height.

    The state feeds only the Raibert footholds, so a bad estimate must not leak NaN into them.
    """
    rejected = ~(
        np.isfinite(v_body).all(axis=1) & np.isfinite(omega_body).all(axis=1)
        & np.isfinite(base_height) & (base_height > 0.0)
    )
    if rejected.any():
        v_body = np.where(rejected[:, None], 0.0, v_body)
        omega_body = np.where(rejected[:, None], 0.0, omega_body)
        base_height = np.where(rejected, constants.NOMINAL_BASE_HEIGHT, base_height)
    return v_body, omega_body, base_height, rejected


def gait_id_problem(gait: int, also_valid: tuple[int, ...] = ()) -> Problem | None:
    """A gait id of the table, or one of ``also_valid`` (GaitCommand.AUTO where it means "release")."""
    if 0 <= gait < NUM_GAITS or gait in also_valid:
        return None
    return Problem("unknown gait id", f"{gait}; valid 0..{NUM_GAITS - 1} ({', '.join(NAMES)})"
                   + "".join(f" or {v}" for v in also_valid))


def gait_reference_problem(msg) -> Problem | None:
    """GaitReference: a stamp, finite numbers, known gait ids."""
    return (stamp_problem(msg.header.stamp)
            or non_finite_problem(foot_x_ref=msg.foot_x_ref, foot_y_ref=msg.foot_y_ref, foot_z_ref=msg.foot_z_ref,
                                  phase=msg.phase, transition_progress=msg.transition_progress,
                                  omega_stab=msg.omega_stab, velocity_command=msg.velocity_command)
            or gait_id_problem(msg.gait) or gait_id_problem(msg.target_gait))
