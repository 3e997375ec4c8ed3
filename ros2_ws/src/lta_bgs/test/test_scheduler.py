"""The batched scheduler: contact schedules, transitions, footholds, batching, validation."""

import re

import numpy as np
import pytest
from lta_core import constants

from lta_bgs import gaits
from lta_bgs.footholds import NOMINAL_FOOT_XY, raibert_offset, smoothstep, swing_height
from lta_bgs.gaits import AMBLE, BOUND, DUTY, NUM_GAITS, OFFSETS, PERIOD, RUN, STAND, TROT
from lta_bgs.scheduler import BGSParams, GaitScheduler

DT = constants.CONTROL_DT
Z_NOM = constants.NOMINAL_BASE_HEIGHT
# Limits wide enough that the Froude-2 command (2.8 m/s) is not clamped.
WIDE = BGSParams(max_command=(10.0, 10.0, 10.0))


def speed_for_froude(froude: float) -> float:
    return float(np.sqrt(froude * constants.GRAVITY * constants.LEG_LENGTH))


def step(scheduler, gait, v_cmd=(0.0, 0.0, 0.0), v_body=None, omega=(0.0, 0.0, 0.0), z=Z_NOM):
    v_cmd = np.asarray(v_cmd, dtype=float)
    return scheduler.step(v_cmd, gait, v_cmd if v_body is None else v_body, omega, z)


def kappa_ticks(g0: int, g1: int, speed: float, params=WIDE) -> int:
    """Ticks with kappa set for a transition g0 -> g1 requested at ``speed``."""
    scheduler = GaitScheduler(1, DT, params)
    scheduler.reset(gait=g0)
    ticks = 0
    for _ in range(200):
        out = step(scheduler, g1, (speed, 0.0, 0.0))
        if not out.in_transition[0]:
            assert out.gait[0] == g1
            return ticks
        ticks += 1
    raise AssertionError(f"transition {g0} -> {g1} did not end")


# --- contact schedule -------------------------------------------------------------------------

@pytest.mark.parametrize("gait", range(NUM_GAITS))
def test_one_cycle_has_the_duty_factor_and_the_table_offsets(gait):
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=gait)
    cycle = int(round(PERIOD[gait] / DT))
    outs = [step(scheduler, gait) for _ in range(cycle)]
    phase = np.array([o.phase[0] for o in outs])
    contact = np.array([o.contact_ref[0] for o in outs])
    assert ((phase >= 0.0) & (phase < 1.0)).all()
    np.testing.assert_array_equal(contact, phase < DUTY[gait])
    assert np.all(np.abs(contact.sum(axis=0) - DUTY[gait] * cycle) <= 1.0)
    np.testing.assert_allclose(phase[0], OFFSETS[gait])     # clock starts at 0 after reset
    relative = (phase - phase[:, :1]) % 1.0
    expected = (OFFSETS[gait] - OFFSETS[gait][0]) % 1.0
    wrapped = np.minimum(np.abs(relative - expected), 1.0 - np.abs(relative - expected))
    assert wrapped.max() < 1e-9
    assert not any(o.in_transition[0] for o in outs)


def test_settled_stand_holds_the_clock_and_the_nominal_feet():
    scheduler = GaitScheduler(2, DT)
    for _ in range(30):
        out = step(scheduler, STAND, (0.5, 0.0, 0.3), v_body=(0.1, 0.0, 0.0))
    assert out.contact_ref.all() and (out.phase == 0.0).all() and (out.p_z == 0.0).all()
    np.testing.assert_array_equal(np.stack([out.p_x, out.p_y], axis=-1)[0], NOMINAL_FOOT_XY)


def test_a_stand_asked_for_at_speed_trots_in_place_until_the_robot_has_slowed():
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=RUN)
    limit = scheduler.params.stand_entry_speed
    # Still at 1.5 m/s: the stop is served as trot (run -> trot), never as stand.
    outs = [step(scheduler, STAND, v_body=(1.5, 0.0, 0.0)) for _ in range(100)]
    assert all(o.target_gait[0] == TROT for o in outs) and outs[-1].gait[0] == TROT
    # The speed counts in the plane: 0.8 x limit in x and in y is faster than the limit.
    out = step(scheduler, STAND, v_body=(0.8 * limit, 0.8 * limit, 0.0))
    assert out.target_gait[0] == TROT
    # Slowed below the limit: stand.
    for _ in range(100):
        out = step(scheduler, STAND, v_body=(0.9 * limit, 0.0, 0.0))
    assert out.gait[0] == STAND and not out.in_transition[0]
    # The request itself is kept: the scheduler serves it as soon as it can.
    assert scheduler._requested[0] == STAND


