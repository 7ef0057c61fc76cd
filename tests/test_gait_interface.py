"""Tests of the gait interface and registry (quadvmc.gait.base, registry) on the trot."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from quadvmc.errors import ParameterError, ShapeError
from quadvmc.gait import (
    SCHEDULE_FIELDS,
    GaitCommand,
    GaitParams,
    GaitSchedule,
    PeriodicGait,
    PeriodicParams,
    TrotGait,
    compound_cycloid_swing,
    gait_names,
    gait_spec,
    make_gait,
    periodic,
    register_gait,
    trot,
)
from quadvmc.gait.base import SCHEDULE_SIZE, as_kernel_vector, field_indices
from quadvmc.jit import JIT_ENV, python_version
from quadvmc.model.params import RobotParams

ROBOT = RobotParams()
TIMES = np.concatenate([np.linspace(0.0, 9.0, 1801), [0.9999999, 1.0, 1.5, 2.0, 4.0, 1e5]])
PROFILES = [{}, {"stance_profile": "linear"}, {"stand_time": 0.0, "ramp_time": 0.0}]


# -------------------------------------------------------------------- registry
def test_registry_names_the_builtin_gaits() -> None:
    assert gait_names()[:6] == ("trot", "periodic", "walk", "pace", "bound", "pronk")
    assert gait_spec("trot").params_type is GaitParams
    assert gait_spec("walk").defaults.duty == 0.75
    assert isinstance(make_gait("trot", ROBOT), TrotGait)
    assert isinstance(make_gait("pace", ROBOT), PeriodicGait)


def test_unknown_gait_names_the_known_ones() -> None:
    with pytest.raises(ParameterError) as err:
        make_gait("gallop", ROBOT)
    assert err.value.field == "gait.name"
    assert err.value.value == "gallop"
    for name in gait_names():
        assert name in str(err.value)
    with pytest.raises(ParameterError):
        gait_spec(None)  # type: ignore[arg-type]


def test_make_gait_rejects_parameters_of_another_gait() -> None:
    with pytest.raises(ParameterError) as err:
        make_gait("trot", ROBOT, PeriodicParams())
    assert err.value.field == "gait.trot"
    with pytest.raises(ParameterError) as err:
        make_gait("walk", ROBOT, command=(0.5, 0.0, 0.0))
    assert err.value.field == "command"


def test_register_gait_checks_its_arguments() -> None:
    @dataclass(frozen=True)
    class Params:
        duty: float = 0.5

    def factory(robot: RobotParams, params: Params, command: GaitCommand | None) -> PeriodicGait:
        return PeriodicGait(PeriodicParams(duty=params.duty), robot, command)

    with pytest.raises(ParameterError) as err:
        register_gait("x-test", dict, factory, "not a dataclass")
    assert err.value.field == "params_type"
    with pytest.raises(ParameterError) as err:
        register_gait("x-test", Params, factory, "wrong defaults", PeriodicParams())
    assert err.value.field == "defaults"
    with pytest.raises(ParameterError) as err:
        register_gait("trot", Params, factory, "taken")
    assert err.value.field == "gait.name"
    spec = register_gait("x-test", Params, factory, "a test gait")
    assert register_gait("x-test", Params, factory, "again").factory is spec.factory
    gait = make_gait("x-test", ROBOT, Params(duty=0.6))
    assert gait.params.duty == 0.6


# --------------------------------------------------------------------- command
def test_command_checks_its_fields() -> None:
    assert GaitCommand(1, 0, 0).vx == 1.0
    np.testing.assert_array_equal(GaitCommand(0.5, -0.2, 0.3).as_array(), [0.5, -0.2, 0.3])
    for field in ("vx", "vy", "yaw_rate"):
        with pytest.raises(ParameterError) as err:
            GaitCommand(**{field: math.nan})  # type: ignore[arg-type]
        assert err.value.field == f"command.{field}"


def test_trot_takes_a_forward_command_and_refuses_others() -> None:
    assert TrotGait(GaitParams(), ROBOT).command == GaitCommand(vx=0.5)
    own = TrotGait(GaitParams(), ROBOT, GaitCommand(vx=0.5))
    assert own.params is own.gait and own.gait == GaitParams()  # its own speed: unchanged
    fast = make_gait("trot", ROBOT, command=GaitCommand(vx=0.8))
    assert fast.params.step_length == pytest.approx(0.8 * 0.5)  # S = vx T_m
    assert fast.command.vx == pytest.approx(0.8)
    assert fast.schedule(30.0).velocity[0] == pytest.approx(0.8)
    for command, field in (
        (GaitCommand(vx=-0.2), "command.vx"),
        (GaitCommand(vx=3.0), "command.vx"),  # a step out of the leg's reach
        (GaitCommand(vx=0.5, vy=0.1), "command.vy"),
        (GaitCommand(vx=0.5, yaw_rate=0.2), "command.yaw_rate"),
    ):
        with pytest.raises(ParameterError) as err:
            make_gait("trot", ROBOT, command=command)
        assert err.value.field == field


def test_trot_at_its_own_speed_gives_todays_numbers() -> None:
    a = make_gait("trot", ROBOT)
    b = make_gait("trot", ROBOT, command=GaitCommand(vx=0.5))
    np.testing.assert_array_equal(a.kernel_params, b.kernel_params)
    np.testing.assert_array_equal(a.kernel_table, b.kernel_table)


# ----------------------------------------------------------- kernel parameters
def test_index_constants_follow_the_dataclass_fields() -> None:
    fields = [f.upper() for f in trot.TrotKernelParams.__dataclass_fields__]
    for i, name in enumerate(fields):
        assert getattr(trot, f"G_{name}") == i
    fields = [f.upper() for f in periodic.PeriodicKernelParams.__dataclass_fields__]
    for i, name in enumerate(fields):
        assert getattr(periodic, f"P_{name}") == i
    assert field_indices(trot.TrotKernelParams) == tuple(range(trot.GAIT_PARAM_SIZE))
    with pytest.raises(ParameterError):
        field_indices(int)
    with pytest.raises(ParameterError):
        as_kernel_vector(trot.TrotKernelParams)


def test_trot_kernel_vector_is_unchanged() -> None:
    g = TrotGait(GaitParams(), ROBOT)
    expected = [0.5, 1.0, 1.0, -0.62, 9.0, g.kernel_params[5], 0.25, 0.25, 0.1, 0.125, -0.125, 0.5]
    np.testing.assert_array_equal(g.kernel_params, expected)


def test_schedule_views_share_one_buffer() -> None:
    s = GaitSchedule()
    assert s.values.shape == (SCHEDULE_SIZE,)
    for name, shape in SCHEDULE_FIELDS:
        view = getattr(s, name)
        assert view.shape == shape
        assert np.shares_memory(view, s.values)
    assert s.planned_stance.dtype == bool


# ------------------------------------------------ the interface on the trot
@pytest.mark.parametrize("changes", PROFILES)
def test_trot_schedule_equals_the_trots_methods(changes: dict[str, object]) -> None:
    gait = TrotGait(GaitParams(**changes), ROBOT)  # type: ignore[arg-type]
    s = GaitSchedule()
    for t in TIMES.tolist():
        gait.schedule_into(t, s)
        np.testing.assert_array_equal(s.planned_stance, gait.in_stance(t))
        progress = gait.swing_progress(t)
        swing = ~s.planned_stance
        np.testing.assert_array_equal(s.phase[swing], progress[swing])
        p, v, a = gait.foot_targets(t)
        np.testing.assert_array_equal(s.feet[0], p)
        np.testing.assert_array_equal(s.feet[1], v)
        np.testing.assert_array_equal(s.feet[2], a)
        assert s.body_ref[0, 0] == gait.body_position(t)
        assert s.body_ref[1, 0] == gait.body_velocity(t)
        assert s.body_ref[2, 0] == gait.body_acceleration(t)
        np.testing.assert_array_equal(s.body_ref[:, 1:], 0.0)
        assert s.velocity[0] == gait.commanded_speed(t)
        np.testing.assert_array_equal(s.velocity[1:], 0.0)
        assert s.clock[1] == pytest.approx(gait.phase(t), abs=1e-12)
        # the phase began phase * length ago
        np.testing.assert_allclose(s.phase_start + s.phase * s.phase_length, t, atol=1e-9)
        assert np.all((s.phase >= 0.0) & (s.phase <= 1.0))


def test_trot_schedule_while_standing_and_walking() -> None:
    gait = make_gait("trot", ROBOT)
    s = gait.schedule(0.25)
    assert s.planned_stance.all() and s.clock[0] == -1.0
    np.testing.assert_allclose(s.phase, 0.25)
    np.testing.assert_allclose(s.phase_length, 1.0)
    s = gait.schedule(1.0 + 2.0 * 1.0 + 0.1)  # cycle 2, RF+LH swinging
    np.testing.assert_array_equal(s.planned_stance, [False, True, False, True])
    assert s.clock[0] == 2.0
    np.testing.assert_allclose(s.phase_start, 3.0)
    np.testing.assert_allclose(s.phase_length, 0.5)


def test_interface_queries_follow_the_schedule() -> None:
    gait = make_gait("trot", ROBOT)
    t = 5.3
    np.testing.assert_array_equal(gait.body_reference(t)[:, 0], [
        gait.body_position(t), gait.body_velocity(t), gait.body_acceleration(t)
    ])  # fmt: skip
    np.testing.assert_array_equal(gait.commanded_velocity(t), [0.5, 0.0, 0.0])
    assert gait.cycle_time == 1.0 and gait.stand_time == 1.0
    with pytest.raises(ParameterError) as err:
        gait.schedule(-1.0)
    assert err.value.field == "t"


def test_swing_trajectory_is_eq_42_43_relative_to_the_stance_point() -> None:
    gait = make_gait("trot", ROBOT)
    S, H, T = 0.25, 0.1, 0.5
    for u in np.linspace(0.0, T, 11).tolist():
        p, v, a = gait.swing_trajectory((-S / 2, 0.0, -0.62), (S / 2, 0.0, -0.62), u, T, H)
        x, z, xd, zd, xdd, zdd = compound_cycloid_swing(u, T, S, H)
        np.testing.assert_allclose(p, [x, 0.0, -0.62 + z], atol=1e-15)
        np.testing.assert_allclose(v, [xd, 0.0, zd], atol=1e-12)
        np.testing.assert_allclose(a, [xdd, 0.0, zdd], atol=1e-9)


def test_swing_trajectory_lands_with_the_stance_velocity() -> None:
    gait = make_gait("walk", ROBOT)
    v_body = np.array([0.4, -0.1, 0.0])
    for u in (0.0, 0.3):
        _, v, a = gait.swing_trajectory(
            (-0.1, 0.02, -0.6), (0.1, -0.03, -0.6), u, 0.3, 0.08, v_body
        )
        np.testing.assert_allclose(v, -v_body, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-9)
    with pytest.raises(ParameterError) as err:
        gait.swing_trajectory((0, 0, 0), (0, 0, 0), 0.4, 0.3, 0.08)
    assert err.value.field == "u"
    with pytest.raises(ShapeError):
        gait.swing_trajectory((0, 0), (0, 0, 0), 0.1, 0.3, 0.08)


# ------------------------------------------------- compiled against interpreted
_DUMP = """
import json, sys
import numpy as np
from quadvmc.gait import GaitCommand, GaitSchedule, make_gait
from quadvmc.model.params import RobotParams
out = {}
for name, cmd in (("trot", None), ("walk", GaitCommand(0.4, 0.1, 0.3)), ("pronk", None)):
    g, s, rows = make_gait(name, RobotParams(), command=cmd), GaitSchedule(), []
    for t in np.linspace(0.0, 6.0, 241).tolist():
        g.schedule_into(t, s)
        rows.append(s.values.tolist() + s.planned_stance.astype(float).tolist())
    out[name] = rows
