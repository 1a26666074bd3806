"""Test configuration: headless rendering on the CPU (EGL), set before mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
