"""The scheduler's input checks (lta_bgs.validation), one function at a time."""

import numpy as np
import pytest
from lta_msgs.msg import GaitReference
from lta_core import constants

from lta_bgs.gaits import NUM_GAITS, RUN, TROT
from lta_bgs.validation import (
    InputDiagnostics,
    check_command,
    check_gait_request,
    check_state,
    gait_id_problem,
    gait_reference_problem,
)

TABLE = "stand, trot, run, bound, pronk, limp, amble, hop"
NONE = np.zeros(3, dtype=bool)


@pytest.mark.parametrize("field", range(4))
def test_any_is_true_when_any_one_check_found_something(field):
    masks = [NONE.copy() for _ in range(4)]
    masks[field][2] = True
    assert InputDiagnostics(*masks).any()
    assert not InputDiagnostics(*(NONE for _ in range(4))).any()


def test_messages_name_each_problem_and_its_robots_in_order():
    d = InputDiagnostics(gait_rejected=np.array([True, False, False]),
                         command_rejected=np.array([False, True, False]),
                         command_clamped=np.array([True, False, True]),
                         state_rejected=np.array([False, True, True]))
    assert d.messages() == [
        f"unknown gait id (valid 0..7: {TABLE}), kept the previous request: envs [0]",
        "non-finite velocity command, kept the previous command: envs [1]",
        "velocity command beyond the limits, clamped: envs [0, 2]",
        "non-finite base velocity or bad base height, used zero velocity and the nominal height: envs [1, 2]",
    ]
    assert InputDiagnostics(*(NONE for _ in range(4))).messages() == []


def test_gait_requests_must_be_integer_ids_of_the_table():
    previous = np.array([TROT] * 6)
    ids, rejected = check_gait_request(np.array([0, NUM_GAITS - 1, NUM_GAITS, -1, 2.5, RUN]), previous)
    np.testing.assert_array_equal(ids, [0, NUM_GAITS - 1, TROT, TROT, TROT, RUN])
    np.testing.assert_array_equal(rejected, [False, False, True, True, True, False])
    assert ids.dtype == np.int64


def test_commands_are_clamped_per_axis_and_non_finite_rows_keep_the_previous():
    limits = np.array([2.5, 0.5, 1.0])
    previous = np.array([[0.1, 0.2, 0.3]] * 5)
    v_cmd = np.array([[3.0, -0.7, 0.4], [np.nan, 0.0, 0.0], [1.0, 0.5, -1.0], [0.2, 0.0, -np.inf],
                      [-0.6, 0.0, 0.0]])
    got, rejected, clamped = check_command(v_cmd, previous, np.array([-0.4, -0.5, -1.0]), limits)
    np.testing.assert_array_equal(got, [[2.5, -0.5, 0.4], [0.1, 0.2, 0.3], [1.0, 0.5, -1.0],
                                        [0.1, 0.2, 0.3], [-0.4, 0.0, 0.0]])
    np.testing.assert_array_equal(rejected, [False, True, False, True, False])
    np.testing.assert_array_equal(clamped, [True, False, False, False, True])   # at the limit is not beyond


def test_bad_state_rows_get_zero_velocity_and_the_nominal_height_the_others_pass():
    v = np.array([[0.5, -0.2, 0.1], [np.nan, 0.0, 0.0], [0.3, 0.1, 0.0], [0.4, 0.0, 0.0], [0.1, 0.2, 0.3]])
    w = np.array([[0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.0, np.inf, 0.0], [0.1, 0.2, 0.3], [0.3, 0.2, 0.1]])
    z = np.array([0.28, 0.28, 0.28, 0.0, 0.25])           # a height of exactly 0 is bad
    v_out, w_out, z_out, rejected = check_state(v, w, z)
    np.testing.assert_array_equal(rejected, [False, True, True, True, False])
    np.testing.assert_array_equal(v_out[rejected], 0.0)
    np.testing.assert_array_equal(w_out[rejected], 0.0)
    np.testing.assert_array_equal(z_out[rejected], constants.NOMINAL_BASE_HEIGHT)
    np.testing.assert_array_equal(v_out[~rejected], v[~rejected])
    np.testing.assert_array_equal(w_out[~rejected], w[~rejected])
    np.testing.assert_array_equal(z_out[~rejected], z[~rejected])


def test_gait_id_problem_accepts_the_table_and_the_extra_ids_only():
    for gait in (0, NUM_GAITS - 1):
        assert gait_id_problem(gait) is None
    assert gait_id_problem(255, also_valid=(255,)) is None
    for gait in (-1, NUM_GAITS, 255):
        problem = gait_id_problem(gait)
        assert problem.cause == "unknown gait id"
        assert problem.detail == f"{gait}; valid 0..7 ({TABLE})"
    assert gait_id_problem(9, also_valid=(255, 254)).detail == f"9; valid 0..7 ({TABLE}) or 255 or 254"
    assert gait_id_problem(0, also_valid=(255,)) is None


def reference(**fields) -> GaitReference:
    msg = GaitReference(gait=TROT, target_gait=RUN, transition_progress=0.4, omega_stab=1.57,
                        velocity_command=[0.5, 0.0, 0.1], phase=[0.1, 0.6, 0.6, 0.1])
    msg.header.stamp.sec = 3
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


def test_a_good_gait_reference_has_no_problem():
    assert gait_reference_problem(reference()) is None


@pytest.mark.parametrize("field", ["foot_x_ref", "foot_y_ref", "foot_z_ref", "phase",
                                   "velocity_command"])
def test_a_non_finite_array_of_a_gait_reference_is_named(field):
    msg = reference()
    values = list(getattr(msg, field))
    values[1] = np.nan
    setattr(msg, field, values)
    problem = gait_reference_problem(msg)
    assert (problem.cause, problem.detail) == ("NaN or inf", field)


@pytest.mark.parametrize("field", ["transition_progress", "omega_stab"])
def test_a_non_finite_scalar_of_a_gait_reference_is_named(field):
    problem = gait_reference_problem(reference(**{field: float("inf")}))
    assert (problem.cause, problem.detail) == ("NaN or inf", field)


def test_a_gait_reference_with_a_bad_stamp_or_gait_id_is_rejected():
    msg = reference()
    msg.header.stamp.sec = -1
    assert gait_reference_problem(msg).cause == "negative stamp"
    assert gait_reference_problem(reference(gait=NUM_GAITS)).detail.startswith(f"{NUM_GAITS}; valid")
    assert gait_reference_problem(reference(target_gait=200)).detail.startswith("200; valid")
    # The stamp is checked first, then the numbers, then the ids.
    both = reference(gait=NUM_GAITS, omega_stab=float("nan"))
    assert gait_reference_problem(both).cause == "NaN or inf"
