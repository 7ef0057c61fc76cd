"""MuJoCo side of quadvmc: the model generated from the robot parameters.

Only this subpackage imports MuJoCo (and only inside the functions that need it).
"""

from quadvmc.sim.mjcf import (
    MjcfOptions,
    ModelIndex,
    actuator_names,
    all_joint_names,
    body_names,
    build_mjcf,
    default_trunk_height,
    foot_name,
    foot_names,
    joint_names,
    joint_sensor_names,
    load_model,
    servo_ctrl,
    touch_sensor_names,
    touch_site_name,
)

__all__ = [
    "MjcfOptions",
    "ModelIndex",
    "actuator_names",
    "all_joint_names",
    "body_names",
    "build_mjcf",
    "default_trunk_height",
    "foot_name",
    "foot_names",
    "joint_names",
    "joint_sensor_names",
    "load_model",
    "servo_ctrl",
    "touch_sensor_names",
    "touch_site_name",
]
