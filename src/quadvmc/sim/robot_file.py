"""Robot files (URDF, MJCF) read by MuJoCo's own compiler into robot descriptions.

MuJoCo compiles both formats (it is already a dependency, and its compiled model is
the one the simulation steps), so the description and the simulated robot come from
one parse. The file is loaded as an ``MjSpec`` with ``fusestatic="false"`` (foot links
stay bodies), ``inertiafromgeom="false"`` for URDF (links without ``<inertial>`` have
no mass, as in the file) and mesh geoms dropped (MuJoCo cannot decode Collada, and the
model layer needs none). A fixed body whose inertia MuJoCo refuses (not positive
definite, or breaking the triangle inequality) is merged into the body it is welded to,
which leaves every moving link's mass properties as the file gives them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quadvmc.errors import ParameterError
from quadvmc.model.description import (
    LinkMass,
    RobotDescription,
    TreeBody,
    TreeJoint,
    combine,
    description_from_params,
    legs_from_tree,
)
from quadvmc.model.params import paper_robot
from quadvmc.model.robots import DEFAULT_ROBOT, ROBOTS, RobotEntry, robot_file

if TYPE_CHECKING:
    import mujoco

MIN_INERTIA = 1e-12
"""Smallest principal moment [kg m^2] MuJoCo is given for a body of its own."""

DEFAULT_FOOT_RADIUS = 0.02
"""Foot contact radius [m] of a robot file that is not registered."""


def load_robot(source: str | Path = DEFAULT_ROBOT) -> RobotDescription:
    """A robot description from a registered name or a ``.urdf`` / MuJoCo ``.xml`` file.

    Args:
        source: ``paper`` (the default), a name in :data:`quadvmc.model.robots.ROBOTS`,
            or a path.

    Raises:
        ParameterError: An unknown name, a missing or unreadable file, or a robot that
            is not a quadruped of four 3-joint legs (names the source).
        SetupError: A registered robot's package (example-robot-data) is missing.
    """
    text = str(source)
    entry: RobotEntry | None = ROBOTS.get(text)
    if entry is not None and not entry.path:
        return description_from_params(paper_robot(), entry.name)
    path = robot_file(text) if entry is not None else Path(text)
    return read_robot_file(path, entry)


def _spec(path: Path) -> mujoco.MjSpec:
    """The file as an MjSpec, prepared for the model layer (see the module docstring)."""
    import mujoco

    suffix = path.suffix.lower()
    if suffix not in (".urdf", ".xml"):
        raise ParameterError("robot", str(path), "expected a registered name, .urdf or .xml")
    if not path.is_file():
        raise ParameterError("robot", str(path), "no such file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ParameterError("robot", str(path), f"MuJoCo cannot parse it: {exc}") from None
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    if suffix == ".urdf":
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    return spec


def _inertia_ok(I: np.ndarray) -> bool:
    ev = np.linalg.eigvalsh(0.5 * (I + I.T))
    return bool(ev[0] > MIN_INERTIA and ev[0] + ev[1] >= ev[2] * (1.0 + 1e-9))


def _body_masses(model: mujoco.MjModel, data: mujoco.MjData) -> list[LinkMass]:
    """Each body's mass properties in the world frame of ``data`` (its kinematics done)."""
    out = []
    for i in range(model.nbody):
        R = data.ximat[i].reshape(3, 3)
        out.append(
            LinkMass(
                float(model.body_mass[i]),
                np.array(data.xipos[i]),
                R @ np.diag(model.body_inertia[i]) @ R.T,
            )
        )
    return out


def _zero_pose(model: mujoco.MjModel) -> mujoco.MjData:
    """MjData at the file's zero: every hinge at 0, a free base where the file puts it."""
    import mujoco

    data = mujoco.MjData(model)
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            data.qpos[model.jnt_qposadr[j]] = 0.0
    mujoco.mj_kinematics(model, data)
    return data


def fix_inertias(spec: mujoco.MjSpec) -> list[str]:
    """Merge each fixed body's inertia that MuJoCo would refuse into its welded neighbour.

    The neighbour is the parent, or for the root its heaviest fixed child, which absorbs
    the root's instead. The rigid assembly's mass properties are unchanged.

    Returns:
        The names of the bodies whose inertia moved.
    """
    probe = spec.copy()
    probe.compiler.balanceinertia = True
    probe.compiler.boundinertia = MIN_INERTIA
    model = probe.compile()
    data = _zero_pose(model)
    world = _raw_masses(spec, model, data)
    moved: list[str] = []
    into: dict[int, int] = {}
    bodies = list(spec.bodies)
    jointless = [model.body_jntnum[i] == 0 for i in range(model.nbody)]
    for i in range(1, model.nbody):
        own = world[i]
        if own is None or _inertia_ok(own.inertia) or not jointless[i]:
            continue
        parent = int(model.body_parentid[i])
        if parent != 0:
            src, dst = i, parent
            while dst in into:  # the parent went into its own neighbour already
                dst = into[dst]
        else:
            kids = [k for k in range(model.nbody) if model.body_parentid[k] == i and jointless[k]]
            if not kids:
                continue
            src, dst = max(kids, key=lambda k: _mass_of(world[k])), i
        parts = [p for p in (world[src], world[dst]) if p is not None]
        merged = combine(parts)
        world[dst], world[src] = merged, None
        R, x = data.xmat[dst].reshape(3, 3), data.xpos[dst]
        I = R.T @ merged.inertia @ R
        b = bodies[dst]
        b.mass = merged.mass
        b.ipos = R.T @ (merged.com - x)
        b.iquat = [1.0, 0.0, 0.0, 0.0]
        b.inertia = [0.0, 0.0, 0.0]
        b.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        b.explicitinertial = True
        s = bodies[src]
        s.mass = 0.0
        s.inertia = [0.0, 0.0, 0.0]
        s.fullinertia = [np.nan] * 6
        s.explicitinertial = True
        into[src] = dst
        moved.append(s.name)
    return moved


