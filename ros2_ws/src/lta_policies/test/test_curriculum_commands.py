"""The robust recipe's parts: the terrain curriculum, per-gait command ranges with v_y."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from lta_bgs.gaits import NUM_GAITS, PRONK, STAND, TROT
from lta_policies.commands import FAST_FLOOR, SIDEWAYS_FLOOR, WIDE_COMMANDS, CommandConfig, RandomCommands
from lta_policies.curriculum import (DEMOTE_ABOVE_ERROR, NUM_LEVELS, PROMOTE_BELOW_CONTACT_ERROR, PROMOTE_BELOW_ERROR,
                                    TerrainCurriculum)
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_sim.terrain import CURRICULUM_BAND_WIDTH, CURRICULUM_HALF_SIZE, curriculum_level_at


def test_levels_rise_on_a_tracked_episode_fall_on_a_fall_or_lost_commands():
    curriculum = TerrainCurriculum(7, np.random.default_rng(0), initial_max_level=0)
    assert (curriculum.levels == 0).all()
    curriculum.levels[:] = 3
    ids = np.arange(7)
    fell = np.array([False, False, False, False, True, True, False])
    error = np.array([0.1, PROMOTE_BELOW_ERROR + 0.01, DEMOTE_ABOVE_ERROR - 0.01, DEMOTE_ABOVE_ERROR + 0.01,
                      0.1, 0.9, 0.1])
    contact = np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.1, PROMOTE_BELOW_CONTACT_ERROR + 0.01])
    curriculum.update(ids, fell, error, contact)
    # Tracked: up; survived but loosely: stays; survived far off its command: down; fell: down;
    # tracked its command but off its gait's contacts: stays.
    assert curriculum.levels.tolist() == [4, 3, 3, 2, 2, 2, 3]
    curriculum.levels[:] = 0
    curriculum.update(ids, np.ones(7, dtype=bool), np.zeros(7), np.zeros(7))
    assert curriculum.levels.tolist() == [0] * 7                     # no level below 0
    curriculum.levels[:] = NUM_LEVELS - 1
    curriculum.update(np.array([0, 1]), np.array([True, False]), np.array([0.1, 0.1]), np.zeros(2))
    assert curriculum.levels[0] == NUM_LEVELS - 2
    assert 0 <= curriculum.levels[1] < NUM_LEVELS                    # mastered: a random level
    with pytest.raises(ValueError, match="initial_max_level"):
        TerrainCurriculum(2, np.random.default_rng(0), initial_max_level=NUM_LEVELS)


def test_robots_held_flat_stay_on_the_flat_band_whatever_their_episodes_and_a_checkpoint_say():
    curriculum = TerrainCurriculum(8, np.random.default_rng(2), flat_share=0.3)   # 2 of 8 (floor)
    held = curriculum.held_flat
    assert held.tolist() == [True, True] + [False] * 6 and (curriculum.levels[held] == 0).all()
    ids = np.arange(8)
    for _ in range(3):   # tracked episodes: the others climb, the held ones stay
        curriculum.update(ids, np.zeros(8, dtype=bool), np.zeros(8), np.zeros(8))
    assert (curriculum.levels[held] == 0).all() and (curriculum.levels[~held] >= 3).all()
    assert curriculum.climbing_levels.tolist() == curriculum.levels[~held].tolist()
    curriculum.load_state_dict({"levels": [5] * 8})   # a checkpoint saved without the share
    assert curriculum.levels.tolist() == [0, 0] + [5] * 6
    same = TerrainCurriculum(8, np.random.default_rng(2))                          # no share: as before
    assert not same.held_flat.any() and same.climbing_levels.tolist() == same.levels.tolist()
    for bad in (-0.1, 1.0):
        with pytest.raises(ValueError, match="flat_share"):
            TerrainCurriculum(4, np.random.default_rng(0), flat_share=bad)


def test_mastering_the_top_level_sends_robots_across_all_levels():
    curriculum = TerrainCurriculum(4000, np.random.default_rng(1))
    curriculum.levels[:] = NUM_LEVELS - 1
    curriculum.update(np.arange(4000), np.zeros(4000, dtype=bool), np.zeros(4000), np.zeros(4000))
    counts = np.bincount(curriculum.levels, minlength=NUM_LEVELS)
    assert counts.min() > 0.6 * 4000 / NUM_LEVELS


def test_the_curricula_state_survives_a_round_trip_and_is_checked():
    curriculum = TerrainCurriculum(5, np.random.default_rng(3))
    curriculum.levels[:] = [0, 2, 4, 6, 7]
    other = TerrainCurriculum(5, np.random.default_rng(4))
    other.load_state_dict(curriculum.state_dict())
    assert other.levels.tolist() == [0, 2, 4, 6, 7]
    bigger = TerrainCurriculum(50, np.random.default_rng(5))   # a resume with more robots
    bigger.load_state_dict({"levels": [1, 5]})
    assert set(bigger.levels.tolist()) == {1, 5}
    for bad in ([], [NUM_LEVELS], [-1]):
        with pytest.raises(ValueError, match="terrain curriculum state"):
            other.load_state_dict({"levels": bad})
    commands = RandomCommands(4, 0.01, np.random.default_rng(0), WIDE_COMMANDS)
    commands.reach = 0.85
    commands.widen(np.array([0.2, 0.1]))
    restored = RandomCommands(4, 0.01, np.random.default_rng(1), WIDE_COMMANDS)
    restored.load_state_dict(commands.state_dict())
    assert restored.reach == 0.85
    restored.widen(np.array([0.2, 0.1]))       # the half-counted generation completes: wider
    assert restored.reach == pytest.approx(0.9)
    with pytest.raises(ValueError, match="reach"):
        restored.load_state_dict({"reach": 1.5, "ended": []})


def test_robots_spawn_on_their_levels_band_facing_along_it():
    curriculum = TerrainCurriculum(40, np.random.default_rng(2))
    curriculum.levels[:] = np.arange(40) % NUM_LEVELS
    xy, yaw = curriculum.spawn(np.arange(40))
    np.testing.assert_array_equal(curriculum_level_at(xy[:, 1]), curriculum.levels)
    assert np.all(np.abs(xy[:, 0]) < CURRICULUM_HALF_SIZE) and np.all(np.abs(yaw) < 0.5)
    centre = -CURRICULUM_HALF_SIZE + (curriculum.levels + 0.5) * CURRICULUM_BAND_WIDTH
    assert np.all(np.abs(xy[:, 1] - centre) <= 1.0)


def test_the_env_spawns_on_the_bands_judges_by_the_episode_means_and_logs_the_mean_level():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=8, threads=1, terrain="curriculum", episode_seconds=0.3))
    levels = env.curriculum.levels.copy()
    assert levels.max() <= 3     # the first levels: flat up to h1-like
    np.testing.assert_array_equal(curriculum_level_at(env.truth.base_position[:, 1]), levels)
    judged = []
    update = env.curriculum.update
    env.curriculum.update = lambda *args: (judged.append(args), update(*args))
    for _ in range(env.max_episode_length):
        _, _, done, extras = env.step(torch.zeros(8, 12))
    assert done.all() and extras["time_outs"].all()
    ((ids, fell, velocity_error, contact_error),) = judged
    # The curriculum judged every robot by its episode's means, those the log reports.
    assert ids.tolist() == list(range(8)) and not fell.any()
    assert extras["log"]["/episode/velocity_error"] == pytest.approx(velocity_error.mean())
    assert extras["log"]["/episode/contact_error"] == pytest.approx(contact_error.mean())
    up = (velocity_error < PROMOTE_BELOW_ERROR) & (contact_error < PROMOTE_BELOW_CONTACT_ERROR)
    down = velocity_error > DEMOTE_ABOVE_ERROR
    assert up.any() and (~up).any()   # zero actions: some robots keep their gait's contacts, some not
    np.testing.assert_array_equal(env.curriculum.levels, np.clip(levels + up - down, 0, NUM_LEVELS - 1))
    # Spawned on the new bands.
    np.testing.assert_array_equal(curriculum_level_at(env.truth.base_position[:, 1]), env.curriculum.levels)
    assert extras["log"]["/episode/terrain_level"] == pytest.approx(env.curriculum.levels.mean())


def _sample(cfg: CommandConfig, n: int = 3000, seconds: float = 20.0):
    commands = RandomCommands(n, 0.01, np.random.default_rng(3), cfg)
    commands.reset(np.arange(n))
    v, g = [], []
    for t in np.arange(0.0, seconds, 0.05):
        v_cmd, gait = commands.update(np.full(n, t))
        v.append(v_cmd.copy())
        g.append(gait.copy())
    return np.concatenate(v), np.concatenate(g)


def test_table_4_commands_have_no_v_y_and_v_x_up_to_1_5():
    v, gait = _sample(CommandConfig(), n=500)
    assert np.all(v[:, 1] == 0) and v[:, 0].min() >= 0 and 1.4 < v[:, 0].max() <= 1.5
    assert np.all(v[gait == STAND] == 0)


def test_wide_commands_follow_each_gaits_range():
    v, gait = _sample(dataclasses.replace(WIDE_COMMANDS, initial_reach=1.0))
    vx_max, vy_max = np.asarray(WIDE_COMMANDS.vx_max_by_gait), np.asarray(WIDE_COMMANDS.vy_max_by_gait)
    assert np.all(v[:, 0] <= vx_max[gait] + 1e-12) and np.all(np.abs(v[:, 1]) <= vy_max[gait] + 1e-12)
    assert np.all(v[gait == STAND] == 0)
    for g in range(NUM_GAITS):
        if vx_max[g] > 0:   # each range is used up to near its end
            assert v[gait == g, 0].max() > 0.9 * vx_max[g]
    trot = v[gait == TROT]
    assert np.abs(trot[:, 1]).max() > 0.45 and 0.3 < np.mean(trot[:, 1] != 0) < 0.7
    assert np.abs(v[:, 2]).max() > 0.95


def test_backward_commands_reach_a_fraction_of_each_gaits_range():
    cfg = dataclasses.replace(WIDE_COMMANDS, initial_reach=1.0, backward_fraction=0.25, zero_speed_share=0.0)
    v, gait = _sample(cfg)
    moving = gait != STAND
    backward = v[moving, 0] < 0
    assert abs(backward.mean() - 0.25 / 1.25) < 0.03      # U(-0.25, 1): a fifth of the commands
    vx_max = np.asarray(cfg.vx_max_by_gait)[gait[moving]]
    assert np.all(v[moving, 0] >= -0.25 * vx_max - 1e-12)
    assert v[gait == TROT, 0].min() < -0.45                # trot: down to -0.5 m/s
    table4 = RandomCommands(2000, 0.01, np.random.default_rng(0), CommandConfig(backward_fraction=0.2))
    table4.update(np.zeros(2000))
    assert -0.3 <= table4.v_to[:, 0].min() < -0.25        # Table 4's U(0, 1.5) becomes U(-0.3, 1.5)
    assert _sample(WIDE_COMMANDS)[0][:, 0].min() >= 0.0    # the recipes' default: forward only


def test_a_fast_share_draws_that_share_from_the_top_quarter_of_each_gaits_range():
    def top_quarter(fast_share):
        cfg = dataclasses.replace(WIDE_COMMANDS, fast_share=fast_share, zero_speed_share=0.0)
        commands = RandomCommands(20000, 0.01, np.random.default_rng(5), cfg)
        commands.update(np.zeros(20000))
        fraction = commands.v_to[:, 0]            # the drawn fraction of the gait's range
        assert fraction.min() >= 0.0 and fraction.max() <= 1.0
        return np.mean(fraction >= FAST_FLOOR)
    assert abs(top_quarter(0.0) - (1 - FAST_FLOOR)) < 0.015
    assert abs(top_quarter(0.4) - (0.4 + 0.6 * (1 - FAST_FLOOR))) < 0.015   # the share, plus uniform's quarter


def test_a_sideways_share_draws_that_share_as_steps_sideways_from_the_top_half_of_the_range():
    def sideways(share):
        cfg = dataclasses.replace(WIDE_COMMANDS, sideways_share=share, zero_speed_share=0.0)
        commands = RandomCommands(20000, 0.01, np.random.default_rng(6), cfg)
        commands.update(np.zeros(20000))
        v = commands.v_to                         # fractions of the gait's range in x and y
        return (v[:, 0] == 0) & (v[:, 2] == 0), v[:, 1]
    pure, _ = sideways(0.0)
    assert not pure.any()                         # without it every command turns and moves forward
    pure, vy = sideways(0.25)
    assert abs(pure.mean() - 0.25) < 0.015
    assert np.abs(vy[pure]).min() >= SIDEWAYS_FLOOR and np.abs(vy[pure]).max() <= 1.0
    assert abs(np.mean(vy[pure] > 0) - 0.5) < 0.03   # both ways alike
    with pytest.raises(ValueError, match="sideways_share needs per-gait ranges"):
        CommandConfig(sideways_share=0.1)             # Table 4's ranges have no v_y


def test_the_ranges_widen_only_while_the_episodes_track_their_commands():
    commands = RandomCommands(4, 0.01, np.random.default_rng(4), WIDE_COMMANDS)
    assert commands.reach == WIDE_COMMANDS.initial_reach == 0.6
    v, gait = _sample(WIDE_COMMANDS)
    assert v[:, 0].max() <= 0.6 * max(WIDE_COMMANDS.vx_max_by_gait) + 1e-12 and v[:, 0].max() > 1.4
    commands.widen(np.array([0.1, 0.1, 0.1]))         # fewer episodes than robots: no decision yet
    assert commands.reach == 0.6
    commands.widen(np.array([0.9]))                   # a generation of 4, mean 0.3 (not < 0.3): far off
    commands.widen(np.array([]))                      # no episode ended
    assert commands.reach == 0.6
    for _ in range(20):
        commands.widen(np.array([0.1, 0.2, 0.1, 0.2]))   # tracked: wider, up to the full ranges
    assert commands.reach == 1.0


def test_the_env_widens_the_robust_ranges_and_logs_the_reach():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=4, threads=1, episode_seconds=0.05, commands=WIDE_COMMANDS))
    for _ in range(env.max_episode_length):
        _, _, done, extras = env.step(torch.zeros(4, 12))
    assert done.all()   # a generation standing at a zero command tracks it: the ranges widen
    assert extras["log"]["/episode/command_reach"] == pytest.approx(0.6 + WIDE_COMMANDS.reach_step)
    flat = LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1, episode_seconds=0.05))
    for _ in range(flat.max_episode_length):
        _, _, _, extras = flat.step(torch.zeros(2, 12))
    assert "/episode/command_reach" not in extras["log"]     # Table 4's ranges stay fixed


def test_on_a_terrain_curriculum_only_the_flat_band_judges_the_command_range():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=4, threads=1, episode_seconds=0.05, commands=WIDE_COMMANDS,
                                            terrain="curriculum", flat_share=0.5))
    env.curriculum.levels[:] = [0, 0, 0, NUM_LEVELS - 1]   # robots 0, 1 held flat, 2 climbed back down
    judged = []
    env._widen_commands = judged.append
    for _ in range(env.max_episode_length):
        env.step(torch.zeros(4, 12))
    assert len(judged) == 1 and len(judged[0]) == 3   # the robot on the top band is not judged


def test_robots_on_bands_rougher_than_h1_are_commanded_at_most_the_rough_speed_limit():
    cfg = dataclasses.replace(WIDE_COMMANDS, initial_reach=1.0, fast_share=1.0, zero_speed_share=0.0,
                              backward_fraction=0.25)
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=6, threads=1, episode_seconds=0.5, commands=cfg,
                                            terrain="curriculum", rough_speed_limit=0.8))
    env.curriculum.levels[:] = [0, 1, 2, 3, 4, NUM_LEVELS - 1]   # levels 0-2: up to h1's roughness
    source = env.commands
    fast_on_flat = False
    for _ in range(40):
        env.step(torch.zeros(6, 12))
        assert np.all(np.abs(env.v_cmd[3:, 0]) <= 0.8 + 1e-12)
        np.testing.assert_array_equal(env.v_cmd[:3], source.v_cmd[:3])   # the flat band's as drawn
        fast_on_flat |= bool(np.any(env.v_cmd[:3, 0] > 0.8))
    assert fast_on_flat and np.any(source.v_cmd[3:, 0] > 0.8)           # the source keeps its own
    for terrain, limit in (("flat", 1.0), ("curriculum", 0.0)):
        with pytest.raises(ValueError, match="rough_speed_limit must be a speed > 0 on the curriculum terrain"):
            LocomotionEnvConfig(terrain=terrain, rough_speed_limit=limit)


def test_command_ranges_are_checked():
    with pytest.raises(ValueError, match="one per gait"):
        CommandConfig(vx_max_by_gait=(1.0,) * 3, vy_max_by_gait=(0.0,) * 3)
    with pytest.raises(ValueError, match="come together"):
        CommandConfig(vx_max_by_gait=(1.0,) * NUM_GAITS)
    with pytest.raises(ValueError, match="lateral_share"):
        CommandConfig(lateral_share=1.5)
    with pytest.raises(ValueError, match="initial_reach"):
        CommandConfig(initial_reach=0.0)
    with pytest.raises(ValueError, match="scales per-gait ranges"):   # Table 4's one range has no reach
        CommandConfig(initial_reach=0.6)
    assert WIDE_COMMANDS.has_curriculum and not dataclasses.replace(WIDE_COMMANDS, initial_reach=1.0).has_curriculum
    for share in ("zero_speed_share", "fast_share", "sideways_share", "backward_fraction"):
        with pytest.raises(ValueError, match=share):
            CommandConfig(**{share: -0.1})


def test_gait_weights_draw_each_gait_in_proportion_and_bad_weights_are_refused():
    weights = (1.0, 1.0, 1.0, 1.0, 3.0, 1.0, 1.0, 0.0)   # pronk three times, hop never
    commands = RandomCommands(40000, 0.01, np.random.default_rng(6), dataclasses.replace(WIDE_COMMANDS,
                                                                                        gait_weights=weights))
    _, gait = commands.update(np.zeros(40000))
    share = np.bincount(gait, minlength=len(weights)) / len(gait)
    np.testing.assert_allclose(share, np.asarray(weights) / sum(weights), atol=0.01)
    uniform = RandomCommands(40000, 0.01, np.random.default_rng(6), WIDE_COMMANDS).update(np.zeros(40000))[1]
    assert abs(np.mean(uniform == PRONK) - 1 / 8) < 0.01
    for bad in ((1.0,) * 7, (1.0,) * 7 + (-1.0,), (1.0,) * 7 + (math.nan,), (0.0,) * 8):
        with pytest.raises(ValueError, match="gait_weights needs 8 finite weights"):
            CommandConfig(gait_weights=bad)
