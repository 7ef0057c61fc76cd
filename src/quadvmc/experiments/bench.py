"""The disturbance bench: suites of scenario episodes for every controller, one table.

A :class:`Suite` (built in, or a TOML file) lists entries; each entry is a
scenario kind (:mod:`quadvmc.experiments.scenarios`) with a grid of parameters,
seeded draws and fixed values, or an impulse envelope (a bisection over a push's
force per direction). :func:`run_bench` runs every episode for every controller on
an engine (:mod:`quadvmc.experiments.engines`) and writes:

* ``DIR/episodes/part-*.parquet``: the rows, one small Parquet file per finished
  batch, written atomically (temporary file, then rename) as episodes finish, so a
  killed run or worker loses no finished episode;
* ``DIR/episodes.parquet``: all rows, sorted by episode id, written at the end
  (the parts are then removed; ``--resume`` reads both);
* ``DIR/suite.toml``: the suite's exact configuration.

An episode's id is a hash of its entry, kind, parameters, seed, controller and the
suite's base configuration, so the same suite gives the same ids, and the same rows
(every column but ``wall_s``, the one measurement of the machine, is a function of
the episode). Columns: :data:`COLUMNS`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
import tomllib
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from quadvmc.config import ExperimentConfig, dumps_toml
from quadvmc.errors import ParameterError, RunInterrupted
from quadvmc.experiments.scenarios import make_scenario, run_scenario, scenario_type
from quadvmc.outputs.metrics import BAND_MIN_LATERAL_VELOCITY, recovery_time
from quadvmc.outputs.rundir import RunDir, SignalStop, open_run_dir

__all__ = [
    "BENCH_BASE",
    "COLUMNS",
    "PARTS_DIR",
    "STUDIES",
    "SUITES",
    "SUITE_NAME",
    "TABLE_NAME",
    "EnvelopeStudy",
    "Episode",
    "GridStudy",
    "Study",
    "Suite",
    "SuiteEntry",
    "builtin_suite",
    "check_suite",
    "envelope_results",
    "episode_id",
    "load_suite",
    "make_episode",
    "read_table",
    "run_bench",
    "run_episode",
    "run_episodes",
    "write_summary",
    "suite_episodes",
    "suite_from_dict",
]

COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("episode_id", "string", "hash of entry, kind, parameters, seed, controller, base"),
    ("entry", "string", "the suite entry's label"),
    ("kind", "string", "scenario kind"),
    ("params", "string", "the scenario's parameters, JSON"),
    ("seed", "int64", "the episode's seed (draw, push direction, noise)"),
    ("controller", "string", "registered controller"),
    ("round", "int64", "bisection round (envelope), else 0"),
    ("survived", "bool", "did not fall or diverge"),
    ("fall_time_s", "double", "time of the fall [s], null if survived"),
    ("fall_reason", "string", "why it ended as a fall, null if survived"),
    ("onset_s", "double", "when the disturbance began [s]"),
    ("peak_roll_deg", "double", "max |roll| from the onset [deg]"),
    ("peak_pitch_deg", "double", "max |pitch| from the onset [deg]"),
    ("peak_com_deviation_mm", "double", "max lateral CoM offset from its onset value [mm]"),
    ("recovery_time_s", "double", "lateral-velocity recovery after the onset [s] (null: none)"),
    ("distance_m", "double", "forward CoM displacement [m]"),
    ("torque_saturation", "double", "fraction of joint-ticks at the torque limit (steady trot)"),
    ("qp_fallbacks", "int64", "force-QP fallbacks (controller statistics), null if none"),
    ("sim_time_s", "double", "simulated time reached [s]"),
    ("wall_s", "double", "wall time of the episode [s] (the one non-deterministic column)"),
)
"""The table's columns: (name, Arrow type, meaning)."""

TABLE_NAME = "episodes.parquet"
PARTS_DIR = "episodes"
SUITE_NAME = "suite.toml"

