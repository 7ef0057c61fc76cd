"""Robot descriptions from files: the model layer against Pinocchio and MuJoCo on the same file.

Pinocchio reads the URDF with its own parser (urdfdom), MuJoCo compiles it; quadvmc's
PoE model (screw axes and home poses read through MuJoCo's compiler, the RNE of
model/dynamics.py) must give the same FK, foot Jacobian, inverse dynamics and mass
matrix to 1e-9 at random configurations.
"""

from __future__ import annotations

import numpy as np
import pytest

import quadvmc as qv
from quadvmc.errors import FootUnreachable, ParameterError
from quadvmc.model.chain import ChainLeg
from quadvmc.model.description import LegDescription, description_from_params
from quadvmc.model.params import LEG_NAMES
from quadvmc.model.robots import ROBOTS, robot_file

pin = pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

FILE_ROBOTS = [name for name, e in ROBOTS.items() if e.path]
TOL = 1e-9
"""Agreement [m, m/rad, N m, kg m^2] with the independent implementations."""

# Pinocchio's total mass with a free-flyer base (docs/robots.md)
PINOCCHIO_MASS = {"hyq": 86.8, "anymal_c": 52.1, "anymal_b": 30.5, "b1": 55.7,
                  "go2": 16.1, "a1": 13.7, "go1": 13.1, "solo12": 2.5}  # fmt: skip


def _random_theta(rng: np.random.Generator, leg: LegDescription) -> np.ndarray:
    lo = np.maximum(leg.limits[:, 0], -np.pi)
    hi = np.minimum(leg.limits[:, 1], np.pi)
    return rng.uniform(lo, hi)


@pytest.fixture(scope="module", params=FILE_ROBOTS)
def robot(request: pytest.FixtureRequest) -> tuple[str, qv.RobotDescription]:
    return request.param, qv.load_robot(request.param)


def test_total_mass_is_pinocchios(robot: tuple[str, qv.RobotDescription]) -> None:
    name, desc = robot
    model = pin.buildModelFromUrdf(str(robot_file(name)), pin.JointModelFreeFlyer())
    assert desc.total_mass == pytest.approx(pin.computeTotalMass(model), abs=1e-9)
    assert desc.total_mass == pytest.approx(PINOCCHIO_MASS[name], abs=0.06)


@pytest.mark.slow
def test_kinematics_and_dynamics_equal_pinocchios(
    robot: tuple[str, qv.RobotDescription], rng: np.random.Generator
) -> None:
    name, desc = robot
    model = pin.buildModelFromUrdf(str(robot_file(name)))
    data = model.createData()
    quad = qv.Quadruped(desc)
    for leg in desc.legs:
        ch = quad.leg(leg.name)
        jids = [model.getJointId(j) for j in leg.joint_names]
        assert all(model.joints[j].nq == 1 for j in jids)
        iq = [model.joints[j].idx_q for j in jids]
        fid = model.getFrameId(leg.foot_link)
        for _ in range(5):
            q = pin.neutral(model)
            v, a = np.zeros(model.nv), np.zeros(model.nv)
            th, thd, thdd = (_random_theta(rng, leg), rng.normal(size=3), rng.normal(size=3))
            q[iq], v[iq], a[iq] = th, thd, thdd
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            T = data.oMf[fid].homogeneous
            np.testing.assert_allclose(ch.fk(th), T, atol=TOL)
            pin.computeJointJacobians(model, data, q)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, iq]
            p, Jv = ch.foot_position_and_jacobian(th)
            np.testing.assert_allclose(p, T[:3, 3], atol=TOL)
            np.testing.assert_allclose(Jv, J, atol=TOL)
            tau = pin.rnea(model, data, q, v, a)[iq]
            np.testing.assert_allclose(ch.inverse_dynamics(th, thd, thdd), tau, atol=TOL)
            Mq = pin.crba(model, data, q)
            np.testing.assert_allclose(ch.mass_matrix(th), Mq[np.ix_(iq, iq)], atol=TOL)


@pytest.mark.slow
def test_kinematics_and_dynamics_equal_mujocos(
    robot: tuple[str, qv.RobotDescription], rng: np.random.Generator
) -> None:
    import mujoco

    from quadvmc.sim.robot_file import compile_robot

    name, desc = robot
    model = compile_robot(robot_file(name))
    # the rigid-body dynamics only: no joint-limit constraints, damping or friction loss
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.jnt_stiffness[:] = 0.0
    assert not model.dof_armature.any()
    data = mujoco.MjData(model)
    quad = qv.Quadruped(desc)
    base = model.body(desc.base_link).id
    assert np.allclose(model.opt.gravity, (0.0, 0.0, -9.81))
    for leg in desc.legs:
        ch = quad.leg(leg.name)
        dof = [model.joint(j).dofadr[0] for j in leg.joint_names]
        qa = [model.joint(j).qposadr[0] for j in leg.joint_names]
        foot = model.body(leg.foot_link).id
        for _ in range(5):
            th, thd, thdd = (_random_theta(rng, leg), rng.normal(size=3), rng.normal(size=3))
            data.qpos[:] = 0.0
            data.qvel[:] = 0.0
            data.qpos[qa], data.qvel[dof] = th, thd
            mujoco.mj_forward(model, data)
            assert np.allclose(data.xpos[base], 0.0) and np.allclose(
                data.xmat[base], np.eye(3).ravel()
            )
            np.testing.assert_allclose(ch.fk(th)[:3, 3], data.xpos[foot], atol=TOL)
            np.testing.assert_allclose(ch.fk(th)[:3, :3].ravel(), data.xmat[foot], atol=TOL)
            jacp = np.zeros((3, model.nv))
            mujoco.mj_jacBody(model, data, jacp, None, foot)
            np.testing.assert_allclose(ch.foot_position_and_jacobian(th)[1], jacp[:, dof], atol=TOL)
            M = np.zeros((model.nv, model.nv))
            mujoco.mj_fullM(model, data, M)  # 4.x: (m, d, dst)
            np.testing.assert_allclose(ch.mass_matrix(th), M[np.ix_(dof, dof)], atol=TOL)
            data.qacc[:] = 0.0
            data.qacc[dof] = thdd  # mj_forward wrote its own
            mujoco.mj_inverse(model, data)
            tau = data.qfrc_inverse[dof]
            np.testing.assert_allclose(ch.inverse_dynamics(th, thd, thdd), tau, atol=TOL)


