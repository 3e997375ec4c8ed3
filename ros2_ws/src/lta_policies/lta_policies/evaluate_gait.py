"""``python -m lta_policies.evaluate gait``: π_G's Figure 4 and Figure 5 protocols
(lta_policies.gait_protocols) from the command line, their tables (markdown, CSV, JSON) and plots
(lta_policies.gait_protocol_plots).

    python -m lta_policies.evaluate gait --protocol fig4 [--policy [NAME=]PI_G.pt ...]
        [--terrains flat,h2] [--seeds 0,1,2,3,4] [--seconds S] [--out DIR] [--paper-data DIR]
    python -m lta_policies.evaluate gait --protocol fig5 [--policy uni=PATH --policy cot=PATH ...]
        [--terrains h0,h3] [--speeds 31] [--top-speed 2.5] [--robots-per-speed 1] [--seeds 0]

Tables go to stdout and --out (fig4_gait.md/.csv/.json, fig5_gait.md/.csv/.json and
fig5_gait_correlation.csv), plots beside them (PNG).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NAMES
from lta_policies import DATA_DIR, SHIPPED_LOCOMOTION_POLICY, gait_protocols, profiles
from lta_policies.policy_file import gait_policy_record, load_gait_policy_file
from lta_policies.gait_protocols import (FIG5_METRICS, FIG5_TERRAINS, METRIC_LABELS, MIN_SWING_S, RAMP_S,
                                         TERRAIN_ALIASES, TRANSITION_SHARE, GaitPolicy, SweepConfig, fig4, fig5)
from lta_policies.gait_rewards import VARIANTS
from lta_core import constants as C
from lta_sim.terrain import TERRAINS


# --- tables -------------------------------------------------------------------------------------
def usage_text(usage_pct) -> str:
    usage = np.asarray(usage_pct, dtype=float)
    if not np.isfinite(usage).any():
        return ""
    order = np.argsort(-usage)
    return ", ".join(f"{NAMES[g]} {usage[g]:.0f}" for g in order if usage[g] >= 0.5)


def _number(value, fmt: str) -> str:
    return "" if value is None or not np.isfinite(value) else format(value, fmt)


FIG4_HEAD = ("| run | CoT | P [W] | τ_% | \\|W_ext\\| | contact error % | cmd_err | falls | stand at zero cmd % | "
             "gait usage % |\n|---|---|---|---|---|---|---|---|---|---|")


def fig4_row(label: str, r: dict) -> str:
    falls = f"{r['falls']}/{r['runs']}"
    return (f"| {label} | {_number(r['cot'], '.3f')} | {_number(r.get('power'), '.1f')} | "
            f"{_number(r['torque_saturation'], '.4f')} | "
            f"{_number(r['external_work_abs'], '.3f')} | {_number(r['contact_error_pct'], '.1f')} | "
            f"{_number(r['cmd_err'], '.3f')} | {falls} | {_number(r['stand_at_zero_pct'], '.0f')} | "
            f"{usage_text(r['usage_pct'])} |")


def fig4_comparisons(result: dict) -> list[str]:
    """π_G against trot held and the best held gait, the lines the issue's targets read."""
    lines = []
    for terrain, runs in result["ours"].items():
        trot = runs.get("trot held")
        held = {k: v for k, v in runs.items() if k.endswith(" held")}
        fewest = min(v["falls"] for v in held.values()) if held else None
        for label, r in runs.items():
            if not label.startswith("π_G") or trot is None:
                continue
            change = {key: 100 * (r[key] / trot[key] - 1) if np.isfinite(r[key]) and trot[key] else float("nan")
                      for key in ("cot", "power")}
            lines.append(f"- {terrain}, {label}: CoT {_number(change['cot'], '+.1f')} % and P "
                         f"{_number(change['power'], '+.1f')} % against trot held; contact error "
                         f"{_number(r['contact_error_pct'], '.1f')} vs {_number(trot['contact_error_pct'], '.1f')} %; "
                         f"cmd_err {_number(r['cmd_err'], '.3f')} vs {_number(trot['cmd_err'], '.3f')}; falls "
                         f"{r['falls']}/{r['runs']} (trot held {trot['falls']}, fewest of a held gait {fewest}); "
                         f"stand at zero command {_number(r['stand_at_zero_pct'], '.0f')} %")
    authors = result["authors"]
    pi_g, trot = authors.get("flat: π_G uni (authors)"), authors.get("flat: trot held (authors)")
    if pi_g and trot:
        # Their CoT column grows with speed, as a power does (docs/design.md, session 21).
        lines.append(f"- the authors, flat: π_G uni CoT {100 * (pi_g['cot'] / trot['cot'] - 1):+.1f} % against trot "
                     f"held; contact error {pi_g['contact_error_pct']:.1f} vs {trot['contact_error_pct']:.1f} %; "
                     f"cmd_err {pi_g['cmd_err']:.3f} vs {trot['cmd_err']:.3f}")
    return lines


