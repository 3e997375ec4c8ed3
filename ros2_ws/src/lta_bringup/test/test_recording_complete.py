"""Recordings lose nothing (issue 16 item 5): every tick of a --speed 0 run is in its MCAP, and a
second stack on the same ROS domain is refused."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections import Counter

import pytest

from lta_bringup.bag import RecordStream
from lta_bringup.domain import stack_nodes
from lta_bringup.record_gate import PublisherView, unmatched
from lta_bringup.recorded_bridge import recorder_keeps_up

MS = 10**6
# What the bridge publishes at each tick it offers, and what the chain answers for it.
OFFERED = ("/clock", "/lta/sensor_state", "/lta/imu", "/lta/joint_states", "/lta/sim/ground_truth")
ANSWERED = ("/lta/robot_state", "/lta/gait_command", "/lta/gait_reference", "/lta/joint_command")


def test_the_bridge_steps_only_within_the_lag_of_what_the_recorder_wrote():
    dt = 10 * MS
    assert not recorder_keeps_up(None, 0, dt)  # tick 0 waits until the recorder has a /clock
    assert recorder_keeps_up(0, 0, dt, lag_ticks=0)
    assert recorder_keeps_up(80 * MS, 100 * MS, dt, lag_ticks=2)  # 2 ticks behind: may step
    assert not recorder_keeps_up(70 * MS, 100 * MS, dt, lag_ticks=2)  # 3 behind: waits
    assert recorder_keeps_up(80 * MS - 4 * MS, 100 * MS, dt, lag_ticks=2)  # summed-time jitter < dt / 2


def test_a_publisher_counts_as_recorded_once_the_recorder_is_in_the_graph_and_matched():
    views = [
        PublisherView("/lta/imu", matched=2, subscribers=2, recorder_subscribes=True),
        PublisherView("/lta/sensor_state", matched=1, subscribers=2, recorder_subscribes=True),  # DDS behind
        PublisherView("/clock", matched=5, subscribers=5, recorder_subscribes=False),  # no recorder yet
        PublisherView("/rosout", matched=0, subscribers=0, recorder_subscribes=False),  # not recorded
        PublisherView("/lta/recorder/progress", matched=0, subscribers=1, recorder_subscribes=False),  # its own
    ]
    assert unmatched(views) == ["/clock", "/lta/sensor_state"]


def test_a_stack_is_its_bridge_or_its_recorder():
    graph = [("lta_teleop", "/"), ("lta_bridge", "/"), ("lta_stack_probe", "/"), ("lta_recorder", "/robot2"),
             ("lta_estimator", "/")]
    assert stack_nodes(graph) == ["/lta_bridge", "/robot2/lta_recorder"]
    assert stack_nodes([("lta_teleop", "/")]) == []


def ticks_by_topic(path) -> dict[str, Counter]:
    counts: dict[str, Counter] = {}
    for channel, _, msg in RecordStream(path).decoded():
        stamp = msg.clock if channel.topic == "/clock" else getattr(getattr(msg, "header", None), "stamp", None)
        if stamp is not None:
            counts.setdefault(channel.topic, Counter())[round((stamp.sec + stamp.nanosec * 1e-9) * 100)] += 1
    return counts


def run_sim(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lta_bringup.run", "sim", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_a_scripted_run_can_end_with_its_script_in_simulated_time(tmp_path):
    script, path = tmp_path / "short.yaml", tmp_path / "run.mcap"
    script.write_text("- {t: 0.0, vx: 0.0, gait: auto}\n- {t: 1.0, vx: 0.4}\n- {t: 3.0}\n")
    result = run_sim("--speed", "0", "--until-script-end", "--script", str(script), "--record", str(path))
    assert result.returncode == 0, result.stdout[-3000:]
    assert "script ended at t = 3 s of simulated time" in result.stdout
    assert "finished the run; stopping" in result.stdout
    last = max(ticks_by_topic(path)["/clock"]) / 100
    # It stops at the script's end, give or take the ticks the chain runs while the stop goes round.
    assert 3.0 <= last < 3.5, last


def test_at_speed_0_every_tick_of_every_topic_is_recorded(tmp_path):
    path = tmp_path / "run.mcap"
    result = run_sim("--speed", "0", "--duration", "5", "--record", str(path))
    assert result.returncode == 0, result.stdout[-3000:]
    ticks = int(re.search(r"tick stats: (\d+) ticks", result.stdout).group(1))
    assert ticks > 300  # the stack walked a few seconds of simulated time
    counts = ticks_by_topic(path)
    clock = counts["/clock"]
    # The bridge offered ticks 0 .. ticks; the stop may come before the chain answered the last.
    assert set(clock) == set(range(ticks + 1))
    for topic in OFFERED + ANSWERED:
        got = counts[topic]
        want = set(range(ticks + 1)) if topic in OFFERED else set(range(ticks))
        assert want <= set(got) <= set(range(ticks + 1)), f"{topic}: ticks {sorted(want - set(got))[:10]} lost"
        # More than once only where the bridge re-offered the tick (its heartbeat, answered again).
        again = {t for t, n in got.items() if n > clock[t]}
        assert again <= {0}, f"{topic}: ticks {sorted(again)[:10]} recorded more often than offered"


def test_a_second_stack_on_the_same_domain_is_refused_in_one_line(tmp_path):
    first = subprocess.Popen([sys.executable, "-m", "lta_bringup.run", "sim", "--nodes", "bridge", "--no-record",
                              "--duration", "40"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        for line in first.stdout:
            if "processes ready" in line:
                break
            assert time.monotonic() < deadline, "the first stack never got ready"
        second = run_sim("--nodes", "bridge,recorder", "--record", str(tmp_path / "second.mcap"), "--duration", "5")
        assert second.returncode == 2, second.stdout
        errors = [line for line in second.stdout.splitlines() if "error" in line]
        assert len(errors) == 1 and "another LTA stack runs on ROS_DOMAIN_ID" in errors[0], second.stdout
        assert "/lta_bridge" in errors[0] and "--share-domain" in errors[0]
        assert "tick stats" not in second.stdout  # no node of the second stack was built
    finally:
        first.terminate()
        first.communicate(timeout=30)


@pytest.mark.parametrize("args", [["--help"]])
def test_help_names_the_share_domain_option(args):
    assert "--share-domain" in run_sim(*args, timeout=30).stdout
