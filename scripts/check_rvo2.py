#!/usr/bin/env python3
"""Checks our holonomic ORCA in its RVO2 mode against RVO2 itself, through
the `pyrvo` bindings of the RVO2 C++ library. RVO2 computes in 32-bit
floats; our RVO2 mode performs the same operations in the same order in
f32 and finds neighbours with RVO2's k-d tree, so it is required to agree
everywhere, to TOL m/s (it is bit-identical in practice):

1. RANDOM random crowds (positions, velocities, preferred velocities), one
   step each, half of them with overlapping agents;
2. every state of a run of RVO2's circle example (N agents), each handed to
   a fresh RVO2 simulator and to ours;
3. the whole circle run: our `bench orca-circle --mode rvo2 --holonomic
   --trace` against RVO2's positions after every step.

Inputs are rounded to float32 first so both see the same numbers. Also
times RVO2's circle step (`--time`). Usage:
  python3 scripts/check_rvo2.py BIN [--random 3000] [--circle 100] [--steps 1400] [--time 1000,10000]
"""
import argparse, json, math, os, random, statistics, struct, subprocess, sys, tempfile, time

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

def worst_diff(ours_v, rvo_v):
    return max((max(abs(a[0] - b[0]), abs(a[1] - b[1])) for a, b in zip(ours_v, rvo_v)), default=0.0)

def report(name, got, expected):
    """Prints the agreement of one batch; returns the states over TOL."""
    worst = [worst_diff(g, e) for g, e in zip(got, expected)]
    same = sum(all(a[0] == b[0] and a[1] == b[1] for a, b in zip(g, e)) for g, e in zip(got, expected))
    relaxed = sum(int(a[2]) for g in got for a in g)
    total = sum(len(g) for g in got)
    bad = sum(d > TOL for d in worst)
    print(f"{name}: {len(got)} states, {total} agent-velocities ({relaxed} from the 3D program): "
          f"worst difference {max(worst, default=0):.3e} m/s, {bad} states over {TOL}, {same} states bit-identical")
    return bad

def overlapping(agents):
    return any(math.hypot(p[0] - q[0], p[1] - q[1]) < 2 * R for i, p in enumerate(agents) for q in agents[i + 1:])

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
    """Toward the goal at full speed, slowing so as not to overshoot (the
    same operations as the bench's, in double precision)."""
    dx, dy = g[0] - p[0], g[1] - p[1]
    d = math.sqrt(dx * dx + dy * dy)
    if d < 1e-12:
        return (0.0, 0.0)
    s = min(VMAX, d / DT) / d
    return (dx * s, dy * s)

def random_agents(rng, packed):
    n = rng.randint(2, 24)
    # Spaced: room for about twice the agents' disks, no overlap. Packed:
    # anywhere in a small square, overlaps allowed.
    side = rng.uniform(0.2, 1.0) * math.sqrt(n) * 0.3 if packed else max(rng.uniform(0.8, 3.0), 0.45 * math.sqrt(n))
    agents = []
    while len(agents) < n:
        x, y = f32(rng.uniform(0, side)), f32(rng.uniform(0, side))
        if not packed and any(math.hypot(x - b[0], y - b[1]) < 2 * R for b in agents):
            continue
        ang, sp = rng.uniform(0, 2 * math.pi), rng.uniform(0, VMAX)
        pang, psp = rng.uniform(0, 2 * math.pi), rng.uniform(0, 1.5 * VMAX)
        agents.append([x, y, f32(sp * math.cos(ang)), f32(sp * math.sin(ang)),
                       f32(psp * math.cos(pang)), f32(psp * math.sin(pang))])
    return agents

def rvo2_step(agents):
    sim = make_sim(agents)
    sim.do_step()
    return [sim.get_agent_velocity(i).to_tuple() for i in range(len(agents))]

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--random", type=int, default=3000)
    ap.add_argument("--circle", type=int, default=100)
    ap.add_argument("--steps", type=int, default=1400)
    ap.add_argument("--time", default="")
    a = ap.parse_args()
    rng = random.Random(1)
    failures = 0

    # 1. Random crowds, half of them overlapping.
    for packed in (False, True):
        states = [random_agents(rng, packed) for _ in range(a.random // 2)]
        expected = [rvo2_step(st) for st in states]
        got = ours(a.binary, [state_line(st) for st in states])
        kind = "overlapping" if packed else "non-overlapping"
        failures += report(f"random crowds, {kind} allowed" if packed else f"random crowds, {kind}", got, expected)

    # 2. Every state of RVO2's own circle run, handed to a fresh RVO2 and
    # to ours. Also counts the states in which RVO2's running simulator
    # answered otherwise than a fresh one (its k-d tree keeps the order of
    # earlier steps, and equally distant neighbours follow that order).
    n = a.circle
    sim, goals = circle_sim(n)
    states, running, trace = [], [], []
    for _ in range(a.steps):
        agents = []
        for i in range(n):
            p = sim.get_agent_position(i).to_tuple()
            v = sim.get_agent_velocity(i).to_tuple()
            pv = tuple(f32(c) for c in pref(p, goals[i]))
            sim.set_agent_pref_velocity(i, pv)
            agents.append([p[0], p[1], v[0], v[1], pv[0], pv[1]])
        states.append(agents)
        sim.do_step()
        running.append([sim.get_agent_velocity(i).to_tuple() for i in range(n)])
        trace.append([sim.get_agent_position(i).to_tuple() for i in range(n)])
    expected = [rvo2_step(st) for st in states]
    got = ours(a.binary, [state_line(st) for st in states])
    over = sum(overlapping(st) for st in states)
    failures += report(f"circle of {n}, {a.steps} states ({over} with overlapping agents)", got, expected)
    history = sum(worst_diff(r, e) > 0 for r, e in zip(running, expected))
    print(f"  RVO2's running simulator differed from a fresh one in {history} of {a.steps} states (k-d tree order)")

    # 3. The whole circle run, ours against RVO2's, position by position.
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "trace.jsonl")
        subprocess.run([a.binary, "bench", "orca-circle", "--agents", str(n), "--mode", "rvo2", "--holonomic",
                        "--steps", str(a.steps), "--json", "--trace", path], check=True, capture_output=True)
        with open(path) as f:
            ours_trace = [json.loads(l) for l in f]
    worst, first = 0.0, None
    for k, (g, e) in enumerate(zip(ours_trace, trace)):
        d = worst_diff(g, e)
        worst = max(worst, d)
        if d > 0 and first is None:
            first = k + 1
    short = len(ours_trace) != len(trace)
    print(f"whole circle run of {n}, {a.steps} steps: worst position difference {worst:.3e} m, "
          f"first differing step {first if first else 'none'}{', LENGTHS DIFFER' if short else ''}")
    failures += int(worst > TOL or short)

    # 4. Timing of RVO2's step on the circle.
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
