"""Per-call cost of quadvmc's leg kinematics and dynamics against modern_robotics and Pinocchio.

Run from the repository root (the package installed, or with ``PYTHONPATH=src``)::

    python benchmarks/kinematics.py [--json] [--n N] [--repeat R] [--min-time S] [--leg RF]

One run prints one table, for one leg (RF of :func:`quadvmc.model.params.paper_robot` by default):

* per call, single configuration: quadvmc against ``modern_robotics`` for the same outputs
  (FK + space Jacobian, FK pose, foot Jacobian, IK, inverse dynamics), with the ratio
  modern_robotics / quadvmc;
* batched at N configurations (default 10000): quadvmc's ``*_batch`` methods, total time / N,
  beside quadvmc's own per-call time and Pinocchio's per-call time for the same quantity.

Every pair is checked to compute the same numbers (``numpy.allclose``) before it is timed.

Timing follows :mod:`timeit`: a loop of ``number`` calls timed with
:func:`time.perf_counter`, ``number`` grown until one loop lasts ``--min-time`` seconds
(so slow modern_robotics calls get fewer loops), garbage collection off, ``--repeat``
loops; the table reports the median per call and, in brackets, the best.

With ``--json`` the last line of stdout is one JSON object with every figure: per-call
times end in ``_us``, batched per-configuration times start with ``batch`` and end in
``_us``, ratios contain ``ratio``.
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from quadvmc.model.dynamics import LegDynamics
from quadvmc.model.params import LEG_NAMES, RobotParams, paper_robot

try:
    import modern_robotics as mr
except ImportError:  # pragma: no cover - a dev dependency
    raise SystemExit(
        "benchmarks/kinematics.py needs modern_robotics: pip install modern-robotics"
    ) from None

TARGET_FK_JAC_US = 10.0
"""Target: quadvmc FK + space Jacobian per call [us]."""
TARGET_FK_JAC_RATIO = 15.0
"""Target: modern_robotics / quadvmc time for FK + space Jacobian."""
TARGET_BATCH_FK_JAC_US = 1.0
"""Target: batched FK + Jacobian per configuration [us]."""
TARGET_PIN_RATIO = 1.0
"""Target: Pinocchio / quadvmc time for one leg's foot position + Jacobian (issue 8)."""
TARGET_ID_RATIO = 30.0
"""Target: modern_robotics / quadvmc time for one leg's inverse dynamics (issue 8)."""
TARGET_FK_POE_RATIO = 15.0
"""Target: modern_robotics / quadvmc time for the general PoE forward kinematics (issue 8)."""

THETA = np.array([0.15, -0.45, 0.9])
"""The configuration timed per call [rad] (a stance-like pose, inside every leg's limits)."""
IK_GUESS_OFFSET = 0.1
"""Offset [rad] of modern_robotics' IK initial guess from the solution."""
IK_TOL = 1e-6
"""modern_robotics IKinSpace tolerances eomg and ev."""
GRAVITY = np.array([0.0, 0.0, -9.81])
ATOL = 1e-9
PIN_MODEL_FILE = Path(__file__).resolve().parents[1] / "tests" / "pinocchio_model.py"


# --------------------------------------------------------------------------- timing
def measure(
    fn: Callable[..., object], args: Sequence[object], repeat: int, min_time: float
) -> tuple[float, float]:
    """Seconds per call of ``fn(*args)``: (median, best) over ``repeat`` timed loops."""
    call_args = tuple(args)

    def loop(number: int) -> float:
        t0 = time.perf_counter()
        for _ in range(number):
            fn(*call_args)
        return time.perf_counter() - t0

    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        number = 1
        while True:  # timeit.Timer.autorange, with our minimum loop time
            t = loop(number)
            if t >= min_time:
                break
            # aim straight for min_time (with 20% margin), at most 10x per step
            grow = 10.0 if t <= 0 else min(10.0, 1.2 * min_time / t)
            number = max(number + 1, int(number * grow))
        times = [loop(number) / number for _ in range(repeat)]
    finally:
        if gc_was_enabled:
            gc.enable()
    return statistics.median(times), min(times)


# ------------------------------------------------------------------------- pinocchio
def import_pinocchio() -> ModuleType | None:
    try:
        import pinocchio
    except ImportError:
        return None
    return pinocchio


