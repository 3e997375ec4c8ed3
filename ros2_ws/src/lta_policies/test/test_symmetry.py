"""The mirror of o_L and of actions: an involution, and the image of a mirrored robot."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from lta_bgs.gaits import BOUND
from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.fig3a import NOMINAL
from lta_policies.observation import observation_terms
from lta_policies.ppo_config import load_actor
from lta_policies.profiles import ReplayCommands
from lta_policies.symmetry import Mirror, augment_with_mirror, privileged_terms
from lta_policies.train import make_runner


def test_mirroring_twice_gives_back_the_batch():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=4, threads=1))
    obs = env.get_observations()
    actions = torch.randn(4, 12)
    (obs2, actions2) = augment_with_mirror(env, obs, actions)
    assert obs2.batch_size[0] == 8 and actions2.shape == (8, 12)
    mirror = Mirror("bio")
    for key in ("policy", "privileged"):
        torch.testing.assert_close(mirror.observation(obs2[4:])[key], obs[key], rtol=0, atol=0)
    torch.testing.assert_close(mirror.action(actions2[4:]), actions, rtol=0, atol=0)


def test_each_term_mirrors_as_hand_worked():
    terms = dict(observation_terms("bio"))
    obs = torch.zeros(1, 69)
    obs[0, terms["s.gravity_body"]] = torch.tensor([0.1, 0.2, -0.97])
    obs[0, terms["s.omega_body"]] = torch.tensor([0.3, 0.4, 0.5])
    obs[0, terms["s.v_body"]] = torch.tensor([1.0, 0.25, 0.0])
    obs[0, terms["v_cmd"]] = torch.tensor([1.0, 0.3, 0.6])
    obs[0, terms["beta_L.p_y"]] = torch.tensor([0.13, -0.12, 0.11, -0.10])      # FL FR RL RR
    obs[0, terms["s.q"]] = torch.arange(12, dtype=torch.float32) + 1             # FL hip = 1 ... RR calf = 12
    image = Mirror("bio").observation(TensorDict({"policy": obs, "privileged": torch.zeros(1, 23)}, batch_size=[1]))
    mirrored = image["policy"][0]
    assert mirrored[terms["s.gravity_body"]].tolist() == pytest.approx([0.1, -0.2, -0.97])
    assert mirrored[terms["s.omega_body"]].tolist() == pytest.approx([-0.3, 0.4, -0.5])
    assert mirrored[terms["s.v_body"]].tolist() == pytest.approx([1.0, -0.25, 0.0])
    assert mirrored[terms["v_cmd"]].tolist() == pytest.approx([1.0, -0.3, -0.6])
    assert mirrored[terms["beta_L.p_y"]].tolist() == pytest.approx([0.12, -0.13, 0.10, -0.11])
    # FL takes FR's joints (hip 4, thigh 5, calf 6) with the hip negated, and so on.
    assert mirrored[terms["s.q"]].tolist() == [-4, 5, 6, -1, 2, 3, -10, 11, 12, -7, 8, 9]


def test_a_robot_driven_by_mirrored_actions_sees_the_mirrored_observation():
    # Two robots on flat ground, no noise: robot 1 gets the mirrored command and, every tick, the
    # mirror of robot 0's action. Bound is its own mirror image, so the BGS schedules both alike.
    actor, mirror = load_actor(SHIPPED_LOCOMOTION_POLICY), Mirror("bio")
    cfg = LocomotionEnvConfig(num_envs=2, threads=1, episode_seconds=5.0, stance_feet=actor.stance_feet,
                              randomization=dataclasses.replace(NOMINAL, sensor_noise_scale=0.0))
    commands = ReplayCommands(np.array([0.0]), np.array([[[0.6, 0.2, 0.4]], [[0.6, -0.2, -0.4]]]),
                              np.array([BOUND, BOUND]))
    env = LocomotionEnv(cfg, commands=commands)
    terms = {"policy": observation_terms("bio"), "privileged": privileged_terms()}
    gap, plain, size = {}, {}, {}
    contact = dict(terms["policy"])["s.contact"]
    compared, diverged = 0, False
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(10):
            a = actor(obs["policy"][:1])
            obs, *_ = env.step(torch.cat([a, mirror.action(a)]))
            image = mirror.observation(obs[:1])
            # A foot that lands a tick earlier than its image (the model's asymmetry can shift a
            # touchdown by a tick) makes the two robots differ from then on: compare until then.
            diverged |= not torch.equal(obs["policy"][1, contact], image["policy"][0, contact])
            compared += not diverged
            for key, layout in terms.items():
                for name, columns in layout:
                    ours, theirs, same = obs[key][1, columns], image[key][0, columns], obs[key][0, columns]
                    if not diverged:
                        gap.setdefault(name, []).append((ours - theirs).abs().max().item())
                    plain[name] = max(plain.get(name, 0.0), (ours - same).abs().max().item())
                    size[name] = max(size.get(name, 0.0), same.abs().max().item())
    # The A1's model is not exactly left-right symmetric (its trunk's centre of mass sits 2 mm to
    # the left): until a touchdown comes a tick apart, the images agree within 10 % of each term's
    # size, on the mean over those ticks (a foot that lands a physics step before its image jolts
    # the joint velocities for one tick). Unmirrored, the two robots differ by three times that or
    # more in every term with a side.
    assert compared >= 3
    for name, gaps in gap.items():
        assert np.mean(gaps) <= 0.1 * size[name] + 1e-6, (name, gaps, size[name])
    for name in ("s.omega_body", "s.q_dot", "s.tau", "s.contact", "v_cmd", "base_angular_velocity"):
        assert plain[name] > 0.3 * size[name], name


def test_the_symmetric_runner_trains_on_each_batch_and_its_mirror():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=4, threads=1))
    runner = make_runner(env, steps=4, log_dir=None, device="cpu", symmetry=True)
    assert runner.alg.symmetry.use_data_augmentation and not runner.alg.symmetry.use_mirror_loss
    runner.learn(num_learning_iterations=1)
    assert make_runner(env, steps=4, log_dir=None, device="cpu").alg.symmetry is None
