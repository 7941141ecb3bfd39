//! Unit tests of a lattice robot's repeats, failure timeout and looking (rule S).

use super::local::way_clear;
use super::*;
use crate::behavior::DriveKind;
use crate::estimation::{EkfNoise, EstimatorKind};
use crate::Sensors;
use swarmform_core::{
    Channel, Envelope, LatticeCell, Message, News, Reached, ReplanRequest, RobotParams,
};

/// Robot 0 on the first of two cells, waiting for robot 1 to have left
/// the second, in a plan of `swarm` robots.
fn waiting_robot(swarm: u32) -> LatticeRobot {
    waiting_robot_planning(swarm, None)
}

/// [`waiting_robot`], handed `planner` to re-plan with.
fn waiting_robot_planning(swarm: u32, planner: Option<Arc<dyn Replan>>) -> LatticeRobot {
    let cfg = RobotConfig {
        id: 0,
        params: RobotParams::turtlebot3_burger(),
        initial: Pose::new(0.0, 0.0, 0.0),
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
    };
    let wait = Reached {
        robot: 1,
        index: 1,
        turned: false,
        left: false,
    };
    let plan = LatticeAssignment {
        path: vec![Vec2::new(0.0, 0.0), Vec2::new(0.25, 0.0)],
        after: vec![Vec::new(), vec![wait]],
        turn_after: vec![Vec::new(), Vec::new()],
        cell: 0.25,
        swarm,
        seen: Vec::new(),
    };
    LatticeRobot::with_replanner(cfg, plan, planner)
}

/// When it sends a REACHED, and when it gives up, over `until` seconds of
/// silence from the robot it waits for.
fn silence(r: &mut LatticeRobot, until: f64) -> (Vec<f64>, Option<f64>) {
    let (mut sent, mut gave_up) = (Vec::new(), None);
    let steps = (until / 0.02).round() as usize;
    for k in 0..=steps {
        let now = k as f64 * 0.02;
        let out = r.step(&Inputs {
            now,
            dt: 0.02,
            sensors: Sensors::default(),
            inbox: &[],
            neighbours: &[],
        });
        if !out.outbox.is_empty() {
            sent.push(now);
        }
        if gave_up.is_none() && r.status().phase == Phase::Blocked {
            gave_up = Some(now);
        }
    }
    (sent, gave_up)
}

#[test]
fn a_large_swarm_repeats_less_often_and_waits_as_many_repeats_before_giving_up() {
    assert_eq!(repeat_period(0), REPEAT_PERIOD_S);
    assert_eq!(repeat_period(36), REPEAT_PERIOD_S);
    assert_eq!(repeat_period(1024), 1024.0 / 72.0);
    for swarm in [0, 36, 144, 1024] {
        let mut r = waiting_robot(swarm);
        let period = repeat_period(swarm);
        assert_eq!(r.repeat_every(), period);
        assert_eq!(r.fail_timeout(), FAIL_TIMEOUT_S * period / REPEAT_PERIOD_S);
        let timeout = r.fail_timeout();
        let (sent, gave_up) = silence(&mut r, 1.5 * timeout);
        // Its first REACHED at once, then one a period.
        let gaps: Vec<f64> = sent.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(sent.first() == Some(&0.0), "{swarm}: {sent:?}");
        assert!(
            gaps.iter().all(|g| (g - period).abs() < 0.021),
            "{swarm}: gaps {gaps:?}, period {period}"
        );
        // It gives up once the robot it waits for has been silent for the
        // stretched timeout, not before.
        let t = gave_up.unwrap_or(f64::NAN);
        assert!(
            t > timeout && t < timeout + 0.05,
            "{swarm}: gave up at {t}, timeout {timeout}"
        );
    }
}

/// [`waiting_robot`] with rule S: robot 1 stands on the cell robot 0
/// waits to enter and is waited for at the cell beyond it.
fn looking_robot() -> LatticeRobot {
    let mut r = waiting_robot(36);
    let wait = r.plan.after[1][0];
    r.plan.seen = vec![swarmform_core::Sighting {
        at: 1,
        turn: false,
        wait,
        implied: 0,
        from: 0,
        route: vec![Vec2::new(0.25, 0.0), Vec2::new(0.47, 0.0)],
    }];
    r
}

