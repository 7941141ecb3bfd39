//! Every Zenoh key expression swarmform uses, and nothing else names one.
//!
//! A run's keys all live under `swarm/<run>/`: one run's processes never
//! read another's, and a frame from another run is foreign.
//!
//! | key | from | to | payload |
//! |---|---|---|---|
//! | `swarm/<run>/robot/<id>/hello` | robot | world | [`crate::frame::Frame::Hello`], until the first step |
//! | `swarm/<run>/robot/<id>/sensors` | world | robot | [`crate::frame::Frame::Step`]: time, sensor readings, radio inbox |
//! | `swarm/<run>/robot/<id>/cmd` | robot | world | [`crate::frame::Frame::Reply`]: command, radio outbox, status |
//! | `swarm/<run>/robot/<id>/telemetry` | robot | anyone | [`crate::frame::Telemetry`] as JSON, once per simulated second |
//! | `swarm/<run>/control` | world | robots | [`crate::frame::Frame::Stop`] |
//! | `<namespace>/cmd_vel` | robot | ROS 2 | `geometry_msgs/msg/Twist` or `TwistStamped`, CDR |
//! | `<namespace>/odom` | ROS 2 | robot | `nav_msgs/msg/Odometry`, CDR |
//!
//! The radio's messages travel inside the step frames: the world is the
//! medium, so range, loss and latency stay physical.

/// Run ids are short and safe inside a key: letters, digits, `-` and `_`.
pub fn valid_run(run: &str) -> bool {
    !run.is_empty()
        && run.len() <= 64
        && run
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Where robot `id` says it is up.
pub fn hello(run: &str, id: u32) -> String {
    format!("swarm/{run}/robot/{id}/hello")
}

/// Every robot's hello.
pub fn hello_all(run: &str) -> String {
    format!("swarm/{run}/robot/*/hello")
}

/// Where the world sends robot `id` its step.
pub fn sensors(run: &str, id: u32) -> String {
    format!("swarm/{run}/robot/{id}/sensors")
}

/// Where robot `id` answers a step.
pub fn cmd(run: &str, id: u32) -> String {
    format!("swarm/{run}/robot/{id}/cmd")
}

/// Every robot's answers.
pub fn cmd_all(run: &str) -> String {
    format!("swarm/{run}/robot/*/cmd")
}

/// Where robot `id` reports its pose and phase.
pub fn telemetry(run: &str, id: u32) -> String {
    format!("swarm/{run}/robot/{id}/telemetry")
}

/// Every robot's telemetry.
pub fn telemetry_all(run: &str) -> String {
    format!("swarm/{run}/robot/*/telemetry")
}

/// Where the world tells every robot to stop.
pub fn control(run: &str) -> String {
    format!("swarm/{run}/control")
}

/// The robot id in a key `swarm/<run>/robot/<id>/...`, if it is one.
pub fn robot_of(key: &str) -> Option<u32> {
    let mut parts = key.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some("swarm"), Some(_), Some("robot"), Some(id)) => id.parse().ok(),
        _ => None,
    }
}

/// A ROS 2 topic as `zenoh-bridge-ros2dds` maps it: the topic name without
/// its leading slash, under the robot's namespace.
pub fn ros_topic(namespace: &str, topic: &str) -> String {
    let ns = namespace.trim_matches('/');
    if ns.is_empty() {
        topic.to_string()
    } else {
        format!("{ns}/{topic}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_back() {
        assert_eq!(robot_of(&cmd("r1", 17)), Some(17));
        assert_eq!(robot_of(&sensors("r1", 0)), Some(0));
        assert_eq!(robot_of(&control("r1")), None);
        assert_eq!(robot_of("swarm/r1/robot/x/cmd"), None);
        assert!(valid_run("paper-1_a"));
        assert!(!valid_run("a/b") && !valid_run("*") && !valid_run(""));
        assert_eq!(ros_topic("/tb3_0/", "cmd_vel"), "tb3_0/cmd_vel");
        assert_eq!(ros_topic("", "odom"), "odom");
    }
}
