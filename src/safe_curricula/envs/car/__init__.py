"""Car-robot navigation tasks on MuJoCo 3.x, rebuilt from Safety-Gymnasium (car_tasks.md).

MuJoCo picks its OpenGL backend when it is first imported; on a Linux machine without a display
the default (GLFW) cannot render, so headless offscreen EGL is chosen unless the user set
``MUJOCO_GL`` themselves.
"""

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
