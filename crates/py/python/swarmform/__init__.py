"""swarmform in Python: plan, simulate and measure shape reconfiguration of
differential-drive robot swarms, in process.

    import swarmform
    run = swarmform.run("scenarios/lattice.toml", seed=3, set={"sensors.estimator": "ekf"})
    run.metrics["makespan_s"], run.metrics["collisions"]
    run.trajectories          # a pandas DataFrame, or a dict of NumPy arrays
    run.events[:3]            # dicts, as in events.jsonl

A run gives the same bytes as `swarmform run` for the same scenario and
seed (`Run.trajectories_csv`, `Run.events_jsonl`, `Run.scene_json`,
`Run.metrics_json` but for its `wall_s`). The GIL is released while a run
steps, so threads run in parallel; `sweep` runs many on a thread pool.

A scenario that cannot be run raises `ScenarioError` (a `ValueError`) with
the file, key and line the command-line tool names.
"""

from __future__ import annotations

import json
import math
import os
from itertools import product
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native

ScenarioError = _native.ScenarioError

__all__ = ["Scenario", "Run", "ScenarioError", "run", "sweep", "toml_value"]


def toml_value(v: Any) -> str:
    """A Python value as a TOML value, for `set`: str, bool, int, float,
    lists and dicts of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"{v!r} ({type(v).__name__}) has no TOML form")


def _toml_key(k: str) -> str:
    if k and all(c.isalnum() or c in "_-" for c in k):
        return k
    return json.dumps(k)


def _overrides(set: Optional[Mapping[str, Any]]) -> List[str]:
    return [f"{k}={toml_value(v)}" for k, v in (set or {}).items()]


def _toml_document(tables: Mapping[str, Any]) -> str:
    """Nested dicts as a TOML document: scalars first, then a [table] for
    each dict, then [[array of tables]] for each list of dicts."""
    lines: List[str] = []

    def emit(prefix: str, d: Mapping[str, Any]) -> None:
        subs = []
        arrays = []
        for k, v in d.items():
            if isinstance(v, Mapping):
                subs.append((k, v))
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
                arrays.append((k, v))
            else:
                lines.append(f"{_toml_key(k)} = {toml_value(v)}")
        for k, v in subs:
            name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
            lines.append("")
            lines.append(f"[{name}]")
            emit(name, v)
        for k, items in arrays:
            name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
            for item in items:
                lines.append("")
                lines.append(f"[[{name}]]")
                emit(name, item)

    emit("", tables)
    return "\n".join(lines) + "\n"


class Scenario:
    """A scenario: a TOML file or text, with overrides on top.

    `Scenario.load(path)` reads a file; `Scenario.from_toml(text)` takes
    text; `Scenario(**tables)` builds one in code from the same tables and
    keys a scenario file has, e.g.

        Scenario(name="mine", start={"shape": "rectangle", "width": 6, "height": 6},
                 target={"shape": "arrowhead"}, planner={"kind": "lattice"})

    `.set(key=value, ...)` (dotted keys through a dict: `.set({"radio.loss": 0.3})`)
    and `.with_seed(n)` give changed copies. Nothing is checked until
    `.validate()` or a run.
    """

    def __init__(self, **tables: Any) -> None:
        self._source = _toml_document(tables)
        self._is_path = False
        self._name = "<Scenario>"
        self._overrides: Dict[str, Any] = {}
        self._seed: Optional[int] = None

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "Scenario":
        s = cls.__new__(cls)
        s._source = os.fspath(path)
        s._is_path = True
        s._name = os.fspath(path)
        s._overrides = {}
        s._seed = None
        return s

    @classmethod
    def from_toml(cls, text: str, name: str = "<string>") -> "Scenario":
        s = cls.__new__(cls)
        s._source = text
        s._is_path = False
        s._name = name
        s._overrides = {}
        s._seed = None
        return s

    def _copy(self) -> "Scenario":
        s = Scenario.__new__(Scenario)
        s._source, s._is_path, s._name = self._source, self._is_path, self._name
        s._overrides = dict(self._overrides)
        s._seed = self._seed
        return s

    def set(self, overrides: Optional[Mapping[str, Any]] = None, **keys: Any) -> "Scenario":
        """A copy with `key = value` overrides (dotted keys in the mapping)."""
        s = self._copy()
        s._overrides.update(overrides or {})
        s._overrides.update(keys)
        return s

    def with_seed(self, seed: int) -> "Scenario":
        s = self._copy()
        s._seed = int(seed)
        return s

    @property
    def toml(self) -> Optional[str]:
        """The scenario text, for one given as text or built in code."""
        return None if self._is_path else self._source

    def validate(self) -> Dict[str, Any]:
        """Checks the scenario as a run would; returns a summary, or raises
        `ScenarioError`."""
        name, robots, targets, planner, seed = _native.validate(
            self._source, self._is_path, _overrides(self._overrides), self._name)
        return {"name": name, "robots": robots, "targets": targets, "planner": planner,
                "seed": self._seed if self._seed is not None else seed}

    def run(self, seed: Optional[int] = None, set: Optional[Mapping[str, Any]] = None) -> "Run":
        s = self.set(set) if set else self
        seed = seed if seed is not None else s._seed
        m, scene, traj, events = _native.run(
            s._source, s._is_path, _overrides(s._overrides), seed, s._name)
        return Run(m, scene, traj, events)

    def __repr__(self) -> str:
        where = self._source if self._is_path else self._name
        return f"Scenario({where!r}, set={self._overrides!r}, seed={self._seed!r})"


def _scenario(source: Union[str, os.PathLike, Scenario]) -> Scenario:
    if isinstance(source, Scenario):
        return source
    if isinstance(source, os.PathLike):
        return Scenario.load(source)
    if isinstance(source, str):
        # TOML text has a newline or an `=`; a path has neither.
        if "\n" in source or "=" in source:
            return Scenario.from_toml(source)
        return Scenario.load(source)
    raise TypeError(f"a scenario is a path, TOML text or a Scenario, not {type(source).__name__}")


class Run:
    """One finished run."""

    def __init__(self, metrics_json: str, scene_json: str, trajectories_csv: bytes,
                 events_jsonl: bytes) -> None:
        self.metrics_json = metrics_json
        self.scene_json = scene_json
        self.trajectories_csv = trajectories_csv
        self.events_jsonl = events_jsonl
        self.metrics: Dict[str, Any] = json.loads(metrics_json)
        self.scene: Dict[str, Any] = json.loads(scene_json)
        self._events: Optional[List[Dict[str, Any]]] = None
        self._columns: Optional[Dict[str, np.ndarray]] = None

    @property
    def events(self) -> List[Dict[str, Any]]:
        """Every event of the run, as in `events.jsonl`."""
        if self._events is None:
            self._events = [json.loads(line) for line in self.events_jsonl.splitlines() if line]
        return self._events

    def columns(self) -> Dict[str, np.ndarray]:
        """The trajectory rows as NumPy arrays: `t`, `robot` (int), `x`, `y`,
        `theta`, `est_x`, `est_y`, `est_theta`, `v`, `w` and `phase` (str)."""
        if self._columns is None:
            numeric, codes, names = _native.columns(self.trajectories_csv)
            cols = {k: np.frombuffer(b, dtype="<f8") for k, b in numeric.items()}
            cols["robot"] = cols["robot"].astype(np.int64)
            cols["phase"] = np.array(names, dtype=object)[np.frombuffer(codes, dtype=np.uint8)] \
                if names else np.array([], dtype=object)
            self._columns = cols
        return self._columns

    @property
    def trajectories(self):
        """A pandas DataFrame when pandas is installed, else `columns()`."""
        cols = self.columns()
        try:
            import pandas as pd
        except ImportError:
            return cols
        df = pd.DataFrame({k: v for k, v in cols.items()})
        df["phase"] = df["phase"].astype("category")
        return df

    def save(self, out: Union[str, os.PathLike]) -> None:
        """Writes the files `swarmform run --no-viz` writes into `out`."""
        os.makedirs(out, exist_ok=True)
        for name, data in (("scene.json", self.scene_json.encode()),
                           ("trajectories.csv", self.trajectories_csv),
                           ("events.jsonl", self.events_jsonl),
                           ("metrics.json", self.metrics_json.encode())):
            with open(os.path.join(out, name), "wb") as f:
                f.write(data)

    def __repr__(self) -> str:
        m = self.metrics
        return (f"Run({m.get('name')!r}: {m.get('robots')} robots, outcome {m.get('outcome')!r}, "
                f"makespan {m.get('makespan_s')}, {m.get('collisions')} collisions)")


def _flat(d: Mapping[str, Any], prefix: str = "") -> Dict[str, Any]:
    """Nested metrics as one level of dotted keys."""
    out: Dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def run(scenario: Union[str, os.PathLike, Scenario], seed: Optional[int] = None,
        set: Optional[Mapping[str, Any]] = None) -> Run:
    """Plans and simulates a scenario (a path, TOML text or a `Scenario`)."""
    return _scenario(scenario).run(seed=seed, set=set)


def sweep(scenario: Union[str, os.PathLike, Scenario], seeds: Iterable[int],
          set: Optional[Mapping[str, Sequence[Any]]] = None, threads: int = 0):
    """Every seed under every combination of the values in `set` (each key
    maps to a list of values), on `threads` threads (0: one per core).
    Returns one row per run: the overrides, the seed and every metric; a
    pandas DataFrame when pandas is installed, else a list of dicts."""
    s = _scenario(scenario)
    keys = list((set or {}).keys())
    grid = list(product(*[list(set[k]) for k in keys])) if keys else [()]
    seeds = [int(x) for x in seeds]
    points = [dict(zip(keys, values)) for values in grid]
    jobs = [(_overrides({**s._overrides, **p}), seed) for p in points for seed in seeds]
    out = _native.sweep(s._source, s._is_path, jobs, threads, s._name)
    rows = []
    for (p, seed), m in zip([(p, seed) for p in points for seed in seeds], out):
        row: Dict[str, Any] = dict(p)
        row["seed"] = seed
        row.update(_flat(json.loads(m)))
        rows.append(row)
    try:
        import pandas as pd
    except ImportError:
        return rows
    return pd.DataFrame(rows)
