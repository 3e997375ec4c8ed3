import numpy as np

from lta_estimator.noise import NOISE_STD, add_sensor_noise
from lta_core.state import SensorData

N = 20000


def _sensor() -> SensorData:
    return SensorData(
        gyro=np.zeros((N, 3)),
        accelerometer=np.tile([0.0, 0.0, 9.81], (N, 1)),
        q=np.zeros((N, 12)),
        q_dot=np.zeros((N, 12)),
        tau=np.zeros((N, 12)),
        foot_force=np.full((N, 4), 30.0),
    )


def test_noise_has_the_table_4_standard_deviations():
    clean = _sensor()
    noisy = add_sensor_noise(clean, np.random.default_rng(0))
    for name, std in NOISE_STD.items():
        diff = getattr(noisy, name) - getattr(clean, name)
        assert abs(diff.std() / std - 1.0) < 0.02, name
        assert abs(diff.mean()) < 0.05 * std, name
    assert NOISE_STD == {
        "gyro": 0.015, "accelerometer": 0.015, "q": 0.005, "q_dot": 0.15,
        "tau": 1.0, "foot_force": 1.0,
    }


def test_scale_and_input_untouched():
    clean = _sensor()
    half = add_sensor_noise(clean, np.random.default_rng(1), scale=0.5)
    assert abs((half.q_dot - clean.q_dot).std() - 0.075) < 0.002
    none = add_sensor_noise(clean, np.random.default_rng(1), scale=0.0)
    np.testing.assert_array_equal(none.q, clean.q)
    np.testing.assert_array_equal(clean.q, 0.0)


def test_foot_forces_stay_non_negative():
    clean = _sensor()
    clean.foot_force[:] = 0.0
    noisy = add_sensor_noise(clean, np.random.default_rng(2))
    assert noisy.foot_force.min() >= 0.0
    assert (noisy.foot_force > 0).mean() > 0.4


def test_noise_is_std_times_standard_normal_draws_in_table_order():
    # Reproducible from a seed: one standard_normal draw per field, in NOISE_STD's order, each
    # times its std; then only negative forces are clipped, to exactly 0.
    rng = np.random.default_rng(7)
    clean = SensorData(
        gyro=rng.normal(size=(5, 3)), accelerometer=rng.normal(size=(5, 3)), q=rng.normal(size=(5, 12)),
        q_dot=rng.normal(size=(5, 12)), tau=rng.normal(size=(5, 12)),
        foot_force=np.tile([0.3, 0.8, 30.0, 60.0], (5, 1)),
    )
    noisy = add_sensor_noise(clean, np.random.default_rng(11), scale=0.7)
    draws = np.random.default_rng(11)
    for name in ("gyro", "accelerometer", "q", "q_dot", "tau", "foot_force"):
        raw = getattr(clean, name)
        expected = raw + 0.7 * NOISE_STD[name] * draws.standard_normal(raw.shape)
        if name == "foot_force":
            assert (expected < 0).any() and ((expected > 0) & (expected < 1)).any()
            expected = np.maximum(expected, 0.0)
        np.testing.assert_array_equal(getattr(noisy, name), expected, err_msg=name)
