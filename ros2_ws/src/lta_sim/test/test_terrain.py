"""Terrains: heights to spec, seeded, and ``height(x, y)`` equal to what MuJoCo collides with."""

import mujoco
import numpy as np
import pytest

from lta_core.constants import NOMINAL_BASE_HEIGHT, NOMINAL_Q
from lta_sim.model import FOOT_FRICTION, build_model, model_index
from lta_sim.terrain import (CURRICULUM_BAND_WIDTH, CURRICULUM_HALF_SIZE, CURRICULUM_MAX_HEIGHTS,
                             FRACTAL_MAX_HEIGHT, HALF_SIZE, LOW_FRICTION, LOW_FRICTION_PATCH, STEP_HEIGHT,
                             TERRAINS, curriculum_level_at, make_terrain)


def _ray_heights(terrain, xy):
    """Surface height under each (x, y), found by casting rays down in the compiled model."""
    model = build_model(terrain)
    data = mujoco.MjData(model)
    data.qpos[2] = 50.0     # the robot, far above the rays
    mujoco.mj_forward(model, data)
    terrain_geoms = {i for i in range(model.ngeom) if model.geom_bodyid[i] == 0}
    geom = np.zeros(1, dtype=np.int32)
    heights = []
    for x, y in xy:
        dist = mujoco.mj_ray(model, data, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]),
                             None, 1, -1, geom)
        assert geom[0] in terrain_geoms
        heights.append(1.0 - dist)
    return np.array(heights)


@pytest.mark.parametrize("name", sorted(FRACTAL_MAX_HEIGHT))
def test_fractal_max_height_within_5_percent_of_spec(name):
    terrain = make_terrain(name, seed=3)
    model = build_model(terrain)
    hfield = model.hfield("terrain")
    data = model.hfield_data[hfield.adr[0]:hfield.adr[0] + hfield.nrow[0] * hfield.ncol[0]]
    compiled_span = hfield.size[2] * (data.max() - data.min())   # as MuJoCo collides with it
    spec = FRACTAL_MAX_HEIGHT[name]
    assert abs(compiled_span - spec) <= 0.05 * spec
    assert abs(terrain.max_height - spec) <= 0.05 * spec


@pytest.mark.parametrize("name", sorted(FRACTAL_MAX_HEIGHT))
def test_fractal_same_seed_same_heights_other_seed_different(name):
    a, b, c = make_terrain(name, 1), make_terrain(name, 1), make_terrain(name, 2)
    assert np.array_equal(a.heights, b.heights)
    assert np.abs(a.heights - c.heights).max() > 0.1 * FRACTAL_MAX_HEIGHT[name]


def test_fractal_is_rough_not_a_single_slope():
    h = make_terrain("h3", 0).heights
    rise_over_10cm = np.abs(np.diff(h[:, ::2], axis=1))       # grid step 0.05 m
    assert rise_over_10cm.max() > 0.01                           # bumps, at robot scale
    assert np.std(h) > 0.1 * FRACTAL_MAX_HEIGHT["h3"]
    assert 0.3 < np.mean(h == 0.0) < 0.7   # bumps on flat ground, as the authors' terrains


@pytest.mark.parametrize("name", ["h2", "steps", "low_friction"])
def test_height_function_matches_mujoco_surface(name):
    terrain = make_terrain(name, seed=5)
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(-1.0, 4.0, 60), rng.uniform(-1.5, 1.5, 60)])
    np.testing.assert_allclose(terrain.height(xy[:, 0], xy[:, 1]), _ray_heights(terrain, xy),
                               atol=1e-6)