def speed_bin_label(low: float, high: float) -> str:
    return f"≥ {low:g}" if not np.isfinite(high) else f"{low:g}-{high:g}"


def by_speed_table(runs: dict[str, dict], key: str = "cot_by_speed", label: str = "CoT", fmt: str = ".3f") -> list[str]:
    """A figure over the ticks of each commanded-speed bin, per run (profiles.SPEED_EDGES)."""
    edges = profiles.SPEED_EDGES
    bins = [speed_bin_label(a, b) for a, b in zip(edges[:-1], edges[1:])]
    lines = ["| run | " + " | ".join(f"{label} at \\|v_cmd\\| {b} m/s" for b in bins) + " |",
             "|---|" + "---|" * len(bins)]
    lines += [f"| {name} | " + " | ".join(_number(v, fmt) for v in r[key]) + " |" for name, r in runs.items()]
    return lines


def format_fig4(result: dict) -> str:
    seeds = result["seeds"]
    lines = [f"### Figure 4 command with π_G, {result['seconds']:.0f} s, seeds {', '.join(map(str, seeds))}",
             "", "Ours: means over the seeds of each run's figures over its ticks before a fall; falls: runs "
             "that fell / runs; gait usage: the gait asked of the scheduler.", ""]
    for terrain, runs in result["ours"].items():
        lines += [f"#### {terrain}", "", FIG4_HEAD]
        lines += [fig4_row(label, r) for label, r in runs.items()]
        lines += ["", "CoT by commanded speed (CoT = P / (m g |v_cmd|) grows without bound as |v_cmd| -> 0, so "
                  "the slow ticks of the ramps and steps rule the mean):", "", *by_speed_table(runs), "",
                  "P by commanded speed (CoT's numerator, every tick, stand included):", "",
                  *by_speed_table(runs, "power_by_speed", "P [W]", ".1f"), ""]
    lines += fig4_comparisons(result)
    if result["authors"]:
        lines += ["", "#### The authors' files (their CoT, τ_% and |W_ext| in their own units; contact error, cmd_err, "
                  "falls and gait usage compare)", "", FIG4_HEAD]
        lines += [fig4_row(label, r) for label, r in result["authors"].items()]
        lines += ["", *by_speed_table(result["authors"])]
    return "\n".join(lines) + "\n"


def markdown_label(metric: str) -> str:
    return METRIC_LABELS[metric].replace("|", "\\|")


def format_correlation(names: list[str], matrix) -> list[str]:
    labels = [markdown_label(n) for n in names]
    lines = ["| | " + " | ".join(labels) + " |", "|---" * (len(names) + 1) + "|"]
    for label, row in zip(labels, np.asarray(matrix, dtype=float)):
        lines.append(f"| {label} | " + " | ".join(_number(v, '+.2f') or "—" for v in row) + " |")
    return lines


