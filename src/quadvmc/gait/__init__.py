"""Gaits: contact schedules, swing trajectories and the body's reference motion.

The paper's trot (section 4, eq. (42)-(47)) lives in :mod:`quadvmc.gait.trot`.
"""

from quadvmc.gait.trot import (
    STANCE_PROFILES,
    SWING_PAIRS,
    GaitParams,
    TrotGait,
    compound_cycloid_swing,
    cycloid,
    cycloid_lift,
    cycloid_stance,
    homogeneous_transform,
    linear_stance,
    rotation_axis_angle,
    trot_body,
    trot_half,
    trot_targets,
    world_to_body,
)

__all__ = [
    "STANCE_PROFILES",
    "SWING_PAIRS",
    "GaitParams",
    "TrotGait",
    "compound_cycloid_swing",
    "cycloid",
    "cycloid_lift",
    "cycloid_stance",
    "homogeneous_transform",
    "linear_stance",
    "rotation_axis_angle",
    "trot_body",
    "trot_half",
    "trot_targets",
    "world_to_body",
]