/// Whether robot 0 comes to hold its next cell within two seconds, its
/// range sensor seeing `seen` (relative positions), never hearing robot 1.
fn enters_seeing(r: &mut LatticeRobot, seen: &[Vec2]) -> bool {
    let neighbours: Vec<Neighbour> = seen
        .iter()
        .map(|&rel_pos| Neighbour {
            rel_pos,
            vel: Vec2::ZERO,
        })
        .collect();
    (0..100).any(|k| {
        r.step(&Inputs {
            now: k as f64 * 0.02,
            dt: 0.02,
            sensors: Sensors::default(),
            inbox: &[],
            neighbours: &neighbours,
        });
        r.hold.may_enter(1)
    })
}

#[test]
fn a_robot_that_sees_the_way_empty_knows_the_robot_waited_for_went_through() {
    // Nobody seen: robot 1 has gone on.
    assert!(enters_seeing(&mut looking_robot(), &[]));
    // Robot 1 stands on the cell waited for, or beyond it, or a robot
    // stands in the next line of cells: none of them is on the way.
    assert!(enters_seeing(&mut looking_robot(), &[Vec2::new(0.5, 0.0)]));
    assert!(enters_seeing(
        &mut looking_robot(),
        &[Vec2::new(0.49, 0.02)]
    ));
    assert!(enters_seeing(
        &mut looking_robot(),
        &[Vec2::new(0.35, 0.25)]
    ));
    // A robot on the way, or within the last centimetres the sensor
    // looks at: it waits (and without a plan's sighting it always does).
    for on in [
        Vec2::new(0.25, 0.0),
        Vec2::new(0.4, 0.05),
        Vec2::new(0.46, 0.0),
    ] {
        assert!(!enters_seeing(&mut looking_robot(), &[on]), "{on:?}");
    }
    assert!(!enters_seeing(&mut waiting_robot(36), &[]));
}

#[test]
fn a_way_partly_out_of_reach_or_not_yet_known_to_be_entered_is_not_looked_at() {
    let here = Vec2::ZERO;
    let near = [Vec2::new(0.25, 0.0), Vec2::new(0.47, 0.0)];
    assert!(way_clear(&near, here, &[]));
    // The sensor would not see a robot near the far end.
    assert!(!way_clear(
        &[Vec2::new(0.25, 0.0), Vec2::new(0.75, 0.0)],
        here,
        &[]
    ));
    assert!(!way_clear(&near, Vec2::new(-0.03, 0.0), &[]));
    assert!(!way_clear(&near[..1], here, &[]));
    // Known only to have reached a point before the way the plan lists:
    // robot 1 may still be short of it, out of sight.
    let mut r = looking_robot();
    r.plan.seen[0].from = 1;
    r.plan.seen[0].route = vec![Vec2::new(0.5, 0.0), Vec2::new(0.72, 0.0)];
    assert!(!enters_seeing(&mut r, &[]));
}

/// One step of `r` at `now` with `inbox`; the messages it sends.
fn hear(r: &mut LatticeRobot, now: f64, inbox: &[Message]) -> Vec<Message> {
    let inbox: Vec<Envelope> = inbox
        .iter()
        .map(|m| Envelope {
            from: 9,
            channel: Channel::Local,
            msg: m.clone(),
        })
        .collect();
    let out = r.step(&Inputs {
        now,
        dt: 0.02,
        sensors: Sensors::default(),
        inbox: &inbox,
        neighbours: &[],
    });
    out.outbox.into_iter().map(|(_, m)| m).collect()
}

