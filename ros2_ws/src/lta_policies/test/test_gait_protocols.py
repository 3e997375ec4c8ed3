"""π_G's Figure 4 and Figure 5 protocols: their commands, the figures' rules, tiny end-to-end runs
with hand-made π_G files, and bad input."""

import csv
import json

import numpy as np
import pytest
import torch

from lta_bgs.gaits import NUM_GAITS, RUN, STAND, TROT
from lta_policies import SHIPPED_LOCOMOTION_POLICY, evaluate_gait, gait_protocols as gp, profiles
from lta_policies.commands import still_rows
from lta_policies.evaluate import main as evaluate_main
from lta_policies.gait_observation import GAIT_OBS_DIM, load_gait_policy
from lta_policies.testing import write_linear_gait_policy

torch.set_num_threads(1)
V_X = 60   # o_G column of v_cmd's x (lta_policies.gait_observation)
RUN_ABOVE = 1.2


def speed_rule_pi_g(path):
    """Stand below v_x = 0.05 m/s, trot up to RUN_ABOVE, run above (other gaits never)."""
    weight, bias = np.zeros((NUM_GAITS, GAIT_OBS_DIM)), np.full(NUM_GAITS, -100.0)
    bias[TROT] = 0.0
    weight[STAND, V_X], bias[STAND] = -20.0, 1.0
    weight[RUN, V_X], bias[RUN] = 10.0, -10.0 * RUN_ABOVE
    return write_linear_gait_policy(path, weight, bias)


def speed_rule(v_x: np.ndarray) -> np.ndarray:
    return np.where(1 - 20 * v_x > 0, STAND, np.where(v_x > RUN_ABOVE, RUN, TROT))


def always_run_pi_g(path):
    bias = np.full(NUM_GAITS, -1.0)
    bias[RUN] = 1.0
    return write_linear_gait_policy(path, np.zeros((NUM_GAITS, GAIT_OBS_DIM)), bias)


# --- the figures' rules ---------------------------------------------------------------------------
def test_the_transition_phase_rule_on_hand_made_usage_tables():
    usage = np.zeros((6, NUM_GAITS))
    usage[0, STAND] = 100                        # one gait: no transition
    usage[1, [TROT, RUN]] = [60, 40]             # no gait above 75 %: transition
    usage[2, [TROT, RUN]] = [75, 25]             # 75 % is not above 75 %
    usage[3, [TROT, RUN]] = [76, 24]
    usage[4] = np.nan                            # no ticks at that speed: not measured
    usage[5, [RUN, 3, 4]] = [50, 30, 20]
    mask = gp.transition_speeds(usage)
    assert mask.tolist() == [False, True, True, False, False, True]
    speeds = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert gp.transition_phases(speeds, mask) == [(0.1, 0.2), (0.5, 0.5)]
    assert gp.transition_phases(speeds, np.ones(6, bool)) == [(0.0, 0.5)]
    assert gp.transition_phases(speeds, np.zeros(6, bool)) == []


def test_correlation_over_the_speeds_on_a_hand_made_case():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    names, r = gp.correlation_matrix({"a": x, "b": 2 * x, "c": 5 - x, "d": np.array([1.0, np.nan, 2.0, 5.0]),
                                      "flat": np.ones(4)})
    assert names == ["a", "b", "c", "d", "flat"]
    assert r[0, 1] == pytest.approx(1.0) and r[0, 2] == pytest.approx(-1.0)
    # a and d over the rows both have, (1, 1), (3, 2), (4, 5): 51 / sqrt(42 * 78)
    assert r[0, 3] == pytest.approx(51 / np.sqrt(42 * 78)) == pytest.approx(r[3, 0])
    assert np.isnan(r[4]).all() and np.isnan(r[:, 4]).all()   # a constant column correlates with nothing


def test_radar_normalises_each_metric_to_the_best_performer():
    values = {"a": {"cot": 2.0, "torque_saturation": 0.1, "external_work_abs": -1.0, "contact_error_pct": 10.0},
              "b": {"cot": 4.0, "torque_saturation": 0.05, "external_work_abs": 0.5, "contact_error_pct": 0.0},
              "c": {"cot": float("nan"), "torque_saturation": 0.2, "external_work_abs": 2.0, "contact_error_pct": 5.0}}
    s = gp.radar_scores(values)
    assert s["a"] == {"cot": 1.0, "torque_saturation": 0.5, "external_work_abs": 0.5, "contact_error_pct": 0.0}
    assert s["b"] == {"cot": 0.5, "torque_saturation": 1.0, "external_work_abs": 1.0, "contact_error_pct": 1.0}
    assert np.isnan(s["c"]["cot"]) and s["c"]["torque_saturation"] == 0.25 and s["c"]["external_work_abs"] == 0.25


