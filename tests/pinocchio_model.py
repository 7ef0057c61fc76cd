"""Test helper: a Pinocchio model of the robot, built programmatically from RobotParams.

Independent of quadvmc's kinematics and of the MJCF generator: the joint
placements, axes and inertias are written down here again from the conventions
(hip joint at (iota a, m b, -h) in {s}, axis (-m, 0, 0); thigh joint l1 below it
and knee l2 further down, both about (0, -iota, 0); foot l3 below the knee; every
joint frame parallel to {s} at zero angles).

Pinocchio's spatial vectors are [linear; angular]; quadvmc's are [angular; linear].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from quadvmc.model.params import LEG_NAMES, LinkInertia, RobotParams, leg_signs


def _inertia(link: LinkInertia) -> pin.Inertia:
    return pin.Inertia(
        float(link.mass), np.asarray(link.com, dtype=float), np.diag(np.asarray(link.inertia))
    )


def _se3(p: Sequence[float] | np.ndarray) -> pin.SE3:
    return pin.SE3(np.eye(3), np.asarray(p, dtype=float))


def build_model(
    robot: RobotParams, legs: Sequence[str] = LEG_NAMES, floating: bool = False
) -> pin.Model:
    """Pinocchio model of the trunk and some legs.

    Args:
        robot: Robot parameters.
        legs: Legs to add (all four by default).
        floating: True adds a free-flyer joint "root" carrying the trunk inertia;
            False fixes the trunk frame {s} to the universe (the trunk inertia is then
            irrelevant and left out).

    Returns:
        The model; joints are named "<leg>_hip", "<leg>_thigh", "<leg>_calf", the foot
        frames "<leg>_foot".
    """
    model = pin.Model()
    model.name = "quadvmc_reference"
    base = 0
    if floating:
        base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
        model.appendBodyToJoint(base, _inertia(robot.trunk), pin.SE3.Identity())
    for leg in legs:
        s = leg_signs(leg)
        p_hip = np.array([s.iota * robot.a, s.m * robot.b, -robot.h])
        hip_axis = np.array([-float(s.m), 0.0, 0.0])
        pitch_axis = np.array([0.0, -float(s.iota), 0.0])
        j_hip = model.addJoint(
            base, pin.JointModelRevoluteUnaligned(hip_axis), _se3(p_hip), f"{leg}_hip"
        )
        model.appendBodyToJoint(j_hip, _inertia(robot.hip_link), pin.SE3.Identity())
        j_thigh = model.addJoint(
            j_hip,
            pin.JointModelRevoluteUnaligned(pitch_axis),
            _se3((0.0, 0.0, -robot.l1)),
            f"{leg}_thigh",
        )
        model.appendBodyToJoint(j_thigh, _inertia(robot.thigh), pin.SE3.Identity())
        j_calf = model.addJoint(
            j_thigh,
            pin.JointModelRevoluteUnaligned(pitch_axis),
            _se3((0.0, 0.0, -robot.l2)),
            f"{leg}_calf",
        )
        model.appendBodyToJoint(j_calf, _inertia(robot.calf), pin.SE3.Identity())
        model.addFrame(
            pin.Frame(f"{leg}_foot", j_calf, _se3((0.0, 0.0, -robot.l3)), pin.FrameType.OP_FRAME)
        )
    return model


def leg_v_indices(model: pin.Model, leg: str) -> np.ndarray:
    """Indices (3,) of a leg's hip, thigh and calf in Pinocchio's v (and q) vectors."""
    idx = []
    for j in ("hip", "thigh", "calf"):
        jid = model.getJointId(f"{leg}_{j}")
        assert jid < model.njoints, f"{leg}_{j}"
        idx.append(model.joints[jid].idx_v)
    return np.array(idx)


def leg_q_indices(model: pin.Model, leg: str) -> np.ndarray:
    """Indices (3,) of a leg's joint angles in Pinocchio's q vector."""
    return np.array(
        [model.joints[model.getJointId(f"{leg}_{j}")].idx_q for j in ("hip", "thigh", "calf")]
    )


def set_gravity(model: pin.Model, gravity: Sequence[float] | np.ndarray) -> None:
    """Set the model's gravity (3,) [m/s^2], expressed in the universe frame."""
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))


def motion_to_w_v(J: np.ndarray) -> np.ndarray:
    """Reorder Pinocchio's [v; w] rows into quadvmc's [w; v]."""
    return np.vstack([J[3:], J[:3]])


def force_to_m_f(f: pin.Force) -> np.ndarray:
    """A Pinocchio force as quadvmc's wrench [m; f] (6,)."""
    return np.concatenate([f.angular, f.linear])
