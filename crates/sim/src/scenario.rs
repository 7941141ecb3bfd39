//! Scenario files: raw TOML in, a validated [`Scenario`] out.
//!
//! Two layers, as in ripgrep's flags: serde structs that mirror the file
//! (`deny_unknown_fields`, every value optional but the shapes) and a
//! validation pass that checks units and ranges. Every error names the file,
//! the key and, where the key is in the file, its line.

use serde::Deserialize;
use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;
use swarmform_control::behavior::DriveKind;
use swarmform_control::drive::PdGains;
use swarmform_control::estimation::EstimatorKind;
use swarmform_core::{paper, Pose, RobotParams, Shape, Vec2};

/// A scenario error: what is wrong, where.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The scenario file.
    pub file: String,
    /// Dotted key, if the error is about one.
    pub key: Option<String>,
    /// 1-based line of the key in the file, if it is there.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Which planner drives the swarm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// Each robot drives to its min-sum target, no coordination.
    Direct,
    /// The paper's row-based protocol.
    Rows,
}

impl PlannerKind {
    /// Name as written in scenario files and metrics.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Direct => "direct",
            PlannerKind::Rows => "rows",
        }
    }
}

/// Planner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Which planner.
    pub kind: PlannerKind,
    /// Go-to-point controller.
    pub drive: DriveKind,
    /// Robots per row (the paper's k).
    pub row_size: usize,
}

/// Sensor models and estimator choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// GPS noise per axis, m.
    pub gps_sigma: f64,
    /// GPS fix rate, Hz.
    pub gps_rate: f64,
    /// Complementary filter weight on GPS.
    pub alpha: f64,
    /// Estimator each robot runs.
    pub estimator: EstimatorKind,
    /// Slip: position variance per metre driven, m^2/m.
    pub k1: f64,
    /// Slip: heading variance per radian turned, rad^2/rad.
    pub k2: f64,
}

/// Radio medium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadioConfig {
    /// Range of the local channel, m.
    pub local_range: f64,
    /// Probability that one delivery (one message to one receiver) is lost.
    pub loss: f64,
    /// Loss on the global channel (default `loss`).
    pub loss_global: f64,
    /// Loss on the local channel (default `loss`).
    pub loss_local: f64,
    /// Delivery delay, s (rounded up to whole steps, at least one step).
    pub latency: f64,
    /// Extra delay, uniform in `[0, jitter]`, s.
    pub jitter: f64,
    /// Probability that a delivery is held back by `reorder_delay`.
    pub reorder: f64,
    /// How long a held-back delivery waits, s.
    pub reorder_delay: f64,
    /// Probability that a delivery arrives twice.
    pub duplicate: f64,
    /// Bursty (Gilbert-Elliott) loss: per-second rates of entering and
    /// leaving the bad state, and the loss in it.
    pub burst: Option<BurstConfig>,
    /// Whether the global channel exists; without it robots talk only
    /// within `local_range` and relay messages hop by hop.
    pub global: bool,
    /// Hops a relayed message may take.
    pub relay_ttl: u16,
}

/// The Gilbert-Elliott model, in rates per second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstConfig {
    /// Rate of good-to-bad transitions, 1/s.
    pub enter_rate: f64,
    /// Rate of bad-to-good transitions, 1/s (mean burst 1 / exit_rate s).
    pub exit_rate: f64,
    /// Loss probability while bad.
    pub loss_bad: f64,
}

/// Which robots a fault strikes.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultRobots {
    /// These robots.
    List(Vec<u32>),
    /// Every robot.
    All,
    /// This many distinct robots, drawn from the fault's seeded stream.
    Random(usize),
}

/// When a fault starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultTime {
    /// At this time, s.
    At(f64),
    /// At a time drawn uniformly in `[a, b]` for each robot, s.
    Between(f64, f64),
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The robot stops where it is for good: its controller stops, it falls
    /// silent, and its body stays as an obstacle.
    Crash,
    /// The wheels are held still for the duration; the controller runs on
    /// and keeps talking.
    Stall,
    /// No GPS fixes for the duration.
    GpsOutage,
    /// Every GPS fix is off by this much, m, for the duration.
    GpsBias(Vec2),
    /// Wheel slip variance multiplied by this factor for the duration.
    SlipBurst(f64),
}