def test_swing_height_is_zero_in_stance_and_reaches_the_apex_mid_swing():
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    outs = [step(scheduler, TROT) for _ in range(40)]
    p_z = np.array([o.p_z[0] for o in outs])
    contact = np.array([o.contact_ref[0] for o in outs])
    assert (p_z[contact] == 0.0).all()
    assert np.isclose(p_z.max(), scheduler.params.swing_apex)
    swing_fl = p_z[~contact[:, 0], 0]                        # FL swings on ticks 20..39
    assert np.argmax(swing_fl) == len(swing_fl) // 2


# --- transitions ------------------------------------------------------------------------------

@pytest.mark.parametrize("froude, trot_to_run, run_to_trot", [
    # B = round(exp(-2 Fr) * (40 + 30) / 2); delta 1 + (0.4/0.3)^2 = 2.778 up, 1 + (0.3/0.4)^2
    # = 1.5625 down; ticks = ceil(B / delta).
    (0.0, 13, 23),      # B = 35
    (0.5, 5, 9),        # B = round(12.88) = 13
    (2.0, 1, 1),        # B = round(0.64) = 1, delta clipped to 1
])
def test_transition_takes_the_predicted_ticks(froude, trot_to_run, run_to_trot):
    speed = speed_for_froude(froude)
    assert kappa_ticks(TROT, RUN, speed) == trot_to_run
    assert kappa_ticks(RUN, TROT, speed) == run_to_trot


def test_transition_with_stand_takes_one_tick_and_same_period_gaits_delta_two():
    assert kappa_ticks(STAND, TROT, 0.0) == 1
    assert kappa_ticks(AMBLE, STAND, 0.0) == 1
    assert kappa_ticks(TROT, BOUND, 0.0) == 20      # B = 40, delta = 1 + 1 = 2


@pytest.mark.parametrize("speed", [0.0, 0.3, 0.7, 1.0])
def test_run_to_trot_is_slower_than_trot_to_run(speed):
    assert kappa_ticks(RUN, TROT, speed) > kappa_ticks(TROT, RUN, speed)


def test_transition_plan_matches_the_formulas():
    scheduler = GaitScheduler(1, DT)
    length, delta = scheduler.transition_plan(TROT, RUN, [0.0, 0.0])
    assert length == 35.0 and np.isclose(delta, 1 + 16 / 9)


def test_every_pair_transitions_without_nan_or_a_stuck_flag():
    g0, g1 = (a.ravel() for a in np.meshgrid(range(NUM_GAITS), range(NUM_GAITS), indexing="ij"))
    n = len(g0)
    rng = np.random.default_rng(1)
    scheduler = GaitScheduler(n, DT)
    scheduler.reset(gait=g0)
    v_cmd = np.column_stack([rng.uniform(0, 1.5, n), rng.uniform(-0.3, 0.3, n),
                             rng.uniform(-1, 1, n)])
    progress_before = np.zeros(n)
    # A robot asked to stand has slowed down (else it would trot first, as tested above).
    v_body = np.where((g1 == STAND)[:, None], 0.0, v_cmd)
    for _ in range(60):        # the longest, at zero speed, is ceil(50 / 1.36) = 37 ticks
        out = scheduler.step(v_cmd, g1, v_body, np.zeros((n, 3)), np.full(n, Z_NOM))
        for array in (out.beta_L, out.beta_G, out.phase, out.transition_progress):
            assert np.isfinite(array).all()
        progress = out.transition_progress
        assert ((progress >= 0) & (progress <= 1)).all()
        assert (progress[out.in_transition] >= progress_before[out.in_transition]).all()
        progress_before = np.where(out.in_transition, progress, 0.0)
    assert not out.in_transition.any()
    np.testing.assert_array_equal(out.gait, g1)
    np.testing.assert_array_equal(out.target_gait, g1)


def test_offsets_blend_the_short_way_round():
    # amble -> trot: RR's offset goes 0.75 -> 1.0 (== 0), not back through 0.5.
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=AMBLE)
    relative = []
    while True:
        out = step(scheduler, TROT)
        if not out.in_transition[0]:
            break
        relative.append((out.phase[0, 3] - out.phase[0, 0]) % 1.0)
    relative = np.array(relative)
    assert len(relative) > 5
    assert ((relative >= 0.75 - 1e-9) | (relative < 1e-9)).all()
    assert np.all(np.diff(relative[relative > 0.5]) > 0)


def test_period_blends_so_the_phase_rate_changes_gradually():
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    rates = []
    previous = step(scheduler, TROT).phase[0, 0]
    for _ in range(30):
        phase = step(scheduler, RUN).phase[0, 0]
        rates.append((phase - previous) % 1.0)
        previous = phase
    rates = np.array(rates)
    assert np.isclose(rates[0], DT / 0.4) and np.isclose(rates[-1], DT / 0.3)
    assert np.all(np.diff(rates) >= -1e-12)


