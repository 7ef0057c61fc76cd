"""Gaits: contact schedules, swing trajectories and the body's reference motion.

The interface is :mod:`quadvmc.gait.base` (its docstring says how to add a gait), the
registry :mod:`quadvmc.gait.registry`. Registered: ``trot``, the paper's trot (section
4, eq. (42)-(47), :mod:`quadvmc.gait.trot`), and the periodic gaits ``periodic``,
``walk``, ``pace``, ``bound`` and ``pronk`` (:mod:`quadvmc.gait.periodic`). A run's
velocity command over time is a :class:`CommandSchedule` (:mod:`quadvmc.gait.command`).
"""

from quadvmc.gait.base import (
    SCHEDULE_FIELDS,
    Gait,
    GaitCommand,
    GaitSchedule,
    schedule_views,
)
from quadvmc.gait.command import (
    COMMAND_FIELDS,
    CommandSchedule,
    CommandSegment,
    CommandStep,
    command_columns,
)
from quadvmc.gait.periodic import PRESETS, PeriodicGait, PeriodicParams, make_periodic
from quadvmc.gait.registry import GaitSpec, gait_names, gait_spec, make_gait, register_gait
from quadvmc.gait.swing import cycloid, cycloid_lift, swing_foot_into
from quadvmc.gait.trot import (
    STANCE_PROFILES,
    SWING_PAIRS,
    GaitParams,
    TrotGait,
    compound_cycloid_swing,
    cycloid_stance,
    homogeneous_transform,
    linear_stance,
    make_trot,
    rotation_axis_angle,
    trot_body,
    trot_half,
    trot_schedule_into,
    trot_targets,
    world_to_body,
)

register_gait("trot", GaitParams, make_trot, "the paper's trot, eq. (42)-(47)")
for _name, (_params, _description) in PRESETS.items():
    register_gait(_name, PeriodicParams, make_periodic, _description, _params)

__all__ = [
    "COMMAND_FIELDS",
    "CommandSchedule",
    "CommandSegment",
    "CommandStep",
    "command_columns",
    "PRESETS",
    "SCHEDULE_FIELDS",
    "STANCE_PROFILES",
    "SWING_PAIRS",
    "Gait",
    "GaitCommand",
    "GaitParams",
    "GaitSchedule",
    "GaitSpec",
    "PeriodicGait",
    "PeriodicParams",
    "TrotGait",
    "compound_cycloid_swing",
    "cycloid",
    "cycloid_lift",
    "cycloid_stance",
    "gait_names",
    "gait_spec",
    "homogeneous_transform",
    "linear_stance",
    "make_gait",
    "make_periodic",
    "make_trot",
    "register_gait",
    "rotation_axis_angle",
    "schedule_views",
    "swing_foot_into",
    "trot_body",
    "trot_half",
    "trot_schedule_into",
    "trot_targets",
    "world_to_body",
]