BENCH_BASE: dict[str, Any] = {"gait": {"stand_time": 0.5}}
"""The built-in suites' base configuration: the paper's set-up standing 0.5 s (not 1 s)
before the 3 s ramp into the trot, to keep the episodes short."""


MAX_DRAWS = 10_000
"""Most seeded draws per grid point of an entry."""

MAX_GRID_POINTS = 10_000
"""Most parameter combinations in one entry's grid."""

MAX_ITERATIONS = 30
"""Most bisection steps of an envelope (2**-30 of the range: below any force resolution)."""

MAX_EPISODES = 100_000
"""Most episodes a suite may ask for in all (the table is kept in memory)."""


# ------------------------------------------------------------------ suites
@dataclass(frozen=True)
class SuiteEntry:
    """One line of a suite: a scenario kind and how its parameters are chosen.

    Attributes:
        kind: A scenario kind, or ``envelope``.
        label: Its name in the table (default: the kind).
        grid: Field -> values; every combination is a parameter set.
        draws: Seeded draws (:meth:`~quadvmc.experiments.scenarios.Scenario.draw`)
            per grid point; 0 takes the grid points as they are.
        fixed: Field -> value, for every episode.
        of: For ``envelope``: the scenario kind searched (``push``).
        search: For ``envelope``: ``field`` (bisected), ``low`` (taken as survived),
            ``high`` (tried first) and ``iterations`` (bisection steps after it).
    """

    kind: str
    label: str = ""
    grid: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    draws: int = 0
    fixed: Mapping[str, Any] = field(default_factory=dict)
    of: str = "push"
    search: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.kind)
        if self.kind not in STUDIES:
            scenario_type(self.kind)  # ParameterError naming the known kinds
        if isinstance(self.draws, bool) or not isinstance(self.draws, int) or self.draws < 0:
            raise ParameterError(f"{self.label}.draws", self.draws, "expected an integer >= 0")
        if self.draws > MAX_DRAWS:
            raise ParameterError(f"{self.label}.draws", self.draws, f"expected at most {MAX_DRAWS}")
        for name, values in self.grid.items():
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
                raise ParameterError(f"{self.label}.grid.{name}", values, "expected a list")
        points = math.prod(len(v) for v in self.grid.values())
        if points > MAX_GRID_POINTS:
            raise ParameterError(
                f"{self.label}.grid",
                f"{points} points",
                f"expected at most {MAX_GRID_POINTS} combinations",
            )
        if self.kind in STUDIES and "iterations" in self.search:
            it = self.search["iterations"]
            if isinstance(it, bool) or not isinstance(it, int) or not 0 <= it <= MAX_ITERATIONS:
                raise ParameterError(
                    f"{self.label}.search.iterations",
                    it,
                    f"expected an integer 0 ... {MAX_ITERATIONS}",
                )

    def size(self, controllers: int) -> int:
        """Most episodes this entry can ask for with ``controllers`` controllers."""
        points = math.prod(len(v) for v in self.grid.values())
        if self.kind in STUDIES:
            return points * controllers * (int(self.search.get("iterations", 0)) + 1)
        return points * max(self.draws, 1) * controllers


