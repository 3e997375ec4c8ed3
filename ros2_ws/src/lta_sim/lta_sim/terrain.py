"""Terrains the A1 walks on: a flat floor, fractal heightfields h1..h3, steps, a slippery board.

A ``Terrain`` is plain data (a height grid or a plane, plus boxes lying on it)
with a vectorised ``height(x, y)`` that agrees with what MuJoCo collides against, so a robot
can be spawned on the surface and its base height above the terrain computed for N robots
at once. ``add_to_spec`` puts the terrain into a ``mujoco.MjSpec``.

The terrains are the paper's: fractal noise with maximum heights 0, 0.06, 0.13 and 0.20 m
(h0..h3, Figure 2 caption) laid as the authors do in RaiSim (ihcr/learning_to_adapt): Perlin
fBm of 4 octaves, lacunarity 2, gain 0.25, base frequency 3 /m, shifted down by half its range
onto a ground plane, so only its upper half shows: bumps on flat ground. And 0.05 m
rectangular steps (Figure 3c).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

TERRAINS = ("flat", "h1", "h2", "h3", "steps", "low_friction", "curriculum")

FRACTAL_MAX_HEIGHT = {"h1": 0.06, "h2": 0.13, "h3": 0.20}   # [m], paper Figure 2 caption
FRACTAL_OCTAVES = 4
FRACTAL_LACUNARITY = 2.0
FRACTAL_GAIN = 0.25
# The authors' rough-terrain runs use RaiSim frequency 3 (their demo script, and the terr_freq
# column of their Figure 4 files); RaiSim's noise lattice is in metres, so 3 cycles/m. The
# footholds in their Figure 4 rough-terrain file are flat ground half the time, as here.
FRACTAL_BASE_FREQUENCY = 3.0    # [1/m]

# Figure 3c: 0.05 m rectangular steps. Read from the authors' data for that figure: the feet
# rise 0.05 m and come down again about every 0.8 m of travel, so the steps are bars across
# the path (boxes, so their edges are square), not a staircase.
STEP_HEIGHT = 0.05              # [m]
STEP_DEPTH = 0.3                # bar length along x [m]
STEP_PERIOD = 0.8               # bar-to-bar distance along x [m]
STEP_START_X = 0.4              # first bar's near edge; the robot spawns at x = 0 [m]
STEP_COUNT = 12

# A slippery board lying on the flat floor, like the paper's low-friction board (Figure 6d).
LOW_FRICTION = 0.2
LOW_FRICTION_PATCH = (1.0, 3.0, -1.0, 1.0)   # x_min, x_max, y_min, y_max [m]
LOW_FRICTION_THICKNESS = 0.005  # [m]

HALF_SIZE = 10.0                # heightfields span [-10, 10] m in x and y
RESOLUTION = 0.05               # heightfield grid spacing [m]
HFIELD_DEPTH = 0.1              # solid below the lowest point, for MuJoCo's collision [m]
# Flat ground at z = 0 framing every heightfield, so that a robot walking past its edge keeps
# walking (without it the world ended at +-10 m and the robot fell off it).
FRAME_WIDTH = 100.0             # [m] beyond the heightfield on each side
FRAME_THICKNESS = 1.0           # [m]

# "curriculum" (training only, ours): bands along y, each of one roughness level, laid on one
# fBm field; band k has its highest point at CURRICULUM_MAX_HEIGHTS[k]. Level 0 is flat, levels
# 2, 4 and 6 are as rough as h1, h2 and h3, level 7 is rougher than anything evaluated.
CURRICULUM_MAX_HEIGHTS = (0.0, 0.03, 0.06, 0.095, 0.13, 0.165, 0.20, 0.24)   # [m]
CURRICULUM_HALF_SIZE = 20.0     # [m]; a band is 40 m long in x
CURRICULUM_BAND_WIDTH = 2 * CURRICULUM_HALF_SIZE / len(CURRICULUM_MAX_HEIGHTS)   # 5 m in y


@dataclass(frozen=True)
class Block:
    """A box: x_min, x_max, y_min, y_max [m], its top [m], a friction coefficient that overrides
    the feet's if given, and its bottom [m] (0: lying on the floor)."""

    bounds: tuple[float, float, float, float]
    top: float
    friction: float | None = None
    bottom: float = 0.0


