//! One robot as its own process: the same controller as in-process runs,
//! built from the share of the plan the world sends it
//! ([`Frame::Assign`]), fed by Zenoh instead of the simulator's pipeline.
//! It answers each step of the world with its command, its messages and
//! its status, publishes telemetry once per simulated second, and can
//! mirror its command to a ROS 2 base. It links the controllers and the
//! transport, never the simulator or the planner.

use crate::frame::{Frame, Telemetry};
use crate::keys;
use crate::ros::{self, TwistKind};
use crate::seal::{Dropped, Link};
use std::sync::Arc;
use std::time::{Duration, Instant};
use swarmform_control::{Controller, Inputs};
use swarmform_core::{Replan, PROTOCOL_VERSION};
use swarmform_plan::lattice::replan::Replanner;
use zenoh::qos::CongestionControl;
use zenoh::{Session, Wait};

/// Mirror the command to a ROS 2 robot through `zenoh-bridge-ros2dds`.
#[derive(Debug, Clone)]
pub struct RosBridge {
    /// The robot's namespace, e.g. `tb3_0` (empty: none).
    pub namespace: String,
    /// `Twist` (TurtleBot3 up to Humble) or `TwistStamped` (from Jazzy).
    pub kind: TwistKind,
}

/// What a robot process did.
#[derive(Debug, Clone, Default)]
pub struct RobotSummary {
    /// Steps answered.
    pub steps: u64,
    /// Frames dropped: malformed, foreign, forged, replayed, out of step.
    pub rejected: u64,
    /// Of those, the forged and the replayed ones.
    pub dropped: Dropped,
    /// Odometry messages read from ROS 2 (with a bridge).
    pub odometry: u64,
    /// Why it stopped.
    pub reason: String,
}

/// How long a running robot waits for the world's next step before it
/// gives up.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(120);

/// How long a robot waits for the world's first step: the world waits for
/// every robot to come up first, which takes minutes for hundreds.
pub const FIRST_STEP_TIMEOUT: Duration = Duration::from_secs(900);

/// Why a robot process stopped short of the world's Stop.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// A Zenoh call failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The world refused this robot before the run (an id it does not
    /// have).
    #[error("{0}")]
    Refused(String),
    /// The world went quiet.
    #[error("no step from the world for {0} s")]
    Idle(u64),
}

