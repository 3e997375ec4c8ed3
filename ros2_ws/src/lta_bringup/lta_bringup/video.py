"""Render a recording's ground truth to MP4, headless (MuJoCo with OSMesa, no display needed).

Used by ``python -m lta_bringup.analyze RUN.mcap -o DIR --video``. Needs Debian's libosmesa6
(``apt-get install libosmesa6``); the MP4 encoder comes with the imageio-ffmpeg wheel.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

FPS = 30
WIDTH, HEIGHT = 480, 360


def osmesa_problem() -> str | None:
    """Why headless rendering cannot work here, or None."""
    import ctypes.util

    if ctypes.util.find_library("OSMesa") is None:
        return "headless rendering needs OSMesa: apt-get install libosmesa6"
    return None


def render_video(qpos: np.ndarray, times: np.ndarray, terrain: str, out: Path, seed: int = 0) -> Path:
    """Frames of the base and joints in ``qpos`` (T, nq) at ``FPS``, the camera following the robot."""
    import imageio.v2 as imageio
    import mujoco

    if os.environ.get("MUJOCO_GL") != "osmesa":
        raise RuntimeError("set MUJOCO_GL=osmesa before mujoco is imported (analyze --video does)")

    from lta_sim.model import build_model
    from lta_sim.terrain import make_terrain

    model = build_model(make_terrain(terrain, seed), render=True)
    model.vis.global_.offwidth, model.vis.global_.offheight = WIDTH, HEIGHT
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body("trunk").id
    camera.distance, camera.elevation, camera.azimuth = 1.6, -20.0, 120.0
    frame_times = np.arange(times[0], times[-1], 1.0 / FPS)
    indices = np.searchsorted(times, frame_times)
    with mujoco.Renderer(model, HEIGHT, WIDTH) as renderer, \
            imageio.get_writer(out, fps=FPS, codec="libx264", quality=7, macro_block_size=8) as writer:
        for i in indices:
            data.qpos[:] = qpos[i]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            writer.append_data(renderer.render())
    return out
