//! Unit tests of the row protocol: the paper's rules one at a time.

use super::*;
use crate::behavior::DriveKind;
use crate::estimation::{EkfNoise, EstimatorKind};
use crate::Sensors;
use swarmform_core::{Envelope, Member, RobotParams, Side, Vec2};

fn cfg(id: RobotId, at: Vec2) -> RobotConfig {
    RobotConfig {
        id,
        params: RobotParams::turtlebot3_burger(),
        initial: Pose::new(at.x, at.y, 0.0),
        estimator: EstimatorKind::Odometry,
        alpha: 0.7,
        noise: EkfNoise {
            gps_sigma: 0.05,
            k1: 0.0,
            k2: 0.0,
            floor: 0.0,
        },
        initial_sigma: 0.01,
        epsilon: 0.05,
        drive: DriveKind::Axis,
        radio_range: None,
        settle_fixes: 0,
    }
}

fn plan(row: u32, target: Vec2, route: Vec<Vec2>, is_last: bool, row_size: usize) -> RowAssignment {
    RowAssignment {
        row,
        side: Side::of_row(row),
        row_size,
        target: 0,
        target_pos: target,
        all_targets: vec![target],
        cell: 0.25,
        slot: 0,
        is_last,
        route,
        leader_target: None,
        staging: Vec::new(),
        staging_delays: Vec::new(),
        roster: roster(&[row; 16]).into(),
    }
}

/// A roster with robot `j` in row `rows[j]`, every one planned to target 0.
fn roster(rows: &[u32]) -> Vec<Member> {
    rows.iter()
        .map(|&row| Member {
            row,
            target: 0,
            stages: false,
            is_last: false,
            slot: 0,
            start: Vec2::new(0.0, 0.0),
        })
        .collect()
}

fn step(r: &mut RowRobot, now: f64, inbox: &[Envelope]) -> Outputs {
    r.step(&Inputs {
        now,
        dt: 0.02,
        sensors: Sensors::default(),
        inbox,
        neighbours: &[],
    })
}

/// The kinds of the event messages sent (heartbeats left out).
fn kinds(o: &Outputs) -> Vec<&'static str> {
    o.outbox
        .iter()
        .map(|(_, m)| m.kind())
        .filter(|&k| k != "HEARTBEAT")
        .collect()
}

fn env(msg: Message) -> Envelope {
    Envelope {
        from: 99,
        channel: Channel::Global,
        msg,
    }
}

#[test]
fn failure_timeout_grows_with_loss_from_its_floor() {
    assert_eq!(fail_timeout(0.0), FAIL_TIMEOUT_MIN_S);
    assert_eq!(fail_timeout(-1.0), FAIL_TIMEOUT_MIN_S);
    // 0.5^31 < 1e-9 <= 0.5^30: 31 periods.
    assert_eq!(fail_timeout(0.5), 15.5);
    let mut last = 0.0;
    for k in 0..=100 {
        let t = fail_timeout(k as f64 / 100.0);
        assert!(t >= last && t.is_finite(), "{k}: {t}");
        last = t;
    }
}

#[test]
fn loss_consensus_step_meets_the_papers_condition() {
    // Every robot may hear all n - 1 others and folds in its own
    // measurement as one more neighbour.
    for n in [1, 2, 36, 1000] {
        let mut p = plan(1, Vec2::new(0.0, 0.0), Vec::new(), false, 1);
        p.roster = vec![
            Member {
                row: 1,
                target: 0,
                stages: false,
                is_last: false,
                slot: 0,
                start: Vec2::new(0.0, 0.0),
            };
            n
        ]
        .into();
        let r = RowRobot::new(cfg(0, Vec2::new(0.0, 0.0)), p);
        assert!(crate::consensus::step_size_is_stable(r.consensus_eps(), n));
    }
}

