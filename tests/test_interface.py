"""The shared interface types: an observation's readings array and its fields."""

from __future__ import annotations

import numpy as np
import pytest

from quadvmc.interface import (
    PACKED_STATE_SIZE,
    READINGS_LAYOUT,
    READINGS_SIZE,
    BodyState,
    Observation,
    split_readings,
)
from quadvmc.jit import python_version


def fields(rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {name: rng.normal(size=shape) for name, _, _, shape in READINGS_LAYOUT}


def test_the_layout_tiles_the_readings_in_field_order() -> None:
    stops = [0] + [stop for _, _, stop, _ in READINGS_LAYOUT]
    starts = [start for _, start, _, _ in READINGS_LAYOUT]
    assert starts == stops[:-1] and stops[-1] == READINGS_SIZE
    for _, start, stop, shape in READINGS_LAYOUT:
        assert stop - start == int(np.prod(shape))


@pytest.mark.parametrize("compiled", [True, False])
def test_split_readings_gives_the_layouts_views(compiled: bool, rng: np.random.Generator) -> None:
    r = rng.normal(size=READINGS_SIZE)
    split = split_readings if compiled else python_version(split_readings)
    parts = split(r)
    assert [n for n, *_ in READINGS_LAYOUT] == ["quat", "gyro", "acc", "q", "qd", "foot_force"]
    for part, (_, start, stop, shape) in zip(parts, READINGS_LAYOUT, strict=True):
        assert part.shape == shape
        np.testing.assert_array_equal(part.reshape(-1), r[start:stop])
    r[12] = 99.0  # views, not copies
    assert parts[3][0, 2] == 99.0


def test_an_observation_of_fields_copies_them_into_its_readings(
    rng: np.random.Generator,
) -> None:
    f = fields(rng)
    obs = Observation(0.5, **f)
    r = obs.readings
    assert r.shape == (READINGS_SIZE,) and r.dtype == np.float64
    for name, start, stop, shape in READINGS_LAYOUT:
        np.testing.assert_array_equal(r[start:stop], f[name].reshape(-1))
        v = getattr(obs, name)
        assert v.shape == shape and np.shares_memory(v, r)
        assert not np.shares_memory(v, f[name])  # a copy of what was given
    obs.q = np.zeros((4, 3))  # setting a field writes into the readings
    np.testing.assert_array_equal(obs.readings[10:22], 0.0)
    np.testing.assert_array_equal(obs.q, 0.0)
    obs.q[1, 2] = 5.0  # and the fields are views of them
    assert obs.readings[15] == 5.0


def test_an_observation_of_readings_keeps_them(rng: np.random.Generator) -> None:
    r = rng.normal(size=READINGS_SIZE)
    truth = object()
    obs = Observation.from_readings(1.25, r, truth)  # type: ignore[arg-type]
    assert obs.readings is r and obs.t == 1.25 and obs.truth is truth
    for name, start, stop, shape in READINGS_LAYOUT:
        v = getattr(obs, name)
        assert v.shape == shape and np.shares_memory(v, r)
        np.testing.assert_array_equal(v.reshape(-1), r[start:stop])


def test_replace_shares_the_readings_unless_one_changes(rng: np.random.Generator) -> None:
    r = rng.normal(size=READINGS_SIZE)
    kept = r.copy()
    obs = Observation.from_readings(1.0, r)
    later = obs.replace(t=2.0)
    assert later.t == 2.0 and obs.t == 1.0 and later.readings is r
    other = obs.replace(gyro=np.ones(3))
    np.testing.assert_array_equal(other.readings[4:7], 1.0)
    np.testing.assert_array_equal(other.readings[7:], kept[7:])
    np.testing.assert_array_equal(r, kept)  # the original is left alone
    with pytest.raises(TypeError, match="no field 'speed'"):
        obs.replace(speed=1.0)


def test_readings_of_the_wrong_size_are_refused(rng: np.random.Generator) -> None:
    f = fields(rng)
    f["q"] = np.zeros((4, 2))
    with pytest.raises(ValueError, match=r"observation q: 8 values, expected shape \(4, 3\)"):
        Observation(0.0, **f)
    obs = Observation(0.0, **fields(rng))
    with pytest.raises(ValueError, match="observation gyro: 2 values"):
        obs.gyro = np.zeros(2)


def test_a_packed_body_state_has_views_of_it(rng: np.random.Generator) -> None:
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_matrix()
    packed = np.concatenate([rng.normal(size=9), R.reshape(-1)])
    assert packed.shape == (PACKED_STATE_SIZE,)
    s = BodyState.from_packed(packed)
    for value, (start, stop) in ((s.p, (0, 3)), (s.v, (3, 6)), (s.omega, (6, 9))):
        assert np.shares_memory(value, packed)
        np.testing.assert_array_equal(value, packed[start:stop])
    np.testing.assert_array_equal(s.R, R)
    assert s.rpy == pytest.approx((0.1, -0.2, 0.3))
    given = BodyState.from_packed(packed, (1.0, 2.0, 3.0))
    assert given.rpy == (1.0, 2.0, 3.0)  # its maker's, as given
    s.v = np.zeros(3)  # a field set is the state's own
    np.testing.assert_array_equal(s.v, 0.0)
    assert not np.all(packed[3:6] == 0.0)  # the packed array is left alone


def test_a_body_state_packs_its_fields(rng: np.random.Generator) -> None:
    """BodyState.packed: p, v, omega, R row by row, which split_state takes apart again;
    a state made packed keeps its array."""
    from quadvmc.interface import BodyState, split_state

    p, v, omega = rng.normal(size=(3, 3))
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    packed = BodyState(p, v, R, omega).packed
    for a, b in zip(split_state(packed), (p, v, omega, R), strict=True):
        assert np.array_equal(a, b)
    assert BodyState.from_packed(packed).packed is packed