def test_request_during_a_transition_is_held_then_applied():
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    assert step(scheduler, RUN).target_gait[0] == RUN           # 13 ticks of kappa at Fr 0
    for _ in range(5):
        out = step(scheduler, BOUND)
        assert out.in_transition[0] and out.gait[0] == TROT and out.target_gait[0] == RUN
    ticks = 6
    while out.gait[0] == TROT:
        out = step(scheduler, TROT)          # the latest request wins: back to trot
        ticks += 1
    assert ticks == 14                       # 13 ticks of trot -> run, then run is current
    assert out.gait[0] == RUN and out.in_transition[0] and out.target_gait[0] == TROT
    ticks = 1
    while step(scheduler, TROT).in_transition[0]:
        ticks += 1
    assert ticks == 23                       # a full run -> trot transition at Fr 0


# --- footholds --------------------------------------------------------------------------------

def assert_within_limits(out, params):
    assert np.isfinite(out.beta_L).all()
    assert np.abs(out.p_x - NOMINAL_FOOT_XY[:, 0]).max() <= params.foothold_limit_x + 1e-12
    assert np.abs(out.p_y - NOMINAL_FOOT_XY[:, 1]).max() <= params.foothold_limit_y + 1e-12
    assert out.p_z.min() >= 0.0 and out.p_z.max() <= params.swing_height_limit


@pytest.mark.parametrize("scale", [1.0, 1e3, 1e9])
def test_footholds_stay_within_limits_for_extreme_inputs(scale):
    n = 64
    rng = np.random.default_rng(2)
    params = BGSParams(max_command=(1e12, 1e12, 1e12))       # let huge commands through
    scheduler = GaitScheduler(n, DT, params)
    for k in range(100):
        if k % 25 == 0:
            requests = rng.integers(0, NUM_GAITS, n)
        out = scheduler.step(
            rng.normal(0, scale, (n, 3)), requests,
            rng.normal(0, scale, (n, 3)), rng.normal(0, scale, (n, 3)),
            rng.uniform(0.01, 1.0, n) * min(scale, 1e3))
        assert_within_limits(out, params)


def test_raibert_foothold_at_steady_speed():
    # v = v_des = 0.5 m/s, trot stance 0.2 s: dx = v T_st / 2 = 0.05 m, no yaw terms.
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    for _ in range(40):
        out = step(scheduler, TROT, (0.5, 0.0, 0.0))
    assert not out.contact_ref[0, 0]                            # FL at the end of its swing
    np.testing.assert_allclose(out.p_x[0, 0], NOMINAL_FOOT_XY[0, 0] + 0.05, atol=1e-3)
    np.testing.assert_allclose(out.p_y[0, 0], NOMINAL_FOOT_XY[0, 1], atol=1e-12)


def test_raibert_centripetal_term_places_feet_outside_the_turn():
    # Forward and turning left: the feet go right (-y) of where they would go without the turn.
    args = dict(stance_time=np.array([0.2]), base_height=np.array([0.3]), gain=0.0,
                limit_xy=np.array([0.3, 0.2]))
    turning = raibert_offset(np.array([[1.0, 0.0]]), np.array([0.0]), np.array([[1.0, 0.0, 1.0]]),
                             **args)
    straight = raibert_offset(np.array([[1.0, 0.0]]), np.array([0.0]),
                              np.array([[1.0, 0.0, 0.0]]), **args)
    np.testing.assert_allclose(turning[0, :, 1] - straight[0, :, 1], -0.3 / (2 * 9.81))


# --- batching ---------------------------------------------------------------------------------

