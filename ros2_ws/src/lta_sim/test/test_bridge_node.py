"""The bridge node: lockstep determinism, the real-time watchdog, bad and clipped commands, a second
commander, an injected backend, bad parameters."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from functools import partial

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from lta_msgs.msg import JointCommand, SensorState, SimGroundTruth  # noqa: E402

from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.inputs import MAX_KP  # noqa: E402
from lta_core.ros.node_runtime import READY_LINE, reliable_qos  # noqa: E402
from lta_core.ros.testing import FakeBackend, in_process, wait_until, wire  # noqa: E402
from lta_core.ros.testing import spin_until as spin_executor_until  # noqa: E402

RELIABLE = reliable_qos()


class Bridge:
    """The bridge in a subprocess, its output collected line by line."""

    def __init__(self, **params) -> None:
        args = [sys.executable, "-m", "lta_sim.bridge_node", "--ros-args"]
        for key, value in params.items():
            args += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, start_new_session=True)
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            if line.strip() == READY_LINE:
                self.ready.set()
            self.lines.append(line.rstrip())

    def wait_ready(self) -> None:
        assert self.ready.wait(60), "\n".join(self.lines)

    def wait_for_line(self, needle: str, timeout: float = 10.0) -> bool:
        return wait_until(lambda: any(needle in line for line in self.lines), timeout)

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        self.proc.wait(timeout=20)


def spin_until(node, predicate, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        rclpy.spin_once(node, timeout_sec=0.01)


def lockstep_run(ros_node, ticks: int) -> dict[float, np.ndarray]:
    """Answer every tick with the stand command; collect the base states, one per tick.

    A tick the bridge re-offers (its heartbeat, when an answer is slow) arrives twice: ticks are
    keyed by stamp, and a repeat is answered again, as the nodes do.
    """
    bridge = Bridge(mode="lockstep", speed=0.0, seed=7)
    sensors: dict[float, SensorState] = {}
    truths: dict[float, np.ndarray] = {}
    pub = ros_node.create_publisher(JointCommand, "/lta/joint_command", RELIABLE)

    def on_sensor(msg: SensorState) -> None:
        t = conversions.seconds(msg.header.stamp)
        sensors[t] = msg
        pub.publish(conversions.joint_command_msg(constants.NOMINAL_Q, constants.KP, constants.KD, t))

    subs = [ros_node.create_subscription(SensorState, "/lta/sensor_state", on_sensor, RELIABLE),
            ros_node.create_subscription(SimGroundTruth, "/lta/sim/ground_truth",
                                         lambda m: truths.setdefault(conversions.seconds(m.header.stamp),
                                                                     np.array(m.qpos)), RELIABLE)]
    try:
        bridge.wait_ready()
        spin_until(ros_node, lambda: len(truths) > ticks and len(sensors) > ticks)
    finally:
        bridge.stop()
        ros_node.destroy_publisher(pub)
        for s in subs:
            ros_node.destroy_subscription(s)
    stamps = sorted(sensors)[: ticks + 1]
    assert np.allclose(np.diff(stamps), constants.CONTROL_DT), "one control period per command"
    return truths


def test_lockstep_is_deterministic_and_advances_once_per_command(ros_node):
    first, second = lockstep_run(ros_node, 60), lockstep_run(ros_node, 60)
    # Matched by stamp: a subscriber that joins late (discovery, on a loaded machine) misses a
    # first tick's ground truth in one run but not in the other.
    common = sorted(set(first) & set(second))[:60]
    assert len(common) == 60
    assert np.array_equal(np.stack([first[t] for t in common]), np.stack([second[t] for t in common]))


def in_damping(bridge: Bridge) -> bool:
    """Whether the bridge's last watchdog line put it into damping (rather than out of it)."""
    lines = [line for line in bridge.lines if "damping mode" in line]
    return bool(lines) and "leaving damping mode" not in lines[-1]