@dataclass(frozen=True)
class Terrain:
    """One terrain: a plane at z = 0 or, when ``heights`` is given, an (n, n) height grid [m]
    (rows along y, columns along x, spanning [-half_size, half_size] in both); plus blocks."""

    name: str
    seed: int
    heights: np.ndarray | None = None
    blocks: tuple[Block, ...] = ()
    half_size: float = HALF_SIZE

    @property
    def max_height(self) -> float:
        """Highest point above the lowest one [m]."""
        top = max((b.top for b in self.blocks), default=0.0)
        if self.heights is None:
            return top
        return max(float(self.heights.max() - self.heights.min()), top)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Terrain height [m] under world points (x, y), any matching shapes.

        On a heightfield this is MuJoCo's own surface: each grid cell is two triangles split
        along the diagonal from (row, col) to (row + 1, col + 1). Outside the grid it is the
        frame's flat ground, z = 0.
        """
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        z = np.zeros(x.shape) if self.heights is None else self._grid_height(x, y)
        for b in self.blocks:
            x0, x1, y0, y1 = b.bounds
            on = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
            z = np.where(on, np.maximum(z, b.top), z)
        return z

    def _grid_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        inside = (np.abs(x) <= self.half_size) & (np.abs(y) <= self.half_size)
        return np.where(inside, self._grid_surface(x, y), 0.0)

    def _grid_surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        h = self.heights
        n_row, n_col = h.shape
        u = np.clip((x + self.half_size) / (2 * self.half_size) * (n_col - 1), 0, n_col - 1)
        v = np.clip((y + self.half_size) / (2 * self.half_size) * (n_row - 1), 0, n_row - 1)
        c = np.minimum(u.astype(int), n_col - 2)
        r = np.minimum(v.astype(int), n_row - 2)
        fx, fy = u - c, v - r
        h00, h01 = h[r, c], h[r, c + 1]
        h10, h11 = h[r + 1, c], h[r + 1, c + 1]
        upper = fy >= fx    # triangle (r, c), (r + 1, c), (r + 1, c + 1)
        return np.where(
            upper,
            h00 + fx * (h11 - h10) + fy * (h10 - h00),
            h00 + fx * (h01 - h00) + fy * (h11 - h01),
        )

    def add_to_spec(self, spec: mujoco.MjSpec, *, contype: int, conaffinity: int) -> None:
        """Add the ground (geom ``terrain``) and the blocks (``block<i>``) to ``spec``."""
        body = spec.worldbody
        colour = [0.5, 0.6, 0.7, 1]
        if self.heights is None:
            body.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                          contype=contype, conaffinity=conaffinity, rgba=colour)
        else:
            lo = float(self.heights.min())
            span = max(float(self.heights.max()) - lo, 1e-6)
            n_row, n_col = self.heights.shape
            # MuJoCo normalises the elevation data to [0, 1] and scales it by size[2].
            spec.add_hfield(name="terrain", nrow=n_row, ncol=n_col,
                            size=[self.half_size, self.half_size, span, HFIELD_DEPTH],
                            userdata=((self.heights - lo) / span).ravel().tolist())
            body.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                          pos=[0, 0, lo], contype=contype, conaffinity=conaffinity, rgba=colour)
        for i, b in enumerate(self.blocks):
            x0, x1, y0, y1 = b.bounds
            geom = body.add_geom(name=f"block{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                 pos=[(x0 + x1) / 2, (y0 + y1) / 2, (b.top + b.bottom) / 2],
                                 size=[(x1 - x0) / 2, (y1 - y0) / 2, (b.top - b.bottom) / 2],
                                 contype=contype, conaffinity=conaffinity, rgba=colour)
            if b.friction is not None:
                # Priority 2 beats the feet's 1, so the block's friction is the contact's.
                geom.friction = [b.friction, 0.005, 0.0001]
                geom.priority = 2
                geom.rgba = [0.85, 0.85, 0.95, 1]


def make_terrain(name: str, seed: int = 0) -> Terrain:
    """The terrain called ``name`` (one of ``TERRAINS``); ``seed`` fixes the fractal noise."""
    if name not in TERRAINS:
        raise ValueError(f"unknown terrain {name!r}; valid terrains: {', '.join(TERRAINS)}")
    if name in FRACTAL_MAX_HEIGHT:
        n = int(round(2 * HALF_SIZE / RESOLUTION)) + 1
        return Terrain(name, seed, heights=fractal_heights(n, 2 * HALF_SIZE, FRACTAL_MAX_HEIGHT[name], seed),
                       blocks=frame_blocks(HALF_SIZE))
    if name == "curriculum":
        return curriculum_terrain(seed)
    if name == "steps":
        bars = tuple(
            Block((x0, x0 + STEP_DEPTH, -HALF_SIZE, HALF_SIZE), STEP_HEIGHT)
            for x0 in STEP_START_X + STEP_PERIOD * np.arange(STEP_COUNT)
        )
        return Terrain(name, seed, blocks=bars)
    if name == "low_friction":
        board = Block(LOW_FRICTION_PATCH, LOW_FRICTION_THICKNESS, LOW_FRICTION)
        return Terrain(name, seed, blocks=(board,))
    return Terrain(name, seed)


def frame_blocks(half_size: float) -> tuple[Block, ...]:
    """Four slabs with their top at z = 0 around the square [-half_size, half_size]^2."""
    outer, lo = half_size + FRAME_WIDTH, -FRAME_THICKNESS
    return (Block((-outer, outer, half_size, outer), 0.0, bottom=lo),
            Block((-outer, outer, -outer, -half_size), 0.0, bottom=lo),
            Block((half_size, outer, -half_size, half_size), 0.0, bottom=lo),
            Block((-outer, -half_size, -half_size, half_size), 0.0, bottom=lo))


def curriculum_level_at(y: np.ndarray) -> np.ndarray:
    """The roughness level of the curriculum terrain's band under world y (any shape)."""
    band = np.floor((np.asarray(y, dtype=float) + CURRICULUM_HALF_SIZE) / CURRICULUM_BAND_WIDTH)
    return np.clip(band, 0, len(CURRICULUM_MAX_HEIGHTS) - 1).astype(int)