def test_batch_equals_single_runs_exactly():
    n, ticks = 6, 150
    rng = np.random.default_rng(3)
    v_cmd = rng.uniform(-1.5, 1.5, (ticks, n, 3))
    v_cmd[40, 2] = np.nan
    v_body = v_cmd + rng.normal(0, 0.1, (ticks, n, 3))
    omega = rng.normal(0, 0.3, (ticks, n, 3))
    height = rng.uniform(0.2, 0.35, (ticks, n))
    requests = rng.integers(0, NUM_GAITS, (ticks // 15, n)).repeat(15, axis=0)
    batch = GaitScheduler(n, DT)
    singles = [GaitScheduler(1, DT) for _ in range(n)]
    fields = ("phase", "contact_ref", "p_x", "p_y", "p_z", "gait", "target_gait",
              "in_transition", "transition_progress", "omega_stab")
    for k in range(ticks):
        out = batch.step(v_cmd[k], requests[k], v_body[k], omega[k], height[k])
        for i, single in enumerate(singles):
            one = single.step(v_cmd[k, i:i + 1], requests[k, i:i + 1], v_body[k, i:i + 1],
                              omega[k, i:i + 1], height[k, i:i + 1])
            for field in fields:
                np.testing.assert_array_equal(getattr(out, field)[i], getattr(one, field)[0])


def test_reset_restarts_only_the_given_robots_and_leaves_old_outputs_alone():
    scheduler = GaitScheduler(3, DT)
    scheduler.reset(gait=[TROT, RUN, AMBLE])
    for _ in range(7):
        out = step(scheduler, [TROT, RUN, AMBLE])
    phase, gait = out.phase.copy(), out.gait.copy()
    scheduler.reset([1], gait=BOUND)
    np.testing.assert_array_equal(out.phase, phase)
    np.testing.assert_array_equal(out.gait, gait)
    after = step(scheduler, [TROT, BOUND, AMBLE])
    np.testing.assert_array_equal(after.gait, [TROT, BOUND, AMBLE])
    np.testing.assert_allclose(after.phase[1], OFFSETS[BOUND])
    with pytest.raises(ValueError, match="unknown gait"):
        scheduler.reset(gait=NUM_GAITS)


def test_beta_vectors():
    scheduler = GaitScheduler(2, DT)
    scheduler.reset(gait=TROT)
    out = step(scheduler, [TROT, RUN], (0.4, 0.0, 0.0))
    assert out.beta_L.shape == (2, 16) and out.beta_G.shape == (2, 10)
    np.testing.assert_array_equal(out.beta_L[:, :4], out.contact_ref)
    np.testing.assert_array_equal(out.beta_L[:, 4:8], out.p_x)
    np.testing.assert_array_equal(out.beta_L[:, 12:], out.p_z)
    np.testing.assert_array_equal(out.beta_G[:, 4:8], out.p_z)
    np.testing.assert_array_equal(out.beta_G[:, 8], out.omega_stab)
    np.testing.assert_array_equal(out.beta_G[:, 9], [0.0, 1.0])
    assert np.isclose(out.omega_stab[0], 9.81 * 0.4**2 / 0.4)


# --- validation -------------------------------------------------------------------------------

def test_nan_and_inf_commands_are_rejected_and_the_last_command_kept():
    clean, dirty = GaitScheduler(3, DT), GaitScheduler(3, DT)
    for s in (clean, dirty):
        s.reset(gait=TROT)
        step(s, TROT, (0.5, 0.1, 0.2))
    bad = np.array([[np.nan, 0.0, 0.0], [0.5, np.inf, 0.0], [0.5, 0.1, 0.2]])
    for _ in range(25):
        out = dirty.step(bad, TROT, np.full((3, 3), 0.5), np.zeros((3, 3)), np.full(3, Z_NOM))
        ref = clean.step(np.full((3, 3), [0.5, 0.1, 0.2]), TROT, np.full((3, 3), 0.5),
                         np.zeros((3, 3)), np.full(3, Z_NOM))
    np.testing.assert_array_equal(out.diagnostics.command_rejected, [True, True, False])
    np.testing.assert_array_equal(out.beta_L, ref.beta_L)
    messages = out.diagnostics.messages()
    assert len(messages) == 1 and "non-finite velocity command" in messages[0]
    assert messages[0].endswith("envs [0, 1]")


def test_unknown_gait_ids_are_rejected_and_the_gait_kept():
    scheduler = GaitScheduler(5, DT)
    scheduler.reset(gait=TROT)
    out = step(scheduler, np.array([8, -1, 2.5, np.nan, RUN]))
    np.testing.assert_array_equal(out.diagnostics.gait_rejected, [True] * 4 + [False])
    np.testing.assert_array_equal(out.target_gait, [TROT] * 4 + [RUN])
    assert out.diagnostics.any()


def test_commands_beyond_the_limits_are_clamped():
    limit = BGSParams().max_command
    fast, at_limit = GaitScheduler(2, DT), GaitScheduler(2, DT)
    for s in (fast, at_limit):
        s.reset(gait=TROT)
    too_fast = np.array([[9.0, -3.0, 5.0], [0.1, 0.0, 0.0]])
    clamped = np.array([[limit[0], -limit[1], limit[2]], [0.1, 0.0, 0.0]])
    for _ in range(30):
        out = fast.step(too_fast, RUN, clamped, np.zeros((2, 3)), np.full(2, Z_NOM))
        ref = at_limit.step(clamped, RUN, clamped, np.zeros((2, 3)), np.full(2, Z_NOM))
    np.testing.assert_array_equal(out.diagnostics.command_clamped, [True, False])
    np.testing.assert_array_equal(out.beta_L, ref.beta_L)


def test_bad_state_is_replaced_and_reported():
    scheduler = GaitScheduler(3, DT)
    scheduler.reset(gait=RUN)
    v_body = np.array([[np.nan, 0, 0], [0.3, 0, 0], [0.3, 0, 0]])
    height = np.array([Z_NOM, -0.1, Z_NOM])
    for _ in range(20):
        out = scheduler.step(np.full((3, 3), 0.3), RUN, v_body, np.zeros((3, 3)), height)
    np.testing.assert_array_equal(out.diagnostics.state_rejected, [True, True, False])
    assert np.isfinite(out.beta_L).all()
    assert gaits.NAMES[out.gait[0]] == "run"


def test_backward_commands_are_held_to_max_backward_and_never_beyond_the_forward_limit():
    for params, slowest in ((BGSParams(max_backward=0.4), -0.4), (BGSParams(max_backward=0.0), 0.0),
                            (BGSParams(max_command=(1.0, 0.5, 1.0)), -1.0)):   # 2.5 backward, capped at 1.0
        scheduler = GaitScheduler(2, DT, params)
        scheduler.reset(gait=TROT)
        out = step(scheduler, TROT, np.array([[-3.0, 0.0, 0.0], [0.5, 0.0, 0.0]]))
        np.testing.assert_array_equal(out.diagnostics.command_clamped, [True, False])
        np.testing.assert_allclose(out.v_cmd[:, 0], [slowest, 0.5])


def test_params_are_checked():
    with pytest.raises(ValueError, match="swing_apex"):
        BGSParams(swing_apex=0.2)
    with pytest.raises(ValueError, match="max_command"):
        BGSParams(max_command=(1.0, -1.0, 1.0))
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="max_backward"):
            BGSParams(max_backward=bad)
    with pytest.raises(ValueError, match="stance_feet must be one of base, ground"):
        BGSParams(stance_feet="world")
    with pytest.raises(ValueError, match="v_cmd has shape"):
        GaitScheduler(2, DT).step(np.zeros((3, 3)), 0, np.zeros(3), np.zeros(3), Z_NOM)


def test_a_masked_step_advances_only_the_active_robots():
    n = 5   # not NUM_GAITS, so the per-robot arrays are told apart by their first axis
    masked, plain = GaitScheduler(n, DT), GaitScheduler(n, DT)
    per_robot = {k for k, v in vars(masked).items() if isinstance(v, np.ndarray) and v.shape[:1] == (n,)}
    from lta_bgs.scheduler import _STATE
    assert per_robot == set(_STATE)   # the masked step holds every array a step carries over
    gaits_ = np.array([TROT, RUN, BOUND, AMBLE, TROT])
    v = np.tile([0.6, 0.0, 0.2], (n, 1))
    for _ in range(30):
        masked.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
        plain.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
    active = np.array([False, True, False, False, True])
    extra = masked.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM, active=active)
    twin = GaitScheduler(n, DT)   # a scheduler that took the extra tick for everyone
    for _ in range(31):
        expected = twin.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
    np.testing.assert_array_equal(extra.phase[active], expected.phase[active])
    for _ in range(10):
        a = masked.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
        b = plain.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
        c = twin.step(v, gaits_, v, np.zeros((n, 3)), Z_NOM)
    np.testing.assert_array_equal(a.beta_L[~active], b.beta_L[~active])
    np.testing.assert_array_equal(a.beta_L[active], c.beta_L[active])


