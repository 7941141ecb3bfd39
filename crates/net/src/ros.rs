//! ROS 2 messages a TurtleBot3 speaks, in CDR as `zenoh-bridge-ros2dds`
//! carries them: `geometry_msgs/msg/Twist` and `TwistStamped` (the
//! command, on `<namespace>/cmd_vel`) and `nav_msgs/msg/Odometry` (on
//! `<namespace>/odom`).
//!
//! CDR here is OMG XCDR1, little-endian, as ROS 2 writes it: a 4-byte
//! encapsulation header (`00 01 00 00`), then every primitive aligned to
//! its own size counted from the end of that header; a string is a `u32`
//! length that counts its closing NUL, the bytes, then the NUL. The tests
//! hold byte-for-byte reference encodings written by an independent
//! encoder, the `rosbags` Python package (`scripts/ros_reference.py`).

use swarmform_control::Twist;

/// The encapsulation header of little-endian plain CDR.
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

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

/// Why bytes are not the message expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("CDR: {0}")]
pub struct CdrError(String);

/// Writes CDR.
struct Writer(Vec<u8>);

impl Writer {
    fn new() -> Writer {
        Writer(CDR_LE.to_vec())
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    fn header(&mut self, stamp: (i32, u32), frame_id: &str) {
        self.i32(stamp.0);
        self.u32(stamp.1);
        self.string(frame_id);
    }
}

/// Reads CDR, strictly.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn new(b: &'a [u8]) -> Result<Reader<'a>, CdrError> {
        match b.get(..4) {
            Some(h) if h == CDR_LE => Ok(Reader { b, at: 4 }),
            Some(h) => Err(CdrError(format!(
                "encapsulation {h:02x?}, expected little-endian CDR 00 01 00 00"
            ))),
            None => Err(CdrError(format!("{} bytes, too short", b.len()))),
        }
    }
    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        while !(self.at - 4).is_multiple_of(align) {
            self.at += 1;
        }
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(CdrError(format!(
                "ends at byte {}, needs {} more at {}",
                self.b.len(),
                n,
                self.at
            )));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, CdrError> {
        let s = self.take(4, 4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(self.u32()? as i32)
    }
    fn f64(&mut self) -> Result<f64, CdrError> {
        let s = self.take(8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(f64::from_le_bytes(a))
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut a = [0.0; N];
        for v in &mut a {
            *v = self.f64()?;
        }
        Ok(a)
    }
    fn string(&mut self) -> Result<String, CdrError> {
        let n = self.u32()? as usize;
        if n == 0 {
            return Err(CdrError("string of length 0 (no NUL)".into()));
        }
        let s = self.take(n, 1)?;
        match s.split_last() {
            Some((0, text)) => {
                String::from_utf8(text.to_vec()).map_err(|_| CdrError("string is not UTF-8".into()))
            }
            _ => Err(CdrError("string without its closing NUL".into())),
        }
    }
    fn end(&self) -> Result<(), CdrError> {
        if self.at == self.b.len() {
            Ok(())
        } else {
            Err(CdrError(format!(
                "{} bytes left over",
                self.b.len() - self.at
            )))
        }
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
