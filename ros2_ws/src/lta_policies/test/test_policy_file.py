"""A π_L file that cannot serve fails with one line naming it, whatever is wrong with it."""

from __future__ import annotations

import json

import pytest
import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.observation import observation_dim
from lta_policies.policy_file import DEFAULT_VARIANT, load_policy


def no_beta_policy(path):
    """The shipped π_L cut to the no_beta ablation's 57 inputs: a valid file of another variant."""
    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    keep = observation_dim("no_beta")
    state = dict(blob["state_dict"])
    for key in ("obs_mean", "obs_std"):
        state[key] = state[key][:keep]
    state["mlp.0.weight"] = state["mlp.0.weight"][:, :keep]
    unrecorded = {key: value for key, value in blob.items() if key != "variant"}
    torch.save({**unrecorded, "layer_dims": [keep, *blob["layer_dims"][1:]], "state_dict": state}, path)
    return path


def truncated_policy(path):
    path.write_bytes(SHIPPED_LOCOMOTION_POLICY.read_bytes()[:4096])
    return path


def test_the_shipped_policy_loads():
    assert load_policy(SHIPPED_LOCOMOTION_POLICY, DEFAULT_VARIANT).obs_dim == observation_dim(DEFAULT_VARIANT)


@pytest.mark.parametrize("make, needle", [
    (truncated_policy, "is not a π_L deployment file (RuntimeError"),
    (lambda p: (p.write_bytes(b"not a torch file"), p)[1], "is not a π_L deployment file"),
    (lambda p: (p.write_bytes(b""), p)[1], "is not a π_L deployment file (EOFError"),
    (lambda p: (torch.save({"format": "something else"}, p), p)[1], "is not a π_L deployment file"),
    (no_beta_policy, "takes 57 inputs; variant 'bio' gives 69"),
    (lambda p: p.with_name("missing.pt"), "no policy file"),
])
def test_a_bad_policy_file_fails_in_one_line_naming_it(tmp_path, make, needle):
    path = make(tmp_path / "pi.pt")
    with pytest.raises(ValueError) as error:
        load_policy(path, DEFAULT_VARIANT)
    assert needle in str(error.value) and str(path) in str(error.value)
    assert "\n" not in str(error.value)


def test_an_unknown_variant_is_refused():
    with pytest.raises(ValueError, match="unknown variant 'fast'"):
        load_policy(SHIPPED_LOCOMOTION_POLICY, "fast")


def test_a_pi_G_trained_with_another_pi_L_is_named_and_one_without_a_record_is_not(tmp_path):
    import shutil

    from lta_policies.policy_file import file_sha256, partner_mismatch

    gait, loco = tmp_path / "pi_G_uni.pt", tmp_path / "pi_L.pt"
    gait.write_bytes(b"weights are not read here")
    shutil.copy(SHIPPED_LOCOMOTION_POLICY, loco)
    assert partner_mismatch(gait, loco) is None                      # no record beside π_G
    record = gait.with_suffix(".json")
    record.write_text(json.dumps({"locomotion_policy": {"file": "pi_L.pt", "sha256": file_sha256(loco)}}))
    assert partner_mismatch(gait, loco) is None                      # trained with this very π_L
    record.write_text(json.dumps({"locomotion_policy": {"file": "pi_L_old.pt", "sha256": "ab" * 32}}))
    problem = partner_mismatch(gait, loco)
    assert "pi_L_old.pt, sha256 abababababab" in problem and "than pi_L.pt" in problem and "\n" not in problem
    record.write_text("{damaged")                                    # load_gait_policy_file says so
    assert partner_mismatch(gait, loco) is None


# --- the variant of a π_L file ----------------------------------------------------------------------
def exported(path, variant=None):
    """The shipped π_L written again by ``export_actor`` (from a checkpoint of its weights), with ``variant``."""
    from lta_policies.ppo_config import export_actor

    state = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)["state_dict"]
    checkpoint = {"actor_state_dict": {"obs_normalizer._mean": state["obs_mean"], "obs_normalizer._std": state["obs_std"],
                                       **{k: v for k, v in state.items() if k.startswith("mlp.")}}}
    export_actor(checkpoint, path, variant=variant)
    return path


def test_export_records_the_variant_and_the_file_still_loads(tmp_path):
    from lta_policies.ppo_config import load_actor

    obs = torch.randn(5, observation_dim("bio"))
    expected = load_actor(SHIPPED_LOCOMOTION_POLICY)(obs)
    for variant in ("no_se", None):
        path = exported(tmp_path / f"{variant}.pt", variant)
        torch.testing.assert_close(load_actor(path)(obs), expected)
        assert torch.load(path, weights_only=True).get("variant") == variant
    assert "variant" not in torch.load(tmp_path / "None.pt", weights_only=True)   # as files were before