def _revolute(pin: ModuleType, axis: np.ndarray) -> Any:
    if np.array_equal(axis, [1.0, 0.0, 0.0]):
        return pin.JointModelRX()
    if np.array_equal(axis, [0.0, 1.0, 0.0]):
        return pin.JointModelRY()
    return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))


def build_pinocchio_leg(pin: ModuleType, robot: RobotParams, leg_name: str) -> tuple[Any, int]:
    """A fixed-base Pinocchio model of one leg, with its foot frame.

    Revolute joints about hip (-m, 0, 0), thigh and calf (0, -iota, 0) (RX/RY where the sign
    is positive), at p_hip, p_hip - (0, 0, l1), p_hip - (0, 0, l1 + l2); the foot frame at
    p_hip - (0, 0, l1 + l2 + l3); link inertias from ``robot``. q = quadvmc's theta.
    """
    leg = LegDynamics(robot, leg_name)
    model = pin.Model()
    model.name = f"quadvmc_leg_{leg_name}"
    links = (robot.hip_link, robot.thigh, robot.calf)
    parent, prev = 0, np.zeros(3)
    for i, name in enumerate(("hip", "thigh", "calf")):
        axis = leg.S_s[:3, i]
        point = leg.joint_points_home[i]
        jid = model.addJoint(
            parent, _revolute(pin, axis), pin.SE3(np.eye(3), point - prev), f"{leg_name}_{name}"
        )
        link = links[i]
        inertia = pin.Inertia(link.mass, np.array(link.com), np.diag(link.inertia))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent, prev = jid, point
    foot = pin.SE3(np.eye(3), leg.M_sb[:3, 3] - prev)
    fid = model.addFrame(pin.Frame(f"{leg_name}_foot", parent, foot, pin.FrameType.OP_FRAME))
    return model, int(fid)


def _external_pinocchio_leg(
    pin: ModuleType, robot: RobotParams, leg_name: str
) -> tuple[Any, int, str] | None:
    """One leg, fixed base, from ``build_model`` of tests/pinocchio_model.py, if usable.

    That file is the tests' independent reference model; any failure to load or use it
    (the benchmark then builds its own model) returns None.
    """
    if not PIN_MODEL_FILE.is_file():
        return None
    try:
        spec = importlib.util.spec_from_file_location("_quadvmc_pinocchio_model", PIN_MODEL_FILE)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        model = module.build_model(robot, legs=(leg_name,), floating=False)
        foot = f"{leg_name}_foot"
        if model.nq != 3 or model.nv != 3 or not model.existFrame(foot):
            return None
        return model, int(model.getFrameId(foot)), "tests/pinocchio_model.py:build_model"
    except Exception:  # someone else's file: whatever goes wrong, use the built-in model
        return None


# ---------------------------------------------------------------------------- checks
def random_configs(leg: LegDynamics, rng: np.random.Generator, n: int) -> np.ndarray:
    """n joint vectors inside the limits (0.05 rad margin) with the foot below the hip axis.

    The foot's distance r = l1 + l2 cos t2 + l3 cos(t2 + t3) from the hip axis, in the leg
    plane, is kept above 2 cm: with r < 0 (the leg folded above the hip) the analytic IK
    picks the hip branch t1 + pi, so such configurations do not round-trip.
    """
    lim = leg.limits
    out = np.empty((0, 3))
    while len(out) < n:
        th = rng.uniform(lim[:, 0] + 0.05, lim[:, 1] - 0.05, size=(2 * n + 16, 3))
        r = leg.l1 + leg.l2 * np.cos(th[:, 1]) + leg.l3 * np.cos(th[:, 1] + th[:, 2])
        out = np.concatenate([out, th[r > 0.02]])
    return out[:n]


