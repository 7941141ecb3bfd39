#!/usr/bin/env python3
"""A real client nobody here wrote watches a real launch: starts
`swarmform launch scenarios/paper.toml` on a free port, runs
examples/zenoh_telemetry.py (the `eclipse-zenoh` package) against it, and
fails unless the client saw every one of the 36 robots and the launch
completed.

Usage: scripts/check_zenoh_client.py PATH/TO/swarmform   (run with a Python
that has eclipse-zenoh installed)
"""
import json, os, socket, subprocess, sys, tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    exe = sys.argv[1]
    port, run = free_port(), f"pyclient{os.getpid()}"
    with tempfile.TemporaryDirectory() as out:
        launch = subprocess.Popen(
            [exe, "launch", os.path.join(ROOT, "scenarios", "paper.toml"), "--out", out,
             "--port", str(port), "--run", run, "--no-viz"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            client = subprocess.run(
                [sys.executable, os.path.join(ROOT, "examples", "zenoh_telemetry.py"),
                 "--connect", f"tcp/127.0.0.1:{port}", "--run", run, "--robots", "36",
                 "--timeout", "180"],
                capture_output=True, text=True, timeout=240)
            log, _ = launch.communicate(timeout=600)
        finally:
            if launch.poll() is None:
                launch.kill()
        if launch.returncode != 0:
            sys.exit(f"launch failed ({launch.returncode}):\n{log}")
        last = client.stdout.strip().splitlines()[-1] if client.stdout.strip() else "{}"
        summary = json.loads(last)
        if client.returncode != 0 or summary.get("seen") != list(range(36)):
            sys.exit(f"the client saw {summary}:\n{client.stderr}")
        with open(os.path.join(out, "metrics.json")) as f:
            outcome = json.load(f)["outcome"]
        if outcome != "completed":
            sys.exit(f"launch outcome {outcome}")
    print(f"zenoh client: saw all 36 robots in {summary['samples']} telemetry samples; "
          f"launch {outcome}")


if __name__ == "__main__":
    main()
