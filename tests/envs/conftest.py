"""MuJoCo fixes its OpenGL backend when first imported; importing the Car package first lets it pick
headless EGL on machines without a display, even though some test modules import ``mujoco`` directly."""

import safe_curricula.envs.car  # noqa: F401
