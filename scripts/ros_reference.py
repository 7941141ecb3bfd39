#!/usr/bin/env python3
"""Reference CDR bytes of the ROS 2 messages swarmform speaks, written by an
independent encoder: the `rosbags` package (pure Python, no ROS needed).

`python3 scripts/ros_reference.py` writes crates/net/tests/data/ros_reference.json;
`--check` instead fails unless the committed file is exactly what rosbags
writes now. The Rust test crates/net/tests/ros_cdr.rs compares swarmform's
own encoder and decoder with the committed file, byte for byte.

Needs: pip install rosbags
"""
import json, math, os, sys

import numpy as np
from rosbags.typesys import Stores, get_typestore

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                   "crates", "net", "tests", "data", "ros_reference.json")


def cases():
    out = {}
    for store_name, store in [("humble", Stores.ROS2_HUMBLE), ("jazzy", Stores.ROS2_JAZZY)]:
        ts = get_typestore(store)
        T = ts.types
        Vector3 = T["geometry_msgs/msg/Vector3"]
        Twist = T["geometry_msgs/msg/Twist"]
        TwistStamped = T["geometry_msgs/msg/TwistStamped"]
        Header = T["std_msgs/msg/Header"]
        Time = T["builtin_interfaces/msg/Time"]
        Odometry = T["nav_msgs/msg/Odometry"]
        Pose = T["geometry_msgs/msg/Pose"]
        Point = T["geometry_msgs/msg/Point"]
        Quaternion = T["geometry_msgs/msg/Quaternion"]
        PoseWithCovariance = T["geometry_msgs/msg/PoseWithCovariance"]
        TwistWithCovariance = T["geometry_msgs/msg/TwistWithCovariance"]

        def twist(v, w):
            return Twist(linear=Vector3(x=v, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=w))

        def cdr(msg):
            return bytes(ts.serialize_cdr(msg, type(msg).__msgtype__)).hex()

        plain = {"v": 0.22, "w": -1.5}
        stamped = {"t": 12.345678901, "sec": 12, "nanosec": 345678901, "v": 0.1, "w": 0.25}
        yaw = 0.7
        odom = {
            "sec": 17, "nanosec": 250000000, "frame_id": "odom",
            "child_frame_id": "base_footprint",
            "position": [1.5, -2.25, 0.0],
            "orientation": [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)],
            "pose_covariance": [0.01 * i for i in range(36)],
            "linear": [0.2, 0.0, 0.0], "angular": [0.0, 0.0, 0.3],
            "twist_covariance": [-0.5 * i for i in range(36)],
            "yaw": yaw,
        }
        plain["cdr"] = cdr(twist(plain["v"], plain["w"]))
        stamped["cdr"] = cdr(TwistStamped(
            header=Header(stamp=Time(sec=stamped["sec"], nanosec=stamped["nanosec"]), frame_id=""),
            twist=twist(stamped["v"], stamped["w"])))
        o = odom
        odom["cdr"] = cdr(Odometry(
            header=Header(stamp=Time(sec=o["sec"], nanosec=o["nanosec"]), frame_id=o["frame_id"]),
            child_frame_id=o["child_frame_id"],
            pose=PoseWithCovariance(
                pose=Pose(position=Point(x=o["position"][0], y=o["position"][1], z=o["position"][2]),
                          orientation=Quaternion(x=o["orientation"][0], y=o["orientation"][1],
                                                 z=o["orientation"][2], w=o["orientation"][3])),
                covariance=np.array(o["pose_covariance"], dtype=np.float64)),
            twist=TwistWithCovariance(
                twist=Twist(linear=Vector3(x=o["linear"][0], y=o["linear"][1], z=o["linear"][2]),
                            angular=Vector3(x=o["angular"][0], y=o["angular"][1], z=o["angular"][2])),
                covariance=np.array(o["twist_covariance"], dtype=np.float64))))
        out[store_name] = {"twist": plain, "twist_stamped": stamped, "odometry": odom}
    return out


def main():
    text = json.dumps(cases(), indent=1, sort_keys=True) + "\n"
    if "--check" in sys.argv:
        with open(OUT) as f:
            if f.read() != text:
                sys.exit(f"{OUT} is not what rosbags writes now; rerun scripts/ros_reference.py")
        print(f"ros_reference: {OUT} matches rosbags")
        return
    with open(OUT, "w") as f:
        f.write(text)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