@dataclass(frozen=True)
class Suite:
    """A bench suite.

    Attributes:
        name: Its name.
        entries: What it runs.
        controllers: Registered controllers to compare; empty: all registered.
        seed: Seed of the draws.
        base: The base configuration, as ExperimentConfig data (TOML tables).
    """

    name: str
    entries: tuple[SuiteEntry, ...]
    controllers: tuple[str, ...] = ()
    seed: int = 0
    base: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.entries:
            raise ParameterError("suite.entry", [], "a suite needs at least one entry")
        labels = [e.label for e in self.entries]
        dup = {x for x in labels if labels.count(x) > 1}
        if dup:
            raise ParameterError("suite.entry.label", sorted(dup)[0], "labels must be unique")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("suite.seed", self.seed, "expected a non-negative integer")
        from quadvmc.controllers import controller_spec

        for name in self.controllers:
            try:
                controller_spec(name)
            except ParameterError as exc:
                raise ParameterError("suite.controllers", name, exc.reason) from None
        ExperimentConfig.from_dict(dict(self.base))  # bad fields named now, not in a worker
        n = sum(e.size(len(self.controller_list())) for e in self.entries)
        if n > MAX_EPISODES:
            raise ParameterError("suite", f"{n} episodes", f"expected at most {MAX_EPISODES}")

    def controller_list(self) -> tuple[str, ...]:
        """The controllers it compares (all registered if none named)."""
        from quadvmc.controllers import controller_names

        return self.controllers or controller_names()

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the TOML of ``suite.toml``)."""
        entries = []
        for e in self.entries:
            d: dict[str, Any] = {"kind": e.kind, "label": e.label}
            if e.draws:
                d["draws"] = e.draws
            for key in ("grid", "fixed", "search"):
                if getattr(e, key):
                    d[key] = {k: _plain(v) for k, v in getattr(e, key).items()}
            if e.kind in STUDIES:
                d["of"] = e.of
            entries.append(d)
        return {
            "name": self.name,
            "seed": self.seed,
            "controllers": list(self.controller_list()),
            "base": _plain(dict(self.base)),
            "entry": entries,
        }

    def to_toml(self) -> str:
        """The suite as TOML (arrays of tables for the entries)."""
        data = self.to_dict()
        entries = data.pop("entry")
        text = dumps_toml(data)
        for e in entries:
            text += "[[entry]]\n" + dumps_toml(e, "").replace("\n[", "\n[entry.")
            if not text.endswith("\n"):
                text += "\n"
        return text


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def suite_from_dict(data: Mapping[str, Any], where: str = "suite") -> Suite:
    """A suite from plain data (a TOML file's tables); bad fields name themselves."""
    known = {"name", "seed", "controllers", "base", "entry"}
    for key in data:
        if key not in known:
            raise ParameterError(
                f"{where}.{key}", data[key], f"unknown field (known: {sorted(known)})"
            )
    raw_entries = data.get("entry", [])
    if not isinstance(raw_entries, list):
        raise ParameterError(f"{where}.entry", raw_entries, "expected [[entry]] tables")
    entries = []
    names = {f.name for f in dataclasses.fields(SuiteEntry)}
    for i, e in enumerate(raw_entries):
        if not isinstance(e, Mapping) or "kind" not in e:
            raise ParameterError(f"{where}.entry[{i}]", e, "expected a table with a kind")
        for key in e:
            if key not in names:
                raise ParameterError(
                    f"{where}.entry[{i}].{key}", e[key], f"unknown field (known: {sorted(names)})"
                )
        entries.append(SuiteEntry(**e))
    controllers = data.get("controllers", ())
    if isinstance(controllers, str):
        controllers = [controllers]
    if "controllers" in data and not controllers:
        raise ParameterError(
            f"{where}.controllers",
            controllers,
            "names no controller; name at least one, or leave the field out for all",
        )
    return Suite(
        name=str(data.get("name", where)),
        entries=tuple(entries),
        controllers=tuple(controllers),
        seed=data.get("seed", 0),
        base=data.get("base", {}),
    )


def load_suite(path: str | Path) -> Suite:
    """Read a suite TOML file (see docs/bench.md)."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError("suite", str(path), "no built-in suite or file of this name") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("suite", str(path), f"not valid TOML: {exc}") from None
    return suite_from_dict(data, Path(path).stem)


def _push_grid(directions: int, phases: int) -> dict[str, list[float]]:
    return {
        "direction_deg": [360.0 * i / directions for i in range(directions)],
        "phase": [k / phases for k in range(phases)],
    }


def _quick() -> Suite:
    return Suite(
        "quick",
        (
            SuiteEntry("push", "push_trot", grid=_push_grid(8, 2), fixed={"force": 250.0}),
            SuiteEntry(
                "push",
                "push_stand",
                grid=_push_grid(4, 1),
                fixed={"force": 250.0, "standing": True},
            ),
            SuiteEntry(
                "envelope",
                "envelope",
                grid={"direction_deg": [0.0, 90.0, 180.0, 270.0]},
                fixed={"duration": 0.2},
                search={"field": "force", "low": 0.0, "high": 800.0, "iterations": 2},
            ),
            SuiteEntry("payload", draws=3),
            SuiteEntry("friction_patch", draws=2),
            SuiteEntry("slope", grid={"slope_deg": [-10.0, -5.0, 5.0, 10.0]}),
            SuiteEntry("step", grid={"height": [-0.04, 0.04]}),
            SuiteEntry("rough", draws=2),
            SuiteEntry("sensors", draws=2),
            SuiteEntry("weak_actuators"),
        ),
        base=BENCH_BASE,
    )


def _full() -> Suite:
    return Suite(
        "full",
        (
            SuiteEntry(
                "push",
                "push_trot",
                grid={**_push_grid(16, 8), "force": [150.0, 250.0, 350.0]},
            ),
            SuiteEntry(
                "push",
                "push_stand",
                grid={**_push_grid(16, 1), "force": [250.0, 400.0]},
                fixed={"standing": True},
            ),
            SuiteEntry(
                "envelope",
                "envelope",
                grid={"direction_deg": [22.5 * i for i in range(16)]},
                fixed={"duration": 0.2},
                search={"field": "force", "low": 0.0, "high": 1000.0, "iterations": 5},
            ),
            SuiteEntry("payload", draws=24),
            SuiteEntry("friction_patch", draws=12),
            SuiteEntry("slope", grid={"slope_deg": [-10.0, -5.0, 5.0, 10.0]}),
            SuiteEntry("step", grid={"height": [-0.05, -0.04, -0.03, 0.03, 0.04, 0.05]}),
            SuiteEntry("rough", draws=12),
            SuiteEntry("sensors", draws=12),
            SuiteEntry("weak_actuators", grid={"torque_scale": [0.6, 0.7, 0.8]}),
        ),
        base=BENCH_BASE,
    )


SUITES: dict[str, Callable[[], Suite]] = {"quick": _quick, "full": _full}
"""The built-in suites by name."""


def builtin_suite(name: str) -> Suite:
    """A built-in suite (:data:`SUITES`), or a TOML file of that path."""
    if name in SUITES:
        return SUITES[name]()
    if Path(name).suffix == ".toml" or Path(name).exists():
        return load_suite(name)
    raise ParameterError("suite", name, f"expected one of {tuple(SUITES)} or a TOML file")


# ------------------------------------------------------------------ episodes
@dataclass(frozen=True)
class Episode:
    """One simulation of the bench.

    Attributes:
        id: :func:`episode_id`.
        entry: The suite entry's label.
        kind: Scenario kind.
        params: The scenario's parameters, JSON (sorted keys).
        seed: The configuration's seed.
        controller: Registered controller.
        base: The base configuration, JSON.
        round: Bisection round (envelopes), else 0.
    """

    id: str
    entry: str
    kind: str
    params: str
    seed: int
    controller: str
    base: str
    round: int = 0


def _json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def episode_id(entry: str, kind: str, params: str, seed: int, controller: str, base: str) -> str:
    """A stable id [16 hex digits]: SHA-256 of the episode's defining data."""
    key = _json([entry, kind, json.loads(params), seed, controller, json.loads(base)])
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def make_episode(
    entry: str, kind: str, params: Mapping[str, Any], seed: int, controller: str, base: str,
    round_: int = 0,
) -> Episode:  # fmt: skip
    """An :class:`Episode`, its scenario checked (ParameterError names a bad field)."""
    scenario = make_scenario(kind, params)
    p = _json(scenario.params())
    return Episode(episode_id(entry, kind, p, seed, controller, base), entry, kind, p, seed,
                   controller, base, round_)  # fmt: skip


def _seed(suite_seed: int, label: str, point: int, draw: int) -> int:
    """An episode seed from the suite's seed, the entry and its indices (31 bits)."""
    ss = np.random.SeedSequence([suite_seed, zlib.crc32(label.encode()), point, draw])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)


