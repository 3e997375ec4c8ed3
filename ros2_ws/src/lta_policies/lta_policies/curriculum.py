"""A terrain curriculum for π_L on lta_sim's "curriculum" terrain (ours; the paper trains on flat
ground only, see docs/design.md, "A π_L that stays up on rough ground").

Each robot has a roughness level, the band of the terrain it is spawned on. An episode that runs
to its time limit moves the robot one level up, a fall one level down; a robot that masters the
top level goes to a random level, so that the easy bands are not forgotten (the scheme of
Rudin et al., "Learning to walk in minutes", 2021). Robots spawn on their band's centre line,
facing along it (+x), so that walking keeps them on it.
"""

from __future__ import annotations

import numpy as np

from lta_sim.terrain import CURRICULUM_BAND_WIDTH, CURRICULUM_HALF_SIZE, CURRICULUM_MAX_HEIGHTS

NUM_LEVELS = len(CURRICULUM_MAX_HEIGHTS)
SPAWN_X_RANGE = (-CURRICULUM_HALF_SIZE + 2.0, -2.0)   # [m]: most of a 10 s episode stays on the field
SPAWN_Y_SPREAD = 1.0                                  # [m] about the band's centre line
SPAWN_YAW_SPREAD = 0.3                                # [rad] about +x


class TerrainCurriculum:
    """Per-robot levels and spawn poses; pure numpy, its own random stream."""

    def __init__(self, num_envs: int, rng: np.random.Generator, initial_max_level: int = 3) -> None:
        if not 0 <= initial_max_level < NUM_LEVELS:
            raise ValueError(f"initial_max_level must lie in [0, {NUM_LEVELS - 1}], got {initial_max_level}")
        self.rng = rng
        self.levels = rng.integers(0, initial_max_level + 1, num_envs)

    def update(self, ids: np.ndarray, fell: np.ndarray) -> None:
        """Robots ``ids`` finished an episode; ``fell`` (len(ids),) says which by falling."""
        levels = self.levels[ids] + np.where(fell, -1, 1)
        mastered = levels >= NUM_LEVELS
        levels[mastered] = self.rng.integers(0, NUM_LEVELS, int(mastered.sum()))
        self.levels[ids] = np.clip(levels, 0, NUM_LEVELS - 1)

    def spawn(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(base_xy (k, 2), base_yaw (k,)) for robots ``ids`` on their levels' bands."""
        k = len(ids)
        centre_y = -CURRICULUM_HALF_SIZE + (self.levels[ids] + 0.5) * CURRICULUM_BAND_WIDTH
        xy = np.stack([self.rng.uniform(*SPAWN_X_RANGE, k),
                       centre_y + self.rng.uniform(-SPAWN_Y_SPREAD, SPAWN_Y_SPREAD, k)], axis=1)
        return xy, self.rng.uniform(-SPAWN_YAW_SPREAD, SPAWN_YAW_SPREAD, k)
