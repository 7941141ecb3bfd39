//! `swarmform bench orca-circle`: RVO2's circle example under our ORCA,
//! with point agents (`--holonomic`, RVO2's model) or with differential-drive
//! robots (footprints, acceleration limits, NH-ORCA tracking).

use crate::bench::{CircleArgs, OrcaMode};
use anyhow::Context;
use std::io::Write;
use std::time::Instant;
use swarmform_control::avoid::diff_drive::track_within;
use swarmform_control::avoid::orca::{Mode, OrcaParams};
use swarmform_core::{Pose, RobotParams, Vec2};
use swarmform_crowd::{circle as circle_layout, in_team, preferred, Crowd, NeighbourParams};
use swarmform_sim::body::{Body, Slip};
use swarmform_sim::collision::{footprints_touch, near_pairs};

/// Radius of an agent, m (the Burger's avoidance disk).
const RADIUS: f64 = 0.105;
/// Step, s.
const DT: f64 = 0.1;
/// Arrival tolerance, m.
const GOAL_TOL: f64 = 0.05;
/// Tracking-error allowance of the differential-drive robots, m (NH-ORCA's
/// E): the disk ORCA plans with is inflated by it.
const TRACKING_E: f64 = 0.03;

/// What `bench orca-circle --json` prints.
#[derive(serde::Serialize)]
struct CircleReport {
    agents: usize,
    model: &'static str,
    mode: OrcaMode,
    threads: usize,
    median_step_ms: f64,
    per_agent_us: f64,
    steps_to_goal: Option<usize>,
    steps: usize,
    min_pair_distance_m: Option<f64>,
    overlap_steps: usize,
    contacts: u64,
    lp3_agent_steps: u64,
    arrived: usize,
}

struct Report {
    step_s: Vec<f64>,
    steps_to_goal: Option<usize>,
    min_pair: f64,
    overlap_steps: usize,
    contacts: u64,
    lp3: u64,
    steps: usize,
    /// Agents within the tolerance of their goals after the last step.
    arrived: usize,
}

