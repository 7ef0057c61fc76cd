"""MuJoCo model of the quadruped, generated from :class:`~quadvmc.model.params.RobotParams`.

The MJCF text is built from the parameters alone (one source of truth), so another
robot needs no new XML. Names, never positions or indices, are the interface to the
rest of the code; :class:`ModelIndex` maps them to MuJoCo ids and addresses.

Frames and names (all bodies have their axes parallel to the trunk at the zero
configuration; zero joint angles put each leg straight down):

* body ``trunk``: the body frame {s}, x forward, y left, z up, origin at the CoM;
  a free joint ``root`` unless :attr:`MjcfOptions.fixed_base`.
* body ``<leg>_hip``: origin at the hip joint p_hip = (iota a, m b, -h) in {s};
  hinge ``<leg>_hip`` about (-m, 0, 0) (Table 3).
* body ``<leg>_thigh``: origin at the thigh joint, p_hip + (0, 0, -l1);
  hinge ``<leg>_thigh`` about (0, -iota, 0).
* body ``<leg>_calf``: origin at the knee, p_hip + (0, 0, -l1 - l2);
  hinge ``<leg>_calf`` about (0, -iota, 0).
* site and geom ``<leg>_foot``: the foot sphere centre, p_hip + (0, 0, -(l1 + l2 + l3)).
* site ``imu`` at the {s} origin; sensors ``imu_quat``, ``imu_gyro``, ``imu_acc``,
  ``<leg>_<joint>_pos`` and ``<leg>_<joint>_vel``.
* actuators ``<leg>_<joint>``: joint position servos (see :func:`build_mjcf`).

Conventions at this boundary: MuJoCo quaternions are [w, x, y, z]; ``mj_jac*``
return the translational and rotational parts separately (convert to the core's
[w; v] twist order where they are used).
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from quadvmc.errors import ParameterError, check_finite, check_nonnegative, check_positive
from quadvmc.model.params import JOINT_NAMES, LEG_NAMES, LinkInertia, RobotParams, leg_signs
from quadvmc.sim.ground import (
    FRICTION_PATCH_GEOM,
    PATCH_THICKNESS,
    FrictionPatch,
    TerrainParams,
    height_grid,
)

if TYPE_CHECKING:
    import mujoco

INTEGRATORS: tuple[str, ...] = ("Euler", "RK4", "implicit", "implicitfast")
"""Integrators accepted by :class:`MjcfOptions` (MJCF spelling)."""

CONES: tuple[str, ...] = ("pyramidal", "elliptic")
"""Friction cone types accepted by :class:`MjcfOptions`."""

TRUNK_BODY = "trunk"
"""Name of the trunk body (frame {s})."""

ROOT_JOINT = "root"
"""Name of the trunk's free joint (absent with a fixed base)."""

IMU_SITE = "imu"
"""Name of the IMU site, at the {s} origin."""

FLOOR_GEOM = "floor"
"""Name of the floor plane geom."""

TRACK_CAMERA = "track"
"""Name of the camera that follows the trunk's CoM."""

TOUCH_SITE_SCALE = 1.5
"""Radius of a foot's touch-sensor site, in foot radii."""

IMU_SENSORS: tuple[str, ...] = ("imu_quat", "imu_gyro", "imu_acc")
"""IMU sensor names: orientation [w, x, y, z], angular velocity [rad/s] and
specific force [m/s^2], the last two in the IMU (= trunk) frame."""

# Collision bits: feet collide with the floor but not with each other.
_FOOT_CONTYPE = 2
_FOOT_CONAFFINITY = 1
_FLOOR_CONTYPE = 1
_FLOOR_CONAFFINITY = 2


MIN_TIMESTEP = 1e-5
"""Smallest physics time step [s] accepted (0.1 s of simulation per 10 000 steps)."""

MAX_TIMESTEP = 0.01
"""Largest physics time step [s] accepted (the servos' and contacts' stiffness needs less)."""