def test_a_file_records_its_stance_feet_and_a_checkpoint_has_its_runs(tmp_path):
    from lta_policies.evaluate import actor_from_file
    from lta_policies.policy_file import checkpoint_stance_feet
    from lta_policies.ppo_config import export_actor, load_actor

    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    assert load_actor(SHIPPED_LOCOMOTION_POLICY).stance_feet == blob["stance_feet"] == "ground"
    torch.save({key: value for key, value in blob.items() if key != "stance_feet"}, tmp_path / "before.pt")
    assert load_actor(tmp_path / "before.pt").stance_feet == "base"   # a file from before the option
    state = blob["state_dict"]
    checkpoint = {"actor_state_dict": {"obs_normalizer._mean": state["obs_mean"], "obs_normalizer._std": state["obs_std"],
                                       **{k: v for k, v in state.items() if k.startswith("mlp.")}}}
    export_actor(checkpoint, tmp_path / "ground.pt", stance_feet="ground")
    assert load_actor(tmp_path / "ground.pt").stance_feet == "ground"
    with pytest.raises(ValueError, match="stance_feet must be one of base, ground"):
        export_actor(checkpoint, None, stance_feet="world")
    run = tmp_path / "run"
    run.mkdir()
    torch.save(checkpoint, run / "model_5.pt")
    assert checkpoint_stance_feet(run / "model_5.pt") == "base"          # no config.json
    (run / "config.json").write_text(json.dumps({"env": {"variant": "bio"}}))
    assert checkpoint_stance_feet(run / "model_5.pt") == "base"          # a run from before the option
    (run / "config.json").write_text(json.dumps({"env": {"variant": "bio", "stance_feet": "ground"}}))
    assert actor_from_file(run / "model_5.pt").stance_feet == "ground"
    (run / "config.json").write_text("{broken")
    with pytest.raises(ValueError, match="is not a training record"):
        checkpoint_stance_feet(run / "model_5.pt")


def test_the_shipped_policy_is_bio_by_its_record():
    from lta_policies.policy_file import PolicyVariant, policy_variant

    assert policy_variant(SHIPPED_LOCOMOTION_POLICY) == PolicyVariant("bio", "recorded in the file")


def test_the_variant_comes_from_the_file_then_its_record_then_its_run_then_its_inputs(tmp_path):
    import json

    from lta_policies.policy_file import PolicyVariant, policy_variant

    run = tmp_path / "run"
    run.mkdir()
    path, record, config = run / "actor.pt", run / "actor.json", run / "config.json"
    config.write_text(json.dumps({"env": {"variant": "bio", "num_envs": 256}}))
    record.write_text(json.dumps({"variant": "no_se", "evaluation": {"variant": "bio"}}))
    exported(path, "bio")
    assert policy_variant(path) == PolicyVariant("bio", "recorded in the file")
    exported(path)
    assert policy_variant(path) == PolicyVariant("no_se", "recorded in actor.json")
    record.write_text(json.dumps({"evaluation": {"variant": "no_se"}}))           # a record from before
    assert policy_variant(path) == PolicyVariant("no_se", "recorded in actor.json")
    record.write_text(json.dumps({"run": "without a variant"}))
    config.write_text(json.dumps({"env": {"variant": "no_se"}}))
    assert policy_variant(path) == PolicyVariant("no_se", "recorded in its run's config.json")
    record.unlink()
    config.unlink()
    assert policy_variant(path) == PolicyVariant("bio", "assumed: no record says, and no_se takes 69 inputs too",
                                                 assumed=True)
    assert policy_variant(no_beta_policy(path)) == PolicyVariant("no_beta", "no record; 57 inputs are no_beta's alone")


@pytest.mark.parametrize("make, needle", [
    (lambda p: exported(p, "fast"), "pi.pt: recorded variant 'fast' is not a π_L variant; valid: bio, no_beta, no_se"),
    (lambda p: exported(p, "no_beta"), "pi.pt records variant 'no_beta' (57 inputs), but"),
    (lambda p: (p.with_suffix(".json").write_text('{"variant": "uni", "policy": "gait"}'), exported(p))[1],
     "pi.json: recorded variant 'uni' is not a π_L variant"),
    (lambda p: (p.with_suffix(".json").write_text('{"variant": "no_beta"}'), exported(p))[1],
     "pi.json records variant 'no_beta' (57 inputs), but"),
    (lambda p: (p.with_suffix(".json").write_text("{broken"), exported(p))[1], "pi.json is not a training record (JSONDecodeError"),
    (lambda p: (p.with_suffix(".json").write_text("[]"), exported(p))[1], "pi.json is not a training record (a JSON list"),
    (lambda p: (p.with_name("config.json").write_text('{"env": {"variant": "no_beta"}}'), exported(p))[1],
     "config.json records variant 'no_beta' (57 inputs), but"),
    (truncated_policy, "is not a π_L deployment file (RuntimeError"),
    (lambda p: (torch.save({"format": "something else"}, p), p)[1], "is not a π_L deployment file (ValueError"),
    (lambda p: p.with_name("missing.pt"), "no policy file"),
])
def test_a_wrong_or_unreadable_variant_record_fails_in_one_line(tmp_path, make, needle):
    from lta_policies.policy_file import policy_variant

    path = make(tmp_path / "pi.pt")
    with pytest.raises(ValueError) as error:
        policy_variant(path)
    assert needle in str(error.value) and "\n" not in str(error.value), str(error.value)


def test_evaluate_takes_the_variant_from_the_file_and_refuses_one_that_does_not_fit(tmp_path, capsys):
    from lta_policies.evaluate import main as evaluate_main, load_for_evaluation

    no_beta = no_beta_policy(tmp_path / "no_beta.pt")
    assert load_for_evaluation(SHIPPED_LOCOMOTION_POLICY, None)[1] == "bio"
    assert load_for_evaluation(no_beta, None)[1] == "no_beta"
    assert load_for_evaluation(no_beta, "no_beta")[1] == "no_beta"
    with pytest.raises(ValueError, match="takes 57 inputs; variant 'bio' gives 69"):
        load_for_evaluation(no_beta, "bio")
    with pytest.raises(SystemExit):   # refused before any simulation
        evaluate_main(["locomotion", "--policy", str(no_beta), "--variant", "no_se", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert "variant 'no_se' gives 69" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