def format_fig5(result: dict, full: bool = True) -> str:
    """The summary (λ^CoT, transition phases, correlations); ``full``: also each π_G's per-speed table."""
    cfg = result["config"]
    speeds = np.asarray(result["speeds"])
    lines = [f"### Figure 5: v_x sweep, {len(speeds)} speeds 0-{speeds[-1]:.2f} m/s, {cfg['robots_per_speed']} robot(s) "
             f"per speed and seed, seeds {', '.join(map(str, result['seeds']))}; measured over {cfg['measure_s']:.0f} s "
             f"after {cfg['settle_s']:.0f} s", "",
             f"Transition phase: a speed where no gait has more than {TRANSITION_SHARE:.0f} % of the ticks. f_grf: "
             "the median of the largest foot force each tick; stride CV: touchdowns after at least "
             f"{MIN_SWING_S:g} s in the air; gait id: ours (0 stand ... 7 hop, the authors' enum order).", ""]
    for terrain, t in result["terrains"].items():
        lam = t["cot_optimal_speed"]
        lines += [f"#### {terrain}", "", f"λ^CoT (run's CoT falls below trot's): "
                  f"{'%.2f m/s' % lam if lam is not None else 'no crossing in the sweep'}", ""]
        for run, p in t["policies"].items():
            phases = ", ".join(f"{a:.2f}-{b:.2f}" for a, b in p["transition_phases"]) or "none"
            leaves = "%.2f m/s" % p["leaves_trot_at"] if p["leaves_trot_at"] is not None else "never"
            lines += [f"- {run}: transition phases [m/s] {phases}; leaves trot (under half the ticks, "
                      f"after it trotted) at {leaves}"]
        lines.append("")
        for run, p in t["policies"].items():
            lines += [f"Correlation over the speeds, {terrain}, {run} (Fig. 5b):", ""]
            lines += format_correlation(p["correlation"]["names"], p["correlation"]["matrix"]) + [""]
        if not full:
            continue
        for run, cells in t["runs"].items():
            if run not in t["policies"]:
                continue
            mask = t["policies"][run]["transition_speeds"]
            lines += [f"Per speed, {terrain}, {run}:", "",
                      "| v_x | gait usage % | transition | " + " | ".join(markdown_label(m) for m in FIG5_METRICS)
                      + " | falls |", "|---" * (len(FIG5_METRICS) + 4) + "|"]
            for speed, cell, flag in zip(speeds, cells, mask):
                lines.append(f"| {speed:.2f} | {usage_text(cell['usage_pct'])} | {'yes' if flag else ''} | "
                             + " | ".join(_number(cell[m], '.3f') for m in FIG5_METRICS)
                             + f" | {cell['falls']}/{cell['runs']} |")
            lines.append("")
    return "\n".join(lines) + "\n"


# --- files --------------------------------------------------------------------------------------
FIG4_FIGURES = ("runs", "falls", "cot", "power", "torque_saturation", "external_work_abs", "contact_error_pct",
                "cmd_err", "stand_at_zero_pct")
FIG4_CSV = ("terrain", "run", "source", *FIG4_FIGURES, *(f"usage_{n}_pct" for n in NAMES))


def _csv_value(value):
    return "" if isinstance(value, float) and not np.isfinite(value) else value


