#!/usr/bin/env python3
"""Reference CDR bytes of the ROS 2 messages swarmform speaks, written by an
independent encoder: the `rosbags` package (pure Python, no ROS needed).

`python3 scripts/ros_reference.py` writes crates/ros/tests/data/ros_reference.json;
`--check` instead fails unless the committed file is exactly what rosbags
writes now. The Rust test crates/ros/tests/ros_cdr.rs compares swarmform's
own encoder and decoder with the committed file, byte for byte.

Needs: pip install rosbags
"""
import json, math, os, sys

import numpy as np
from rosbags.typesys import Stores, get_typestore

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                   "crates", "ros", "tests", "data", "ros_reference.json")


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
        TFMessage = T["tf2_msgs/msg/TFMessage"]
        TransformStamped = T["geometry_msgs/msg/TransformStamped"]
        Transform = T["geometry_msgs/msg/Transform"]
        tf = {"transforms": [
            {"sec": 3, "nanosec": 100000000, "parent": "map", "child": "robot_0/base_footprint",
             "translation": [0.5, -1.25, 0.0], "yaw": 1.2},
            {"sec": 3, "nanosec": 100000000, "parent": "map", "child": "robot_12/base_footprint",
             "translation": [-3.0, 2.0, 0.0], "yaw": -2.5},
        ]}
        tf["cdr"] = cdr(TFMessage(transforms=[
            TransformStamped(
                header=Header(stamp=Time(sec=x["sec"], nanosec=x["nanosec"]), frame_id=x["parent"]),
                child_frame_id=x["child"],
                transform=Transform(
                    translation=Vector3(x=x["translation"][0], y=x["translation"][1], z=x["translation"][2]),
                    rotation=Quaternion(x=0.0, y=0.0, z=math.sin(x["yaw"] / 2), w=math.cos(x["yaw"] / 2))))
            for x in tf["transforms"]]))

        Marker = T["visualization_msgs/msg/Marker"]
        MarkerArray = T["visualization_msgs/msg/MarkerArray"]
        ColorRGBA = T["std_msgs/msg/ColorRGBA"]
        Duration = T["builtin_interfaces/msg/Duration"]
        CompressedImage = T["sensor_msgs/msg/CompressedImage"]
        MeshFile = T["visualization_msgs/msg/MeshFile"]
        markers = {"markers": [
            {"sec": 0, "nanosec": 20000000, "frame_id": "robot_4/base_footprint", "ns": "footprint",
             "id": 4, "type": 1, "action": 0, "position": [0.0, 0.0, 0.096], "yaw": 0.0,
             "scale": [0.138, 0.178, 0.192], "color": [0.2, 0.4, 0.9, 0.7], "lifetime": 0.0,
             "frame_locked": True, "text": ""},
            {"sec": 9, "nanosec": 500000000, "frame_id": "map", "ns": "contact", "id": 0,
             "type": 2, "action": 0, "position": [1.0, 2.0, 0.096], "yaw": 0.3,
             "scale": [0.08, 0.08, 0.08], "color": [0.9, 0.1, 0.1, 0.9], "lifetime": 2.5,
             "frame_locked": False, "text": "robots 3 and 7"},
        ]}

        def marker(m):
            sec = math.floor(m["lifetime"])
            return Marker(
                header=Header(stamp=Time(sec=m["sec"], nanosec=m["nanosec"]), frame_id=m["frame_id"]),
                ns=m["ns"], id=m["id"], type=m["type"], action=m["action"],
                pose=Pose(position=Point(x=m["position"][0], y=m["position"][1], z=m["position"][2]),
                          orientation=Quaternion(x=0.0, y=0.0, z=math.sin(m["yaw"] / 2), w=math.cos(m["yaw"] / 2))),
                scale=Vector3(x=m["scale"][0], y=m["scale"][1], z=m["scale"][2]),
                color=ColorRGBA(r=m["color"][0], g=m["color"][1], b=m["color"][2], a=m["color"][3]),
                lifetime=Duration(sec=sec, nanosec=round((m["lifetime"] - sec) * 1e9)),
                frame_locked=m["frame_locked"], points=[], colors=[], texture_resource="",
                texture=CompressedImage(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""),
                                        format="", data=np.array([], dtype=np.uint8)),
                uv_coordinates=[], text=m["text"], mesh_resource="",
                mesh_file=MeshFile(filename="", data=np.array([], dtype=np.uint8)),
                mesh_use_embedded_materials=False)

        markers["cdr"] = cdr(MarkerArray(markers=[marker(m) for m in markers["markers"]]))
        String = T["std_msgs/msg/String"]
        text = {"data": '{"kind":"completed","t":19.42}'}
        text["cdr"] = cdr(String(data=text["data"]))
        out[store_name] = {"twist": plain, "twist_stamped": stamped, "odometry": odom,
                           "tf": tf, "markers": markers, "string": text}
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