def _check(name: str, ours: object, ref: object, atol: float = ATOL) -> None:
    a, b = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    if a.shape != b.shape or not np.allclose(a, b, rtol=0.0, atol=atol):
        err = np.max(np.abs(a - b)) if a.shape == b.shape else f"shapes {a.shape}, {b.shape}"
        raise AssertionError(f"{name}: results differ (max |diff| = {err})")


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _count_ik_iterations(
    Slist: np.ndarray, M: np.ndarray, T: np.ndarray, guess: np.ndarray
) -> tuple[np.ndarray, bool, int]:
    """Run mr.IKinSpace once, counting its Newton steps (one JacobianSpace call each)."""
    core = mr.core
    original = core.JacobianSpace
    calls = 0

    def counted(*a: object) -> np.ndarray:
        nonlocal calls
        calls += 1
        return original(*a)

    core.JacobianSpace = counted
    try:
        sol, ok = mr.IKinSpace(Slist, M, T, guess, IK_TOL, IK_TOL)
    finally:
        core.JacobianSpace = original
    return np.asarray(sol), bool(ok), calls


# ------------------------------------------------------------------------------ main
def machine_info(pin: ModuleType | None) -> dict[str, Any]:
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "modern_robotics": getattr(mr, "__version__", "unknown"),
        "pinocchio": None if pin is None else str(pin.__version__),
        "cpu_count": os.cpu_count(),
        "cpu_usable": usable,
    }


