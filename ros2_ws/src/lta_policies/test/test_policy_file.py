"""A π_L file that cannot serve fails with one line naming it, whatever is wrong with it."""

from __future__ import annotations

import pytest
import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.observation import observation_dim
from lta_policies.policy_file import DEFAULT_VARIANT, load_policy


def no_beta_policy(path):
    """The shipped π_L cut to the no_beta ablation's 53 inputs: a valid file of another variant."""
    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    keep = observation_dim("no_beta")
    state = dict(blob["state_dict"])
    for key in ("obs_mean", "obs_std"):
        state[key] = state[key][:keep]
    state["mlp.0.weight"] = state["mlp.0.weight"][:, :keep]
    torch.save({**blob, "layer_dims": [keep, *blob["layer_dims"][1:]], "state_dict": state}, path)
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
    (no_beta_policy, "takes 53 inputs; variant 'bio' gives 69"),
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
    import json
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
