#!/usr/bin/env python3
"""Reads a run's run.mcap with two readers nobody here wrote and checks it
against the run's own files.

- rosbags (rosbags.rosbag2.Reader) opens it as a rosbag2 bag and
  deserialises every message with its own ROS 2 Humble type definitions;
- mcap with mcap-ros2-support decodes every message from the definitions
  stored in the file.

Both must read the same messages; the poses must match trajectories.csv
(to its 6 decimals), the /events strings must be events.jsonl line for line,
and the markers must name every target, every footprint and every contact.

Usage: check_mcap.py RUN_DIR
"""
import csv
import json
import math
import sys
from collections import Counter, defaultdict
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def angle_diff(a, b):
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def printed(cell):
    """How far a CSV cell may lie from the double it was printed from: half
    a unit of its last decimal (the columns keep 3 or 4 decimals,
    sim/src/recorder.rs), plus the doubles' own rounding."""
    decimals = len(cell.partition(".")[2])
    return 0.5 * 10.0 ** -decimals + 1e-12


def stamp(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def read_rosbags(path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    out = []
    with Reader(path) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data, f"{conn.topic}: no message definition stored"
        for conn, t, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, t, store.deserialize_cdr(raw, conn.msgtype)))
    return out


def read_mcap(path):
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2", header.profile
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            out.append((channel.topic, schema.name, message.log_time, decoded))
    return out


def main():
    run = Path(sys.argv[1])
    bag = run / "run.mcap"
    a = read_rosbags(bag)
    b = read_mcap(bag)
    assert len(a) == len(b), f"rosbags read {len(a)} messages, mcap {len(b)}"
    for (ta, ya, la, ma), (tb, yb, lb, mb) in zip(sorted(a, key=lambda m: (m[2], m[0])), sorted(b, key=lambda m: (m[2], m[0]))):
        assert (ta, ya, la) == (tb, yb, lb), ((ta, ya, la), (tb, yb, lb))
        if ya == "nav_msgs/msg/Odometry":
            assert ma.pose.pose.position.x == mb.pose.pose.position.x
            assert ma.child_frame_id == mb.child_frame_id

    # Group what rosbags read.
    truth = defaultdict(list)
    estimate = defaultdict(list)
    cmd = Counter()
    events = []
    markers = defaultdict(set)
    tf_samples = 0
    for topic, ty, t, msg in a:
        parts = topic.strip("/").split("/")
        if parts[0].startswith("robot_"):
            robot = int(parts[0][len("robot_"):])
            if parts[1] == "ground_truth":
                truth[robot].append(msg)
            elif parts[1] == "odom":
                estimate[robot].append(msg)
            elif parts[1] == "cmd_vel":
                cmd[robot] += 1
        elif topic == "/events":
            events.append(msg.data)
        elif topic == "/markers":
            for m in msg.markers:
                markers[m.ns].add(m.id)
        elif topic == "/tf":
            tf_samples += 1
            for tr in msg.transforms:
                assert tr.header.frame_id == "map" and tr.child_frame_id.endswith("/base_footprint")

    rows = defaultdict(list)
    with open(run / "trajectories.csv") as f:
        for r in csv.DictReader(f):
            rows[int(r["robot"])].append(r)
    assert set(rows) == set(truth) == set(estimate) == set(cmd), "robots differ"
    worst = 0.0
    for robot, rs in rows.items():
        assert len(rs) == len(truth[robot]) == len(estimate[robot]) == cmd[robot], (
            f"robot {robot}: {len(rs)} rows, {len(truth[robot])} poses")
        for r, gt, est in zip(rs, truth[robot], estimate[robot]):
            t = float(r["t"])
            assert abs(stamp(gt.header) - t) < 5e-4 and abs(stamp(est.header) - t) < 5e-4
            for csv_key, v in (("x", gt.pose.pose.position.x), ("y", gt.pose.pose.position.y),
                               ("est_x", est.pose.pose.position.x), ("est_y", est.pose.pose.position.y),
                               ("v", gt.twist.twist.linear.x), ("w", gt.twist.twist.angular.z)):
                d = abs(float(r[csv_key]) - v)
                worst = max(worst, d / printed(r[csv_key]))
                assert d <= printed(r[csv_key]), f"robot {robot} t {t}: {csv_key} {r[csv_key]} against {v}"
            for csv_key, q in (("theta", gt.pose.pose.orientation), ("est_theta", est.pose.pose.orientation)):
                d = angle_diff(float(r[csv_key]), yaw(q))
                worst = max(worst, d / printed(r[csv_key]))
                assert d <= printed(r[csv_key]), f"robot {robot} t {t}: {csv_key} {r[csv_key]} against {yaw(q)}"
    samples = len(next(iter(rows.values())))
    assert tf_samples == samples, f"{tf_samples} /tf messages for {samples} samples"

    lines = (run / "events.jsonl").read_text().splitlines()
    assert events == lines, f"/events: {len(events)} strings, events.jsonl {len(lines)} lines"
    metrics = json.loads((run / "metrics.json").read_text())
    targets = json.loads((run / "scene.json").read_text())["targets"]
    assert markers["target"] == set(range(len(targets))), "a target has no marker"
    assert markers["footprint"] == set(rows), "a robot has no footprint"
    contacts = sum(1 for l in lines if json.loads(l).get("kind") == "collision")
    assert len(markers["contact"]) == contacts == metrics["collisions"], (
        f"{len(markers['contact'])} contact markers, {contacts} contacts, metrics {metrics['collisions']}")
    print(f"run.mcap: {len(a)} messages on {len({m[0] for m in a})} topics read alike by rosbags and "
          f"mcap-ros2-support; {len(rows)} robots x {samples} samples match trajectories.csv "
          f"(largest difference {worst:.2f} of the CSV's rounding); {len(events)} events; {contacts} contacts")


if __name__ == "__main__":
    main()
