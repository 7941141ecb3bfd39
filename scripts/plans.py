#!/usr/bin/env python3
"""Regenerates the "Plans alone" table of docs/results.md (issue 18).

`swarmform plan --json` on the square-to-chevron swarms of scripts/swarm.py
and on scenarios/lattice.toml, with the flow's paths (the default) and
with target swapping (`planner.paths=swap`, TSWAP), in moves; the
reference is the makespan-optimal plan with following allowed (max-flow),
the bound the bottleneck of lattice distances. Planning and reference
times are wall times; planning finds the scenario's straight-line bound
(`lower_bound_s`) on a second thread beside the plan.

Usage: cargo build --release && python3 scripts/plans.py [N ...]
(default 144 400 1024 4096: about a minute, most of it 4,096 robots'
flow; 10000 adds an instance the flow plans in about 45 s and 0.9 GB).
"""
import json, os, subprocess, sys, tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.environ.get("SWARMFORM_BIN", os.path.join(ROOT, "target", "release", "swarmform"))
SIZES = [int(a) for a in sys.argv[1:]] or [144, 400, 1024, 4096]


def plan(path, extra, timeout):
    cmd = [BIN, "plan", path, "--json"] + extra
    try:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    except subprocess.CalledProcessError as e:
        last = e.stderr.strip().splitlines()[-1]
        return {"error": last.split("cannot plan this scenario: ")[-1]}
    return json.loads(out.stdout)


def cells(d, label):
    if d is None:
        return f"| {label} | | | | | not done in 20 minutes | |"
    if "error" in d:
        return f"| {label} | | | | | {d['error']} | |"
    l = d["lattice"]
    ref = l.get("optimal_moves")
    ref_s = f"{l['reference_compute_s']:.3g} s" if ref is not None else "-"
    return (f"| {label} | {l['makespan_moves']} | {ref if ref is not None else '-'} "
            f"| {l['lattice_lower_bound_moves']} | {l['ratio_to_lower_bound']:.2f} "
            f"| {d['compute_s']:.3g} s | {ref_s} |")


print("| instance, paths | plan | reference | bound | plan / bound | planning | reference |")
print("|---|---|---|---|---|---|---|")
with tempfile.TemporaryDirectory() as tmp:
    instances = [("paper (36)", os.path.join(ROOT, "scenarios", "lattice.toml"))]
    for n in SIZES:
        path = os.path.join(tmp, f"swarm-{n}.toml")
        with open(path, "w") as f:
            subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "swarm.py"), str(n)],
                           check=True, stdout=f)
        instances.append((f"{n:,}", path))
    for label, path in instances:
        print(cells(plan(path, [], 1200), f"{label}, flow"), flush=True)
        print(cells(plan(path, ["--set", "planner.paths=swap"], 1200), f"{label}, TSWAP"), flush=True)
