"""One benchmark measurement, run as a script by ``lta_policies.benchmark`` in a process of its own.

    python iteration_worker.py SPEC_JSON

The packages it imports come first on PYTHONPATH, so the same file times this tree or a baseline
commit's (its ``lta_policies`` may predate this file and ``train.make_runner``). SPEC_JSON:
    mode:       "iterations" (time whole PPO iterations) or "trace" (record an env rollout)
    threads, envs, steps, iterations, warmup, seed, policy ("shipped" or "fresh"), profile (bool),
    precision ("fp32" or "bf16", this tree only)
    out:        "trace": the .npz file to write
The last line printed is one JSON object: the figures, or for "trace" the file written, and the
folder of the lta_policies that ran.
"""

from __future__ import annotations

import cProfile
import importlib.util
import io
import json
import pstats
import resource
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

import lta_policies
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.ppo_config import load_actor

SHIPPED = Path(lta_policies.__file__).parent / "data" / "pi_L_bio.pt"


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def build_runner(env, spec: dict, log_dir: str):
    """The training script's runner, as this tree's train.py builds it."""
    from lta_policies import train

    if hasattr(train, "make_runner"):
        return train.make_runner(env, steps=spec["steps"], log_dir=log_dir, device="cpu",
                                 precision=spec.get("precision", "fp32"))
    if spec.get("precision", "fp32") != "fp32":
        raise SystemExit("this tree has no --precision option")
    # The tree before the benchmark measured whole iterations (commit 4fbfed7): train.main's lines.
    from rsl_rl.runners import OnPolicyRunner

    from lta_policies.ppo_config import install_std_floor, ppo_runner_config

    cfg = ppo_runner_config(num_steps_per_env=spec["steps"], save_interval=10**9, init_std=train.INIT_STD,
                            experiment_name="lta_locomotion_bio", learning_rate=5e-4)
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, device="cpu")
    install_std_floor(runner)
    return runner


def load_shipped_actor(runner) -> None:
    """Put the shipped π_L into the runner's actor, so the robots walk as they do when training
    fine-tunes it (a fresh policy falls within a second, and resets would dominate the figures).
    ``warm_start`` comes from this file's own tree, so a baseline commit is warm-started alike."""
    spec = importlib.util.spec_from_file_location("lta_warm_start", Path(__file__).with_name("warm_start.py"))
    warm_start = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(warm_start)
    warm_start.load_deployed_actor(runner, SHIPPED)


def timed(owner, name: str, totals: dict, key: str) -> None:
    """Wrap the bound method ``owner.name`` so each call adds its wall time to totals[key]."""
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[key] += time.perf_counter() - start

    setattr(owner, name, wrapper)


def measure_iterations(spec: dict) -> dict:
    torch.manual_seed(spec["seed"])
    torch.set_num_threads(spec["threads"])
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=spec["envs"], threads=spec["threads"], seed=spec["seed"]))
    with tempfile.TemporaryDirectory() as log_dir:
        runner = build_runner(env, spec, log_dir)
        runner.cfg["save_interval"] = 10**9     # no checkpoints inside the timed span
        if spec["policy"] == "shipped":
            load_shipped_actor(runner)
        totals: dict[str, float] = defaultdict(float)
        timed(runner.alg, "act", totals, "policy")
        timed(runner.alg, "update", totals, "update")
        timed(env, "step", totals, "env_step")
        runner.learn(num_learning_iterations=spec["warmup"])
        totals.clear()
        env.timing.clear()
        profiler = cProfile.Profile() if spec["profile"] else None
        wall, cpu = time.perf_counter(), cpu_seconds()
        if profiler:
            profiler.enable()
        runner.learn(num_learning_iterations=spec["iterations"])
        if profiler:
            profiler.disable()
        wall, cpu = time.perf_counter() - wall, cpu_seconds() - cpu
    env.backend.close()
    samples = spec["envs"] * spec["steps"] * spec["iterations"]
    physics = env.timing["physics"]
    split = {"physics": physics, "env_rest": totals["env_step"] - physics, "policy": totals["policy"],
             "update": totals["update"]}
    split["other"] = wall - sum(split.values())
    result = {"samples_per_s": samples / wall, "cpu_s_per_ksample": 1e3 * cpu / samples,
              "iteration_s": wall / spec["iterations"], "split_s": {k: v / spec["iterations"] for k, v in split.items()}}
    if profiler:
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(25)
        result["profile"] = text.getvalue()
    return result


def trace(spec: dict) -> dict:
    """Observations, rewards and resets over a rollout of the shipped π_L's actions plus seeded
    noise (robots walk, stumble and reset), for the bit-identical check."""
    torch.set_num_threads(spec["threads"])
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=spec["envs"], threads=spec["threads"], seed=spec["seed"]))
    actor = load_actor(SHIPPED)
    noise = torch.Generator().manual_seed(spec["seed"])
    obs = env.get_observations()
    record = defaultdict(list)
    with torch.inference_mode():
        for _ in range(spec["steps"]):
            actions = actor(obs["policy"]) + 0.3 * torch.randn(env.num_envs, env.num_actions, generator=noise)
            obs, rewards, dones, _ = env.step(actions)
            for key, value in (("policy", obs["policy"]), ("privileged", obs["privileged"]),
                               ("rewards", rewards), ("dones", dones)):
                record[key].append(value.numpy().copy())
    env.backend.close()
    np.savez(spec["out"], **{k: np.stack(v) for k, v in record.items()})
    return {"trace": spec["out"]}


def main() -> int:
    spec = json.loads(sys.argv[1])
    result = trace(spec) if spec["mode"] == "trace" else measure_iterations(spec)
    # Which tree's packages ran: the benchmark checks it for every measurement and trace.
    result["lta_policies"] = str(Path(lta_policies.__file__).parent)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
