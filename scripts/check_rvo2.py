#!/usr/bin/env python3
"""Checks our holonomic ORCA (RVO2 mode) against RVO2 itself, through the
`pyrvo` bindings of the RVO2 C++ library, from identical states:

1. RANDOM random crowd configurations (positions, velocities, preferred
   velocities), one step each;
2. whole runs of RVO2's circle example (N agents): at every step, RVO2's
   own state is handed to ours, and the new velocities are compared.

Inputs are rounded to float32 first so both see the same numbers (RVO2
computes in 32-bit floats). Required: every agent velocity of every circle
step whose state has no overlapping pair agrees to TOL m/s, and at most
0.1 % of the random states differ by more than TOL where the 2D program was
feasible; everything else (overlapping states, infeasible programs, where
float32 round-off decides branches) is reported, not required. Also times RVO2's
circle step (`--time`). Usage:
  python3 scripts/check_rvo2.py BIN [--random 3000] [--circle 100] [--steps 400] [--time 1000,10000]
"""
import argparse, json, math, random, statistics, struct, subprocess, sys, time

import pyrvo

DT, ND, MAXN, TAU, R, VMAX = 0.1, 1.5, 10, 5.0, 0.105, 0.22
TOL = 1e-6

def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]

def make_sim(agents):
    sim = pyrvo.RVOSimulator(DT, ND, MAXN, TAU, TAU, R, VMAX)
    for a in agents:
        i = sim.add_agent((a[0], a[1]))
        sim.set_agent_velocity(i, (a[2], a[3]))
        sim.set_agent_pref_velocity(i, (a[4], a[5]))
    return sim

def state_line(agents):
    return json.dumps({"dt": DT, "neighbor_dist": ND, "max_neighbors": MAXN, "time_horizon": TAU,
                       "radius": R, "max_speed": VMAX, "agents": agents})

def ours(binary, lines):
    p = subprocess.run([binary, "orca-velocities"], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    return [json.loads(l) for l in p.stdout.splitlines()]

def compare(ours_v, rvo_v, relaxed):
    """Worst difference over agents whose 2D program was feasible
    (relaxed=False) or infeasible (relaxed=True)."""
    worst = 0.0
    for a, b in zip(ours_v, rvo_v):
        if bool(a[2]) == relaxed:
            worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]))
    return worst

def count_relaxed(got):
    return sum(int(a[2]) for g in got for a in g), sum(len(g) for g in got)

def report(name, got, expected):
    if not got:
        return
    feas = [compare(g, e, False) for g, e in zip(got, expected)]
    inf = [compare(g, e, True) for g, e in zip(got, expected)]
    r, total = count_relaxed(got)
    print(f"{name}: {total} agent-velocities; feasible 2D program: worst difference {max(feas):.3e} m/s, "
          f"{sum(d > TOL for d in feas)} states over {TOL}; infeasible (3D program, {r} agents): worst {max(inf):.3e} m/s, "
          f"{sum(d > TOL for d in inf)} states over {TOL} (reported, not required: see docs/results.md)")

def circle_sim(n):
    """RVO2's circle example: n agents on a circle, goals at the antipodes."""
    rad = max(10.0, 0.4 * n / (2 * math.pi))
    sim = pyrvo.RVOSimulator(DT, ND, MAXN, TAU, TAU, R, VMAX)
    goals = []
    for i in range(n):
        x, y = rad * math.cos(i * 2 * math.pi / n), rad * math.sin(i * 2 * math.pi / n)
        sim.add_agent((x, y))
        goals.append((-x, -y))
    return sim, goals