def write_fig4_csv(result: dict, path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(FIG4_CSV)
        rows = [(terrain, label, "ours", r) for terrain, runs in result["ours"].items() for label, r in runs.items()]
        rows += [(r["terrain"], label.split(": ", 1)[1], "authors", r) for label, r in result["authors"].items()]
        for terrain, label, source, r in rows:
            writer.writerow([terrain, label, source, *(_csv_value(r.get(k, float("nan"))) for k in FIG4_FIGURES),
                             *map(_csv_value, r["usage_pct"])])


def write_fig5_csv(result: dict, path: Path, correlation_path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["terrain", "run", "v_x", "runs", "falls", "transition", *FIG5_METRICS, "cmd_err",
                         *(f"usage_{n}_pct" for n in NAMES)])
        for terrain, t in result["terrains"].items():
            for run, cells in t["runs"].items():
                mask = t["policies"].get(run, {}).get("transition_speeds", [""] * len(cells))
                for speed, cell, flag in zip(result["speeds"], cells, mask):
                    writer.writerow([terrain, run, f"{speed:.4f}", cell["runs"], cell["falls"], flag,
                                     *(_csv_value(cell[m]) for m in (*FIG5_METRICS, "cmd_err")),
                                     *map(_csv_value, cell["usage_pct"])])
    with open(correlation_path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["terrain", "run", "metric", *FIG5_METRICS])
        for terrain, t in result["terrains"].items():
            for run, p in t["policies"].items():
                for name, row in zip(p["correlation"]["names"], p["correlation"]["matrix"]):
                    writer.writerow([terrain, run, name, *map(_csv_value, row)])


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


# --- command line -------------------------------------------------------------------------------
def parse_terrains(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    valid = [*TERRAIN_ALIASES, *(t for t in TERRAINS if t != "curriculum")]
    unknown = [t for t in names if t not in valid]
    if unknown or not names:
        raise ValueError(f"--terrains: unknown {', '.join(unknown) or '(none given)'}; valid: {', '.join(valid)}")
    return names


def parse_seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--seeds: integers separated by commas, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"--seeds: distinct non-negative integers, got {text!r}")
    return seeds


def load_policy_spec(spec: str) -> GaitPolicy:
    """``[NAME=]PATH`` -> a checked GaitPolicy (ValueError in one line). Without NAME: the variant
    its .json records, or the ``pi_G_<name>`` of the file name, or the file name."""
    name, sep, rest = spec.partition("=")
    name, path = (name, Path(rest)) if sep and "/" not in name and name else (None, Path(spec))
    if not path.is_file():
        raise ValueError(f"--policy: no such file {path}")
    actor, ratio = load_gait_policy_file(path)
    if name is None:
        stem = path.stem[len("pi_G_"):] if path.stem.startswith("pi_G_") else path.stem
        name = gait_policy_record(path).get("variant") or stem
    return GaitPolicy(name=name, path=path, actor=actor, ratio=ratio)


def choose_policies(specs: list[str], protocol: str) -> tuple[list[GaitPolicy], list[str]]:
    """The π_G to run and notes on the ones left out. fig4: the given ones (default: the shipped
    π_G^uni). fig5: one per variant, given or shipped (lta_policies/data/pi_G_<variant>.pt),
    in VARIANTS' order; a variant with neither is skipped with a note."""
    policies = [load_policy_spec(spec) for spec in specs]
    names = [p.name for p in policies]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"--policy: the name {', '.join(duplicates)} is given twice; name them NAME=PATH")
    notes = []
    if protocol == "fig4":
        if not policies:
            shipped = DATA_DIR / "pi_G_uni.pt"
            if not shipped.is_file():
                raise ValueError(f"no π_G given and none shipped ({shipped}): pass --policy PI_G.pt")
            policies = [load_policy_spec(str(shipped))]
        return policies, notes
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise ValueError(f"--policy: fig5 runs the variants {', '.join(VARIANTS)}; name each file VARIANT=PATH "
                         f"(got {', '.join(unknown)})")
    by_name = {p.name: p for p in policies}
    chosen = []
    for variant in VARIANTS:
        shipped = DATA_DIR / f"pi_G_{variant}.pt"
        if variant in by_name:
            chosen.append(by_name[variant])
        elif shipped.is_file():
            chosen.append(load_policy_spec(str(shipped)))
        else:
            notes.append(f"π_G {variant}: no --policy {variant}=PATH and none shipped ({shipped.name}): skipped")
    if not chosen:
        raise ValueError("no π_G to run: pass --policy uni=PATH (and cot=, tau=, wext=, cerr=)")
    return chosen, notes


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.evaluate gait",
                                     description=f"{__doc__}\n{gait_protocols.__doc__}",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--protocol", choices=["fig4", "fig5"], default="fig4", help="default: fig4")
    parser.add_argument("--policy", action="append", default=[], metavar="[NAME=]PI_G.pt",
                        help="a π_G deployment file (ship's pi_G_<variant>.pt or a run's actor.pt), repeatable. fig4: "
                             "each runs beside the held gaits (default: lta_policies/data/pi_G_uni.pt). fig5: one per "
                             f"variant, named {'=, '.join(VARIANTS)}= (default: the shipped pi_G_<variant>.pt; "
                             "variants with neither are skipped)")
    parser.add_argument("--locomotion-policy", type=Path, default=SHIPPED_LOCOMOTION_POLICY,
                        help=f"the π_L (bio) that walks every robot (default: {SHIPPED_LOCOMOTION_POLICY.name}; it "
                             "should be the one π_G was trained with: a different one is reported)")
    parser.add_argument("--terrains", help="comma-separated (default: flat,h2 for fig4, h0,h3 for fig5; h0 = flat)")
    parser.add_argument("--seeds", help="comma-separated; each seed is one env per terrain with its own fractal "
                                        "terrain and noise (default: 0,1,2,3,4 for fig4, 0 for fig5)")
    parser.add_argument("--seconds", type=float, help="fig4: replay only the first SECONDS of the 25 s command")
    parser.add_argument("--speeds", type=int, default=SweepConfig.speeds, help="fig5: how many speeds (default: 31)")
    parser.add_argument("--top-speed", type=float, default=SweepConfig.top_speed,
                        help="fig5: the top speed [m/s] (default: 2.5)")
    parser.add_argument("--robots-per-speed", type=int, default=SweepConfig.robots_per_speed,
                        help="fig5: robots per speed, policy and seed (default: 1)")
    parser.add_argument("--settle-s", type=float, default=SweepConfig.settle_s,
                        help=f"fig5: seconds before measuring; the ramp to speed takes {RAMP_S:g} (default: 2)")
    parser.add_argument("--measure-s", type=float, default=SweepConfig.measure_s,
                        help="fig5: seconds measured at each speed (default: 10, 1000 ticks)")
    parser.add_argument("--out", type=Path, default=Path("runs/eval"),
                        help="where the tables (markdown, CSV, JSON) and plots (PNG) go (default: runs/eval)")
    parser.add_argument("--paper-data", type=Path, default=profiles.PAPER_DATA,
                        help=f"the authors' figure data, for fig4 (default: {profiles.PAPER_DATA})")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo and torch threads (default: 2)")
    parser.add_argument("--no-plots", action="store_true", help="tables only")
    return parser


