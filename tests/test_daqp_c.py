"""DAQP's C binding (controllers.daqp_c) against DAQP's own Python interface."""

from __future__ import annotations

import numpy as np
import pytest

from quadvmc.controllers import daqp_c
from quadvmc.controllers.force_qp import (
    FORCE_SCALE,
    ForceDistributionQP,
    ForceQpParams,
    friction_pyramid,
    qp_step,
    qp_terms,
)
from quadvmc.jit import python_version

daqp = pytest.importorskip("daqp")
needs_binding = pytest.mark.skipif(
    not daqp_c.available(), reason=f"the binding needs daqp {daqp_c.DAQP_VERSION}"
)


def problems(n: int, seed: int, count: int = 200):
    """A sequence of the force QP's problems for n feet (random feet and wrenches)."""
    rng = np.random.default_rng(seed)
    stance = np.zeros(4, dtype=bool)
    stance[:n] = True
    S = np.array([450.0, 450, 450, 20, 20, 50])
    rs, A = np.zeros((n, 3)), np.zeros((6, 3 * n))
    f_prev = np.zeros((4, 3))
    for _ in range(count):
        r = rng.normal(size=(4, 3)) * 0.3
        r[:, 2] = -0.5
        w = np.array([*rng.normal(size=3) * 30, *rng.normal(size=2) * 80, 900 + rng.normal() * 300])
        H, g = np.zeros((3 * n, 3 * n)), np.zeros(3 * n)
        qp_terms(r, stance, S, w, f_prev, 2e-3, 1e-3, FORCE_SCALE, rs, A, H, g)
        yield H, g
        f_prev = rng.normal(size=(4, 3)) * 50


@needs_binding
@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_the_binding_solves_as_daqps_model_bit_for_bit(n: int) -> None:
    """Set up, then updated and warm-started, with a new set-up now and then and
    other bounds at times: the same solutions and exit flags as daqp.Model."""
    C = friction_pyramid(0.25, n)
    lo, hi = np.full(5 * n, -1e20), np.zeros(5 * n)
    lo[4::5], hi[4::5] = 0.1, 8.0
    lo2, hi2 = lo.copy(), hi.copy()
    lo2[4::5], hi2[4::5] = 3.0, 4.0
    H, g = np.zeros((3 * n, 3 * n)), np.zeros(3 * n)
    model, ours = daqp.Model(), daqp_c.Solver()
    flags = set()
    for k, (H_k, g_k) in enumerate(problems(n, seed=n)):
        H[:], g[:] = H_k, g_k  # the arrays both were set up with, changed in place
        if k % 60 == 0:
            a = model.setup(H, g, C, hi, lo, np.zeros(5 * n, dtype=np.int32))[0]
            b = ours.setup(H, g, C, hi, lo, np.zeros(5 * n, dtype=np.int32))
            assert a == b > 0
            model.settings = {"iter_limit": 50}
            ours.settings.iter_limit = 50
        elif k % 60 == 30:  # other bounds, then back
            model.update(H=H, f=g, bupper=hi2, blower=lo2)
            ours.update(hi2, lo2)
        elif k % 60 == 31:
            model.update(H=H, f=g, bupper=hi, blower=lo)
            ours.update(hi, lo)
        else:
            model.update(H=H, f=g)
            ours.update()
        x_a, _, flag_a, _ = model.solve()
        x_b, flag_b = ours.solve()
        assert flag_a == flag_b
        np.testing.assert_array_equal(x_a, x_b)
        flags.add(flag_a)
    assert 1 in flags


@needs_binding
def test_a_setup_that_fails_is_reported_as_daqps() -> None:
    C = friction_pyramid(0.25, 1)
    H, g = np.eye(3), np.zeros(3)
    lo, hi = np.full(5, -1e20), np.zeros(5)
    lo[4], hi[4] = 5.0, 1.0  # lower above upper
    a = daqp.Model().setup(H, g, C, hi, lo, np.zeros(5, dtype=np.int32))[0]
    b = daqp_c.Solver().setup(H, g, C, hi, lo, np.zeros(5, dtype=np.int32))
    assert a == b < 0


@needs_binding
def test_setup_refuses_arrays_it_cannot_point_at() -> None:
    C = friction_pyramid(0.25, 1)
    with pytest.raises(ValueError, match="H must be a C-ordered float64"):
        daqp_c.Solver().setup(np.eye(3, dtype=np.float32), np.zeros(3), C, np.zeros(5),
                              np.zeros(5), np.zeros(5, dtype=np.int32))  # fmt: skip
    with pytest.raises(ValueError, match=r"f has shape \(2,\), expected \(3,\)"):
        daqp_c.Solver().setup(np.eye(3), np.zeros(2), C, np.zeros(5), np.zeros(5),
                              np.zeros(5, dtype=np.int32))  # fmt: skip
    with pytest.raises(RuntimeError, match="not set up"):
        daqp_c.Solver().solve()


def test_the_qp_with_and_without_the_binding_gives_the_same_forces(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The same sequence of solves through the binding (compiled qp_step), through
    qp_step interpreted, and through daqp.Model (the binding switched off)."""
    rng = np.random.default_rng(5)
    seq = []
    for _ in range(300):
        stance = rng.random(4) < 0.6
        r = rng.normal(size=(4, 3)) * 0.3
        r[:, 2] = -0.5
        w = np.array([*rng.normal(size=3) * 30, *rng.normal(size=2) * 80, 900 + rng.normal() * 300])
        seq.append((r, stance, w))
    # a failed solve (fallback), then more of the same feet: set up afresh
    stance = np.array([True, False, True, False])
    for i in range(100, 110):
        seq[i] = (seq[i][0], stance, seq[i][2] * (np.nan if i == 100 else 1.0))

    setups = [0]

    def counted(cls: type) -> None:
        setup = cls.setup

        def wrapper(self: object, *args: object) -> object:
            setups[0] += 1
            return setup(self, *args)

        monkeypatch.setattr(cls, "setup", wrapper)

    def run() -> tuple[np.ndarray, int, int, int]:
        setups[0] = 0
        qp = ForceDistributionQP(ForceQpParams())
        out = np.array([qp.solve(r, s, w) for r, s, w in seq])
        return out, qp.solves, qp.fallbacks, setups[0]

    model_class = daqp.Model

    class CountedModel:  # daqp.Model with its set-ups counted
        def __init__(self) -> None:
            self._m = model_class()

        def setup(self, *args: object) -> object:
            setups[0] += 1
            return self._m.setup(*args)

        def __getattr__(self, name: str) -> object:
            return getattr(self._m, name)

        def __setattr__(self, name: str, value: object) -> None:
            if name == "_m":
                object.__setattr__(self, name, value)
            else:
                setattr(self._m, name, value)

    if daqp_c.available():
        counted(daqp_c.Solver)
    ref = run()
    assert ref[1] == 300 and ref[2] >= 1
    if daqp_c.available():
        import quadvmc.controllers.force_qp as fq

        monkeypatch.setattr(fq, "qp_step", python_version(qp_step))
        interpreted = run()
        monkeypatch.setattr(fq, "qp_step", qp_step)
        monkeypatch.setattr(daqp_c, "available", lambda: False)
        monkeypatch.setattr(daqp, "Model", CountedModel)
        model = run()
        # the same forces and counts, and a failed solve sets its workspace up afresh
        # in each (one set-up per number of feet, one more per fallback)
        for other in (interpreted, model):
            np.testing.assert_array_equal(other[0], ref[0])
            assert other[1:] == ref[1:]
