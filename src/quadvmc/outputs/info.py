"""The text of ``quadvmc info``: parameters, nominal stance, standing torques."""

from __future__ import annotations

import numpy as np

from quadvmc.model.params import JOINT_NAMES, LEG_NAMES, RobotParams
from quadvmc.model.quadruped import Quadruped


def robot_info(robot: RobotParams, stance_height: float) -> str:
    """A readable summary of a robot at its nominal stance."""
    q = Quadruped(robot)
    feet = q.nominal_feet(stance_height)
    theta = q.ik(feet)
    tau = q.standing_torques(theta)
    lines = [
        "quadvmc robot",
        f"  body 2a x 2b x 2h = {2 * robot.a:.3f} x {2 * robot.b:.3f} x {2 * robot.h:.3f} m",
        f"  legs l1, l2, l3 = {robot.l1:.3f}, {robot.l2:.3f}, {robot.l3:.3f} m, "
        f"foot radius {robot.foot_radius:.3f} m",
        f"  mass: trunk {robot.trunk.mass:.1f} kg, per leg hip {robot.hip_link.mass:.1f} + "
        f"thigh {robot.thigh.mass:.1f} + calf {robot.calf.mass:.1f} kg, "
        f"total {robot.total_mass:.1f} kg",
        f"  trunk inertia diag {tuple(round(i, 3) for i in robot.trunk.inertia)} kg m^2",
        f"  torque limits {robot.torque_limits} N m, knee branch {robot.knee_sign}",
        "",
        f"nominal stance: feet {stance_height:.3f} m below the hips "
        f"(CoM {robot.h + stance_height + robot.foot_radius:.3f} m above the ground)",
        f"  {'leg':<4}{'foot in {s} [m]':>28}   {'theta [rad]':>27}",
    ]
    for i, n in enumerate(LEG_NAMES):
        f = " ".join(f"{v:+.3f}" for v in feet[i])
        t = " ".join(f"{v:+.4f}" for v in theta[i])
        lines.append(f"  {n:<4}{f:>28}   {t:>27}")
    lines += [
        "",
        "torques holding the weight on four legs [N m]:",
        f"  {'leg':<4}" + "".join(f"{j:>10}" for j in JOINT_NAMES),
    ]
    for i, n in enumerate(LEG_NAMES):
        lines.append(f"  {n:<4}" + "".join(f"{v:>10.2f}" for v in tau[i]))
    lines.append(
        f"  (vertical load per foot {robot.total_mass * 9.81 / 4:.1f} N; "
        f"max |tau| {np.abs(tau).max():.1f} N m)"
    )
    return "\n".join(lines)