def _mass_of(part: LinkMass | None) -> float:
    return part.mass if part is not None else 0.0


def _raw_masses(
    spec: mujoco.MjSpec, model: mujoco.MjModel, data: mujoco.MjData
) -> list[LinkMass | None]:
    """Each body's mass properties as the spec gives them, in the world frame."""
    import mujoco

    out: list[LinkMass | None] = [None]
    for i, b in enumerate(list(spec.bodies)[1:], start=1):
        R, x = data.xmat[i].reshape(3, 3), data.xpos[i]
        if b.mass <= 0.0:
            out.append(None)
            continue
        fi = np.asarray(b.fullinertia, dtype=float)
        if np.isfinite(fi[0]):
            I_b = np.array([[fi[0], fi[3], fi[4]], [fi[3], fi[1], fi[5]], [fi[4], fi[5], fi[2]]])
        else:
            q = np.asarray(b.iquat, dtype=float)
            Rq = np.empty(9)
            mujoco.mju_quat2Mat(Rq, q / np.linalg.norm(q))
            Rq3 = Rq.reshape(3, 3)
            I_b = Rq3 @ np.diag(np.asarray(b.inertia, dtype=float)) @ Rq3.T
        out.append(LinkMass(float(b.mass), x + R @ np.asarray(b.ipos), R @ I_b @ R.T))
    return out


def compile_robot(path: Path) -> mujoco.MjModel:
    """The robot file compiled by MuJoCo for the model layer (see the module docstring)."""
    spec = _spec(path)
    fix_inertias(spec)
    try:
        return spec.compile()
    except ValueError as exc:
        raise ParameterError("robot", str(path), f"MuJoCo cannot compile it: {exc}") from None


def _base_body(model: mujoco.MjModel, source: str) -> int:
    """The base: the one child of the world that carries joints below it."""
    kids = [
        i
        for i in range(1, model.nbody)
        if model.body_parentid[i] == 0
        and any(model.body_rootid[j] == i and model.body_jntnum[j] for j in range(model.nbody))
    ]
    if len(kids) != 1:
        raise ParameterError("robot", source, f"expected one articulated body, found {len(kids)}")
    return kids[0]


def read_robot_file(path: Path, entry: RobotEntry | None = None) -> RobotDescription:
    """The description of a robot file (see :func:`load_robot`)."""
    import mujoco

    source = str(path)
    model = compile_robot(path)
    data = _zero_pose(model)
    base = _base_body(model, source)
    R_wb, p_wb = data.xmat[base].reshape(3, 3), np.array(data.xpos[base])
    masses = _body_masses(model, data)

    def to_base(p: np.ndarray) -> np.ndarray:
        return R_wb.T @ (np.asarray(p) - p_wb)

    ids = [i for i in range(model.nbody) if model.body_rootid[i] == base]
    index = {b: k for k, b in enumerate(ids)}
    bodies: list[TreeBody] = []
    for i in ids:
        joint: TreeJoint | None = None
        nj = int(model.body_jntnum[i])
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or f"body{i}"
        if nj:
            j = int(model.body_jntadr[i])
            kind = model.jnt_type[j]
            if i == base and nj == 1 and kind == mujoco.mjtJoint.mjJNT_FREE:
                pass
            elif i == base or nj > 1 or kind != mujoco.mjtJoint.mjJNT_HINGE:
                raise ParameterError(
                    "robot", source, f"body {name!r}: expected one revolute joint or none"
                )
            else:
                limited = bool(model.jnt_limited[j])
                lim = tuple(model.jnt_range[j]) if limited else (-np.inf, np.inf)
                effort = (
                    float(max(abs(model.jnt_actfrcrange[j][0]), abs(model.jnt_actfrcrange[j][1])))
                    if model.jnt_actfrclimited[j]
                    else np.inf
                )
                joint = TreeJoint(
                    name=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}",
                    axis=R_wb.T @ data.xaxis[j],
                    point=to_base(data.xanchor[j]),
                    limits=(float(lim[0]), float(lim[1])),
                    effort=effort,
                )
        mass = masses[i]
        bodies.append(
            TreeBody(
                name=name,
                parent=-1 if i == base else index[int(model.body_parentid[i])],
                position=to_base(data.xpos[i]),
                rotation=R_wb.T @ data.xmat[i].reshape(3, 3),
                mass=LinkMass(mass.mass, to_base(mass.com), R_wb.T @ mass.inertia @ R_wb),
                joint=joint,
            )
        )
    stand: dict[str, Sequence[float]] = {}
    if entry is not None:
        stand = {"LF": entry.stand_front, "RF": entry.stand_front}
        stand |= {"LH": entry.stand_hind, "RH": entry.stand_hind}
    return legs_from_tree(
        bodies,
        name=entry.name if entry is not None else path.stem,
        source=source,
        foot_radius=entry.foot_radius if entry is not None else DEFAULT_FOOT_RADIUS,
        theta_stand=stand,
    )