def test_realtime_watchdog_trips_and_recovers(ros_node):
    bridge = Bridge(mode="realtime", watchdog_timeout=0.1)
    pub = ros_node.create_publisher(JointCommand, "/lta/joint_command", RELIABLE)
    commanding = threading.Event()
    done = threading.Event()

    def publish_while_commanding() -> None:  # 100 Hz, like the π_L node
        while not done.is_set():
            if commanding.is_set():
                pub.publish(conversions.joint_command_msg(constants.NOMINAL_Q, constants.KP, constants.KD, 0.0))
            time.sleep(0.01)

    def trips() -> int:
        return sum("damping mode" in line and "leaving" not in line for line in bridge.lines)

    def recoveries() -> int:
        return sum("leaving damping mode" in line for line in bridge.lines)

    publisher = threading.Thread(target=publish_while_commanding, daemon=True)
    try:
        bridge.wait_ready()
        assert bridge.wait_for_line("damping mode")  # no command yet: damping from the start
        spin_until(ros_node, lambda: pub.get_subscription_count() > 0)
        publisher.start()
        # A loaded machine can wake the publisher late enough to trip the watchdog for real, and
        # the bridge's lines arrive through a pipe: each step waits for the event, never samples.
        for _ in range(2):
            recoveries_before = recoveries()
            commanding.set()
            assert wait_until(lambda: recoveries() > recoveries_before and not in_damping(bridge)), bridge.lines
            trips_before = trips()
            commanding.clear()
            assert wait_until(lambda: trips() > trips_before and in_damping(bridge)), bridge.lines
    finally:
        done.set()
        bridge.stop()


def test_bad_joint_commands_are_rejected_and_the_robot_keeps_standing(ros_node):
    bridge = Bridge(mode="realtime", stand_without_commands=True)
    pub = ros_node.create_publisher(JointCommand, "/lta/joint_command", RELIABLE)
    truths: list[SimGroundTruth] = []
    ros_node.create_subscription(SimGroundTruth, "/lta/sim/ground_truth", truths.append, RELIABLE)
    try:
        bridge.wait_ready()
        spin_until(ros_node, lambda: pub.get_subscription_count() > 0)
        short = JointCommand(position=[0.0] * 5, kp=25.0, kd=1.0)
        nan = conversions.joint_command_msg(np.full(12, np.nan), 25.0, 1.0, 0.0)
        pub.publish(short)
        assert bridge.wait_for_line("wrong number of joint targets (5, expected 12)")
        pub.publish(nan)  # another cause: its own line, not throttled with the first
        assert bridge.wait_for_line("NaN or inf (position)")
        # The stand pose sinks for about 1.5 s after the spawn: compare heights after that.
        spin_until(ros_node, lambda: truths and conversions.seconds(truths[-1].header.stamp) > 2.0)
        truths.clear()
        spin_until(ros_node, lambda: len(truths) > 20)
        assert all(abs(t.base_height - truths[0].base_height) < 0.02 for t in truths)
        assert not any(t.fallen for t in truths)
    finally:
        bridge.stop()


def test_an_injected_backend_gets_clipped_commands_and_a_second_commander_is_reported(capfd):
    from lta_sim.bridge_node import BridgeNode

    fake = FakeBackend()
    make = partial(BridgeNode, make_backend=lambda *parameters: fake, cli_args=["--ros-args", "-p", "speed:=0.0"])
    err = []

    def logged(needle: str) -> bool:
        err.append(capfd.readouterr().err)
        return needle in "".join(err)

    with in_process(make) as (executor, probe, bridge):
        _, pub = wire(executor, probe, RELIABLE, (SimGroundTruth, "/lta/sim/ground_truth"),
                      (JointCommand, "/lta/joint_command"))
        position = constants.NOMINAL_Q.copy()
        position[2] = -9.0
        pub.publish(conversions.joint_command_msg(position, 1e6, constants.KD, 0.0))  # for tick 0
        spin_executor_until(executor, lambda: bridge.sim_time > 0.0)
        q, kp, _ = fake.steps[-1]
        assert q[0, 2] == constants.JOINT_LOWER[2] and kp[0, 0] == MAX_KP
        assert logged("clipped /lta/joint_command (published by /probe): joint target beyond its limits (FL_calf); "
                      "applied clipped")
        assert logged(f"clipped /lta/joint_command (published by /probe): gain out of range (kp = 1e+06, "
                      f"valid 0..{MAX_KP:g}); applied clipped")
        assert not logged("publishers on /lta/joint_command")
        probe.create_publisher(JointCommand, "/lta/joint_command", RELIABLE)
        spin_executor_until(executor, lambda: logged("2 publishers on /lta/joint_command (published by /probe)"))
        assert "".join(err).count("publishers on /lta/joint_command") == 1


