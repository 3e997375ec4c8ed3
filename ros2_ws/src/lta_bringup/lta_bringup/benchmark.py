"""Real-time performance of the whole stack on this machine.

    python -m lta_bringup.benchmark [--seconds 60] [--lockstep-seconds 20]
        [--layouts single,per-node,control] [--executors events,single]

First measures how late the machine wakes a bare 100 Hz sleep loop (the floor under every
real-time figure). Then runs ``python -m lta_bringup.run sim`` (the demo script) for each process
layout: in lockstep with no speed cap (prints the real-time factor), then in real-time mode with
the recorder (prints missed control ticks, sensor-to-command latency p50 / p99 and each
process's CPU share). The executors (LTA_EXECUTOR) are compared in lockstep on the first layout.

Targets (issue 16 item 7, restated against this machine's floor): missed ticks no more than
1.5 x the bare loop's share of late periods measured in the same run; sensor-to-command latency
p50 <= 3 ms; a late tick handled safely (the previous command held, damping only after the
watchdog's 50 ms, the robot standing). Lockstep >= 3x real time. Each real-time line prints its
figures against these targets. A benchmark beside another heavy process (a training run) is not
representative.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

MISSED_FACTOR = 1.5  # missed ticks may be up to this multiple of the bare loop's late share
P50_TARGET_MS = 3.0

from lta_bringup.run import DEFAULT_LAYOUT, PROCESS_LAYOUTS

LAYOUTS = [DEFAULT_LAYOUT, *(layout for layout in PROCESS_LAYOUTS if layout != DEFAULT_LAYOUT)]

TICKS = re.compile(r"tick stats: (\d+) ticks, (\d+) missed, real-time factor ([\d.]+)"
                   r"(?:, sensor-to-command latency p50 ([\d.]+) ms, p99 ([\d.]+) ms)?")


def run_stack(args: list[str], executor: str, timeout_s: float) -> tuple[dict | None, str, str]:
    env = dict(os.environ, LTA_EXECUTOR=executor)
    try:
        out = subprocess.run([sys.executable, "-m", "lta_bringup.run", "sim", *args], env=env,
                             capture_output=True, text=True, timeout=timeout_s).stdout
    except subprocess.TimeoutExpired as expired:
        out = expired.stdout.decode() if isinstance(expired.stdout, bytes) else (expired.stdout or "")
    match = TICKS.search(out)
    cpu = next((line.split("] ", 1)[1] for line in out.splitlines() if "cpu (share of one core)" in line), "cpu: ?")
    stats = None
    if match:
        ticks, missed, rtf, p50, p99 = match.groups()
        stats = {"ticks": int(ticks), "missed": int(missed), "rtf": float(rtf),
                 "p50_ms": float(p50) if p50 else None, "p99_ms": float(p99) if p99 else None}
    return stats, cpu, out


def wake_up_jitter(seconds: float, period_s: float = 0.01) -> dict:
    """How late this machine wakes a plain Python loop sleeping to a 100 Hz deadline: the floor
    under any real-time figure of the stack (a node cannot answer a tick it is not woken for)."""
    late = []
    deadline = time.monotonic()
    for _ in range(int(round(seconds / period_s))):
        deadline += period_s
        time.sleep(max(0.0, deadline - time.monotonic()))
        late.append(time.monotonic() - deadline)
    late_ms = np.array(late) * 1e3
    p50, p99 = np.percentile(late_ms, [50, 99])
    return {"p50_ms": p50, "p99_ms": p99, "max_ms": late_ms.max(),
            "over_period": int((late_ms > period_s * 1e3).sum()), "wakeups": len(late_ms)}


def against_targets(stats: dict, late_share: float, trips: int, falls: int) -> str:
    """The real-time figures against the targets (module docstring), each marked met or not."""
    missed = stats["missed"] / max(stats["ticks"], 1)
    limit = MISSED_FACTOR * late_share
    p50 = stats["p50_ms"]
    marks = [
        f"missed {100 * missed:.1f} % (target <= {MISSED_FACTOR:g} x the bare loop's {100 * late_share:.1f} % "
        f"= {100 * limit:.1f} %: {'met' if missed <= limit else 'NOT met'})",
        f"latency p50 {p50:.2f} ms (target <= {P50_TARGET_MS:g} ms: {'met' if p50 <= P50_TARGET_MS else 'NOT met'})"
        if p50 is not None else "latency: no answered tick (NOT met)",
        f"late ticks: {trips} watchdog trips to damping, {falls} falls ({'safe' if falls == 0 else 'NOT safe'})",
    ]
    return "; ".join(marks)


def describe(stats: dict) -> str:
    latency = (f"p50 {stats['p50_ms']:.2f} ms, p99 {stats['p99_ms']:.2f} ms" if stats["p50_ms"] is not None
               else "no answered tick")
    return f"{stats['ticks']} ticks, sensor-to-command latency {latency}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_bringup.benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0, help="real-time run length (default: 60)")
    parser.add_argument("--lockstep-seconds", type=float, default=20.0, help="lockstep run length (default: 20)")
    parser.add_argument("--jitter-seconds", type=float, default=10.0,
                        help="length of the machine's own wake-up jitter measurement (default: 10)")
    parser.add_argument("--layouts", default=",".join(LAYOUTS),
                        help="process layouts (run --processes) to measure, each in lockstep and real time "
                             f"(default: {','.join(LAYOUTS)})")
    parser.add_argument("--executors", default="events,single",
                        help="LTA_EXECUTOR values to compare in lockstep on the first layout; the first is "
                             "used everywhere else (default: events,single)")
    args = parser.parse_args(argv)
    layouts = [x.strip() for x in args.layouts.split(",") if x.strip()]
    executors = [e.strip() for e in args.executors.split(",") if e.strip()]
    unknown = [x for x in layouts if x not in PROCESS_LAYOUTS]
    if unknown or not layouts or not executors:
        parser.error(f"--layouts: unknown {unknown}; valid: {', '.join(PROCESS_LAYOUTS)}" if unknown
                     else "--layouts and --executors must each name at least one")

    jitter = wake_up_jitter(args.jitter_seconds)
    late_share = jitter["over_period"] / jitter["wakeups"]
    print(f"this machine, a sleep loop at 100 Hz for {args.jitter_seconds:g} s: wakes late by p50 "
          f"{jitter['p50_ms']:.2f} ms, p99 {jitter['p99_ms']:.2f} ms, max {jitter['max_ms']:.1f} ms; "
          f"{jitter['over_period']} of {jitter['wakeups']} wake-ups more than a period late "
          f"({100 * late_share:.1f} %, the floor under missed ticks)", flush=True)

    failed = False
    cases = [(layout, executors[0]) for layout in layouts] + [(layouts[0], e) for e in executors[1:]]
    for layout, executor in cases:
        stats, cpu, out = run_stack(["--processes", layout, "--speed", "0", "--no-record",
                                     "--duration", f"{args.lockstep_seconds:g}"], executor, args.lockstep_seconds + 90)
        name = f"lockstep, {layout} processes, {executor} executor"
        if stats is None:
            print(f"{name}: no tick statistics (the bridge did not stop cleanly)", flush=True)
            failed = True
            continue
        print(f"{name}: real-time factor {stats['rtf']:.2f}, {describe(stats)}; {cpu}", flush=True)

    for layout in layouts:
        with tempfile.TemporaryDirectory() as tmp:
            stats, cpu, out = run_stack(["--processes", layout, "--mode", "realtime", "--duration", f"{args.seconds:g}",
                                         "--record", os.path.join(tmp, "bench.mcap")], executors[0], args.seconds + 90)
        name = f"real time, {layout} processes, {executors[0]} executor, {args.seconds:g} s with the recorder"
        if stats is None:
            print(out[-2000:])
            print(f"{name}: no tick statistics (the bridge did not stop cleanly)", flush=True)
            failed = True
            continue
        trips = out.count("damping mode") - out.count("leaving damping mode")
        falls = out.count("the robot has fallen")
        print(f"{name}: {stats['missed']} missed of {describe(stats)}; {cpu}", flush=True)
        print(f"  against the targets: {against_targets(stats, late_share, trips, falls)}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
