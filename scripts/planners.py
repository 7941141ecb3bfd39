#!/usr/bin/env python3
"""Regenerates the planner comparison of docs/results.md (issue 18).

Every scenario in scenarios/ over SEEDS seeds with each planner: `direct`
(no coordination), `direct` with ORCA, the paper's `rows`, the `lattice`
planner and the lattice planner with TSWAP's paths, all with the EKF, through `swarmform sweep`; the
lattice planner under the faults of the robustness table and with the
paper's complementary filter; and square-to-chevron swarms of 144, 400 and
1,024 robots written by scripts/swarm.py (fewer seeds: a 1,024-robot run
takes half a minute, and the row protocol's 144-robot run most of one).
Prints Markdown tables. Wall times are the sweep's, on all cores.

Usage: cargo build --release && python3 scripts/planners.py [SEEDS] [--only PLANNER]

`--only lattice` (or another planner's label) runs that planner's rows
alone, for regenerating them after a change that touches no other planner;
`--swarms` runs the swarm table alone. The row protocol's swarm runs go to
their end (ROWS_MAX_TIME): at 1,024 robots that is about 5,000 s of
simulated time and ten minutes of wall time.
"""
import csv, os, statistics, subprocess, sys, tempfile, time

ARGS = sys.argv[1:]
ONLY = None
if "--only" in ARGS:
    i = ARGS.index("--only")
    ONLY = ARGS[i + 1]
    del ARGS[i:i + 2]
SWARMS = "--swarms" in ARGS
if SWARMS:
    ARGS.remove("--swarms")
SEEDS = int(ARGS[0]) if ARGS else 100
ROWS_MAX_TIME = 8000.0
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.environ.get("SWARMFORM_BIN", os.path.join(ROOT, "target", "release", "swarmform"))
SCENARIOS = ["paper", "paper-33", "paper-l", "paper-t", "paper-ring", "paper-inplace",
             "paper-left", "paper-right", "paper-faults", "direct"]
PLANNERS = [
    ("direct", ["planner.kind=direct"]),
    ("direct + ORCA", ["planner.kind=direct", "avoidance.kind=orca"]),
    ("rows", ["planner.kind=rows"]),
    ("lattice", ["planner.kind=lattice"]),
    ("lattice + TSWAP", ["planner.kind=lattice", "planner.paths=swap"]),
]
LATTICE_FAULTS = [
    ("radio loss 30 %", ["radio.loss=0.3"]),
    ("radio loss 50 %", ["radio.loss=0.5"]),
    ("local radio only, 0.6 m, relayed", ["radio.global=false", "radio.local_range=0.6"]),
    ("local radio only, 0.5 m, relayed", ["radio.global=false", "radio.local_range=0.5"]),
    ("local radio only, 0.4 m, relayed", ["radio.global=false", "radio.local_range=0.4"]),
    ("local radio only, 0.3 m, relayed", ["radio.global=false", "radio.local_range=0.3"]),
    ("duplicated 20 %, reordered 20 %", ["radio.duplicate=0.2", "radio.reorder=0.2"]),
    ("complementary filter (the paper's)", ["sensors.estimator=complementary"]),
]


def p95(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


def sweep(path, sets, out, seeds):
    cmd = [BIN, "sweep", path, "--seeds", f"1..{seeds}", "--out", out, "--set", "output.trajectory_dt=10000"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    with open(os.path.join(out, "runs.csv")) as f:
        return list(csv.DictReader(f)), wall


def row(label, rows, wall):
    done = [r for r in rows if r["completed"] == "true"]
    mk = [float(r["makespan_s"]) for r in done]
    lb = float(rows[0]["lower_bound_s"])
    contacts = [int(r["collisions"]) for r in rows]
    mean = statistics.mean(mk) if mk else float("nan")
    return (f"| {label} | {len(rows)} | {len(done)} | {sum(c > 0 for c in contacts)} | {sum(contacts)} "
            f"| {mean:.1f} | {(p95(mk) if mk else float('nan')):.1f} | {lb:.1f} | {mean / lb:.2f} "
            f"| {statistics.mean(int(r['sent']) for r in rows):.0f} | {wall:.1f} |")


HEAD = ("| scenario, planner | runs | completed | runs with contact | contacts | makespan mean (s) "
        "| makespan p95 (s) | lower bound (s) | mean / lower bound | messages sent | sweep wall time (s) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|")

def main():
    with tempfile.TemporaryDirectory() as tmp:
        # With --swarms only the last table is made, and so printed.
        if not SWARMS:
            print(f"Every scenario, {SEEDS} seeds, EKF:\n")
            print(HEAD)
        for sc in ([] if SWARMS else SCENARIOS):
            path = os.path.join(ROOT, "scenarios", f"{sc}.toml")
            for name, sets in PLANNERS:
                if ONLY and name != ONLY:
                    continue
                rows, wall = sweep(path, sets + ["sensors.estimator=ekf"], os.path.join(tmp, f"{sc}-{name}"), SEEDS)
                print(row(f"{sc}, {name}", rows, wall))
                sys.stdout.flush()

        faults = ONLY in (None, "lattice") and not SWARMS
        if faults:
            print(f"\nThe lattice planner on scenarios/lattice.toml (EKF unless named), {SEEDS} seeds:\n")
            print(HEAD)
        path = os.path.join(ROOT, "scenarios", "lattice.toml")
        for name, sets in ([("as shipped", [])] + LATTICE_FAULTS) if faults else []:
            rows, wall = sweep(path, sets, os.path.join(tmp, f"lf-{name}"), SEEDS)
            print(row(f"lattice, {name}", rows, wall))
            sys.stdout.flush()

        print("\nSquare-to-chevron swarms (scripts/swarm.py N), EKF:\n")
        print(HEAD)
        swap = ("lattice + TSWAP", "lattice", ["planner.paths=swap"])
        for n, seeds, planners in [(144, 5, ["lattice", swap, "rows", "direct"]),
                                   (400, 3, ["lattice", swap, "rows", "direct"]),
                                   (1024, 1, ["lattice", swap, "rows", "direct"])]:
            for planner in planners:
                label, kind, sets = planner if isinstance(planner, tuple) else (planner, planner, [])
                if ONLY and label != ONLY:
                    continue
                path = os.path.join(tmp, f"swarm-{n}-{kind}.toml")
                with open(path, "w") as f:
                    longer = ["--max-time", str(ROWS_MAX_TIME)] if kind == "rows" else []
                    subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "swarm.py"), str(n),
                                    "--planner", kind] + longer, check=True, stdout=f)
                rows, wall = sweep(path, sets, os.path.join(tmp, f"sw-{n}-{label}"), 1 if kind == "rows" else seeds)
                print(row(f"{n} robots, {label}", rows, wall))
                sys.stdout.flush()


if __name__ == "__main__":
    main()