#[test]
fn on_a_local_radio_news_travels_on_with_the_robots_that_heard_it() {
    let reached = |robot, index| Message::Reached {
        robot,
        index,
        repeat: false,
        stuck: false,
        turned: true,
        left: false,
        epoch: 0,
    };
    let news = |epoch, robot, index| {
        Message::News(Arc::new(News {
            epoch,
            of: vec![Reached {
                robot,
                index,
                turned: false,
                left: false,
            }],
        }))
    };
    let local = |mut r: LatticeRobot| {
        r.cfg.radio_range = Some(0.5);
        r
    };
    // It hears of robot 5, which it never waits for, and repeats that in
    // a NEWS with its REACHED; with a global channel it repeats nothing.
    let mut r = local(waiting_robot(36));
    hear(&mut r, 0.0, &[reached(5, 3)]);
    let sent = hear(&mut r, 0.6, &[]);
    let told: Vec<_> = sent
        .iter()
        .filter_map(|m| match m {
            Message::News(n) => Some(n.of.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(told.len(), 1, "{sent:?}");
    assert_eq!(
        (told[0][0].robot, told[0][0].index, told[0][0].turned),
        (5, 3, true)
    );
    let mut g = waiting_robot(36);
    hear(&mut g, 0.0, &[reached(5, 3)]);
    assert!(!hear(&mut g, 0.6, &[])
        .iter()
        .any(|m| matches!(m, Message::News(_))));
    // NEWS of the robot it waits for lets it in, as a REACHED would; news
    // of another plan does not.
    let mut r = local(waiting_robot(36));
    hear(&mut r, 0.0, &[news(1, 1, 1)]);
    assert!(!r.hold.may_enter(1));
    hear(&mut r, 0.02, &[news(0, 1, 0)]);
    assert!(!r.hold.may_enter(1));
    hear(&mut r, 0.04, &[news(0, 1, 1)]);
    assert!(r.hold.may_enter(1));
}

#[test]
fn a_crashed_robot_put_ahead_where_a_robot_beside_it_sees_none_is_dropped() {
    use super::replan::seen_ahead;
    let cell = 0.25;
    // Seed 129 of three random crashes: robot 26 stands 0.124 m from the
    // point where robot 33's entry conditions put crashed robot 32, and
    // sees robot 32 0.125 m short of it, not on it.
    let point = (-69, -2500);
    let here = Vec2::new(-0.069, -2.376);
    let sees = vec![Vec2::new(-0.079, -2.625), Vec2::new(0.174, -2.376)];
    assert!(seen_ahead(vec![point], &[(here, sees.clone())], cell).is_empty());
    // Seeing a robot on the point, it keeps it.
    let on_it = vec![Vec2::new(-0.072, -2.49)];
    assert_eq!(seen_ahead(vec![point], &[(here, on_it)], cell), vec![point]);
    // Too far to see all round it (a cell beyond it is out of reach), or
    // with nobody near it, the point stays.
    let far = Vec2::new(0.173, -2.625);
    assert_eq!(seen_ahead(vec![point], &[(far, sees)], cell), vec![point]);
    assert_eq!(seen_ahead(vec![point], &[], cell), vec![point]);
}

#[test]
fn a_point_a_crashed_robot_may_stand_on_is_kept_where_no_robot_stands_within_a_cell() {
    use super::replan::unseen;
    let cell = 0.25;
    // Seed 158 of three random crashes: robot 13 was last heard leaving
    // its cell at y = -0.25 for the one at 0, and stands 2 cm up the leg.
    // Robot 7 stands on the cell at 0, sees it, and is within a cell of
    // every point of the leg: it would see a robot on any of them, so
    // none is kept (where it sees robot 13 is reported as seen).
    let leg: Vec<Vec2> = (0..=25)
        .map(|k| Vec2::new(-0.319, -0.25 + 0.01 * f64::from(k)))
        .collect();
    let robot_7 = (Vec2::new(-0.319, 0.0), vec![Vec2::new(-0.319, -0.23)]);
    assert!(unseen(leg.clone(), &[robot_7], cell).is_empty());
    // From a cell and a half away, the far end of the leg is out of reach.
    let farther = (Vec2::new(-0.319, 0.125), Vec::new());
    let kept = unseen(leg.clone(), &[farther], cell);
    assert_eq!(kept.len(), 13, "{kept:?}");
    assert!(kept.iter().all(|&(_, y)| y < -120));
    // With nobody near it, all of it.
    assert_eq!(unseen(leg, &[], cell).len(), 26);
}

/// A lattice of 0.25 m cells that never plans: enough for a robot to
/// stop and report.
#[derive(Debug)]
struct Grid;

impl Replan for Grid {
    fn cell_of(&self, p: Vec2) -> LatticeCell {
        ((p.x / 0.25).round() as i32, (p.y / 0.25).round() as i32)
    }
    fn centre(&self, (i, j): LatticeCell) -> Vec2 {
        Vec2::new(f64::from(i), f64::from(j)) * 0.25
    }
    fn replan(&self, _: &ReplanRequest) -> Result<Arc<Vec<LatticeAssignment>>, String> {
        Err("no plan in this test".into())
    }
    fn first_path(&self, _: RobotId) -> Vec<Vec2> {
        Vec::new()
    }
}

#[test]
fn a_robot_that_gave_up_held_short_says_it_stays_when_the_swarm_stops() {
    // Seed 4 of paper-faults.toml with TSWAP's paths and a 5 s stop
    // timeout: robots 12 and 24 gave up held short (G2) before the swarm
    // stopped for a second crash; they never reported, and the other 33
    // waited for their reports until max_time.
    let mut r = waiting_robot_planning(3, Some(Arc::new(Grid)));
    r.stuck = true;
    let mut robot_1 = agree::Agreement::new(1, 3);
    robot_1.take_for_crashed(&[2]);
    let news = Message::Halted(Arc::new(robot_1.announce(None)));
    let mut sent = hear(&mut r, 0.02, &[news]);
    sent.extend(hear(&mut r, 0.04, &[]));
    let report = sent.iter().find_map(|m| match m {
        Message::Halted(h) if h.stopped => Some(h.clone()),
        _ => None,
    });
    let report = report.expect("a report for the new set");
    assert_eq!(report.failed, vec![2]);
    assert!(report.stays, "{report:?}");
    // It says where it stands, an obstacle to the new plan.
    assert_eq!(report.pose, Some([0, 0, 0]));
    assert_eq!(r.status().phase, Phase::Blocked);
}

#[test]
fn driving_a_new_plan_a_robot_off_its_line_is_not_held_by_one_standing_on_the_next() {
    // Seed 4 of paper-faults.toml with TSWAP's paths and a 5 s stop
    // timeout: robot 12, driving a new plan up its column 4.5 cm off its
    // line (3 cm of it its estimate's error), saw robot 34, standing on the
    // next column 0.227 m from its line, 0.18 m to its side: within the
    // 0.19 m a robot standing counts as on the line after a crash. It kept
    // its follow gap from it, was held there for good and gave up.
    let goal_beside = |off_line: f64, standing_at: Vec2| {
        let mut r = waiting_robot(3);
        r.rp.agree.take_for_crashed(&[2]);
        r.rp.agree.adopt();
        assert!(r.rp.epoch() > 0);
        r.estimate.p = Vec2::new(0.0, off_line);
        let n = Neighbour {
            rel_pos: standing_at - r.estimate.p,
            vel: Vec2::default(),
        };
        r.goal(Vec2::new(0.25, 0.0), Vec2::new(1.0, 0.0), &[n])
    };
    let next_line = Vec2::new(0.3, -0.227);
    let far_end = |g: Vec2| (g.x - 0.25).abs() < 1e-9;
    assert!(far_end(goal_beside(0.0, next_line)));
    assert!(
        far_end(goal_beside(-0.045, next_line)),
        "held short of the next line"
    );
    // One standing 0.15 m from its line, as a crashed robot between two
    // lines may, still holds it short, wherever it drives.
    let between = Vec2::new(0.3, -0.15);
    assert!(!far_end(goal_beside(0.0, between)));
    assert!(!far_end(goal_beside(0.03, between)));
}

#[test]
fn a_robot_held_short_gives_up_though_it_creeps_and_one_on_its_way_never() {
    // When it gives up, between two cells, standing at `at(t)` for `secs`.
    let gives_up = |at: &dyn Fn(f64) -> f64, secs: f64| {
        let mut r = waiting_robot(3);
        r.parked = false;
        let steps = (secs / 0.02).round() as usize;
        (0..=steps).find_map(|k| {
            let now = k as f64 * 0.02;
            r.estimate.p = Vec2::new(0.05 + at(now), 0.0);
            r.give_up_if_held_for_good(now);
            r.stuck.then_some(now)
        })
    };
    let limit = HELD_GIVE_UP_TIMEOUTS * FAIL_TIMEOUT_S;
    let standing = gives_up(&|_| 0.0, 2.0 * limit).expect("standing, it gives up");
    assert!((standing - limit).abs() < 0.05, "{standing}");
    // A centimetre in ten seconds: with a centimetre's mark it was on its
    // way again every ten seconds, for good.
    let creeping = gives_up(&|t| 0.001 * t, 2.0 * limit).expect("creeping, it gives up");
    assert!((creeping - limit).abs() < 0.05, "{creeping}");
    // Held short after 10 s on its way, its estimate wandering 2 cm on in
    // the 20 s after: a mark 5 cm apart, set before it stopped, was passed
    // (robot 33 of lattice.toml on a local radio, seed 72).
    let stopped = |t: f64| 0.1 * t.min(10.0) + 0.001 * (t - 10.0).clamp(0.0, 20.0);
    let after_stop = gives_up(&stopped, 3.0 * limit).expect("stopped, it gives up");
    assert!((after_stop - 10.0 - limit).abs() < 1.0, "{after_stop}");
    // A centimetre a second is slow, but on its way.
    assert_eq!(gives_up(&|t| 0.01 * t, 4.0 * limit), None);
}

/// A lattice like [`Grid`] that keeps every request it is asked to plan.
#[derive(Debug, Default)]
struct Asked(std::sync::Mutex<Vec<ReplanRequest>>);

impl Replan for Asked {
    fn cell_of(&self, p: Vec2) -> LatticeCell {
        Grid.cell_of(p)
    }
    fn centre(&self, c: LatticeCell) -> Vec2 {
        Grid.centre(c)
    }
    fn replan(&self, request: &ReplanRequest) -> Result<Arc<Vec<LatticeAssignment>>, String> {
        if let Ok(mut asked) = self.0.lock() {
            asked.push(request.clone());
        }
        Err("kept, not planned".into())
    }
    fn first_path(&self, _: RobotId) -> Vec<Vec2> {
        Vec::new()
    }
}

#[test]
fn a_robot_that_stays_where_another_made_room_from_is_an_obstacle_to_the_new_plan() {
    // Seed 259 of three random crashes, on the build of the morning of
    // 2026-12-24: robot 26 backed off cell (3, -5) to make room, then
    // stood there again for good. The robots that plan take what is seen
    // near where a robot made room from for that robot, and so dropped
    // robot 26, and the new plan sent robot 32 into it. Here robot 1 made
    // room from (0.25, 0) and robot 2 stays there; robot 3 crashed.
    let asked = Arc::new(Asked::default());
    let mut r = waiting_robot_planning(4, Some(asked.clone()));
    let report = |me: u32, report: agree::Report| {
        let mut a = agree::Agreement::new(me, 4);
        a.take_for_crashed(&[3]);
        Message::Halted(Arc::new(a.report(report).expect("a round")))
    };
    let made_room = agree::Report {
        cell: (2, 0),
        seen: vec![(252, 1)],
        left: Some((250, 0)),
        ..Default::default()
    };
    let stays = agree::Report {
        cell: (1, 0),
        seen: vec![(252, 1)],
        stays: true,
        pose: Some([252, 1, 0]),
        ..Default::default()
    };
    let inbox = [report(1, made_room), report(2, stays)];
    hear(&mut r, 0.02, &inbox);
    for k in 2..20 {
        hear(&mut r, 0.02 * f64::from(k), &inbox);
    }
    let asked = asked.0.lock().unwrap();
    let request = asked.first().expect("a re-plan");
    assert_eq!(
        request.robots.iter().map(|r| r.robot).collect::<Vec<_>>(),
        vec![0, 1]
    );
    assert!(request.others.contains(&(252, 1)), "{request:?}");
}
