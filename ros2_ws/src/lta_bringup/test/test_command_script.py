"""Command scripts: parsing, holding values, clear errors."""

from __future__ import annotations

import pytest

from lta_bgs.gaits import BOUND, TROT
from lta_bringup.command_script import DEMO
from lta_policies.commands import load_script, parse_entries, step_at
from lta_msgs.msg import GaitCommand


def test_entries_hold_until_the_next_and_keep_omitted_fields():
    steps = parse_entries([{"t": 0, "vx": 0.5}, {"t": 2, "wz": 0.3, "gait": "bound"}, {"t": 4, "gait": "auto"}], "x")
    assert [(s.vx, s.wz, s.gait) for s in steps] == [(0.5, 0.0, GaitCommand.AUTO), (0.5, 0.3, BOUND),
                                                     (0.5, 0.3, GaitCommand.AUTO)]
    assert step_at(steps, 1.99).t == 0 and step_at(steps, 2.0).t == 2 and step_at(steps, 99).t == 4


@pytest.mark.parametrize("rows, needle", [
    ([{"vx": 1}], "needs a time t"),
    ([{"t": 0, "speed": 1}], "unknown field(s) speed"),
    ([{"t": 0, "gait": "gallop"}], "unknown gait 'gallop'"),
    ([{"t": 2}, {"t": 1}], "comes before the previous one"),
    ([], "no entries"),
])
def test_bad_scripts_are_rejected_naming_the_entry(rows, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        parse_entries(rows, "script.yaml")


def test_csv_and_the_builtin_demo_load(tmp_path):
    csv_file = tmp_path / "s.csv"
    csv_file.write_text("t,vx,vy,wz,gait\n0,0,0,0,auto\n1.5,0.4,,,trot\n")
    steps = load_script(csv_file)
    assert steps[1].vx == 0.4 and steps[1].gait == TROT and steps[1].vy == 0.0
    demo = load_script(DEMO)
    assert demo[-1].t >= 45 and {s.gait for s in demo} >= set(range(1, 8))
