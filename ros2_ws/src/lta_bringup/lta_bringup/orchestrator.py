"""Starts node processes, waits until each is ready, relays their logs, stops them together.

ROS-free process supervision used by ``lta_bringup.run``: each node is its own process; its
output lines are prefixed with its name; the run ends on Ctrl-C (or SIGTERM), at the deadline,
when a node says its work is done (``FINISHED_LINE``), or as soon as any node exits, and then every process is stopped (SIGINT, then SIGTERM, then
SIGKILL). However often Ctrl-C comes, the stop runs once, to its end.

The contract with a node process (``lta_core.ros.node_runtime.run_nodes`` keeps it): it starts with
SIGINT blocked and unblocks it once its handler is in place, so a Ctrl-C during its imports is a
clean stop, not a KeyboardInterrupt traceback; and it dies with the orchestrator, however the
orchestrator dies (``PARENT_PID_ENV``). With a ``check`` (``lta_bringup.run``'s look for another
stack on the ROS domain), its processes are held (``node_group --hold``): they import, then wait
for the release line on stdin while the check runs; a check that fails ends their input instead,
and they exit before they have built a node.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from lta_bringup.node_group import RELEASE
from lta_core.ros.node_runtime import DISCOVERY_ENV, FINISHED_LINE, PARENT_PID_ENV, READY_LINE

STOP_GRACE_S = 10.0
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C; `kill` and CI time-outs
REFUSED = 2  # the exit code when the check refused the start: no node was built


@dataclass
class NodeProcess:
    """One node process to run: its name in logs, the command, whether it is stopped last, and
    the nodes it hosts when more than one (their log lines then name the node)."""

    name: str
    command: list[str]
    stop_last: bool = False  # e.g. the recorder, so it hears the others' last messages
    nodes: list[str] = field(default_factory=list)
    process: subprocess.Popen | None = None
    ready: threading.Event = field(default_factory=threading.Event)

    @property
    def shared(self) -> bool:
        return len(self.nodes) > 1

    @property
    def label(self) -> str:
        """The name, with the hosted nodes when the process is shared."""
        return f"{self.name} ({', '.join(self.nodes)})" if self.shared else self.name


class NodeDied(RuntimeError):
    def __init__(self, node: NodeProcess, code: int) -> None:
        what = f"process '{node.name}' (nodes {', '.join(node.nodes)})" if node.shared else f"node '{node.name}'"
        super().__init__(f"{what} exited with code {code}")
        self.name, self.code = node.name, code


class Interrupted(Exception):
    """A stop signal came: raised by the orchestrator's own loops, never inside the handler, so
    no half-done Popen or stop is ever cut short."""


class Orchestrator:
    def __init__(self, nodes: list[NodeProcess], out=None, ready_timeout_s: float = 60.0,
                 check: Callable[[], str | None] | None = None) -> None:
        self.nodes = nodes
        self.check = check  # run while the processes are held: None to go on, or why not
        self.out = out or sys.stdout
        self.ready_timeout_s = ready_timeout_s
        self.print_lock = threading.Lock()
        self.width = max(len(n.name) for n in nodes)
        self.stop_requests = 0  # stop signals received (the handler only counts)
        self.stop_requests_answered = 0  # those the log has acknowledged during the stop
        self.finished_by: str | None = None  # the process that said the run's work is done

    def _on_stop_signal(self, signum, frame) -> None:
        self.stop_requests += 1  # no printing here: the signal may land while print_lock is held

    def check_interrupted(self) -> None:
        if self.stop_requests:
            raise Interrupted

    def log(self, name: str, line: str) -> None:
        with self.print_lock:
            print(f"[{name:<{self.width}}] {line}", file=self.out, flush=True)

    def _relay(self, node: NodeProcess) -> None:
        for raw in node.process.stdout:
            line = raw.rstrip("\n")
            if line == READY_LINE:
                node.ready.set()
                continue
            if line == FINISHED_LINE:
                self.finished_by = self.finished_by or node.name
                continue
            self.log(node.name, line)

    def start(self) -> None:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        # Lines are already prefixed with the node's name: keep severity and message only.
        env.setdefault("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] {message}")
        for key, value in DISCOVERY_ENV.items():
            env.setdefault(key, value)
        env[PARENT_PID_ENV] = str(os.getpid())
        for node in self.nodes:
            self.check_interrupted()
            own_env = dict(env)
            if node.shared:
                own_env["RCUTILS_CONSOLE_OUTPUT_FORMAT"] = "[{severity}] [{name}] {message}"
            # A session of its own: a terminal's Ctrl-C reaches only us, and we stop the nodes in
            # order. SIGINT blocked across the fork stays blocked in the child until it can
            # handle it (the module contract above).
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                node.process = subprocess.Popen(
                    node.command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                    stdin=subprocess.PIPE if self.check else None,
                    env=own_env, start_new_session=True, bufsize=1,
                )
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            threading.Thread(target=self._relay, args=(node,), daemon=True).start()

    def release(self, go: bool) -> None:
        """End the hold of every process: the release line, or (go False) only the end of input."""
        for node in self.nodes:
            try:
                if go:
                    node.process.stdin.write(RELEASE + "\n")
                node.process.stdin.close()
            except OSError:  # it died already; check_alive will say so
                pass

    def check_alive(self) -> None:
        for node in self.nodes:
            code = node.process.poll()
            if code is not None:
                raise NodeDied(node, code)

    def wait_ready(self) -> None:
        deadline = time.monotonic() + self.ready_timeout_s
        while not all(n.ready.is_set() for n in self.nodes):
            self.check_interrupted()
            self.check_alive()
            if time.monotonic() > deadline:
                late = ", ".join(n.name for n in self.nodes if not n.ready.is_set())
                raise TimeoutError(f"not ready after {self.ready_timeout_s:.0f} s: {late}")
            time.sleep(0.05)

    def supervise(self, duration_s: float | None) -> None:
        """Return at the deadline (None: run until Ctrl-C) or when a node finished the run;
        raise NodeDied if a node exits."""
        deadline = None if duration_s is None else time.monotonic() + duration_s
        while (deadline is None or time.monotonic() < deadline) and self.finished_by is None:
            self.check_interrupted()
            self.check_alive()
            time.sleep(0.05)

    def cpu_report(self, wall_s: float) -> str:
        """Each node's CPU time as a share of one core over the run (Linux /proc)."""
        tick = os.sysconf("SC_CLK_TCK")
        shares = []
        for node in self.nodes:
            try:
                fields = open(f"/proc/{node.process.pid}/stat").read().rsplit(")", 1)[1].split()
                cpu_s = (int(fields[11]) + int(fields[12])) / tick  # utime + stime
                shares.append(f"{node.name} {100 * cpu_s / wall_s:.0f} %")
            except (OSError, IndexError, ValueError):
                shares.append(f"{node.name} ?")
        return "cpu (share of one core): " + ", ".join(shares)

    def stop(self) -> None:
        self.stop_requests_answered = self.stop_requests
        first = [n for n in self.nodes if not n.stop_last]
        last = [n for n in self.nodes if n.stop_last]
        for group in (first, last):
            self._stop_group(group)

    def _stop_group(self, group: list[NodeProcess]) -> None:
        running = [n for n in group if n.process and n.process.poll() is None]
        for sig, grace in ((signal.SIGINT, STOP_GRACE_S), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            for node in running:
                try:
                    os.killpg(node.process.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace
            while running and time.monotonic() < deadline:
                running = [n for n in running if n.process.poll() is None]
                if self.stop_requests > self.stop_requests_answered:
                    self.stop_requests_answered = self.stop_requests
                    self.log("run", "already stopping; waiting for the nodes to finish")
                time.sleep(0.02)
            if not running:
                return
            names = ", ".join(n.name for n in running)
            self.log("run", f"{names} still running after {sig.name}; escalating")

    def run(self, duration_s: float | None) -> int:
        """Start, wait for readiness, supervise, stop. Returns the process exit code.

        Must run in the main thread: it handles SIGINT and SIGTERM itself until it returns.
        """
        previous = {sig: signal.signal(sig, self._on_stop_signal) for sig in STOP_SIGNALS}
        try:
            return self._run(duration_s)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _run(self, duration_s: float | None) -> int:
        try:
            self.start()
            if self.check:
                problem = self.check()
                self.release(go=problem is None)
                if problem is not None:
                    self.log("run", f"error: {problem}")
                    return REFUSED
            self.wait_ready()
            self.log("run", f"all {len(self.nodes)} processes ready: {', '.join(n.label for n in self.nodes)}")
            started = time.monotonic()
            try:
                self.supervise(duration_s)
            finally:
                self.log("run", self.cpu_report(time.monotonic() - started))
            if self.finished_by is not None:
                self.log("run", f"{self.finished_by} finished the run; stopping")
            else:
                self.log("run", f"duration of {duration_s:g} s reached; stopping")
            return 0
        except Interrupted:
            self.log("run", "interrupted; stopping")
            return 0
        except NodeDied as died:
            self.log("run", f"error: {died}; stopping the others")
            return 1
        except TimeoutError as error:
            self.log("run", f"error: {error}; stopping")
            return 1
        finally:
            self.stop()