def curriculum_terrain(seed: int) -> Terrain:
    """Bands of rising roughness along y on one fBm field (see CURRICULUM_MAX_HEIGHTS)."""
    n = int(round(2 * CURRICULUM_HALF_SIZE / RESOLUTION)) + 1
    unit = fractal_heights(n, 2 * CURRICULUM_HALF_SIZE, 1.0, seed)
    y = np.linspace(-CURRICULUM_HALF_SIZE, CURRICULUM_HALF_SIZE, n)
    scale = np.asarray(CURRICULUM_MAX_HEIGHTS)[curriculum_level_at(y)]
    return Terrain("curriculum", seed, heights=unit * scale[:, None], blocks=frame_blocks(CURRICULUM_HALF_SIZE),
                   half_size=CURRICULUM_HALF_SIZE)


def fractal_heights(
    n: int,
    extent: float,
    max_height: float,
    seed: int,
    *,
    octaves: int = FRACTAL_OCTAVES,
    lacunarity: float = FRACTAL_LACUNARITY,
    gain: float = FRACTAL_GAIN,
    base_frequency: float = FRACTAL_BASE_FREQUENCY,
) -> np.ndarray:
    """An (n, n) grid of fractal (fBm) Perlin noise over a square of side ``extent`` [m]: the
    part above the noise's mid-level, scaled so the highest point is ``max_height``; the rest
    is flat ground at 0. Octave k has frequency base_frequency * lacunarity**k and amplitude
    gain**k."""
    rng = np.random.default_rng(seed)
    coords = np.linspace(0.0, extent, n)
    x, y = np.meshgrid(coords, coords)      # rows along y, columns along x
    total = np.zeros((n, n))
    for k in range(octaves):
        f = base_frequency * lacunarity**k
        # Perlin noise is 0 on its lattice; a random shift per octave keeps the octaves'
        # lattices apart, else every metre would be a line of one height.
        dx, dy = rng.uniform(0.0, 1.0, 2)
        total += gain**k * _perlin(x * f + dx, y * f + dy, rng)
    # Perlin noise is symmetric about 0, its mid-level: the authors' heightOffset of -zScale/2.
    bumps = np.maximum(total, 0.0)
    return bumps * (max_height / bumps.max())


def _perlin(x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """2-D gradient (Perlin) noise at lattice coordinates (x, y), random unit gradients."""
    nx, ny = int(np.floor(x.max())) + 2, int(np.floor(y.max())) + 2
    angle = rng.uniform(0.0, 2 * np.pi, size=(ny, nx))
    gx, gy = np.cos(angle), np.sin(angle)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0

    def dot(dx: int, dy: int) -> np.ndarray:
        i, j = y0 + dy, x0 + dx
        return gx[i, j] * (fx - dx) + gy[i, j] * (fy - dy)

    sx, sy = _fade(fx), _fade(fy)
    bottom = dot(0, 0) + sx * (dot(1, 0) - dot(0, 0))
    top = dot(0, 1) + sx * (dot(1, 1) - dot(0, 1))
    return bottom + sy * (top - bottom)


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6 - 15) + 10)
