#!/usr/bin/env python3
"""Regenerates the robustness table of docs/results.md.

scenarios/paper.toml with the EKF over SEEDS seeds for every fault of the
table (radio loss, random crashes, a GPS outage, local-only radio), through
`swarmform sweep` (parallel, in memory). Prints the Markdown table and, under
it, every distinct infeasible reason with its count.

Usage: cargo build --release && python3 scripts/robustness.py [SEEDS] [ONLY]
(ONLY: run just the conditions whose name contains it.)
"""
import collections, csv, os, re, statistics, subprocess, sys, tempfile

SEEDS = int(sys.argv[1]) if len(sys.argv) > 1 else 100
ONLY = sys.argv[2] if len(sys.argv) > 2 else ""
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.path.join(ROOT, "target", "release", "swarmform")

def crash(n):
    return f'faults=[{{kind="crash",count={n},between=[0.0,180.0]}}]'

CONDITIONS = [
    ("no faults", []),
    ("no faults, paper's complementary filter, settling", ["sensors.estimator=complementary"]),
    ("no faults, paper's complementary filter, paper-literal",
     ["sensors.estimator=complementary", "planner.settle=paper-literal"]),
    ("radio loss 10 %", ["radio.loss=0.1"]),
    ("radio loss 30 %", ["radio.loss=0.3"]),
    ("radio loss 50 %", ["radio.loss=0.5"]),
    ("1 robot crashes", [crash(1)]),
    ("3 robots crash", [crash(3)]),
    ("6 robots crash", [crash(6)]),
    ("10 s GPS outage, all robots", ['faults=[{kind="gps_outage",robots="all",at=30.0,duration=10.0}]']),
    ("local-only radio, 0.3 m", ["radio.global=false", "radio.local_range=0.3"]),
    ("local-only radio, 0.5 m", ["radio.global=false", "radio.local_range=0.5"]),
    ("local-only radio, 1.0 m", ["radio.global=false", "radio.local_range=1.0"]),
    ("local-only radio, 1.5 m", ["radio.global=false", "radio.local_range=1.5"]),
]

def count(reason, what):
    """How many robots the reason lists after `what` ("crashed [1, 2]", or
    "[..., 24 in all]")."""
    m = re.search(what + r" \[([^\]]*)\]", reason)
    if not m:
        return 0
    body = m.group(1)
    total = re.search(r"(\d+) in all", body)
    return int(total.group(1)) if total else len([x for x in body.split(",") if x.strip()])

def summary(reason):
    unfilled = re.search(r"(\d+) targets unfilled", reason)
    split = re.search(r"split into (\d+) parts", reason)
    return (count(reason, "crashed"), count(reason, "blocked"), count(reason, "evicted"),
            int(unfilled.group(1)) if unfilled else 0, int(split.group(1)) if split else 1)

def p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]

def fmt(x, spec=".1f"):
    return "–" if x is None else format(x, spec)

def main():
    print("| condition | runs | completed | infeasible | timeout | makespan mean (s) | makespan p95 (s) | end time p95 (s) | runs with contact | contacts | messages sent (mean) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    reasons = collections.OrderedDict()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, sets) in enumerate(CONDITIONS):
            if ONLY not in name:
                continue
            out = os.path.join(tmp, str(i))
            cmd = [BIN, "sweep", os.path.join(ROOT, "scenarios", "paper.toml"), "--seeds", f"1..{SEEDS}",
                   "--out", out, "--set", "sensors.estimator=ekf", "--set", "output.trajectory_dt=10000"]
            for s in sets:
                cmd += ["--set", s]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            rows = list(csv.DictReader(open(os.path.join(out, "runs.csv"))))
            outcomes = collections.Counter(r["outcome"] for r in rows)
            mk = [float(r["makespan_s"]) for r in rows if r["makespan_s"]]
            end = [float(r["end_time_s"]) for r in rows]
            contacts = [int(r["collisions"]) for r in rows]
            sent = statistics.mean(int(r["sent"]) for r in rows)
            print(f"| {name} | {len(rows)} | {outcomes['Completed']} | {outcomes['Infeasible']} | {outcomes['Timeout']} "
                  f"| {fmt(statistics.mean(mk) if mk else None)} | {fmt(p95(mk) if mk else None)} | {p95(end):.1f} "
                  f"| {sum(c > 0 for c in contacts)} | {sum(contacts)} | {sent:.0f} |")
            sys.stdout.flush()
            bad = [r for r in rows if r["outcome"] != "Completed"]
            if bad:
                reasons[name] = ([summary(r["reason"]) for r in bad], bad[0]["reason"], bad[0]["outcome"])
    print()
    print("Runs that did not complete, from their `reason`: robots crashed, given up (blocked or stranded),")
    print("evicted, targets left unfilled (mean and range), and how often the local radio graph was split at the end.")
    print()
    print("| condition | not completed | crashed (mean) | blocked (mean) | evicted (mean) | unfilled mean [min, max] | radio split | example reason |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (sums, example, outcome) in reasons.items():
        col = list(zip(*sums))
        mean = lambda v: statistics.mean(v)
        print(f"| {name} | {len(sums)} | {mean(col[0]):.1f} | {mean(col[1]):.1f} | {mean(col[2]):.1f} "
              f"| {mean(col[3]):.1f} [{min(col[3])}, {max(col[3])}] | {sum(k > 1 for k in col[4])} | {outcome}: {example} |")

if __name__ == "__main__":
    main()
