"""The Python package against the command-line tool: the same bytes for
the same scenario and seed, the same errors, and the GIL released while a
run steps.

Needs the CLI built (`cargo build --release`); SWARMFORM_BIN names it if it
is not target/release/swarmform.
"""
import csv
import io
import json
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import swarmform

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"
BIN = Path(os.environ.get("SWARMFORM_BIN", ROOT / "target" / "release" / "swarmform"))


def cli_run(args, out):
    assert BIN.exists(), f"{BIN}: build the CLI first (cargo build --release)"
    return subprocess.run([str(BIN), "run", *args, "--out", str(out), "--no-viz"],
                          capture_output=True, text=True)


def without_wall(metrics_text):
    m = json.loads(metrics_text)
    m.pop("wall_s")
    m["avoidance"]["wall_s"] = None
    return m


@pytest.mark.parametrize("scenario,seed,sets", [
    ("lattice.toml", 1, {}),
    ("lattice.toml", 7, {"radio.loss": 0.3, "sensors.estimator": "complementary"}),
    ("paper.toml", 2, {"sensors.estimator": "ekf"}),
    ("direct.toml", 3, {"avoidance.kind": "orca", "max_time": 15.0}),
])
def test_a_run_is_the_clis_byte_for_byte(tmp_path, scenario, seed, sets):
    r = swarmform.run(SCENARIOS / scenario, seed=seed, set=sets)
    args = [str(SCENARIOS / scenario), "--seed", str(seed)]
    for k, v in sets.items():
        args += ["--set", f"{k}={swarmform.toml_value(v)}"]
    p = cli_run(args, tmp_path)
    assert p.returncode == 0, p.stderr
    assert r.trajectories_csv == (tmp_path / "trajectories.csv").read_bytes()
    assert r.events_jsonl == (tmp_path / "events.jsonl").read_bytes()
    assert r.scene_json.encode() == (tmp_path / "scene.json").read_bytes()
    assert without_wall(r.metrics_json) == without_wall((tmp_path / "metrics.json").read_text())
    # save() writes what the CLI wrote.
    r.save(tmp_path / "py")
    for f in ["trajectories.csv", "events.jsonl", "scene.json"]:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / f).read_bytes()


def test_same_seed_same_bits_and_another_seed_differs():
    a = swarmform.run(SCENARIOS / "lattice.toml", seed=5, set={"sensors.estimator": "complementary"})
    b = swarmform.run(SCENARIOS / "lattice.toml", seed=5, set={"sensors.estimator": "complementary"})
    c = swarmform.run(SCENARIOS / "lattice.toml", seed=6, set={"sensors.estimator": "complementary"})
    assert a.trajectories_csv == b.trajectories_csv and a.events_jsonl == b.events_jsonl
    assert a.trajectories_csv != c.trajectories_csv


def test_columns_are_the_csv(tmp_path):
    r = swarmform.run(SCENARIOS / "lattice.toml")
    cols = r.columns()
    rows = list(csv.DictReader(io.StringIO(r.trajectories_csv.decode())))
    assert len(cols["t"]) == len(rows) > 1000
    assert cols["robot"].dtype == np.int64
    for k in ["t", "x", "y", "theta", "est_x", "est_y", "est_theta", "v", "w"]:
        np.testing.assert_array_equal(cols[k], np.array([float(x[k]) for x in rows]))
    assert list(cols["robot"]) == [int(x["robot"]) for x in rows]
    assert list(cols["phase"]) == [x["phase"] for x in rows]
    df = r.trajectories
    assert list(df.columns) == list(rows[0].keys())
    assert len(df) == len(rows)
    assert r.events[0] == json.loads(r.events_jsonl.splitlines()[0])


