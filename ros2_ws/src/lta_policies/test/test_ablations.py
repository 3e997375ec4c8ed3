"""The π_L ablation study's tooling: the Figure 3a table, the issue's targets, the authors' figures,
the orientation error, the variant check, the budget records, and one short run of all three."""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY, ablations, fig3a
from lta_policies.profiles import PAPER_DATA, read_columns


def _sibling(name: str):
    """A test module beside this one (pytest's importlib mode puts none on sys.path)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


no_beta_policy = _sibling("test_policy_file").no_beta_policy   # the shipped π_L cut to no_beta's 57 inputs
HAVE_PAPER_DATA = all((PAPER_DATA / name).is_file() for name in ablations.AUTHORS_FIG3A.values())


def trial(terrain: int, cmd_err: float, cont_err: float, roll: float, pitch: float, failed: int = 0) -> dict:
    row = dict.fromkeys(fig3a.COLUMNS, 0.0)
    row.update(cmd_err=cmd_err, cont_err=cont_err, roll_vel_err=roll, pitch_vel_err=pitch,
               terr_freq=float(terrain), failed=failed)
    return row


def study(falls: dict[str, tuple[int, ...]], cmd_err: dict[str, float], cont_err: dict[str, float]) -> dict:
    """Summaries of hand-made rows: 4 trials per terrain, ``falls[v][k]`` of them failed (with the
    authors' placeholder errors), the others with ``cmd_err[v]`` and ``cont_err[v]`` (+ 0.01 per terrain)."""
    out = {}
    for v in ablations.POLICIES:
        rows = []
        for k in range(4):
            rows += [trial(k, 0.5, 1.0, 0.25, 0.25, failed=1) for _ in range(falls[v][k])]
            rows += [trial(k, cmd_err[v] + 0.01 * k, cont_err[v], 0.3, 0.1) for _ in range(4 - falls[v][k])]
        out[v] = fig3a.summary(rows)
    return out


GOOD = {"falls": {"bio": (0, 0, 0, 1), "no_beta": (0, 1, 1, 2), "no_se": (1, 1, 2, 3)},
        "cmd_err": {"bio": 0.14, "no_beta": 0.172, "no_se": 0.187},
        "cont_err": {"bio": 9.0, "no_beta": 13.7, "no_se": 11.6}}


def test_the_table_has_three_columns_per_metric_and_means_skip_the_failed_trials():
    s = study(**GOOD)
    assert s["no_se"]["flat"]["falls"] == 1 and s["no_se"]["flat"]["cmd_err"] == pytest.approx(0.187)
    assert s["bio"]["h3"]["orientation_err"] == pytest.approx(0.4)   # 0.3 + 0.1; the placeholders' 0.5 left out
    text = ablations.fig3a_table(s, {})
    head, rule, *rows = text.splitlines()[:6]
    assert head.count("|") == 1 + 2 + 4 * 3 and head.split(" | ")[2:5] == ["falls bio", "falls noβ", "falls noSE"]
    assert rows[0] == ("| flat | ours | 0 | 0 | 1 | 0.140 | 0.172 | 0.187 | 9.0 | 13.7 | 11.6 | "
                       "0.400 | 0.400 | 0.400 |")
    assert "ω_B^err" in text and "roll_vel_err + pitch_vel_err" in text
    authors = ablations.fig3a_table(s, s)                              # the authors' row right under ours
    assert authors.splitlines()[3].startswith("| flat | authors | 0 | 0 | 1 | 0.140")


def test_the_targets_are_met_with_the_numbers():
    falls, flat = ablations.targets(study(**GOOD))
    assert falls.met is True and "h2: bio 0 of 4, no_beta 1 of 4, no_se 2 of 4" in falls.detail
    assert flat.met is True
    assert "cmd_err: bio 0.140 vs no_beta 0.172 (18.6% lower), no_se 0.187 (25.1% lower)" in flat.detail
    assert falls.line().startswith("- **met**: bio < no_beta")


def test_the_targets_are_not_met_when_bio_falls_as_often_or_is_not_ten_percent_better():
    tie = {**GOOD, "falls": {**GOOD["falls"], "no_beta": (0, 1, 1, 1)}}              # h3: 1 = 1
    assert ablations.falls_target(study(**tie)).met is False
    close = {**GOOD, "cont_err": {**GOOD["cont_err"], "no_se": 9.9}}                  # 9.1 % lower only
    target = ablations.flat_target(study(**close))
    assert target.met is False and "no_se 9.900 (9.1% lower)" in target.detail
    assert target.line().startswith("- **not met**")
    exactly = {**GOOD, "cont_err": {"bio": 9.0, "no_beta": 10.0, "no_se": 10.0}}      # 10 % lower, in floats
    assert ablations.flat_target(study(**exactly)).met is True
    worse = {**GOOD, "cmd_err": {**GOOD["cmd_err"], "bio": 0.2}}
    assert "no_beta 0.172 (16.3% higher)" in ablations.flat_target(study(**worse)).detail
    flat_only = {v: {"flat": t["flat"]} for v, t in study(**GOOD).items()}
    assert ablations.falls_target(flat_only).met is None and ablations.flat_target(flat_only).met is True


@pytest.mark.skipif(not HAVE_PAPER_DATA, reason="the authors' data sits beside the repository, not in it")
def test_the_authors_figures_come_from_their_files_and_meet_the_targets():
    authors = ablations.authors_fig3a(PAPER_DATA)
    falls = [authors[v][t]["falls"] for v in ("no_beta", "no_se") for t in fig3a.TERRAINS]
    assert falls == [0, 4, 7, 11, 5, 10, 14, 31]
    assert [round(authors["bio"][t]["cmd_err"], 3) for t in fig3a.TERRAINS] == [0.140, 0.155, 0.168, 0.185]
    assert round(authors["bio"]["flat"]["contact_error_pct"], 1) == 8.9
    rows = ablations.read_fig3a_csv(PAPER_DATA / ablations.AUTHORS_FIG3A["no_se"])
    ok = [r for r in rows if r["terr_freq"] == 3 and not r["failed"]]
    assert authors["no_se"]["h3"]["orientation_err"] == pytest.approx(
        np.mean([r["roll_vel_err"] for r in ok]) + np.mean([r["pitch_vel_err"] for r in ok]))
    assert all(t.met for t in ablations.targets(authors))


def test_the_orientation_error_sums_the_mean_absolute_roll_and_pitch_rates():
    rates = np.array([[0.2, 0.1], [-0.4, 0.3], [0.0, -0.2]])          # ω_x, ω_y per tick [rad/s]
    per_tick = fig3a.orientation_err(rates)
    np.testing.assert_allclose(per_tick, [0.3, 0.7, 0.2])
    assert per_tick.mean() == pytest.approx(0.2 + 0.2)                 # mean |ω_x| 0.2 + mean |ω_y| 0.2
    assert per_tick.mean() != pytest.approx(np.linalg.norm(rates, axis=1).mean())   # not the mean magnitude
    assert fig3a.trial_orientation_err({"roll_vel_err": 0.2, "pitch_vel_err": 0.2}) == pytest.approx(0.4)


@pytest.mark.skipif(not (PAPER_DATA / "data_fig3_fig3c_pi_bio.csv").is_file(), reason="no authors' data")
def test_the_authors_rate_errors_are_the_absolute_rates_per_tick():
    d = read_columns(PAPER_DATA / "data_fig3_fig3c_pi_bio.csv")       # their per-tick file has both
    rates = np.stack([d["base_vel_roll"], d["base_vel_pitch"]], axis=1)
    np.testing.assert_allclose(fig3a.orientation_err(rates), d["roll_vel_err"] + d["pitch_vel_err"], atol=1e-12)


def test_a_file_of_another_variant_is_refused_in_one_line(tmp_path, capsys):
    cut = no_beta_policy(tmp_path / "cut.pt")
    assert ablations.main(["--bio", str(cut), "--no-beta", str(cut), "--no-se", str(cut),
                           "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"ablations: --bio {cut}: the file is π_L no_beta") and "not bio" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match=f"^--no-se: no policy file {tmp_path / 'none.pt'}$"):
        ablations.check_variant(tmp_path / "none.pt", "no_se")
    with pytest.raises(ValueError, match="--no-beta .* is π_L bio"):
        ablations.check_variant(SHIPPED_LOCOMOTION_POLICY, "no_beta")
    bare = tmp_path / "bare.pt"                                          # no record: assumed bio, 69 inputs
    blob = torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True)
    torch.save({key: value for key, value in blob.items() if key != "variant"}, bare)
    assert ablations.check_variant(bare, "no_se").startswith("as the flag says")
    with pytest.raises(ValueError, match="not no_beta"):
        ablations.check_variant(bare, "no_beta")


def record(path, samples: int, seeds: list[int], commits: list[str]) -> None:
    stages = [{"samples": samples // len(seeds), "seed": s, "commit": c} for s, c in zip(seeds, commits)]
    path.with_suffix(".json").write_text(json.dumps({"samples": samples, "stages": stages}))


def test_the_budget_compares_samples_seeds_and_commits(tmp_path):
    paths = {v: tmp_path / f"pi_L_{v}.pt" for v in ablations.POLICIES}
    for v, path in paths.items():
        record(path, 50_000_000, [1, 2], ["aaa", "bbb"])
    record(paths["no_se"], 50_400_000, [1, 2], ["aaa", "bbb"])           # 0.8 % more: within 1 %
    text, verdicts = ablations.budget(paths)
    assert verdicts == {"samples": True, "seeds": True, "commits": True}
    assert "| noSE | pi_L_no_se.json | 50,400,000 | 2 | 1, 2 | aaa, bbb |" in text
    record(paths["bio"], 50_000_000, [1, 1, 2], ["aaa", "aaa", "bbb"])    # resumed once: a stage more
    assert ablations.budget(paths)[1] == {"samples": True, "seeds": True, "commits": True}
    record(paths["no_beta"], 40_000_000, [1, 3], ["aaa", "ccc"])
    assert ablations.budget(paths)[1] == {"samples": False, "seeds": False, "commits": False}
    paths["no_beta"].with_suffix(".json").unlink()
    text, verdicts = ablations.budget(paths)
    assert set(verdicts.values()) == {None} and "none (pi_L_no_beta.json missing)" in text


def test_a_short_study_of_the_three_writes_its_tables_plots_and_records(tmp_path, capsys):
    bio = tmp_path / "pi_L_bio.pt"
    shutil.copy(SHIPPED_LOCOMOTION_POLICY, bio)
    shutil.copy(SHIPPED_LOCOMOTION_POLICY.with_suffix(".json"), bio.with_suffix(".json"))
    no_se = tmp_path / "pi_L_no_se.pt"                                   # the shipped weights, recorded as no_se
    torch.save({**torch.load(SHIPPED_LOCOMOTION_POLICY, weights_only=True), "variant": "no_se"}, no_se)
    shutil.copy(bio.with_suffix(".json"), no_se.with_suffix(".json"))
    paths = {"bio": bio, "no_beta": no_beta_policy(tmp_path / "pi_L_no_beta.pt"), "no_se": no_se}
    out = tmp_path / "ablations"
    result = ablations.run_study(paths, out, seed=0, threads=1, terrains=("flat",), fig3a_grid=((0.5,), (0.0,), 1),
                                 fig3a_trial_s=1.5, fig3b_seconds=1.5, fig3b_robots=2, fig3c_seconds=1.0)
    started = [line.split(" (")[0] for line in capsys.readouterr().out.splitlines() if line.startswith("[ablations]")]
    steps = [f"Figure 3{p}, π_L {ablations.LABELS[v]}" for p in "abc" for v in ablations.POLICIES]
    steps.insert(3, "Figure 3a on simulator truth, π_L noSE")
    assert started == [f"[ablations] {step}" for step in steps]
    for name in ("ablations.md", "ablations.json", "fig3b_ablations.png", "fig3c_ablations.png",
                 *(f"fig3{p}_{v}.csv" for p in "ab" for v in ablations.POLICIES), "fig3a_no_se_truth.csv"):
        assert (out / name).is_file(), name
    assert (out / "fig3b_ablations.png").stat().st_size > 10_000
    rows = ablations.read_fig3a_csv(out / "fig3a_no_se.csv")
    assert len(rows) == 1 and rows[0]["failed"] == 0
    errors = ("cmd_err", "contact_error_pct", "orientation_err")
    for v in ("bio", "no_se"):   # the cut file is no policy: it falls, its errors are NaN then
        flat = result["fig3a"]["ours"][v]["flat"]
        assert flat["trials"] == 1 and all(math.isfinite(flat[k]) for k in errors)
        b = result["fig3b"]["terrains"][v]["flat"]
        assert b["robots"] == 2 and all(math.isfinite(b[k]) for k in errors)
        assert math.isfinite(result["fig3c"]["ours"][v]["tilt_deg_mean"])
    no_se = result["fig3a"]["ours"]["no_se"]["flat"]
    assert no_se["orientation_err"] == pytest.approx(rows[0]["roll_vel_err"] + rows[0]["pitch_vel_err"])
    md = (out / "ablations.md").read_text()
    assert "**not evaluated**: bio < no_beta and bio < no_se in falls on h2 and h3. Not run on h2, h3." in md
    falls = result["fig3a"]["ours"]["no_beta"]["flat"]["falls"]
    assert ("- **not evaluated**: bio's flat" in md) == (falls == 1)   # no trial of the cut file left
    assert "![Figure 3b](fig3b_ablations.png)" in md and "| flat | falls | 0 of 2 |" in md
    on_truth = result["fig3a"]["no_se_on_truth"]["flat"]
    assert on_truth["trials"] == 1 and math.isfinite(on_truth["cmd_err"])
    assert "| terrain | falls on estimator | falls on truth | cmd_err on estimator |" in md
    assert "| noβ | none (pi_L_no_beta.json missing) |" in md and "- seeds cannot tell" in md
    assert result["policies"]["no_se"]["variant_source"] == "recorded in the file"
    if HAVE_PAPER_DATA:
        assert "| flat | authors | 0 | 0 | 5 | 0.140 |" in md and "The same checks on the authors' files" in md