@dataclass(frozen=True)
class MjcfOptions:
    """Simulation settings of the generated MuJoCo model (validated on construction).

    Friction: the paper quotes a static coefficient of 0.6 and a dynamic one of 0.1;
    MuJoCo has a single Coulomb coefficient per contact, so the static value is used
    (it decides whether a stance foot slips). Feet and floor get the same value, so
    MuJoCo's default combination (the maximum) returns it.

    Contact softness: ``solref = (0.005, 1.0)`` is a time constant of 5 ms,
    critically damped; it must be at least twice the time step for stability
    (checked). ``solimp`` defaults to MuJoCo's own default
    (0.9, 0.95, 0.001, 0.5, 2): impedance rising from 0.9 to 0.95 over 1 mm of
    penetration.

    Integrator: ``implicitfast`` integrates the velocity-dependent forces
    (servo damping ``servo_kd``, joint damping) implicitly, which keeps stiff
    position servos stable at a 1 ms step at the cost of little more than Euler;
    it drops the Coriolis terms from the implicit derivative, which MuJoCo
    recommends for most robots. ``Euler``, ``RK4`` and ``implicit`` are allowed.

    Attributes:
        timestep: Physics time step [s] (separate from the control period).
        friction: Sliding friction coefficient of feet and floor [-].
        torsional_friction: Torsional friction [m] (used only with condim > 3).
        rolling_friction: Rolling friction [m] (used only with condim > 4).
        solref: Contact (timeconst [s], dampratio [-]).
        solimp: Contact impedance (dmin, dmax, width [m], midpoint, power), five numbers.
        cone: Friction cone, "elliptic" (default: the true Coulomb cone) or
            "pyramidal" (MuJoCo's default). With the pyramidal cone, the stiff
            contact above and a 1 ms step, the 12 kg small robot chatters
            (0.5 mm hops while standing); the elliptic cone rests.
        impratio: Ratio of frictional to normal constraint impedance [-].
        fixed_base: True welds the trunk to the world at the origin (no free joint);
            used for the fixed-base dynamics checks.
        floor: Whether to add the floor plane.
        gravity: Magnitude of gravity [m/s^2] along -z of the world.
        servo_kp: Default position gain of the joint servos [N m/rad] (>= 0; a
            controller may set other gains per joint at run time).
        servo_kd: Default velocity gain of the joint servos [N m s/rad].
        joint_armature: Rotor inertia added to every joint [kg m^2].
        joint_damping: Viscous damping of every joint [N m s/rad].
        integrator: One of :data:`INTEGRATORS`.
        trunk_height: Initial height [m] of the {s} origin for the free base; None
            (default) places it so that the straight legs' feet touch the floor,
            h + l1 + l2 + l3 + foot_radius. The caller normally sets qpos anyway.
            Ignored with ``fixed_base`` (the trunk is then at the origin).
        floor_size: Half size [m] of the floor plane as drawn (the plane is infinite
            for collision).
        visual_geoms: Whether to add mass-free, non-colliding capsules and a box to
            draw the links and the trunk.
        terrain: A height-field terrain in place of the floor plane (see
            :mod:`quadvmc.sim.ground`), or None (flat floor).
        friction_patch: A floor region with its own friction, or None.
    """

    timestep: float = 0.001
    friction: float = 0.6
    torsional_friction: float = 0.005
    rolling_friction: float = 0.0001
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    cone: str = "elliptic"
    impratio: float = 1.0
    fixed_base: bool = False
    floor: bool = True
    gravity: float = 9.81
    servo_kp: float = 2000.0
    servo_kd: float = 40.0
    joint_armature: float = 0.0
    joint_damping: float = 0.0
    integrator: str = "implicitfast"
    trunk_height: float | None = None
    floor_size: float = 50.0
    visual_geoms: bool = True
    terrain: TerrainParams | None = None
    friction_patch: FrictionPatch | None = None

    def __post_init__(self) -> None:
        # tables (from a config file or to_dict) become their dataclasses
        for name, cls in (("terrain", TerrainParams), ("friction_patch", FrictionPatch)):
            value = getattr(self, name)
            if isinstance(value, dict):
                try:
                    object.__setattr__(self, name, cls(**value))
                except TypeError as exc:
                    raise ParameterError(name, value, f"bad fields: {exc}") from None
            elif value is not None and not isinstance(value, cls):
                raise ParameterError(name, value, f"expected a {cls.__name__} or None")
        check_positive("timestep", self.timestep)
        if not MIN_TIMESTEP <= self.timestep <= MAX_TIMESTEP:
            raise ParameterError(
                "sim.mjcf.timestep",
                self.timestep,
                f"expected {MIN_TIMESTEP:g} ... {MAX_TIMESTEP:g} s (a simulated second would "
                "take hours below, and contacts go unstable above)",
            )
        check_nonnegative("friction", self.friction)
        check_nonnegative("torsional_friction", self.torsional_friction)
        check_nonnegative("rolling_friction", self.rolling_friction)
        if not isinstance(self.solref, Sequence) or len(self.solref) != 2:
            raise ParameterError("solref", self.solref, "expected (timeconst [s], dampratio)")
        check_positive("solref", self.solref[0])
        check_positive("solref", self.solref[1])
        # lists (from a config file) become tuples, so the options stay hashable
        object.__setattr__(self, "solref", tuple(float(v) for v in self.solref))
        if self.solref[0] < 2.0 * self.timestep:
            raise ParameterError(
                "solref",
                self.solref,
                f"timeconst must be at least 2 * timestep = {2.0 * self.timestep} s",
            )
        self._check_solimp()
        if self.cone not in CONES:
            raise ParameterError("cone", self.cone, f"expected one of {CONES}")
        check_positive("impratio", self.impratio)
        for name in ("fixed_base", "floor", "visual_geoms"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "expected True or False")
        check_nonnegative("gravity", self.gravity)
        check_nonnegative("servo_kp", self.servo_kp)
        check_nonnegative("servo_kd", self.servo_kd)
        check_nonnegative("joint_armature", self.joint_armature)
        check_nonnegative("joint_damping", self.joint_damping)
        if self.integrator not in INTEGRATORS:
            raise ParameterError("integrator", self.integrator, f"expected one of {INTEGRATORS}")
        if self.trunk_height is not None:
            check_positive("trunk_height", self.trunk_height)
        check_positive("floor_size", self.floor_size)

    def replace(self, **changes: object) -> MjcfOptions:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, object]:
        """Plain-data form, for saving beside results."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> MjcfOptions:
        """Inverse of :meth:`to_dict`; unknown fields raise :class:`ParameterError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        for key, value in data.items():
            if key not in names:
                raise ParameterError(f"mjcf.{key}", value, "unknown field")
        try:
            return cls(**data)  # type: ignore[arg-type]
        except ParameterError as exc:
            raise ParameterError(f"mjcf.{exc.field}", exc.value, exc.reason) from None

    def _check_solimp(self) -> None:
        s = self.solimp
        if not isinstance(s, Sequence) or len(s) != 5:
            raise ParameterError(
                "solimp", s, "expected five numbers (dmin, dmax, width, mid, power)"
            )
        dmin, dmax, width, mid, power = (check_finite("solimp", v) for v in s)
        object.__setattr__(self, "solimp", (dmin, dmax, width, mid, power))
        if not (0.0 < dmin < 1.0 and 0.0 < dmax < 1.0):
            raise ParameterError("solimp", s, "dmin and dmax must lie in (0, 1)")
        if width <= 0.0 or not 0.0 < mid < 1.0 or power < 1.0:
            raise ParameterError("solimp", s, "expected width > 0, 0 < mid < 1, power >= 1")


# ----------------------------------------------------------------------------- names
def joint_names(leg: str) -> tuple[str, str, str]:
    """MuJoCo joint names of one leg, in :data:`~quadvmc.model.params.JOINT_NAMES` order.

    Raises:
        ParameterError: For an unknown leg name.
    """
    leg_signs(leg)
    hip, thigh, calf = JOINT_NAMES
    return (f"{leg}_{hip}", f"{leg}_{thigh}", f"{leg}_{calf}")


def body_names(leg: str) -> tuple[str, str, str]:
    """MuJoCo body names of one leg's links (hip, thigh, calf)."""
    return joint_names(leg)


def all_joint_names() -> tuple[str, ...]:
    """The 12 leg joint names, legs in :data:`~quadvmc.model.params.LEG_NAMES` order."""
    return tuple(name for leg in LEG_NAMES for name in joint_names(leg))


def actuator_names() -> tuple[str, ...]:
    """The 12 actuator names (same as the joints they drive), legs in LEG_NAMES order."""
    return all_joint_names()


def foot_name(leg: str) -> str:
    """Name of a leg's foot site and foot geom."""
    leg_signs(leg)
    return f"{leg}_foot"


def foot_names() -> tuple[str, ...]:
    """Foot site (and geom) names in LEG_NAMES order."""
    return tuple(foot_name(leg) for leg in LEG_NAMES)


def joint_sensor_names() -> tuple[tuple[str, str], ...]:
    """(position, velocity) sensor names of the 12 joints, legs in LEG_NAMES order."""
    return tuple((f"{j}_pos", f"{j}_vel") for j in all_joint_names())


def touch_site_name(leg: str) -> str:
    """Name of the site of a leg's foot contact sensor."""
    return f"{leg}_touch"


def touch_sensor_names() -> tuple[str, ...]:
    """The four foot contact (touch) sensor names, legs in LEG_NAMES order."""
    return tuple(f"{leg}_touch" for leg in LEG_NAMES)


def servo_ctrl(
    q_des: np.ndarray,
    qdot_des: np.ndarray,
    tau_ff: np.ndarray,
    kp: np.ndarray | float,
    kd: np.ndarray | float,
) -> np.ndarray:
    """Control input of the joint servos that realises a PD law plus feedforward.

    The actuator force is ``ctrl - kp q - kd qdot`` (gain 1, bias ``-kp, -kd``,
    see :func:`build_mjcf`); with ``ctrl = kp q_des + kd qdot_des + tau_ff`` it
    equals ``kp (q_des - q) + kd (qdot_des - qdot) + tau_ff`` (before the torque
    limit). Any gains >= 0 work, kp = kd = 0 included (a pure torque source).

    Args:
        q_des: Desired joint angles [rad], any shape.
        qdot_des: Desired joint rates [rad/s], same shape.
        tau_ff: Feedforward torques [N m], same shape.
        kp: Servo stiffness [N m/rad], a number or an array of that shape.
        kd: Servo damping [N m s/rad], likewise.

    Returns:
        The control values (same shape) to write to ``data.ctrl``.
    """
    q = np.asarray(q_des, dtype=float)
    qd = np.asarray(qdot_des, dtype=float)
    ff = np.asarray(tau_ff, dtype=float)
    return kp * q + kd * qd + ff


# ----------------------------------------------------------------------------- XML
def _fmt(values: Sequence[float] | np.ndarray | float) -> str:
    """Format numbers for MJCF with full double precision (repr round-trips)."""
    if isinstance(values, (int, float)):
        return repr(float(values))
    return " ".join(repr(float(v)) for v in values)


def _inertial(parent: ET.Element, link: LinkInertia) -> None:
    ET.SubElement(
        parent,
        "inertial",
        pos=_fmt(link.com),
        mass=_fmt(link.mass),
        diaginertia=_fmt(link.inertia),
    )


def _capsule(parent: ET.Element, name: str, length: float, radius: float, rgba: str) -> None:
    ET.SubElement(
        parent,
        "geom",
        name=name,
        type="capsule",
        fromto=_fmt((0.0, 0.0, 0.0, 0.0, 0.0, -length)),
        size=_fmt(radius),
        contype="0",
        conaffinity="0",
        group="1",
        rgba=rgba,
    )


def _leg(trunk: ET.Element, robot: RobotParams, leg: str, options: MjcfOptions) -> None:
    s = leg_signs(leg)
    limits = robot.joint_limits(leg)
    hip_axis = (-float(s.m), 0.0, 0.0)
    pitch_axis = (0.0, -float(s.iota), 0.0)
    j_hip, j_thigh, j_calf = joint_names(leg)
    vis_r = robot.foot_radius * 0.6

    # (body and joint name, position in the parent, mass properties, axis, link length,
    #  visual radius, colour) of hip, thigh and calf; each body hangs from the last.
    links: tuple[
        tuple[str, Sequence[float] | np.ndarray, LinkInertia, tuple[float, ...], float, float, str],
        ...,
    ] = (
        (j_hip, robot.hip_position(leg), robot.hip_link, hip_axis, robot.l1, vis_r * 1.2,
         "0.5 0.5 0.5 1"),
        (j_thigh, (0.0, 0.0, -robot.l1), robot.thigh, pitch_axis, robot.l2, vis_r,
         "0.8 0.4 0.1 1"),
        (j_calf, (0.0, 0.0, -robot.l2), robot.calf, pitch_axis, robot.l3, vis_r * 0.8,
         "0.3 0.3 0.3 1"),
    )  # fmt: skip
    parent = trunk
    for k, (name, pos, inertia, axis, length, radius, rgba) in enumerate(links):
        body = ET.SubElement(parent, "body", name=name, pos=_fmt(pos))
        _inertial(body, inertia)
        ET.SubElement(
            body,
            "joint",
            name=name,
            type="hinge",
            axis=_fmt(axis),
            range=_fmt(limits[k]),
            limited="true",
        )
        if options.visual_geoms:
            _capsule(body, f"{name}_visual", length, radius, rgba)
        parent = body
    calf = parent
    foot_pos = _fmt((0.0, 0.0, -robot.l3))
    ET.SubElement(
        calf,
        "geom",
        name=foot_name(leg),
        type="sphere",
        pos=foot_pos,
        size=_fmt(robot.foot_radius),
        contype=str(_FOOT_CONTYPE),
        conaffinity=str(_FOOT_CONAFFINITY),
        condim="3",
        rgba="0.1 0.1 0.1 1",
    )
    ET.SubElement(calf, "site", name=foot_name(leg), pos=foot_pos, size=_fmt(robot.foot_radius / 2))
    # the foot's contact sensor: a touch sensor sums the normal forces of the
    # contacts inside this site's volume (a sphere a little larger than the foot)
    ET.SubElement(
        calf,
        "site",
        name=touch_site_name(leg),
        pos=foot_pos,
        size=_fmt(robot.foot_radius * TOUCH_SITE_SCALE),
        rgba="0 0 0 0",
    )


HFIELD_BASE = 0.1
"""Thickness [m] of the height field's solid base below its lowest point."""


def _terrain(asset: ET.Element, world: ET.Element, terrain: TerrainParams) -> None:
    """The height field of a terrain (asset ``terrain``) as the geom ``floor``.

    MuJoCo's height field spans x in [-size_x, size_x], y in [-size_y, size_y] about
    the geom, the first row at +y, columns along +x, elevations in [0, 1] scaled by
    size_z above the geom's z; the grid heights of :func:`height_grid` are mapped so.
    """
    xs, ys, z = height_grid(terrain)
    z_min, z_max = float(z.min()), float(z.max())
    span = max(z_max - z_min, 1e-6)  # a flat field still needs a positive size_z
    elevation = (z[::-1] - z_min) / span  # MuJoCo: the first row at +y
    ET.SubElement(
        asset,
        "hfield",
        name="terrain",
        nrow=str(len(ys)),
        ncol=str(len(xs)),
        size=_fmt(((xs[-1] - xs[0]) / 2.0, (ys[-1] - ys[0]) / 2.0, span, HFIELD_BASE)),
        elevation=" ".join(f"{v:.6g}" for v in elevation.reshape(-1)),
    )
    ET.SubElement(
        world,
        "geom",
        name=FLOOR_GEOM,
        type="hfield",
        hfield="terrain",
        pos=_fmt(((xs[0] + xs[-1]) / 2.0, (ys[0] + ys[-1]) / 2.0, z_min)),
        material="grid",
        contype=str(_FLOOR_CONTYPE),
        conaffinity=str(_FLOOR_CONAFFINITY),
    )


def _friction_patch(world: ET.Element, patch: FrictionPatch, opt: MjcfOptions) -> None:
    """A thin box on the floor with the patch's friction (``priority`` over the feet)."""
    half_z = PATCH_THICKNESS / 2.0
    ET.SubElement(
        world,
        "geom",
        name=FRICTION_PATCH_GEOM,
        type="box",
        pos=_fmt((patch.start_x + patch.length / 2.0, 0.0, half_z)),
        size=_fmt((patch.length / 2.0, patch.width / 2.0, half_z)),
        friction=_fmt((patch.friction, opt.torsional_friction, opt.rolling_friction)),
        priority="1",
        rgba="0.8 0.9 1.0 1",
        contype=str(_FLOOR_CONTYPE),
        conaffinity=str(_FLOOR_CONAFFINITY),
    )


def default_trunk_height(robot: RobotParams) -> float:
    """Height [m] of the {s} origin with straight legs and the feet on the floor."""
    return robot.h + robot.l1 + robot.l2 + robot.l3 + robot.foot_radius


def build_mjcf(robot: RobotParams, options: MjcfOptions | None = None) -> str:
    """Generate the MJCF model of a robot.

    Every body has an explicit ``<inertial>`` taken from ``robot`` and the compiler
    does not infer inertia from geoms, so the total mass is exactly
    ``robot.total_mass``; only the foot spheres collide (with the floor only).

    Each actuator ``<leg>_<joint>`` is a MuJoCo ``general`` actuator with
    ``gainprm = [1]`` and ``biasprm = [0, -kp, -kd]``, force-limited to
    ``+-robot.torque_limits[joint]``, so its joint torque is::

        tau = clip(ctrl - kp q - kd qdot, -tau_max, tau_max)

    ``ctrl`` is the servo's set-point torque: a controller that wants
    ``kp (q_des - q) + kd (qdot_des - qdot) + tau_ff`` writes
    ``ctrl = kp q_des + kd qdot_des + tau_ff`` (see :func:`servo_ctrl`). The gains
    ``kp, kd`` are the model's defaults (``servo_kp``, ``servo_kd``); the simulator
    changes them per joint at run time (``model.actuator_biasprm``), zero included.
    The damping stays in the actuator, so ``implicitfast`` integrates it implicitly.

    Each foot has a touch sensor ``<leg>_touch`` (the normal contact force [N]).

    Args:
        robot: Geometry, mass model and limits.
        options: Simulation settings; default :class:`MjcfOptions`.

    Returns:
        The MJCF XML text.
    """
    opt = MjcfOptions() if options is None else options
    if not isinstance(robot, RobotParams):
        raise ParameterError("robot", robot, "expected a RobotParams")

    root = ET.Element("mujoco", model="quadvmc")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    ET.SubElement(
        root,
        "option",
        timestep=_fmt(opt.timestep),
        gravity=_fmt((0.0, 0.0, -opt.gravity)),
        integrator=opt.integrator,
        cone=opt.cone,
        impratio=_fmt(opt.impratio),
    )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient="0.3 0.3 0.3", diffuse="0.6 0.6 0.6")
    ET.SubElement(visual, "global", offwidth="1280", offheight="720")

    default = ET.SubElement(root, "default")
    ET.SubElement(
        default,
        "geom",
        friction=_fmt((opt.friction, opt.torsional_friction, opt.rolling_friction)),
        solref=_fmt(opt.solref),
        solimp=_fmt(opt.solimp),
        condim="3",
    )
    ET.SubElement(
        default, "joint", armature=_fmt(opt.joint_armature), damping=_fmt(opt.joint_damping)
    )

    asset = ET.SubElement(root, "asset")
    ET.SubElement(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width="512",
        height="512",
        rgb1="0.2 0.3 0.4",
        rgb2="0.3 0.4 0.5",
    )
    ET.SubElement(
        asset,
        "material",
        name="grid",
        texture="grid",
        texrepeat="1 1",
        texuniform="true",
        reflectance="0.1",
    )

    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", name="sun", pos="0 0 5", dir="0 0 -1", directional="true")
    if opt.floor and opt.terrain is not None:
        _terrain(asset, world, opt.terrain)
    elif opt.floor:
        ET.SubElement(
            world,
            "geom",
            name=FLOOR_GEOM,
            type="plane",
            size=_fmt((opt.floor_size, opt.floor_size, 0.05)),
            material="grid",
            contype=str(_FLOOR_CONTYPE),
            conaffinity=str(_FLOOR_CONAFFINITY),
        )

    if opt.friction_patch is not None:
        _friction_patch(world, opt.friction_patch, opt)

    if opt.fixed_base:
        trunk_pos = (0.0, 0.0, 0.0)
    else:
        z0 = default_trunk_height(robot) if opt.trunk_height is None else opt.trunk_height
        trunk_pos = (0.0, 0.0, z0)
    trunk = ET.SubElement(world, "body", name=TRUNK_BODY, pos=_fmt(trunk_pos))
    if not opt.fixed_base:
        ET.SubElement(trunk, "freejoint", name=ROOT_JOINT)
    _inertial(trunk, robot.trunk)
    ET.SubElement(
        trunk,
        "camera",
        name=TRACK_CAMERA,
        mode="trackcom",
        pos=_fmt((0.0, -4.0 * (robot.a + robot.b), 1.5 * (robot.a + robot.b))),
        xyaxes="1 0 0 0 0.35 1",
    )
    ET.SubElement(
        trunk,
        "light",
        name="track_light",
        mode="trackcom",
        pos="0 0 3",
        dir="0 0 -1",
        diffuse="0.4 0.4 0.4",
    )
    ET.SubElement(trunk, "site", name=IMU_SITE, pos="0 0 0", size=_fmt(robot.foot_radius))
    if opt.visual_geoms:
        ET.SubElement(
            trunk,
            "geom",
            name="trunk_visual",
            type="box",
            size=_fmt((robot.a, robot.b, robot.h)),
            contype="0",
            conaffinity="0",
            group="1",
            rgba="0.2 0.4 0.8 0.6",
        )
    for leg in LEG_NAMES:
        _leg(trunk, robot, leg, opt)

    actuator = ET.SubElement(root, "actuator")
    kp, kd = opt.servo_kp, opt.servo_kd
    for leg in LEG_NAMES:
        for name, tau_max in zip(joint_names(leg), robot.torque_limits, strict=True):
            ET.SubElement(
                actuator,
                "general",
                name=name,
                joint=name,
                gaintype="fixed",
                biastype="affine",
                gainprm=_fmt((1.0,)),
                biasprm=_fmt((0.0, -kp, -kd)),
                forcelimited="true",
                forcerange=_fmt((-tau_max, tau_max)),
            )

    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "framequat", name="imu_quat", objtype="site", objname=IMU_SITE)
    ET.SubElement(sensor, "gyro", name="imu_gyro", site=IMU_SITE)
    ET.SubElement(sensor, "accelerometer", name="imu_acc", site=IMU_SITE)
    for jname, (pos_name, vel_name) in zip(all_joint_names(), joint_sensor_names(), strict=True):
        ET.SubElement(sensor, "jointpos", name=pos_name, joint=jname)
        ET.SubElement(sensor, "jointvel", name=vel_name, joint=jname)
    for leg, name in zip(LEG_NAMES, touch_sensor_names(), strict=True):
        ET.SubElement(sensor, "touch", name=name, site=touch_site_name(leg))

    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def load_model(robot: RobotParams, options: MjcfOptions | None = None) -> mujoco.MjModel:
    """Build and compile the MuJoCo model of a robot (see :func:`build_mjcf`)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(build_mjcf(robot, options))


# ----------------------------------------------------------------------------- index
def _id(model: mujoco.MjModel, obj: int, name: str) -> int:
    import mujoco

    i = int(mujoco.mj_name2id(model, obj, name))
    if i < 0:
        raise ParameterError("name", name, f"not found in the model (object type {obj})")
    return i


@dataclass(frozen=True)
class ModelIndex:
    """Ids and addresses of the named parts of a compiled model, looked up by name.

    Arrays over legs and joints have shape (4, 3), legs in LEG_NAMES order and
    joints in JOINT_NAMES order.

    Attributes:
        joint_id: Joint ids.
        qpos_adr: Addresses of the joint angles in ``data.qpos``.
        dof_adr: Addresses of the joint rates in ``data.qvel`` (and of the dofs).
        actuator_id: Actuator ids (index into ``data.ctrl``).
        body_id: Body ids of the hip, thigh and calf links.
        foot_site_id: (4,) foot site ids.
        foot_geom_id: (4,) foot geom ids.
        trunk_body_id: Trunk body id.
        imu_site_id: IMU site id.
        root_qpos_adr: Address of the free joint's 7 qpos (None with a fixed base).
        root_dof_adr: Address of the free joint's 6 dofs (None with a fixed base).
        floor_geom_id: Floor geom id (None without a floor).
        sensor_adr: Sensor name -> (address in ``data.sensordata``, dimension).
    """

    joint_id: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_id: np.ndarray
    body_id: np.ndarray
    foot_site_id: np.ndarray
    foot_geom_id: np.ndarray
    trunk_body_id: int
    imu_site_id: int
    root_qpos_adr: int | None
    root_dof_adr: int | None
    floor_geom_id: int | None
    sensor_adr: dict[str, tuple[int, int]]

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ModelIndex:
        """Look up every named part of a model built by :func:`build_mjcf`."""
        import mujoco

        obj = mujoco.mjtObj
        jid = np.array(
            [[_id(model, obj.mjOBJ_JOINT, n) for n in joint_names(leg)] for leg in LEG_NAMES]
        )
        aid = np.array(
            [[_id(model, obj.mjOBJ_ACTUATOR, n) for n in joint_names(leg)] for leg in LEG_NAMES]
        )
        bid = np.array(
            [[_id(model, obj.mjOBJ_BODY, n) for n in body_names(leg)] for leg in LEG_NAMES]
        )
        root = int(mujoco.mj_name2id(model, obj.mjOBJ_JOINT, ROOT_JOINT))
        floor = int(mujoco.mj_name2id(model, obj.mjOBJ_GEOM, FLOOR_GEOM))
        sensors: dict[str, tuple[int, int]] = {}
        for i in range(model.nsensor):
            name = mujoco.mj_id2name(model, obj.mjOBJ_SENSOR, i)
            if name:
                sensors[name] = (int(model.sensor_adr[i]), int(model.sensor_dim[i]))
        return cls(
            joint_id=jid,
            qpos_adr=np.asarray(model.jnt_qposadr[jid]),
            dof_adr=np.asarray(model.jnt_dofadr[jid]),
            actuator_id=aid,
            body_id=bid,
            foot_site_id=np.array([_id(model, obj.mjOBJ_SITE, n) for n in foot_names()]),
            foot_geom_id=np.array([_id(model, obj.mjOBJ_GEOM, n) for n in foot_names()]),
            trunk_body_id=_id(model, obj.mjOBJ_BODY, TRUNK_BODY),
            imu_site_id=_id(model, obj.mjOBJ_SITE, IMU_SITE),
            root_qpos_adr=int(model.jnt_qposadr[root]) if root >= 0 else None,
            root_dof_adr=int(model.jnt_dofadr[root]) if root >= 0 else None,
            floor_geom_id=floor if floor >= 0 else None,
            sensor_adr=sensors,
        )

    def leg_row(self, leg: str) -> int:
        """Row of a leg in the (4, 3) arrays."""
        return leg_signs(leg).index - 1

    def sensor(self, data: mujoco.MjData, name: str) -> np.ndarray:
        """A copy of one sensor's reading from ``data.sensordata``."""
        try:
            adr, dim = self.sensor_adr[name]
        except KeyError:
            raise ParameterError(
                "sensor", name, f"expected one of {sorted(self.sensor_adr)}"
            ) from None
        return np.array(data.sensordata[adr : adr + dim])
