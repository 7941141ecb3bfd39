#!/usr/bin/env python3
"""Watch a running `swarmform launch` from Python, with the Eclipse Zenoh
client library (`pip install eclipse-zenoh==1.10.2`, the crate's minor).

Subscribes to every robot's telemetry (`swarm/<run>/robot/*/telemetry`, one
JSON object per simulated second: robot, t, x, y, theta, phase) and prints
each robot's pose and phase as it comes. Stops when it has seen `--robots`
robots (or at `--timeout`) and prints a last line of JSON:
{"seen": [ids], "samples": n}.

    swarmform launch scenarios/paper.toml --out out --port 7447 --run demo &
    python3 examples/zenoh_telemetry.py --connect tcp/127.0.0.1:7447 --run demo --robots 36
"""
import argparse, json, sys, threading, time

import zenoh


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--run", required=True)
    ap.add_argument("--robots", type=int, default=0, help="stop once this many were seen")
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([a.connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")

    seen, samples, lock, done = set(), [0], threading.Lock(), threading.Event()

    def on_sample(sample):
        try:
            t = json.loads(bytes(sample.payload.to_bytes()))
        except ValueError:
            return
        with lock:
            samples[0] += 1
            seen.add(t["robot"])
            print(f"t={t['t']:7.2f} s  robot {t['robot']:3d}  x={t['x']:+.3f} y={t['y']:+.3f} "
                  f"theta={t['theta']:+.3f}  {t['phase']}", flush=True)
            if a.robots and len(seen) >= a.robots:
                done.set()

    with zenoh.open(conf) as session:
        session.declare_subscriber(f"swarm/{a.run}/robot/*/telemetry", on_sample)
        done.wait(a.timeout)
    print(json.dumps({"seen": sorted(seen), "samples": samples[0]}), flush=True)
    return 0 if (not a.robots or len(seen) >= a.robots) else 1


if __name__ == "__main__":
    sys.exit(main())
