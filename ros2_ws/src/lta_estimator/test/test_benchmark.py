import numpy as np
from mcap_ros2.writer import Writer

from lta_bringup.msg_definitions import full_definition
from lta_estimator import benchmark
from lta_estimator.estimator import EstimatorParams
from lta_estimator.noise import add_sensor_noise
from lta_core.constants import CONTROL_DT

def test_simulated_motions_are_estimated_within_bounds():
    scores, ms = benchmark.simulate(seconds=3.0, robots=1, seed=1, noise_scale=1.0)
    n = np.maximum(scores.ticks, 1)
    held = [scores.groups.index(m) for m in ("stand", "push", "drop", "sweep")]
    assert (scores.ticks[held] == 300 - EstimatorParams().converge_ticks + 1).all()
    assert (scores.falls[held] == 0).all() and scores.ticks.min() > 0
    v_rmse = dict(zip(scores.groups, np.sqrt(scores.v_sq / n)))
    assert v_rmse["stand"] < 0.03 and max(v_rmse.values()) < 0.15      # [m/s]
    assert np.sqrt(scores.h_sq / np.maximum(scores.stance_ticks, 1)).max() < 0.01   # [m]
    assert (scores.tilt_sum / n).max() < 1.5                          # [deg]
    assert (scores.contact_hits / n).min() > 0.97
    assert ms > 0.0


def test_mcap_recording_is_read_and_replayed(tmp_path, motion):
    path = tmp_path / "run.mcap"
    swaying = motion(np.zeros((1, 3)), amplitude=[[0.03, 0.02, 0.01]], attitude=[[0.03, 0.05, 0.0]])
    # A new episode at `switch`, where the 1 Hz sway passes through rest, as after a reset.
    ticks, switch = 200, 100
    rng = np.random.default_rng(0)
    with open(path, "wb") as f:
        writer = Writer(f)
        sensor_schema, truth_schema = (
            writer.register_msgdef(f"lta_msgs/msg/{name}", full_definition(f"lta_msgs/msg/{name}"))
            for name in ("SensorState", "SimGroundTruth")
        )
        for k in range(ticks + 1):
            sensor, truth = swaying.sample(k * CONTROL_DT)
            sensor = add_sensor_noise(sensor, rng)
            ns = 10**9 + k * int(CONTROL_DT * 1e9)
            header = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "base"}
            writer.write_message("/lta/sensor_state", sensor_schema, {
                "header": header,
                **{name: getattr(sensor, name)[0].tolist()
                   for name in ("gyro", "accelerometer", "q", "q_dot", "tau", "foot_force")},
            }, log_time=ns, publish_time=ns)
            if k == ticks:
                continue        # a sample without its truth is skipped
            g = truth.gravity_body[0]
            # A rotation about the horizontal axis g x e_z that tilts e_z onto the body's up.
            axis = np.cross(g, [0.0, 0.0, 1.0])
            half = np.arccos(np.clip(g[2], -1, 1)) / 2
            axis = axis / max(np.linalg.norm(axis), 1e-12) * np.sin(half)
            v = truth.v_body[0]
            writer.write_message("/lta/sim/ground_truth", truth_schema, {
                "header": header,
                "base_pose": {
                    "position": {"x": 0.0, "y": 0.0, "z": float(truth.height[0])},
                    "orientation": {"x": axis[0], "y": axis[1], "z": axis[2], "w": np.cos(half)},
                },
                "base_twist": {"linear": {"x": 0.0, "y": 0.0, "z": 0.0},
                               "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                "base_linear_velocity_body": {"x": v[0], "y": v[1], "z": v[2]},
                "base_height": float(truth.height[0]),
                "foot_position": [0.0] * 12,
                "foot_contact": [True] * 4,
                "qpos": [], "qvel": [], "terrain": "flat",
                "episode": int(k >= switch),
                "fallen": False,
            }, log_time=ns, publish_time=ns)
        writer.finish()

    sensors, truths = benchmark.read_mcap(str(path))
    assert len(sensors) == len(truths) == ticks
    scores, dt = benchmark.replay(sensors, truths, noise_scale=0.0, seed=0)
    assert abs(dt - CONTROL_DT) < 1e-9
    # The estimator restarts with each episode and is scored once valid again.
    converge = EstimatorParams().converge_ticks
    assert scores.ticks[0] == 2 * (switch - converge + 1)
    assert np.sqrt(scores.v_sq[0] / scores.ticks[0]) < 0.05
    assert scores.tilt_sum[0] / scores.ticks[0] < 1.0
    assert scores.contact_hits[0] == scores.ticks[0]
