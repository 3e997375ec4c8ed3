"""Replayed command profiles: the replay source, the Figure 4 command, turns, stops, Figure 3c's output."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from lta_bgs.gaits import AUTO, RUN, STAND, TROT
from lta_policies import SHIPPED_LOCOMOTION_POLICY, profiles
from lta_policies.commands import Step, load_script
from lta_policies.evaluate import main as evaluate_main
from lta_policies.ppo_config import load_actor


def test_replay_holds_each_sample_until_the_next_and_applies_the_rule_or_the_held_gait():
    times = np.array([0.0, 1.0, 2.0])
    series = np.array([[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [2.0, 0.0, 0.3]]] * 2)
    commands = profiles.ReplayCommands(times, series, np.array([AUTO, TROT]))
    v, gait = commands.update(np.array([0.99, 0.99]))
    assert v[:, 0].tolist() == [0.0, 0.0] and gait.tolist() == [STAND, TROT]
    v, gait = commands.update(np.array([1.0, 1.5]))            # a sample holds from its own time on
    assert v[:, 0].tolist() == [0.5, 0.5] and gait.tolist() == [TROT, TROT]
    v, gait = commands.update(np.array([30.0, 2.0]))           # past the end: the last sample
    assert v[:, 0].tolist() == [2.0, 2.0] and gait.tolist() == [RUN, TROT]
    with pytest.raises(ValueError, match="robots, samples, 3"):
        profiles.ReplayCommands(times, series[:1], np.array([AUTO, TROT]))


def test_the_shipped_figure_4_command_is_the_authors():
    script = load_script(profiles.FIG4_COMMAND)
    vx = np.array([s.vx for s in script])
    assert len(script) == 2502 and script[-1].t == pytest.approx(25.01)
    assert vx.max() == pytest.approx(2.5, abs=0.01) and max(abs(s.wz) for s in script) < 1.0
    authors = profiles.PAPER_DATA / profiles.FIG4_FILES["pi_G, flat"]
    if authors.is_file():   # the authors' files sit beside the repository, not in it
        d = profiles.read_columns(authors)
        np.testing.assert_allclose(vx[1:], d["vel_cmd_x"], atol=1e-6)


def test_error_split_of_hand_worked_ticks():
    v_cmd = np.array([[2.5, 0.0, 0.0], [1.0, 0.0, 0.5]])
    v = np.array([[2.0, 0.1, 0.0], [1.0, -0.2, 0.4]])
    split = profiles.error_split(v, v_cmd)
    np.testing.assert_allclose(split["cmd_err_xyz"], [0.25, 0.15, 0.05])
    assert split["cmd_err_fast"] == pytest.approx(0.6) and split["cmd_err_slow"] == pytest.approx(0.3)
    assert split["fast_speed"] == pytest.approx(np.hypot(2.0, 0.1)) and split["fast_command"] == 2.5
    slow_only = profiles.error_split(v[1:], v_cmd[1:])
    assert np.isnan(slow_only["cmd_err_fast"]) and np.isnan(slow_only["fast_speed"])


def test_the_authors_figure_4_error_split_adds_up_to_their_cmd_err():
    if not (profiles.PAPER_DATA / profiles.FIG4_FILES["pi_G, flat"]).is_file():
        pytest.skip("the authors' files are not beside the repository")
    for label, r in profiles.authors_fig4(profiles.PAPER_DATA).items():
        assert sum(r["cmd_err_xyz"]) == pytest.approx(r["cmd_err"], abs=1e-3), label
    pi_g = profiles.authors_fig4(profiles.PAPER_DATA)["pi_G, flat"]
    assert pi_g["fast_command"] == pytest.approx(2.37, abs=0.01) and pi_g["fast_speed"] == pytest.approx(2.06, abs=0.01)


def test_fig4_replay_figures_and_table(tmp_path):
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    result = profiles.fig4(actor, "bio", seed=0, threads=1, terrains=("flat",), paper_data=tmp_path, seconds=2.0)
    runs = result["ours"]["flat"]
    assert list(runs)[0] == "froude rule" and len(runs) == 8
    rule = runs["froude rule"]
    assert rule["falls"] == 0 and rule["fell_at_s"] is None
    assert 0 < rule["cot"] < 10 and 0 < rule["torque_saturation"] < 1 and 0 <= rule["contact_error_pct"] <= 100
    assert 0 < rule["cmd_err"] < 1.0 and sum(rule["cmd_err_xyz"]) == pytest.approx(rule["cmd_err"])
    text = profiles.format_fig4(result)
    assert "| flat: froude rule |" in text and "authors' files" not in text   # none in tmp_path


def test_stops_from_speed_end_standing_on_flat_ground():
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    result = profiles.stops(actor, "bio", seed=0, threads=1, terrains=("flat",))["flat"]
    for speed, r in result.items():
        assert r["falls"] == 0 and r["stood"], (speed, r)
        assert r["speed_reached"] > 0.8 * float(speed) and r["still_after_s"] < 2.0
    assert "| flat | 1.5 |" in profiles.format_profiles({}, {"flat": result})


def test_turns_measure_the_slip_of_each_turn_as_the_replay_recorded_it(monkeypatch):
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    recorded = []
    replay = profiles.replay
    monkeypatch.setattr(profiles, "replay", lambda *a, **k: recorded.append(replay(*a, **k)) or recorded[-1])
    result = profiles.turns(actor, "bio", seed=0, threads=1, terrains=("flat",))["flat"]
    rec = recorded[0]
    assert rec.v_cmd[:, -1].tolist() == [[vx, 0.0, wz] for _, vx, wz in profiles.TURNS]
    settled = rec.t >= profiles.TURN_SETTLE_S
    for i, (case, r) in enumerate(result.items()):
        assert r["falls"] == 0, case
        assert r["slip"] == pytest.approx(np.abs(rec.v_actual[i, settled, 1]).mean())
        assert r["yaw_error"] == pytest.approx(np.abs(rec.v_actual[i, settled, 2] - rec.v_cmd[i, settled, 2]).mean())
        assert r["yaw_error"] < 0.3 and r["x_error"] < 0.3, (case, r)
    assert list(result) == ["trot 1.0 m/s, +0.8 rad/s", "trot 1.0 m/s, -0.8 rad/s", "run 1.8 m/s, +0.8 rad/s",
                            "run 1.8 m/s, -0.8 rad/s"]
    assert "| flat | run 1.8 m/s, -0.8 rad/s |" in profiles.format_profiles({}, {}, {"flat": result})


def test_fig3c_writes_its_plot_and_figures(tmp_path, capsys):
    out = tmp_path / "eval"
    assert evaluate_main(["locomotion", "--policy", str(SHIPPED_LOCOMOTION_POLICY), "--protocol", "fig3c",
                          "--out", str(out), "--paper-data", str(tmp_path / "none"), "--threads", "1"]) == 0
    result = json.loads((out / "fig3c_bio.json").read_text())
    assert (out / "fig3c_bio.png").stat().st_size > 10_000
    assert result["distance_m"] > 0.3 and 0.2 < result["base_height_mean"] < 0.4 and "authors" not in result
    assert "fig3c_bio.md" in capsys.readouterr().out


def test_a_policy_is_replayed_with_the_stance_feet_it_was_trained_with():
    actor = load_actor(SHIPPED_LOCOMOTION_POLICY)
    commands = lambda: profiles.ReplayCommands(np.zeros(1), np.full((1, 1, 3), 0.5), np.full(1, TROT))  # noqa: E731
    for stance_feet in ("base", "ground"):
        actor.stance_feet = stance_feet
        seen = []
        profiles.replay(actor, "bio", "flat", commands(), 0.02, seed=0, threads=1,
                        before_step=lambda env: seen.append(env.scheduler.params.stance_feet))
        assert seen and set(seen) == {stance_feet}


def test_scripts_share_one_time_base_and_each_holds_its_last_entry():
    a = [Step(0.0, 0.0, 0.0, 0.0, AUTO), Step(1.0, 0.5, 0.0, 0.0, AUTO), Step(3.0, 0.0, 0.0, 0.0, AUTO)]
    b = [Step(0.0, 0.0, 0.2, 0.0, TROT), Step(2.0, 0.0, 0.0, 0.4, STAND)]
    times, series, modes, ends = profiles.script_series([a, b])
    assert times.tolist() == [0.0, 1.0, 2.0, 3.0] and ends.tolist() == [3.0, 2.0]
    assert series[0, :, 0].tolist() == [0.0, 0.5, 0.5, 0.0]
    assert series[1, :, 1].tolist() == [0.2, 0.2, 0.0, 0.0] and series[1, :, 2].tolist() == [0.0, 0.0, 0.4, 0.4]
    assert modes[0].tolist() == [AUTO] * 4 and modes[1].tolist() == [TROT, TROT, STAND, STAND]


class Flailing(torch.nn.Module):
    """Every joint driven far past its range: the robot goes down within a second or so."""

    stance_feet = "base"

    def forward(self, obs):
        return torch.full((len(obs), 12), 4.0)


def test_scripts_count_a_fall_only_before_the_scripts_end(tmp_path):
    short, long = tmp_path / "short.yaml", tmp_path / "long.yaml"
    short.write_text("- {t: 0.0, vx: 0.0, gait: auto}\n- {t: 0.05}\n")
    long.write_text("- {t: 0.0, vx: 0.5, gait: trot}\n- {t: 3.0}\n")
    result = profiles.scripts(Flailing(), "bio", [short, long], seeds=(0, 1), threads=1, terrains=("flat",))
    runs = result["terrains"]["flat"]
    assert result["seconds"] == 3.0 and result["seeds"] == [0, 1]
    assert runs["short"]["falls"] == 0 and runs["short"]["runs"] == 2 and np.isfinite(runs["short"]["cmd_err"])
    assert runs["long"]["falls"] == 2 and len(runs["long"]["fell_at_s"]) == 2 and np.isnan(runs["long"]["cmd_err"])
    text = profiles.format_scripts(result)
    assert "| long | 2 of 2 (at " in text and "all fell" in text and "| short | 0 of 2, " in text


def test_the_scripts_protocol_replays_the_stacks_scripts_and_refuses_a_bad_one(tmp_path, capsys):
    names = [path.stem for path in profiles.bringup_scripts()]
    assert names == ["demo", "lateral", "ramp", "sinusoid", "spins"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("- {t: 0.0, vx: fast}\n")
    with pytest.raises(SystemExit):
        evaluate_main(["locomotion", "--policy", str(SHIPPED_LOCOMOTION_POLICY), "--protocol", "scripts",
                       "--script", str(bad)])
    assert "bad.yaml: entry 1" in capsys.readouterr().err
    walk = tmp_path / "walk.yaml"
    walk.write_text("- {t: 0.0, vx: 0.4, gait: auto}\n- {t: 1.0}\n")
    assert evaluate_main(["locomotion", "--policy", str(SHIPPED_LOCOMOTION_POLICY), "--protocol", "scripts",
                          "--script", str(walk), "--runs", "1", "--terrains", "flat", "--threads", "1",
                          "--out", str(tmp_path / "out")]) == 0
    record = json.loads((tmp_path / "out" / "scripts_bio.json").read_text())
    assert record["terrains"]["flat"]["walk"]["falls"] == 0 and record["seeds"] == [123]
