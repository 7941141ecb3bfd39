#!/usr/bin/env python3
"""Regenerates the estimator table of docs/results.md (issues 3 and 17).

Runs every rows scenario over SEEDS seeds with the paper's complementary
filter acting on every fix (`planner.settle=paper-literal`), with the same
filter and settling (the default), and with the EKF, through `swarmform
sweep` (in parallel, results independent of the thread count), and prints
a Markdown table.
Usage: cargo build --release && python3 scripts/results.py [SEEDS]
"""
import csv, os, statistics, subprocess, sys, tempfile

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.path.join(ROOT, "target", "release", "swarmform")
SCENARIOS = ["paper", "paper-inplace", "paper-left", "paper-right", "paper-33", "paper-l", "paper-t", "paper-ring"]
CONFIGS = [
    ("complementary, paper-literal", ["sensors.estimator=complementary", "planner.settle=paper-literal"]),
    ("complementary, settling", ["sensors.estimator=complementary", "planner.settle=auto"]),
    ("ekf", ["sensors.estimator=ekf"]),
]


def p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


def sweep(scenario, sets, out):
    cmd = [BIN, "sweep", os.path.join(ROOT, "scenarios", f"{scenario}.toml"), "--seeds", f"1..{SEEDS}",
           "--out", out, "--set", "output.trajectory_dt=10000"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "runs.csv")) as f:
        return list(csv.DictReader(f))


print("| scenario | robot acts on | runs | completed | runs with contact | contacts | makespan mean (s) | makespan p95 (s) | lower bound (s) | messages sent | final error mean (m) | final error max, completed runs (m) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
with tempfile.TemporaryDirectory() as tmp:
    for sc in SCENARIOS:
        for name, sets in CONFIGS:
            rows = sweep(sc, sets, os.path.join(tmp, f"{sc}-{len(name)}"))
            done = [r for r in rows if r["completed"] == "true"]
            mk = [float(r["makespan_s"]) for r in done] or [float("nan")]
            contacts = [int(r["collisions"]) for r in rows]
            emax = max((float(r["final_error_max_m"]) for r in done), default=float("nan"))
            print(f"| {sc} | {name} | {len(rows)} | {len(done)} | {sum(c > 0 for c in contacts)} | {sum(contacts)} "
                  f"| {statistics.mean(mk):.1f} | {p95(mk):.1f} | {float(rows[0]['lower_bound_s']):.1f} "
                  f"| {statistics.mean(int(r['sent']) for r in rows):.0f} "
                  f"| {statistics.mean(float(r['final_error_mean_m']) for r in rows):.4f} | {emax:.4f} |")
            sys.stdout.flush()
