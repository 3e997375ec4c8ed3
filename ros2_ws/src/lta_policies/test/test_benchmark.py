"""The training benchmark's machinery: a baseline tree from git, its worker process, the checks."""

import subprocess
from pathlib import Path

import pytest

from lta_policies import benchmark

TINY = {"mode": "iterations", "threads": 1, "envs": 8, "steps": 8, "iterations": 1, "warmup": 0, "seed": 0,
        "policy": "shipped", "profile": False, "precision": "fp32"}


def have_commit(commit: str) -> bool:
    return subprocess.run(["git", "-C", str(benchmark.REPO), "cat-file", "-e", f"{commit}^{{commit}}"],
                          capture_output=True).returncode == 0


@pytest.fixture(scope="module")
def head_tree(tmp_path_factory):
    if not have_commit("HEAD"):
        pytest.skip("not a git checkout")
    return benchmark.extract_tree("HEAD", tmp_path_factory.mktemp("head"))


def test_a_measurement_splits_the_whole_iteration():
    result = benchmark.run_worker(TINY, None)
    split = result["split_s"]
    assert set(split) == set(benchmark.SPLIT)
    assert split["physics"] > 0 and split["update"] > 0 and split["policy"] > 0
    # The parts add up to the iteration: "other" is what the named parts leave, never negative.
    assert split["other"] >= 0 and abs(sum(split.values()) - result["iteration_s"]) < 1e-6
    assert result["samples_per_s"] == pytest.approx(8 * 8 / result["iteration_s"])


def test_the_worker_imports_the_baseline_trees_packages(head_tree):
    result = benchmark.run_worker(TINY, head_tree)
    assert Path(result["lta_policies"]) == head_tree / "lta_policies" / "lta_policies"


def test_a_tree_is_bit_identical_to_itself_and_a_changed_env_is_not(head_tree, tmp_path):
    findings = benchmark.check_identical(head_tree, threads=1, seed=3, robots=4, ticks=40, train_envs=4)
    assert findings[0].startswith("env bit-identical") and findings[1].startswith("training bit-identical")
    # A reward weight changed in the baseline's copy must be caught.
    rewards = head_tree / "lta_policies" / "lta_policies" / "rewards.py"
    original = rewards.read_text()
    changed = original.replace("velocity: float = 15.0", "velocity: float = 14.0")
    assert changed != original, "the velocity weight moved; update this test"
    rewards.write_text(changed)
    try:
        with pytest.raises(SystemExit, match="NOT bit-identical"):
            benchmark.check_identical(head_tree, threads=1, seed=3, robots=4, ticks=40, train_envs=4)
    finally:
        rewards.write_text(original)


@pytest.mark.skipif(not have_commit(benchmark.DEFAULT_BASELINE), reason="the default baseline commit is not in "
                    "this clone's history (a shallow clone?)")
def test_the_default_baseline_runs_the_old_code_path(tmp_path):
    src = benchmark.extract_tree(benchmark.DEFAULT_BASELINE, tmp_path)
    result = benchmark.run_worker(TINY, src)
    assert result["samples_per_s"] > 0


def test_bad_arguments_are_refused(capsys):
    for argv in (["--threads", "0"], ["--threads", "two"], ["--precision", "fp16"], ["--rounds", "0"],
                 ["--no-baseline", "--check-identical"]):
        with pytest.raises(SystemExit):
            benchmark.main(argv)
    with pytest.raises(SystemExit, match="cannot read commit"):
        benchmark.main(["--baseline", "no-such-commit", "--rounds", "1"])
