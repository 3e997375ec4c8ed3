"""Sim-to-sim: the ROS stack in lockstep and the training env give the same robot.

Same seed, flat terrain, shipped π_L, command script and froude rule, no noise or randomisation in the env
(the bridge publishes exact sensors): after 10 s of simulated time the base positions must agree
within 1 cm and the gait sequences must be identical. This proves the nodes and the training env
run the same framework (the paper's claim), not two copies of it.

The ``learned`` case: a hand-made π_G chooses the gaits, in the stack (``--selector learned``)
and in the env the way the π_G protocols run it (lta_policies.gait_protocols: ChosenReplayCommands
with the script sampled at the control rate, GaitChooser before each tick, GaitEnv's order);
the gaits asked for and the scheduler's gaits must be the same at every tick.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
import yaml

from lta_bringup.bag import RecordStream, read_contents
from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_bgs.gaits import BOUND, NAMES, NUM_GAITS, RUN, STAND, TROT
from lta_policies.commands import parse_entries, step_at
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig, RandomizationConfig
from lta_policies.gait_observation import GAIT_OBS_DIM, gait_observation_terms, load_gait_policy
from lta_policies.gait_protocols import LEARNED, ChosenReplayCommands, GaitChooser, GaitPolicy
from lta_policies.ppo_config import load_actor
from lta_policies.testing import write_linear_gait_policy
from lta_core import constants
from lta_core.ros import conversions

SECONDS = 10.0
SCRIPT = [
    {"t": 0.0, "vx": 0.0, "gait": "auto"},
    {"t": 1.0, "vx": 0.5},
    {"t": 4.0, "wz": 0.4},
    {"t": 6.5, "vx": 1.3, "wz": 0.0},
    {"t": 8.5, "vx": 0.6, "gait": "bound"},
]
LEARNED_SECONDS = 5.0
LEARNED_SCRIPT = [
    {"t": 0.0, "vx": 0.0, "gait": "auto"},
    {"t": 1.0, "vx": 0.6},
    {"t": 2.5, "vx": 1.4},
    {"t": 4.0, "vx": 0.0},
]
EXACT = RandomizationConfig(friction_std=0.0, trunk_mass_std=0.0, gain_std=0.0, init_q_range=0.0,
                            sensor_noise_scale=0.0)


def env_rollout(steps: int) -> tuple[np.ndarray, np.ndarray]:
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)   # its stance_feet: the scheduler `run` starts for it
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=1, threads=1, seed=0, episode_seconds=1e6,
                                            randomization=EXACT, script=tuple(parse_entries(SCRIPT, "test")),
                                            stance_feet=actor.stance_feet))
    positions, gaits = [env.truth.base_position[0].copy()], [int(env.reference.gait[0])]
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            obs, *_ = env.step(actor(obs["policy"]))
            positions.append(env.truth.base_position[0].copy())
            gaits.append(int(env.reference.gait[0]))
    return np.array(positions), np.array(gaits)


def ticks_recorded(path) -> int:
    try:
        stats = read_contents(path).topics.get("/lta/sim/ground_truth")
    except FileNotFoundError:
        return 0
    return stats.count if stats else 0


def ros_rollout(tmp_path, steps: int, entries=SCRIPT, extra_args=(),
                with_commands: bool = False):
    """Base position and gait per tick index k (t = k * 10 ms), for the ticks recorded (and the
    gait asked for, GaitCommand.gait and .source, with ``with_commands``)."""
    script, record = tmp_path / "script.yaml", tmp_path / "run.mcap"
    script.write_text(yaml.safe_dump(entries))
    run = subprocess.Popen([sys.executable, "-m", "lta_bringup.run", "sim", "--speed", "0", "--seed", "0",
                            "--script", str(script), "--record", str(record), "--duration", "600", *extra_args],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.monotonic() + 400
    try:
        while ticks_recorded(record) < steps + 50:  # repeats of re-offered ticks count too: margin
            assert run.poll() is None, run.stdout.read()
            assert time.monotonic() < deadline, f"the stack did not reach {steps * 0.01:g} s of simulated time"
            time.sleep(1.0)
    finally:
        os.killpg(run.pid, signal.SIGINT)
        out = run.communicate(timeout=60)[0]
    assert run.returncode == 0, out
    positions, gaits, asked = {}, {}, {}
    topics = {"/lta/sim/ground_truth", "/lta/gait_reference", "/lta/gait_command"}
    for channel, _, msg in RecordStream(record).decoded(topics):
        topic = channel.topic
        # The recorder may join a few ticks late: ticks are matched by their stamps.
        k = int(round(conversions.seconds(msg.header.stamp) / 0.01))
        if topic == "/lta/sim/ground_truth":
            p = msg.base_pose.position
            positions[k] = np.array([p.x, p.y, p.z])
        elif topic == "/lta/gait_reference":
            gaits[k] = msg.gait
        else:
            asked[k] = (msg.gait, msg.source)
    return (positions, gaits, asked) if with_commands else (positions, gaits)


@pytest.mark.skipif(not SHIPPED_LOCOMOTION_POLICY.is_file(), reason="no shipped π_L")
def test_ros_stack_and_training_env_give_the_same_trajectory(tmp_path):
    steps = int(round(SECONDS / 0.01))
    env_positions, env_gaits = env_rollout(steps)
    ros_positions, ros_gaits = ros_rollout(tmp_path, steps, extra_args=("--selector", "froude"))
    assert steps in ros_positions and len(ros_gaits) > steps / 2
    differing = [k for k, g in ros_gaits.items() if k <= steps and g != env_gaits[k]]
    assert not differing, f"gaits differ at ticks {differing[:10]}"
    assert np.linalg.norm(env_positions[-1, :2] - env_positions[0, :2]) > 2.0  # the robot did walk
    gap = np.linalg.norm(ros_positions[steps] - env_positions[steps])
    assert gap < 0.01, f"base positions {gap * 100:.2f} cm apart after {SECONDS:g} s"


# --- the learned selector ------------------------------------------------------------------------
def rule_pi_g(path):
    """A deployed π_G of one linear layer (lta_actor/1): stand below v_x = 0.05 m/s, trot, run
    above 1.2 m/s, and bound on the tick of a sharp acceleration (v̇_x > 20 m/s², a one-tick step
    of the script): logits 1 − 20 v_x, 0, 10 v_x − 12, 0.1 v̇_x − 2, the rest −100."""
    column = {name: columns.start for name, columns in gait_observation_terms()}
    weight, bias = np.zeros((NUM_GAITS, GAIT_OBS_DIM)), np.full(NUM_GAITS, -100.0)
    weight[STAND, column["v_cmd"]], bias[STAND] = -20.0, 1.0
    bias[TROT] = 0.0
    weight[RUN, column["v_cmd"]], bias[RUN] = 10.0, -12.0
    weight[BOUND, column["v_dot_cmd"]], bias[BOUND] = 0.1, -2.0
    return write_linear_gait_policy(path, weight, bias)


def learned_env_rollout(steps: int, pi_g_path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base positions, the scheduler's gaits and the gaits asked for, ticks 0..steps, with π_G
    choosing as in the π_G protocols (the script sampled at the control rate, so v̇_cmd is the
    step between ticks, as the node differences its commands)."""
    entries = parse_entries(LEARNED_SCRIPT, "test")
    times = np.round(constants.CONTROL_DT * np.arange(steps + 1), 6)
    series = np.array([[(e.vx, e.vy, e.wz) for e in [step_at(entries, float(t))]][0] for t in times])[None]
    commands = ChosenReplayCommands(times, series, np.array([LEARNED]))
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=1, threads=1, seed=0, episode_seconds=1e6, randomization=EXACT,
                                            stance_feet=actor.stance_feet), commands=commands)
    chooser = GaitChooser(commands, [GaitPolicy("rule", pi_g_path, load_gait_policy(pi_g_path))], [np.array([0])])
    positions, gaits, asked = [env.truth.base_position[0].copy()], [int(env.reference.gait[0])], [int(env.gait[0])]
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            chooser(env)
            obs, *_ = env.step(actor(obs["policy"]))
            positions.append(env.truth.base_position[0].copy())
            gaits.append(int(env.reference.gait[0]))
            asked.append(int(env.gait[0]))
    env.close()
    return np.array(positions), np.array(gaits), np.array(asked)


