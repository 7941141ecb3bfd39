#!/usr/bin/env python3
"""Writes a synthetic output folder (scene.json, trajectories.csv,
events.jsonl) of N robots over T simulated seconds, every DT seconds, for
measuring the replay page at sizes the planners here cannot reach quickly.
Usage: python3 scripts/synthetic_run.py DIR [N=10000] [T=600] [DT=2]"""
import json, math, os, sys

out = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 10000
T = float(sys.argv[3]) if len(sys.argv) > 3 else 600.0
dt = float(sys.argv[4]) if len(sys.argv) > 4 else 2.0
os.makedirs(out, exist_ok=True)
side = int(math.sqrt(n))
n = side * side
targets = [{"x": 30.0 + 0.25 * (i % side), "y": 0.25 * (i // side)} for i in range(n)]
scene = {"name": f"synthetic {n} robots", "planner": "direct", "dt": 0.02, "cell": 0.25,
         "footprint": {"length": 0.138, "width": 0.178}, "targets": targets,
         "robots": [{"row": None, "side": None, "target": targets[i]} for i in range(n)], "start_lines": None}
json.dump(scene, open(os.path.join(out, "scene.json"), "w"))
phases = ["to_target", "done"]
with open(os.path.join(out, "trajectories.csv"), "w") as f:
    f.write("t,robot,x,y,theta,est_x,est_y,est_theta,v,w,phase\n")
    steps = int(T / dt) + 1
    for k in range(steps):
        t = k * dt
        a = min(1.0, t / (0.8 * T))
        for i in range(n):
            x = 0.25 * (i % side) + a * 30.0
            y = 0.25 * (i // side)
            f.write(f"{t:.3f},{i},{x:.4f},{y:.4f},0.0,{x:.4f},{y:.4f},0.0,0.2,0.0,{phases[a >= 1.0]}\n")
open(os.path.join(out, "events.jsonl"), "w").close()
print(f"wrote {out}: {n} robots, {steps} frames")