impl FaultKind {
    /// Name as written in scenario files and events.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Crash => "crash",
            FaultKind::Stall => "stall",
            FaultKind::GpsOutage => "gps_outage",
            FaultKind::GpsBias(_) => "gps_bias",
            FaultKind::SlipBurst(_) => "slip_burst",
        }
    }
}

/// One `[[faults]]` entry, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSpec {
    /// What it does.
    pub kind: FaultKind,
    /// Whom.
    pub robots: FaultRobots,
    /// When it starts.
    pub time: FaultTime,
    /// How long it lasts, s (infinite for a crash or a bias without one).
    pub duration: f64,
}

/// Collision avoidance on every robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidanceConfig {
    /// `None` when off.
    pub avoid: Option<swarmform_control::behavior::AvoidConfig>,
    /// Range of the range sensor, m.
    pub neighbor_dist: f64,
}

/// What is written besides metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputConfig {
    /// Interval between trajectory rows, s (0 writes every step).
    pub trajectory_dt: f64,
}

/// A validated scenario, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// Master seed of every random stream.
    pub seed: u64,
    /// Fixed step, s.
    pub dt: f64,
    /// Simulated time after which the run stops as incomplete, s.
    pub max_time: f64,
    /// The robot model.
    pub robot: RobotParams,
    /// Start poses in reading order of the start grid (robot id = index).
    pub start: Vec<Pose>,
    /// The start formation as a shape.
    pub start_shape: Shape,
    /// The shape to form.
    pub target: Shape,
    /// Tolerance epsilon, m.
    pub epsilon: f64,
    /// Planner.
    pub planner: PlannerConfig,
    /// Sensors.
    pub sensors: SensorConfig,
    /// Radio.
    pub radio: RadioConfig,
    /// Outputs.
    pub output: OutputConfig,
    /// Avoidance.
    pub avoidance: AvoidanceConfig,
    /// Injected faults.
    pub faults: Vec<FaultSpec>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    seed: Option<u64>,
    dt: Option<f64>,
    max_time: Option<f64>,
    epsilon: Option<f64>,
    #[serde(default)]
    robot: RawRobot,
    start: Option<RawShape>,
    target: Option<RawShape>,
    #[serde(default)]
    planner: RawPlanner,
    #[serde(default)]
    sensors: RawSensors,
    #[serde(default)]
    radio: RawRadio,
    #[serde(default)]
    output: RawOutput,
    #[serde(default)]
    avoidance: RawAvoidance,
    #[serde(default)]
    faults: Vec<RawFault>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFault {
    kind: String,
    robot: Option<u32>,
    robots: Option<RawRobots>,
    count: Option<usize>,
    at: Option<f64>,
    between: Option<[f64; 2]>,
    duration: Option<f64>,
    bias: Option<[f64; 2]>,
    factor: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawRobots {
    List(Vec<u32>),
    Word(String),
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawAvoidance {
    kind: Option<String>,
    neighbor_dist: Option<f64>,
    max_neighbors: Option<usize>,
    time_horizon: Option<f64>,
    mode: Option<String>,
    tracking_error: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    model: Option<String>,
    v_max: Option<f64>,
    w_max: Option<f64>,
    a_max: Option<f64>,
    alpha_max: Option<f64>,
    wheel_radius: Option<f64>,
    wheelbase: Option<f64>,
    ticks_per_rev: Option<u32>,
    length: Option<f64>,
    width: Option<f64>,
    radius: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawShape {
    cell: Option<f64>,
    origin: Option<[f64; 2]>,
    centroid: Option<[f64; 2]>,
    grid: Option<String>,
    shape: Option<String>,
    image: Option<String>,
    threshold: Option<f64>,
    width: Option<u32>,
    height: Option<u32>,
    heading: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPlanner {
    kind: Option<PlannerKind>,
    drive: Option<String>,
    kp: Option<f64>,
    kd: Option<f64>,
    row_size: Option<usize>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSensors {
    gps_sigma: Option<f64>,
    gps_rate: Option<f64>,
    alpha: Option<f64>,
    estimator: Option<EstimatorKind>,
    k1: Option<f64>,
    k2: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRadio {
    local_range: Option<f64>,
    loss: Option<f64>,
    loss_global: Option<f64>,
    loss_local: Option<f64>,
    latency: Option<f64>,
    jitter: Option<f64>,
    reorder: Option<f64>,
    reorder_delay: Option<f64>,
    duplicate: Option<f64>,
    global: Option<bool>,
    relay_ttl: Option<u16>,
    burst: Option<RawBurst>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBurst {
    enter_rate: f64,
    exit_rate: f64,
    loss_bad: Option<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    trajectory_dt: Option<f64>,
}

/// Where the raw text came from, to put lines on errors.
struct Source<'a> {
    file: String,
    base: Option<std::path::PathBuf>,
    text: &'a str,
    doc: Option<toml_edit::ImDocument<&'a str>>,
    overridden: BTreeSet<String>,
}

impl Source<'_> {
    fn line_of_offset(&self, off: usize) -> usize {
        self.text[..off.min(self.text.len())].matches('\n').count() + 1
    }

    fn line_of_key(&self, key: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut item = doc.as_item();
        for part in key.split('.') {
            item = match part.split_once('[') {
                Some((name, idx)) => {
                    let i: usize = idx.trim_end_matches(']').parse().ok()?;
                    let arr = item.get(name)?;
                    match arr.as_array_of_tables() {
                        Some(a) => {
                            let t = a.get(i)?;
                            if let Some(rest) = key.split_once('.').map(|(_, r)| r) {
                                return t
                                    .get(rest)
                                    .and_then(|v| v.span())
                                    .or_else(|| t.span())
                                    .map(|sp| self.line_of_offset(sp.start));
                            }
                            return t.span().map(|sp| self.line_of_offset(sp.start));
                        }
                        None => arr.get(i)?,
                    }
                }
                None => item.get(part)?,
            };
        }
        let span = item
            .span()
            .or_else(|| item.as_table().and_then(|t| t.span()))?;
        Some(self.line_of_offset(span.start))
    }

    fn err(&self, key: &str, message: impl Into<String>) -> ScenarioError {
        let mut message = message.into();
        let line = if self.overridden.contains(key) {
            message.push_str(" (value from --set)");
            None
        } else {
            self.line_of_key(key)
        };
        ScenarioError {
            file: self.file.clone(),
            key: Some(key.to_string()),
            line,
            message,
        }
    }
}

impl Scenario {
    /// Reads and validates a scenario file, applying `key=value` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            key: None,
            line: None,
            message: format!("cannot read the scenario: {e}"),
        })?;
        Scenario::from_toml(&file, &text, overrides)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn from_toml(
        file: &str,
        text: &str,
        overrides: &[String],
    ) -> Result<Scenario, ScenarioError> {
        let mut src = Source {
            base: Path::new(file).parent().map(Path::to_path_buf),
            file: file.to_string(),
            text,
            doc: None,
            overridden: BTreeSet::new(),
        };
        // First the file as written, so its own errors carry lines.
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError {
            file: file.to_string(),
            key: None,
            line: e.span().map(|s| src.line_of_offset(s.start)),
            message: one_line(e.message()),
        })?;
        src.doc = toml_edit::ImDocument::parse(text).ok();
        let raw = if overrides.is_empty() {
            raw
        } else {
            apply_overrides(&mut src, overrides)?
        };
        validate(&src, raw)
    }
}

fn apply_overrides(
    src: &mut Source<'_>,
    overrides: &[String],
) -> Result<RawScenario, ScenarioError> {
    let mut doc: toml_edit::DocumentMut =
        src.text
            .parse()
            .map_err(|e: toml_edit::TomlError| ScenarioError {
                file: src.file.clone(),
                key: None,
                line: None,
                message: e.to_string(),
            })?;
    for o in overrides {
        let set_err = |m: String| ScenarioError {
            file: src.file.clone(),
            key: None,
            line: None,
            message: format!("--set {o}: {m}"),
        };
        let (key, value) = o
            .split_once('=')
            .ok_or_else(|| set_err("expected key=value".into()))?;
        let key = key.trim();
        let parts: Vec<&str> = key.split('.').collect();
        if key.is_empty() || parts.iter().any(|p| p.is_empty()) {
            return Err(set_err("empty key".into()));
        }
        // A TOML value if it parses as one, otherwise a bare string.
        let value: toml_edit::Value = value
            .trim()
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value.trim()));
        let mut table = doc.as_table_mut();
        for p in &parts[..parts.len() - 1] {
            if !table.contains_key(p) {
                let mut t = toml_edit::Table::new();
                t.set_implicit(true);
                table.insert(p, toml_edit::Item::Table(t));
            }
            table = table
                .get_mut(p)
                .and_then(|i| i.as_table_mut())
                .ok_or_else(|| set_err(format!("`{p}` is not a table")))?;
        }
        table.insert(parts[parts.len() - 1], toml_edit::Item::Value(value));
        src.overridden.insert(key.to_string());
    }
    toml::from_str(&doc.to_string()).map_err(|e| ScenarioError {
        file: src.file.clone(),
        key: None,
        line: None,
        message: format!("after --set: {}", one_line(e.message())),
    })
}

