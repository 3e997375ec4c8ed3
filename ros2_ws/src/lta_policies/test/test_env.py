"""The π_L env: shapes, variants, resets, and a smoke training run through the CLI."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig, feet_in_yaw_frame
from lta_policies.ppo_config import load_actor
from lta_policies.evaluate import main as evaluate_main
from lta_policies.ship import main as ship_main
from lta_policies.train import main as train_main


@pytest.mark.parametrize("variant, obs_dim", [("bio", 69), ("no_beta", 57), ("no_se", 69)])
def test_observation_sizes_follow_the_paper(variant, obs_dim):
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=4, variant=variant, threads=1))
    obs, reward, done, extras = env.step(torch.zeros(4, 12))
    assert obs["policy"].shape == (4, obs_dim)
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(reward).all()
    assert reward.shape == done.shape == (4,)


def test_no_se_trains_on_the_simulators_base_state_with_noisy_joints_and_is_evaluated_on_the_estimator():
    def state(variant, source=None):
        env = LocomotionEnv(LocomotionEnvConfig(num_envs=3, variant=variant, threads=1, seed=2, state_source=source))
        for _ in range(5):
            env.step(torch.zeros(3, 12))
        return env, env.state

    env, truth_fed = state("no_se")
    np.testing.assert_array_equal(truth_fed.v_body, env.truth.base_linear_velocity_body)
    np.testing.assert_array_equal(truth_fed.base_height, env.truth.base_height)
    assert not np.array_equal(truth_fed.q, env.sensor.q)          # the joints through Table 4's noise
    # Noise is drawn alike for every variant: bio's estimator read the same noisy joints.
    np.testing.assert_array_equal(state("bio")[1].q, truth_fed.q)
    env, estimated = state("no_se", "estimator")
    assert not np.array_equal(estimated.v_body, env.truth.base_linear_velocity_body)
    np.testing.assert_array_equal(estimated.v_body, state("bio")[1].v_body)
    assert state("bio", "truth")[0].observes_truth and not state("no_se", "estimator")[0].observes_truth
    with pytest.raises(ValueError, match="state_source must be one of"):
        LocomotionEnvConfig(state_source="oracle")


def test_episodes_time_out_and_reset():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1, episode_seconds=0.1))
    outs = [env.step(torch.zeros(2, 12)) for _ in range(10)]
    dones = torch.stack([o[2] for o in outs])
    assert dones[-1].all() and not dones[:-1].any()
    assert outs[-1][3]["time_outs"].all()
    assert (env.episode_length_buf == 0).all()


def test_a_new_episode_is_observed_from_its_spawn_not_from_the_last_episode():
    from lta_bgs.gaits import TROT
    from lta_policies.commands import Step
    from lta_policies.observation import BETA_L_DIM

    cfg = LocomotionEnvConfig(num_envs=2, threads=1, episode_seconds=1.05,
                              script=(Step(0.0, 0.5, 0.0, 0.0, TROT),))
    env = LocomotionEnv(cfg)
    first = env.get_observations()["policy"][:, :BETA_L_DIM].numpy()
    for _ in range(env.max_episode_length - 1):
        env.step(torch.zeros(2, 12))
    obs, _, done, _ = env.step(torch.zeros(2, 12))
    assert done.all()
    # 1.05 s is 2.6 trot cycles (0.4 s): the last episode's contacts are not a first tick's.
    beta = obs["policy"][:, :BETA_L_DIM].numpy()
    np.testing.assert_array_equal(beta[:, :4], first[:, :4])        # c_ref of a first tick
    np.testing.assert_array_equal(beta[:, 12:], first[:, 12:])      # p_z
    v_body = obs["policy"][:, BETA_L_DIM + 30:BETA_L_DIM + 33].numpy()    # s: v_B after 30 values
    assert np.abs(v_body).max() < 0.1                               # at rest, as spawned


def test_same_seed_same_rollout():
    def rollout():
        env = LocomotionEnv(LocomotionEnvConfig(num_envs=3, threads=1, seed=5))
        gen = torch.Generator().manual_seed(0)
        return np.stack([env.step(0.3 * torch.randn(3, 12, generator=gen))[0]["policy"].numpy() for _ in range(20)])

    assert np.array_equal(rollout(), rollout())


def test_smoke_training_writes_checkpoints_and_deployable_weights(tmp_path):
    assert train_main(["locomotion", "--envs", "8", "--steps", "8", "--iterations", "2",
                       "--threads", "1", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert (run / "model_0.pt").exists() and (run / "actor.pt").exists()
    actor = load_actor(run / "actor.pt")
    assert actor(torch.zeros(5, 69)).shape == (5, 12)
    provenance = json.loads((run / "provenance.json").read_text())
    assert provenance["sessions"][0]["samples"] == 8 * 8 * 2

    out = tmp_path / "eval.json"
    assert evaluate_main(["locomotion", "--policy", str(run / "model_0.pt"), "--protocol", "gaits",
                          "--robots-per-gait", "1", "--seconds", "1.5",
                          "--threads", "1", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result["gaits"]) == {"stand", "trot", "run", "bound", "pronk", "limp", "amble", "hop"}
    assert all(0.0 <= g["contact_match_pct"] <= 100.0 for g in result["gaits"].values())

    assert ship_main([str(run), "--out-dir", str(tmp_path / "ship"), "--name", "pi",
                      "--robots-per-gait", "1", "--seconds", "1"]) == 0
    record = json.loads((tmp_path / "ship" / "pi.json").read_text())
    assert record["iteration"] == 1 and record["samples"] == 2 * 8 * 8 and record["seed"] == 0
    assert record["command"].endswith("--runs-dir " + str(tmp_path)) and "trot" in record["evaluation"]["gaits"]
    assert "command_reach" not in record["stages"][-1]   # Table 4's commands: no curriculum

    # Fine-tuning from a checkpoint: a new run whose provenance traces back to the first, here with
    # the stance-foot references on the ground, which the shipped file then carries.
    tuned_dir = tmp_path / "tuned"
    assert train_main(["locomotion", "--envs", "8", "--steps", "8", "--iterations", "1", "--threads", "1",
                       "--init-from", str(run / "model_1.pt"), "--stance-feet", "ground",
                       "--runs-dir", str(tuned_dir)]) == 0
    (tuned,) = tuned_dir.iterdir()
    assert ship_main([str(tuned), "--out-dir", str(tmp_path / "ship"), "--name", "tuned",
                      "--robots-per-gait", "1", "--seconds", "1"]) == 0
    record = json.loads((tmp_path / "ship" / "tuned.json").read_text())
    assert [s["run"] for s in record["stages"]] == [run.name, tuned.name]
    # rsl_rl numbers the first iteration of a resumed run like the checkpoint it loaded.
    assert record["iteration"] == 1 and record["samples"] == 3 * 8 * 8
    assert "--init-from" in record["stages"][1]["command"]
    assert [s["stance_feet"] for s in record["stages"]] == ["base", "ground"]
    assert load_actor(tmp_path / "ship" / "tuned.pt").stance_feet == "ground"


def test_fig3a_protocol_writes_the_papers_columns(tmp_path):
    from lta_policies.fig3a import COLUMNS, format_tables, run_protocol

    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    markdown, returned = run_protocol(actor, "bio", tmp_path, threads=1, terrains=(0, 2), grid=((0.5,), (0.0, 0.4), 1))
    rows = list(csv.DictReader((tmp_path / "fig3a_bio.csv").open()))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 4 == len(returned)
    assert {r["terr_freq"] for r in rows} == {"0.0", "2.0"}
    for r in rows:
        errors = [float(r[c]) for c in ("x_vel_err", "y_vel_err", "yaw_vel_err")]
        assert float(r["cmd_err"]) == pytest.approx(sum(errors))
        assert 0.0 <= float(r["cont_err"]) <= 100.0
    assert "| flat |" in markdown and "| h2 |" in markdown and "| bound |" in markdown
    assert markdown.splitlines()[0].endswith("vs the paper's π_L^bio")
    ablation_heading = format_tables(returned, {}, "no_beta").splitlines()[0]
    assert "π_L no_beta (ours) vs the paper's π_L^bio (not the paper's π_L no_beta" in ablation_heading


def test_random_commands_ask_for_standing_still_and_switch_gaits_within_the_period():
    from lta_policies.commands import CommandConfig, RandomCommands

    cfg = CommandConfig()
    commands = RandomCommands(4000, 0.01, np.random.default_rng(0), cfg)
    commands.update(np.zeros(4000))
    share = np.mean(commands.v_to[:, 0] == 0.0)  # the targets the commands ramp to
    assert abs(share - cfg.zero_speed_share) < 0.03
    gaps = commands.next_gait_time
    assert gaps.min() >= cfg.gait_period_range[0] and gaps.max() <= cfg.gait_period_range[1]


def test_a_non_finite_observation_names_its_term_and_robots():
    import math

    from lta_policies.observation import non_finite_terms, observation_dim, observation_terms

    for variant in ("bio", "no_beta"):
        terms = observation_terms(variant)
        assert terms[-1][1].stop == observation_dim(variant)   # the layouts cover o_L exactly
    obs = np.zeros((3, observation_dim("bio")))
    v_body = dict(observation_terms("bio"))["s.v_body"]
    obs[1, v_body.start] = math.inf
    obs[2, -1] = math.nan
    assert non_finite_terms(obs, "bio") == ["s.v_body (robots 1)", "v_cmd (robots 2)"]
    assert non_finite_terms(np.zeros((2, 69)), "bio") == []

    class NaNCommands:
        def reset(self, ids):
            pass

        def update(self, t):
            return np.full((len(t), 3), np.nan), np.ones(len(t), dtype=int)

    with pytest.raises(FloatingPointError, match="non-finite velocity command v_cmd.*robots 0, 1"):
        LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1), commands=NaNCommands())


def test_the_step_record_keeps_a_fall_as_it_ended_and_the_reward_is_a_function_of_it():
    import copy

    from lta_policies.env import locomotion_reward

    cfg = LocomotionEnvConfig(num_envs=3, threads=1, seed=4)
    env = LocomotionEnv(cfg)
    # Joint targets at their limits: the robots collapse within a second.
    records, rewards = [], []
    for _ in range(150):
        _, reward, done, _ = env.step(torch.full((3, 12), -3.0))
        records.append(copy.deepcopy(env.last_step))
        rewards.append(reward.numpy())
        if done.any():
            break
    step = env.last_step
    assert step.fallen.any() and not step.time_outs.any()
    fell = np.flatnonzero(step.fallen)
    # The record shows the fall; the env already holds the respawned robot.
    assert (step.truth.base_height[fell] < 0.2).all() and (step.time[fell] > 0).all()
    assert (env.truth.base_height[fell] > 0.25).all() and (env.time[fell] == 0).all()
    # Later steps change neither the record nor what the reward of it is.
    saved = copy.deepcopy(step)
    env.step(torch.zeros(3, 12))
    for field in ("time", "action", "v_cmd", "gait", "jerk"):
        np.testing.assert_array_equal(getattr(step, field), getattr(saved, field))
    np.testing.assert_array_equal(step.truth.base_height, saved.truth.base_height)
    np.testing.assert_array_equal(step.reference.p_x, saved.reference.p_x)
    for record, paid in zip(records, rewards):
        reward, terms = locomotion_reward(record, cfg, env.dt)
        np.testing.assert_allclose(reward, paid, rtol=1e-6)   # float32 on the env's side
    # The fall penalty is in it, once: the falling tick is paid at least fall_penalty less.
    reward, _ = locomotion_reward(step, cfg, env.dt)
    assert (reward[fell] < -cfg.weights.fall_penalty + 15 * env.dt).all()
    # The swing-height option pays the feet's height error again, in r_f alone.
    scaled = dataclasses.replace(cfg, weights=dataclasses.replace(cfg.weights, swing_height_scale=0.05))
    record = records[len(records) // 2]
    _, plain = locomotion_reward(record, cfg, env.dt)
    _, paid = locomotion_reward(record, scaled, env.dt)
    dz = feet_in_yaw_frame(record.truth)[..., 2] - record.reference.p_z
    np.testing.assert_allclose(paid["gait"] - plain["gait"], np.square(dz / 0.05).sum(-1))
    assert (paid["gait"] > plain["gait"]).all()
    for term in ("efficiency", "velocity", "stability"):
        np.testing.assert_array_equal(paid[term], plain[term])
    # The velocity slope in its 1-norm, |e_x| + |e_y| + |e_yaw|, reaches r_vcmd alone; the y error is logged.
    truth = record.truth
    v_planar = np.concatenate([truth.base_linear_velocity_body[:, :2], truth.base_angular_velocity[:, 2:3]], axis=1)
    axis_sum = np.abs(v_planar - record.v_cmd).sum(-1)
    sloped = dataclasses.replace(cfg, weights=dataclasses.replace(cfg.weights, velocity_linear=0.5,
                                                                    velocity_linear_norm=1))
    _, paid = locomotion_reward(record, sloped, env.dt)
    np.testing.assert_allclose(plain["velocity"] - paid["velocity"], 0.5 * axis_sum, rtol=1e-6)
    np.testing.assert_allclose(plain["lateral_error"], np.abs(v_planar[:, 1] - record.v_cmd[:, 1]))
    # With a floor, the env passes it on (gait_tracking's floor: test_rewards).
    floored = dataclasses.replace(scaled, weights=dataclasses.replace(scaled.weights, swing_height_floor=0.04))
    _, paid = locomotion_reward(record, floored, env.dt)
    z, z_ref = feet_in_yaw_frame(record.truth)[..., 2], record.reference.p_z
    shortfall = np.maximum(np.minimum(z_ref, 0.04) - z, 0.0)
    np.testing.assert_allclose(paid["gait"] - plain["gait"], np.square(shortfall / 0.05).sum(-1))
    env.close()