/// Runs robot `id` of the link's run until the world stops it.
pub fn run_robot(
    id: u32,
    link: &mut Link,
    session: &Session,
    ros_bridge: Option<RosBridge>,
) -> Result<RobotSummary, RobotError> {
    let z = |what: &str, e: zenoh::Error| RobotError::Zenoh(format!("{what}: {e}"));
    let run = &link.run().to_string();
    let (sensors_key, control_key) = (keys::sensors(run, id), keys::control(run));
    let mut ctrl: Option<Box<dyn Controller>> = None;
    let steps = session
        .declare_subscriber(&sensors_key)
        .with(zenoh::handlers::FifoChannel::new(1 << 12))
        .wait()
        .map_err(|e| z("subscribe sensors", e))?;
    let control = session
        .declare_subscriber(&control_key)
        .wait()
        .map_err(|e| z("subscribe control", e))?;
    let cmd_key = keys::cmd(run, id);
    let cmd = session
        .declare_publisher(&cmd_key)
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| z("publish cmd", e))?;
    let telemetry = session
        .declare_publisher(keys::telemetry(run, id))
        .wait()
        .map_err(|e| z("publish telemetry", e))?;
    let (cmd_vel, odom) = match &ros_bridge {
        None => (None, None),
        Some(b) => {
            let p = session
                .declare_publisher(keys::ros_topic(&b.namespace, "cmd_vel"))
                .wait()
                .map_err(|e| z("publish cmd_vel", e))?;
            let s = session
                .declare_subscriber(keys::ros_topic(&b.namespace, "odom"))
                .wait()
                .map_err(|e| z("subscribe odom", e))?;
            (Some(p), Some(s))
        }
    };
    let mut summary = RobotSummary::default();
    let mut next: u64 = 0;
    let mut started = false;
    let mut last_frame = Instant::now();
    let mut next_hello = Instant::now();
    let hello_key = keys::hello(run, id);
    loop {
        if !started && Instant::now() >= next_hello {
            // Until the world's first step: it may have subscribed after
            // the first hello went out. Each is sealed anew, with a higher
            // counter.
            let hello = link.seal(&hello_key, &Frame::Hello { robot: id });
            let _ = session.put(&hello_key, hello).wait();
            next_hello = Instant::now() + Duration::from_millis(100);
        }
        // Everything on the control key at once: a flood of forged frames
        // must not pile up behind a robot that reads one a step.
        while let Ok(Some(s)) = control.try_recv() {
            match link.open(&control_key, &s.payload().to_bytes()) {
                Ok(Frame::Stop { reason }) => {
                    summary.reason = reason;
                    summary.dropped = link.dropped;
                    return Ok(summary);
                }
                _ => summary.rejected += 1,
            }
        }
        if let Some(o) = &odom {
            while let Ok(Some(s)) = o.try_recv() {
                match ros::decode_odometry(&s.payload().to_bytes()) {
                    Ok(_) => summary.odometry += 1,
                    Err(_) => summary.rejected += 1,
                }
            }
        }
        let sample = match steps.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(s)) => s,
            Ok(None) => {
                let limit = if started {
                    IDLE_TIMEOUT
                } else {
                    FIRST_STEP_TIMEOUT
                };
                if last_frame.elapsed() > limit {
                    return Err(RobotError::Idle(limit.as_secs()));
                }
                continue;
            }
            Err(e) => return Err(RobotError::Zenoh(format!("sensors: {e}"))),
        };
        last_frame = Instant::now();
        let (step, now, dt, sensors, inbox, neighbours) =
            match link.open(&sensors_key, &sample.payload().to_bytes()) {
                Ok(Frame::Assign {
                    robot,
                    spec,
                    replan,
                }) if robot == id && spec.config.id == id && ctrl.is_none() => {
                    // It plans anew around crashed robots itself, as every
                    // other robot does: the same request gives all the
                    // same plan.
                    let replanner =
                        replan.map(|setup| Arc::new(Replanner::new(*setup)) as Arc<dyn Replan>);
                    ctrl = Some(spec.build_with(replanner));
                    continue;
                }
                Ok(Frame::Step {
                    step,
                    now,
                    dt,
                    sensors,
                    inbox,
                    neighbours,
                }) if step == next && ctrl.is_some() => (step, now, dt, sensors, inbox, neighbours),
                Ok(Frame::Stop { reason }) if ctrl.is_none() && reason.starts_with("--id") => {
                    return Err(RobotError::Refused(reason));
                }
                Ok(Frame::Stop { reason }) => {
                    summary.reason = reason;
                    summary.dropped = link.dropped;
                    return Ok(summary);
                }
                // Forged, replayed, out of order, foreign, malformed:
                // dropped.
                _ => {
                    summary.rejected += 1;
                    continue;
                }
            };
        let Some(ctrl) = ctrl.as_mut() else {
            continue;
        };
        started = true;
        let outputs = ctrl.step(&Inputs {
            now,
            dt,
            sensors,
            inbox: &inbox,
            neighbours: &neighbours,
        });
        let status = ctrl.status();
        if let (Some(p), Some(b)) = (&cmd_vel, &ros_bridge) {
            let _ = p.put(ros::encode_twist(b.kind, outputs.cmd, now)).wait();
        }
        let reply = Frame::Reply {
            robot: id,
            step,
            outputs,
            status,
        };
        cmd.put(link.seal(&cmd_key, &reply))
            .wait()
            .map_err(|e| z("answer", e))?;
        let per_second = (1.0 / dt).round().max(1.0) as u64;
        if step.is_multiple_of(per_second) {
            let t = Telemetry {
                v: PROTOCOL_VERSION,
                robot: id,
                t: now,
                x: status.estimate.p.x,
                y: status.estimate.p.y,
                theta: status.estimate.theta,
                phase: status.phase,
            };
            let _ = telemetry.put(t.encode()).wait();
        }
        next = step + 1;
        summary.steps += 1;
    }
}