@pytest.mark.parametrize("name", ["h1", "curriculum"])
def test_ground_goes_on_flat_beyond_the_heightfield(name):
    terrain = make_terrain(name, seed=5)
    edge = terrain.half_size
    # Across each edge and far beyond it: MuJoCo's surface, and the flat frame outside.
    xy = np.array([[edge - 0.3, 0.7], [edge + 0.3, 0.7], [edge + 40.0, -3.0], [-edge - 5.0, 2.0],
                   [1.0, edge + 0.2], [-2.0, -edge - 60.0], [edge + 10.0, edge + 10.0]])
    heights = terrain.height(xy[:, 0], xy[:, 1])
    np.testing.assert_allclose(heights, _ray_heights(terrain, xy), atol=1e-6)
    assert np.all(heights[1:] == 0.0)


def test_a_robot_walks_off_the_heightfield_onto_ground():
    from lta_sim.backend import MujocoBackend

    backend = MujocoBackend(num_envs=1, terrain="h1", seed=2)
    backend.reset(env_ids=np.array([0]), base_xy=np.array([[HALF_SIZE + 1.0, 0.0]]))
    for _ in range(100):
        _, truth = backend.step(np.tile(NOMINAL_Q, (1, 1)))
    assert not truth.fallen[0] and abs(truth.base_position[0, 2] - truth.base_height[0]) < 1e-9
    assert truth.base_height[0] > 0.8 * NOMINAL_BASE_HEIGHT


def test_curriculum_bands_rise_in_roughness_along_y():
    terrain = make_terrain("curriculum", seed=1)
    n = terrain.heights.shape[0]
    y = np.linspace(-CURRICULUM_HALF_SIZE, CURRICULUM_HALF_SIZE, n)
    level = curriculum_level_at(y)
    assert level[0] == 0 and level[-1] == len(CURRICULUM_MAX_HEIGHTS) - 1
    for k, top in enumerate(CURRICULUM_MAX_HEIGHTS):
        band = terrain.heights[level == k]
        assert band.shape[0] == pytest.approx(CURRICULUM_BAND_WIDTH / (2 * CURRICULUM_HALF_SIZE) * n, abs=1)
        # Each band peaks near its level's height (the field's own peak is 1 before scaling).
        assert band.max() <= top + 1e-12 and band.max() >= 0.6 * top
    assert curriculum_level_at(np.array([-1e3, 1e3])).tolist() == [0, len(CURRICULUM_MAX_HEIGHTS) - 1]


def test_steps_are_rectangular_bars_of_spec_height():
    terrain = make_terrain("steps")
    x = np.linspace(0.0, 3.0, 3001)
    z = terrain.height(x, np.zeros_like(x))
    assert set(np.round(np.unique(z), 9)) == {0.0, STEP_HEIGHT}
    assert z[0] == 0.0                      # the robot spawns on the floor


def test_flat_is_zero_everywhere():
    terrain = make_terrain("flat")
    assert np.all(terrain.height(np.array([-50.0, 0.0, 7.0]), np.array([3.0, 0.0, -9.0])) == 0)


def test_low_friction_patch_sets_the_contact_friction():
    terrain = make_terrain("low_friction")
    model = build_model(terrain)
    data = mujoco.MjData(model)
    x0, x1, y0, y1 = LOW_FRICTION_PATCH
    frictions = {}
    for where, x in (("floor", x0 - 1.0), ("patch", (x0 + x1) / 2)):
        mujoco.mj_resetData(model, data)
        sink = 0.002    # feet pressed a little into the surface
        data.qpos[0:3] = [x, (y0 + y1) / 2, terrain.height(x, 0.0) + NOMINAL_BASE_HEIGHT - sink]
        data.qpos[3] = 1.0
        data.qpos[model_index(model).joint_qpos] = NOMINAL_Q
        mujoco.mj_forward(model, data)
        frictions[where] = {round(float(c.friction[0]), 6) for c in data.contact[:data.ncon]}
    assert frictions["patch"] == {LOW_FRICTION}
    assert frictions["floor"] == {FOOT_FRICTION}


def test_unknown_terrain_raises_one_line_listing_valid_names():
    with pytest.raises(ValueError) as err:
        make_terrain("moon")
    message = str(err.value)
    assert "\n" not in message and "moon" in message
    assert all(name in message for name in TERRAINS)
