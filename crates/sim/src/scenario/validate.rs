//! The second layer: raw values checked for units and ranges, and turned
//! into a [`Scenario`]; faults and shapes resolved.

use super::faults::fault_of;
use super::shapes::{full_rectangle_width, shape_of};
use super::*;

/// GPS fixes a settling robot averages over by default: one second at the
/// default 10 Hz, where odometry drifts by well under a millimetre.
pub const DEFAULT_SETTLE_FIXES: usize = 10;

/// Free cells the lattice planner adds around the bounding box of start
/// and target, by default.
pub const DEFAULT_MARGIN: u32 = 4;
/// The widest margin accepted, cells.
pub const MAX_MARGIN: u32 = 1000;

/// The shortest step accepted, s: 0.1 ms, 200 times finer than the default.
pub const MIN_DT_S: f64 = 1e-4;
/// The longest step accepted, s: at 0.22 m/s a robot moves 22 cm in it.
pub const MAX_DT_S: f64 = 1.0;
/// The most steps a run may take (`max_time / dt`): checked before the run
/// starts, so that no scenario asks for a run that can never end.
pub const MAX_STEPS: f64 = 1e9;
/// The largest coordinate or offset accepted, m.
pub const MAX_COORD_M: f64 = 1e6;

/// Swarms up to this size list every delivery's receivers in events.jsonl
/// unless `output.deliveries` says otherwise; larger ones do not (with a
/// global channel, one list per message is one entry per robot, and at
/// 1,024 robots they were 542 of a run's 680 MB). Larger ones also write
/// their trajectories compressed unless `output.compress` says otherwise.
pub const DELIVERIES_UP_TO: usize = 256;

/// The most trajectory samples per second, `output.hz`.
pub const MAX_RECORD_HZ: f64 = 10_000.0;

/// The largest lattice cell accepted, m.
pub const MAX_CELL_M: f64 = 100.0;
/// The longest radio latency, jitter or reordering delay accepted, s: a
/// minute, past every timeout of every protocol here (a latency of 1e18 s
/// once wrapped the step counter and ran as if it were 0).
pub const MAX_DELAY_S: f64 = 60.0;

/// A delay in [0, [`MAX_DELAY_S`]], s.
pub(super) fn delay(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(
        src,
        key,
        v,
        (0.0..=MAX_DELAY_S).contains(&v),
        &format!("in [0, {MAX_DELAY_S}] s"),
    )
}

pub(super) fn check(
    src: &Source<'_>,
    key: &str,
    v: f64,
    ok: bool,
    want: &str,
) -> Result<f64, ScenarioError> {
    if ok && v.is_finite() {
        Ok(v)
    } else {
        Err(src.err(key, format!("{} is out of range: must be {want}", shown(v))))
    }
}

/// A number as a person reads it: exponent form when very large or small.
fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

pub(super) fn positive(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, v > 0.0, "> 0")
}

pub(super) fn non_negative(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, v >= 0.0, ">= 0")
}

pub(super) fn unit(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, (0.0..=1.0).contains(&v), "in [0, 1]")
}