# --- parameters and shapes --------------------------------------------------------------------

def test_params_accept_their_boundary_values():
    BGSParams(max_command=(1.0, 0.0, 1.0))                   # a zero limit holds that axis at 0
    BGSParams(swing_apex=0.0)                                # no lift at all
    BGSParams(swing_apex=0.1, swing_height_limit=0.1)        # apex at the limit


@pytest.mark.parametrize("name", ["raibert_gain", "foothold_limit_x", "foothold_limit_y",
                                  "swing_height_limit", "leg_length", "stand_entry_speed"])
def test_params_that_must_be_positive_reject_zero(name):
    with pytest.raises(ValueError, match=rf"^{name} must be positive, got 0.0$"):
        BGSParams(**{name: 0.0})


def test_scheduler_needs_a_robot_and_a_positive_dt():
    for num_envs, dt in [(0, DT), (1, 0.0), (1, -DT)]:
        with pytest.raises(ValueError, match=rf"need num_envs >= 1 and dt > 0, got {num_envs}, {dt}"):
            GaitScheduler(num_envs, dt)
    with pytest.raises(ValueError, match=r"valid ids are 0\.\.7$"):
        GaitScheduler(1, DT).reset(gait=-1)


@pytest.mark.parametrize("bad", ["v_cmd", "gait_request", "v_body", "omega_body", "base_height"])
def test_a_wrongly_shaped_input_is_named_with_its_shapes(bad):
    n = 2
    good = {"v_cmd": np.zeros((n, 3)), "gait_request": np.full(n, TROT), "v_body": np.zeros((n, 3)),
            "omega_body": np.zeros((n, 3)), "base_height": np.full(n, Z_NOM)}
    expected = (n, 3) if good[bad].ndim == 2 else (n,)
    good[bad] = np.zeros((3, 4))
    with pytest.raises(ValueError, match=rf"^{bad} has shape \(3, 4\), expected {re.escape(str(expected))}$"):
        GaitScheduler(n, DT).step(**good)