def _grid_points(entry: SuiteEntry) -> list[dict[str, Any]]:
    names = list(entry.grid)
    return [
        dict(zip(names, values, strict=True))
        for values in itertools.product(*(entry.grid[n] for n in names))
    ]


class Study(Protocol):
    """How an entry's episodes are chosen: given the rows so far, the episodes wanted
    now (done ones included); the bench stops when every wanted episode is done."""

    def wanted(self, rows: Mapping[str, Mapping[str, Any]]) -> list[Episode]: ...


class GridStudy:
    """Grid points x seeded draws x controllers, all at once."""

    def __init__(self, suite: Suite, entry: SuiteEntry, base: str) -> None:
        eps = []
        for j, point in enumerate(_grid_points(entry)):
            for k in range(max(entry.draws, 1)):
                seed = _seed(suite.seed, entry.label, j, k)
                fixed = {**entry.fixed, **point}
                if entry.draws:
                    cls = scenario_type(entry.kind)
                    params = cls.draw(np.random.default_rng(seed), fixed).params()
                else:
                    params = fixed
                    make_scenario(entry.kind, params)  # bad values named now
                for ctrl in suite.controller_list():
                    eps.append(make_episode(entry.label, entry.kind, params, seed, ctrl, base))
        self.episodes = eps

    def wanted(self, rows: Mapping[str, Mapping[str, Any]]) -> list[Episode]:
        return self.episodes