def main(argv: list[str] | None = None) -> int:
    """``argv``: the options after ``gait`` (default: the command line's)."""
    from lta_policies.policy_file import file_sha256, load_policy, partner_mismatch

    parser = build_parser()
    args = parser.parse_args(sys.argv[2:] if argv is None else argv)
    if args.threads < 1:
        parser.error(f"--threads must be >= 1, got {args.threads}")
    fig4_run = args.protocol == "fig4"
    try:
        terrains = parse_terrains(args.terrains or ("flat,h2" if fig4_run else ",".join(FIG5_TERRAINS)))
        seeds = parse_seeds(args.seeds or ("0,1,2,3,4" if fig4_run else "0"))
        policies, notes = choose_policies(args.policy, args.protocol)
        locomotion = load_policy(args.locomotion_policy, "bio")
    except ValueError as error:
        parser.error(str(error))
    if args.seconds is not None and not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds:g}")
    cfg = SweepConfig(speeds=args.speeds, top_speed=args.top_speed, robots_per_speed=args.robots_per_speed,
                      settle_s=args.settle_s, measure_s=args.measure_s)
    if not fig4_run and (cfg.speeds < 2 or not cfg.top_speed > 0 or cfg.robots_per_speed < 1 or cfg.settle_s < 0
                         or not cfg.measure_s >= 2 * C.CONTROL_DT):
        parser.error("fig5 needs --speeds >= 2, --top-speed > 0, --robots-per-speed >= 1, --settle-s >= 0 "
                     "and --measure-s of at least two ticks")
    torch.set_num_threads(args.threads)
    sha = file_sha256(args.locomotion_policy)
    notes += [problem for p in policies if (problem := partner_mismatch(p.path, args.locomotion_policy))]
    for note in notes:
        print(f"[evaluate gait] note: {note}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    header = {"protocol": args.protocol, "policies": {p.name: str(p.path) for p in policies}, "notes": notes,
              "locomotion_policy": str(args.locomotion_policy), "locomotion_policy_sha256": sha}
    name = f"{args.protocol}_gait"
    if fig4_run:
        result = fig4(locomotion, policies, terrains, seeds, args.threads, args.paper_data, args.seconds)
        text = format_fig4(result)
        write_fig4_csv(result, args.out / f"{name}.csv")
        printed = text
        if not args.no_plots:
            from lta_policies import gait_protocol_plots

            gait_protocol_plots.radar(result, args.out / f"{name}_radar.png")
            gait_protocol_plots.timeline(result, args.out / f"{name}_timeline.png")
        saved = {k: v for k, v in result.items() if k != "timeline"}
        saved["authors"] = {k: {f: x for f, x in v.items() if f != "timeline"} for k, v in result["authors"].items()}
    else:
        result = fig5(locomotion, policies, terrains, seeds, args.threads, cfg)
        text = format_fig5(result)
        printed = format_fig5(result, full=False)
        write_fig5_csv(result, args.out / f"{name}.csv", args.out / f"{name}_correlation.csv")
        if not args.no_plots:
            from lta_policies import gait_protocol_plots

            gait_protocol_plots.usage(result, args.out / f"{name}_usage.png")
            gait_protocol_plots.metrics(result, args.out / f"{name}_metrics.png")
        saved = result
    wall = time.perf_counter() - start
    notes_md = "".join(f"- note: {n}\n" for n in notes)
    text = f"{text}\n{notes_md}\nWall time {wall:.0f} s.\n"
    print(printed)
    (args.out / f"{name}.md").write_text(text)
    (args.out / f"{name}.json").write_text(json.dumps(_jsonable({**header, "wall_time_s": wall, **saved}), indent=2))
    print(f"[evaluate gait] {args.protocol} in {wall:.0f} s; wrote {args.out}/{name}.md, .csv, .json"
          f"{'' if args.no_plots else ' and the plots'}", flush=True)
    return 0
