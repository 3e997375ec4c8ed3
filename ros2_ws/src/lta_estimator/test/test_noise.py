import numpy as np

from lta_estimator.noise import NOISE_STD, add_sensor_noise
from lta_sim.state import SensorData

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
