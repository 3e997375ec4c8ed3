"""MuJoCo's interactive viewer on robot 0 of a backend that can be drawn (``Viewable``).

The one place above the backend boundary that touches MuJoCo objects; needs a display.
"""

from __future__ import annotations

import mujoco
import mujoco.viewer

from lta_core.backend_interface import Viewable


class Viewer:
    def __init__(self, backend: Viewable) -> None:
        self.backend = backend
        self.data = mujoco.MjData(backend.model)
        backend.fill_data(0, self.data)
        self.handle = mujoco.viewer.launch_passive(backend.model, self.data)

    def sync(self) -> None:
        """Show the backend's current state, while the window is open."""
        if self.handle.is_running():
            self.backend.fill_data(0, self.data)
            self.handle.sync()

    def close(self) -> None:
        self.handle.close()
