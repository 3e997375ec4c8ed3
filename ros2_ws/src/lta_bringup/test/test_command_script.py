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


@pytest.mark.parametrize("text, needle", [
    ("- {t: 0, vx: .nan}\n", "entry 1: vx must be finite"),
    ("- {t: 0}\n- {t: .inf, wz: 1}\n", "entry 2: t must be finite"),
    ("- t: 0\n  vx: [1\n", "unreadable script (while parsing a flow sequence"),
    ("- {t: 0, vx: [1, 2]}\n", "entry 1: float() argument"),
    ("t: 0\n", "a command script is a list of entries"),
])
def test_a_script_that_cannot_be_played_fails_in_one_line_naming_it(tmp_path, text, needle):
    from lta_policies.commands import load_script

    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as error:
        load_script(path)
    assert needle in str(error.value) and str(path) in str(error.value) and "\n" not in str(error.value)


def test_a_csv_row_longer_than_its_header_fails_in_one_line(tmp_path):
    from lta_policies.commands import load_script

    path = tmp_path / "s.csv"
    path.write_text("t,vx\n0,1,2\n")
    with pytest.raises(ValueError, match="entry 1 has more values than the header"):
        load_script(path)
