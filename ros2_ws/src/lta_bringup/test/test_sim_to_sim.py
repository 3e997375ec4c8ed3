"""Sim-to-sim: the ROS stack in lockstep and the training env give the same robot.

Same seed, flat terrain, shipped π_L and command script, no noise or randomisation in the env
(the bridge publishes exact sensors): after 10 s of simulated time the base positions must agree
within 1 cm and the gait sequences must be identical. This proves the nodes and the training env
run the same framework (the paper's claim), not two copies of it.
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
from lta_policies.commands import parse_entries
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig, RandomizationConfig
from lta_policies.ppo_config import load_actor
from lta_sim import conversions

SECONDS = 10.0
SCRIPT = [
    {"t": 0.0, "vx": 0.0, "gait": "auto"},
    {"t": 1.0, "vx": 0.5},
    {"t": 4.0, "wz": 0.4},
    {"t": 6.5, "vx": 1.3, "wz": 0.0},
    {"t": 8.5, "vx": 0.6, "gait": "bound"},
]
EXACT = RandomizationConfig(friction_std=0.0, trunk_mass_std=0.0, gain_std=0.0, init_q_range=0.0,
                            sensor_noise_scale=0.0)


def env_rollout(steps: int) -> tuple[np.ndarray, np.ndarray]:
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=1, threads=1, seed=0, episode_seconds=1e6,
                                            randomization=EXACT, script=tuple(parse_entries(SCRIPT, "test"))))
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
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


def ros_rollout(tmp_path, steps: int) -> tuple[dict[int, np.ndarray], dict[int, int]]:
    """Base position and gait per tick index k (t = k * 10 ms), for the ticks recorded."""
    script, record = tmp_path / "script.yaml", tmp_path / "run.mcap"
    script.write_text(yaml.safe_dump(SCRIPT))
    run = subprocess.Popen([sys.executable, "-m", "lta_bringup.run", "sim", "--speed", "0", "--seed", "0",
                            "--script", str(script), "--record", str(record), "--duration", "600"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.monotonic() + 400
    try:
        while ticks_recorded(record) < steps + 50:  # repeats of re-offered ticks count too: margin
            assert run.poll() is None, run.stdout.read()
            assert time.monotonic() < deadline, "the stack did not reach 10 s of simulated time"
            time.sleep(1.0)
    finally:
        os.killpg(run.pid, signal.SIGINT)
        out = run.communicate(timeout=60)[0]
    assert run.returncode == 0, out
    positions, gaits = {}, {}
    for channel, _, msg in RecordStream(record).decoded({"/lta/sim/ground_truth", "/lta/gait_reference"}):
        topic = channel.topic
        # The recorder may join a few ticks late: ticks are matched by their stamps.
        k = int(round(conversions.seconds(msg.header.stamp) / 0.01))
        if topic == "/lta/sim/ground_truth":
            p = msg.base_pose.position
            positions[k] = np.array([p.x, p.y, p.z])
        else:
            gaits[k] = msg.gait
    return positions, gaits


@pytest.mark.skipif(not SHIPPED_LOCOMOTION_POLICY.is_file(), reason="no shipped π_L")
def test_ros_stack_and_training_env_give_the_same_trajectory(tmp_path):
    steps = int(round(SECONDS / 0.01))
    env_positions, env_gaits = env_rollout(steps)
    ros_positions, ros_gaits = ros_rollout(tmp_path, steps)
    assert steps in ros_positions and len(ros_gaits) > steps / 2
    differing = [k for k, g in ros_gaits.items() if k <= steps and g != env_gaits[k]]
    assert not differing, f"gaits differ at ticks {differing[:10]}"
    assert np.linalg.norm(env_positions[-1, :2] - env_positions[0, :2]) > 2.0  # the robot did walk
    gap = np.linalg.norm(ros_positions[steps] - env_positions[steps])
    assert gap < 0.01, f"base positions {gap * 100:.2f} cm apart after {SECONDS:g} s"