/// Runs the benchmark and prints its report.
pub fn circle(a: &CircleArgs) -> anyhow::Result<()> {
    let n = a.agents.max(2);
    let burger = RobotParams::turtlebot3_burger();
    let (pos, goals) = circle_layout(n);
    let orca = OrcaParams {
        time_horizon: 5.0,
        dt: DT,
        max_speed: burger.v_max,
        min_time_horizon: (a.mode == OrcaMode::Safe).then_some(DT),
    };
    let nb = NeighbourParams {
        neighbor_dist: 1.5,
        max_neighbors: 10,
        mode: if a.mode == OrcaMode::Rvo2 {
            Mode::Rvo2
        } else {
            Mode::Safe
        },
    };
    // Spinning team threads must each have a core of their own.
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let threads = a.threads.unwrap_or(1).clamp(1, cores);
    let radius = if a.holonomic {
        RADIUS
    } else {
        RADIUS + TRACKING_E
    };
    let crowd = Crowd::new(pos.clone(), radius, orca, nb);
    // Differential-drive bodies, facing their goals.
    let mut bodies: Vec<Body> = pos
        .iter()
        .zip(&goals)
        .map(|(&p, &g)| Body::at(Pose::new(p.x, p.y, (g - p).angle())))
        .collect();
    let limit = a
        .steps
        .unwrap_or(((4.0 * crowd_radius(n) / burger.v_max) / DT) as usize + 20_000);
    let mut rep = Report {
        step_s: Vec::new(),
        steps_to_goal: None,
        min_pair: f64::INFINITY,
        overlap_steps: 0,
        contacts: 0,
        lp3: 0,
        steps: 0,
        arrived: 0,
    };
    let (mut cells, mut pairs) = (swarmform_sim::spatial::CellHash::default(), Vec::new());
    let mut touching: Vec<(u32, u32)> = Vec::new();
    let mut rng = swarmform_sim::rng::stream(1, 0, swarmform_sim::rng::Purpose::Slip);
    let mut trace = match &a.trace {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path)
                .with_context(|| format!("cannot write {}", path.display()))?,
        )),
        None => None,
    };
    // The velocities of each step are split among a team of threads that
    // spin between steps (a wake-up costs a quarter of a 1,000-agent step).
    let (crowd, looped) = in_team(crowd, threads, |tc| -> anyhow::Result<()> {
        for step in 0..limit {
            let mut crowd = tc.crowd();
            for (i, g) in goals.iter().enumerate() {
                let mut p = preferred(crowd.pos[i], *g, burger.v_max, DT);
                if !a.holonomic {
                    p = arrival_limited(p, crowd.pos[i].dist(*g));
                }
                // Safe mode breaks symmetric standoffs with a right-hand rule:
                // the preferred velocity leans KEEP_RIGHT rad to the right.
                crowd.pref[i] = if a.mode == OrcaMode::Safe {
                    rotate(p, -KEEP_RIGHT)
                } else {
                    p
                };
            }
            drop(crowd);
            let t0 = Instant::now();
            if a.holonomic {
                tc.step();
            } else {
                let out = tc.new_velocities();
                let mut crowd = tc.crowd();
                for (i, nv) in out.into_iter().enumerate() {
                    rep.lp3 += nv.relaxed as u64;
                    let cmd = track_within(
                        nv.v,
                        bodies[i].pose.theta,
                        TRACKING_E,
                        0.2,
                        burger.v_max,
                        burger.w_max,
                    );
                    bodies[i].actuate(cmd, &burger, DT, Slip { k1: 0.0, k2: 0.0 }, &mut rng);
                    crowd.pos[i] = bodies[i].pose.p;
                    crowd.vel[i] = Vec2::from_angle(bodies[i].pose.theta) * bodies[i].v;
                }
            }
            rep.step_s.push(t0.elapsed().as_secs_f64());
            rep.steps = step + 1;
            let crowd = tc.crowd();
            if let Some(t) = trace.as_mut() {
                let xy: Vec<[f64; 2]> = crowd.pos.iter().map(|p| [p.x, p.y]).collect();
                serde_json::to_writer(&mut *t, &xy)?;
                t.write_all(b"\n")?;
            }
            // Closest pair and overlaps, over all pairs within reach.
            near_pairs(&crowd.pos, 0.5, &mut cells, &mut pairs);
            let mut now_touching = Vec::new();
            let mut overlap = false;
            for &(i, j) in &pairs {
                let d = crowd.pos[i as usize].dist(crowd.pos[j as usize]);
                rep.min_pair = rep.min_pair.min(d);
                if a.holonomic {
                    overlap |= d < 2.0 * RADIUS - 1e-9;
                } else if footprints_touch(
                    bodies[i as usize].pose,
                    bodies[j as usize].pose,
                    burger.footprint,
                ) {
                    overlap = true;
                    now_touching.push((i, j));
                    if touching.binary_search(&(i, j)).is_err() {
                        rep.contacts += 1;
                    }
                }
            }
            touching = now_touching;
            rep.overlap_steps += overlap as usize;
            rep.arrived = (0..n)
                .filter(|&i| crowd.pos[i].dist(goals[i]) <= GOAL_TOL)
                .count();
            if rep.arrived == n && rep.steps_to_goal.is_none() {
                rep.steps_to_goal = Some(step + 1);
                if a.steps.is_none() {
                    break;
                }
            }
        }
        Ok(())
    });
    looped?;
    if let Some(mut t) = trace {
        t.flush()?;
    }
    if a.holonomic {
        rep.lp3 = crowd.lp3_agent_steps;
    }
    let mut s = rep.step_s.clone();
    s.sort_by(f64::total_cmp);
    let median = s[s.len() / 2];
    let per_agent_us = median / n as f64 * 1e6;
    let goal = rep
        .steps_to_goal
        .map_or("null".to_string(), |v| v.to_string());
    if a.json {
        let report = CircleReport {
            agents: n,
            model: if a.holonomic {
                "holonomic"
            } else {
                "diff-drive"
            },
            mode: a.mode,
            threads,
            median_step_ms: median * 1e3,
            per_agent_us,
            steps_to_goal: rep.steps_to_goal,
            steps: rep.steps,
            // Null when no pair ever came within the checked reach (JSON
            // has no infinity).
            min_pair_distance_m: rep.min_pair.is_finite().then_some(rep.min_pair),
            overlap_steps: rep.overlap_steps,
            contacts: rep.contacts,
            lp3_agent_steps: rep.lp3,
            arrived: rep.arrived,
        };
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{n} {} agents ({} mode, {} thread(s)): median step {:.3} ms, {per_agent_us:.3} us per agent-step; steps to goal {goal} of {} ({} of {n} arrived); min pair distance {:.4} m ({}); {} steps with overlap; {} footprint contacts; {} LP3 fallbacks",
            if a.holonomic { "holonomic" } else { "differential-drive" },
            if a.mode == OrcaMode::Rvo2 { "rvo2" } else { "safe" },
            threads,
            median * 1e3,
            rep.steps,
            rep.arrived,
            rep.min_pair,
            if a.holonomic { "contact below 0.21 m" } else { "footprints decide contact" },
            rep.overlap_steps,
            rep.contacts,
            rep.lp3
        );
    }
    Ok(())
}