#[test]
fn phase0_robot_announces_and_is_done() {
    let p = Vec2::new(1.0, 1.0);
    let mut r = RowRobot::new(cfg(0, p), plan(1, p, Vec::new(), false, 6));
    let o = step(&mut r, 0.0, &[]);
    assert_eq!(kinds(&o), ["OCCUPIED", "ROW_ROBOT_DONE"]);
    assert_eq!(r.status().phase, Phase::Done);
    assert_eq!(o.cmd, Twist::default());
}

#[test]
fn row_three_waits_for_row_moving_of_row_one() {
    let p = Vec2::new(0.0, 0.0);
    let far = Vec2::new(5.0, 0.0);
    let mut r = RowRobot::new(
        cfg(12, p),
        plan(3, far, vec![Vec2::new(2.0, 0.0)], false, 6),
    );
    for k in 0..100 {
        let o = step(&mut r, k as f64 * 0.02, &[]);
        assert_eq!(o.cmd, Twist::default());
        assert_eq!(r.status().phase, Phase::Waiting);
    }
    // ROW_MOVING of row 2 is not for row 3.
    step(&mut r, 2.0, &[env(Message::RowMoving { row: 2 })]);
    step(&mut r, 2.02, &[]);
    assert_eq!(r.status().phase, Phase::Waiting);
    step(&mut r, 2.04, &[env(Message::RowMoving { row: 1 })]);
    // Slot 0: it aligns with its first leg, then leaves within the allowance.
    let mut t = 2.06;
    while r.status().phase == Phase::Waiting && t < 2.04 + ALIGN_ALLOWANCE_S + 0.1 {
        step(&mut r, t, &[]);
        t += 0.02;
    }
    assert_eq!(r.status().phase, Phase::ToStart);
    assert!(t >= 2.04 + ALIGN_ALLOWANCE_S - 1e-9);
}

#[test]
fn last_robot_sends_row_moving_once_the_row_is_done_rechecking_each_second() {
    let p = Vec2::new(1.0, 1.0);
    let mut r = RowRobot::new(cfg(5, p), plan(1, p, Vec::new(), true, 3));
    // Done at once (Phase 0): one of three.
    let o = step(&mut r, 0.0, &[]);
    assert!(!kinds(&o).contains(&"ROW_MOVING"));
    let done = |robot| env(Message::RowRobotDone { row: 1, robot });
    let o = step(&mut r, 0.5, &[done(3)]);
    assert!(kinds(&o).is_empty());
    // The third arrives at 0.6 s; the next check is at 1.0 s.
    let o = step(&mut r, 0.6, &[done(4)]);
    assert!(kinds(&o).is_empty(), "checked before its period");
    let o = step(&mut r, 1.0, &[]);
    assert_eq!(kinds(&o), ["ROW_MOVING"]);
    let o = step(&mut r, 2.0, &[]);
    assert!(kinds(&o).is_empty(), "ROW_MOVING twice");
}

#[test]
fn arrival_order_sets_the_staggered_delay() {
    // Already at its starting point: arrives at once, after hearing two
    // row-mates arrive, so o = 2 and it waits 1 + 3 * 2 = 7 s.
    let p = Vec2::new(0.0, 0.0);
    let target = Vec2::new(-1.0, 0.0);
    let mut r = RowRobot::new(cfg(1, p), plan(1, target, vec![p], false, 6));
    let at = |robot| env(Message::AtStart { row: 1, robot });
    step(&mut r, 0.0, &[at(2), at(3)]);
    let mut t = 0.02;
    let mut arrived_at = None;
    let mut claimed_at = None;
    while t < 20.0 && claimed_at.is_none() {
        let o = step(&mut r, t, &[]);
        if kinds(&o).contains(&"AT_START") {
            arrived_at = Some(t);
        }
        if kinds(&o).contains(&"CLAIM") {
            claimed_at = Some(t);
        }
        t += 0.02;
    }
    let (a, c) = (arrived_at.unwrap(), claimed_at.unwrap());
    assert!((c - a - 7.0).abs() < 0.03, "delay {}", c - a);
    assert_eq!(r.status().phase, Phase::ToTarget);
}