class EnvelopeStudy:
    """Per grid point and controller, the largest survivable value of ``search.field``
    (a push's force) by bisection: ``high`` first (survived: the envelope is at least
    ``high``), then ``iterations`` halvings between the largest survived value (from
    ``low``) and the smallest fallen one. Survival need not be monotonic in force; the
    bisection reports one boundary, not every one."""

    def __init__(self, suite: Suite, entry: SuiteEntry, base: str) -> None:
        s = dict(entry.search)
        for key in ("field", "low", "high", "iterations"):
            if key not in s:
                raise ParameterError(f"{entry.label}.search.{key}", None, "missing")
        self.field = str(s["field"])
        self.low, self.high = float(s["low"]), float(s["high"])
        if not self.high > self.low:
            raise ParameterError(f"{entry.label}.search.high", s["high"], "expected > low")
        self.iterations = int(s["iterations"])
        self.entry, self.base, self.suite = entry, base, suite
        self.points = _grid_points(entry) or [{}]
        self.kind = entry.of
        for point in self.points:  # check the parameters now
            make_scenario(self.kind, {**entry.fixed, **point, self.field: self.high})

    def path(
        self, point: int, ctrl: str, rows: Mapping[str, Mapping[str, Any]]
    ) -> tuple[list[Episode], float, float | None]:
        """The bisection so far: (episodes, largest survived, smallest fallen or None)."""
        lo, hi = self.low, None
        value = self.high
        seed = _seed(self.suite.seed, self.entry.label, point, 0)
        eps: list[Episode] = []
        for r in range(self.iterations + 1):
            params = {**self.entry.fixed, **self.points[point], self.field: value}
            ep = make_episode(self.entry.label, self.kind, params, seed, ctrl, self.base, r)
            eps.append(ep)
            row = rows.get(ep.id)
            if row is None:
                break
            if row["survived"]:
                lo = value
                if hi is None:
                    break  # survived the largest tried: the envelope is at least that
            else:
                hi = value
            value = (lo + hi) / 2.0 if hi is not None else value
        return eps, lo, hi

    def wanted(self, rows: Mapping[str, Mapping[str, Any]]) -> list[Episode]:
        out = []
        for j in range(len(self.points)):
            for ctrl in self.suite.controller_list():
                out += self.path(j, ctrl, rows)[0]
        return out


STUDIES: dict[str, Callable[[Suite, SuiteEntry, str], Study]] = {"envelope": EnvelopeStudy}
"""Entry kinds that are searches, not single scenarios; every other kind is a grid."""


def studies(suite: Suite) -> list[Study]:
    """One study per entry of the suite."""
    base = _json(_plain(dict(suite.base)))
    return [STUDIES.get(e.kind, GridStudy)(suite, e, base) for e in suite.entries]