# --- braking, transitions, blending -----------------------------------------------------------

def test_stand_entry_counts_only_the_planar_speed_and_allows_the_limit_itself():
    limit = BGSParams().stand_entry_speed
    for v_body in [(0.0, 0.0, 2.0),          # falling or jumping: vertical speed is not "moving"
                   (limit, 0.0, 0.0)]:       # exactly at the limit: slow enough
        scheduler = GaitScheduler(1, DT)
        scheduler.reset(gait=TROT)
        out = step(scheduler, STAND, v_body=v_body)
        assert out.target_gait[0] == STAND and out.in_transition[0]


def test_a_turn_in_place_does_not_shorten_a_transition():
    # The Froude number uses the planar speed only: wz = 1 rad/s is Fr = 0, B = 35, 13 ticks.
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    ticks = 0
    while step(scheduler, RUN, (0.0, 0.0, 1.0)).in_transition[0]:
        ticks += 1
    assert ticks == 13


def test_transition_plan_at_froude_two_is_a_single_tick():
    # B = round(exp(-4) * 35) = round(0.64) = 1, and delta = 2.78 is clipped to B.
    length, delta = GaitScheduler(1, DT).transition_plan(TROT, RUN, [speed_for_froude(2.0), 0.0])
    assert length == 1.0 and delta == 1.0
    length, delta = GaitScheduler(1, DT).transition_plan(RUN, TROT, [speed_for_froude(0.5), 0.0])
    assert length == 13.0 and np.isclose(delta, 1 + 9 / 16)


def test_progress_is_zero_once_a_transition_has_ended():
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    outs = [step(scheduler, RUN) for _ in range(20)]
    kappa = [bool(o.in_transition[0]) for o in outs]
    assert kappa == [True] * 13 + [False] * 7
    assert outs[12].transition_progress[0] == 1.0
    assert all(o.transition_progress[0] == 0.0 for o in outs[13:])


@pytest.mark.parametrize("g0, g1", [(TROT, BOUND), (AMBLE, TROT), (TROT, RUN), (BOUND, AMBLE)])
def test_contact_and_swing_height_follow_the_blended_duty_factor(g0, g1):
    # Supplementary Section 5: stance while phi_i < d, with d blended linearly by the progress w.
    params = BGSParams()
    scheduler = GaitScheduler(1, DT, params)
    scheduler.reset(gait=g0)
    for _ in range(7):
        step(scheduler, g0)
    ticks = 0
    while True:
        out = step(scheduler, g1)
        if not out.in_transition[0]:
            break
        ticks += 1
        w = out.transition_progress[0]
        duty = DUTY[g0] + w * (DUTY[g1] - DUTY[g0])
        phase = out.phase[0]
        np.testing.assert_array_equal(out.contact_ref[0], phase < duty)
        swing = ~out.contact_ref[0]
        expected = swing_height((phase - duty) / (1.0 - duty), params.swing_apex, params.swing_height_limit)
        np.testing.assert_allclose(out.p_z[0][swing], expected[swing], atol=1e-12)
        np.testing.assert_array_equal(out.p_z[0][~swing], 0.0)
    assert ticks > 5


def test_a_swing_foot_moves_on_a_smoothstep_from_its_liftoff_point_to_the_foothold():
    # One trot cycle at 0.2 m/s, then 0.6 m/s. FR swings on ticks 40..59 from where it stood
    # (about nominal + 0.02 m) to the new foothold nominal + v T_st / 2 = nominal + 0.06 m, then
    # stands where it landed; a stop then puts every foot back on the nominal stance.
    scheduler = GaitScheduler(1, DT)
    scheduler.reset(gait=TROT)
    for _ in range(40):
        before = step(scheduler, TROT, (0.2, 0.0, 0.0))
    x0 = before.p_x[0, 1]
    assert before.contact_ref[0, 1] and abs(x0 - (NOMINAL_FOOT_XY[1, 0] + 0.02)) < 1e-3
    target = NOMINAL_FOOT_XY[1, 0] + 0.06
    for _ in range(20):
        out = step(scheduler, TROT, (0.6, 0.0, 0.0))
        assert not out.contact_ref[0, 1]
        s = (out.phase[0, 1] - 0.5) / 0.5
        np.testing.assert_allclose(out.p_x[0, 1], x0 + smoothstep(s) * (target - x0), atol=1e-12)
        np.testing.assert_allclose(out.p_y[0, 1], NOMINAL_FOOT_XY[1, 1], atol=1e-12)
    landed = out.p_x[0, 1]
    assert landed > x0 + 0.035
    for _ in range(20):
        out = step(scheduler, TROT, (0.6, 0.0, 0.0))
        assert out.contact_ref[0, 1] and out.p_x[0, 1] == landed
    for _ in range(3):
        out = step(scheduler, STAND, v_body=(0.0, 0.0, 0.0))
    assert out.gait[0] == STAND and not out.in_transition[0]
    np.testing.assert_array_equal(np.stack([out.p_x[0], out.p_y[0]], axis=-1), NOMINAL_FOOT_XY)


