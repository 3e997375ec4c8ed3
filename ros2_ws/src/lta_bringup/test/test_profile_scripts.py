"""The shipped command profiles (lta_bringup/data/profiles): they parse, and ask only for what the
scheduler accepts, so a fall in them is the policy's and not a clamped command's."""

from pathlib import Path

import numpy as np
import pytest

from lta_bgs.scheduler import BGSParams
from lta_policies.commands import load_script

PROFILES = sorted((Path(__file__).resolve().parents[1] / "lta_bringup" / "data" / "profiles").glob("*.yaml"))


def test_the_four_profiles_are_shipped():
    assert [p.stem for p in PROFILES] == ["lateral", "ramp", "sinusoid", "spins"]


@pytest.mark.parametrize("path", PROFILES, ids=lambda p: p.stem)
def test_a_profile_parses_within_the_command_limits_and_ends_standing(path):
    steps = load_script(path)
    commands = np.array([[s.vx, s.vy, s.wz] for s in steps])
    assert np.all(np.abs(commands) <= np.array(BGSParams().max_command) + 1e-9)
    assert np.all(np.diff([s.t for s in steps]) > 0)
    assert np.all(commands[-1] == 0.0) and steps[-1].t - steps[-2].t >= 3.0   # time to come to rest
