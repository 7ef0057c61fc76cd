"""SE(3) primitives: closed forms against scipy and against their own inverses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from quadvmc.errors import ShapeError
from quadvmc.model import screws


def random_transform(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def test_skew_matches_cross_product(rng: np.random.Generator) -> None:
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert np.allclose(screws.skew(a) @ b, np.cross(a, b), atol=1e-14)
        assert np.allclose(screws.unskew(screws.skew(a)), a)


def test_exp3_matches_scipy_rotvec(rng: np.random.Generator) -> None:
    for _ in range(50):
        wt = rng.normal(size=3) * rng.uniform(0, 3)
        assert np.allclose(screws.exp3(wt), Rotation.from_rotvec(wt).as_matrix(), atol=1e-12)


def test_exp6_matches_matrix_exponential(rng: np.random.Generator) -> None:
    for _ in range(50):
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        S = np.concatenate([w, rng.normal(size=3)])
        theta = rng.uniform(-3, 3)
        assert np.allclose(screws.exp6(S * theta), expm(screws.twist_matrix(S) * theta), atol=1e-10)
    # pure translation
    S = np.array([0, 0, 0, 1.0, 2.0, 3.0])
    assert np.allclose(screws.exp6(S * 0.5)[:3, 3], [0.5, 1.0, 1.5])


def test_exp_log_round_trip(rng: np.random.Generator) -> None:
    for _ in range(100):
        T = random_transform(rng)
        assert np.allclose(screws.exp6(screws.log6(T)), T, atol=1e-9)
        R = T[:3, :3]
        assert np.allclose(screws.exp3(screws.log3(R)), R, atol=1e-9)


def test_log6_matches_scipy_logm(rng: np.random.Generator) -> None:
    T = random_transform(rng)
    L = logm(T).real
    V = screws.log6(T)
    assert np.allclose(screws.twist_matrix(V), L, atol=1e-8)


def test_log3_near_pi_and_identity() -> None:
    for axis in (np.array([1.0, 0, 0]), np.array([0, 1.0, 1.0]) / np.sqrt(2)):
        R = screws.exp3(axis * (np.pi - 1e-9))
        assert np.allclose(screws.exp3(screws.log3(R)), R, atol=1e-7)
    assert np.allclose(screws.log3(np.eye(3)), 0.0)


def test_adjoint_is_a_homomorphism(rng: np.random.Generator) -> None:
    for _ in range(30):
        T1, T2 = random_transform(rng), random_transform(rng)
        assert np.allclose(
            screws.adjoint(T1 @ T2), screws.adjoint(T1) @ screws.adjoint(T2), atol=1e-10
        )
        assert np.allclose(screws.adjoint(screws.trans_inv(T1)), np.linalg.inv(screws.adjoint(T1)))


def test_adjoint_maps_twists_like_conjugation(rng: np.random.Generator) -> None:
    T = random_transform(rng)
    V = rng.normal(size=6)
    lhs = screws.twist_matrix(screws.adjoint(T) @ V)
    rhs = T @ screws.twist_matrix(V) @ np.linalg.inv(T)
    assert np.allclose(lhs, rhs, atol=1e-10)


def test_ad_is_the_lie_bracket(rng: np.random.Generator) -> None:
    V1, V2 = rng.normal(size=6), rng.normal(size=6)
    M1, M2 = screws.twist_matrix(V1), screws.twist_matrix(V2)
    assert np.allclose(screws.twist_matrix(screws.ad(V1) @ V2), M1 @ M2 - M2 @ M1, atol=1e-12)


def test_screw_axis_of_a_revolute_joint() -> None:
    S = screws.screw_axis([0, 0, 1.0], [1.0, 0, 0])
    # rotating about z through (1, 0, 0) by pi maps the origin to (2, 0, 0)
    T = screws.exp6(S * np.pi)
    assert np.allclose(T @ [0, 0, 0, 1.0], [2.0, 0, 0, 1.0], atol=1e-12)


@pytest.mark.parametrize(
    "call",
    [
        lambda: screws.skew([1.0, 2.0]),
        lambda: screws.exp6(np.full(6, np.nan)),
        lambda: screws.adjoint(np.eye(3)),
        lambda: screws.log6(np.zeros((4, 4))),
        lambda: screws.unskew(np.ones((3, 3))),
    ],
)
def test_bad_input_gives_value_error_with_shapes(call: object) -> None:
    with pytest.raises(ShapeError) as info:
        call()  # type: ignore[operator]
    assert "expected" in str(info.value) and "received" in str(info.value)
