"""The simulated robot: a MuJoCo arm generated from the robot config, an orchard scene, SimRobot."""

import os

# Headless by default: the camera renders through EGL unless the user chose another GL back-end.
os.environ.setdefault("MUJOCO_GL", "egl")
