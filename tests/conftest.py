import os

# MuJoCo fixes its GL backend at first import: headless rendering needs EGL chosen first.
os.environ.setdefault("MUJOCO_GL", "egl")
