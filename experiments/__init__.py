"""Entry points: ``python -m experiments.<name>``."""

import os

# Headless machines (no display) render with EGL; MuJoCo reads MUJOCO_GL once, when it is imported.
if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
