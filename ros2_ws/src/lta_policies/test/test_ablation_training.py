"""The ablation study's training driver: one recipe and budget for every variant, resumable."""

from __future__ import annotations

import argparse
import json

import pytest

from lta_policies import ablation_training
from lta_policies.train import checkpoint_iterations

TINY = ["--iterations", "2", "--envs", "4", "--steps", "4", "--threads", "1", "--precision", "fp32",
        "--save-interval", "1"]


def sessions(run) -> list[dict]:
    return json.loads((run / "provenance.json").read_text())["sessions"]


def test_the_variants_train_alike_and_a_rerun_skips_the_finished_and_resumes_the_interrupted(tmp_path, capsys):
    study = tmp_path / "study"
    args = [*TINY, "--variants", "bio,no_beta", "--study-dir", str(study)]
    assert ablation_training.main(args) == 0
    runs = {v: ablation_training.study_run(study / v) for v in ("bio", "no_beta")}
    for variant, run in runs.items():
        assert run.name.startswith(f"locomotion_{variant}_") and checkpoint_iterations(run) == [0, 1]
        (session,) = sessions(run)
        assert (session["recipe"], session["seed"], session["end_iteration"]) == ("flat", 1, 1)
    recorded = json.loads((study / "study.json").read_text())
    assert recorded["recipe"] == "flat" and recorded["settings"]["iterations"] == 2

    (runs["no_beta"] / "model_1.pt").unlink()   # as if killed after its first checkpoint
    capsys.readouterr()
    assert ablation_training.main(args) == 0
    out = capsys.readouterr().out
    assert f"bio: done ({runs['bio']}, iteration 1)" in out
    assert f"no_beta: resuming {runs['no_beta']} at iteration 0" in out
    assert len(sessions(runs["bio"])) == 1 and checkpoint_iterations(runs["no_beta"]) == [0, 1]
    resumed = sessions(runs["no_beta"])[-1]
    assert (resumed["start_iteration"], resumed["end_iteration"], resumed["seed"]) == (0, 1, 1)


def test_a_run_stopped_before_its_first_checkpoint_is_started_afresh(tmp_path, capsys):
    study = tmp_path / "study"
    empty = study / "no_se" / "locomotion_no_se_20260101_000000"
    empty.mkdir(parents=True)
    (empty / "config.json").write_text("{}")
    assert ablation_training.main([*TINY, "--variants", "no_se", "--study-dir", str(study)]) == 0
    assert f"{empty} has no checkpoint; removing it" in capsys.readouterr().out
    run = ablation_training.study_run(study / "no_se")
    assert run != empty and not empty.exists() and checkpoint_iterations(run) == [0, 1]


def test_a_study_goes_on_only_with_its_own_budget(tmp_path, capsys):
    study = tmp_path / "study"
    study.mkdir()
    settings = {"iterations": 2000, "seed": 1, "envs": 256, "steps": 24}
    (study / "study.json").write_text(json.dumps({"commit": "abc", "recipe": "flat", "settings": settings}))
    assert ablation_training.main([*TINY, "--study-dir", str(study)]) == 2
    err = capsys.readouterr().err
    assert "this command asks" in err and "another --study-dir" in err and len(err.strip().splitlines()) == 1


def test_a_variant_folder_with_two_runs_is_refused_before_any_training(tmp_path, capsys):
    study = tmp_path / "study"
    for name in ("locomotion_no_se_20260101_000000", "locomotion_no_se_20260102_000000"):
        (study / "no_se" / name).mkdir(parents=True)
    assert ablation_training.main([*TINY, "--study-dir", str(study)]) == 2
    assert "holds 2 runs" in capsys.readouterr().err
    assert not (study / "bio").exists()


@pytest.mark.parametrize("bad", [["--variants", "bio,bio"], ["--variants", "beta"], ["--iterations", "0"]])
def test_bad_options_are_refused(tmp_path, bad):
    with pytest.raises(SystemExit) as exit_info:
        ablation_training.main([*TINY, *bad, "--study-dir", str(tmp_path)])
    assert exit_info.value.code == 2


def test_a_resumption_asks_train_for_the_iterations_left(tmp_path):
    run = tmp_path / "no_se" / "locomotion_no_se_20260101_000000"
    run.mkdir(parents=True)
    args = argparse.Namespace(
        iterations=2000, seed=1, envs=256, steps=24, threads=2, precision="bf16", save_interval=50,
        study_dir=tmp_path, learning_rate_steps=[])
    fresh = ablation_training.train_command("no_se", args, None, *ablation_training.phase(0, 2000, []))
    assert fresh[fresh.index("--recipe") + 1] == "flat" and fresh[fresh.index("--iterations") + 1] == "2000"
    (run / "model_1200.pt").touch()
    resumed = ablation_training.train_command("no_se", args, run, *ablation_training.phase(1201, 2000, []))
    assert resumed[resumed.index("--resume") + 1] == str(run) and "--recipe" not in resumed
    assert resumed[resumed.index("--iterations") + 1] == "800"   # iterations 1200 to 1999
    assert not ablation_training.finished(run, 2000)
    (run / "model_1999.pt").touch()
    assert ablation_training.finished(run, 2000)