def suite_episodes(
    suite: Suite, rows: Mapping[str, Mapping[str, Any]] | None = None
) -> list[Episode]:
    """The episodes the suite wants given the rows so far (every one, for a grid)."""
    rows = rows or {}
    return [ep for st in studies(suite) for ep in st.wanted(rows)]


def check_suite(suite: Suite) -> list[Episode]:
    """The suite's first episodes, each one's configuration built once, so that a bad
    value (a duration, a slope, a height) is named before any directory is made.

    Raises:
        ParameterError: A value the scenario or the configuration refuses.
    """
    eps = suite_episodes(suite)
    seen: set[tuple[str, str, str]] = set()
    for ep in eps:
        key = (ep.kind, ep.params, ep.base)
        if key in seen:
            continue
        seen.add(key)
        make_scenario(ep.kind, json.loads(ep.params)).configure(_base_config(ep.base))
    return eps


# ------------------------------------------------------------------ one episode
_BASES: dict[str, ExperimentConfig] = {}


def _base_config(base: str) -> ExperimentConfig:
    cfg = _BASES.get(base)
    if cfg is None:
        cfg = _BASES[base] = ExperimentConfig.from_dict(json.loads(base))
    return cfg


def run_episode(ep: Episode) -> dict[str, Any]:
    """Simulate one episode (in memory) and return its table row."""
    t_wall = time.perf_counter()
    base = _base_config(ep.base)
    cfg = base.replace(seed=ep.seed, controller=base.controller.with_name(ep.controller))
    scenario = make_scenario(ep.kind, json.loads(ep.params))
    config = scenario.configure(cfg)
    result = run_scenario(scenario, cfg, figures=False)
    m, s = result.metrics, result.series
    onset = scenario.onset(config)
    t = s["t"]
    after = t >= onset
    peak = _peak(np.degrees(s["roll"][after])), _peak(np.degrees(s["pitch"][after]))
    dev = None
    if after.any():
        y0 = float(s["y"][after][0])
        dev = float(1000.0 * np.max(np.abs(s["y"][after] - y0)))
    rec = None
    if not m["fell"] and len(t) > 2:
        vy = np.gradient(s["y"], t)
        rec, _ = recovery_time(t, vy, onset, config.gait.cycle_time, BAND_MIN_LATERAL_VELOCITY)
    fallbacks = (m.get("controller_statistics") or {}).get("qp_fallbacks")
    return {
        "episode_id": ep.id,
        "entry": ep.entry,
        "kind": ep.kind,
        "params": ep.params,
        "seed": ep.seed,
        "controller": ep.controller,
        "round": ep.round,
        "survived": not m["fell"],
        "fall_time_s": m["fall_time_s"],
        "fall_reason": m["fall_reason"],
        "onset_s": onset,
        "peak_roll_deg": peak[0],
        "peak_pitch_deg": peak[1],
        "peak_com_deviation_mm": dev,
        "recovery_time_s": rec,
        "distance_m": m["distance_m"],
        "torque_saturation": m.get("torque_saturation_fraction"),
        "qp_fallbacks": int(fallbacks) if fallbacks is not None else None,
        "sim_time_s": float(t[-1]) if len(t) else 0.0,
        "wall_s": time.perf_counter() - t_wall,
    }


def _peak(x: np.ndarray) -> float | None:
    return float(np.max(np.abs(x))) if x.size else None


def run_episodes(batch: Sequence[Episode]) -> list[dict[str, Any]]:
    """Run a batch of episodes back to back (an engine's unit of work).

    In a worker whose episode is stopped by SIGTERM (the engine stopping it), the
    process exits at once (the rows of the batch are not wanted any more).
    """
    import multiprocessing

    rows = []
    for ep in batch:
        try:
            rows.append(run_episode(ep))
        except RunInterrupted as exc:
            if multiprocessing.parent_process() is not None:  # a pool worker
                os._exit(exc.exit_code)
            raise
    return rows


