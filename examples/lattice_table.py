#!/usr/bin/env python3
"""The lattice planner's robustness table of docs/results.md ("The lattice
planner on scenarios/lattice.toml"), regenerated from Python with the
`swarmform` package instead of the CLI. Run it cell by cell in a notebook,
or as a script:

    pip install ./crates/py pandas
    python3 examples/lattice_table.py [SEEDS]     # 100 seeds: about a minute on 2 cores

Every number but the wall time matches `python3 scripts/planners.py 100
--only lattice` (same scenario, same seeds, same bits).
"""
# %% The scenario and the rows of the table: a label and its overrides.
import sys
import time
from pathlib import Path

import swarmform

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
scenario = swarmform.Scenario.load(Path(__file__).resolve().parent.parent / "scenarios" / "lattice.toml")
ROWS = [
    ("as shipped", {}),
    ("radio loss 30 %", {"radio.loss": 0.3}),
    ("radio loss 50 %", {"radio.loss": 0.5}),
    ("local radio only, 0.6 m, relayed", {"radio.global": False, "radio.local_range": 0.6}),
    ("local radio only, 0.5 m, relayed", {"radio.global": False, "radio.local_range": 0.5}),
    ("duplicated 20 %, reordered 20 %", {"radio.duplicate": 0.2, "radio.reorder": 0.2}),
    ("complementary filter (the paper's)", {"sensors.estimator": "complementary"}),
]


# %% One sweep per row: every seed on every core; a DataFrame per row.
def p95(values):
    v = sorted(values)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


lines = [
    "| scenario, planner | runs | completed | runs with contact | contacts | makespan mean (s) "
    "| makespan p95 (s) | lower bound (s) | mean / lower bound | messages sent | sweep wall time (s) |",
    "|---|---|---|---|---|---|---|---|---|---|---|",
]
for label, overrides in ROWS:
    t0 = time.monotonic()
    runs = swarmform.sweep(scenario.set(overrides), seeds=range(1, SEEDS + 1))
    wall = time.monotonic() - t0
    done = runs[runs["completed"]]
    mean = done["makespan_s"].mean() if len(done) else float("nan")
    lb = runs["lower_bound_s"].iloc[0]
    lines.append(
        f"| lattice, {label} | {len(runs)} | {len(done)} | {(runs['collisions'] > 0).sum()} "
        f"| {runs['collisions'].sum()} | {mean:.1f} "
        f"| {(p95(done['makespan_s']) if len(done) else float('nan')):.1f} | {lb:.1f} | {mean / lb:.2f} "
        f"| {runs['messages.sent'].mean():.0f} | {wall:.1f} |")
    print(lines[-1], flush=True)

# %% The table, as docs/results.md has it.
print()
print("\n".join(lines))