def test_bad_values_raise_the_clis_error_with_file_key_and_line(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (SCENARIOS / "lattice.toml").read_text()
    assert "\nloss = 0.0\n" in text
    text = text.replace("\nloss = 0.0\n", "\nloss = 1.5\n", 1)
    bad.write_text(text)
    with pytest.raises(swarmform.ScenarioError) as e:
        swarmform.run(bad)
    assert isinstance(e.value, ValueError)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if l.strip() == "loss = 1.5")
    assert (e.value.file, e.value.key, e.value.line) == (str(bad), "radio.loss", line)
    p = cli_run([str(bad)], tmp_path / "out")
    assert p.returncode == 2
    assert str(e.value) in p.stderr

    with pytest.raises(swarmform.ScenarioError) as e:
        swarmform.run(SCENARIOS / "lattice.toml", set={"sensors.estimator": "kalman"})
    assert e.value.key == "sensors.estimator"
    with pytest.raises(swarmform.ScenarioError) as e:
        swarmform.run(tmp_path / "missing.toml")
    assert "cannot read" in str(e.value)


def test_a_scenario_built_in_code_runs_as_its_toml_does(tmp_path):
    s = swarmform.Scenario(
        name="built", seed=4,
        start={"shape": "rectangle", "width": 6, "height": 6},
        target={"shape": "arrowhead"},
        planner={"kind": "lattice"},
        sensors={"estimator": "ekf"},
    )
    summary = s.validate()
    assert summary["robots"] == summary["targets"] == 36 and summary["planner"] == "lattice"
    path = tmp_path / "built.toml"
    path.write_text(s.toml)
    a = s.run()
    b = swarmform.run(path)
    assert a.trajectories_csv == b.trajectories_csv
    assert a.metrics["completed"] and a.metrics["collisions"] == 0
    # Changed copies leave the original alone.
    lossy = s.set({"radio.loss": 0.5}).with_seed(9)
    assert lossy.run().metrics["messages"]["dropped"] > 0
    assert s.run().metrics["messages"]["dropped"] == 0
    with pytest.raises(swarmform.ScenarioError):
        swarmform.Scenario(start={"shape": "rectangle", "width": 4, "height": 4},
                           target={"shape": "arrowhead"}).validate()


def test_a_sweep_is_its_runs():
    seeds = range(1, 5)
    rows = swarmform.sweep(SCENARIOS / "lattice.toml", seeds=seeds,
                           set={"radio.loss": [0.0, 0.4]}, threads=2)
    assert len(rows) == 8
    assert list(rows["radio.loss"]) == [0.0] * 4 + [0.4] * 4
    one = swarmform.sweep(SCENARIOS / "lattice.toml", seeds=seeds,
                          set={"radio.loss": [0.0, 0.4]}, threads=1)
    drop = ["wall_s", "avoidance.wall_s"]
    assert rows.drop(columns=drop).equals(one.drop(columns=drop))
    single = swarmform.run(SCENARIOS / "lattice.toml", seed=3, set={"radio.loss": 0.4})
    r = rows[(rows["seed"] == 3) & (rows["radio.loss"] == 0.4)].iloc[0]
    assert r["makespan_s"] == single.metrics["makespan_s"]
    assert r["messages.sent"] == single.metrics["messages"]["sent"]


def test_the_gil_is_released_while_a_run_steps():
    # The row protocol on paper.toml: about half a second of stepping.
    done = []
    t = threading.Thread(target=lambda: done.append(
        swarmform.run(SCENARIOS / "paper.toml", set={"sensors.estimator": "ekf"})))
    t0 = time.monotonic()
    t.start()
    spins = 0
    while t.is_alive():
        spins += 1
    wall = time.monotonic() - t0
    t.join()
    assert done and done[0].metrics["completed"]
    # Holding the GIL, the run would leave this thread a few switch
    # intervals (5 ms each) in all; released, it spins the whole run long.
    assert wall > 0.1, wall
    assert spins > 20_000 * wall, (spins, wall)


def test_toml_values():
    v = swarmform.toml_value
    assert v(True) == "true" and v(3) == "3" and v(0.25) == "0.25" and v("ekf") == '"ekf"'
    assert v(float("inf")) == "inf" and v([1, 2]) == "[1, 2]"
    assert v({"kind": "crash", "count": 2}) == '{ kind = "crash", count = 2 }'
    with pytest.raises(TypeError):
        v(object())
