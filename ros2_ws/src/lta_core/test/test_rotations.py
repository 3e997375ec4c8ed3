import numpy as np

from lta_core.rotations import cross, quat_to_matrix


def test_quat_to_matrix_is_a_rotation_and_matches_known_turns():
    rng = np.random.default_rng(0)
    quat = rng.normal(size=(6, 5, 4))
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    rot = quat_to_matrix(quat)
    assert rot.shape == (6, 5, 3, 3)
    assert np.allclose(rot @ np.swapaxes(rot, -1, -2), np.eye(3))
    assert np.allclose(np.linalg.det(rot), 1.0)
    half = np.sqrt(0.5)
    yaw_90 = quat_to_matrix(np.array([half, 0.0, 0.0, half]))  # +90 deg about z: x -> y
    assert np.allclose(yaw_90 @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert np.allclose(quat_to_matrix(np.array([1.0, 0, 0, 0])), np.eye(3))


def test_cross_equals_numpys_with_broadcasting():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(3, 1, 3)), rng.normal(size=(3, 4, 3))
    assert np.array_equal(cross(a, b), np.cross(a, b))
    assert np.array_equal(cross([1.0, 0, 0], [0.0, 1, 0]), [0.0, 0.0, 1.0])
