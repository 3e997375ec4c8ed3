"""The orchestrator starts nodes, relays their logs, and stops everything when one dies."""

from __future__ import annotations

import io
import subprocess
import sys
import time

import pytest

from lta_bringup.orchestrator import NodeProcess, Orchestrator
from lta_core.ros.node_runtime import FINISHED_LINE, READY_LINE


def python_node(name: str, body: str, **kw) -> NodeProcess:
    """A fake node process that keeps the orchestrator's contract: ready line, SIGINT unblocked
    once it can take it (``body`` may install a handler first: ``handler`` is run before it)."""
    code = (f"import signal, sys, time\nprint({READY_LINE!r}, flush=True)\n{kw.pop('handler', '')}\n"
            f"signal.pthread_sigmask(signal.SIG_UNBLOCK, {{signal.SIGINT}})\n{body}")
    return NodeProcess(name, [sys.executable, "-c", code], **kw)


def test_a_crashing_node_stops_the_run_with_its_name_and_code():
    out = io.StringIO()
    sleeper = python_node("sleeper", "print('hello', flush=True)\ntime.sleep(60)")
    crasher = python_node("crasher", "time.sleep(0.5)\nsys.exit(3)")
    code = Orchestrator([sleeper, crasher], out=out).run(duration_s=30)
    log = out.getvalue()
    assert code == 1
    assert "node 'crasher' exited with code 3" in log
    assert "[sleeper] hello" in log
    assert sleeper.process.poll() is not None, "the surviving node was not stopped"


def test_a_crashing_shared_process_names_the_nodes_it_hosted():
    out = io.StringIO()
    stack = python_node("stack", "time.sleep(0.3)\nsys.exit(1)", nodes=["bridge", "policy"])
    assert Orchestrator([stack], out=out).run(duration_s=30) == 1
    assert "process 'stack' (nodes bridge, policy) exited with code 1" in out.getvalue()


def bye(name: str) -> str:
    return f"signal.signal(signal.SIGINT, lambda *a: (print('bye {name}', flush=True), sys.exit(0)))"


def test_duration_ends_the_run_and_stops_nodes_last_ones_last():
    out = io.StringIO()
    first = python_node("first", "time.sleep(60)", handler=bye("first"))
    last = python_node("last", "time.sleep(60)", handler=bye("last"), stop_last=True)
    code = Orchestrator([last, first], out=out).run(duration_s=0.5)
    log = out.getvalue()
    assert code == 0
    assert log.index("bye first") < log.index("bye last")


def test_a_node_that_finished_the_run_ends_it_before_the_deadline():
    out = io.StringIO()
    worker = python_node("script", f"time.sleep(0.5)\nprint({FINISHED_LINE!r}, flush=True)\ntime.sleep(60)",
                         handler=bye("script"))
    other = python_node("recorder", "time.sleep(60)", handler=bye("recorder"), stop_last=True)
    started = time.monotonic()
    code = Orchestrator([worker, other], out=out).run(duration_s=30)
    log = out.getvalue()
    assert code == 0 and time.monotonic() - started < 20
    assert "script finished the run; stopping" in log and FINISHED_LINE not in log
    assert log.index("bye script") < log.index("bye recorder")


def test_a_node_that_never_gets_ready_times_out():
    out = io.StringIO()
    stuck = NodeProcess("stuck", [sys.executable, "-c", "import time; time.sleep(60)"])
    code = Orchestrator([stuck], out=out, ready_timeout_s=1.0).run(duration_s=5)
    assert code == 1 and "not ready after 1 s: stuck" in out.getvalue()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lta_bringup.run", *args],
                          capture_output=True, text=True, timeout=60)


def test_cli_rejects_bad_input_in_one_line_before_starting_anything(tmp_path):
    for args, needle in [
        (["sim", "--nodes", "bridge,teleportr"], "unknown node(s) teleportr"),
        (["sim", "--record", "/proc/forbidden/x.mcap"], "cannot write the recording"),
        (["sim", "--bogus"], "unrecognized arguments: --bogus"),
        (["sim", "--terrain", "lava"], "invalid choice: 'lava'"),
        (["sim", "--control-rate", "-5"], "must be > 0"),
        (["sim", "--speed", "nan"], "must be a finite number, got nan"),
        (["sim", "--speed", "-1"], "must be >= 0"),
        (["sim", "--duration", "inf"], "must be a finite number"),
        (["sim", "--physics-rate", "nan"], "must be a finite number"),
        (["sim", "--seed", "-1"], "must be an integer in 0 .. 2^63 - 1"),
        (["sim", "--until-script-end", "--teleop"], "--until-script-end needs the command script"),
    ]:
        result = run_cli(*args)
        assert result.returncode == 2, args
        assert needle in result.stderr, (args, result.stderr)
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert result.stdout == ""  # nothing started