/// A plan for robot `me` of a one-row roster of `n`, far from its target.
fn swarm_plan(n: usize) -> RowAssignment {
    let mut p = plan(3, Vec2::new(5.0, 0.0), vec![Vec2::new(2.0, 0.0)], false, n);
    p.roster = roster(&vec![3; n]).into();
    p
}

fn heartbeats(o: &Outputs) -> Vec<std::sync::Arc<Heartbeat>> {
    (o.outbox.iter())
        .filter_map(|(_, m)| match m {
            Message::Heartbeat(hb) => Some(hb.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn a_large_swarm_stretches_its_heartbeat_and_gossips_in_a_moving_window() {
    assert_eq!(heartbeat_period(1), HEARTBEAT_PERIOD_S);
    assert_eq!(heartbeat_period(36), HEARTBEAT_PERIOD_S);
    assert_eq!(heartbeat_period(72), 2.0 * HEARTBEAT_PERIOD_S);
    let n = 300;
    let period = heartbeat_period(n);
    assert_eq!(period, 300.0 / SWARM_HEARTBEATS_PER_S);
    let mut r = RowRobot::new(cfg(5, Vec2::new(0.0, 0.0)), swarm_plan(n));
    let mut sent = Vec::new();
    for k in 0..2000 {
        let now = k as f64 * 0.02;
        sent.extend(
            heartbeats(&step(&mut r, now, &[]))
                .into_iter()
                .map(|hb| (now, hb)),
        );
    }
    // It waits all along, so only periodic heartbeats go out.
    assert!(sent.len() >= 10, "{} heartbeats", sent.len());
    for w in sent.windows(2) {
        let gap = w[1].0 - w[0].0;
        assert!((gap - period).abs() < 0.021, "{gap} s between heartbeats");
    }
    // Each names a window of GOSSIP_WINDOW robots; five in a row name all.
    let windows = n.div_ceil(GOSSIP_WINDOW);
    for run in sent.windows(windows) {
        let mut named = vec![false; n];
        for (_, hb) in run {
            assert_eq!(hb.heard.len(), GOSSIP_WINDOW);
            for (k, &g) in hb.heard.iter().enumerate() {
                let j = (hb.heard_from as usize + k) % n;
                named[j] = true;
                if j == 5 {
                    assert_eq!(g, hb.seq + 1, "its own entry is its newest number");
                }
            }
        }
        assert!(
            named.iter().all(|&b| b),
            "a robot left out of {windows} heartbeats"
        );
    }
}

#[test]
fn gossip_in_a_window_vouches_for_the_robots_it_names_only() {
    // Robot 0 of 300 hears only robot 7, whose heartbeats carry news of
    // robots 128 to 191 alone: after the stretched warm-up and timeout,
    // every other robot is declared failed, and nobody before the warm-up.
    let n = 300;
    let mut r = RowRobot::new(cfg(0, Vec2::new(0.0, 0.0)), swarm_plan(n));
    let stretch = heartbeat_period(n) / HEARTBEAT_PERIOD_S;
    let mut seq = 0u32;
    let mut next = 0.0;
    for k in 0..15000 {
        let now = k as f64 * 0.02;
        let mut inbox = Vec::new();
        if now >= next {
            next += heartbeat_period(n);
            seq += 1;
            inbox.push(Envelope {
                from: 7,
                channel: Channel::Global,
                msg: Message::Heartbeat(std::sync::Arc::new(Heartbeat {
                    robot: 7,
                    seq,
                    progress: Progress::Waiting,
                    target: Some(0),
                    pos: Vec2::new(0.0, 1.0),
                    staged: None,
                    row_moving: false,
                    settled: false,
                    failed: Vec::new(),
                    heard: vec![seq + 1; GOSSIP_WINDOW],
                    heard_from: 128,
                    loss: 0.0,
                })),
            });
        }
        step(&mut r, now, &inbox);
        if now < DETECTOR_WARMUP_S * stretch {
            assert_eq!(r.status().known_failed, 0, "declared at {now} s");
        }
    }
    // All but itself, robot 7 and the window.
    assert_eq!(r.status().known_failed, (n - 2 - GOSSIP_WINDOW) as u32);
}