@pytest.mark.skipif(not SHIPPED_LOCOMOTION_POLICY.is_file(), reason="no shipped π_L")
def test_the_learned_selector_gives_the_env_s_gait_sequence_and_trajectory(tmp_path):
    from lta_msgs.msg import GaitCommand

    steps = int(round(LEARNED_SECONDS / 0.01))
    pi_g = rule_pi_g(tmp_path / "pi_G.pt")
    env_positions, env_gaits, env_asked = learned_env_rollout(steps, pi_g)
    assert {STAND, TROT, RUN, BOUND} <= set(env_asked)          # π_G chose each of its gaits
    ros_positions, ros_gaits, ros_asked = ros_rollout(
        tmp_path, steps, LEARNED_SCRIPT, ("--selector", "learned", "--gait-policy", str(pi_g)), with_commands=True)
    assert steps in ros_positions and len(ros_asked) > steps / 2
    differing = [k for k, (g, _) in ros_asked.items() if k <= steps and g != env_asked[k]]
    assert not differing, f"gaits asked for differ at ticks {differing[:10]}"
    assert all(source == GaitCommand.SOURCE_POLICY for k, (_, source) in ros_asked.items() if k <= steps)
    differing = [k for k, g in ros_gaits.items() if k <= steps and g != env_gaits[k]]
    assert not differing, f"the scheduler's gaits differ at ticks {differing[:10]}"
    assert np.linalg.norm(env_positions[-1, :2] - env_positions[0, :2]) > 1.0   # the robot did walk
    gap = np.linalg.norm(ros_positions[steps] - env_positions[steps])
    changes = [k for k in range(1, steps + 1) if env_asked[k] != env_asked[k - 1]]
    print(f"learned: {sum(k <= steps for k in ros_asked)} ticks compared; gaits asked from tick "
          + ", ".join(f"{k}: {NAMES[env_asked[k]]}" for k in changes) + f"; base positions {gap * 100:.4f} cm apart")
    assert gap < 0.01, f"base positions {gap * 100:.2f} cm apart after {LEARNED_SECONDS:g} s"
