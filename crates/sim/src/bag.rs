//! Writes a run as a rosbag2 MCAP file (`run.mcap`, with `output.mcap`):
//! ROS 2 messages in CDR, zstd chunks, each topic with its `ros2msg`
//! definition, so Foxglove, `ros2 bag play` and ROS tooling read it as a
//! bag. Topics and frames are in `docs/mcap.md`.
//!
//! A sample (at the trajectory rows' times) writes, per robot, the true
//! pose and the estimate as `nav_msgs/msg/Odometry` and the command as
//! `geometry_msgs/msg/Twist`, and one `tf2_msgs/msg/TFMessage` of every
//! body. Targets are markers, sent again when one is filled or freed;
//! footprints are markers locked to each robot's frame, sent once;
//! contacts are markers where they happened; every event is a JSON line
//! on `/events`, as in `events.jsonl`.

use crate::body::Body;
use crate::event::Event;
use crate::scenario::Scenario;
use crate::state::State;
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use swarmform_control::{Outputs, Status};
use swarmform_ros::scene::{self, Action, Marker, Shape, Transform};
use swarmform_ros::{
    encode_odometry, encode_twist, quaternion_of_yaw, stamp_of, Odometry, TwistKind,
};

/// The frame every pose is given in.
pub const MAP_FRAME: &str = "map";

/// Height of a Burger, m, for its footprint marker.
const BODY_HEIGHT_M: f64 = 0.192;

/// Diameter of a target's disc marker, m.
const TARGET_DISC_M: f64 = 0.1;

const GREY: [f32; 4] = [0.6, 0.6, 0.6, 0.8];
const GREEN: [f32; 4] = [0.1, 0.7, 0.2, 0.9];
const BLUE: [f32; 4] = [0.2, 0.4, 0.9, 0.7];
const RED: [f32; 4] = [0.9, 0.1, 0.1, 0.9];

/// The channels of one robot.
struct RobotTopics {
    frame: String,
    ground_truth: u16,
    odom: u16,
    cmd_vel: u16,
}

/// A run being written as MCAP.
pub struct Bag {
    w: mcap::Writer<BufWriter<File>>,
    robots: Vec<RobotTopics>,
    tf: u16,
    markers: u16,
    events: u16,
    sequence: u32,
    /// Whether each target was filled at the last sample; `None` before
    /// the first.
    filled: Option<Vec<bool>>,
    contacts: i32,
}

fn to_io(e: mcap::McapError) -> io::Error {
    io::Error::other(e)
}

/// Nanoseconds of simulated time `t`, s.
fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