def test_status_line_reports_speed_and_distance_on_simulated_time():
    bridge = Bridge(mode="realtime", stand_without_commands=True, status_period=1.0)
    try:
        bridge.wait_ready()
        assert bridge.wait_for_line("t = 3.0 s: ", timeout=20), bridge.lines
        status = [line for line in bridge.lines if "m/s over the last 1 s" in line]
        assert len(status) == 3 and "t = 1.0 s: " in status[0]
        assert "0.00 m/s over the last 1 s" in status[2] and "base height 0.26 m" in status[2]  # settled, standing
    finally:
        bridge.stop()


@pytest.mark.parametrize("params, needle", [
    ({"terrain": "lava"}, "unknown terrain 'lava'"),
    ({"control_rate": -1.0}, "rates must be positive"),
    ({"physics_rate": ".inf"}, "rates must be finite"),
    ({"mode": "turbo"}, "unknown mode 'turbo'"),
    ({"status_period": -1.0}, "status_period must be >= 0"),
    ({"speed": ".nan"}, "speed must be finite"),
    ({"speed": "fast"}, "speed"),
])
def test_bad_parameters_fail_at_start_with_one_line(params, needle):
    bridge = Bridge(**params)
    bridge.proc.wait(timeout=60)
    assert bridge.proc.returncode == 2
    errors = [line for line in bridge.lines if line.startswith("error:")]
    assert len(errors) == 1 and needle in errors[0], bridge.lines


def held_back_run(params: list[str], command: bool):
    """A bridge on a FakeBackend offering tick 0 (re-offered by its heartbeat for 1.1 s), then,
    with ``command``, the answer to tick 0; returns (bridge, stamps of the SensorStates, of the
    ground truths, of the Imus) seen by the probe."""
    from sensor_msgs.msg import Imu

    from lta_sim.bridge_node import BridgeNode

    make = partial(BridgeNode, make_backend=lambda *parameters: FakeBackend(),
                   cli_args=["--ros-args", *sum((["-p", p] for p in params), [])])
    with in_process(make) as (executor, probe, bridge):
        sensors, pub = wire(executor, probe, RELIABLE, (SensorState, "/lta/sensor_state"),
                            (JointCommand, "/lta/joint_command"))
        truths, imus = [], []
        probe.create_subscription(SimGroundTruth, "/lta/sim/ground_truth", truths.append, RELIABLE)
        probe.create_subscription(Imu, "/lta/imu", imus.append, RELIABLE)
        deadline = time.monotonic() + 1.1
        spin_executor_until(executor, lambda: time.monotonic() > deadline)
        if command:
            pub.publish(conversions.joint_command_msg(constants.NOMINAL_Q, constants.KP, constants.KD, 0.0))
            spin_executor_until(executor, lambda: truths and imus)
        stamps = [[conversions.seconds(m.header.stamp) for m in received] for received in (sensors, truths, imus)]
        return bridge.sim_time, *stamps


def test_tools_topics_wait_for_the_ticks_answer_and_go_out_once():
    # speed 0.01: the answer to tick 0 is in, the step waits 1 s for the speed timer.
    sim_time, sensors, truths, imus = held_back_run(["speed:=0.01"], command=True)
    assert sim_time == 0.0 and sensors.count(0.0) >= 2, "tick 0 offered and re-offered, not stepped from"
    assert truths == [0.0] and imus == [0.0], "sent on the answer, once for all the re-offers"


def test_tools_topics_go_out_before_the_next_step():
    sim_time, sensors, truths, imus = held_back_run(["speed:=0.0"], command=True)
    assert sim_time == pytest.approx(constants.CONTROL_DT) and 0.0 in sensors
    assert truths[:1] == [0.0] and imus[:1] == [0.0]


def test_a_controller_that_reads_the_ground_truth_gets_it_with_the_sensors():
    # Tick 0 goes out before the probe is matched: only re-offers arrive, each with its truth.
    _, sensors, truths, imus = held_back_run(["speed:=0.0", "truth_for_control:=true"], command=False)
    assert sensors.count(0.0) >= 2 and truths.count(0.0) == sensors.count(0.0)
    _, sensors, truths, imus = held_back_run(["speed:=0.0"], command=False)
    assert sensors.count(0.0) >= 2 and truths == [] and imus == []