def run(n: int, repeat: int, min_time: float, leg_name: str) -> dict[str, Any]:
    """Check, then time everything; returns the figures (seconds converted to us)."""
    pin = import_pinocchio()
    robot = paper_robot()
    leg = LegDynamics(robot, leg_name)
    M, Slist = leg.M_sb, leg.S_s
    th = THETA.copy()
    rng = np.random.default_rng(20261213)
    thd, thdd, F = rng.normal(size=3), rng.normal(size=3), rng.normal(size=6) * 20.0
    Mlist, Glist = list(leg._M_rel), list(leg.G)

    # ---- same numbers first
    T_ref = mr.FKinSpace(M, Slist, th)
    J_ref = mr.JacobianSpace(Slist, th)
    T_q, J_q = leg.fk_and_jacobian(th)
    _check("fk_and_jacobian T vs mr.FKinSpace", T_q, T_ref)
    _check("fk_and_jacobian J_s vs mr.JacobianSpace", J_q, J_ref)
    _check("fk vs mr.FKinSpace", leg.fk(th), T_ref)
    _check("foot_position vs mr.FKinSpace", leg.foot_position(th), T_ref[:3, 3])
    p_q, Jv_q = leg.foot_position_and_jacobian(th)
    p_foot = T_ref[:3, 3]
    # foot point velocity from the space twist: v_s + w_s x p
    _check("foot_position_and_jacobian p", p_q, p_foot)
    _check("foot_position_and_jacobian J vs mr", Jv_q, J_ref[3:] - _skew(p_foot) @ J_ref[:3])
    _check("ik vs theta", leg.ik(p_q), th)
    guess = th + IK_GUESS_OFFSET
    sol, ok, iters = _count_ik_iterations(Slist, M, T_ref, guess)
    if not ok:
        raise AssertionError("mr.IKinSpace did not converge")
    _check("mr.IKinSpace vs theta", sol, th, atol=1e-5)
    tau_q = leg.inverse_dynamics(th, thd, thdd, GRAVITY, F)
    # modern_robotics' Ftip is the wrench the tip applies to the environment: -F_foot
    tau_ref = mr.InverseDynamics(th, thd, thdd, GRAVITY, -F, Mlist, Glist, Slist)
    _check("inverse_dynamics vs mr.InverseDynamics", tau_q, tau_ref)

    thetas = random_configs(leg, rng, n)
    P = leg.foot_position_batch(thetas)
    Pb, Jb = leg.foot_position_and_jacobian_batch(thetas)
    _check("ik_batch round trip", leg.ik_batch(P), thetas)
    _check("foot_position_and_jacobian_batch p", Pb, P)
    for k in range(min(n, 20)):
        pk, Jk = leg.foot_position_and_jacobian(thetas[k])
        _check("batch vs per-call p", Pb[k], pk)
        _check("batch vs per-call J", Jb[k], Jk)

    # ---- pinocchio (optional)
    pin_source = None
    pin_fns: dict[str, Callable[..., object]] = {}
    if pin is not None:
        built = _external_pinocchio_leg(pin, robot, leg_name)
        candidates = [built] if built is not None else []
        model, fid = build_pinocchio_leg(pin, robot, leg_name)
        candidates.append((model, fid, "built-in (benchmarks/kinematics.py)"))
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for model, fid, source in candidates:
            data = model.createData()

            def pin_fk(
                q: np.ndarray, model: Any = model, data: Any = data, fid: int = fid
            ) -> np.ndarray:
                pin.forwardKinematics(model, data, q)
                pin.updateFramePlacement(model, data, fid)
                return data.oMf[fid].translation

            def pin_fk_jac(
                q: np.ndarray, model: Any = model, data: Any = data, fid: int = fid
            ) -> tuple[np.ndarray, np.ndarray]:
                # computeFrameJacobian runs the forward pass and places the frame itself
                J = pin.computeFrameJacobian(model, data, q, fid, LWA)
                return data.oMf[fid].translation, J

            try:
                for q in (th, *thetas[: min(n, 20)]):
                    p_ref, Jv_ref = leg.foot_position_and_jacobian(q)
                    _check("pinocchio foot position", pin_fk(q), p_ref)
                    data = model.createData()  # fresh: the Jacobian call must place the frame
                    p_pin, J_pin = pin_fk_jac(q, data=data)
                    _check("pinocchio foot position (Jacobian call)", p_pin, p_ref)
                    _check("pinocchio translational Jacobian", J_pin[:3], Jv_ref)
            except AssertionError:
                if source.startswith("built-in"):
                    raise
                continue
            pin_source = source
            pin_fns = {"fk": pin_fk, "fk_jacobian": pin_fk_jac}
            break

    # ---- timing
    def t_us(fn: Callable[..., object], *args: object) -> tuple[float, float]:
        med, best = measure(fn, args, repeat, min_time)
        return med * 1e6, best * 1e6

    def t_batch_us(fn: Callable[..., object], *args: object) -> tuple[float, float]:
        med, best = measure(fn, args, repeat, min_time)
        return med * 1e6 / n, best * 1e6 / n

    def mr_fk_jac(M: np.ndarray, S: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return mr.FKinSpace(M, S, q), mr.JacobianSpace(S, q)

    best: dict[str, float] = {}
    res: dict[str, Any] = {}

    def record(key: str, times: tuple[float, float]) -> None:
        res[key], best[key] = times

    record("quadvmc_fk_jacobian_us", t_us(leg.fk_and_jacobian, th))
    record("mr_fk_jacobian_us", t_us(mr_fk_jac, M, Slist, th))
    record("quadvmc_fk_us", t_us(leg.foot_position, th))
    record("quadvmc_fk_poe_us", t_us(leg.fk, th))
    record("mr_fk_us", t_us(mr.FKinSpace, M, Slist, th))
    record("quadvmc_jacobian_us", t_us(leg.foot_position_and_jacobian, th))
    record("mr_jacobian_us", t_us(mr.JacobianSpace, Slist, th))
    record("quadvmc_ik_us", t_us(leg.ik, p_q))
    record("mr_ik_us", t_us(mr.IKinSpace, Slist, M, T_ref, guess, IK_TOL, IK_TOL))
    record("quadvmc_id_us", t_us(leg.inverse_dynamics, th, thd, thdd, GRAVITY, F))
    record(
        "mr_id_us",
        t_us(mr.InverseDynamics, th, thd, thdd, GRAVITY, -F, Mlist, Glist, Slist),
    )
    record("batch_fk_us", t_batch_us(leg.foot_position_batch, thetas))
    record("batch_fk_jacobian_us", t_batch_us(leg.foot_position_and_jacobian_batch, thetas))
    record("batch_ik_us", t_batch_us(leg.ik_batch, P))
    if pin_fns:
        record("pinocchio_fk_us", t_us(pin_fns["fk"], th))
        record("pinocchio_fk_jacobian_us", t_us(pin_fns["fk_jacobian"], th))

    ratios = {
        "fk_jacobian_ratio": ("mr_fk_jacobian_us", "quadvmc_fk_jacobian_us"),
        "fk_ratio": ("mr_fk_us", "quadvmc_fk_us"),
        "fk_poe_ratio": ("mr_fk_us", "quadvmc_fk_poe_us"),
        "jacobian_ratio": ("mr_jacobian_us", "quadvmc_jacobian_us"),
        "ik_ratio": ("mr_ik_us", "quadvmc_ik_us"),
        "id_ratio": ("mr_id_us", "quadvmc_id_us"),
        "pinocchio_fk_jacobian_ratio": ("pinocchio_fk_jacobian_us", "quadvmc_jacobian_us"),
        "pinocchio_batch_fk_jacobian_ratio": ("pinocchio_fk_jacobian_us", "batch_fk_jacobian_us"),
        "pinocchio_fk_ratio": ("pinocchio_fk_us", "quadvmc_fk_us"),
        "pinocchio_batch_fk_ratio": ("pinocchio_fk_us", "batch_fk_us"),
    }
    for key, (num, den) in ratios.items():
        if num in res and den in res:
            res[key] = res[num] / res[den]

    targets = {
        "fk_jacobian_us": (res["quadvmc_fk_jacobian_us"], "<=", TARGET_FK_JAC_US),
        "fk_jacobian_ratio": (res["fk_jacobian_ratio"], ">=", TARGET_FK_JAC_RATIO),
        "batch_fk_jacobian_us": (res["batch_fk_jacobian_us"], "<=", TARGET_BATCH_FK_JAC_US),
        "fk_poe_ratio": (res["fk_poe_ratio"], ">=", TARGET_FK_POE_RATIO),
        "id_ratio": (res["id_ratio"], ">=", TARGET_ID_RATIO),
    }
    if "pinocchio_fk_jacobian_ratio" in res:
        targets["pinocchio_fk_jacobian_ratio"] = (
            res["pinocchio_fk_jacobian_ratio"],
            ">=",
            TARGET_PIN_RATIO,
        )
    res["targets"] = {
        k: {"value": v, "op": op, "limit": lim_, "pass": v <= lim_ if op == "<=" else v >= lim_}
        for k, (v, op, lim_) in targets.items()
    }
    res["best_of"] = best
    res["mr_ik_iterations"] = iters
    res["pinocchio_model"] = pin_source
    res["leg"] = leg_name
    res["theta"] = th.tolist()
    res["n"] = n
    res["repeat"] = repeat
    res["min_time_s"] = min_time
    res["machine"] = machine_info(pin)
    return res


def _fmt(res: dict[str, Any], key: str) -> str:
    if key not in res:
        return "-"
    v, b = res[key], res["best_of"][key]
    return f"{v:.3f} ({b:.3f})" if v < 1.0 else f"{v:.2f} ({b:.2f})"


def _ratio(res: dict[str, Any], key: str) -> str:
    return f"{res[key]:.1f}x" if key in res else "-"


def format_table(res: dict[str, Any]) -> str:
    m = res["machine"]
    pin_missing = m["pinocchio"] is None
    out = [
        f"quadvmc kinematics benchmark: leg {res['leg']} of paper_robot(), "
        f"theta = {res['theta']} rad",
        f"machine: {m['platform']}, {m['processor']}, {m['cpu_usable']}/{m['cpu_count']} CPUs; "
        f"python {m['python']}, numpy {m['numpy']}, modern_robotics {m['modern_robotics']}, "
        f"pinocchio {m['pinocchio'] or 'not installed'}",
        f"timing: median (best) of {res['repeat']} loops of >= {res['min_time_s']:g} s, "
        "microseconds per call; every pair checked equal (atol 1e-9) first",
        "",
        "Targets:",
    ]
    labels = {
        "fk_jacobian_us": "FK + space Jacobian (fk_and_jacobian) <= 10 us",
        "fk_jacobian_ratio": "FK + space Jacobian >= 15x faster than modern_robotics",
        "batch_fk_jacobian_us": "batched FK + Jacobian <= 1 us per configuration",
        "fk_poe_ratio": "general PoE FK (fk) >= 15x faster than modern_robotics",
        "id_ratio": "leg inverse dynamics >= 30x faster than modern_robotics",
        "pinocchio_fk_jacobian_ratio": "foot position + Jacobian at or below Pinocchio's",
    }
    for key, t in res["targets"].items():
        unit = "x" if "ratio" in key else " us"
        out.append(
            f"  {labels[key]:<58} {t['value']:>9.3f}{unit:<3} {'PASS' if t['pass'] else 'MISS'}"
        )
    w = 50
    out += [
        "",
        f"{'Per call, one configuration [us]':<{w}} {'quadvmc':>16} {'modern_robotics':>17} "
        f"{'mr/quadvmc':>10}",
    ]
    rows = [
        (
            "FK + space Jacobian: fk_and_jacobian",
            "quadvmc_fk_jacobian_us",
            "mr_fk_jacobian_us",
            "fk_jacobian_ratio",
        ),
        ("  (mr: FKinSpace + JacobianSpace)", None, None, None),
        ("FK pose: foot_position (closed form)", "quadvmc_fk_us", "mr_fk_us", "fk_ratio"),
        ("FK pose: fk (general PoE)", "quadvmc_fk_poe_us", "mr_fk_us", "fk_poe_ratio"),
        (
            "foot Jacobian: foot_position_and_jacobian",
            "quadvmc_jacobian_us",
            "mr_jacobian_us",
            "jacobian_ratio",
        ),
        ("  (mr: JacobianSpace)", None, None, None),
        ("IK: ik (analytic)", "quadvmc_ik_us", "mr_ik_us", "ik_ratio"),
        (f"  (mr: IKinSpace, Newton, {res['mr_ik_iterations']} iterations", None, None, None),
        (f"   from a guess offset {IK_GUESS_OFFSET} rad, tol {IK_TOL:g})", None, None, None),
        ("inverse dynamics (one leg, with foot wrench)", "quadvmc_id_us", "mr_id_us", "id_ratio"),
    ]
    for label, q, r, ra in rows:
        if q is None:
            out.append(label)
            continue
        out.append(f"{label:<{w}} {_fmt(res, q):>16} {_fmt(res, r):>17} {_ratio(res, ra):>10}")
    n = res["n"]
    pin_note = "pinocchio not installed" if pin_missing else f"model: {res['pinocchio_model']}"
    out += [
        "",
        f"{f'Batched, N = {n} [us per configuration]':<{w}} {'quadvmc batch':>16} "
        f"{'quadvmc per call':>17} {'pinocchio per call':>19} {'pin/batch':>10}",
    ]
    brows = [
        (
            "foot position: foot_position_batch",
            "batch_fk_us",
            "quadvmc_fk_us",
            "pinocchio_fk_us",
            "pinocchio_batch_fk_ratio",
        ),
        (
            "FK + Jacobian: foot_position_and_jacobian_batch",
            "batch_fk_jacobian_us",
            "quadvmc_jacobian_us",
            "pinocchio_fk_jacobian_us",
            "pinocchio_batch_fk_jacobian_ratio",
        ),
        ("IK: ik_batch", "batch_ik_us", "quadvmc_ik_us", None, None),
    ]
    for label, b, q, p, ra in brows:
        if p is None:
            pin_cell = "n/a (no IK)"
        elif pin_missing:
            pin_cell = "not installed"
        else:
            pin_cell = _fmt(res, p)
        ratio = _ratio(res, ra) if ra else "-"
        out.append(f"{label:<{w}} {_fmt(res, b):>16} {_fmt(res, q):>17} {pin_cell:>19} {ratio:>10}")
    out += [
        "  pinocchio: forwardKinematics + updateFramePlacement (position);",
        "    computeFrameJacobian(LOCAL_WORLD_ALIGNED) + oMf (position + Jacobian);",
        f"    {pin_note}",
    ]
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="last stdout line: JSON figures")
    parser.add_argument("--n", type=int, default=10000, help="batch size (default 10000)")
    parser.add_argument("--repeat", type=int, default=7, help="timed loops per figure")
    parser.add_argument(
        "--min-time", type=float, default=0.05, help="seconds per timed loop (default 0.05)"
    )
    parser.add_argument("--leg", default="RF", choices=LEG_NAMES, help="leg (default RF)")
    args = parser.parse_args(argv)
    if args.n < 1 or args.repeat < 1 or not (math.isfinite(args.min_time) and args.min_time > 0):
        parser.error("--n and --repeat must be >= 1 and --min-time > 0")
    res = run(args.n, args.repeat, args.min_time, args.leg)
    print(format_table(res))
    if args.json:
        print(json.dumps(res, sort_keys=True))
    sys.stdout.flush()
    return res


if __name__ == "__main__":
    main()
