"""r_G, term by term, against values worked by hand from the paper's formulas (Methods, "Gait
Selection Policy"): ψ(x) = 1 − tanh(x²); default scales CoT 1, τ_% 0.1, c_err 1, W_ext 1 J."""

import numpy as np
import pytest

from lta_bgs.gaits import RUN, STAND, TROT
from lta_policies import gait_rewards as gr

CFG = gr.GaitRewardConfig()
# Row 0: CoT 0.6, τ_% 0.07 (0.7 in tenths), c_err 0.25, W_ext −0.5 J.
# Row 1: zero commanded speed (CoT undefined), τ_% 0.02, c_err 0, W_ext 0.4 J.
METRICS = {"cot": np.array([0.6, np.nan]), "torque_saturation": np.array([0.07, 0.02]),
           "contact_error": np.array([0.25, 0.0]), "external_work": np.array([-0.5, 0.4])}


def test_metric_terms_are_psi_of_the_scaled_metric_and_undefined_cot_counts_as_zero():
    x = gr.normalised_metrics(METRICS, CFG)
    np.testing.assert_allclose(x["torque_saturation"], [0.7, 0.2])
    assert x["cot"][1] == 0.0
    # ψ(0.6) = 1 − tanh(0.36), ψ(0.7) = 1 − tanh(0.49), ψ(0.25) = 1 − tanh(0.0625), ψ(−0.5) = 1 − tanh(0.25)
    np.testing.assert_allclose([gr.metric_reward(x[m])[0] for m in gr.METRICS],
                               [0.654785966, 0.545783567, 0.937581253, 0.755081338], rtol=1e-8)
    # Row 1: ψ(0) = 1, ψ(0.2) = 1 − tanh(0.04), ψ(0) = 1, ψ(0.4) = 1 − tanh(0.16)
    np.testing.assert_allclose([gr.metric_reward(x[m])[1] for m in gr.METRICS],
                               [1.0, 0.960021320, 1.0, 0.841351496], rtol=1e-8)


def test_velocity_reward_is_pi_Ls_kernel():
    # e = ([0.5, 0, 0.2] − [0.3, 0, 0]) / 0.4 = [0.5, 0, 0.5]; ψ(0.5) = 1 − tanh(0.25)
    r = gr.velocity_reward(np.array([[0.5, 0.0, 0.2], [0.3, 0.0, 0.0]]), np.array([[0.3, 0.0, 0.0]] * 2), 0.4)
    np.testing.assert_allclose(r, [0.755081338, 1.0], rtol=1e-8)


def test_stand_penalty_when_stand_is_chosen_while_moving_or_missed_while_still():
    gait = np.array([STAND, TROT, STAND, RUN])
    still = np.array([True, True, False, False])
    np.testing.assert_array_equal(gr.stand_reward(gait, still, -10.0), [0.0, -10.0, -10.0, 0.0])


def test_smooth_penalty_only_on_a_gait_change_from_the_sum_of_the_metrics():
    x = gr.normalised_metrics(METRICS, CFG)
    # Row 0: 0.6 + 0.7 + 0.25 + |−0.5| = 2.05 -> −ψ(2.05) = −(1 − tanh(4.2025)); row 1: 0 + 0.2 + 0 + 0.4
    np.testing.assert_allclose(gr.smooth_reward(np.array([True, True]), x), [-4.473914855e-4, -0.654785966],
                               rtol=1e-7)
    np.testing.assert_array_equal(gr.smooth_reward(np.array([False, False]), x), [0.0, 0.0])


@pytest.mark.parametrize("variant, row0, row1", [
    # r_u(row 0) = 0.755081338 + 0 − 4.4739e-4 = 0.754633946; r_u(row 1) = 1 − 10 − 0.654785966
    ("uni", 0.4 * 0.754633946 + 0.654785966 + 0.545783567 + 0.937581253 + 0.755081338,
     0.4 * -9.654785966 + 1.0 + 0.960021320 + 1.0 + 0.841351496),
    ("cot", 0.956639544, 0.4 * -9.654785966 + 1.0),
    ("tau", 0.847637146, 0.4 * -9.654785966 + 0.960021320),
    ("cerr", 1.239434832, 0.4 * -9.654785966 + 1.0),
    ("wext", 1.056934916, 0.4 * -9.654785966 + 0.841351496),
])
def test_r_G_and_its_single_metric_variants(variant, row0, row1):
    total, terms = gr.gait_reward(np.array([0.755081338, 1.0]), np.array([TROT, STAND]), np.array([False, False]),
                                  np.array([True, True]), METRICS, gr.GaitRewardConfig(variant=variant))
    np.testing.assert_allclose(total, [row0, row1], rtol=1e-7)
    np.testing.assert_allclose(terms["utility"], [0.754633946, -9.654785966], rtol=1e-7)
    # The variant flag picks the metric terms; r_u is the same in all of them.
    assert sorted(k for k in terms if k.startswith("psi_")) == sorted(f"psi_{m}" for m in gr.VARIANT_METRICS[variant])


def test_the_variant_flag_and_scales_are_checked():
    assert gr.VARIANTS == ("uni", "cot", "tau", "wext", "cerr")
    with pytest.raises(ValueError, match="unknown π_G variant 'fast'"):
        gr.GaitRewardConfig(variant="fast")
    with pytest.raises(ValueError, match="cot_scale"):
        gr.GaitRewardConfig(cot_scale=0.0)