def test_cli_rejects_a_bad_script_or_policy_file_in_one_line_before_starting_anything(tmp_path):
    files = {"nan.yaml": "- {t: 0, vx: .nan}\n", "syntax.yaml": "- t: 0\n  vx: [1\n", "corrupt.pt": "PK garbage"}
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    for args, needle in [
        (["--script", str(tmp_path / "nan.yaml")], "entry 1: vx must be finite"),
        (["--script", str(tmp_path / "syntax.yaml")], "unreadable script (while parsing"),
        (["--policy", str(tmp_path / "corrupt.pt")], "is not a π_L deployment file"),
    ]:
        result = run_cli("sim", "--no-record", *args)
        assert result.returncode == 2, args
        assert result.stderr.count("\n") == 1 and "error: " in result.stderr and needle in result.stderr, result.stderr
        assert result.stdout == ""  # nothing started


def test_cmd_vel_limits_come_from_the_policys_training_record(tmp_path, capsys):
    import json
    import shutil

    from lta_bringup.run import build_parser, command_limits, node_parameters
    from lta_policies import SHIPPED_LOCOMOTION_POLICY

    parser = build_parser()
    policy = tmp_path / "pi.pt"
    shutil.copy(SHIPPED_LOCOMOTION_POLICY, policy)
    assert command_limits(policy, parser) is None                  # no record: the scheduler's own
    assert "no training record beside" in capsys.readouterr().out
    policy.with_suffix(".json").write_text(json.dumps({"stages": [{"recipe": "robust"}]}))
    assert command_limits(policy, parser) == (2.5, 0.5, 1.0, 0.0)   # forward commands only
    assert "v_x 0 to 2.5 m/s, |v_y| 0.5 m/s" in capsys.readouterr().out
    # Shipped part-way through its command curriculum: only the ranges it had reached.
    policy.with_suffix(".json").write_text(json.dumps({"stages": [{"recipe": "robust", "command_reach": 0.8,
                                                                   "backward_fraction": 0.25}]}))
    assert command_limits(policy, parser) == pytest.approx((2.0, 0.4, 1.0, 0.5))
    assert "v_x -0.5 to 2 m/s" in (out := capsys.readouterr().out) and "recipe robust at reach 0.80" in out
    args = parser.parse_args(["sim"])
    args.command_limits = command_limits(policy, parser)
    bgs = node_parameters("bgs", args, None, ["bgs", "selector"])
    assert bgs["max_command"] == pytest.approx([2.0, 0.4, 1.0]) and bgs["max_backward"] == pytest.approx(0.5)
    args.command_limits = None
    assert not {"max_command", "max_backward"} & set(node_parameters("bgs", args, None, ["bgs"]))
    # The scheduler makes the stance-foot references the policy file says it was trained with.
    from lta_bringup.run import policy_stance_feet

    assert policy_stance_feet(policy, parser) == "ground"    # the shipped π_L's, recorded in the file
    args.stance_feet = "base"
    assert node_parameters("bgs", args, None, ["bgs"])["stance_feet"] == "base"
    # A record that cannot be read fails in one line before anything starts.
    policy.with_suffix(".json").write_text("{broken")
    result = run_cli("sim", "--no-record", "--policy", str(policy))
    # Nothing started: at most the variant line, which the file itself records.
    assert result.returncode == 2 and result.stdout in ("", "[run] π_L variant bio (recorded in the file)\n")
    assert result.stderr.count("\n") == 1 and "is not a training record" in result.stderr


def test_cli_help_explains_every_option():
    result = run_cli("--help")
    assert result.returncode == 0
    for option in ("--duration", "--record", "--no-record", "--log-level", "--nodes", "--terrain",
                   "--seed", "--mode", "--control-rate", "--physics-rate", "--script", "--selector", "--policy",
                   "--teleop", "--viewer", "--processes", "--until-script-end"):
        assert option in result.stdout


