"""Scenarios as data: the registry, seeded draws, and that each kind acts on MuJoCo
as it says (measured in the simulation, not read back from a parameter)."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from quadvmc.config import ExperimentConfig
from quadvmc.errors import ParameterError
from quadvmc.experiments.scenarios import (
    Composite,
    PayloadCase,
    PushCase,
    TrotCase,
    make_scenario,
    run_scenario,
    scenario_kinds,
    scenario_type,
    start_pose,
    trot_start,
)
from quadvmc.interface import JointCommand, Observation
from quadvmc.model.params import paper_robot
from quadvmc.sim.disturbance import (
    Payload,
    SensorLatency,
    WeakActuators,
    composite_inertia,
)
from quadvmc.sim.env import MujocoSim
from quadvmc.sim.ground import FrictionPatch, TerrainParams, terrain_height
from quadvmc.sim.mjcf import MjcfOptions

KINDS = (
    "trot",
    "sensors",
    "push",
    "payload",
    "friction_patch",
    "slope",
    "step",
    "rough",
    "weak_actuators",
)


def standing_sim(options: MjcfOptions | None = None, lift: float = 0.0) -> MujocoSim:
    cfg = ExperimentConfig()
    sim = MujocoSim(cfg.robot, options)
    q0, z0 = start_pose(cfg)
    sim.reset(q0, z0 + lift)
    return sim


def hold(sim: MujocoSim, seconds: float, q0: np.ndarray) -> Observation:
    """Hold the joints at q0 for ``seconds``; the last observation."""
    z = np.zeros((4, 3))
    cmd = JointCommand(q0, z, z)
    for _ in range(int(round(seconds / 0.001))):
        obs = sim.step(cmd)
    return obs


def test_every_kind_is_registered_and_round_trips_its_parameters() -> None:
    assert set(KINDS) <= set(scenario_kinds())
    for kind in KINDS:
        cls = scenario_type(kind)
        default = cls()
        assert make_scenario(kind, default.params()) == default


def test_bad_scenario_input_names_the_field_and_value() -> None:
    with pytest.raises(ParameterError, match=r"scenario.kind = 'shove'"):
        make_scenario("shove")
    with pytest.raises(ParameterError, match=r"push.forse = 3"):
        make_scenario("push", {"forse": 3})
    with pytest.raises(ParameterError, match=r"push.phase = 1.5"):
        make_scenario("push", {"phase": 1.5})
    with pytest.raises(ParameterError, match=r"weak_actuators.torque_scale = 1.3"):
        make_scenario("weak_actuators", {"torque_scale": 1.3})


def test_draws_are_seeded_and_within_their_ranges() -> None:
    for kind in KINDS:
        cls = scenario_type(kind)
        a = cls.draw(np.random.default_rng([7, 1]))
        b = cls.draw(np.random.default_rng([7, 1]))
        assert a == b
        for name, (lo, hi) in cls.ranges.items():
            assert lo <= getattr(a, name) <= hi
        for name, options in cls.choices.items():
            assert getattr(a, name) in options
    draws = {PayloadCase.draw(np.random.default_rng(s)).mass for s in range(20)}
    assert len(draws) == 20 and min(draws) >= 10.0 and max(draws) <= 30.0
    fixed = PayloadCase.draw(np.random.default_rng(0), {"mass": 12.0})
    assert fixed.mass == 12.0


def test_push_timing_follows_the_gait() -> None:
    base = ExperimentConfig()
    case = PushCase(force=150.0, phase=0.25, cycles=1.0, after=1.0, direction_deg=90.0)
    cfg = case.configure(base)
    start = trot_start(base) + 1.25 * base.gait.cycle_time
    assert cfg.push is not None and cfg.push.start == pytest.approx(start)
    assert cfg.sim.duration == pytest.approx(start + 0.2 + 1.0)
    standing = PushCase(standing=True, stand_settle=0.5, after=1.0).configure(base)
    assert standing.push is not None and standing.push.start == 0.5
    assert standing.gait.stand_time > standing.sim.duration  # never starts walking


def test_a_payload_makes_the_trunk_heavier_as_measured_by_the_contact_forces() -> None:
    """Standing, the feet's normal forces carry the weight: (M + m) g once it is set down."""
    robot = paper_robot()
    sim = standing_sim()
    q0, _ = start_pose(ExperimentConfig())
    payload = Payload(20.0, np.array([0.1, 0.0, 0.15]), t_drop=0.5)
    payload.reset(sim)
    g = 9.81
    before = float(np.sum(hold(sim, 0.5, q0).foot_force))
    x_before = _centre_of_pressure(sim)
    payload.apply(sim, sim.time)
    after = float(np.sum(hold(sim, 1.0, q0).foot_force))
    assert before == pytest.approx(robot.total_mass * g, rel=0.03)
    assert after == pytest.approx((robot.total_mass + 20.0) * g, rel=0.03)
    # its CoM 0.1 m forward moves the centre of pressure forward by m / (M + m) * 0.1 m
    shift = 20.0 / (robot.total_mass + 20.0) * 0.1
    assert _centre_of_pressure(sim) - x_before == pytest.approx(shift, rel=0.1)
    payload.reset(sim)  # a reused simulation gets the trunk as built
    assert sim.model.body_mass[sim.index.trunk_body_id] == pytest.approx(robot.trunk.mass)


def _centre_of_pressure(sim: MujocoSim) -> float:
    """x [m] of the centre of pressure of the feet's contact forces."""
    import mujoco

    d, num, den = sim.data, 0.0, 0.0
    f = np.zeros(6)
    for k in range(d.ncon):
        mujoco.mj_contactForce(sim.model, d, k, f)
        num += f[0] * float(d.contact[k].pos[0])
        den += f[0]
    return num / den