def test_learning_rate_steps_are_parsed_and_split_the_study_into_phases():
    steps = ablation_training.parse_learning_rate_steps("4000:2e-4, 6000:1e-4", 8000)
    assert steps == [[4000, 2e-4], [6000, 1e-4]]
    assert ablation_training.phase(0, 8000, steps) == (4000, 5e-4)   # Table 3's before the first step
    assert ablation_training.phase(3999, 8000, steps) == (4000, 5e-4)
    assert ablation_training.phase(4000, 8000, steps) == (6000, 2e-4)
    assert ablation_training.phase(7000, 8000, steps) == (8000, 1e-4)
    assert ablation_training.parse_learning_rate_steps("", 8000) == []
    for bad, message in (("4000", "expected ITERATION:RATE"), ("x:1e-4", "expected ITERATION:RATE"),
                         ("8000:1e-4", "must lie between 0"), ("0:1e-4", "must lie between 0"),
                         ("4000:0", "finite number > 0"), ("4000:nan", "finite number > 0"),
                         ("6000:1e-4,4000:2e-4", "increasing order")):
        with pytest.raises(ValueError, match=message):
            ablation_training.parse_learning_rate_steps(bad, 8000)


def test_a_finished_study_is_extended_alike_with_its_learning_rate_steps(tmp_path, capsys):
    study = tmp_path / "study"
    assert ablation_training.main([*TINY, "--study-dir", str(study)]) == 0   # all three to iteration 1
    extended = [*TINY, "--iterations", "4", "--learning-rate-steps", "3:1e-4", "--study-dir", str(study)]
    assert ablation_training.main([*extended, "--variants", "bio"]) == 0
    out = capsys.readouterr().out
    assert "extending the study from 2 to 4 iterations" in out
    assert "bio: to iteration 2 at learning rate 0.0005" in out and "bio: to iteration 3 at learning rate 0.0001" in out
    run = ablation_training.study_run(study / "bio")
    assert checkpoint_iterations(run)[-1] == 3
    assert [(s["start_iteration"], s["learning_rate"]) for s in sessions(run)] == [(0, 5e-4), (1, 5e-4), (2, 1e-4)]
    recorded = json.loads((study / "study.json").read_text())
    assert recorded["settings"]["iterations"] == 4 and recorded["settings"]["learning_rate_steps"] == [[3, 1e-4]]
    (extension,) = recorded["extensions"]
    assert extension["from_iterations"] == 2
    # Going on with the extension's settings is no new extension; going back to the old ones is refused.
    assert ablation_training.main([*extended, "--variants", "bio"]) == 0
    assert len(json.loads((study / "study.json").read_text())["extensions"]) == 1
    assert ablation_training.main([*TINY, "--study-dir", str(study)]) == 2
    assert "this command asks" in capsys.readouterr().err


def test_an_extension_waits_for_the_study_to_finish_and_keeps_its_learning_rates(tmp_path, capsys):
    study = tmp_path / "study"
    study.mkdir()
    settings = {"iterations": 2, "seed": 1, "envs": 4, "steps": 4}   # a study from before learning-rate steps
    (study / "study.json").write_text(json.dumps({"commit": "abc", "recipe": "flat", "settings": settings}))
    assert ablation_training.main([*TINY, "--iterations", "4", "--study-dir", str(study)]) == 2
    assert "finish bio, no_beta, no_se at the study's 2 iterations" in capsys.readouterr().err
    assert ablation_training.main([*TINY, "--iterations", "4", "--learning-rate-steps", "1:1e-4",
                                   "--study-dir", str(study)]) == 2   # would change iterations already run
    assert "this command asks" in capsys.readouterr().err
    assert not (study / "bio").exists()


def test_a_resumption_mid_phase_goes_on_at_that_phases_rate(tmp_path):
    run = tmp_path / "bio" / "locomotion_bio_20260101_000000"
    run.mkdir(parents=True)
    (run / "model_4500.pt").touch()
    args = argparse.Namespace(
        iterations=8000, seed=1, envs=256, steps=24, threads=2, precision="fp32", save_interval=50,
        study_dir=tmp_path, learning_rate_steps=[[4000, 2e-4], [6000, 1e-4]])
    end, rate = ablation_training.phase(ablation_training.next_iteration(run), 8000, args.learning_rate_steps)
    command = ablation_training.train_command("bio", args, run, end, rate)
    assert command[command.index("--iterations") + 1] == "1500"   # iterations 4500 to 5999
    assert float(command[command.index("--learning-rate") + 1]) == 2e-4


def test_a_broken_study_record_is_one_line(tmp_path, capsys):
    study = tmp_path / "study"
    study.mkdir()
    for text in ("{", '{"commit": "abc", "settings": [1]}', '{"settings": {"iterations": 2}}'):
        (study / "study.json").write_text(text)
        assert ablation_training.main([*TINY, "--study-dir", str(study)]) == 2
        err = capsys.readouterr().err
        assert "study.json is not" in err and len(err.strip().splitlines()) == 1
    assert not (study / "bio").exists()


def test_ship_names_the_study_files_and_prints_the_evaluation(tmp_path, monkeypatch, capsys):
    for variant in ablation_training.VARIANTS:
        (tmp_path / variant / f"locomotion_{variant}_20260101_000000").mkdir(parents=True)
    shipped = []

    class Done:
        returncode = 0

    monkeypatch.setattr(ablation_training.subprocess, "run", lambda command: shipped.append(command) or Done())
    assert ablation_training.ship(tmp_path, list(ablation_training.VARIANTS)) == 0
    assert [c[c.index("--name") + 1] for c in shipped] == ["pi_L_bio_flat", "pi_L_no_beta", "pi_L_no_se"]
    out = capsys.readouterr().out
    assert "lta_policies.ablations --bio" in out and "pi_L_no_se.pt" in out
