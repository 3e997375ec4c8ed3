"""The batched scheduler: contact schedules, transitions, footholds, batching, validation."""

import numpy as np
import pytest
from lta_sim import constants

from lta_bgs import gaits
from lta_bgs.footholds import NOMINAL_FOOT_XY, raibert_offset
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


def test_params_are_checked():
    with pytest.raises(ValueError, match="swing_apex"):
        BGSParams(swing_apex=0.2)
    with pytest.raises(ValueError, match="max_command"):
        BGSParams(max_command=(1.0, -1.0, 1.0))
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
