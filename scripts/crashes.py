#!/usr/bin/env python3
"""Regenerates the random-crash tables of the shipped scenarios with the
lattice planner in docs/results.md (issue 18, "Re-planning around
crashes on the lattice").

For every shipped scenario but lattice.toml (its own table above them)
and the two that are no formation of the paper's (direct.toml and
paper-faults.toml, which crash robots of their own), `swarmform sweep`
with the lattice planner and the EKF over the held-out seeds, one table
per count of robots drawn at random to crash, each at a time drawn in
[0, 20] s. Prints the Markdown tables and, under each, the seeds of the
runs that leave more targets unfilled than robots crashed or have a
contact.

Usage: cargo build --release && python3 scripts/crashes.py [SEEDS] [COUNTS]
(SEEDS: how many, from 101; default 100, about 2 minutes per count on
2 cores. COUNTS: comma-separated, default 1,3.)
"""
import csv, os, re, subprocess, sys, tempfile

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
COUNTS = [int(c) for c in sys.argv[2].split(",")] if len(sys.argv) > 2 else [1, 3]
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.environ.get("SWARMFORM_BIN", os.path.join(ROOT, "target", "release", "swarmform"))
SCENARIOS = ["paper-33", "paper-l", "paper-ring", "paper-right", "paper-t", "paper-left",
             "paper-inplace"]


def listed(reason, what):
    """How many robots the reason lists after `what` ("crashed [1, 2]")."""
    m = re.search(what + r" \[([^\]]*)\]", reason)
    return len([x for x in m.group(1).split(",") if x.strip()]) if m else 0


def unfilled(reason):
    m = re.search(r"(\d+) targets unfilled", reason)
    return int(m.group(1)) if m else 0


def sweep(name, count, out):
    faults = f'faults=[{{kind="crash",count={count},between=[0.0,20.0]}}]'
    cmd = [BIN, "sweep", os.path.join(ROOT, "scenarios", f"{name}.toml"),
           "--seeds", f"101..{100 + SEEDS}", "--set", "planner.kind=lattice",
           "--set", "sensors.estimator=ekf", "--set", faults,
           "--set", "output.trajectory_dt=10000", "--out", out]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "runs.csv")) as f:
        return list(csv.DictReader(f))


for count in COUNTS:
    print(f"\n{count} robot(s) drawn at random crashing, seeds 101 to {100 + SEEDS}:\n")
    print("| scenario | contacts | targets unfilled, mean (max) | runs with more unfilled "
          "than crashed | run ends at, mean (s) | robots crashed, mean |")
    print("|---|---|---|---|---|---|")
    notes = []
    for name in SCENARIOS:
        with tempfile.TemporaryDirectory() as tmp:
            runs = sweep(name, count, tmp)
        left = [unfilled(r["reason"]) for r in runs]
        crashed = [listed(r["reason"], "crashed") for r in runs]
        contacts = [int(r["collisions"]) for r in runs]
        over = [r["seed"] for r, u, k in zip(runs, left, crashed) if u > k]
        touched = [r["seed"] for r, c in zip(runs, contacts) if c > 0]
        n = len(runs)
        end = sum(float(r["end_time_s"]) for r in runs) / n
        print(f"| {name} | {sum(contacts)} | {sum(left) / n:.2f} ({max(left)}) "
              f"| {len(over)} of {n} | {end:.1f} | {sum(crashed) / n:.2f} |", flush=True)
        if over or touched:
            notes.append(f"{name}: more unfilled than crashed {over}, contacts {touched}")
    print()
    for line in notes:
        print(line)
