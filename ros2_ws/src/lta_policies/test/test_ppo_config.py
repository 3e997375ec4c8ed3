"""ppo_config against the installed rsl_rl (5.5.1): a few PPO iterations on a dummy VecEnv, checkpoint, export."""

import pytest
import torch

rsl_rl = pytest.importorskip("rsl_rl")
from rsl_rl.env import VecEnv  # noqa: E402
from rsl_rl.runners import OnPolicyRunner  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from lta_policies.ppo_config import (  # noqa: E402
    ASYMMETRIC_OBS_GROUPS, export_actor, install_std_floor, load_actor, ppo_runner_config)

N_ENVS, N_POLICY, N_PRIV, N_ACT, EP_LEN = 8, 69, 10, 12, 20


class DummyEnv(VecEnv):
    """Random observations, reward -||a||^2 (optimum a = 0), every episode times out after EP_LEN steps."""

    def __init__(self):
        self.num_envs, self.num_actions, self.max_episode_length = N_ENVS, N_ACT, EP_LEN
        self.episode_length_buf = torch.zeros(N_ENVS, dtype=torch.long)
        self.device, self.cfg = "cpu", {}  # the runner's Logger reads env.cfg

    def get_observations(self):
        return TensorDict({"policy": torch.randn(N_ENVS, N_POLICY), "privileged": torch.randn(N_ENVS, N_PRIV)},
                          batch_size=[N_ENVS])

    def step(self, actions):
        self.episode_length_buf += 1
        time_outs = self.episode_length_buf >= EP_LEN
        self.episode_length_buf[time_outs] = 0  # auto-reset, as rsl_rl expects
        rewards = -actions.square().sum(dim=-1)
        return self.get_observations(), rewards, time_outs.long(), {"time_outs": time_outs,
                                                                   "log": {"/action_norm": -rewards.mean()}}


@pytest.fixture
def one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_config_layout():
    cfg = ppo_runner_config(24, ASYMMETRIC_OBS_GROUPS)
    alg = cfg["algorithm"]
    assert (alg["clip_param"], alg["lam"], alg["gamma"], alg["learning_rate"]) == (0.2, 0.95, 0.99, 5e-4)
    assert (alg["num_learning_epochs"], alg["num_mini_batches"], alg["optimizer"]) == (4, 4, "adam")
    assert cfg["actor"]["distribution_cfg"]["std_range"][0] == 0.2
    assert cfg["actor"]["activation"] == cfg["critic"]["activation"] == "lrelu"
    assert cfg["obs_groups"] is not ASYMMETRIC_OBS_GROUPS  # runner mutates it; must be a copy


@pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")
def test_learn_checkpoint_resume_export(tmp_path, one_thread):
    torch.manual_seed(0)
    runner = OnPolicyRunner(DummyEnv(), ppo_runner_config(8, ASYMMETRIC_OBS_GROUPS, save_interval=50),
                            log_dir=str(tmp_path), device="cpu")
    assert runner.alg.critic.obs_dim == N_POLICY + N_PRIV and runner.alg.actor.obs_dim == N_POLICY
    runner.learn(num_learning_iterations=3)
    ckpt = tmp_path / "model_2.pt"
    assert ckpt.is_file() and (tmp_path / "model_0.pt").is_file()
    assert len(runner.logger.rewbuffer) > 0  # an episode finished (time-out at step 20 of 24)
    assert bool((runner.alg.get_policy().output_std >= 0.2).all())
    assert int(runner.alg.get_policy().obs_normalizer.count) > 0

    # Resume from the checkpoint into a fresh runner
    resumed = OnPolicyRunner(DummyEnv(), ppo_runner_config(8, ASYMMETRIC_OBS_GROUPS), log_dir=None)
    resumed.load(str(ckpt))
    assert resumed.current_learning_iteration == 2

    obs = DummyEnv().get_observations()
    expected = runner.get_inference_policy()(obs)
    export_actor(runner, tmp_path / "actor.pt")
    assert (tmp_path / "actor.pt").stat().st_size < 3e6
    actor = load_actor(tmp_path / "actor.pt")
    with torch.no_grad():
        actions = actor(obs["policy"])
    assert actions.shape == (N_ENVS, N_ACT) and list(actor.obs_groups) == ["policy"]
    torch.testing.assert_close(actions, expected)
    # the checkpoint alone (what a ROS-side tool would have) gives the same actor
    torch.testing.assert_close(export_actor(str(ckpt), tmp_path / "c.pt")(obs["policy"]),
                               resumed.get_inference_policy()(obs))


def test_std_floor_binds(one_thread):
    torch.manual_seed(0)
    cfg = ppo_runner_config(8, ASYMMETRIC_OBS_GROUPS, actor_hidden=(32,), critic_hidden=(32,), init_std=0.2)
    runner = OnPolicyRunner(DummyEnv(), cfg, log_dir=None)
    dist = runner.alg.get_policy().distribution
    with torch.no_grad():
        dist.std_param.fill_(0.05)  # as if training had pushed it under the floor
    install_std_floor(runner)
    assert float(dist.std_param.detach().min()) >= 0.2
    runner.learn(num_learning_iterations=2)
    assert float(dist.std_param.detach().min()) >= 0.2 - 1e-7
    assert float(runner.alg.get_policy().output_std.detach().min()) >= 0.2 - 1e-7
