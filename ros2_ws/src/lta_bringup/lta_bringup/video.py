"""Render a recording's ground truth to MP4, headless (MuJoCo with OSMesa, no display needed).

Used by ``python -m lta_bringup.analyze RUN.mcap -o DIR --video``. Needs Debian's libosmesa6
(``apt-get install libosmesa6``); the MP4 encoder comes with the imageio-ffmpeg wheel.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FPS = 30
WIDTH, HEIGHT = 480, 360
GROUND_SQUARE = 0.5     # checker square of the ground [m]: the robot's speed shows against it


@dataclass(frozen=True)
class CheckeredGround:
    """A terrain that ``build_model`` adds with a checker texture on every ground geom (the floor
    or heightfield and the blocks): the untextured floor hid the motion under a following camera."""

    terrain: object     # lta_sim.terrain.Terrain

    def add_to_spec(self, spec, **collision) -> None:
        import mujoco

        self.terrain.add_to_spec(spec, **collision)
        spec.add_texture(name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D,
                         builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                         rgb1=[0.42, 0.5, 0.58], rgb2=[0.62, 0.7, 0.78])
        material = spec.add_material(name="checker", texuniform=True,
                                     # one texture holds 2 x 2 squares; texuniform: repeats per metre
                                     texrepeat=[0.5 / GROUND_SQUARE, 0.5 / GROUND_SQUARE])
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
        for geom in spec.worldbody.geoms:
            geom.material, geom.rgba = "checker", [1, 1, 1, 1]


def osmesa_problem() -> str | None:
    """Why headless rendering cannot work here, or None."""
    import ctypes.util

    if ctypes.util.find_library("OSMesa") is None:
        return "headless rendering needs OSMesa: apt-get install libosmesa6"
    return None


def render_video(qpos: np.ndarray, times: np.ndarray, terrain: str, out: Path, seed: int = 0) -> Path:
    """Frames of the base and joints in ``qpos`` (T, nq) at ``FPS`` on a checkered ground, the
    camera following the robot."""
    import imageio.v2 as imageio
    import mujoco

    if os.environ.get("MUJOCO_GL") != "osmesa":
        raise RuntimeError("set MUJOCO_GL=osmesa before mujoco is imported (analyze --video does)")

    from lta_sim.model import build_model
    from lta_sim.terrain import make_terrain

    model = build_model(CheckeredGround(make_terrain(terrain, seed)), render=True)
    model.vis.global_.offwidth, model.vis.global_.offheight = WIDTH, HEIGHT
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body("trunk").id
    # Tracking: the camera keeps its offset from the trunk, so the robot stays in frame and the
    # ground moves past; seen from the side and behind, forward speed reads as the squares passing.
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
