"""Robot descriptions: any quadruped's legs as screw axes, home poses and link inertias.

A :class:`RobotDescription` is what a robot file (URDF, MJCF) or the paper's
:class:`~quadvmc.model.params.RobotParams` says about the robot, in the form the
product of exponentials needs (paper section 2, Lynch & Park ch. 4 and 8):

* per leg, the joint chain from the base outward with the file's zero and sign: the
  screw axes S_i = [w_i; -w_i x q_i] (6, 3) in the base link's frame {s} and the home
  pose M_sb (4, 4) of the foot point (the origin of the leg's foot link);
* the mass, centre of mass and inertia of each moving link at the home configuration
  (fixed children merged in), in {s};
* joint and effort limits.

Files are read by :func:`quadvmc.load_robot` (MuJoCo's compiler, in ``sim/``); this
module holds the numbers and the tree-to-legs logic, numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from quadvmc.errors import ParameterError
from quadvmc.model.params import LEG_NAMES, LinkInertia, RobotParams

JOINTS_PER_LEG = 3
"""Joints of one leg (hip abduction, hip flexion, knee in the usual family)."""

AXIS_TOL = 1e-9
"""Tolerance on unit axes and on the tree's geometry tests [m or 1]."""


def _frozen(a: object, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.shape != shape:
        raise ParameterError("description", arr.shape, f"expected shape {shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LinkMass:
    """Mass properties of one rigid link at the home configuration, in the base frame {s}.

    Attributes:
        mass: Mass [kg].
        com: Centre of mass (3,) in {s} [m].
        inertia: Inertia (3, 3) about the centre of mass, in {s} axes [kg m^2].
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass >= 0.0):
            raise ParameterError("mass", self.mass, "expected a non-negative mass [kg]")
        object.__setattr__(self, "com", _frozen(self.com, (3,)))
        object.__setattr__(self, "inertia", _frozen(self.inertia, (3, 3)))

    @property
    def G(self) -> np.ndarray:
        """Spatial inertia (6, 6) in a frame at the CoM with {s} axes, twists [w; v] (eq. 29)."""
        G = np.zeros((6, 6))
        G[:3, :3] = self.inertia
        G[3:, 3:] = self.mass * np.eye(3)
        return G


def combine(parts: Sequence[LinkMass]) -> LinkMass:
    """One rigid body's mass properties from rigidly joined parts (the parallel-axis rule)."""
    m = float(sum(p.mass for p in parts))
    if m <= 0.0:
        return LinkMass(0.0, np.zeros(3), np.zeros((3, 3)))
    c = np.sum([p.mass * p.com for p in parts], axis=0) / m
    I = np.zeros((3, 3))
    for p in parts:
        d = p.com - c
        I += p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return LinkMass(m, c, I)


@dataclass(frozen=True, eq=False)
class LegDescription:
    """One leg: three joints from the base outward and its foot point.

    Attributes:
        name: Leg name, one of LF, RF, LH, RH (from the hip's side and end, not the file).
        joint_names: The file's joint names (3,), base outward.
        foot_link: The file's name of the foot link (its origin is the foot point).
        S: Screw axes (6, 3) [w; v] in {s}, columns base outward (eq. 13).
        M: Home pose (4, 4) of the foot frame in {s} at zero angles (eq. 11).
        links: Mass properties of the three moving links (fixed children merged in).
        limits: Joint limits (3, 2) [rad].
        effort_limits: Joint torque limits (3,) [N m] (inf where the file gives none).
        theta_stand: A standing configuration (3,) [rad]: the IK's preferred branch.
    """

    name: str
    joint_names: tuple[str, str, str]
    foot_link: str
    S: np.ndarray
    M: np.ndarray
    links: tuple[LinkMass, LinkMass, LinkMass]
    limits: np.ndarray
    effort_limits: np.ndarray
    theta_stand: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "S", _frozen(self.S, (6, JOINTS_PER_LEG)))
        object.__setattr__(self, "M", _frozen(self.M, (4, 4)))
        object.__setattr__(self, "limits", _frozen(self.limits, (JOINTS_PER_LEG, 2)))
        object.__setattr__(self, "effort_limits", _frozen(self.effort_limits, (JOINTS_PER_LEG,)))
        object.__setattr__(self, "theta_stand", _frozen(self.theta_stand, (JOINTS_PER_LEG,)))

    @property
    def joint_points(self) -> np.ndarray:
        """A point (3, 3) [m] on each joint axis in {s} at home (rows), nearest the {s} origin."""
        w, v = self.S[:3].T, self.S[3:].T
        return np.cross(w, v)  # v = -w x q, so w x v = q - (w.q) w for a unit w

    @property
    def mass(self) -> float:
        """The leg's mass [kg]."""
        return float(sum(link.mass for link in self.links))


@dataclass(frozen=True, eq=False)
class RobotDescription:
    """A quadruped's model: its base and four legs, in the base link's frame {s}.

    Attributes:
        name: The robot's name (the registry's, or the file's stem).
        source: Where it came from: a file path, or "paper".
        base_link: The file's name of the base link (the frame {s}).
        base: Mass properties of the base (fixed children merged in), in {s}.
        legs: The four legs in the paper's order RF, LF, LH, RH.
        foot_radius: Radius [m] of the foot contact spheres.
    """

    name: str
    source: str
    base_link: str
    base: LinkMass
    legs: tuple[LegDescription, ...]
    foot_radius: float

    def __post_init__(self) -> None:
        names = tuple(leg.name for leg in self.legs)
        if names != LEG_NAMES:
            raise ParameterError("legs", names, f"expected one leg each, in order {LEG_NAMES}")

    def leg(self, name: str) -> LegDescription:
        """One leg by name (RF, LF, LH, RH)."""
        for leg in self.legs:
            if leg.name == name:
                return leg
        raise ParameterError("leg", name, f"expected one of {LEG_NAMES}")

    @property
    def total_mass(self) -> float:
        """Mass [kg] of the base and the four legs."""
        return self.base.mass + sum(leg.mass for leg in self.legs)

    def segment_lengths(self) -> tuple[float, float]:
        """Mean thigh (joint 2 to 3) and shank (joint 3 to foot) lengths [m] at home."""
        thigh, shank = [], []
        for leg in self.legs:
            q = leg.joint_points
            w = leg.S[:3, 1]
            # distances between the parallel axes' lines, and from the last one to the foot
            d23 = q[2] - q[1]
            d3f = leg.M[:3, 3] - q[2]
            thigh.append(float(np.linalg.norm(d23 - (d23 @ w) * w)))
            shank.append(float(np.linalg.norm(d3f - (d3f @ w) * w)))
        return float(np.mean(thigh)), float(np.mean(shank))

    def standing_height(self) -> float:
        """Height [m] of the base origin over flat ground with the legs at theta_stand."""
        from quadvmc.model.screws import poe_fk

        z = [poe_fk(leg.S, leg.M, leg.theta_stand)[2, 3] for leg in self.legs]
        return float(-np.mean(z) + self.foot_radius)


# ------------------------------------------------------------------ from a tree


@dataclass(frozen=True, eq=False)
class TreeJoint:
    """A revolute joint of a kinematic tree at the home configuration, in {s}.

    Attributes:
        name: The file's joint name.
        axis: Unit axis (3,) in {s}.
        point: A point (3,) on the axis in {s} [m].
        limits: (low, high) [rad].
        effort: Torque limit [N m] (inf: none given).
    """

    name: str
    axis: np.ndarray
    point: np.ndarray
    limits: tuple[float, float]
    effort: float


@dataclass(frozen=True, eq=False)
class TreeBody:
    """A body of a kinematic tree at the home configuration, in {s}.

    Attributes:
        name: The file's body (link) name.
        parent: Index of the parent body (-1 for the base).
        position: Origin (3,) of the body frame in {s} [m].
        rotation: Orientation (3, 3) of the body frame in {s}.
        mass: The body's own mass properties in {s}.
        joint: The revolute joint that moves it relative to its parent, or None (fixed).
    """

    name: str
    parent: int
    position: np.ndarray
    rotation: np.ndarray
    mass: LinkMass
    joint: TreeJoint | None


def legs_from_tree(
    bodies: Sequence[TreeBody],
    name: str,
    source: str,
    foot_radius: float,
    theta_stand: dict[str, Sequence[float]] | None = None,
) -> RobotDescription:
    """Find the four legs of a kinematic tree and describe the robot.

    Bodies are in tree order (a parent before its children), the base first. A leg is
    a chain of three revolute joints from the base outward; its foot link is the fixed
    descendant of the last moving link whose name says "foot", else the one farthest
    from the last joint. Legs are named by their hip's side (y) and end (x) in {s}.

    Args:
        bodies: The tree, base first.
        name: The robot's name.
        source: Where the tree came from (for errors and the description).
        foot_radius: Foot contact sphere radius [m].
        theta_stand: Standing configuration per leg name (default zeros).

    Raises:
        ParameterError: Not four 3-joint legs, one per corner (names the source).
    """
    n = len(bodies)
    if n == 0 or bodies[0].parent != -1:
        raise ParameterError("robot", source, "expected a tree with the base first")
    children: list[list[int]] = [[] for _ in range(n)]
    for i, b in enumerate(bodies[1:], start=1):
        if not 0 <= b.parent < i:
            raise ParameterError("robot", source, f"body {b.name!r}: parent after child")
        children[b.parent].append(i)
    # chain of moving bodies from the base to each body; the nearest moving ancestor
    chain: list[tuple[int, ...]] = [()] * n
    for i, b in enumerate(bodies):
        up = chain[b.parent] if i else ()
        chain[i] = up + ((i,) if b.joint is not None else ())
    deep = [bodies[i].name for i in range(n) if len(chain[i]) > JOINTS_PER_LEG]
    if deep:
        raise ParameterError(
            "robot", source, f"a chain of more than three joints, to {deep[0]!r}: not a quadruped"
        )
    tips = [i for i in range(n) if len(chain[i]) == JOINTS_PER_LEG and bodies[i].joint]
    moving = {i for i in range(n) if bodies[i].joint is not None}
    in_legs = {j for t in tips for j in chain[t]}
    if len(tips) != 4 or moving != in_legs:
        stray = sorted(bodies[i].name for i in moving - in_legs)
        raise ParameterError(
            "robot",
            source,
            f"expected four legs of three revolute joints from the base, found {len(tips)}"
            + (f" (joints outside them move {stray})" if stray else ""),
        )
    legs: dict[str, LegDescription] = {}
    stand = theta_stand or {}
    for tip in tips:
        joints = [bodies[k].joint for k in chain[tip]]
        assert all(j is not None for j in joints)
        jj = [j for j in joints if j is not None]
        # the leg's corner from its foot's home position in {s}, not from names
        feet = [k for k in range(n) if chain[k] == chain[tip] and _below(bodies, k, tip)]
        foot = _pick_foot(bodies, feet, jj[-1].point)
        p_foot = bodies[foot].position
        corner = ("L" if p_foot[1] > 0 else "R") + ("F" if p_foot[0] > 0 else "H")
        if abs(p_foot[0]) < AXIS_TOL or abs(p_foot[1]) < AXIS_TOL:
            raise ParameterError("robot", source, f"foot {bodies[foot].name!r} on an axis of {{s}}")
        if corner in legs:
            raise ParameterError("robot", source, f"two legs at the {corner} corner")
        S = np.column_stack([np.concatenate([j.axis, -np.cross(j.axis, j.point)]) for j in jj])
        M = np.eye(4)
        M[:3, :3] = bodies[foot].rotation
        M[:3, 3] = p_foot
        link_parts: list[list[LinkMass]] = [[], [], []]
        for k in range(n):
            c = chain[k]
            if c and c[0] == chain[tip][0]:
                link_parts[len(c) - 1].append(bodies[k].mass)
        links = tuple(combine(parts) for parts in link_parts)
        legs[corner] = LegDescription(
            name=corner,
            joint_names=(jj[0].name, jj[1].name, jj[2].name),
            foot_link=bodies[foot].name,
            S=S,
            M=M,
            links=(links[0], links[1], links[2]),
            limits=np.array([j.limits for j in jj], dtype=float),
            effort_limits=np.array([j.effort for j in jj], dtype=float),
            theta_stand=np.asarray(stand.get(corner, np.zeros(3)), dtype=float),
        )
    base = combine([bodies[k].mass for k in range(n) if not chain[k]])
    return RobotDescription(
        name=name,
        source=source,
        base_link=bodies[0].name,
        base=base,
        legs=tuple(legs[leg] for leg in LEG_NAMES),
        foot_radius=foot_radius,
    )


def _below(bodies: Sequence[TreeBody], k: int, tip: int) -> bool:
    """Whether body k is the tip or one of its descendants."""
    while k >= 0:
        if k == tip:
            return True
        k = bodies[k].parent
    return False


def _pick_foot(bodies: Sequence[TreeBody], candidates: list[int], knee: np.ndarray) -> int:
    """The foot link among the last moving link's fixed descendants (itself included)."""
    named = [k for k in candidates if "foot" in bodies[k].name.lower()]
    pool = named or candidates
    return max(pool, key=lambda k: float(np.linalg.norm(bodies[k].position - knee)))


# ------------------------------------------------------------ from RobotParams


def description_from_params(robot: RobotParams, name: str = "paper") -> RobotDescription:
    """The description of a :class:`RobotParams` robot (the paper's by default).

    Its screw axes and home poses are those of eq. (11)-(13) and Table 3; the links'
    masses are :class:`~quadvmc.model.params.LinkInertia` placed at their joints.
    """
    from quadvmc.model.kinematics import LegKinematics

    def placed(link: LinkInertia, origin: np.ndarray) -> LinkMass:
        return LinkMass(link.mass, origin + np.asarray(link.com), np.diag(link.inertia))

    legs = []
    for leg in LEG_NAMES:
        kin = LegKinematics(robot, leg)
        q = kin.joint_points_home
        links = (
            placed(robot.hip_link, q[0]),
            placed(robot.thigh, q[1]),
            placed(robot.calf, q[2]),
        )
        stand = np.array([0.0, -0.65, 1.3]) * np.array([1.0, 1.0, kin.knee])
        legs.append(
            LegDescription(
                name=leg,
                joint_names=(f"{leg}_hip", f"{leg}_thigh", f"{leg}_calf"),
                foot_link=f"{leg}_foot",
                S=kin.S_s,
                M=kin.M_sb,
                links=links,
                limits=kin.limits,
                effort_limits=np.asarray(robot.torque_limits, dtype=float),
                theta_stand=stand,
            )
        )
    return RobotDescription(
        name=name,
        source=name,
        base_link="trunk",
        base=placed(robot.trunk, np.zeros(3)),
        legs=tuple(legs),
        foot_radius=robot.foot_radius,
    )
