"""The Figure 3b protocol: its command profile, the per-tick figures and summary, one short run."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from lta_bgs.gaits import AMBLE, AUTO, BOUND, HOP, LIMP, PRONK, RUN, TROT
from lta_core import constants as C
from lta_policies import SHIPPED_LOCOMOTION_POLICY, fig3b
from lta_policies.evaluate import main as evaluate_main
from lta_policies.fig3a import WARMUP_S
from lta_policies.profiles import ReplayCommands


def test_the_gait_steps_through_the_moving_gaits_every_two_seconds_and_wraps():
    mid_slot = 2.0 * np.arange(8) + 0.5
    assert fig3b.command_at(mid_slot)[1].tolist() == [TROT, RUN, BOUND, PRONK, LIMP, AMBLE, HOP, TROT]
    # The env's clock adds dt each tick: the switch still falls on the tick at 2.00 s, not one later.
    t = np.cumsum(np.full(400, C.CONTROL_DT))
    gait = fig3b.command_at(t)[1]
    assert gait[198] == TROT and gait[199] == RUN and gait[399] == BOUND
    assert fig3b.SECONDS >= 14.0   # one whole cycle at least


def test_the_sinusoids_values_and_ranges():
    v, _ = fig3b.command_at(np.array([0.0, 1.0, 1.25, 1.75, 3.75, 5.25]))
    np.testing.assert_allclose(v[:, 0], [0.5, 0.5 + 0.5 * math.sin(2 * math.pi / 7), 0.5 + 0.5 * math.sin(
        2 * math.pi * 1.25 / 7), 1.0, 0.5 + 0.5 * math.sin(2 * math.pi * 3.75 / 7), 0.0], atol=1e-12)
    np.testing.assert_allclose(v[:, 2], [0.0, 0.8 * math.sin(2 * math.pi / 5), 0.8, 0.8 * math.sin(
        2 * math.pi * 1.75 / 5), -0.8, 0.8 * math.sin(2 * math.pi * 5.25 / 5)], atol=1e-12)
    assert not v[:, 1].any()
    v, gait = fig3b.command_at(np.arange(0.0, fig3b.SECONDS, C.CONTROL_DT))
    assert v[:, 0].min() >= 0.0 and v[:, 0].max() <= 1.0 and np.abs(v[:, 2]).max() <= 0.8
    assert v[:, 0].min() < 0.01 and v[:, 0].max() > 0.99 and v[:, 2].min() < -0.79 and v[:, 2].max() > 0.79
    assert set(gait.tolist()) == {TROT, RUN, BOUND, PRONK, LIMP, AMBLE, HOP}   # never stand


def test_replayed_commands_give_each_tick_the_profile():
    commands = fig3b.replay_commands(4.0, robots=2)
    clock = np.zeros(2)
    for _ in range(400):
        clock += C.CONTROL_DT
        v, gait = commands.update(clock)
        want_v, want_gait = fig3b.command_at(clock[:1])
        np.testing.assert_array_equal(v, np.repeat(want_v, 2, axis=0))
        assert gait.tolist() == [want_gait[0]] * 2


def test_replay_commands_take_a_gait_per_sample_and_the_rule_where_it_is_auto():
    times = np.array([0.0, 1.0])
    series = np.array([[[0.5, 0.0, 0.0], [2.0, 0.0, 0.0]]] * 2)
    commands = ReplayCommands(times, series, np.array([[BOUND, AUTO], [HOP, PRONK]]))
    assert commands.gait.tolist() == [BOUND, HOP]
    assert commands.update(np.array([0.5, 0.5]))[1].tolist() == [BOUND, HOP]
    assert commands.update(np.array([1.0, 1.0]))[1].tolist() == [RUN, PRONK]   # the rule at 2 m/s: run
    with pytest.raises(ValueError, match="robots, samples"):
        ReplayCommands(times, series, np.array([[BOUND, AUTO, TROT], [HOP, PRONK, TROT]]))


def test_summary_counts_each_fall_once_and_averages_only_live_ticks():
    t = WARMUP_S + np.array([-0.5, 0.0, 0.5, 1.0, 1.5])     # the first tick is warm-up
    cmd_err = np.array([[9.0, 1, 2, 3, 4],
                        [9.0, 5, 6, 100, 100],               # falls at tick 3: 100s are after it
                        [100.0] * 5])                        # falls in the warm-up: no live tick
    transition = np.array([[0, 1, 0, 0, 1], [0, 0, 1, 1, 0], [1] * 5], dtype=bool)
    fell_at = np.array([5, 3, 0])
    r = fig3b.summarise(t, cmd_err, 10 * cmd_err, transition, fell_at)
    assert r["robots"] == 3 and r["falls"] == 2 and r["fell_at_s"] == [t[3], t[0]]
    assert r["cmd_err"] == pytest.approx(3.5) and r["contact_error_pct"] == pytest.approx(35.0)
    assert r["cmd_err_transition"] == pytest.approx(11 / 3)           # ticks of 1, 4 and 6
    assert r["cmd_err_settled"] == pytest.approx(10 / 3)              # 2, 3 and 5
    assert r["contact_error_pct_transition"] == pytest.approx(110 / 3)
    assert r["transition_share"] == pytest.approx(0.5)
    none_live = fig3b.summarise(t, cmd_err[2:], cmd_err[2:], transition[2:], fell_at[2:])
    assert none_live["falls"] == 1 and math.isnan(none_live["cmd_err"])


def test_spans_live_mean_and_moving_mean():
    t = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    assert fig3b.spans(t, [0, 1, 1, 0, 1]) == [(0.2, 0.3), (0.5, 0.5)]
    assert fig3b.spans(t, [1, 1, 0, 0, 0]) == [(0.1, 0.2)] and fig3b.spans(t, [0] * 5) == []
    series = np.array([[1.0, 2.0, 3.0], [3.0, 4.0, 5.0]])
    mean = fig3b.live_mean(series, np.array([[1, 1, 0], [1, 0, 0]], dtype=bool))
    assert mean[:2].tolist() == [2.0, 2.0] and math.isnan(mean[2])
    smooth = fig3b.moving_mean(np.array([0.0, 3.0, 6.0, np.nan]), 3)
    assert smooth[:3].tolist() == [1.5, 3.0, 4.5] and math.isnan(smooth[3])


def test_evaluate_fig3b_writes_its_table_series_and_plot(tmp_path, monkeypatch):
    monkeypatch.setattr(fig3b, "SECONDS", 2.0)
    monkeypatch.setattr(fig3b, "ROBOTS", 2)
    out = tmp_path / "eval"
    base = ["locomotion", "--policy", str(SHIPPED_LOCOMOTION_POLICY), "--protocol", "fig3b", "--out", str(out),
            "--threads", "1"]
    with pytest.raises(SystemExit):
        evaluate_main([*base, "--terrains", "h9"])
    assert evaluate_main([*base, "--terrains", "flat"]) == 0
    result = json.loads((out / "fig3b_bio.json").read_text())
    assert list(result["terrains"]) == ["flat"] and result["robots"] == 2 and result["seconds"] == 2.0
    flat = result["terrains"]["flat"]
    assert flat["falls"] == 0 and 0.0 < flat["cmd_err"] < 1.0 and 0.0 < flat["contact_error_pct"] < 60.0
    assert "| flat | 0 of 2 |" in (out / "fig3b_bio.md").read_text()
    assert (out / "fig3b_bio.png").stat().st_size > 10_000
    with open(out / "fig3b_bio.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 200 and {r["robot"] for r in rows} == {"0", "1"}
    at = {(r["robot"], r["t"]): r for r in rows}
    assert at[("0", "1.99")]["gait_cmd"] == "trot" and at[("1", "2.00")]["gait_cmd"] == "run"
    assert float(at[("0", "1.75")]["vx_cmd"]) == pytest.approx(1.0, abs=1e-4)
    live = [float(r["cmd_err"]) for r in rows if float(r["t"]) >= WARMUP_S]
    assert np.isfinite(live).all() and np.mean(live) == pytest.approx(flat["cmd_err"], abs=1e-3)