json.dump(out, sys.stdout)
"""


def _dump(no_jit: bool) -> dict[str, np.ndarray]:
    env = dict(os.environ)
    env[JIT_ENV] = "1" if no_jit else "0"
    res = subprocess.run(
        [sys.executable, "-c", _DUMP], env=env, capture_output=True, text=True, check=True,
        timeout=300,
    )  # fmt: skip
    return {k: np.array(v) for k, v in json.loads(res.stdout).items()}


def test_schedules_interpreted_and_compiled_agree() -> None:
    """QUADVMC_NO_JIT=1 (every kernel interpreted) against the compiled kernels."""
    interpreted, compiled = _dump(True), _dump(False)
    for name, ref in interpreted.items():
        scale = np.maximum(np.abs(ref).max(axis=0), 1.0)
        np.testing.assert_allclose(compiled[name] / scale, ref / scale, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("name", ["trot", "walk", "bound"])
def test_schedule_kernel_python_version_agrees(name: str) -> None:
    gait = make_gait(name, ROBOT, command=None if name == "trot" else GaitCommand(0.3, 0.0, 0.4))
    fn = python_version(gait.schedule_kernel)
    s, ref = GaitSchedule(), GaitSchedule()
    for t in np.linspace(0.0, 5.0, 101).tolist():
        fn(*gait.kernel_args, t, s.planned_stance, s.values)
        gait.schedule_into(t, ref)
        np.testing.assert_array_equal(s.planned_stance, ref.planned_stance)
        np.testing.assert_allclose(s.values, ref.values, rtol=1e-13, atol=1e-13)


# ---------------------------------------------------------------------- example
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "custom_gait.py"


@pytest.mark.slow
def test_custom_gait_example_runs() -> None:
    res = subprocess.run(
        [sys.executable, str(EXAMPLE), "--duration", "4.0"], capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    # balance walked its registered gait: it did not fall and went forward (0.3 m/s
    # after a 1 s stand and a 1 s ramp: about 0.7 m)
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("simulate("))
    assert "fell: False" in line, line
    walked = float(line.rsplit("walked", 1)[1].split()[0])
    assert 0.4 < walked < 1.0, line


def test_custom_gait_example_registers_a_working_gait(monkeypatch: pytest.MonkeyPatch) -> None:
    spec = importlib.util.spec_from_file_location("custom_gait_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # its dataclass looks itself up
    spec.loader.exec_module(module)
    assert "creep-trot" in gait_names()
    stance = module.check_schedule("creep-trot", GaitCommand(vx=0.3), samples=400)
    np.testing.assert_allclose(stance.mean(axis=0), 0.6, atol=1e-2)
    assert stance.all(axis=1).any()  # four feet down while the pairs overlap
