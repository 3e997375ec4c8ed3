"""The gait selector's ``learned`` selector (π_G in the stack), run in-process with a hand-made π_G:
its choice from o_G(t) is the gait of tick t + 1 (GaitEnv's order), v̇_cmd is the step between
the ticks' commands, lockstep waits for the tick's GaitReference, the override and the stand hold
win, and bad π_G files are refused in one line (the node, and ``run`` before any node starts)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from lta_msgs.msg import GaitCommand, GaitReference, RobotState  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_bgs.gaits import BOUND, HOP, LIMP, NUM_GAITS, RUN, STAND, TROT  # noqa: E402
from lta_policies.gait_observation import GAIT_OBS_DIM, DeployedGaitChoice, gait_observation_terms  # noqa: E402
from lta_policies.gait_selector_node import RELIABLE, GaitSelectorNode  # noqa: E402
from lta_policies.policy_file import load_gait_policy_file  # noqa: E402
from lta_policies.testing import hide_shipped_gait_policy, write_linear_gait_policy  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.node_runtime import NodeConfigError  # noqa: E402
from lta_core.ros.testing import in_process, offer, spin_for, spin_until, standing_state, wire  # noqa: E402

COLUMN = {name: columns.start for name, columns in gait_observation_terms()}
V_X, V_DOT_X, LAST_HOP = COLUMN["v_cmd"], COLUMN["v_dot_cmd"], COLUMN["last_gait"] + HOP
DT_NS = int(round(constants.CONTROL_DT * 1e9))


def rule_pi_g(path):
    """Logits: stand 1 − 20 v_x, trot 0, run 10 v_x − 12 (stand below 0.05 m/s, run above 1.2),
    bound 0.1 v̇_x − 2 (a sharp acceleration), limp 5 after a hop was asked for; the rest −100."""
    weight, bias = np.zeros((NUM_GAITS, GAIT_OBS_DIM)), np.full(NUM_GAITS, -100.0)
    weight[STAND, V_X], bias[STAND] = -20.0, 1.0
    bias[TROT] = 0.0
    weight[RUN, V_X], bias[RUN] = 10.0, -12.0
    weight[BOUND, V_DOT_X], bias[BOUND] = 0.1, -2.0
    weight[LIMP, LAST_HOP], bias[LIMP] = 105.0, -100.0
    return write_linear_gait_policy(path, weight, bias)


def learned_selector(path, wait: bool = True):
    return lambda: GaitSelectorNode(parameter_overrides=[
        Parameter("selector", value="learned"), Parameter("gait_policy", value=str(path)),
        Parameter("wait_for_gait_reference", value=wait)])


def reference(k: int) -> GaitReference:
    msg = GaitReference(contact_ref=[True] * 4, omega_stab=1.0)
    msg.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
    return msg


class Stack:
    """The selector with the scheduler's part played by hand: tick k's RobotState in, its
    GaitCommand out, then its GaitReference."""

    def __init__(self, executor, probe, selector) -> None:
        self.executor, self.selector = executor, selector
        (self.got, self.pub_state, self.pub_ref, self.pub_cmd, self.pub_override,
         self.pub_clock) = wire(executor, probe, RELIABLE, (GaitCommand, "/lta/gait_command"),
                                (RobotState, "/lta/robot_state"), (GaitReference, "/lta/gait_reference"),
                                (Twist, "/cmd_vel"), (GaitCommand, "/lta/gait_override"), (Clock, "/clock"))

    def command(self, v_x: float) -> None:
        self.pub_cmd.publish(conversions.twist_msg(v_x, 0.0, 0.0))
        spin_until(self.executor, lambda: self.selector.command.latest[0] == v_x)

    def override(self, gait: int) -> None:
        self.pub_override.publish(GaitCommand(gait=gait))
        held = None if gait == GaitCommand.AUTO else gait
        spin_until(self.executor, lambda: self.selector.override == held)

    def tick(self, k: int, v_x: float, valid: bool = True, ref: GaitReference | None = None) -> GaitCommand:
        self.command(v_x)
        offer(self.executor, self.pub_clock, k, self.selector)
        state = standing_state(k)
        state.valid = valid
        self.pub_state.publish(state)
        spin_until(self.executor, lambda: len(self.got) > k)
        self.pub_ref.publish(reference(k) if ref is None else ref)
        spin_until(self.executor, lambda: self.selector.learned.pending is None)
        return self.got[k]


def test_the_choice_from_tick_t_is_the_gait_of_tick_t_plus_1(tmp_path):
    """Hand-checked with rule_pi_g: v̇_x is 60 m/s² on tick 2 (0 -> 0.6 in one tick), so o_G(2)
    gives bound, the gait of tick 3; 80 m/s² on tick 5 (bound on 6); run on 7; stand on 8."""
    commands = [0.0, 0.0, 0.6, 0.6, 0.6, 1.4, 1.4, 0.0, 0.0]
    with in_process(learned_selector(rule_pi_g(tmp_path / "pi_G.pt"))) as (executor, probe, selector):
        stack = Stack(executor, probe, selector)
        answers = [stack.tick(k, v_x) for k, v_x in enumerate(commands)]
        assert [a.gait for a in answers] == [STAND, STAND, STAND, BOUND, TROT, TROT, BOUND, RUN, STAND]
        assert all(a.source == GaitCommand.SOURCE_POLICY for a in answers)
        assert [a.velocity_command[0] for a in answers] == commands

        # A re-offered tick is answered again, the same; lockstep: tick 10 waits for GaitReference(9).
        k = len(commands)
        stack.command(0.6)
        offer(executor, stack.pub_clock, k, selector)
        stack.pub_state.publish(standing_state(k))
        spin_until(executor, lambda: len(stack.got) > k)
        assert stack.got[k].gait == STAND                 # from o_G(8): v_x 0, v̇_x 0
        stack.pub_state.publish(standing_state(k))
        spin_until(executor, lambda: len(stack.got) > k + 1)
        assert stack.got[k + 1] == stack.got[k]
        offer(executor, stack.pub_clock, k + 1, selector)
        stack.pub_state.publish(standing_state(k + 1))
        spin_for(executor, 20)
        assert len(stack.got) == k + 2 and selector.held is not None
        stack.pub_ref.publish(reference(k))
        spin_until(executor, lambda: len(stack.got) > k + 2)
        assert stack.got[k + 2].gait == BOUND             # from o_G(9): 0 -> 0.6 in one tick
        assert stack.got[k + 2].header.stamp == conversions.stamp((k + 1) * constants.CONTROL_DT)


def test_without_the_lockstep_wait_the_latest_choice_answers_at_once(tmp_path):
    with in_process(learned_selector(rule_pi_g(tmp_path / "pi_G.pt"), wait=False)) as (executor, probe, selector):
        stack = Stack(executor, probe, selector)
        assert stack.tick(0, 0.6).gait == STAND
        for k in (1, 2):             # no GaitReference(1): tick 2 is answered without it
            offer(executor, stack.pub_clock, k, selector)
            stack.pub_state.publish(standing_state(k))
            spin_until(executor, lambda: len(stack.got) > k)
        assert [g.gait for g in stack.got] == [STAND, TROT, TROT] and selector.held is None


def test_the_override_wins_and_is_the_last_gait_pi_G_sees(tmp_path):
    with in_process(learned_selector(rule_pi_g(tmp_path / "pi_G.pt"))) as (executor, probe, selector):
        stack = Stack(executor, probe, selector)
        got = [stack.tick(0, 0.6), stack.tick(1, 0.6)]
        stack.override(HOP)
        got += [stack.tick(2, 0.6), stack.tick(3, 0.6)]
        stack.override(GaitCommand.AUTO)
        got += [stack.tick(4, 0.6), stack.tick(5, 0.6)]
        # o_G(3) holds Γ* = hop, the gait asked of the scheduler on tick 3, so π_G chose limp.
        assert [g.gait for g in got] == [STAND, TROT, HOP, HOP, LIMP, TROT]
        assert [g.source for g in got][2:4] == [GaitCommand.SOURCE_OVERRIDE] * 2


def test_a_lost_estimate_holds_stand_over_pi_G(tmp_path):
    with in_process(learned_selector(rule_pi_g(tmp_path / "pi_G.pt"))) as (executor, probe, selector):
        stack = Stack(executor, probe, selector)
        valid = [False, True, True, False, False, True]      # start-up, valid, lost, back
        got = [stack.tick(k, 0.6, v) for k, v in enumerate(valid)]
        assert [g.gait for g in got] == [STAND, TROT, TROT, STAND, STAND, TROT]
        assert [g.source for g in got][3:5] == [GaitCommand.SOURCE_RULE] * 2


def test_a_non_finite_observation_keeps_the_choice_and_the_tick_is_answered(tmp_path):
    bad = reference(1)
    bad.omega_stab = float("nan")
    with in_process(learned_selector(rule_pi_g(tmp_path / "pi_G.pt"))) as (executor, probe, selector):
        stack = Stack(executor, probe, selector)
        got = [stack.tick(0, 0.6), stack.tick(1, 1.4, ref=bad), stack.tick(2, 1.4)]
        # o_G(1) (v̇_x 80: bound) is not finite: tick 2 keeps o_G(0)'s trot.
        assert [g.gait for g in got] == [STAND, TROT, TROT]


def test_the_core_chooses_every_policy_ratio_ticks_and_differences_the_commands(tmp_path):
    actor, ratio = load_gait_policy_file(rule_pi_g(tmp_path / "pi_G.pt"))
    assert ratio == 1
    core = DeployedGaitChoice(actor, 2, DT_NS)
    s, beta = np.zeros(50), np.zeros(10)
    chosen, v_dot = [], []
    for k, v_x in enumerate([0.6, 0.6, 1.4, 1.4, 1.4]):
        assert not core.waiting_for(k * DT_NS)
        v_dot.append(core.answered(k * DT_NS, s, [v_x, 0.0, 0.0], core.gait)[0])
        assert core.waiting_for((k + 1) * DT_NS)
        chosen.append(core.observe(k * DT_NS, beta))
        assert core.observe(k * DT_NS, beta) is None      # a re-offered reference chooses nothing
    assert v_dot == pytest.approx([0.0, 0.0, 80.0, 0.0, 0.0])
    assert chosen == [TROT, None, BOUND, None, RUN]       # ticks 0, 2, 4; v̇_x (1.4 - 0.6) / 0.01 on 2
    core.new_episode()
    assert core.gait == STAND and np.array_equal(core.answered(7 * DT_NS, s, [0.5, 0, 0], STAND), np.zeros(3))


def test_a_runs_own_actor_takes_its_ratio_and_variant_from_the_runs_config(tmp_path):
    from lta_policies.evaluate_gait import load_policy_spec

    run = tmp_path / "gait_cot_run"
    run.mkdir()
    rule_pi_g(run / "actor.pt")
    (run / "config.json").write_text(json.dumps({"policy": "gait", "settings": {"variant": "cot", "policy_ratio": 5}}))
    assert load_gait_policy_file(run / "actor.pt")[1] == 5
    spec = load_policy_spec(str(run / "actor.pt"))
    assert (spec.name, spec.ratio) == ("cot", 5)
    (run / "config.json").write_text(json.dumps({"policy": "locomotion", "settings": {}}))   # not a π_G run's
    assert load_gait_policy_file(run / "actor.pt")[1] == 1
    (run / "config.json").write_text("{ not json")
    with pytest.raises(ValueError, match="config.json is not a π_G record"):
        load_gait_policy_file(run / "actor.pt")


def test_run_checks_the_default_pi_G_before_starting_anything(tmp_path, monkeypatch, capsys):
    from lta_bringup import run

    hide_shipped_gait_policy(monkeypatch, tmp_path)
    parser = run.build_parser()
    args = parser.parse_args(["sim", "--no-record", "--selector", "learned"])
    with pytest.raises(SystemExit):
        run.check_input_files(args, run.selected_nodes(args, parser), parser)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no trained π_G at" in err and "train gait --variant uni" in err


# --- bad π_G files ---------------------------------------------------------------------------------
def bad_files(tmp_path) -> list[tuple[str, str]]:
    (tmp_path / "corrupt.pt").write_text("PK garbage")
    write_linear_gait_policy(tmp_path / "small.pt", np.zeros((NUM_GAITS, GAIT_OBS_DIM - 1)), np.zeros(NUM_GAITS), GAIT_OBS_DIM - 1)
    rule_pi_g(tmp_path / "ratio.pt")
    (tmp_path / "ratio.json").write_text(json.dumps({"settings": {"policy_ratio": 0}}))
    return [(str(tmp_path / "corrupt.pt"), "is not a π_G deployment file"),
            (str(tmp_path / "small.pt"), f"takes {GAIT_OBS_DIM - 1} inputs; o_G has {GAIT_OBS_DIM}"),
            (str(tmp_path / "ratio.pt"), "settings.policy_ratio must be an integer >= 1, got 0")]


def test_the_node_refuses_a_missing_corrupt_or_wrong_size_pi_G(tmp_path, monkeypatch):
    hide_shipped_gait_policy(monkeypatch, tmp_path)
    cases = [(None, "no trained π_G at .*pi_G_uni.pt .*train gait --variant uni"),
             (str(tmp_path / "none.pt"), "no π_G file"), *bad_files(tmp_path)]
    for path, needle in cases:
        overrides = [Parameter("selector", value="learned"),
                     *([Parameter("gait_policy", value=path)] if path else [])]
        rclpy.init()
        try:
            with pytest.raises(NodeConfigError, match=needle) as error:
                GaitSelectorNode(parameter_overrides=overrides)
            assert "\n" not in str(error.value)
        finally:
            rclpy.try_shutdown()


def test_run_refuses_a_bad_pi_G_in_one_line_before_starting_anything(tmp_path):
    cases = [(["--gait-policy", str(tmp_path / "none.pt")], "--gait-policy: no such file"),
             *((["--gait-policy", path], needle) for path, needle in bad_files(tmp_path))]
    for args, needle in cases:
        result = subprocess.run([sys.executable, "-m", "lta_bringup.run", "sim", "--no-record", "--selector",
                                 "learned", *args], capture_output=True, text=True, timeout=60)
        assert result.returncode == 2, (args, result.stderr)
        assert result.stderr.count("\n") == 1 and "error: " in result.stderr and needle in result.stderr, result.stderr
        assert result.stdout == ""   # nothing started
