"""`run sim --policy FILE` runs the file's π_L variant: the variant its records give reaches the
π_L node, every variant runs on the estimator unless `--state-source truth` asks for simulator
truth, and a bad record stops the run in one line before anything starts."""

from __future__ import annotations

import json
import subprocess
import sys

import torch

from lta_bringup import run
from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.policy_file import PolicyVariant


def recorded(path, variant):
    """The shipped π_L (69 inputs) with ``variant`` recorded in the file."""
    torch.save({**torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True), "variant": variant}, path)
    return path


def test_the_policy_s_variant_chooses_the_policy_and_estimator_parameters(tmp_path):
    parser, names = run.build_parser(), list(run.REGISTRY)
    for variant, source, estimator in (("no_se", [], {}), ("no_se", ["--state-source", "truth"], {"source": "truth"}),
                                       ("bio", [], {})):
        policy = recorded(tmp_path / f"{variant}.pt", variant)
        args = parser.parse_args(["sim", "--policy", str(policy), *source])
        assert run.check_input_files(args, names, parser) == PolicyVariant(variant, "recorded in the file")
        args.variant = variant
        assert run.node_parameters("policy", args, None, names)["variant"] == variant
        assert run.node_parameters("estimator", args, None, names) == {"control_rate": 100.0, **estimator}
        # The ground truth drives a truth-source estimator: the bridge sends it with the sensors.
        assert run.node_parameters("bridge", args, None, names)["truth_for_control"] == bool(estimator)
    args = parser.parse_args(["sim"])        # the shipped π_L: the nodes' defaults (bio, the estimator)
    assert run.check_input_files(args, names, parser) is None
    args.variant = None
    assert "variant" not in run.node_parameters("policy", args, None, names)
    assert run.node_parameters("estimator", args, None, names) == {"control_rate": 100.0}


def test_run_says_the_variant_and_hands_it_to_the_nodes(tmp_path, monkeypatch, capsys):
    started = []

    class Started:  # the orchestrator, without starting anything
        def __init__(self, nodes, check=None):
            started[:] = nodes

        def run(self, duration):
            return 0

    def ros_args(policy, *more):
        assert run.main(["sim", "--no-record", "--processes", "per-node", "--policy", str(policy), *more]) == 0
        return {process.name: json.loads(process.command[3])[0]["ros_args"] for process in started}

    monkeypatch.setattr(run, "Orchestrator", Started)
    nodes = ros_args(recorded(tmp_path / "no_se.pt", "no_se"))
    assert "[run] π_L variant no_se (recorded in the file)\n" in capsys.readouterr().out
    assert "variant:=no_se" in nodes["policy"] and not any(a.startswith("source:=") for a in nodes["estimator"])
    nodes = ros_args(tmp_path / "no_se.pt", "--state-source", "truth")
    assert "source:=truth" in nodes["estimator"]
    # No record at all: bio, assumed, with a warning; the estimator estimates.
    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    torch.save({key: value for key, value in blob.items() if key != "variant"}, tmp_path / "plain.pt")
    nodes = ros_args(tmp_path / "plain.pt")
    assert "[run] warning: π_L variant bio (assumed: no record says" in capsys.readouterr().out
    assert "variant:=bio" in nodes["policy"] and not any(a.startswith("source:=") for a in nodes["estimator"])


def test_a_bad_variant_record_fails_in_one_line_before_anything_starts(tmp_path):
    for name, variant, needle in (("fast.pt", "fast", "recorded variant 'fast' is not a π_L variant"),
                                  ("wrong.pt", "no_beta", "records variant 'no_beta' (57 inputs), but")):
        result = subprocess.run([sys.executable, "-m", "lta_bringup.run", "sim", "--no-record",
                                 "--policy", str(recorded(tmp_path / name, variant))],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and result.stdout == ""      # nothing started
        assert result.stderr.count("\n") == 1 and needle in result.stderr, result.stderr