pub(super) fn validate(src: &Source<'_>, raw: RawScenario) -> Result<Scenario, ScenarioError> {
    let dt = raw.dt.unwrap_or(0.02);
    let dt = check(
        src,
        "dt",
        dt,
        (MIN_DT_S..=MAX_DT_S).contains(&dt),
        &format!("in [{MIN_DT_S}, {MAX_DT_S}] s"),
    )?;
    let max_time = positive(src, "max_time", raw.max_time.unwrap_or(900.0))?;
    if max_time < dt {
        return Err(src.err(
            "max_time",
            format!("{max_time} s is shorter than one step dt = {dt} s"),
        ));
    }
    if max_time / dt > MAX_STEPS {
        return Err(src.err(
            "max_time",
            format!(
                "{max_time} s at dt = {dt} s is {:.3e} steps; at most {MAX_STEPS:e} are allowed",
                max_time / dt
            ),
        ));
    }
    let epsilon = positive(src, "epsilon", raw.epsilon.unwrap_or(paper::EPSILON))?;

    let r = &raw.robot;
    let mut robot = match r.model.as_deref().unwrap_or("turtlebot3-burger") {
        "turtlebot3-burger" => RobotParams::turtlebot3_burger(),
        other => {
            return Err(src.err(
                "robot.model",
                format!("unknown robot model {other:?}; known: turtlebot3-burger"),
            ))
        }
    };
    let set = |key: &str, slot: &mut f64, v: Option<f64>| -> Result<(), ScenarioError> {
        if let Some(v) = v {
            *slot = positive(src, key, v)?;
        }
        Ok(())
    };
    set("robot.v_max", &mut robot.v_max, r.v_max)?;
    set("robot.w_max", &mut robot.w_max, r.w_max)?;
    set("robot.a_max", &mut robot.a_max, r.a_max)?;
    set("robot.alpha_max", &mut robot.alpha_max, r.alpha_max)?;
    set(
        "robot.wheel_radius",
        &mut robot.wheel_radius,
        r.wheel_radius,
    )?;
    set("robot.wheelbase", &mut robot.wheelbase, r.wheelbase)?;
    set("robot.length", &mut robot.footprint.length, r.length)?;
    set("robot.width", &mut robot.footprint.width, r.width)?;
    set("robot.radius", &mut robot.radius, r.radius)?;
    if let Some(t) = r.ticks_per_rev {
        if t == 0 {
            return Err(src.err("robot.ticks_per_rev", "0 is out of range: must be >= 1"));
        }
        robot.ticks_per_rev = t;
    }

    let start_raw = raw.start.as_ref().ok_or_else(|| {
        src.err(
            "start",
            "missing: the scenario needs a [start] table with a grid or shape",
        )
    })?;
    let target_raw = raw.target.as_ref().ok_or_else(|| {
        src.err(
            "target",
            "missing: the scenario needs a [target] table with a shape or grid",
        )
    })?;
    let start_shape = shape_of(src, "start", start_raw)?;
    let target = shape_of(src, "target", target_raw)?;
    if target_raw.heading.is_some() {
        return Err(src.err("target.heading", "only [start] takes a heading"));
    }
    let heading = start_raw.heading.unwrap_or(0.0);
    if !heading.is_finite() {
        return Err(src.err("start.heading", "must be a finite angle in radians"));
    }
    let start: Vec<Pose> = start_shape
        .positions_reading_order()
        .into_iter()
        .map(|p| Pose::new(p.x, p.y, heading))
        .collect();
    if start.len() != target.len() {
        return Err(src.err(
            "target",
            format!(
                "{} robots in [start] but {} cells in [target]: every target needs exactly one robot, so the counts must be equal",
                start.len(),
                target.len()
            ),
        ));
    }

    let p = &raw.planner;
    let drive = match p.drive.as_deref().unwrap_or("axis") {
        "axis" => {
            if p.kp.is_some() || p.kd.is_some() {
                return Err(src.err("planner.kp", "kp and kd are for drive = \"pd\""));
            }
            DriveKind::Axis
        }
        "pd" => {
            let kp = p.kp.unwrap_or(1.0);
            let kd = p.kd.unwrap_or(2.2);
            DriveKind::Pd(PdGains::new(kp, kd).map_err(|e| src.err("planner.kd", e.to_string()))?)
        }
        other => {
            return Err(src.err(
                "planner.drive",
                format!("unknown drive {other:?}; known: axis, pd"),
            ))
        }
    };
    // The paper's rows are the start formation's: a full rectangle's width,
    // else the paper's 6.
    let row_size = p
        .row_size
        .unwrap_or_else(|| full_rectangle_width(&start_shape).unwrap_or(paper::ROW_SIZE));
    if row_size == 0 {
        return Err(src.err("planner.row_size", "0 is out of range: must be >= 1"));
    }
    let margin = p.margin.unwrap_or(DEFAULT_MARGIN);
    if margin > MAX_MARGIN {
        return Err(src.err(
            "planner.margin",
            format!("{margin} is out of range: must be 0 to {MAX_MARGIN} cells"),
        ));
    }
    let moves = match p.moves.as_deref().unwrap_or("alternating") {
        "alternating" => Moves::Alternating,
        "following" => Moves::Following,
        other => {
            return Err(src.err(
                "planner.moves",
                format!("unknown moves {other:?}; known: alternating, following"),
            ))
        }
    };
    let paths = match p.paths.as_deref().unwrap_or("flow") {
        "flow" => Paths::Flow,
        "swap" => Paths::Swap,
        other => {
            return Err(src.err(
                "planner.paths",
                format!("unknown paths {other:?}; known: flow, swap"),
            ))
        }
    };
    let settle = match p.settle.as_deref().unwrap_or("auto") {
        "auto" => Settling::Auto,
        "average" => Settling::Average,
        "paper-literal" => Settling::PaperLiteral,
        other => {
            return Err(src.err(
                "planner.settle",
                format!("unknown rule {other:?}; known: auto, average, paper-literal"),
            ))
        }
    };
    let settle_fixes = p.settle_fixes.unwrap_or(DEFAULT_SETTLE_FIXES);
    if !(1..=1000).contains(&settle_fixes) {
        return Err(src.err(
            "planner.settle_fixes",
            format!("{settle_fixes} is out of range: must be 1 to 1000"),
        ));
    }
    let planner = PlannerConfig {
        kind: p.kind.unwrap_or(PlannerKind::Rows),
        drive,
        row_size,
        margin,
        moves,
        paths,
        settle,
        settle_fixes,
        replan: p.replan.unwrap_or(true),
    };

    let s = &raw.sensors;
    let sensors = SensorConfig {
        gps_sigma: non_negative(
            src,
            "sensors.gps_sigma",
            s.gps_sigma.unwrap_or(paper::GPS_SIGMA),
        )?,
        gps_rate: positive(src, "sensors.gps_rate", s.gps_rate.unwrap_or(10.0))?,
        alpha: unit(src, "sensors.alpha", s.alpha.unwrap_or(paper::ALPHA))?,
        estimator: s.estimator.unwrap_or(EstimatorKind::Complementary),
        k1: non_negative(src, "sensors.k1", s.k1.unwrap_or(1e-4))?,
        k2: non_negative(src, "sensors.k2", s.k2.unwrap_or(1e-4))?,
    };
    let rr = &raw.radio;
    let loss = unit(src, "radio.loss", rr.loss.unwrap_or(0.0))?;
    let burst = match &rr.burst {
        None => None,
        Some(b) => Some(BurstConfig {
            enter_rate: non_negative(src, "radio.burst.enter_rate", b.enter_rate)?,
            exit_rate: positive(src, "radio.burst.exit_rate", b.exit_rate)?,
            loss_bad: unit(src, "radio.burst.loss_bad", b.loss_bad.unwrap_or(1.0))?,
        }),
    };
    let radio = RadioConfig {
        local_range: non_negative(
            src,
            "radio.local_range",
            rr.local_range.unwrap_or(paper::LOCAL_RANGE),
        )?,
        loss,
        loss_global: unit(src, "radio.loss_global", rr.loss_global.unwrap_or(loss))?,
        loss_local: unit(src, "radio.loss_local", rr.loss_local.unwrap_or(loss))?,
        latency: delay(src, "radio.latency", rr.latency.unwrap_or(0.0))?,
        jitter: delay(src, "radio.jitter", rr.jitter.unwrap_or(0.0))?,
        reorder: unit(src, "radio.reorder", rr.reorder.unwrap_or(0.0))?,
        reorder_delay: delay(src, "radio.reorder_delay", rr.reorder_delay.unwrap_or(0.2))?,
        duplicate: unit(src, "radio.duplicate", rr.duplicate.unwrap_or(0.0))?,
        burst,
        global: rr.global.unwrap_or(true),
        relay_ttl: match rr.relay_ttl {
            Some(0) => return Err(src.err("radio.relay_ttl", "0 hops: must be >= 1")),
            Some(t) => t,
            None => 64,
        },
    };
    let faults = raw
        .faults
        .iter()
        .enumerate()
        .map(|(i, f)| fault_of(src, i, f, start.len()))
        .collect::<Result<Vec<_>, _>>()?;
    let trajectory_dt = match (raw.output.trajectory_dt, raw.output.hz) {
        (Some(_), Some(_)) => {
            return Err(src.err("output.hz", "give `hz` or `trajectory_dt`, not both"))
        }
        (None, Some(hz)) => {
            1.0 / check(
                src,
                "output.hz",
                hz,
                hz > 0.0 && hz <= MAX_RECORD_HZ,
                &format!("in (0, {MAX_RECORD_HZ}] samples per second"),
            )?
        }
        (dt, None) => non_negative(src, "output.trajectory_dt", dt.unwrap_or(0.1))?,
    };
    let output = OutputConfig {
        trajectory_dt,
        mcap: raw.output.mcap.unwrap_or(false),
        deliveries: raw
            .output
            .deliveries
            .unwrap_or(start.len() <= DELIVERIES_UP_TO),
        compress: raw
            .output
            .compress
            .unwrap_or(start.len() > DELIVERIES_UP_TO),
    };
    let av = &raw.avoidance;
    let neighbor_dist = positive(
        src,
        "avoidance.neighbor_dist",
        av.neighbor_dist.unwrap_or(1.5),
    )?;
    let time_horizon = positive(
        src,
        "avoidance.time_horizon",
        av.time_horizon.unwrap_or(5.0),
    )?;
    let tracking_error = non_negative(
        src,
        "avoidance.tracking_error",
        av.tracking_error.unwrap_or(0.01),
    )?;
    let max_neighbors = av.max_neighbors.unwrap_or(10);
    let safe = match av.mode.as_deref().unwrap_or("safe") {
        "safe" => true,
        "rvo2" => false,
        other => {
            return Err(src.err(
                "avoidance.mode",
                format!("unknown mode {other:?}; known: safe, rvo2"),
            ))
        }
    };
    use swarmform_control::avoid::orca::OrcaParams;
    use swarmform_control::behavior::{AvoidConfig, AvoidKind};
    let kind = match av.kind.as_deref().unwrap_or("none") {
        "none" => None,
        "vo" => Some(AvoidKind::Vo),
        "orca" => Some(AvoidKind::Orca(OrcaParams {
            time_horizon,
            dt,
            max_speed: robot.v_max,
            min_time_horizon: safe.then_some(dt),
        })),
        other => {
            return Err(src.err(
                "avoidance.kind",
                format!("unknown avoidance {other:?}; known: none, vo, orca"),
            ))
        }
    };
    let avoidance = AvoidanceConfig {
        avoid: kind.map(|kind| AvoidConfig {
            kind,
            max_neighbors,
            tracking_error,
        }),
        neighbor_dist,
    };
    Ok(Scenario {
        avoidance,
        name: raw.name.clone().unwrap_or_else(|| src.file.clone()),
        seed: raw.seed.unwrap_or(1),
        dt,
        max_time,
        robot,
        start,
        start_shape,
        target,
        epsilon,
        planner,
        sensors,
        radio,
        output,
        faults,
    })
}
