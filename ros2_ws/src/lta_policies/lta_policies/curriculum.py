"""A terrain curriculum for π_L on lta_sim's "curriculum" terrain (ours; the paper trains on flat
ground only, see docs/design.md, "A π_L that stays up on rough ground").

Each robot has a roughness level, the band of the terrain it is spawned on. An episode that runs
to its time limit while tracking its commands moves the robot one level up; a fall, or an
episode that kept far off its commands, one level down; a robot that masters the top level goes
to a random level, so that the easy bands are not forgotten (the scheme of Rudin et al.,
"Learning to walk in minutes", 2021, who judge tracking by the distance walked). Robots spawn on
their band's centre line, facing along it (+x), so that walking keeps them on it.

A share of the robots (``flat_share``, ours) can be held on the flat band for good: with every
robot earning its way up, the flat band empties (session 7: no robot of 256 on level 0 and 3 on
level 1 by iteration 2000), and a blind π_L trained only on rough bands lost its flat-ground
precision (Figure 3a flat contact error 12 -> 20 %, its feet on the ground in swing).

Why tracking counts: promoted for surviving alone, the policy learnt to survive the rough bands
by giving up its commands (session 5: in 1300 iterations the training velocity error rose from
0.35 to 0.72 and Figure 3a's flat cmd_err from 0.20 to 0.68, while h2's falls fell from 113 to 8).
"""

from __future__ import annotations

import numpy as np

from lta_sim.terrain import CURRICULUM_BAND_WIDTH, CURRICULUM_HALF_SIZE, CURRICULUM_MAX_HEIGHTS

NUM_LEVELS = len(CURRICULUM_MAX_HEIGHTS)
SPAWN_X_RANGE = (-CURRICULUM_HALF_SIZE + 2.0, -2.0)   # [m]: most of a 10 s episode stays on the field
SPAWN_Y_SPREAD = 1.0                                  # [m] about the band's centre line
SPAWN_YAW_SPREAD = 0.3                                # [rad] about +x
# An episode's mean ||v - v_cmd|| over [v_x, v_y, ω_z] (metrics.velocity_error): the shipped
# flat-trained π_L averaged 0.35 on the first levels; twice that is walking elsewhere.
PROMOTE_BELOW_ERROR = 0.35
DEMOTE_ABOVE_ERROR = 0.7
# An episode's mean share of feet off their reference contact (metrics.contact_error). Promoted on
# velocity alone, π_L learnt to drag its swing feet on rough bands (session 6: feet on the ground
# in swing rose from 3 % to 10 % of trot's foot-ticks on flat, Figure 3a flat contact error 12 -> 18 %),
# where iteration 500 averaged 0.17-0.18 on levels 0-1, 0.20 on 2-3 and 0.25 on 4-5.
PROMOTE_BELOW_CONTACT_ERROR = 0.22


class TerrainCurriculum:
    """Per-robot levels and spawn poses; pure numpy, its own random stream."""

    def __init__(self, num_envs: int, rng: np.random.Generator, initial_max_level: int = 3,
                 flat_share: float = 0.0) -> None:
        if not 0 <= initial_max_level < NUM_LEVELS:
            raise ValueError(f"initial_max_level must lie in [0, {NUM_LEVELS - 1}], got {initial_max_level}")
        if not 0.0 <= flat_share < 1.0:
            raise ValueError(f"flat_share must lie in [0, 1), got {flat_share}")
        self.rng = rng
        # The first robots are held flat (robots are interchangeable: which ones does not matter).
        self.held_flat = np.arange(num_envs) < int(flat_share * num_envs)
        self.levels = np.where(self.held_flat, 0, rng.integers(0, initial_max_level + 1, num_envs))

    @property
    def climbing_levels(self) -> np.ndarray:
        """The levels of the robots that earn theirs (not held flat)."""
        return self.levels[~self.held_flat]

    def update(self, ids: np.ndarray, fell: np.ndarray, velocity_error: np.ndarray,
               contact_error: np.ndarray) -> None:
        """Robots ``ids`` finished an episode; ``fell`` says which by falling, ``velocity_error``
        and ``contact_error`` are each one's means over the episode."""
        down = fell | (velocity_error > DEMOTE_ABOVE_ERROR)
        up = ~down & (velocity_error < PROMOTE_BELOW_ERROR) & (contact_error < PROMOTE_BELOW_CONTACT_ERROR)
        levels = self.levels[ids] + up.astype(int) - down.astype(int)
        mastered = levels >= NUM_LEVELS
        levels[mastered] = self.rng.integers(0, NUM_LEVELS, int(mastered.sum()))
        self.levels[ids] = np.where(self.held_flat[ids], 0, np.clip(levels, 0, NUM_LEVELS - 1))

    def state_dict(self) -> dict:
        return {"levels": self.levels.tolist()}

    def load_state_dict(self, state: dict) -> None:
        """Levels of a checkpoint; from a run with another number of robots, drawn from its levels."""
        saved = np.asarray(state["levels"], dtype=int)
        if saved.ndim != 1 or len(saved) == 0 or not ((0 <= saved) & (saved < NUM_LEVELS)).all():
            raise ValueError(f"terrain curriculum state: expected levels in [0, {NUM_LEVELS - 1}], got {saved}")
        levels = saved.copy() if len(saved) == len(self.levels) else self.rng.choice(saved, len(self.levels))
        self.levels = np.where(self.held_flat, 0, levels)

    def spawn(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(base_xy (k, 2), base_yaw (k,)) for robots ``ids`` on their levels' bands."""
        k = len(ids)
        centre_y = -CURRICULUM_HALF_SIZE + (self.levels[ids] + 0.5) * CURRICULUM_BAND_WIDTH
        xy = np.stack([self.rng.uniform(*SPAWN_X_RANGE, k),
                       centre_y + self.rng.uniform(-SPAWN_Y_SPREAD, SPAWN_Y_SPREAD, k)], axis=1)
        return xy, self.rng.uniform(-SPAWN_YAW_SPREAD, SPAWN_YAW_SPREAD, k)
