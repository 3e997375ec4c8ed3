"""Real-time performance of the whole stack on this machine.

    python -m lta_bringup.benchmark [--seconds 60] [--lockstep-seconds 20] [--executors single,events]

Runs ``python -m lta_bringup.run sim`` (the demo script, recorder on) in real-time mode and
prints missed control ticks, sensor-to-command latency p50 / p99 and each node's CPU share; then
in lockstep with no speed cap and prints the real-time factor. Each executor named (LTA_EXECUTOR)
is measured in lockstep; the real-time run uses the first. Targets (issue "whole stack"): 0 missed
ticks, p99 <= 3 ms, lockstep >= 3x real time.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_bringup.benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0, help="real-time run length (default: 60)")
    parser.add_argument("--lockstep-seconds", type=float, default=20.0, help="lockstep run length (default: 20)")
    parser.add_argument("--executors", default="events,single",
                        help="LTA_EXECUTOR values to compare; the first also runs the real-time case")
    args = parser.parse_args(argv)
    executors = [e.strip() for e in args.executors.split(",") if e.strip()]

    for executor in executors:
        stats, cpu, out = run_stack(["--speed", "0", "--no-record", "--duration", f"{args.lockstep_seconds:g}"],
                                    executor, args.lockstep_seconds + 90)
        if stats is None:
            print(f"lockstep, {executor} executor: no tick statistics (the bridge did not stop cleanly)")
            continue
        print(f"lockstep, {executor} executor: real-time factor {stats['rtf']:.2f} "
              f"({stats['ticks']} ticks), latency p50 {stats['p50_ms']:.2f} ms, p99 {stats['p99_ms']:.2f} ms; {cpu}")

    with tempfile.TemporaryDirectory() as tmp:
        stats, cpu, out = run_stack(["--mode", "realtime", "--duration", f"{args.seconds:g}",
                                     "--record", os.path.join(tmp, "bench.mcap")], executors[0], args.seconds + 90)
    if stats is None:
        print(out[-2000:])
        print("real time: no tick statistics (the bridge did not stop cleanly)")
        return 1
    trips = out.count("damping mode") - out.count("leaving damping mode")
    latency = (f"p50 {stats['p50_ms']:.2f} ms, p99 {stats['p99_ms']:.2f} ms" if stats["p50_ms"] is not None
               else "no answered tick")
    print(f"real time, {executors[0]} executor, {args.seconds:g} s with the recorder: {stats['ticks']} ticks, "
          f"{stats['missed']} missed ({100 * stats['missed'] / max(stats['ticks'], 1):.1f} %), "
          f"watchdog trips {trips}, sensor-to-command latency {latency}; {cpu}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