def test_on_the_ground_a_stance_reference_moves_back_with_the_base_and_spans_the_raibert_stride():
    # Trot at 0.6 m/s, stance 0.2 s: FR lands at nominal + v T_st / 2 = + 0.06 m and, held on the
    # ground, is at nominal - 0.06 m when it lifts off; held on the base it stays at + 0.06 m.
    on_ground, on_base = GaitScheduler(1, DT, BGSParams(stance_feet="ground")), GaitScheduler(1, DT)
    for scheduler in (on_ground, on_base):
        scheduler.reset(gait=TROT)
        for _ in range(60):
            step(scheduler, TROT, (0.6, 0.0, 0.0))
    x = []
    for _ in range(20):
        ground, base = (step(s, TROT, (0.6, 0.0, 0.0)) for s in (on_ground, on_base))
        assert ground.contact_ref[0, 1] and base.contact_ref[0, 1]
        x.append(ground.p_x[0, 1])
    np.testing.assert_allclose(np.diff(x), -0.6 * DT, atol=1e-12)
    np.testing.assert_allclose(base.p_x[0, 1], NOMINAL_FOOT_XY[1, 0] + 0.06, atol=1e-3)
    np.testing.assert_allclose(ground.p_x[0, 1], NOMINAL_FOOT_XY[1, 0] - 0.06, atol=2e-3)
    np.testing.assert_allclose(ground.p_y[0, 1], NOMINAL_FOOT_XY[1, 1], atol=1e-12)
    # Swing starts from where the foot lifted off: the first swing tick is next to the last stance one.
    lifted = step(on_ground, TROT, (0.6, 0.0, 0.0))
    assert not lifted.contact_ref[0, 1] and abs(lifted.p_x[0, 1] - ground.p_x[0, 1]) < 0.01


def test_on_the_ground_a_stance_reference_turns_with_the_base_within_the_foothold_limits():
    # Turning in place at 1 rad/s, a point on the ground turns the other way round the base:
    # dp/dt = -omega_z x p, so FL (ahead, left) moves back and, relative to nominal, to the right...
    scheduler = GaitScheduler(1, DT, BGSParams(stance_feet="ground"))
    scheduler.reset(gait=TROT)
    before = step(scheduler, TROT, (0.0, 0.0, 1.0), v_body=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 1.0))
    after = step(scheduler, TROT, (0.0, 0.0, 1.0), v_body=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 1.0))
    assert before.contact_ref[0, 0] and after.contact_ref[0, 0]
    x, y = before.p_x[0, 0], before.p_y[0, 0]
    np.testing.assert_allclose([after.p_x[0, 0], after.p_y[0, 0]], [x + DT * y, y - DT * x], atol=1e-12)
    # ...and a base that keeps moving while a foot stays in stance leaves it at the foothold limit.
    held = GaitScheduler(1, DT, BGSParams(stance_feet="ground"))
    held.reset(gait=STAND)
    for _ in range(200):
        out = step(held, TROT, (0.0, 0.0, 0.0), v_body=(3.0, -3.0, 0.0))
    assert np.all(out.p_x[0] >= NOMINAL_FOOT_XY[:, 0] - 0.3 - 1e-12)
    assert np.all(out.p_y[0] <= NOMINAL_FOOT_XY[:, 1] + 0.2 + 1e-12)


def test_the_output_command_is_the_validated_one():
    scheduler = GaitScheduler(2, DT)
    out = step(scheduler, TROT, [[9.0, -3.0, 0.4], [0.3, 0.1, -0.2]])
    np.testing.assert_array_equal(out.v_cmd, [[2.5, -0.5, 0.4], [0.3, 0.1, -0.2]])
    out = step(scheduler, TROT, [[np.nan, 0.0, 0.0], [0.5, 0.0, 0.0]])
    np.testing.assert_array_equal(out.v_cmd, [[2.5, -0.5, 0.4], [0.5, 0.0, 0.0]])
    out.v_cmd[:] = 7.0                                        # a copy: the scheduler keeps its own
    assert step(scheduler, TROT, [[np.nan, 0.0, 0.0]] * 2).v_cmd[0, 0] == 2.5