def test_composite_inertia_of_two_point_masses() -> None:
    """Two point masses d apart: moment m1 m2 / (m1 + m2) d^2 about the axes across."""
    m, c, moments, _ = composite_inertia(
        3.0, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), 1.0, np.array([0.4, 0, 0]),
        np.zeros(3),
    )  # fmt: skip
    assert m == 4.0
    np.testing.assert_allclose(c, [0.1, 0.0, 0.0])
    np.testing.assert_allclose(np.sort(moments), [0.0, 0.12, 0.12], atol=1e-12)


def test_the_friction_patch_has_its_coefficient_in_the_contacts() -> None:
    patch = FrictionPatch(friction=0.15, start_x=-1.0, length=3.0)
    sim = standing_sim(MjcfOptions(friction_patch=patch))
    q0, _ = start_pose(ExperimentConfig())
    hold(sim, 0.3, q0)
    d = sim.data
    mus = [float(d.contact[k].friction[0]) for k in range(d.ncon)]
    assert len(mus) >= 4 and all(mu == pytest.approx(0.15) for mu in mus)
    assert sim.contacts().all()
    plain = standing_sim()
    hold(plain, 0.3, q0)
    assert {round(float(plain.data.contact[k].friction[0]), 6) for k in range(4)} == {0.6}


def test_a_step_lifts_the_front_feet_contacts() -> None:
    """A 5 cm step from x = 0: the front feet (x = +a) stand 5 cm higher than the hind."""
    terrain = TerrainParams("step", start_x=0.0, step_height=0.05)
    sim = standing_sim(MjcfOptions(terrain=terrain), lift=0.06)
    q0, _ = start_pose(ExperimentConfig())
    hold(sim, 0.8, q0)
    d = sim.data
    z = {}
    for k in range(d.ncon):
        c = d.contact[k]
        z[round(float(c.pos[0]), 1) > 0] = float(c.pos[2])
    assert z[True] == pytest.approx(0.05, abs=0.005)
    assert z[False] == pytest.approx(0.0, abs=0.005)
    assert sim.ground_height(1.0, 0.0) == pytest.approx(0.05)


def test_the_height_field_matches_the_terrain_formula() -> None:
    import mujoco

    for terrain in (
        TerrainParams("rough", rough_height=0.03, seed=3),
        TerrainParams("slope", slope_deg=-10.0),
    ):
        sim = MujocoSim(paper_robot(), MjcfOptions(terrain=terrain))
        mujoco.mj_forward(sim.model, sim.data)
        rng = np.random.default_rng(0)
        for _ in range(50):
            x, y = rng.uniform(1.5, 8.5), rng.uniform(-0.95, 0.95)
            gid = np.zeros(1, np.int32)
            dist = mujoco.mj_ray(
                sim.model, sim.data, np.array([x, y, 2.0]), np.array([0, 0, -1.0]), None, 1, -1,
                gid,
            )  # fmt: skip
            assert 2.0 - dist == pytest.approx(float(terrain_height(terrain, x, y)), abs=1.5e-3)


def test_weak_actuators_clip_the_torque_at_seventy_percent() -> None:
    robot = paper_robot()
    sim = standing_sim()
    WeakActuators(0.7).reset(sim)
    np.testing.assert_allclose(sim.torque_limits(), 0.7 * np.tile(robot.torque_limits, 4))
    q0, _ = start_pose(ExperimentConfig())
    z = np.zeros((4, 3))
    sim.step(JointCommand(q0, z, np.full((4, 3), 1e4)))
    tau = sim.joint_state()[2]
    np.testing.assert_allclose(np.abs(tau), 0.7 * np.tile(robot.torque_limits, 4))


def test_sensor_latency_delays_the_readings_but_not_the_clock() -> None:
    lat = SensorLatency(0.003, 0.001)
    assert lat.ticks == 3
    seen = []
    for k in range(6):
        z = np.full((4, 3), float(k))
        obs = Observation(k * 0.001, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), z, z,
                          np.zeros(4))  # fmt: skip
        out = lat.observe(obs)
        assert out.t == obs.t
        seen.append(float(out.q[0, 0]))
    assert seen == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]


def test_a_scenario_runs_through_the_one_run_loop() -> None:
    """A payload episode: the metrics say it was set down; the push is the config's."""
    base = ExperimentConfig()
    base = base.replace(gait=dataclasses.replace(base.gait, stand_time=0.2, ramp_time=0.5))
    case = Composite(
        (
            PayloadCase(mass=15.0, cycles=0.0, after=0.3),
            PushCase(force=50.0, cycles=0.0, phase=0.5, after=0.1, direction_deg=0.0),
        )
    )
    m = run_scenario(case, base, figures=False).metrics
    assert m["disturbances"][0]["payload_applied"] is True
    assert m["push"]["applied"] is True and m["push"]["direction_deg"] == 0.0
    assert TrotCase(friction_scale=0.5).configure(base).sim.mjcf.friction == 0.3


def test_ground_options_round_trip_through_toml_and_bad_fields_are_named() -> None:
    cfg = make_scenario("rough", {"height": 0.02, "seed": 4}).configure(ExperimentConfig())
    cfg = make_scenario("friction_patch", {"friction": 0.1}).configure(cfg)
    again = ExperimentConfig.from_dict(tomllib.loads(cfg.to_toml()))
    assert again == cfg and again.sim.mjcf.terrain is not None
    assert "terrain" not in ExperimentConfig().to_toml()  # flat runs' files unchanged
    with pytest.raises(ParameterError, match=r"sim.mjcf.terrain.profile = 'hills'"):
        ExperimentConfig.from_dict({"sim": {"mjcf": {"terrain": {"profile": "hills"}}}})
