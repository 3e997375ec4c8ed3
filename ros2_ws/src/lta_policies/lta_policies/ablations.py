"""The paper's π_L ablation study (Figure 3): π_L^bio, π_L^noβ and π_L^noSE side by side.

    python -m lta_policies.ablations --bio FILE --no-beta FILE --no-se FILE [--out DIR] [--seed 123]
        [--threads N] [--protocols fig3a,fig3b,fig3c] [--terrains flat,h1,h2,h3] [--paper-data DIR]

Each file's variant (``policy_variant``) must be its flag's. Every policy runs on the state
estimator, as deployed (π_L^noSE trained on simulator truth; Figure 3a also runs it on truth,
apart). Per policy: Figure 3a on the terrains (lta_policies.fig3a, its CSV per policy), Figure 3b
(lta_policies.fig3b, its per-tick CSV per policy) and Figure 3c (lta_policies.profiles). Into --out (default runs/eval/ablations) it writes
ablations.md: one Figure 3a table of the three beside the authors' three files (their means
computed from the files), a Figure 3b table and one plot of the three overlaid, a Figure 3c table
and one plot beside the authors' π_L^bio run, the issue's targets checked on the numbers, and
whether the three files' training records (``<name>.json``) agree on samples, seeds and commits;
and ablations.json with every figure.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from lta_bgs.gaits import NAMES
from lta_estimator.estimator import TRUTH
from lta_core import constants as C
from lta_policies import fig3a, fig3b, metrics, profiles
from lta_policies.observation import VARIANTS, observation_dim
from lta_policies.policy_file import file_sha256, load_policy, policy_variant
from lta_policies.recipes import read_record
from lta_policies.profiles import PAPER_DATA, Replay

POLICIES = VARIANTS                        # bio, no_beta, no_se: the order of every table
FLAGS = {v: "--" + v.replace("_", "-") for v in POLICIES}
LABELS = {"bio": "bio", "no_beta": "noβ", "no_se": "noSE"}
COLOURS = {"bio": "C0", "no_beta": "C1", "no_se": "C3"}
AUTHORS_FIG3A = {"bio": "data_fig3_fig3a_pi_bio.csv", "no_beta": "data_fig3_fig3a_pi_nobeta.csv",
                 "no_se": "data_fig3_fig3a_pi_noSE.csv"}
PROTOCOLS = ("fig3a", "fig3b", "fig3c")
FIG3A_METRICS = (("falls", "falls", "{:d}"), ("cmd_err", "cmd_err", "{:.3f}"),
                 ("contact_error_pct", "contact error %", "{:.1f}"), ("orientation_err", "ω_B^err", "{:.3f}"))
ORIENTATION = ("ω_B^err, the paper's \"base stability (magnitude of undesirable base angular velocities)\": "
               "mean |ω_x| + mean |ω_y| [rad/s] over a trial, the roll and pitch rates, commanded 0 "
               "(the authors' roll_vel_err + pitch_vel_err)")
FALL_TERRAINS = ("h2", "h3")               # the targets
LOWER_BY = 0.10
SAMPLES_TOLERANCE = 0.01                   # equal budget: total samples within 1 % of the largest


def per_policy(protocol: str, actors: dict, run) -> dict:
    """{variant: run(variant, actor)} for each policy, with a line as each starts: the study takes
    tens of minutes on 2 cores."""
    results, started = {}, time.monotonic()
    for v, actor in actors.items():
        print(f"[ablations] {protocol}, π_L {LABELS[v]} ({time.monotonic() - started:.0f} s in)", flush=True)
        results[v] = run(v, actor)
    return results


def fmt(template: str, value) -> str:
    return "–" if isinstance(value, float) and not math.isfinite(value) else template.format(value)


# --- the policies ---------------------------------------------------------------------------------
def check_variant(path: Path, variant: str) -> str:
    """Where ``path``'s variant ``variant`` was found; ValueError in one line when the file is
    another variant. A file whose variant is only assumed (no record, bio's and no_se's 69 inputs)
    serves as any variant of its input size."""
    try:
        found = policy_variant(path)
    except ValueError as error:   # no file, a damaged one, a bad record: say which flag
        raise ValueError(f"{FLAGS[variant]}: {error}") from None
    if found.variant == variant:
        return found.source
    if found.assumed and observation_dim(found.variant) == observation_dim(variant):
        return f"as the flag says ({found.source})"
    raise ValueError(f"{FLAGS[variant]} {path}: the file is π_L {found.variant} ({found.source}), not {variant}")


# --- Figure 3a ------------------------------------------------------------------------------------
def read_fig3a_csv(path: Path) -> list[dict]:
    """A Figure 3a per-trial CSV (ours or the authors') as rows of floats, ``failed`` an int."""
    with open(path, newline="") as f:
        return [{k: (int(float(v)) if k == "failed" else float(v)) for k, v in row.items()}
                for row in csv.DictReader(f)]


def authors_fig3a(paper_data: Path) -> dict[str, dict]:
    """``fig3a.summary`` of each of the authors' three files; those missing are left out."""
    return {v: fig3a.summary(read_fig3a_csv(paper_data / name)) for v, name in AUTHORS_FIG3A.items()
            if (paper_data / name).is_file()}


def trial_counts(table: dict[str, dict]) -> str:
    """The trials per terrain of Figure 3a summaries: one number, or one per terrain where they differ."""
    counts = {t: s["trials"] for by_terrain in table.values() for t, s in by_terrain.items()}
    if len(set(counts.values())) == 1:
        return str(next(iter(counts.values())))
    return ", ".join(f"{t} {n}" for t, n in counts.items())


def fig3a_table(ours: dict[str, dict], authors: dict[str, dict]) -> str:
    """One table: per terrain our row and the authors', three columns (bio, noβ, noSE) per metric."""
    first = next(iter(ours.values()))
    columns = [f"{label} {LABELS[v]}" for _, label, _ in FIG3A_METRICS for v in POLICIES]
    head = "| terrain | from | " + " | ".join(columns) + " |"
    lines = [head, "|---|---|" + "---|" * len(FIG3A_METRICS) * len(POLICIES)]
    for terrain in first:
        for source, table in (("ours", ours), ("authors", authors)):
            if not all(terrain in table.get(v, {}) for v in POLICIES):
                continue
            cells = [fmt(template, table[v][terrain][key]) for key, _, template in FIG3A_METRICS for v in POLICIES]
            lines.append(f"| {terrain} | {source} | " + " | ".join(cells) + " |")
    counts = ", ".join(f"{source} {trial_counts(table)}"
                       for source, table in (("ours", ours), ("the authors'", authors)) if table)
    caption = (f"Falls: trials that fell (trials per terrain: {counts}). cmd_err "
               "= mean |v_x| + |v_y| + |ω_z| errors, contact error = contact-schedule mismatch [%], and "
               f"{ORIENTATION}; means over the trials that did not fall (failed rows hold placeholder "
               "errors). The authors' figures are computed from their files "
               "data_fig3_fig3a_pi_{bio,nobeta,noSE}.csv.")
    return "\n".join(lines) + "\n\n" + caption + "\n"


# --- the targets --------------------------------------------------------------------------
@dataclass
class Target:
    text: str
    met: bool | None       # None: not evaluated (a terrain not run, no trial left)
    detail: str

    def line(self) -> str:
        status = {True: "met", False: "not met", None: "not evaluated"}[self.met]
        return f"- **{status}**: {self.text}. {self.detail}"


def falls_target(s: dict[str, dict]) -> Target:
    text = "bio < no_beta and bio < no_se in falls on " + " and ".join(FALL_TERRAINS)
    missing = [t for t in FALL_TERRAINS if not all(t in s.get(v, {}) for v in POLICIES)]
    if missing:
        return Target(text, None, f"Not run on {', '.join(missing)}.")
    met, parts = True, []
    for t in FALL_TERRAINS:
        falls = {v: s[v][t]["falls"] for v in POLICIES}
        met &= falls["bio"] < falls["no_beta"] and falls["bio"] < falls["no_se"]
        parts.append(f"{t}: " + ", ".join(f"{v} {falls[v]} of {s[v][t]['trials']}" for v in POLICIES))
    return Target(text, met, "; ".join(parts) + ".")


def lower_share(bio: float, other: float) -> float:
    """How much lower bio's figure is than another's, as a share of the other's (-inf: the other's
    is 0 and bio's not)."""
    if other <= 0:
        return 0.0 if bio <= other else -math.inf
    return (other - bio) / other


def flat_target(s: dict[str, dict]) -> Target:
    text = f"bio's flat cmd_err and contact error at least {LOWER_BY:.0%} lower than each ablation's"
    if not all("flat" in s.get(v, {}) for v in POLICIES):
        return Target(text, None, "Not run on flat.")
    met, parts = True, []
    for key, label in (("cmd_err", "cmd_err"), ("contact_error_pct", "contact error %")):
        values = {v: s[v]["flat"][key] for v in POLICIES}
        if not all(math.isfinite(x) for x in values.values()):
            empty = ", ".join(v for v, x in values.items() if not math.isfinite(x))
            return Target(text, None, f"No {label} for {empty} (every trial fell).")
        shares = []
        for other in ("no_beta", "no_se"):
            share = lower_share(values["bio"], values[other])
            met &= share >= LOWER_BY - 1e-12      # exactly 10 % lower meets it, float rounding aside
            shares.append(f"{other} {values[other]:.3f} ({abs(share):.1%} {'lower' if share >= 0 else 'higher'})")
        parts.append(f"{label}: bio {values['bio']:.3f} vs " + ", ".join(shares))
    return Target(text, met, "; ".join(parts) + ".")


def targets(summaries: dict[str, dict]) -> list[Target]:
    """The issue's targets on Figure 3a summaries per policy (``fig3a.summary``)."""
    return [falls_target(summaries), flat_target(summaries)]


# --- Figure 3b ------------------------------------------------------------------------------------
FIG3B_ROWS = (("cmd_err", "cmd_err", "{:.3f}"), ("contact_error_pct", "contact error %", "{:.1f}"),
              ("orientation_err", "ω_B^err [rad/s]", "{:.3f}"),
              ("cmd_err_transition", "cmd_err in transition", "{:.3f}"),
              ("contact_error_pct_transition", "contact error % in transition", "{:.1f}"),
              ("orientation_err_transition", "ω_B^err in transition", "{:.3f}"))


def fig3b_table(results: dict[str, dict[str, dict]]) -> str:
    """Per terrain the figures of each policy (``fig3b.summaries``) in a column."""
    lines = ["| terrain | figure | " + " | ".join(LABELS[v] for v in results) + " |",
             "|---|---|" + "---|" * len(results)]
    first = next(iter(results.values()))
    for terrain in first:
        per = [results[v][terrain] for v in results]
        falls = [f"{r['falls']} of {r['robots']}" + (f" (at {', '.join(f'{s:.2f}' for s in r['fell_at_s'])} s)"
                                                     if r["fell_at_s"] else "") for r in per]
        lines.append(f"| {terrain} | falls | " + " | ".join(falls) + " |")
        for key, label, template in FIG3B_ROWS:
            lines.append(f"| {terrain} | {label} | " + " | ".join(fmt(template, r[key]) for r in per) + " |")
    return "\n".join(lines) + "\n"


def plot_fig3b(recs: dict[str, dict[str, Replay]], out_png: Path) -> None:
    """A column per terrain: the command, then cmd_err, contact error and ω_B^err of each policy
    (means of its robots still up, 0.2 s moving mean), transitions of any robot still up shaded
    green, each policy's falls as triangles in its colour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    terrains = list(next(iter(recs.values())))
    fig, axes = plt.subplots(4, len(terrains), sharex=True, squeeze=False, figsize=(6.5 * len(terrains), 9),
                             layout="constrained")
    window = max(int(round(fig3b.SMOOTH_S / C.CONTROL_DT)), 1)
    for col, terrain in enumerate(terrains):
        command_ax, *error_axes = axes[:, col]
        t = next(iter(recs.values()))[terrain].t
        v_cmd, _ = fig3b.command_at(t)
        command_ax.plot(t, v_cmd[:, 0], color="k", lw=1, label="v_x cmd [m/s]")
        command_ax.plot(t, v_cmd[:, 2], "--", color="k", lw=1, label="ω_z cmd [rad/s]")
        for start in np.arange(0.0, t[-1], fig3b.GAIT_PERIOD_S):
            command_ax.text(start + 0.05, 1.02, NAMES[fig3b.command_at([start])[1][0]], fontsize=8,
                            transform=command_ax.get_xaxis_transform())
        falls = []
        for v, by_terrain in recs.items():
            rec = by_terrain[terrain]
            live = fig3b.before_fall(rec.fell_at, len(rec.t))
            series = (metrics.cmd_err(rec.v_actual, rec.v_cmd), 100 * rec.contact_error,
                      fig3a.orientation_err(rec.base_rate))
            for ax, s in zip(error_axes, series):
                ax.plot(rec.t, fig3b.moving_mean(fig3b.live_mean(s, live), window), color=COLOURS[v], lw=1,
                        label=LABELS[v])
            fallen = rec.fell_at < len(rec.t)
            for ax in axes[:, col] if fallen.any() else ():   # an empty line in axes units upsets the layout
                ax.plot(rec.t[rec.fell_at[fallen]], np.full(fallen.sum(), 0.96), "v", color=COLOURS[v], ms=8,
                        markeredgecolor="k", transform=ax.get_xaxis_transform(), clip_on=False)
            falls.append(f"{LABELS[v]} {fallen.sum()}/{len(fallen)}")
        moving = np.any([(r[terrain].in_transition & r[terrain].live()).any(axis=0) for r in recs.values()], axis=0)
        for start, end in fig3b.spans(t, moving):
            for ax in axes[:, col]:
                ax.axvspan(start, end, color="green", alpha=0.15, lw=0)
        command_ax.set_title(f"{terrain}: falls " + ", ".join(falls), pad=16)
        axes[-1, col].set_xlabel("time [s]")
    for row, label in enumerate(("command", "cmd_err", "contact error [%]", "ω_B^err [rad/s]")):
        axes[row, 0].set_ylabel(label)
    handles = axes[0, 0].get_legend_handles_labels()
    policies = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles[0] + policies[0], handles[1] + policies[1], loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle("Figure 3b protocol (ours), π_L ablations: means of the robots still up, "
                 f"{fig3b.SMOOTH_S} s moving mean;\ngreen: transitions (of any robot still up), ▼: falls",
                 fontsize=10)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


# --- Figure 3c ------------------------------------------------------------------------------------
FIG3C_ROWS = (("falls", "falls", "{:d}"), ("distance_m", "distance [m]", "{:.2f}"),
              ("base_height_mean", "base height mean [m]", "{:.3f}"),
              ("base_height_std", "base height std [m]", "{:.4f}"),
              ("tilt_deg_mean", "orientation error mean [deg]", "{:.2f}"),
              ("tilt_deg_max", "orientation error max [deg]", "{:.2f}"))


def fig3c_table(ours: dict[str, dict], authors: dict | None) -> str:
    """The Figure 3c figures (``profiles.fig3c_figures``), a column per policy and the authors' run."""
    cols = [LABELS[v] for v in ours] + (["authors' bio"] if authors else [])
    lines = ["| figure | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for key, label, template in FIG3C_ROWS:
        cells = [fmt(template, ours[v][key]) for v in ours]
        if authors:
            cells.append(fmt(template, authors[key]) if key in authors else "")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    caption = ("Figures over the ticks before a fall; orientation error: |(roll, pitch)|, the tilt from level "
               "(the caption's |ω̄_B^err|, as lta_policies.profiles.fig3c has it).")
    return "\n".join(lines) + "\n\n" + caption + "\n"


# --- equal budget ---------------------------------------------------------------------------------
def budget(paths: dict[str, Path]) -> tuple[str, dict[str, bool | None]]:
    """From each file's training record (``<name>.json``, as ``ship`` writes it): total samples,
    each stage's seed and commit, and whether the three agree (None: a record is missing)."""
    records = {v: read_record(p.with_suffix(".json")) if p.with_suffix(".json").is_file() else None
               for v, p in paths.items()}
    rows = ["| policy | record | samples | stages | seeds | commits |", "|---|---|---|---|---|---|"]
    facts = {}
    for v, record in records.items():
        if record is None:
            rows.append(f"| {LABELS[v]} | none ({paths[v].with_suffix('.json').name} missing) | | | | |")
            continue
        stages = record.get("stages") or [record]
        facts[v] = {"samples": record.get("samples", sum(s.get("samples", 0) for s in stages)),
                    "seeds": [s.get("seed") for s in stages], "commits": [s.get("commit") for s in stages]}
        f = facts[v]
        rows.append(f"| {LABELS[v]} | {paths[v].with_suffix('.json').name} | {f['samples']:,} | {len(stages)} | "
                    f"{', '.join(map(str, f['seeds']))} | {', '.join(str(c)[:12] for c in f['commits'])} |")
    verdicts: dict[str, bool | None] = {"samples": None, "seeds": None, "commits": None}
    if len(facts) == len(paths):
        samples = [f["samples"] for f in facts.values()]
        verdicts["samples"] = max(samples) - min(samples) <= SAMPLES_TOLERANCE * max(samples)
        # As sets: a resumed run has a stage per session, each with the run's seed and commit.
        verdicts["seeds"] = len({frozenset(f["seeds"]) for f in facts.values()}) == 1
        verdicts["commits"] = len({frozenset(f["commits"]) for f in facts.values()}) == 1
    words = {True: "agree", False: "differ", None: "cannot tell (a record is missing)"}
    lines = [f"- samples {words[verdicts['samples']]} (rule: the totals within {SAMPLES_TOLERANCE:.0%} of the "
             "largest)",
             f"- seeds {words[verdicts['seeds']]} (rule: the same seeds, over all of each policy's stages)",
             f"- commits {words[verdicts['commits']]} (rule: the same commits, over all of each policy's stages; "
             "\"-dirty\": modified files)"]
    return "\n".join(rows) + "\n\n" + "\n".join(lines) + "\n", verdicts


# --- the study ------------------------------------------------------------------------------------
def fig3a_section(actors: dict, out: Path, seed: int, threads: int, terrains, paper_data: Path, grid,
                  trial_s: float) -> tuple[list[str], list[str], dict]:
    """Figure 3a for each policy (its CSV into ``out``): the targets' lines, the section, the figures."""
    indices = tuple(fig3a.TERRAINS.index(t) for t in terrains or fig3a.TERRAINS)

    def summary(variant: str, actor, **options) -> dict:
        return fig3a.summary(fig3a.run_protocol(actor, variant, out, seed, threads, indices, grid, trial_s,
                                                **options)[1])

    ours = per_policy("Figure 3a", actors, summary)
    authors = authors_fig3a(paper_data)
    checks = {"ours": targets(ours)}
    lines = ["## The issue's targets (Figure 3a, ours)", ""] + [t.line() for t in checks["ours"]]
    if len(authors) == len(POLICIES):
        checks["authors"] = targets(authors)
        lines += ["", "The same checks on the authors' files:", ""] + [t.line() for t in checks["authors"]]
    section = ["## Figure 3a", "", f"Per-trial CSVs: {', '.join(f'fig3a_{v}.csv' for v in actors)}.", "",
               fig3a_table(ours, authors)]
    figures = {"ours": ours, "authors": authors,
               "targets": {source: [asdict(t) for t in found] for source, found in checks.items()}}
    if "no_se" in actors:
        # Every policy above runs on the estimator, as deployed; noSE once more on the simulator
        # truth it trained on tells how much of its gap the estimator makes.
        on_truth = per_policy("Figure 3a on simulator truth", {"no_se": actors["no_se"]},
                              lambda v, actor: summary(v, actor, state_source=TRUTH, name="no_se_truth"))["no_se"]
        figures["no_se_on_truth"] = on_truth
        section += ["", no_se_truth_table(ours["no_se"], on_truth)]
    return lines, section, figures


def no_se_truth_table(on_estimator: dict[str, dict], on_truth: dict[str, dict]) -> str:
    """noSE on the estimator (as deployed, the columns above) beside noSE on simulator truth."""
    lines = ["π_L^noSE run on the state estimator (as every policy above) and on the simulator truth it "
             "trained on (fig3a_no_se_truth.csv):", "",
             "| terrain | " + " | ".join(f"{label} on {src}" for _, label, _ in FIG3A_METRICS
                                        for src in ("estimator", "truth")) + " |",
             "|---|" + "---|" * 2 * len(FIG3A_METRICS)]
    for terrain, truth in on_truth.items():
        cells = [fmt(template, table[key]) for key, _, template in FIG3A_METRICS
                 for table in (on_estimator[terrain], truth)]
        lines.append(f"| {terrain} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def fig3b_section(actors: dict, out: Path, seed: int, threads: int, terrains, seconds: float | None,
                  robots: int | None) -> tuple[list[str], dict]:
    """Figure 3b for each policy (its per-tick CSV into ``out``), one plot of the three: the section, the figures."""
    recs = per_policy("Figure 3b", actors, lambda v, actor: fig3b.replays(
        actor, v, seed, threads, terrains or fig3b.TERRAINS, seconds, robots))
    for v, by_terrain in recs.items():
        fig3b.write_csv(by_terrain, out / f"fig3b_{v}.csv")
    plot_fig3b(recs, out / "fig3b_ablations.png")
    summaries = {v: fig3b.summaries(by_terrain) for v, by_terrain in recs.items()}
    first = next(iter(next(iter(recs.values())).values()))
    p = fig3b.parameters()
    figures = {"seconds": float(first.t[-1]), "robots": len(first.fell_at), "parameters": p, "terrains": summaries}
    section = ["## Figure 3b", "",
               f"v_x = {p['vx']}, ω_z = {p['wz']}, gait switched every {p['gait_period_s']:.0f} s, "
               f"{figures['seconds']:.1f} s, {figures['robots']} robots per terrain; means over the ticks before "
               f"a robot's fall, after the first {p['warmup_s']:.0f} s; ω_B^err per tick = |ω_x| + |ω_y|.", "",
               fig3b_table(summaries), "![Figure 3b](fig3b_ablations.png)", "",
               f"Per-tick series: {', '.join(f'fig3b_{v}.csv' for v in actors)}.", ""]
    return section, figures


def fig3c_section(actors: dict, out: Path, seed: int, threads: int, paper_data: Path,
                  seconds: float) -> tuple[list[str], dict]:
    """Figure 3c for each policy, one plot beside the authors' run: the section, the figures."""
    recs = per_policy("Figure 3c", actors, lambda v, actor: profiles.fig3c_replay(actor, v, seed, threads, seconds))
    ours = {v: profiles.fig3c_figures(rec) for v, rec in recs.items()}
    runs = [profiles.fig3c_series(rec, f"ours, {LABELS[v]}") for v, rec in recs.items()]
    authors = profiles.authors_fig3c(paper_data)
    authors_figures = profiles.series_figures(authors) if authors is not None else None
    profiles.plot_fig3c(runs + ([authors] if authors is not None else []), out / "fig3c_ablations.png")
    section = ["## Figure 3c", "", f"Trot at {profiles.FIG3C_SPEED} m/s over the 0.05 m bars, {seconds:.1f} s.",
               "", fig3c_table(ours, authors_figures), "![Figure 3c](fig3c_ablations.png)", ""]
    return section, {"seconds": seconds, "ours": ours, "authors": authors_figures}


def run_study(paths: dict[str, Path], out: Path, seed: int = 123, threads: int = 2, protocols=PROTOCOLS,
              terrains: tuple[str, ...] | None = None, paper_data: Path = PAPER_DATA,
              fig3a_grid=(fig3a.VX, fig3a.YAW, fig3a.REPEATS), fig3a_trial_s: float = fig3a.TRIAL_S,
              fig3b_seconds: float | None = None, fig3b_robots: int | None = None,
              fig3c_seconds: float = profiles.FIG3C_SECONDS) -> dict:
    """Check the variants, run ``protocols`` for each policy, write ablations.md and .json into
    ``out``; returns the figures. ``terrains``: Figure 3a's and 3b's (default: each protocol's own).
    The grid, trial and replay lengths and robots: the protocols' own; shorter in tests."""
    sources = {v: check_variant(p, v) for v, p in paths.items()}
    actors = {v: load_policy(p, v) for v, p in paths.items()}
    out.mkdir(parents=True, exist_ok=True)
    result = {"seed": seed, "policies": {v: {"file": str(p), "variant_source": sources[v], "sha256": file_sha256(p)}
                                         for v, p in paths.items()}}
    md = ["# π_L ablations: Figure 3 (bio, noβ, noSE)", "",
          f"Seed {seed}. bio = π_L^bio, noβ = π_L^noβ (no gait references in o_L), noSE = π_L^noSE "
          "(simulator truth for the state estimate).", "",
          "| policy | file | variant from | sha256 |", "|---|---|---|---|"]
    md += [f"| {LABELS[v]} | {p} | {sources[v]} | {result['policies'][v]['sha256'][:12]} |" for v, p in paths.items()]
    sections = []
    if "fig3a" in protocols:
        checks, section, result["fig3a"] = fig3a_section(actors, out, seed, threads, terrains, paper_data,
                                                         fig3a_grid, fig3a_trial_s)
        md += ["", *checks]
        sections += section
    if "fig3b" in protocols:
        section, result["fig3b"] = fig3b_section(actors, out, seed, threads, terrains, fig3b_seconds, fig3b_robots)
        sections += section
    if "fig3c" in protocols:
        section, result["fig3c"] = fig3c_section(actors, out, seed, threads, paper_data, fig3c_seconds)
        sections += section
    budget_text, result["budget"] = budget(paths)
    md += ["", *sections, "## Equal budget (the files' training records)", "", budget_text]
    (out / "ablations.md").write_text("\n".join(md))
    (out / "ablations.json").write_text(json.dumps(result, indent=2))
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.ablations", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    for v in POLICIES:
        parser.add_argument(FLAGS[v], type=Path, required=True, metavar="FILE", help=f"π_L {v} deployment weights")
    parser.add_argument("--out", type=Path, default=Path("runs/eval/ablations"),
                        help="where the tables, CSVs and plots go (default: runs/eval/ablations)")
    parser.add_argument("--seed", type=int, default=123, help="seed of commands and noise (default: 123)")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo threads (default: 2)")
    parser.add_argument("--protocols", default=",".join(PROTOCOLS),
                        help=f"comma-separated (default: {','.join(PROTOCOLS)})")
    parser.add_argument("--terrains", help="fig3a and fig3b: comma-separated (default: fig3a "
                        f"{','.join(fig3a.TERRAINS)}, fig3b {','.join(fig3b.TERRAINS)})")
    parser.add_argument("--paper-data", type=Path, default=PAPER_DATA,
                        help=f"the authors' data (default: {PAPER_DATA})")
    args = parser.parse_args(argv)
    protocols = tuple(p.strip() for p in args.protocols.split(",") if p.strip())
    if not protocols or set(protocols) - set(PROTOCOLS):
        parser.error(f"--protocols: valid are {', '.join(PROTOCOLS)}")
    terrains = None if args.terrains is None else tuple(t.strip() for t in args.terrains.split(",") if t.strip())
    if terrains is not None and (not terrains or set(terrains) - set(fig3a.TERRAINS)):
        parser.error(f"--terrains: valid are {', '.join(fig3a.TERRAINS)}")
    paths = {v: getattr(args, v) for v in POLICIES}
    try:
        for v, path in paths.items():
            check_variant(path, v)
    except ValueError as error:
        print(f"ablations: {error}", file=sys.stderr)
        return 2
    run_study(paths, args.out, args.seed, args.threads, protocols, terrains, args.paper_data)
    print(f"[ablations] wrote {args.out / 'ablations.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
