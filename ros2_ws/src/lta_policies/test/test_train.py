"""The training script as a long job: torchrun's environment, precision, SIGTERM, resuming."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from lta_bgs.gaits import NAMES
from lta_policies.train import checkpoint_iterations, main as train_main, make_runner
from lta_policies.ppo_config import MIN_STD
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig

SMALL = ["locomotion", "--envs", "8", "--steps", "8", "--threads", "1"]


def test_torchrun_world_of_one_trains_as_rank_zero(tmp_path, monkeypatch):
    # What `torchrun --nproc_per_node 1` sets; rsl_rl stays on its single-process path.
    for key, value in (("WORLD_SIZE", "1"), ("RANK", "0"), ("LOCAL_RANK", "0")):
        monkeypatch.setenv(key, value)
    assert train_main([*SMALL, "--iterations", "1", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["world_size"] == 1 and session["samples"] == 64 and session["precision"] == "fp32"


def test_entropy_coefficient_reaches_ppo_and_the_provenance(tmp_path, capsys):
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1))
    assert make_runner(env, steps=8, log_dir=None, device="cpu", entropy_coef=0.001).alg.entropy_coef == 0.001
    assert train_main([*SMALL, "--iterations", "1", "--entropy-coef", "0.002", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["entropy_coef"] == 0.002
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--entropy-coef", "-0.1", "--runs-dir", str(tmp_path)])
    assert "--entropy-coef must be a finite number >= 0" in capsys.readouterr().err


def test_the_std_floor_reaches_ppo_and_the_provenance(tmp_path, capsys):
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1))
    runner = make_runner(env, steps=8, log_dir=None, device="cpu", min_std=0.05)
    dist = runner.alg.get_policy().distribution
    with torch.no_grad():
        dist.std_param.fill_(0.01)
    runner.alg.optimizer.step()   # the floor's hook runs after every step
    assert torch.allclose(dist.std_param, torch.full_like(dist.std_param, 0.05))
    assert train_main([*SMALL, "--iterations", "1", "--min-std", "0.1", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["min_std"] == 0.1
    for bad in ("0", "0.9", "nan"):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", "--min-std", bad, "--runs-dir", str(tmp_path)])
        assert "--min-std must lie in (0, 0.5]" in capsys.readouterr().err


def test_velocity_scale_and_slope_reach_the_reward_and_the_provenance(tmp_path, capsys):
    assert train_main([*SMALL, "--iterations", "1", "--velocity-scale", "0.25", "--velocity-linear", "0.2",
                       "--velocity-linear-norm", "1", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["velocity_scale"] == 0.25 and session["velocity_linear"] == 0.2
    assert session["velocity_linear_norm"] == 1
    weights = json.loads((run / "config.json").read_text())["env"]["weights"]
    assert weights["velocity_scale"] == 0.25 and weights["velocity_linear"] == 0.2
    assert weights["velocity_linear_norm"] == 1
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--velocity-linear-norm", "3", "--runs-dir", str(tmp_path)])
    assert "invalid choice: 3" in capsys.readouterr().err
    for flag, bad, bound in (("--velocity-scale", "0", "> 0"), ("--velocity-scale", "nan", "> 0"),
                             ("--velocity-linear", "-0.1", ">= 0"), ("--velocity-linear", "inf", ">= 0")):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", flag, bad, "--runs-dir", str(tmp_path)])
        assert f"{flag} must be a finite number {bound}" in capsys.readouterr().err


def test_command_shares_reach_the_commands_and_the_provenance(tmp_path, capsys):
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--zero-speed-share", "0.3",
                       "--fast-share", "0.2", "--sideways-share", "0.1", "--backward-fraction", "0.25",
                       "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["zero_speed_share"] == 0.3 and session["backward_fraction"] == 0.25
    assert session["fast_share"] == 0.2 and session["sideways_share"] == 0.1
    commands = json.loads((run / "config.json").read_text())["env"]["commands"]
    assert commands["zero_speed_share"] == 0.3 and commands["backward_fraction"] == 0.25
    assert commands["fast_share"] == 0.2 and commands["sideways_share"] == 0.1
    assert commands["lateral_share"] == 0.5   # the recipe's otherwise
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--rough-speed-limit", "1.2",
                       "--runs-dir", str(tmp_path / "limited")]) == 0
    (limited,) = (tmp_path / "limited").iterdir()
    assert json.loads((limited / "provenance.json").read_text())["sessions"][0]["rough_speed_limit"] == 1.2
    assert json.loads((limited / "config.json").read_text())["env"]["rough_speed_limit"] == 1.2
    for args, message in ((["--rough-speed-limit", "0"], "--rough-speed-limit must be a finite speed > 0"),
                          (["--rough-speed-limit", "nan"], "--rough-speed-limit must be a finite speed > 0"),
                          (["--recipe", "flat", "--rough-speed-limit", "1"], "--rough-speed-limit needs a terrain"),
                          (["--recipe", "flat", "--sideways-share", "0.1"], "--sideways-share needs per-gait ranges")):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", *args, "--runs-dir", str(tmp_path / "refused")])
        assert message in capsys.readouterr().err
    for flag in ("--zero-speed-share", "--fast-share", "--sideways-share", "--backward-fraction"):
        for bad in ("-0.1", "1.5", "nan"):
            with pytest.raises(SystemExit):
                train_main([*SMALL, "--iterations", "1", flag, bad, "--runs-dir", str(tmp_path / "refused")])
            assert f"{flag} must lie in [0, 1]" in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()   # refused before the run's directory was made


def test_command_reach_starts_a_new_runs_curriculum_and_is_refused_where_it_cannot(tmp_path, capsys):
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--command-reach", "0.9",
                       "--runs-dir", str(tmp_path / "runs")]) == 0
    (run,) = (tmp_path / "runs").iterdir()
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["start_command_reach"] == 0.9   # the recipe's own is 0.6
    # From a checkpoint, the option replaces the reach the checkpoint restores.
    plain = tmp_path / "plain"
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--runs-dir", str(plain)]) == 0
    (plain_run,) = plain.iterdir()
    assert json.loads((plain_run / "provenance.json").read_text())["sessions"][0]["start_command_reach"] == 0.6
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--init-from",
                       str(plain_run / "model_0.pt"), "--command-reach", "0.8", "--runs-dir", str(tmp_path / "tuned")]) == 0
    (tuned,) = (tmp_path / "tuned").iterdir()
    assert json.loads((tuned / "provenance.json").read_text())["sessions"][0]["start_command_reach"] == 0.8
    for args, message in ((["--recipe", "robust", "--command-reach", "0"], "--command-reach must lie in (0, 1]"),
                          (["--recipe", "robust", "--command-reach", "1.2"], "--command-reach must lie in (0, 1]"),
                          (["--recipe", "flat", "--command-reach", "1"], "--command-reach needs a recipe with"),
                          (["--resume", str(run), "--command-reach", "1"], "a resumed run goes on at")):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", *args, "--runs-dir", str(tmp_path / "refused")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()
    assert len(list((tmp_path / "runs").iterdir())) == 1
    assert len(json.loads((run / "provenance.json").read_text())["sessions"]) == 1   # the resume never ran


def test_gait_weights_reach_the_commands_and_the_provenance(tmp_path, capsys):
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "robust", "--gait-weight", "pronk=2",
                       "--gait-weight", "Bound=1.5", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    expected = [1.0, 1.0, 1.0, 1.5, 2.0, 1.0, 1.0, 1.0]   # stand trot run bound pronk limp amble hop
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["gait_weights"] == expected
    assert json.loads((run / "config.json").read_text())["env"]["commands"]["gait_weights"] == expected
    for args, message in ((["--gait-weight", "pronk"], "--gait-weight pronk: expected GAIT=W"),
                          (["--gait-weight", "gallop=2"], "unknown gait 'gallop'"),
                          (["--gait-weight", "pronk=-1"], "the weight must be a finite number >= 0"),
                          (["--gait-weight", "pronk=x"], "--gait-weight pronk=x: could not convert"),
                          ([f"--gait-weight={name}=0" for name in NAMES], "at least one gait needs a weight > 0")):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", *args, "--runs-dir", str(tmp_path / "refused")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()


def test_flat_share_needs_a_terrain_curriculum_and_reaches_it(tmp_path, capsys):
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--flat-share", "0.25", "--runs-dir", str(tmp_path)])
    assert "--flat-share needs a terrain curriculum" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())   # refused before the run's directory was made
    assert train_main([*SMALL, "--iterations", "1", "--recipe", "rough", "--flat-share", "0.25",
                       "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["flat_share"] == 0.25
    assert json.loads((run / "config.json").read_text())["env"]["flat_share"] == 0.25


def test_a_resume_keeps_the_runs_seed_unless_told_another(tmp_path):
    assert train_main([*SMALL, "--iterations", "1", "--seed", "5", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert train_main([*SMALL, "--iterations", "1", "--resume", str(run)]) == 0
    assert train_main([*SMALL, "--iterations", "1", "--resume", str(run), "--seed", "6"]) == 0
    sessions = json.loads((run / "provenance.json").read_text())["sessions"]
    assert [s["seed"] for s in sessions] == [5, 5, 6]


def test_stance_feet_reach_the_scheduler_the_record_and_the_policy_file_and_a_resume_keeps_them(tmp_path, capsys):
    from lta_policies.evaluate import actor_from_file

    assert train_main([*SMALL, "--iterations", "1", "--stance-feet", "ground", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert train_main([*SMALL, "--iterations", "1", "--resume", str(run)]) == 0
    sessions = json.loads((run / "provenance.json").read_text())["sessions"]
    assert [s["stance_feet"] for s in sessions] == ["ground", "ground"]
    assert json.loads((run / "config.json").read_text())["env"]["stance_feet"] == "ground"
    assert actor_from_file(run / "actor.pt").stance_feet == "ground"
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--resume", str(run), "--stance-feet", "base"])
    assert "that run trains with --stance-feet ground, not base" in capsys.readouterr().err
    assert len(json.loads((run / "provenance.json").read_text())["sessions"]) == 2


def test_swing_height_scale_reaches_the_reward_and_the_provenance(tmp_path, capsys):
    assert train_main([*SMALL, "--iterations", "1", "--swing-height-scale", "0.09", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["swing_height_scale"] == 0.09
    assert json.loads((run / "config.json").read_text())["env"]["weights"]["swing_height_scale"] == 0.09
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--swing-height-scale", "-1", "--runs-dir", str(tmp_path)])
    assert "--swing-height-scale must be a finite number > 0" in capsys.readouterr().err
    for bad, message in ((["--swing-height-floor", "0.05"], "--swing-height-floor needs --swing-height-scale"),
                         (["--swing-height-scale", "0.07", "--swing-height-floor", "nan"],
                          "--swing-height-floor must be a finite height > 0")):
        with pytest.raises(SystemExit):
            train_main([*SMALL, "--iterations", "1", *bad, "--runs-dir", str(tmp_path / "refused")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()
    assert train_main([*SMALL, "--iterations", "1", "--swing-height-scale", "0.07", "--swing-height-floor", "0.05",
                       "--runs-dir", str(tmp_path / "floor")]) == 0
    (run,) = (tmp_path / "floor").iterdir()
    assert json.loads((run / "provenance.json").read_text())["sessions"][0]["swing_height_floor"] == 0.05
    assert json.loads((run / "config.json").read_text())["env"]["weights"]["swing_height_floor"] == 0.05


def test_several_processes_need_a_gpu_each(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("WORLD_SIZE", "2")
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "1", "--runs-dir", str(tmp_path)])
    assert "one process per GPU" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_bf16_precision_is_rsl_rls_mixed_precision_and_foreach_adam_is_on():
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1))
    runner = make_runner(env, steps=8, log_dir=None, device="cpu", precision="bf16")
    assert runner.alg.use_mixed_precision is True
    assert all(group["foreach"] for group in runner.alg.optimizer.param_groups)
    assert make_runner(env, steps=8, log_dir=None, device="cpu").alg.use_mixed_precision is False
    with pytest.raises(ValueError, match="precision"):
        make_runner(env, steps=8, log_dir=None, device="cpu", precision="fp16")


def test_sigterm_saves_the_run_and_resume_continues_from_the_newest_checkpoint(tmp_path):
    command = [sys.executable, "-m", "lta_policies.train", *SMALL, "--iterations", "100000",
               "--save-interval", "2", "--runs-dir", str(tmp_path)]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    deadline = time.monotonic() + 120
    run = None
    while time.monotonic() < deadline and proc.poll() is None:
        runs = list(tmp_path.iterdir())
        if runs and 4 in checkpoint_iterations(runs[0]):
            run = runs[0]
            break
        time.sleep(0.2)
    assert run is not None, f"no checkpoint 4 within 120 s: {proc.stderr.read() if proc.poll() is not None else ''}"
    running = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert running["end_iteration"] is None and running["command"].endswith(str(tmp_path))  # written at start
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 0
    stopped_at = checkpoint_iterations(run)[-1]
    assert stopped_at >= 4 and (run / "actor.pt").is_file()
    first = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert first["end_iteration"] == stopped_at

    with pytest.raises(SystemExit):   # a run goes on with its own recipe
        train_main([*SMALL, "--iterations", "2", "--resume", str(run), "--recipe", "robust"])
    assert train_main([*SMALL, "--iterations", "2", "--resume", str(run)]) == 0
    sessions = json.loads((run / "provenance.json").read_text())["sessions"]
    assert sessions[1]["recipe"] == "flat"
    assert sessions[1]["start_iteration"] == stopped_at
    assert sessions[1]["end_iteration"] == stopped_at + 1
    assert checkpoint_iterations(run)[-1] == stopped_at + 1


def test_curves_plot_runs_side_by_side(tmp_path, capsys):
    from torch.utils.tensorboard import SummaryWriter

    from lta_policies.curves import main as curves_main

    for name, offset in (("a", 0.0), ("b", 1.0)):
        writer = SummaryWriter(log_dir=str(tmp_path / name))
        for it in range(60):
            writer.add_scalar("Train/mean_reward", it + offset, it)
            writer.add_scalar("/episode/fall_rate", 0.5, it)
        writer.close()
    out = tmp_path / "plot" / "curves.png"
    assert curves_main([str(tmp_path / "a"), str(tmp_path / "b"), "--window", "10", "-o", str(out)]) == 0
    assert out.stat().st_size > 0
    lines = (tmp_path / "plot" / "curves.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 2 * 60
    printed = capsys.readouterr().out
    assert "a: last 10 iterations: mean reward 54.500, fall rate 0.500" in printed
    assert "b: last 10 iterations: mean reward 55.500" in printed
    with pytest.raises(SystemExit, match="no TensorBoard event file"):
        curves_main([str(tmp_path / "plot"), "-o", str(out)])


def test_training_starts_from_shipped_weights_and_holds_the_actor_while_the_critic_warms_up(tmp_path):
    from lta_policies import SHIPPED_LOCOMOTION_POLICY
    from lta_policies.ppo_config import load_actor
    from lta_policies.warm_start import freeze_actor, is_deployment_file, load_deployed_actor

    assert is_deployment_file(SHIPPED_LOCOMOTION_POLICY)
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=8, threads=1, terrain="curriculum"))
    runner = make_runner(env, steps=8, log_dir=None, device="cpu")
    load_deployed_actor(runner, SHIPPED_LOCOMOTION_POLICY)
    obs = env.get_observations()
    shipped = load_actor(SHIPPED_LOCOMOTION_POLICY)
    actor = runner.alg.get_policy()
    with torch.no_grad():
        torch.testing.assert_close(actor(obs), shipped(obs["policy"]))
    train_std = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)["train_std"]
    low, high = actor.distribution.std_range
    torch.testing.assert_close(actor.distribution.std_param.detach(), train_std.clamp(low, high))

    def snapshot():
        return ([p.detach().clone() for p in actor.parameters()],
                [p.detach().clone() for p in runner.alg.critic.parameters()])

    freeze_actor(runner, iterations=1)
    before = snapshot()
    runner.learn(num_learning_iterations=1)
    held = snapshot()
    assert all(torch.equal(a, b) for a, b in zip(before[0], held[0]))          # actor as shipped
    assert not all(torch.equal(a, b) for a, b in zip(before[1], held[1]))      # the critic learnt
    runner.learn(num_learning_iterations=1)
    assert not all(torch.equal(a, b) for a, b in zip(held[0], snapshot()[0]))  # warm-up over


def test_deployment_weights_trained_under_a_lower_std_floor_start_at_this_runs_floor(tmp_path):
    from lta_policies import SHIPPED_LOCOMOTION_POLICY
    from lta_policies.warm_start import load_deployed_actor

    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    blob["train_std"] = torch.full_like(blob["train_std"], 0.05)    # as if trained with --min-std 0.05
    blob["train_std"][0] = 0.3
    low_std = tmp_path / "low_std.pt"
    torch.save(blob, low_std)
    runner = make_runner(LocomotionEnv(LocomotionEnvConfig(num_envs=2, threads=1)), steps=2, log_dir=None, device="cpu")
    load_deployed_actor(runner, low_std)
    std = runner.alg.get_policy().distribution.std_param.detach()
    assert std[0].item() == pytest.approx(0.3) and torch.all(std[1:] == MIN_STD)


def test_the_robust_recipe_from_deployment_weights_records_itself(tmp_path, capsys):
    from lta_policies import SHIPPED_LOCOMOTION_POLICY

    assert train_main([*SMALL, "--recipe", "robust", "--iterations", "2", "--critic-warmup", "1",
                       "--init-from", str(SHIPPED_LOCOMOTION_POLICY), "--runs-dir", str(tmp_path)]) == 0
    assert "critic warm-up: the first 1 iterations" in capsys.readouterr().out
    (run,) = tmp_path.iterdir()
    session = json.loads((run / "provenance.json").read_text())["sessions"][0]
    assert session["recipe"] == "robust" and session["critic_warmup"] == 1 and session["start_iteration"] == 0
    assert session["command_reach"] == 0.6   # how far its command curriculum got (`run`'s /cmd_vel limits)
    config = json.loads((run / "config.json").read_text())
    assert config["env"]["terrain"] == "curriculum" and config["env"]["commands"]["lateral_share"] > 0
    # Shipping it traces the stages back through the shipped policy's own record.
    from lta_policies.ship import lineage

    shipped = json.loads(SHIPPED_LOCOMOTION_POLICY.with_suffix(".json").read_text())["stages"]
    stages = lineage(run, session["end_iteration"], None)
    assert [s["run"] for s in stages] == [s["run"] for s in shipped] + [run.name]
    assert stages[-1]["recipe"] == "robust" and stages[-1]["samples"] == 2 * 64
    # Its checkpoints carry the curricula; a resume goes on from them, not from the start.
    checkpoint = run / f"model_{session['end_iteration']}.pt"
    saved = torch.load(checkpoint, weights_only=False)["infos"]["curricula"]
    assert len(saved["terrain"]["levels"]) == 8 and saved["commands"]["reach"] == 0.6
    saved["terrain"]["levels"], saved["commands"]["reach"] = [5] * 8, 0.8
    edited = torch.load(checkpoint, weights_only=False)
    edited["infos"]["curricula"] = saved
    torch.save(edited, checkpoint)
    capsys.readouterr()
    assert train_main([*SMALL, "--iterations", "1", "--resume", str(run), "--backward-fraction", "0.25"]) == 0
    assert "curricula restored: terrain (mean level 5.00), commands (reach 0.80)" in capsys.readouterr().out
    from lta_policies.ship import main as ship_main

    assert ship_main([str(run), "--out-dir", str(tmp_path / "ship"), "--name", "pi",
                      "--robots-per-gait", "1", "--seconds", "0.5", "--threads", "1"]) == 0
    record = json.loads((tmp_path / "ship" / "pi.json").read_text())
    assert record["stages"][-1]["command_reach"] >= 0.8   # its checkpoint's
    assert record["stages"][-1]["backward_fraction"] == 0.25   # the run's last session's (`run`'s v_x < 0 limit)
    # Each session of the run is a stage of its own, with its own command.
    first, resumed = record["stages"][-2:]
    assert first["run"] == resumed["run"] == run.name and first["backward_fraction"] == 0.0
    assert "--resume" in resumed["command"] and "--resume" not in first["command"]
    assert (first["start_iteration"], first["end_iteration"]) == (0, resumed["start_iteration"])
    assert record["samples"] == sum(stage["samples"] for stage in record["stages"])
    # A new run from that checkpoint (going back to it, say) starts at its levels and reach too.
    assert train_main([*SMALL, "--recipe", "robust", "--iterations", "1", "--init-from", str(checkpoint),
                       "--runs-dir", str(tmp_path / "branch")]) == 0
    assert "curricula restored: terrain (mean level 5.00), commands (reach 0.80)" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        train_main([*SMALL, "--iterations", "2", "--critic-warmup", "2", "--runs-dir", str(tmp_path)])


def test_a_session_is_part_of_a_checkpoint_only_if_it_began_before_the_file_was_written(tmp_path):
    from lta_policies.ship import trained_it

    checkpoint = tmp_path / "model_100.pt"
    checkpoint.write_bytes(b"")
    written = checkpoint.stat().st_mtime
    # Resumed at 100, the same iteration: only the file's time tells whether it trained it.
    assert trained_it({"start_iteration": 100, "started_at": written - 5}, 100, checkpoint)
    assert not trained_it({"start_iteration": 100, "started_at": written + 5}, 100, checkpoint)
    assert trained_it({"start_iteration": 100}, 100, None)             # no file: by the iteration
    assert not trained_it({"start_iteration": 101}, 100, tmp_path / "gone.pt")


def test_each_stage_counts_the_samples_its_session_collected(tmp_path):
    from lta_policies.ship import lineage

    run = tmp_path / "locomotion_bio_x"
    run.mkdir()
    # config.json is the last session's: 512 envs; the first session ran 256 and recorded its samples.
    (run / "config.json").write_text(json.dumps({"env": {"num_envs": 512, "seed": 1},
                                                 "runner": {"num_steps_per_env": 24}}))
    sessions = [{"command": "train --envs 256", "start_iteration": 0, "end_iteration": 99, "samples": 100 * 256 * 24,
                 "wall_time_s": 60.0},
                {"command": "train --resume --envs 512", "start_iteration": 99, "end_iteration": None}]
    (run / "provenance.json").write_text(json.dumps({"sessions": sessions}))
    first, second = lineage(run, 150, None)
    assert first["samples"] == 100 * 256 * 24 and first["end_iteration"] == 99
    assert second["samples"] == 52 * 512 * 24   # unfinished: the run's config.json


def test_a_run_from_shipped_weights_keeps_the_stages_they_had_when_a_descendant_replaced_them(tmp_path):
    import shutil

    from lta_policies import SHIPPED_LOCOMOTION_POLICY
    from lta_policies.ship import lineage

    weights = tmp_path / "pi.pt"
    shutil.copy(SHIPPED_LOCOMOTION_POLICY, weights)
    run = tmp_path / "locomotion_bio_child"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env": {"num_envs": 2, "seed": 1}, "runner": {"num_steps_per_env": 2}}))
    (run / "provenance.json").write_text(json.dumps({"sessions": [
        {"command": "train --init-from pi.pt", "start_iteration": 0, "end_iteration": 9, "samples": 40,
         "wall_time_s": 1.0, "init_from": str(weights)}]}))
    parent = {"run": "locomotion_bio_parent", "samples": 100, "wall_time_s": 2.0}
    weights.with_suffix(".json").write_text(json.dumps({"stages": [parent]}))
    assert [s["run"] for s in lineage(run, 9, None)] == ["locomotion_bio_parent", run.name]
    # Shipped since from this run: the file's record now lists this run and what came after it.
    weights.with_suffix(".json").write_text(json.dumps({"stages": [parent, {"run": run.name}, {"run": "grandchild"}]}))
    assert [s["run"] for s in lineage(run, 9, None)] == ["locomotion_bio_parent", run.name]


def test_a_nan_reward_term_stops_training_naming_it(tmp_path, monkeypatch, capsys):
    import numpy as np

    from lta_policies import rewards

    monkeypatch.setattr(rewards, "velocity_tracking", lambda v, cmd, *shape: np.full(len(v), np.nan))
    assert train_main([*SMALL, "--iterations", "2", "--runs-dir", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "non-finite reward term(s): velocity" in err and "stopped without saving" in err


def test_a_nan_loss_stops_training_naming_it():
    from lta_policies.train import stop_on_non_finite_loss

    checked = stop_on_non_finite_loss(lambda: {"surrogate": 0.1, "value": float("nan")})
    with pytest.raises(FloatingPointError, match="non-finite PPO loss.*value"):
        checked()
    assert stop_on_non_finite_loss(lambda: {"surrogate": 0.1})() == {"surrogate": 0.1}


def test_evaluate_reads_a_checkpoints_variant_from_its_run(tmp_path):
    from lta_policies.evaluate import load_for_evaluation

    assert train_main([*SMALL, "--iterations", "1", "--variant", "no_se", "--runs-dir", str(tmp_path)]) == 0
    (run,) = tmp_path.iterdir()
    assert load_for_evaluation(run / "model_0.pt", None)[1] == "no_se"   # 69 inputs, as bio's: only the run says
    assert load_for_evaluation(run / "actor.pt", None)[1] == "no_se"