/// Folds a multi-line parser message onto one line.
fn one_line(m: &str) -> String {
    m.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn check(src: &Source<'_>, key: &str, v: f64, ok: bool, want: &str) -> Result<f64, ScenarioError> {
    if ok && v.is_finite() {
        Ok(v)
    } else {
        Err(src.err(key, format!("{v} is out of range: must be {want}")))
    }
}

fn positive(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, v > 0.0, "> 0")
}

fn non_negative(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, v >= 0.0, ">= 0")
}

fn unit(src: &Source<'_>, key: &str, v: f64) -> Result<f64, ScenarioError> {
    check(src, key, v, (0.0..=1.0).contains(&v), "in [0, 1]")
}

fn validate(src: &Source<'_>, raw: RawScenario) -> Result<Scenario, ScenarioError> {
    let dt = positive(src, "dt", raw.dt.unwrap_or(0.02))?;
    let max_time = positive(src, "max_time", raw.max_time.unwrap_or(900.0))?;
    if max_time < dt {
        return Err(src.err(
            "max_time",
            format!("{max_time} s is shorter than one step dt = {dt} s"),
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
    let row_size = p.row_size.unwrap_or(paper::ROW_SIZE);
    if row_size == 0 {
        return Err(src.err("planner.row_size", "0 is out of range: must be >= 1"));
    }
    let planner = PlannerConfig {
        kind: p.kind.unwrap_or(PlannerKind::Rows),
        drive,
        row_size,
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
        latency: non_negative(src, "radio.latency", rr.latency.unwrap_or(0.0))?,
        jitter: non_negative(src, "radio.jitter", rr.jitter.unwrap_or(0.0))?,
        reorder: unit(src, "radio.reorder", rr.reorder.unwrap_or(0.0))?,
        reorder_delay: non_negative(src, "radio.reorder_delay", rr.reorder_delay.unwrap_or(0.2))?,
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
    let output = OutputConfig {
        trajectory_dt: non_negative(
            src,
            "output.trajectory_dt",
            raw.output.trajectory_dt.unwrap_or(0.1),
        )?,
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

fn fault_of(
    src: &Source<'_>,
    i: usize,
    f: &RawFault,
    n: usize,
) -> Result<FaultSpec, ScenarioError> {
    let key = |k: &str| format!("faults[{i}].{k}");
    let duration = match f.duration {
        Some(d) => Some(positive(src, &key("duration"), d)?),
        None => None,
    };
    let needs_duration = |what: &str| {
        duration.ok_or_else(|| src.err(&key("duration"), format!("a {what} needs a duration, s")))
    };
    let kind = match f.kind.as_str() {
        "crash" => FaultKind::Crash,
        "stall" => FaultKind::Stall,
        "gps_outage" => FaultKind::GpsOutage,
        "gps_bias" => {
            let b = f
                .bias
                .ok_or_else(|| src.err(&key("bias"), "a gps_bias needs bias = [x, y], m"))?;
            FaultKind::GpsBias(Vec2::new(b[0], b[1]))
        }
        "slip_burst" => FaultKind::SlipBurst(non_negative(
            src,
            &key("factor"),
            f.factor.unwrap_or(100.0),
        )?),
        other => {
            return Err(src.err(
                &key("kind"),
                format!(
                    "unknown fault {other:?}; known: crash, stall, gps_outage, gps_bias, slip_burst"
                ),
            ))
        }
    };
    let duration = match kind {
        FaultKind::Crash => {
            if duration.is_some() {
                return Err(src.err(&key("duration"), "a crash lasts for good: no duration"));
            }
            f64::INFINITY
        }
        FaultKind::GpsBias(_) => duration.unwrap_or(f64::INFINITY),
        FaultKind::Stall => needs_duration("stall")?,
        FaultKind::GpsOutage => needs_duration("gps_outage")?,
        FaultKind::SlipBurst(_) => needs_duration("slip_burst")?,
    };
    let robots = match (f.robot, &f.robots, f.count) {
        (Some(r), None, None) => FaultRobots::List(vec![r]),
        (None, Some(RawRobots::List(l)), None) => FaultRobots::List(l.clone()),
        (None, Some(RawRobots::Word(w)), None) if w == "all" => FaultRobots::All,
        (None, Some(RawRobots::Word(w)), None) => {
            return Err(src.err(
                &key("robots"),
                format!("{w:?}: expected a list of robot ids or \"all\""),
            ))
        }
        (None, None, Some(c)) => {
            if c == 0 || c > n {
                return Err(src.err(
                    &key("count"),
                    format!("{c} robots: must be in 1..={n} (the scenario has {n})"),
                ));
            }
            FaultRobots::Random(c)
        }
        (None, None, None) => {
            return Err(src.err(
                &key("kind"),
                "say whom it strikes: robot = id, robots = [ids] or \"all\", or count = N",
            ))
        }
        _ => return Err(src.err(&key("robot"), "give only one of robot, robots and count")),
    };
    if let FaultRobots::List(l) = &robots {
        if let Some(&bad) = l.iter().find(|&&r| r as usize >= n) {
            return Err(src.err(
                &key(if f.robot.is_some() { "robot" } else { "robots" }),
                format!("robot {bad} does not exist (ids are 0..{n})"),
            ));
        }
    }
    let time = match (f.at, f.between) {
        (Some(t), None) => FaultTime::At(non_negative(src, &key("at"), t)?),
        (None, Some([a, b])) => {
            let a = non_negative(src, &key("between"), a)?;
            let b = non_negative(src, &key("between"), b)?;
            if b < a {
                return Err(src.err(
                    &key("between"),
                    format!("[{a}, {b}]: the end is before the start"),
                ));
            }
            FaultTime::Between(a, b)
        }
        (None, None) => {
            return Err(src.err(&key("kind"), "say when: at = t or between = [a, b], s"))
        }
        _ => return Err(src.err(&key("at"), "give only one of at and between")),
    };
    Ok(FaultSpec {
        kind,
        robots,
        time,
        duration,
    })
}

fn shape_of(src: &Source<'_>, table: &str, r: &RawShape) -> Result<Shape, ScenarioError> {
    let key = |k: &str| format!("{table}.{k}");
    let cell = positive(src, &key("cell"), r.cell.unwrap_or(paper::CELL))?;
    let origin = r.origin.map(|[x, y]| Vec2::new(x, y)).unwrap_or(Vec2::ZERO);
    if r.origin.is_some_and(|o| !o.iter().all(|v| v.is_finite())) {
        return Err(src.err(&key("origin"), "must be two finite numbers [x, y]"));
    }
    let given = [r.grid.is_some(), r.shape.is_some(), r.image.is_some()]
        .iter()
        .filter(|&&b| b)
        .count();
    if given > 1 {
        return Err(src.err(&key("grid"), "give one of `grid`, `shape` or `image`"));
    }
    if r.threshold.is_some() && r.image.is_none() {
        return Err(src.err(&key("threshold"), "`threshold` is for `image`"));
    }
    if (r.width.is_some() || r.height.is_some()) && r.shape.is_none() {
        return Err(src.err(&key("width"), "width and height are for built-in shapes"));
    }
    let shape = if let Some(g) = &r.grid {
        Shape::parse_grid(g, cell, origin).map_err(|e| src.err(&key("grid"), e.to_string()))?
    } else if let Some(name) = &r.shape {
        let size = match (r.width, r.height) {
            (None, None) => None,
            (Some(w), Some(h)) => Some((w, h)),
            _ => return Err(src.err(&key("width"), "give both width and height")),
        };
        Shape::builtin(name, size, cell, origin)
            .map_err(|e| src.err(&key("shape"), e.to_string()))?
    } else if let Some(img) = &r.image {
        let threshold = unit(src, &key("threshold"), r.threshold.unwrap_or(0.5))?;
        let path = match &src.base {
            Some(b) if Path::new(img).is_relative() => b.join(img),
            _ => Path::new(img).to_path_buf(),
        };
        shape_from_image(&path, threshold, cell, origin).map_err(|m| src.err(&key("image"), m))?
    } else {
        return Err(src.err(
            table,
            "needs `grid` (an ASCII grid), `shape` (a built-in name) or `image` (a PNG)",
        ));
    };
    match r.centroid {
        None => Ok(shape),
        Some(_) if r.origin.is_some() => Err(src.err(
            &key("centroid"),
            "give either `origin` or `centroid`, not both",
        )),
        Some([x, y]) if x.is_finite() && y.is_finite() => Ok(shape.centred_at(Vec2::new(x, y))),
        Some(_) => Err(src.err(&key("centroid"), "must be two finite numbers [x, y]")),
    }
}

/// Reads a shape from an image: one cell per pixel, a pixel is a cell when
/// it is opaque (alpha >= 0.5) and darker than `threshold` (luma in [0, 1]).
/// The image's top row is the shape's top line.
pub fn shape_from_image(
    path: &Path,
    threshold: f64,
    cell: f64,
    origin: Vec2,
) -> Result<Shape, String> {
    let img = image::open(path)
        .map_err(|e| format!("cannot read image {}: {e}", path.display()))?
        .to_rgba8();
    let (w, h) = img.dimensions();
    let mut cells = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        let [r, g, b, a] = p.0;
        let luma = (0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64) / 255.0;
        if a >= 128 && luma < threshold {
            cells.push((x as i32, (h - 1 - y) as i32));
        }
    }
    if cells.is_empty() {
        return Err(format!(
            "image {} ({w} x {h} px) has no pixel darker than threshold {threshold}",
            path.display()
        ));
    }
    Ok(Shape::from_cells(cells, cell, origin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_from_images() {
        let dir = std::env::temp_dir().join(format!("swarmform-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A 3 x 2 image: dark top-left and bottom-right, one grey pixel.
        let mut img = image::RgbaImage::from_pixel(3, 2, image::Rgba([255, 255, 255, 255]));
        img.put_pixel(0, 0, image::Rgba([0, 0, 0, 255]));
        img.put_pixel(2, 1, image::Rgba([10, 10, 10, 255]));
        img.put_pixel(1, 0, image::Rgba([140, 140, 140, 255]));
        img.save(dir.join("s.png")).unwrap();
        let text = "[start]\ngrid = \"##\"\n[target]\nimage = \"s.png\"\norigin = [2.0, 0.0]\n";
        let file = dir.join("s.toml");
        std::fs::write(&file, text).unwrap();
        let s = Scenario::load(&file, &[]).unwrap();
        assert_eq!(s.target.cells, vec![(2, 0), (0, 1)]);
        // A higher threshold takes the grey pixel too.
        let s = Scenario::load(&file, &["target.threshold=0.6".into()]);
        assert!(s.is_err(), "3 cells for 2 robots");
        let e = Scenario::load(&file, &["target.threshold=0".into()]).unwrap_err();
        assert!(e.message.contains("no pixel darker"), "{e}");
        let e = Scenario::load(&file, &["target.image=missing.png".into()]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("target.image"));
        let _ = std::fs::remove_dir_all(dir);
    }

    const OK: &str = r#"
seed = 3
[start]
grid = """
##
##
"""
[target]
shape = "rectangle"
width = 4
height = 1
"#;

    #[test]
    fn defaults_fill_in() {
        let s = Scenario::from_toml("t.toml", OK, &[]).unwrap();
        assert_eq!(s.seed, 3);
        assert_eq!(s.dt, 0.02);
        assert_eq!(s.start.len(), 4);
        assert_eq!(s.sensors.alpha, 0.7);
        // Reading order: top-left robot first.
        assert_eq!(s.start[0].p, Vec2::new(0.0, 0.25));
    }

    #[test]
    fn errors_name_file_key_and_line() {
        let bad = OK.replace("seed = 3", "seed = 3\ndt = -1.0");
        let e = Scenario::from_toml("t.toml", &bad, &[]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("dt"));
        assert_eq!(e.line, Some(3));
        assert!(e.to_string().starts_with("t.toml:3: key `dt`"), "{e}");

        let unknown = OK.replace("[target]", "[target]\ncolour = 1");
        let e = Scenario::from_toml("t.toml", &unknown, &[]).unwrap_err();
        assert!(e.message.contains("unknown field `colour`"), "{e}");
        assert_eq!(e.line, Some(9));
    }

    #[test]
    fn set_overrides_and_reports_set() {
        let s = Scenario::from_toml(
            "t.toml",
            OK,
            &["sensors.estimator=ekf".into(), "radio.loss=0.5".into()],
        )
        .unwrap();
        assert_eq!(s.sensors.estimator, EstimatorKind::Ekf);
        assert_eq!(s.radio.loss, 0.5);
        let e = Scenario::from_toml("t.toml", OK, &["sensors.alpha=2".into()]).unwrap_err();
        assert!(e.to_string().contains("--set"), "{e}");
    }
}