def pref(p, g):
    dx, dy = g[0] - p[0], g[1] - p[1]
    d = math.hypot(dx, dy)
    if d < 1e-12:
        return (0.0, 0.0)
    s = min(VMAX, d / DT) / d
    return (dx * s, dy * s)

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--random", type=int, default=3000)
    ap.add_argument("--circle", type=int, default=100)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--time", default="")
    a = ap.parse_args()
    rng = random.Random(1)
    failures = 0

    # 1. Random configurations of agents that do not overlap (the states a
    # simulation produces; with overlapping agents RVO2's infeasible 3D
    # programs turn on float32 round-off, see docs/results.md).
    lines, expected = [], []
    for _ in range(a.random):
        n = rng.randint(2, 24)
        # Dense but placeable: room for about twice the agents' disks.
        side = max(rng.uniform(0.8, 3.0), 0.45 * math.sqrt(n))
        agents = []
        while len(agents) < n:
            x, y = f32(rng.uniform(0, side)), f32(rng.uniform(0, side))
            if any(math.hypot(x - b[0], y - b[1]) < 2 * R for b in agents):
                continue
            ang, sp = rng.uniform(0, 2 * math.pi), rng.uniform(0, VMAX)
            pang, psp = rng.uniform(0, 2 * math.pi), rng.uniform(0, 1.5 * VMAX)
            agents.append([x, y, f32(sp * math.cos(ang)), f32(sp * math.sin(ang)),
                           f32(psp * math.cos(pang)), f32(psp * math.sin(pang))])
        sim = make_sim(agents)
        sim.do_step()
        expected.append([sim.get_agent_velocity(i).to_tuple() for i in range(n)])
        lines.append(state_line(agents))
    got = ours(a.binary, lines)
    report("random configurations", got, expected)
    # Required: at most 0.1 % of the feasible states over TOL (float32
    # round-off flips near-degenerate branches, see docs/results.md).
    bad = sum(compare(g, e, False) > TOL for g, e in zip(got, expected))
    failures += bad if bad > 0.001 * max(1, a.random) else 0

    # 2. The circle, step by step from RVO2's own state. Required: every
    # step whose state has no overlapping pair agrees to TOL.
    n = a.circle
    sim, goals = circle_sim(n)
    lines, expected = [], []
    for _ in range(a.steps):
        agents = []
        for i in range(n):
            p = sim.get_agent_position(i).to_tuple()
            v = sim.get_agent_velocity(i).to_tuple()
            pv = tuple(f32(c) for c in pref(p, goals[i]))
            sim.set_agent_pref_velocity(i, tuple(pv))
            agents.append([p[0], p[1], v[0], v[1], pv[0], pv[1]])
        lines.append(state_line(agents))
        sim.do_step()
        expected.append([sim.get_agent_velocity(i).to_tuple() for i in range(n)])
    got = ours(a.binary, lines)
    report(f"circle of {n}, {a.steps} steps", got, expected)
    # Steps whose state has no overlapping pair (RVO2 lets agents overlap
    # in this example; then its 3D programs decide on float32 round-off).
    states = [json.loads(l)["agents"] for l in lines]
    clean = [not any(math.hypot(p[0] - q[0], p[1] - q[1]) < 2 * R for i, p in enumerate(st) for q in st[i + 1:]) for st in states]
    ok = [compare(g, e, False) for g, e, c in zip(got, expected, clean) if c]
    print(f"  of which {len(ok)} steps without overlap: worst difference (feasible agents) {max(ok, default=0):.3e} m/s, {sum(d > TOL for d in ok)} over {TOL}")
    failures += sum(d > TOL for d in ok)

    # 3. Timing of RVO2's step on the circle.
    for n in [int(x) for x in a.time.split(",") if x]:
        sim, goals = circle_sim(n)
        times = []
        for _ in range(100):
            for i in range(n):
                p = sim.get_agent_position(i).to_tuple()
                sim.set_agent_pref_velocity(i, tuple(pref(p, goals[i])))
            t0 = time.perf_counter()
            sim.do_step()
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(json.dumps({"rvo2_agents": n, "median_step_ms": round(med * 1e3, 4), "per_agent_us": round(med / n * 1e6, 4)}))
    sys.exit(1 if failures else 0)

if __name__ == "__main__":
    main()