def test_process_layouts_keep_start_order_and_every_selected_node_once():
    from lta_bringup.run import PROCESS_LAYOUTS, REGISTRY, process_groups

    names = list(REGISTRY)
    assert process_groups("per-node", names) == {n: [n] for n in names}
    assert process_groups("control", names) == {
        "bridge": ["bridge"], "control": ["estimator", "bgs", "selector", "policy"],
        "script": ["script"], "recorder": ["recorder"]}
    single = process_groups("single", names)
    assert list(single) == ["stack", "recorder"] and single["stack"] == names[:-1]
    # --nodes / --no-record / --teleop drop nodes from their group; empty groups vanish.
    assert process_groups("control", ["bridge", "policy"]) == {"bridge": ["bridge"], "control": ["policy"]}
    for layout in PROCESS_LAYOUTS:
        hosted = [n for group in process_groups(layout, names).values() for n in group]
        assert sorted(hosted) == sorted(names)


def test_viewer_without_a_display_fails_with_one_clear_line(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = run_cli("sim", "--viewer")
    assert result.returncode == 2 and "no display" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_killing_a_node_of_the_real_stack_stops_it_and_leaves_a_readable_recording(tmp_path):
    import os
    import signal
    import time

    from lta_bringup.bag import read_contents

    record = tmp_path / "run.mcap"
    # One process per node, so that one node can die alone.
    run = subprocess.Popen([sys.executable, "-m", "lta_bringup.run", "sim", "--mode", "realtime",
                            "--processes", "per-node", "--record", str(record), "--duration", "120"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    for line in run.stdout:
        lines.append(line)
        if "all 7 processes ready" in line:
            break
    time.sleep(3.0)  # let it walk a little
    policy_pid = int(subprocess.run(["pgrep", "-P", str(run.pid), "-f", "lta_policies.locomotion_node"],
                                    capture_output=True, text=True).stdout.split()[0])
    os.kill(policy_pid, signal.SIGKILL)
    out = "".join(lines) + run.communicate(timeout=60)[0]
    assert run.returncode == 1
    assert "node 'policy' exited with code -9" in out
    contents = read_contents(record)
    assert contents.topics["/lta/sim/ground_truth"].count > 100  # the MCAP stays readable


def test_ctrl_c_while_a_node_still_imports_stops_it_cleanly_once_it_can():
    """SIGINT reaches a node process during its imports (it starts with SIGINT blocked) only when
    run_nodes has its handler: a clean stop, no KeyboardInterrupt traceback, no escalation."""
    import os
    import signal
    import threading
    import time

    out = io.StringIO()
    slow = NodeProcess("slow", [sys.executable, "-c", (
        "import time; time.sleep(2.0)  # the imports of torch, MuJoCo, rclpy\n"
        "from rclpy.node import Node\nfrom lta_core.ros.node_runtime import run_node\n"
        "print('exit', run_node(lambda: Node('lta_slow')), flush=True)")])
    threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()  # Ctrl-C while it sleeps
    started = time.monotonic()
    code = Orchestrator([slow], out=out).run(duration_s=30)
    log = out.getvalue()
    assert code == 0 and "interrupted; stopping" in log
    assert "Traceback" not in log and "[slow] exit 0" in log, log
    assert slow.process.returncode == 0 and time.monotonic() - started < 10, "escalated to SIGTERM"


NESTED_STOP_SIGNALS = """
import os, signal, sys
from rclpy.node import Node
from lta_core.ros.node_runtime import run_node

sent = 0

def in_stop_handler(frame) -> bool:
    handler = signal.getsignal(signal.SIGTERM)
    code = getattr(getattr(handler, "__func__", handler), "__code__", None)
    while frame is not None and frame.f_code is not code:
        frame = frame.f_back
    return frame is not None

def send_another(frame, event, arg):  # one more SIGTERM at each line the stop handler runs
    global sent
    if event == "call":
        return send_another if in_stop_handler(frame) else None
    if event == "line" and sent < 20:
        sent += 1
        os.kill(os.getpid(), signal.SIGTERM)
    return send_another

def traced_node():
    sys.settrace(send_another)
    return Node("lta_nested")

print("exit", run_node(traced_node), "after", sent, "nested signals", flush=True)
"""


TRIES_FOR_A_NESTED_SIGNAL = 12   # at one in two, all 12 miss once in 4096 runs


def test_a_stop_signal_that_lands_inside_the_stop_handler_does_not_hang_the_node():
    """A killed orchestrator's node gets SIGTERM more than once, microseconds apart: the kernel sends
    the parent-death signal each time the node passes to another of the dying parent's threads. A
    stop handler that took a lock (threading.Event.set) deadlocked when the next one landed in it."""
    # The first signal may land while the tracer itself runs: then none nests. That is about half of
    # the tries on 2 cores (8 tries by hand: 4 nested), so 3 tries would all miss in about one run
    # in 8 (a fresh-clone CI run did).
    for _ in range(TRIES_FOR_A_NESTED_SIGNAL):
        child = subprocess.Popen([sys.executable, "-c", NESTED_STOP_SIGNALS], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True)
        try:
            for line in child.stdout:
                if READY_LINE in line:
                    break
            child.terminate()
            out = child.communicate(timeout=20)[0]
        finally:
            if child.poll() is None:
                child.kill()
                child.communicate()
                pytest.fail("the node hung in its stop handler")
        assert child.returncode == 0 and "exit 0 after" in out, out
        if "after 0 nested" not in out:
            return
    pytest.fail(f"no signal landed inside the stop handler in {TRIES_FOR_A_NESTED_SIGNAL} tries")


def start_stack(record) -> tuple[subprocess.Popen, list[str], list[int]]:
    """The bridge and the recorder through the CLI, until ready: (process, its lines, node PIDs)."""
    run = subprocess.Popen([sys.executable, "-m", "lta_bringup.run", "sim", "--nodes", "bridge,recorder",
                            "--record", str(record), "--duration", "60"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    for line in run.stdout:
        lines.append(line)
        if "all 2 processes ready" in line:
            break
    pids = [int(pid) for pid in subprocess.run(["pgrep", "-P", str(run.pid)], capture_output=True,
                                               text=True).stdout.split()]
    assert len(pids) == 2, lines
    return run, lines, pids


def finished_message_count(record) -> int:
    """Messages in the MCAP's summary, which only a recorder that finished the file writes."""
    from mcap.reader import make_reader

    with open(record, "rb") as stream:
        return make_reader(stream).get_summary().statistics.message_count


def test_any_number_of_ctrl_c_ends_in_one_clean_stop(tmp_path):
    import signal
    import time

    record = tmp_path / "run.mcap"
    run, lines, _ = start_stack(record)
    time.sleep(1.0)
    for _ in range(3):  # the second came 0.3 s after the first, inside stop()
        run.send_signal(signal.SIGINT)
        time.sleep(0.3)
    out = "".join(lines) + run.communicate(timeout=60)[0]
    assert run.returncode == 0, out
    assert "Traceback" not in out and out.count("interrupted; stopping") == 1, out
    assert "already stopping" in out
    assert finished_message_count(record) > 0


def test_node_processes_die_with_a_killed_orchestrator(tmp_path):
    import os
    import time

    from lta_core.ros.testing import wait_until

    record = tmp_path / "run.mcap"
    run, _, pids = start_stack(record)
    time.sleep(1.0)
    run.kill()
    run.wait(timeout=10)

    def gone(pid: int) -> bool:  # exited, or a zombie nobody reaps yet
        try:
            return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] == "Z"
        except FileNotFoundError:
            return True

    def described(pid: int) -> str:  # what a process that stayed was doing, for the failure message
        try:
            state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
            wchan = open(f"/proc/{pid}/wchan").read()
            cmdline = open(f"/proc/{pid}/cmdline").read().replace("\0", " ")[:200]
            return f"{pid} state {state} waiting in {wchan or '?'}: {cmdline}"
        except OSError:
            return f"{pid} gone"

    try:
        assert wait_until(lambda: all(gone(pid) for pid in pids), timeout=15), \
            "orphaned node processes: " + "; ".join(described(pid) for pid in pids if not gone(pid))
    finally:
        for pid in pids:
            if not gone(pid):
                os.kill(pid, 9)
    assert finished_message_count(record) > 0  # the recorder stopped cleanly, on SIGTERM
