//! ROS 2 messages in CDR, and their definitions.
//!
//! - What a TurtleBot3 speaks, as `zenoh-bridge-ros2dds` carries it:
//!   `geometry_msgs/msg/Twist` and `TwistStamped` (the command, on
//!   `<namespace>/cmd_vel`) and `nav_msgs/msg/Odometry` (on
//!   `<namespace>/odom`).
//! - What a recorded run adds for a viewer ([`scene`]): `tf2_msgs/msg/TFMessage`,
//!   `visualization_msgs/msg/MarkerArray` and `std_msgs/msg/String`.
//! - [`schema`]: each type's `ros2msg` definition, as rosbag2 stores it in
//!   an MCAP file.
//!
//! The encoding is in [`cdr`]. The tests hold byte-for-byte reference
//! encodings written by an independent encoder, the `rosbags` Python
//! package (`scripts/ros_reference.py`).
#![deny(missing_docs)]

pub mod cdr;
pub mod scene;
pub mod schema;

pub use cdr::CdrError;
use cdr::{Reader, Writer};
use swarmform_control::Twist;

/// Which command message a base takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwistKind {
    /// `geometry_msgs/msg/Twist` (TurtleBot3 up to ROS 2 Humble).
    Plain,
    /// `geometry_msgs/msg/TwistStamped` (from Jazzy).
    Stamped,
}

/// A decoded `nav_msgs/msg/Odometry`, the parts a differential drive
/// reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    /// Header stamp, seconds and nanoseconds.
    pub stamp: (i32, u32),
    /// Header frame, e.g. `odom`.
    pub frame_id: String,
    /// The body frame, e.g. `base_footprint`.
    pub child_frame_id: String,
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
    /// Row-major 6x6 pose covariance.
    pub pose_covariance: [f64; 36],
    /// Linear velocity, m/s, body frame.
    pub linear: [f64; 3],
    /// Angular velocity, rad/s.
    pub angular: [f64; 3],
    /// Row-major 6x6 twist covariance.
    pub twist_covariance: [f64; 36],
}

impl Odometry {
    /// Heading from the orientation, rad.
    pub fn yaw(&self) -> f64 {
        let [x, y, z, w] = self.orientation;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }
}

/// A stamp from simulated time `t`, s.
pub fn stamp_of(t: f64) -> (i32, u32) {
    let t = t.max(0.0);
    let sec = t.floor();
    let nanos = ((t - sec) * 1e9).round().min(999_999_999.0);
    (sec as i32, nanos as u32)
}

/// The command as `kind`: `linear.x = v`, `angular.z = w`, the rest 0; a
/// stamped one with time `t` and an empty frame id.
pub fn encode_twist(kind: TwistKind, cmd: Twist, t: f64) -> Vec<u8> {
    let mut w = Writer::new();
    if kind == TwistKind::Stamped {
        w.header(stamp_of(t), "");
    }
    for v in [cmd.v, 0.0, 0.0, 0.0, 0.0, cmd.w] {
        w.f64(v);
    }
    w.0
}

/// Reads a command written as `kind` back: `(v, w)`, and the stamp.
pub fn decode_twist(kind: TwistKind, b: &[u8]) -> Result<(Twist, Option<(i32, u32)>), CdrError> {
    let mut r = Reader::new(b)?;
    let stamp = if kind == TwistKind::Stamped {
        let s = (r.i32()?, r.u32()?);
        r.string()?;
        Some(s)
    } else {
        None
    };
    let v: [f64; 6] = r.f64s()?;
    r.end()?;
    Ok((Twist { v: v[0], w: v[5] }, stamp))
}

/// Writes an odometry message.
pub fn encode_odometry(o: &Odometry) -> Vec<u8> {
    let mut w = Writer::new();
    w.header(o.stamp, &o.frame_id);
    w.string(&o.child_frame_id);
    for v in o
        .position
        .iter()
        .chain(&o.orientation)
        .chain(&o.pose_covariance)
        .chain(&o.linear)
        .chain(&o.angular)
        .chain(&o.twist_covariance)
    {
        w.f64(*v);
    }
    w.0
}

/// Reads an odometry message, strictly.
pub fn decode_odometry(b: &[u8]) -> Result<Odometry, CdrError> {
    let mut r = Reader::new(b)?;
    let stamp = (r.i32()?, r.u32()?);
    let frame_id = r.string()?;
    let child_frame_id = r.string()?;
    let o = Odometry {
        stamp,
        frame_id,
        child_frame_id,
        position: r.f64s()?,
        orientation: r.f64s()?,
        pose_covariance: r.f64s()?,
        linear: r.f64s()?,
        angular: r.f64s()?,
        twist_covariance: r.f64s()?,
    };
    r.end()?;
    Ok(o)
}

/// The orientation quaternion (x, y, z, w) of a heading `yaw` about z.
pub fn quaternion_of_yaw(yaw: f64) -> [f64; 4] {
    let (s, c) = (0.5 * yaw).sin_cos();
    [0.0, 0.0, s, c]
}