impl Bag {
    /// A bag for the robots of `s`, written to `file`.
    pub fn create(file: File, s: &Scenario) -> io::Result<Bag> {
        let options = WriteOptions::new()
            .profile("ros2")
            .library(concat!("swarmform ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            // One thread: the same bytes on every machine.
            .compression_threads(0);
        let mut w = options.create(BufWriter::new(file)).map_err(to_io)?;
        let mut schemas = BTreeMap::new();
        let mut channel = |w: &mut mcap::Writer<BufWriter<File>>,
                           topic: &str,
                           ty: &'static str|
         -> io::Result<u16> {
            let schema = match schemas.get(ty) {
                Some(&id) => id,
                None => {
                    let text = swarmform_ros::schema::definition(ty)
                        .ok_or_else(|| io::Error::other(format!("no definition of {ty}")))?;
                    let id = w
                        .add_schema(ty, "ros2msg", text.as_bytes())
                        .map_err(to_io)?;
                    schemas.insert(ty, id);
                    id
                }
            };
            w.add_channel(schema, topic, "cdr", &BTreeMap::new())
                .map_err(to_io)
        };
        let tf = channel(&mut w, "/tf", "tf2_msgs/msg/TFMessage")?;
        let markers = channel(&mut w, "/markers", "visualization_msgs/msg/MarkerArray")?;
        let events = channel(&mut w, "/events", "std_msgs/msg/String")?;
        let mut robots = Vec::with_capacity(s.start.len());
        for i in 0..s.start.len() {
            let ns = format!("/robot_{i}");
            robots.push(RobotTopics {
                frame: format!("robot_{i}/base_footprint"),
                ground_truth: channel(
                    &mut w,
                    &format!("{ns}/ground_truth"),
                    "nav_msgs/msg/Odometry",
                )?,
                odom: channel(&mut w, &format!("{ns}/odom"), "nav_msgs/msg/Odometry")?,
                cmd_vel: channel(&mut w, &format!("{ns}/cmd_vel"), "geometry_msgs/msg/Twist")?,
            });
        }
        Ok(Bag {
            w,
            robots,
            tf,
            markers,
            events,
            sequence: 0,
            filled: None,
            contacts: 0,
        })
    }

    fn put(&mut self, channel_id: u16, t: f64, data: &[u8]) -> io::Result<()> {
        self.sequence = self.sequence.wrapping_add(1);
        let time = nanos(t);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        self.w.write_to_known_channel(&header, data).map_err(to_io)
    }

    /// Writes the step's events, contacts among them.
    pub(crate) fn events(&mut self, t: f64, bodies: &[Body], events: &[Event]) -> io::Result<()> {
        let mut contacts = Vec::new();
        for e in events {
            let line = serde_json::to_string(e).map_err(io::Error::other)?;
            self.put(self.events, t, &scene::encode_string(&line))?;
            if let Event::Collision { a, b, .. } = *e {
                let (Some(pa), Some(pb)) = (bodies.get(a as usize), bodies.get(b as usize)) else {
                    continue;
                };
                let mid = (pa.pose.p + pb.pose.p) * 0.5;
                contacts.push(Marker {
                    stamp: stamp_of(t),
                    frame_id: MAP_FRAME,
                    ns: "contact",
                    id: self.contacts,
                    shape: Shape::Sphere,
                    action: Action::Add,
                    position: [mid.x, mid.y, 0.5 * BODY_HEIGHT_M],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    scale: [0.08, 0.08, 0.08],
                    color: RED,
                    lifetime_s: 0.0,
                    frame_locked: false,
                    text: "",
                });
                self.contacts = self.contacts.saturating_add(1);
            }
        }
        if !contacts.is_empty() {
            self.put(self.markers, t, &scene::encode_markers(&contacts))?;
        }
        Ok(())
    }

    /// Writes one sample of every robot, and the targets if any changed.
    pub(crate) fn sample(
        &mut self,
        t: f64,
        s: &Scenario,
        state: &State,
        statuses: &[Status],
        outputs: &[Outputs],
    ) -> io::Result<()> {
        let stamp = stamp_of(t);
        let bodies = &state.bodies;
        let first = self.filled.is_none();
        let mut sampled = Vec::with_capacity(bodies.len());
        for (i, b) in bodies.iter().enumerate() {
            let (Some(topics), Some(st)) = (self.robots.get(i), statuses.get(i)) else {
                continue;
            };
            let odometry = |p: swarmform_core::Vec2, theta: f64| Odometry {
                stamp,
                frame_id: MAP_FRAME.to_string(),
                child_frame_id: topics.frame.clone(),
                position: [p.x, p.y, 0.0],
                orientation: quaternion_of_yaw(theta),
                pose_covariance: [0.0; 36],
                linear: [b.v, 0.0, 0.0],
                angular: [0.0, 0.0, b.w],
                twist_covariance: [0.0; 36],
            };
            let truth = encode_odometry(&odometry(b.pose.p, b.pose.theta));
            let estimate = encode_odometry(&odometry(st.estimate.p, st.estimate.theta));
            let cmd = outputs.get(i).map(|o| o.cmd).unwrap_or_default();
            let twist = encode_twist(TwistKind::Plain, cmd, t);
            let (gt, od, cv) = (topics.ground_truth, topics.odom, topics.cmd_vel);
            self.put(gt, t, &truth)?;
            self.put(od, t, &estimate)?;
            self.put(cv, t, &twist)?;
            sampled.push(i);
        }
        let tf: Vec<Transform<'_>> = sampled
            .iter()
            .map(|&i| {
                let b = &bodies[i];
                Transform {
                    stamp,
                    parent: MAP_FRAME,
                    child: &self.robots[i].frame,
                    translation: [b.pose.p.x, b.pose.p.y, 0.0],
                    rotation: quaternion_of_yaw(b.pose.theta),
                }
            })
            .collect();
        let tf = scene::encode_tf(&tf);
        self.put(self.tf, t, &tf)?;

        let mut markers = Vec::new();
        if first {
            for (i, topics) in self.robots.iter().enumerate() {
                markers.push(Marker {
                    stamp,
                    frame_id: &topics.frame,
                    ns: "footprint",
                    id: i as i32,
                    shape: Shape::Cube,
                    action: Action::Add,
                    position: [0.0, 0.0, 0.5 * BODY_HEIGHT_M],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    scale: [
                        s.robot.footprint.length,
                        s.robot.footprint.width,
                        BODY_HEIGHT_M,
                    ],
                    color: BLUE,
                    lifetime_s: 0.0,
                    frame_locked: true,
                    text: "",
                });
            }
        }
        let mut filled = vec![false; s.target.cells.len()];
        for (i, held) in crate::outcome::holding(s, state).into_iter().enumerate() {
            let done = statuses
                .get(i)
                .is_some_and(|st| st.phase == swarmform_control::Phase::Done);
            if let (Some(idx), true) = (held, done) {
                if let Some(f) = filled.get_mut(idx) {
                    *f = true;
                }
            }
        }
        for (idx, &cell) in s.target.cells.iter().enumerate() {
            let changed = self
                .filled
                .as_ref()
                .is_none_or(|was| was.get(idx) != Some(&filled[idx]));
            if changed {
                let p = s.target.cell_pos(cell);
                markers.push(Marker {
                    stamp,
                    frame_id: MAP_FRAME,
                    ns: "target",
                    id: idx as i32,
                    shape: Shape::Cylinder,
                    action: Action::Add,
                    position: [p.x, p.y, 0.005],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    scale: [TARGET_DISC_M, TARGET_DISC_M, 0.01],
                    color: if filled[idx] { GREEN } else { GREY },
                    lifetime_s: 0.0,
                    frame_locked: false,
                    text: "",
                });
            }
        }
        if !markers.is_empty() {
            let data = scene::encode_markers(&markers);
            self.put(self.markers, t, &data)?;
        }
        self.filled = Some(filled);
        Ok(())
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.w.finish().map_err(to_io)?;
        let mut inner = self.w.into_inner();
        io::Write::flush(&mut inner)
    }
}
