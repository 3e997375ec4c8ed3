"""Throughput of the π_L training env: env steps/s and the share of each part of a step.

    python -m lta_policies.benchmark [--envs 256] [--steps 100] [--threads 1,2]

Each step runs the actor ([512, 256, 128] MLP, as trained) on the observation, then the env:
physics (MuJoCo, PD inside), estimator (noise + filter), scheduler, reward + observation.
Target (issue "π_L"): everything but physics at most 50 % of the step.
"""

from __future__ import annotations

import argparse
import time

import torch

from lta_policies.env import LocomotionEnv, LocomotionEnvConfig


def actor_like(obs_dim: int, actions: int) -> torch.nn.Module:
    layers, dims = [], [obs_dim, 512, 256, 128]
    for a, b in zip(dims[:-1], dims[1:]):
        layers += [torch.nn.Linear(a, b), torch.nn.LeakyReLU()]
    return torch.nn.Sequential(*layers, torch.nn.Linear(128, actions))


def measure(envs: int, steps: int, threads: int) -> dict[str, float]:
    torch.set_num_threads(threads)
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=envs, threads=threads))
    policy = actor_like(env.get_observations()["policy"].shape[1], env.num_actions)
    obs = env.get_observations()
    env.timing.clear()
    policy_s = 0.0
    start = time.perf_counter()
    with torch.inference_mode():
        for _ in range(steps):
            t = time.perf_counter()
            actions = policy(obs["policy"])
            policy_s += time.perf_counter() - t
            obs, *_ = env.step(actions)
    total = time.perf_counter() - start
    env.backend.close()
    parts = dict(env.timing, policy=policy_s)
    return {"steps_per_s": envs * steps / total, **{k: v / total for k, v in parts.items()}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=256, help="robots (default: 256)")
    parser.add_argument("--steps", type=int, default=100, help="env steps per case (default: 100)")
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts (default: 1,2)")
    args = parser.parse_args(argv)
    order = ("physics", "estimator", "scheduler", "reward_obs", "policy", "policy_io")
    print(f"{'threads':>7} {'steps/s':>9} " + " ".join(f"{k:>10}" for k in order) + f" {'non-physics':>11}")
    for threads in (int(t) for t in args.threads.split(",")):
        r = measure(args.envs, args.steps, threads)
        shares = " ".join(f"{100 * r[k]:9.1f}%" for k in order)
        print(f"{threads:>7} {r['steps_per_s']:>9.0f} {shares} {100 * (1 - r['physics']):10.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