def test_ik_inverts_fk_inside_the_workspace(
    robot: tuple[str, qv.RobotDescription], rng: np.random.Generator
) -> None:
    _, desc = robot
    quad = qv.Quadruped(desc)
    for leg in desc.legs:
        ch = quad.leg(leg.name)
        assert isinstance(ch, ChainLeg) and ch.analytic
        for _ in range(20):
            th = leg.theta_stand + rng.uniform(-0.3, 0.3, 3)
            sol = ch.ik(ch.fk(th)[:3, 3], check_limits=False, theta_ref=th)
            np.testing.assert_allclose(sol, th, atol=1e-9)
            dls = ch.ik_dls(ch.fk(th)[:3, 3], theta0=leg.theta_stand, check_limits=False)
            np.testing.assert_allclose(ch.fk(dls)[:3, 3], ch.fk(th)[:3, 3], atol=1e-10)


def test_dls_ik_of_a_leg_outside_the_analytic_family(rng: np.random.Generator) -> None:
    leg = qv.load_robot("go1").leg("LF")
    # tilt the knee axis: joints 2 and 3 are no longer parallel
    R = np.array(
        [[1.0, 0.0, 0.0], [0.0, np.cos(0.3), -np.sin(0.3)], [0.0, np.sin(0.3), np.cos(0.3)]]
    )
    S = leg.S.copy()
    q3 = leg.joint_points[2]
    w3 = R @ S[:3, 2]
    S[:, 2] = np.concatenate([w3, -np.cross(w3, q3)])
    tilted = ChainLeg(LegDescription(**{**leg.__dict__, "S": S}))
    assert not tilted.analytic
    for _ in range(10):
        th = leg.theta_stand + rng.uniform(-0.3, 0.3, 3)
        sol = tilted.ik(tilted.fk(th)[:3, 3], check_limits=False)
        np.testing.assert_allclose(sol, th, atol=1e-8)
    with pytest.raises(FootUnreachable):
        tilted.ik([0.188, 0.127, -2.0])


def test_paper_description_matches_the_closed_forms(rng: np.random.Generator) -> None:
    desc = qv.load_robot()
    assert desc.total_mass == pytest.approx(qv.paper_robot().total_mass)
    closed, general = qv.Quadruped(), qv.Quadruped(desc)
    for name in LEG_NAMES:
        a, b = closed.leg(name), general.leg(name)
        for _ in range(5):
            th = rng.uniform(-1.0, 1.0, 3) + np.array([0.0, 0.0, 1.5])
            np.testing.assert_allclose(b.fk(th), a.fk(th), atol=1e-12)
            np.testing.assert_allclose(b.mass_matrix(th), a.mass_matrix(th), atol=1e-12)
            thd, thdd = rng.normal(size=3), rng.normal(size=3)
            np.testing.assert_allclose(
                b.inverse_dynamics(th, thd, thdd), a.inverse_dynamics(th, thd, thdd), atol=1e-10
            )
            np.testing.assert_allclose(
                b.ik(a.foot_position(th), check_limits=False, theta_ref=th), th, atol=1e-9
            )
    assert description_from_params(qv.paper_robot()).leg("RF").name == "RF"


def test_bad_sources_are_refused(tmp_path: object) -> None:
    from pathlib import Path

    tmp = Path(str(tmp_path))
    with pytest.raises(ParameterError, match="no such file"):
        qv.load_robot(tmp / "missing.urdf")
    with pytest.raises(ParameterError, match="registered name"):
        qv.load_robot("hyq2")
    arm = tmp / "arm.xml"
    arm.write_text(
        '<mujoco><worldbody><body name="base"><geom size="0.1" mass="1"/>'
        '<body name="l1"><joint name="j1" axis="0 0 1"/><geom size="0.05" mass="1"/>'
        "</body></body></worldbody></mujoco>"
    )
    with pytest.raises(ParameterError, match="four legs"):
        qv.load_robot(arm)


@pytest.mark.slow
def test_robots_command_lists_every_robot(capsys: pytest.CaptureFixture[str]) -> None:
    from quadvmc.cli import main

    assert main(["robots"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()[1:]}
    assert set(rows) == set(ROBOTS)
    assert float(rows["hyq"][1]) == pytest.approx(86.77, abs=0.01)
    assert 0.2 < float(rows["go1"][4]) < 0.4  # standing height [m]
