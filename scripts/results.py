#!/usr/bin/env python3
"""Regenerates the estimator table of docs/results.md.

Runs every rows scenario over SEEDS seeds with the complementary filter and
with the EKF, using the release binary, and prints a Markdown table.
Usage: cargo build --release && python3 scripts/results.py [SEEDS]
"""
import json, os, statistics, subprocess, sys, tempfile

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
BIN = os.path.join(os.path.dirname(__file__), "..", "target", "release", "swarmform")
SCENARIOS = ["paper", "paper-inplace", "paper-left", "paper-right", "paper-33", "paper-l", "paper-t", "paper-ring"]

def p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]

print("| scenario | estimator | runs | completed | runs with contact | contacts/run | makespan mean (s) | makespan p95 (s) | lower bound (s) | messages sent | final error mean (m) | final error max (m) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
with tempfile.TemporaryDirectory() as tmp:
    for sc in SCENARIOS:
        for est in ["complementary", "ekf"]:
            ms = []
            for seed in range(1, SEEDS + 1):
                out = os.path.join(tmp, "o")
                subprocess.run([BIN, "run", f"scenarios/{sc}.toml", "--out", out, "--seed", str(seed),
                                "--set", f"sensors.estimator={est}", "--set", "output.trajectory_dt=10000"],
                               check=True, stdout=subprocess.DEVNULL)
                ms.append(json.load(open(os.path.join(out, "metrics.json"))))
            done = [m for m in ms if m["completed"]]
            mk = [m["makespan_s"] for m in done] or [float("nan")]
            print(f"| {sc} | {est} | {len(ms)} | {len(done)} | {sum(m['collisions'] > 0 for m in ms)} "
                  f"| {statistics.mean(m['collisions'] for m in ms):.2f} | {statistics.mean(mk):.1f} | {p95(mk):.1f} "
                  f"| {ms[0]['lower_bound_s']:.1f} | {statistics.mean(m['messages']['sent'] for m in ms):.0f} "
                  f"| {statistics.mean(m['final_error_m']['mean'] for m in ms):.4f} | {max(m['final_error_m']['max'] for m in ms):.4f} |")
            sys.stdout.flush()
