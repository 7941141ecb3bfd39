//! swarmform's CDR against reference bytes written by `rosbags`, an
//! independent encoder (`scripts/ros_reference.py`; `.ci/run` checks the
//! file is still what rosbags writes).

use serde_json::Value;
use swarmform_control::Twist;
use swarmform_ros::scene::{
    encode_markers, encode_string, encode_tf, Action, Marker, Shape, Transform,
};
use swarmform_ros::{
    decode_odometry, decode_twist, encode_odometry, encode_twist, quaternion_of_yaw, stamp_of,
    Odometry, TwistKind,
};

fn reference() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ros_reference.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn hex(v: &Value) -> Vec<u8> {
    let s = v.as_str().unwrap();
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn arr<const N: usize>(v: &Value) -> [f64; N] {
    let a: Vec<f64> = v.as_array().unwrap().iter().map(f).collect();
    a.try_into().unwrap()
}

#[test]
fn twist_matches_rosbags_in_humble_and_jazzy() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["twist"];
        let cmd = Twist {
            v: f(&c["v"]),
            w: f(&c["w"]),
        };
        let bytes = encode_twist(TwistKind::Plain, cmd, 0.0);
        assert_eq!(bytes, hex(&c["cdr"]), "{store}");
        assert_eq!(decode_twist(TwistKind::Plain, &bytes).unwrap(), (cmd, None));
    }
}

#[test]
fn twist_stamped_matches_rosbags() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["twist_stamped"];
        let stamp = (
            c["sec"].as_i64().unwrap() as i32,
            c["nanosec"].as_u64().unwrap() as u32,
        );
        assert_eq!(stamp_of(f(&c["t"])), stamp);
        let cmd = Twist {
            v: f(&c["v"]),
            w: f(&c["w"]),
        };
        let bytes = encode_twist(TwistKind::Stamped, cmd, f(&c["t"]));
        assert_eq!(bytes, hex(&c["cdr"]), "{store}");
        assert_eq!(
            decode_twist(TwistKind::Stamped, &bytes).unwrap(),
            (cmd, Some(stamp))
        );
    }
}

#[test]
fn odometry_matches_rosbags_both_ways() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["odometry"];
        let want = hex(&c["cdr"]);
        let o = decode_odometry(&want).unwrap();
        let expect = Odometry {
            stamp: (
                c["sec"].as_i64().unwrap() as i32,
                c["nanosec"].as_u64().unwrap() as u32,
            ),
            frame_id: c["frame_id"].as_str().unwrap().into(),
            child_frame_id: c["child_frame_id"].as_str().unwrap().into(),
            position: arr(&c["position"]),
            orientation: arr(&c["orientation"]),
            pose_covariance: arr(&c["pose_covariance"]),
            linear: arr(&c["linear"]),
            angular: arr(&c["angular"]),
            twist_covariance: arr(&c["twist_covariance"]),
        };
        assert_eq!(o, expect, "{store}");
        assert!((o.yaw() - f(&c["yaw"])).abs() < 1e-12);
        assert_eq!(encode_odometry(&o), want, "{store}");
    }
}

#[test]
fn broken_cdr_is_an_error_not_a_crash() {
    let good = hex(&reference()["humble"]["odometry"]["cdr"]);
    for cut in 0..good.len() {
        assert!(decode_odometry(&good[..cut]).is_err(), "cut at {cut}");
    }
    let mut big_endian = good.clone();
    big_endian[1] = 0x00;
    assert!(decode_odometry(&big_endian).is_err());
    let mut long = good.clone();
    long.push(0);
    assert!(decode_odometry(&long).is_err());
    let mut bad_len = good;
    bad_len[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(decode_odometry(&bad_len).is_err());
    let twist = hex(&reference()["humble"]["twist"]["cdr"]);
    assert!(decode_twist(TwistKind::Stamped, &twist).is_err());
}

fn shape_of(n: i64) -> Shape {
    match n {
        1 => Shape::Cube,
        2 => Shape::Sphere,
        3 => Shape::Cylinder,
        9 => Shape::Text,
        other => panic!("shape {other} not in the reference"),
    }
}

#[test]
fn transforms_match_rosbags() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["tf"];
        let items = c["transforms"].as_array().unwrap();
        let transforms: Vec<Transform<'_>> = items
            .iter()
            .map(|x| Transform {
                stamp: (
                    x["sec"].as_i64().unwrap() as i32,
                    x["nanosec"].as_u64().unwrap() as u32,
                ),
                parent: x["parent"].as_str().unwrap(),
                child: x["child"].as_str().unwrap(),
                translation: arr(&x["translation"]),
                rotation: quaternion_of_yaw(f(&x["yaw"])),
            })
            .collect();
        assert_eq!(encode_tf(&transforms), hex(&c["cdr"]), "{store}");
    }
}

#[test]
fn markers_match_rosbags() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["markers"];
        let items = c["markers"].as_array().unwrap();
        let markers: Vec<Marker<'_>> = items
            .iter()
            .map(|m| Marker {
                stamp: (
                    m["sec"].as_i64().unwrap() as i32,
                    m["nanosec"].as_u64().unwrap() as u32,
                ),
                frame_id: m["frame_id"].as_str().unwrap(),
                ns: m["ns"].as_str().unwrap(),
                id: m["id"].as_i64().unwrap() as i32,
                shape: shape_of(m["type"].as_i64().unwrap()),
                action: Action::Add,
                position: arr(&m["position"]),
                orientation: quaternion_of_yaw(f(&m["yaw"])),
                scale: arr(&m["scale"]),
                color: arr::<4>(&m["color"]).map(|v| v as f32),
                lifetime_s: f(&m["lifetime"]),
                frame_locked: m["frame_locked"].as_bool().unwrap(),
                text: m["text"].as_str().unwrap(),
            })
            .collect();
        assert_eq!(encode_markers(&markers), hex(&c["cdr"]), "{store}");
    }
}

#[test]
fn a_string_matches_rosbags() {
    for store in ["humble", "jazzy"] {
        let c = &reference()[store]["string"];
        assert_eq!(
            encode_string(c["data"].as_str().unwrap()),
            hex(&c["cdr"]),
            "{store}"
        );
    }
}
