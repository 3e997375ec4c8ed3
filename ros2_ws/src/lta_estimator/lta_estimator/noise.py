"""Sensor noise of the paper's Supplementary Table 4, applied to sigma.

The paper adds noise only to the estimator's input sigma (Methods, Policy Training), so the
training env and the benchmarks call this one function on what the backend measured.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lta_core.state import SensorData

# Standard deviations of Supplementary Table 4 (each value: std * N(0, 1)).
NOISE_STD = {
    "gyro": 0.015,           # omega_B [rad/s]
    "accelerometer": 0.015,  # v_dot_B [m/s^2]
    "q": 0.005,              # [rad]
    "q_dot": 0.15,           # [rad/s]
    "tau": 1.0,              # [N m]
    "foot_force": 1.0,       # f_grf [N]
}


def add_sensor_noise(
    sensor: SensorData, rng: np.random.Generator, scale: float = 1.0
) -> SensorData:
    """A copy of sensor with Table 4 noise times scale added; foot forces stay >= 0."""
    noisy = {
        name: getattr(sensor, name) + scale * std * rng.standard_normal(getattr(sensor, name).shape)
        for name, std in NOISE_STD.items()
    }
    # A load cell cannot read a pull: clip what the noise pushed below zero.
    noisy["foot_force"] = np.maximum(noisy["foot_force"], 0.0)
    return dataclasses.replace(sensor, **noisy)