def test_after_a_reset_a_non_finite_command_is_served_as_zero():
    scheduler = GaitScheduler(2, DT)
    scheduler.reset(gait=TROT)
    step(scheduler, TROT, (0.8, 0.2, 0.5))
    scheduler.reset([1], gait=TROT)
    out = step(scheduler, TROT, [[np.nan, 0.0, 0.0]] * 2)
    np.testing.assert_array_equal(out.v_cmd, [[0.8, 0.2, 0.5], [0.0, 0.0, 0.0]])


def test_a_masked_step_uses_this_ticks_inputs_for_the_active_robots():
    n = 3
    rng = np.random.default_rng(6)
    masked, twin = GaitScheduler(n, DT), GaitScheduler(n, DT)
    for s in (masked, twin):
        s.reset(gait=[TROT, RUN, AMBLE])
    active = np.array([True, False, True])
    for k in range(12):
        v_cmd = rng.uniform(-0.8, 0.8, (n, 3))
        request = rng.integers(0, NUM_GAITS, n) if k == 6 else np.array([TROT, RUN, AMBLE])
        args = (v_cmd, request, v_cmd, rng.normal(0, 0.2, (n, 3)), np.full(n, Z_NOM))
        out = masked.step(*args, active=active if k == 8 else None)
        ref = twin.step(*args)
        for field in ("phase", "p_x", "p_y", "p_z", "v_cmd", "gait", "target_gait", "transition_progress"):
            np.testing.assert_array_equal(getattr(out, field)[active], getattr(ref, field)[active])


@pytest.mark.parametrize("warm_up", [3, 7, 13])
def test_in_every_transition_swing_feet_go_from_their_last_stance_point_to_the_foothold(warm_up):
    # Every pair at once, started at points of the cycle where some transitions have stance
    # phases of a single tick (e.g. trot -> hop, limp -> bound); the swing after one still starts
    # from where that tick held the foot. The foothold is the Raibert target for the blended stance
    # time T d, with T and d blended by the progress w.
    g0, g1 = (a.ravel() for a in np.meshgrid(range(NUM_GAITS), range(NUM_GAITS), indexing="ij"))
    n = len(g0)
    params = BGSParams()
    scheduler = GaitScheduler(n, DT, params)
    scheduler.reset(gait=g0)
    v_cmd = np.tile([0.5, 0.1, 0.3], (n, 1))
    v_body = np.where((g1 == STAND)[:, None], 0.0, v_cmd)
    omega = np.tile([0.0, 0.0, 0.2], (n, 1))
    z = np.full(n, 0.27)
    limit = np.array([params.foothold_limit_x, params.foothold_limit_y])
    for _ in range(warm_up):
        scheduler.step(v_cmd, g0, v_body, omega, z)
    previous = scheduler.step(v_cmd, g0, v_body, omega, z)
    start = np.full((n, 4, 2), np.nan)     # a swing already under way has an unseen start
    earlier = previous.contact_ref
    one_tick_stances = 0
    for _ in range(60):
        out = scheduler.step(v_cmd, g1, v_body, omega, z)
        feet = np.stack([out.p_x, out.p_y], axis=-1)
        w = out.transition_progress
        a, b = out.gait, out.target_gait
        period = PERIOD[a] + w * (PERIOD[b] - PERIOD[a])
        duty = DUTY[a] + w * (DUTY[b] - DUTY[a])
        target = NOMINAL_FOOT_XY + raibert_offset(v_body[:, :2], omega[:, 2], v_cmd, period * duty, z,
                                                  params.raibert_gain, limit)
        s = np.clip((out.phase - duty[:, None]) / np.maximum(1.0 - duty[:, None], 1e-9), 0.0, 1.0)
        swing = ~out.contact_ref
        liftoff = previous.contact_ref & swing
        held = np.stack([previous.p_x, previous.p_y], axis=-1)
        start = np.where(liftoff[..., None], held, start)
        expected = start + smoothstep(s)[..., None] * (target - start)
        seen = swing & ~np.isnan(start[..., 0])
        np.testing.assert_allclose(feet[seen], expected[seen], atol=1e-12)
        settled_stand = (a == STAND) & ~out.in_transition
        stance = out.contact_ref & ~settled_stand[:, None]
        np.testing.assert_array_equal(feet[stance], held[stance])
        one_tick_stances += int((~earlier & previous.contact_ref & swing).sum())
        earlier, previous = previous.contact_ref, out
    assert one_tick_stances > 0