# ------------------------------------------------------------------ the table
def _schema() -> Any:
    import pyarrow as pa

    types = {"string": pa.string(), "int64": pa.int64(), "bool": pa.bool_(), "double": pa.float64()}
    return pa.schema([(name, types[t]) for name, t, _ in COLUMNS])


def _write_parquet(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Rows to a Parquet file, atomically (a temporary file, then rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    clean = [{k: _finite(r.get(k)) for k, _, _ in COLUMNS} for r in rows]
    table = pa.Table.from_pylist(clean, schema=_schema())
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def read_table(out_dir: str | Path) -> dict[str, dict[str, Any]]:
    """The rows of a bench directory (the compacted table and any parts), by episode id."""
    import pyarrow.parquet as pq

    root = Path(out_dir)
    files = [root / TABLE_NAME] if (root / TABLE_NAME).is_file() else []
    parts = root / PARTS_DIR
    if parts.is_dir():
        files += sorted(parts.glob("part-*.parquet"))
    rows: dict[str, dict[str, Any]] = {}
    for f in files:
        for r in pq.read_table(f).to_pylist():
            rows.setdefault(r["episode_id"], r)
    return rows


class _Store:
    """The table as it grows: one part file per batch of finished rows."""

    def __init__(self, rd: RunDir, keep: bool) -> None:
        self.rd = rd
        self.parts = rd.subdir(PARTS_DIR)
        if not keep:  # parts of an earlier bench replaced with --force
            for f in self.parts.glob("part-*.parquet"):
                f.unlink()
        self.n = 0
        self.stamp = f"{int(time.time() * 1000):x}-{os.getpid()}"

    def add(self, rows: Sequence[Mapping[str, Any]]) -> None:
        if rows:
            name = f"part-{self.stamp}-{self.n:05d}.parquet"
            self.n += 1
            _write_parquet(self.parts / name, rows)

    def compact(self, rows: Mapping[str, Mapping[str, Any]]) -> Path:
        """All rows, sorted by id, into ``episodes.parquet``; then the parts go."""
        path = self.rd.file(TABLE_NAME)
        _write_parquet(path, [rows[k] for k in sorted(rows)])
        for f in self.parts.glob("part-*.parquet"):
            f.unlink()
        return path


# ------------------------------------------------------------------ the bench
Progress = Callable[[int, int, int], None]
"""Called as episodes finish: (done, total so far, survived)."""


def run_bench(
    suite: Suite,
    out_dir: str | Path,
    *,
    engine: str = "local",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    batch_size: int | None = None,
    on_round: Callable[[int], None] | None = None,
    progress: Progress | None = None,
) -> dict[str, dict[str, Any]]:
    """Run a suite's episodes (only the missing ones with ``resume``) and write the table.

    Args:
        suite: The suite.
        out_dir: Bench directory (new, empty, an earlier bench with ``force`` or
            ``resume``).
        engine: A key of :data:`~quadvmc.experiments.engines.ENGINES`.
        workers: Processes (local) or concurrent tasks (ray); default all cores.
        address: Ray cluster address (``ray`` only; None starts a local instance).
        resume: Keep the rows already there and run the rest.
        force: Replace an earlier bench there (only the files it wrote).
        batch_size: Episodes per task (default 1 local, 4 ray).
        on_round: Called with the number of new episodes of each round.
        progress: Called as episodes finish.

    Returns:
        The rows by episode id (every episode of the suite).

    Raises:
        ParameterError: A bad suite, engine, workers or directory.
        RunInterrupted: SIGINT or SIGTERM; the finished episodes are in the table.
    """
    from quadvmc.experiments.engines import engine_type

    engine_cls = engine_type(engine)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):  # fmt: skip
        raise ParameterError("workers", workers, "expected a positive integer")
    if force and resume:
        raise ParameterError("resume", True, "--force and --resume exclude each other")
    t0 = time.perf_counter()
    first = check_suite(suite)  # every parameter checked before a directory is made
    if workers is not None:
        workers = min(workers, max(1, len(first)))  # later rounds are never larger
    eng = engine_cls(workers=workers, address=address, batch_size=batch_size)
    rd = open_run_dir(out_dir, force=force, resume=resume, kind="bench")
    with rd.job():
        with SignalStop() as stop:
            saved = rd.path / SUITE_NAME
            if resume and saved.exists() and saved.read_text() != suite.to_toml():
                raise ParameterError(
                    "out", str(out_dir),
                    "--resume: the directory holds another suite (use --force to start over)",
                )  # fmt: skip
            rd.write_text(SUITE_NAME, suite.to_toml())
            rd.set_status("running")
            rows = read_table(rd.path) if resume else {}
            store = _Store(rd, keep=resume)
            count = {"done": 0, "total": 0, "survived": 0}
            try:
                while True:
                    wanted = suite_episodes(suite, rows)
                    known = set(rows)
                    todo = list({ep.id: ep for ep in wanted if ep.id not in known}.values())
                    if not todo:
                        break
                    count["total"] += len(todo)
                    if on_round is not None:
                        on_round(len(todo))

                    eng.run(run_episodes, todo, _collect(store, rows, count, progress), stop)
                    if stop.signum is not None:
                        raise RunInterrupted(stop.signum, None, str(rd.path))
            finally:
                eng.close()
            wanted_ids = {ep.id for ep in suite_episodes(suite, rows)}
            final = {k: rows[k] for k in wanted_ids}
            store.compact(final)
            write_summary(rd.path, suite, final, wall_s=time.perf_counter() - t0, run_dir=rd)
            rd.set_status("complete")  # last: every output is there
            return final


def _collect(
    store: _Store,
    rows: dict[str, dict[str, Any]],
    count: dict[str, int],
    progress: Progress | None,
) -> Callable[[list[dict[str, Any]]], None]:
    """The engine's callback: a finished batch to the table (at once), then the counts."""

    def finished(batch_rows: list[dict[str, Any]]) -> None:
        store.add(batch_rows)
        for r in batch_rows:
            rows[r["episode_id"]] = r
        count["done"] += len(batch_rows)
        count["survived"] += sum(bool(r["survived"]) for r in batch_rows)
        if progress is not None:
            progress(count["done"], count["total"], count["survived"])

    return finished


def envelope_results(suite: Suite, rows: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per envelope entry, grid point and controller: the bisection's bounds.

    Returns rows with ``entry``, ``controller``, the grid point's fields, ``low``
    (largest survived value, ``search_low`` if none was), ``high`` (smallest fallen,
    None if none fell), ``field`` and, for a push's force, the impulses [N s].
    """
    base = _json(_plain(dict(suite.base)))
    out = []
    for e in suite.entries:
        if e.kind not in STUDIES:
            continue
        st = EnvelopeStudy(suite, e, base)
        for j, point in enumerate(st.points):
            for ctrl in suite.controller_list():
                _eps, lo, hi = st.path(j, ctrl, rows)
                duration = float(e.fixed.get("duration", 0.2))
                out.append(
                    {
                        "entry": e.label,
                        "controller": ctrl,
                        **point,
                        "field": st.field,
                        "low": lo,
                        "high": hi,
                        "search_low": st.low,
                        "impulse_low_Ns": lo * duration if st.field == "force" else None,
                        "impulse_high_Ns": (
                            hi * duration if st.field == "force" and hi is not None else None
                        ),
                    }
                )
    return out


def write_summary(
    out_dir: str | Path,
    suite: Suite,
    rows: Mapping[str, Mapping[str, Any]],
    wall_s: float | None = None,
    run_dir: RunDir | None = None,
) -> Path:
    """Write the bench directory's ``summary.md`` and figures
    (:func:`quadvmc.outputs.bench_report.write_summary`; :func:`run_bench` does, before
    its final status); returns its path."""
    from quadvmc.outputs.bench_report import write_summary as write

    return write(
        out_dir,
        suite,
        rows,
        envelope=envelope_results(suite, rows),
        study_kinds=tuple(STUDIES),
        wall_s=wall_s,
        run_dir=run_dir,
    )
