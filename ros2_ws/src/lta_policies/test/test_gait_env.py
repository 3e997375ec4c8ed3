"""The π_G env, its categorical action, `train gait` (smoke run, resume) and shipping a π_G."""

import json
import math

import numpy as np
import pytest
import torch

from lta_bgs.gaits import NUM_GAITS, RUN, STAND, TROT
from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.gait_distribution import CategoricalDistribution
from lta_policies.gait_env import GaitCommandConfig, GaitEnv, GaitEnvConfig, GaitTaskCommands
from lta_policies.gait_observation import GAIT_OBS_DIM, gait_observation_terms, load_gait_policy
from lta_policies.train import main as train_main

torch.set_num_threads(1)
SMALL = ["gait", "--envs", "4", "--steps", "4", "--threads", "1", "--terrain", "flat"]


def small_env(**overrides) -> GaitEnv:
    return GaitEnv(GaitEnvConfig(**{"num_envs": 4, "threads": 1, "terrain": "flat", "seed": 3, **overrides}))


def gaits(*ids) -> torch.Tensor:
    return torch.tensor(ids, dtype=torch.float32)[:, None]


def test_o_G_has_74_entries_in_the_papers_order():
    terms = {name: (cols.start, cols.stop) for name, cols in gait_observation_terms()}
    assert GAIT_OBS_DIM == 74   # 50 + 10 + 3 + 3 + 8 (the paper: 66)
    assert terms["s.gravity_body"] == (0, 3) and terms["s.contact"] == (46, 50)
    assert terms["beta_G.c_ref"] == (50, 54) and terms["beta_G.p_z"] == (54, 58)
    assert terms["beta_G.omega_stab"] == (58, 59) and terms["beta_G.kappa"] == (59, 60)
    assert terms["v_cmd"] == (60, 63) and terms["v_dot_cmd"] == (63, 66) and terms["last_gait"] == (66, 74)