/// Lean of the preferred velocity in safe mode, rad (ours).
const KEEP_RIGHT: f64 = 0.1;

/// Time constant of a differential-drive robot's final approach, s (ours):
/// within `ARRIVAL_S * v_max` of its goal a robot's preferred speed is
/// `distance / ARRIVAL_S`. At full speed a unicycle cannot turn inside its
/// turning circle (`v / w_max`, 7.7 cm for the Burger), so a goal that ends
/// up beside it, inside that circle, is circled instead of reached: 38 of
/// the 1,000-robot circle did that before the approach slowed.
const ARRIVAL_S: f64 = 1.0;

/// `pref` slowed to at most `dist / ARRIVAL_S`.
fn arrival_limited(pref: Vec2, dist: f64) -> Vec2 {
    let speed = pref.norm();
    if speed <= dist / ARRIVAL_S || speed == 0.0 {
        pref
    } else {
        pref * (dist / ARRIVAL_S / speed)
    }
}

fn rotate(v: Vec2, a: f64) -> Vec2 {
    let (s, c) = a.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn crowd_radius(n: usize) -> f64 {
    (0.4 * n as f64 / std::f64::consts::TAU).max(10.0)
}

/// One crowd state, as `scripts/check_rvo2.py` writes it.
#[derive(serde::Deserialize)]
struct CrowdState {
    dt: f64,
    neighbor_dist: f64,
    max_neighbors: usize,
    time_horizon: f64,
    radius: f64,
    max_speed: f64,
    /// `[px, py, vx, vy, pref_x, pref_y]` per agent.
    agents: Vec<[f64; 6]>,
}

/// `swarmform orca-velocities`: JSON lines in, JSON lines out.
pub fn velocities_from_stdin() -> anyhow::Result<()> {
    use std::io::{BufRead, Write};
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout());
    for (k, line) in stdin.lock().lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let st: CrowdState = serde_json::from_str(&line)
            .map_err(|e| crate::BadInput(format!("stdin line {}: {e}", k + 1)))?;
        let orca = OrcaParams {
            time_horizon: st.time_horizon,
            dt: st.dt,
            max_speed: st.max_speed,
            min_time_horizon: None,
        };
        let nb = NeighbourParams {
            neighbor_dist: st.neighbor_dist,
            max_neighbors: st.max_neighbors,
            mode: Mode::Rvo2,
        };
        let pos = st.agents.iter().map(|a| Vec2::new(a[0], a[1])).collect();
        let mut c = Crowd::new(pos, st.radius, orca, nb);
        for (i, a) in st.agents.iter().enumerate() {
            c.vel[i] = Vec2::new(a[2], a[3]);
            c.pref[i] = Vec2::new(a[4], a[5]);
        }
        // [vx, vy, 1 if the 3D program relaxed the constraints else 0]
        let v: Vec<[f64; 3]> = c
            .new_velocities()
            .into_iter()
            .map(|nv| [nv.v.x, nv.v.y, nv.relaxed as u8 as f64])
            .collect();
        serde_json::to_writer(&mut out, &v)?;
        out.write_all(b"\n")?;
    }
    out.flush()?;
    Ok(())
}