def test_cot_optimal_speed_is_where_run_falls_below_trot():
    speeds = np.array([0.5, 1.0, 1.5, 2.0])
    trot, run = np.array([1.0, 0.8, 0.9, 1.0]), np.array([1.2, 1.0, 0.8, 0.7])
    assert gp.cot_optimal_speed(speeds, trot, run) == pytest.approx(1.0 + 0.5 * 0.2 / 0.3)
    assert gp.cot_optimal_speed(speeds, trot, trot + 0.1) is None


def test_trot_is_left_where_a_faster_gait_takes_over_not_where_pi_g_still_stands():
    speeds = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    #                stand  stand trot  trot  run  (no ticks)
    trot = np.array([0.0, 10.0, 90.0, 60.0, 20.0, np.nan])
    assert gp.leaves_trot_at(speeds, trot) == 0.4
    assert gp.leaves_trot_at(speeds, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])) is None      # never trots
    assert gp.leaves_trot_at(speeds, np.array([100.0, 100, 100, 100, 100, 100])) is None  # never leaves it


def test_mean_by_speed_bins_the_defined_ticks_by_commanded_speed():
    cot = np.array([np.nan, 4.0, 2.0, 0.8, 0.6, 0.4])
    speed = np.array([0.0, 0.1, 0.2, 0.5, 0.9, 1.5])
    assert profiles.mean_by_speed(cot, speed) == pytest.approx([3.0, 0.7, 0.4])
    assert np.isnan(profiles.mean_by_speed(cot[:3], speed[:3])[2])


def test_stride_cv_counts_touchdowns_after_a_swing():
    regular = np.zeros((100, 2), bool)
    for start in (0, 20, 40, 60, 80):
        regular[start:start + 10, 0] = True
        regular[start + 5:start + 15, 1] = True
    regular[25, 0] = False                       # a one-tick scuff inside a stance: no new stride
    assert gp.stride_cv(regular, 0.01) == 0.0
    uneven = np.zeros((100, 1), bool)
    for start in (2, 25, 55, 75):                # 2 ticks in the air before the first: not a swing
        uneven[start:start + 8, 0] = True
    assert gp.stride_cv(uneven, 0.01) == pytest.approx(np.std([30, 20]) / 25)
    assert np.isnan(gp.stride_cv(np.ones((50, 4), bool), 0.01))   # standing: no strides


# --- the commands -----------------------------------------------------------------------------------
def test_the_fig4_protocol_gives_pi_G_the_authors_command_and_its_rate():
    times, series = profiles.fig4_command()
    commands = gp.ChosenReplayCommands(times, series[None], np.array([gp.LEARNED]))
    assert times[-1] == pytest.approx(25.01) and series[:, 0].max() == pytest.approx(2.5, abs=0.01)
    assert np.abs(series[:, 2]).max() < 1.0
    v, gait = commands.update(np.array([0.02]))
    np.testing.assert_allclose(v[0], series[2])
    assert gait.tolist() == [STAND]                       # until π_G chooses
    np.testing.assert_allclose(commands.v_dot[0], (series[2] - series[1]) / 0.01)
    authors = profiles.PAPER_DATA / profiles.FIG4_FILES["pi_G, flat"]
    if not authors.is_file():
        pytest.skip(f"the authors' files are not beside the repository ({authors})")
    d = profiles.read_columns(authors)      # their rows are our samples 1..2501 (t = 0.01 ... 25.01)
    np.testing.assert_allclose(times[1:], d["time"], atol=1e-9)
    for k, axis in enumerate(("x", "y", "yaw")):
        np.testing.assert_allclose(series[1:, k], d[f"vel_cmd_{axis}"], atol=1e-6)
        np.testing.assert_allclose(commands.rates[0, 1:, k], d[f"acc_cmd_{axis}"], atol=1e-3)


def test_the_fig5_sweep_ramps_each_robot_to_its_speed():
    times, series = gp.sweep_command(np.array([0.0, 1.0, 2.5]), seconds=2.0, dt=0.01)
    assert times.shape == (201,) and series.shape == (3, 201, 3)
    np.testing.assert_allclose(series[:, 50, 0], [0.0, 0.5, 1.25])      # halfway up the 1 s ramp
    np.testing.assert_allclose(series[:, 100:, 0], np.array([[0.0], [1.0], [2.5]]) * np.ones(101))
    assert not series[..., 1:].any()
    rates = gp.ChosenReplayCommands(times, series, np.full(3, gp.LEARNED)).rates
    np.testing.assert_allclose(rates[:, 1:100, 0], np.array([[0.0], [1.0], [2.5]]) * np.ones(99), atol=1e-9)
    assert not rates[:, 101:].any()