def test_the_env_observes_s_beta_G_the_command_its_rate_and_the_last_choice():
    env = small_env()
    obs, reward, done, extras = env.step(gaits(TROT, RUN, STAND, TROT))
    o = obs["policy"].numpy()
    assert o.shape == (4, 74) and obs["privileged"].shape == (4, 25)
    loco = env.loco
    np.testing.assert_allclose(o[:, :50], loco.state.vector(), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(o[:, 50:60], loco.reference.beta_G, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(o[:, 60:63], loco.v_cmd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(o[:, 63:66], env.commands.v_dot, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(o[:, 66:].argmax(1), [TROT, RUN, STAND, TROT])
    assert (o[:, 66:].sum(1) == 1).all()
    # The choice reached the scheduler in the same step (stand -> a moving gait takes one tick).
    np.testing.assert_array_equal(loco.reference.target_gait, [TROT, RUN, STAND, TROT])
    assert reward.shape == (4,) and done.shape == (4,)


def test_commands_ramp_over_t_acc_and_report_their_rate():
    cfg = GaitCommandConfig(vx_range=(1.0, 1.0), yaw_rate_range=(-0.5, -0.5), accel_time_range=(0.5, 0.5),
                            command_period_range=(10.0, 10.0), still_share=0.0)
    commands = GaitTaskCommands(1, 0.01, np.random.default_rng(0), cfg)
    # v̇ is the step from the tick before (as the node knows it): 0 on the first tick, 2 m/s² and
    # -1 rad/s² up to the ramp's last tick, 0 after; the same if asked twice in a tick.
    expected = {0.0: ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), 0.25: ([0.5, 0.0, -0.25], [2.0, 0.0, -1.0]),
                0.5: ([1.0, 0.0, -0.5], [2.0, 0.0, -1.0]), 0.51: ([1.0, 0.0, -0.5], [0.0, 0.0, 0.0]),
                3.0: ([1.0, 0.0, -0.5], [0.0, 0.0, 0.0])}
    for t, (v, v_dot) in expected.items():
        v_cmd, gait = commands.update(np.array([t]))
        np.testing.assert_allclose(v_cmd[0], v, atol=1e-12)
        np.testing.assert_allclose(commands.v_dot[0], v_dot, atol=1e-9)
        commands.update(np.array([t]))
        np.testing.assert_allclose(commands.v_dot[0], v_dot, atol=1e-9)
        assert gait[0] == STAND   # until π_G chooses
    still = GaitTaskCommands(3, 0.01, np.random.default_rng(0), GaitCommandConfig(still_share=1.0))
    still.update(np.zeros(3))
    still.update(np.full(3, 0.3))
    assert (still.v_cmd == 0).all() and (still.v_dot == 0).all()


def test_a_straight_share_of_commands_has_no_yaw_rate():
    cfg = GaitCommandConfig(yaw_rate_range=(0.5, 1.0), still_share=0.0, straight_share=0.3)
    commands = GaitTaskCommands(2000, 0.01, np.random.default_rng(0), cfg)
    commands.update(np.zeros(2000))
    straight = commands.v_to[:, 2] == 0.0
    assert 0.25 < straight.mean() < 0.35 and (commands.v_to[straight, 0] > 0).all()
    with pytest.raises(ValueError, match="straight_share"):
        GaitCommandConfig(straight_share=1.5)


def test_a_slow_share_of_commands_stays_below_half_a_metre_per_second():
    cfg = GaitCommandConfig(vx_range=(0.0, 2.5), still_share=0.0, slow_share=0.5)
    commands = GaitTaskCommands(4000, 0.01, np.random.default_rng(0), cfg)
    commands.update(np.zeros(4000))
    below = commands.v_to[:, 0] < 0.5
    # Half drawn from U(0, 0.5), and a fifth of the other half from U(0, 2.5).
    assert 0.55 < below.mean() < 0.65


def test_stand_is_paid_only_at_zero_command():
    env = small_env(commands=GaitCommandConfig(still_share=1.0))   # every command zero
    env.step(gaits(STAND, TROT, STAND, RUN))
    np.testing.assert_array_equal(env.episode_sums["stand"], [0.0, -10.0, 0.0, -10.0])
    # Switching from the reset gait (stand) costs r_smooth; staying does not.
    assert env.episode_sums["smooth"][0] == 0.0 and (env.episode_sums["smooth"][[1, 3]] < 0).all()


def test_policy_ratio_runs_pi_L_several_ticks_per_choice():
    env = small_env(policy_ratio=2)
    assert math.isclose(env.dt, 0.02) and env.max_episode_length == 500
    env.step(gaits(TROT, TROT, TROT, TROT))
    np.testing.assert_allclose(env.loco.time, 0.02)
    env.episode_length_buf = torch.tensor([0, 1, 2, 3])
    np.testing.assert_array_equal(env.loco.episode_length_buf.numpy(), [0, 2, 4, 6])


def test_categorical_distribution_for_rsl_rl():
    dist = CategoricalDistribution(1)
    assert dist.input_dim == NUM_GAITS
    logits = torch.tensor([[0.0, 0, 0, 0, 0, 0, 0, 0], [0.0, 10, 0, 0, 0, 0, 0, 0]])
    dist.update(logits)
    sample = dist.sample()
    assert sample.shape == (2, 1) and ((0 <= sample) & (sample < NUM_GAITS)).all()
    torch.testing.assert_close(dist.log_prob(torch.tensor([[3.0], [1.0]])),
                               torch.tensor([-math.log(8), -math.log(1 + 7 * math.exp(-10))]))
    torch.testing.assert_close(dist.entropy[0], torch.tensor(math.log(8)))
    torch.testing.assert_close(dist.mean[0], torch.tensor([3.5]))          # E[k] of uniform 0..7
    torch.testing.assert_close(dist.std[0], torch.tensor([math.sqrt(5.25)]))  # (8² − 1) / 12
    torch.testing.assert_close(dist.deterministic_output(logits), torch.tensor([[0.0], [1.0]]))
    assert float(dist.kl_divergence(dist.params, dist.params).abs().max()) < 1e-6
    with pytest.raises(ValueError, match="one entry"):
        CategoricalDistribution(12)


def test_training_moves_pi_G_and_leaves_the_frozen_pi_L_alone():
    from lta_policies.train_gait import make_gait_runner

    env = small_env()
    runner = make_gait_runner(env, steps=4, log_dir=None, device="cpu")
    pi_l_before = [p.detach().clone() for p in env.pi_L.parameters()]
    pi_g_before = [p.detach().clone() for p in runner.alg.get_policy().parameters()]
    optimised = {id(p) for group in runner.alg.optimizer.param_groups for p in group["params"]}
    assert not any(id(p) in optimised for p in env.pi_L.parameters())
    assert not any(p.requires_grad for p in env.pi_L.parameters())
    # Near-uniform at the start: the entropy of eight gaits is ln 8 = 2.079.
    actor = runner.alg.get_policy()
    actor(env.get_observations(), stochastic_output=True)
    assert actor.output_entropy.min().item() == pytest.approx(math.log(8), abs=1e-3)
    runner.learn(num_learning_iterations=2)
    assert all(torch.equal(a, b) for a, b in zip(pi_l_before, env.pi_L.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(pi_g_before, runner.alg.get_policy().parameters()))


def test_train_gait_smoke_run_resumes_and_ships(tmp_path, capsys):
    assert train_main([*SMALL, "--variant", "uni", "--iterations", "2", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert run.name.startswith("gait_uni_")
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["variant"] == "uni" and session["samples"] == 2 * 16 and session["end_iteration"] == 1
    assert session["locomotion_policy"] == str(SHIPPED_LOCOMOTION_POLICY) and len(session["locomotion_policy_sha256"]) == 64
    config = json.loads((run / "config.json").read_text())
    assert config["policy"] == "gait" and config["env"]["rewards"]["variant"] == "uni"
    actor = load_gait_policy(run / "actor.pt")
    assert actor.obs_dim == 74 and actor.num_actions == NUM_GAITS
    out = capsys.readouterr().out
    assert "Learning iteration 1/2" in out and "ETA:" in out

    with pytest.raises(SystemExit):   # a run goes on with its own reward variant
        train_main([*SMALL, "--variant", "cot", "--iterations", "2", "--resume", str(run)])
    assert train_main([*SMALL, "--iterations", "2", "--resume", str(run)]) == 0
    sessions = json.loads((run / "provenance.json").read_text())["sessions"]
    assert sessions[1]["variant"] == "uni" and sessions[1]["start_iteration"] == 1 and sessions[1]["end_iteration"] == 2
    assert (run / "model_2.pt").is_file()
    assert config["settings"]["straight_share"] == 0.25 and config["env"]["commands"]["straight_share"] == 0.25
    assert config["settings"]["max_speed"] == 2.5 and config["settings"]["policy_ratio"] == 5
    assert config["env"]["commands"]["slow_share"] == 0.2

    from lta_policies.ship import main as ship_main

    out_dir = tmp_path / "shipped"
    assert ship_main([str(run), "--out-dir", str(out_dir), "--seconds", "0.1", "--robots", "2", "--threads", "1"]) == 0
    record = json.loads((out_dir / "pi_G_uni.json").read_text())
    assert record["iteration"] == 2 and record["policy"] == "gait" and record["variant"] == "uni"
    # One stage per session; each collected two iterations (a resume re-runs the checkpoint's number).
    assert [s["run"] for s in record["stages"]] == [run.name] * 2 and record["samples"] == 4 * 16
    assert not any("stance_feet" in s for s in record["stages"])   # π_L's setting, not π_G's
    assert set(record["evaluation"]["terrains"]) == {"flat", "h2"}
    assert load_gait_policy(out_dir / "pi_G_uni.pt").obs_dim == 74


def test_a_run_recorded_before_straight_commands_resumes_and_ships_without_them(tmp_path):
    assert train_main([*SMALL, "--iterations", "1", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    config = json.loads((run / "config.json").read_text())
    for setting in ("straight_share", "slow_share", "contact_error_scale"):
        del config["settings"][setting]
    (run / "config.json").write_text(json.dumps(config))
    with pytest.raises(SystemExit):   # it trained with none: asking for some is asking for another run
        train_main([*SMALL, "--iterations", "2", "--straight-share", "0.25", "--resume", str(run)])
    assert train_main([*SMALL, "--iterations", "2", "--resume", str(run)]) == 0
    resumed = json.loads((run / "config.json").read_text())["env"]
    assert resumed["commands"]["straight_share"] == 0.0 and resumed["commands"]["slow_share"] == 0.0
    assert resumed["rewards"]["contact_error_scale"] == 1.0

    from lta_policies.ship import main as ship_main

    assert ship_main([str(run), "--out-dir", str(tmp_path / "shipped"), "--seconds", "0.1", "--robots", "2",
                      "--threads", "1"]) == 0


def test_a_contact_error_scale_reaches_r_G_and_the_record_and_stays_with_its_run(tmp_path, capsys):
    assert train_main([*SMALL, "--variant", "cerr", "--contact-error-scale", "0.1", "--iterations", "1",
                       "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    config = json.loads((run / "config.json").read_text())
    assert config["settings"]["contact_error_scale"] == 0.1 and config["env"]["rewards"]["contact_error_scale"] == 0.1
    with pytest.raises(SystemExit):   # a run goes on with its own reward
        train_main([*SMALL, "--contact-error-scale", "0.2", "--iterations", "2", "--resume", str(run)])
    assert "trains with contact_error_scale = 0.1, not 0.2" in capsys.readouterr().err
    from lta_policies.ship import main as ship_main

    out_dir = tmp_path / "shipped"
    assert ship_main([str(run), "--out-dir", str(out_dir), "--seconds", "0.1", "--robots", "2", "--threads", "1"]) == 0
    assert json.loads((out_dir / "pi_G_cerr.json").read_text())["settings"]["contact_error_scale"] == 0.1
    for bad in ("0", "-1", "nan", "inf"):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--contact-error-scale", bad, "--runs-dir", str(tmp_path / "refused")])
        assert "--contact-error-scale must be a finite number > 0" in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()


@pytest.mark.parametrize("option", ["--straight-share", "--slow-share"])
@pytest.mark.parametrize("value", ["-0.1", "1.5"])
def test_a_share_outside_zero_to_one_is_refused(option, value, capsys):
    with pytest.raises(SystemExit):
        train_main([*SMALL, option, value])
    assert f"{option} must lie in [0, 1]" in capsys.readouterr().err


def test_a_pi_L_file_is_not_a_pi_G():
    with pytest.raises(ValueError, match="takes 69 inputs; o_G has 74"):
        load_gait_policy(SHIPPED_LOCOMOTION_POLICY)


def test_mixed_terrain_draws_each_episode_from_flat_to_h3():
    from lta_policies.gait_env import RandomTerrainLevels

    levels = RandomTerrainLevels(np.zeros(400, dtype=int), np.random.default_rng(0), max_level=6)
    levels.update(np.arange(400), np.zeros(400, bool), np.zeros(400), np.zeros(400))   # env.py's call
    assert set(levels.levels) == set(range(7))
    env = GaitEnv(GaitEnvConfig(num_envs=4, threads=1, seed=3))   # terrain "mixed"
    assert isinstance(env.loco.curriculum, RandomTerrainLevels)
    heights = env.get_observations()["privileged"][:, -1].numpy()
    np.testing.assert_allclose(heights, np.array([0.0, 0.03, 0.06, 0.095])[env.loco.curriculum.levels], atol=1e-6)


def test_mixed_terrain_draws_new_bands_when_episodes_end():
    env = GaitEnv(GaitEnvConfig(num_envs=16, threads=1, seed=3, episode_seconds=0.03))   # three ticks
    first = env.loco.curriculum.levels.copy()
    for _ in range(3):
        _, _, done, _ = env.step(gaits(*[TROT] * 16))
    assert done.all()
    assert not np.array_equal(env.loco.curriculum.levels, first)


def test_a_finished_episodes_last_tick_is_judged_before_the_reset():
    env = small_env(episode_seconds=0.03)   # three ticks
    for _ in range(2):
        env.step(gaits(TROT, TROT, TROT, TROT))
    _, _, done, extras = env.step(gaits(TROT, TROT, TROT, TROT))
    assert done.all() and extras["time_outs"].all()
    judged, respawned = env.loco.last_step.truth, env.loco.truth
    assert not np.allclose(judged.base_position, respawned.base_position)
    np.testing.assert_allclose(respawned.base_position[:, :2], 0.0, atol=1e-9)   # the new episode's spawn
    np.testing.assert_array_equal(env.last_gait, STAND)   # and its Γ*_{t−1}
