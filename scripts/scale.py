#!/usr/bin/env python3
"""Regenerates the scale table of docs/results.md (issue 14).

1. `swarmform bench step` at 1,000 / 10,000 / 100,000 robots on 1 and 2
   threads: median step time, per robot-step, real-time factor at the
   benchmark's dt = 0.02 s, and the process's peak memory, in all and per
   robot.
2. Formation runs, EKF, with the lattice planner and the paper's row
   protocol at 36 robots (scenarios/paper.toml) and 144 / 400 / 1,024
   (scripts/swarm.py: a square into a chevron): makespan, wall time, wall
   time per robot-step, the size of the run's files (`--no-viz`, 10
   trajectory samples a second; past 256 robots the trajectories are
   compressed, trajectories.csv.zst) and peak memory. Every run goes to
   its end (the row protocol's 1,024-robot run takes about 5,000 s of
   simulated time; ROWS_MAX_TIME is its cap). A run whose stepping takes
   under SHORT_S seconds is made REPEATS times and its median wall times
   are reported.

Usage: cargo build --release && python3 scripts/scale.py [--quick | --bench]
(`--quick`: 1,000 and 10,000 robots and swarms up to 400, for a check;
`--bench`: the first table alone, about a minute.)
Peak memory is the child's ru_maxrss. Prints Markdown.
"""
import json, os, statistics, subprocess, sys, tempfile, time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.environ.get("SWARMFORM_BIN", os.path.join(ROOT, "target", "release", "swarmform"))
QUICK = "--quick" in sys.argv
BENCH_ONLY = "--bench" in sys.argv
ROWS_MAX_TIME = 8000.0
# Runs whose stepping takes less than SHORT_S seconds are repeated.
SHORT_S = 10.0
REPEATS = 5


def measured(cmd, **kw):
    """Runs cmd; returns (stdout, wall s, peak RSS in MiB)."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, **kw)
    out = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.monotonic() - t0
    if os.waitstatus_to_exitcode(status) not in (0,):
        raise SystemExit(f"{cmd}: exit {os.waitstatus_to_exitcode(status)}")
    return out, wall, usage.ru_maxrss / 1024.0


def bench():
    print("| robots | threads | step (ms) | per robot-step (us) | real time at dt 0.02 s | peak memory (MiB) | per robot (KiB) |")
    print("|---|---|---|---|---|---|---|")
    for n, steps in ([(1000, 200), (10000, 100)] + ([] if QUICK else [(100000, 30)])):
        for threads in (1, 2):
            out, _, rss = measured([BIN, "bench", "step", "--robots", str(n), "--steps", str(steps),
                                    "--threads", str(threads), "--json"])
            b = json.loads(out)
            print(f"| {b['robots']:,} | {threads} | {b['median_step_ms']:.2f} | {b['per_robot_us']:.3f} "
                  f"| {20.0 / b['median_step_ms']:.2f}x | {rss:.0f} | {rss * 1024 / b['robots']:.2f} |", flush=True)


def size_of(d):
    return sum(os.path.getsize(os.path.join(d, f)) for f in os.listdir(d) if os.path.isfile(os.path.join(d, f)))


def formation(tmp):
    print("| planner | robots | outcome | contacts | makespan (s) | simulated (s) | simulation wall time (s) | process wall time (s) | wall per robot-step (us) | outputs (MB) | peak memory (MiB) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    sizes = [36, 144, 400] + ([] if QUICK else [1024])
    for planner in ("lattice", "rows"):
        for n in sizes:
            out = os.path.join(tmp, f"{planner}-{n}")
            sets = ["--set", "sensors.estimator=ekf", "--set", "output.hz=10"]
            if n == 36:
                path = os.path.join(ROOT, "scenarios", "paper.toml")
                sets += ["--set", f"planner.kind={planner}"]
            else:
                path = os.path.join(tmp, f"swarm-{planner}-{n}.toml")
                args = [sys.executable, os.path.join(ROOT, "scripts", "swarm.py"), str(n), "--planner", planner]
                if planner == "rows":
                    args += ["--max-time", str(ROWS_MAX_TIME)]
                with open(path, "w") as f:
                    subprocess.run(args, check=True, stdout=f)
            # A run of a few seconds is at the mercy of this shared
            # machine's neighbours (paper.toml's 0.4 s ranged over 2.4x in
            # one hour): those are run REPEATS times and the median taken.
            walls, sims, rss = [], [], 0.0
            while True:
                _, wall, peak = measured([BIN, "run", path, "--out", out, "--no-viz"] + sets)
                with open(os.path.join(out, "metrics.json")) as f:
                    m = json.load(f)
                walls.append(wall)
                sims.append(m["wall_s"])
                rss = max(rss, peak)
                if m["wall_s"] >= SHORT_S or len(walls) == REPEATS:
                    break
            wall = statistics.median(walls)
            m["wall_s"] = statistics.median(sims)
            steps = m["sim_steps"]
            mk = f"{m['makespan_s']:.1f}" if m["makespan_s"] is not None else "not done"
            print(f"| {planner} | {m['robots']:,} | {m['outcome']} | {m['collisions']} | {mk} | {m['end_time_s']:.1f} | {m['wall_s']:.1f} | {wall:.1f} "
                  f"| {m['wall_s'] / max(1, steps * m['robots']) * 1e6:.2f} | {size_of(out) / 1e6:.1f} | {rss:.0f} |",
                  flush=True)


print("`bench step` (planner direct, dt = 0.02 s):\n")
bench()
if BENCH_ONLY:
    sys.exit(0)
print("\nFormation runs, EKF (`run --no-viz`, `output.hz = 10`):\n")
with tempfile.TemporaryDirectory() as tmp:
    formation(tmp)