def test_the_authors_figure_4_files_with_their_gait_usage():
    if not (profiles.PAPER_DATA / "data_fig4_gs_unified_flat.csv").is_file():
        pytest.skip("the authors' files are not beside the repository")
    authors = gp.authors_fig4(profiles.PAPER_DATA)
    pi_g = authors["flat: π_G uni (authors)"]
    assert pi_g["cot"] == pytest.approx(138.354, abs=1e-3) and pi_g["contact_error_pct"] == pytest.approx(6.969, abs=1e-3)
    # gait_id over the 2501 rows but the first ("42": the policy chooses): 1320 trot, 786 run, 330 stand, 64 pronk
    usage = dict(zip(("stand", "trot", "run", "pronk"), np.array(pi_g["usage_pct"])[[STAND, TROT, RUN, 4]]))
    assert usage == pytest.approx({"stand": 33000 / 2500, "trot": 132000 / 2500, "run": 78600 / 2500,
                                   "pronk": 6400 / 2500})
    assert authors["flat: trot held (authors)"]["usage_pct"][TROT] == 100.0
    assert authors["h2: π_G uni (authors)"]["terrain"] == "h2"


# --- end to end -------------------------------------------------------------------------------------
@pytest.fixture
def no_shipped_pi_g(tmp_path, monkeypatch):
    """No π_G shipped, whatever lta_policies/data holds today."""
    monkeypatch.setattr(evaluate_gait, "DATA_DIR", tmp_path / "data")


def test_fig4_end_to_end_with_a_speed_rule_pi_G(tmp_path, no_shipped_pi_g, capsys):
    rule = speed_rule_pi_g(tmp_path / "rule.pt")
    out = tmp_path / "eval"
    assert evaluate_main(["gait", "--policy", f"speedrule={rule}", "--protocol", "fig4", "--seconds", "1.0",
                          "--seeds", "0,1", "--terrains", "flat", "--threads", "1", "--out", str(out),
                          "--paper-data", str(tmp_path / "none")]) == 0
    printed = capsys.readouterr().out
    assert "[fig4] flat, seed 1 (2/2): 9 robots, 1 s" in printed and "| π_G speedrule |" in printed
    result = json.loads((out / "fig4_gait.json").read_text())
    runs = result["ours"]["flat"]
    assert list(runs) == ["π_G speedrule", "froude rule", "trot held", "run held", "bound held", "pronk held",
                          "limp held", "amble held", "hop held"]
    # π_G chooses before each tick from the command the last tick left: tick k gets rule(sample k - 1).
    times, series = profiles.fig4_command()
    chosen = speed_rule(series[:100, 0])
    r = runs["π_G speedrule"]
    assert r["runs"] == 2 and r["falls"] == 0
    np.testing.assert_allclose(r["usage_pct"], 100 * np.bincount(chosen, minlength=NUM_GAITS) / 100)
    still = still_rows(series[1:101])
    assert r["stand_at_zero_pct"] == pytest.approx(100 * (chosen[still] == STAND).mean())
    assert runs["trot held"]["usage_pct"][TROT] == 100.0
    assert 0 < r["torque_saturation"] < 1 and 0 <= r["contact_error_pct"] <= 100 and r["cmd_err"] < 1.0
    with open(out / "fig4_gait.csv") as f:
        rows = list(csv.DictReader(f))
    assert [row["run"] for row in rows][:2] == ["π_G speedrule", "froude rule"] and rows[0]["falls"] == "0"
    assert (out / "fig4_gait_radar.png").stat().st_size > 10_000
    assert (out / "fig4_gait_timeline.png").stat().st_size > 10_000
    assert "| π_G speedrule |" in (out / "fig4_gait.md").read_text()
    assert "CoT at \\|v_cmd\\| ≥ 1 m/s" in printed
    # The first second of the command ramps to about 0.6 m/s: the slow bin costs most per metre,
    # the bin from 1 m/s has no tick.
    slow, middle, fast = r["cot_by_speed"]
    assert slow > middle > 0 and fast is None
    # P, CoT's numerator, counts every tick, the standing start included.
    assert 0 < r["power"] < 1000 and float(rows[0]["power"]) == pytest.approx(r["power"])
    p_slow, p_middle, p_fast = r["power_by_speed"]
    assert 0 < p_slow < 1000 and 0 < p_middle < 1000 and p_fast is None
    assert "P [W] at \\|v_cmd\\| ≥ 1 m/s" in printed


def test_fig5_end_to_end_each_variant_on_its_own_robots(tmp_path, no_shipped_pi_g, capsys):
    rule, run = speed_rule_pi_g(tmp_path / "rule.pt"), always_run_pi_g(tmp_path / "run.pt")
    out = tmp_path / "eval"
    assert evaluate_main(["gait", "--protocol", "fig5", "--policy", f"uni={rule}", "--policy", f"cot={run}",
                          "--terrains", "h0", "--speeds", "3", "--top-speed", "1.6", "--settle-s", "1.0",
                          "--measure-s", "0.5", "--threads", "1", "--out", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr().out
    assert "note: π_G tau: no --policy tau=PATH and none shipped" in printed
    assert "Correlation over the speeds, h0, π_G uni (Fig. 5b)" in printed
    result = json.loads((out / "fig5_gait.json").read_text())
    assert result["speeds"] == [0.0, 0.8, 1.6]
    t = result["terrains"]["h0"]
    assert list(t["runs"]) == ["π_G uni", "π_G cot", "trot held", "run held"]
    # measured after the ramp: stand at 0, trot at 0.8, run at 1.6 m/s; the other π_G runs everywhere
    uni = t["runs"]["π_G uni"]
    assert [cell["usage_pct"][g] for cell, g in zip(uni, (STAND, TROT, RUN))] == [100.0, 100.0, 100.0]
    assert [cell["mean_gait"] for cell in uni] == [STAND, TROT, RUN]
    assert all(cell["usage_pct"][RUN] == 100.0 for cell in t["runs"]["π_G cot"])
    assert all(cell["falls"] == 0 for cell in uni)
    assert uni[0]["cot"] is None and uni[1]["cot"] > 0      # CoT is undefined at zero command (JSON null)
    assert t["policies"]["π_G uni"]["transition_phases"] == [] and t["policies"]["π_G uni"]["leaves_trot_at"] == 1.6
    names = t["policies"]["π_G uni"]["correlation"]["names"]
    assert names == list(gp.FIG5_METRICS) and np.shape(t["policies"]["π_G uni"]["correlation"]["matrix"]) == (7, 7)
    with open(out / "fig5_gait.csv") as f:
        assert len(list(csv.DictReader(f))) == 4 * 3
    with open(out / "fig5_gait_correlation.csv") as f:
        assert len(list(csv.DictReader(f))) == 2 * 7


# --- bad input ----------------------------------------------------------------------------------------
def error_of(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        evaluate_main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err


def test_bad_input_gets_one_clear_line(tmp_path, no_shipped_pi_g, capsys):
    rule = speed_rule_pi_g(tmp_path / "rule.pt")
    assert "--policy: no such file" in error_of(["gait", "--policy", str(tmp_path / "nope.pt")], capsys)
    assert "takes 69 inputs; o_G has 74" in error_of(["gait", "--policy", str(SHIPPED_LOCOMOTION_POLICY)], capsys)
    (tmp_path / "broken.pt").write_bytes(b"not a torch file")
    assert "is not a π_G deployment file" in error_of(["gait", "--policy", str(tmp_path / "broken.pt")], capsys)
    message = error_of(["gait", "--policy", str(rule), "--terrains", "flat,h9"], capsys)
    assert "--terrains: unknown h9; valid: h0, flat, h1, h2, h3" in message
    assert "no π_G given and none shipped" in error_of(["gait"], capsys)
    assert "name each file VARIANT=PATH (got rule)" in error_of(["gait", "--protocol", "fig5", "--policy", str(rule)],
                                                                 capsys)
    assert "given twice" in error_of(["gait", "--policy", f"a={rule}", "--policy", f"a={rule}"], capsys)
    assert "--seeds" in error_of(["gait", "--policy", str(rule), "--seeds", "0,x"], capsys)
    assert "takes 74 inputs; variant 'bio' gives 69" in error_of(["gait", "--policy", str(rule),
                                                                   "--locomotion-policy", str(rule)], capsys)
    assert "follow the word gait" in error_of(["--policy", str(rule), "gait"], capsys)


def test_help_names_both_protocols(capsys):
    with pytest.raises(SystemExit) as exit_info:
        evaluate_main(["gait", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "--protocol {fig4,fig5}" in text and "uni=, cot=, tau=, wext=, cerr=" in text and "transition" in text


def test_a_hand_made_pi_G_file_loads_as_a_pi_G(tmp_path):
    actor = load_gait_policy(speed_rule_pi_g(tmp_path / "rule.pt"))
    o_g = torch.zeros(3, GAIT_OBS_DIM)
    o_g[:, V_X] = torch.tensor([0.0, 0.6, 1.5])
    assert actor(o_g).argmax(dim=1).tolist() == [STAND, TROT, RUN]
