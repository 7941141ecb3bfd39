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
pub use swarmform_plan::lattice::flow::Moves;
pub use swarmform_plan::lattice::Paths;

mod faults;
mod shapes;
mod source;
#[cfg(test)]
mod tests;
mod validate;

use source::{apply_overrides, one_line};
use validate::validate;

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
    /// Unlabeled path finding on the target's lattice, executed by
    /// holding cells (ours).
    Lattice,
}

impl PlannerKind {
    /// Name as written in scenario files and metrics.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Direct => "direct",
            PlannerKind::Rows => "rows",
            PlannerKind::Lattice => "lattice",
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
    /// Lattice planner: free cells around the bounding box of start and
    /// target.
    pub margin: u32,
    /// Lattice planner: which moves a step of the plan allows.
    pub moves: Moves,
    /// Lattice planner: how the paths are found.
    pub paths: Paths,
    /// What a robot acts on (ours, `docs/protocol.md`).
    pub settle: Settling,
    /// With settling: over how many GPS fixes the estimator's corrections
    /// are averaged.
    pub settle_fixes: usize,
    /// Lattice planner: whether robots re-plan around crashed robots
    /// (ours, docs/lattice.md, "Crashes"), with a global channel only;
    /// without it whoever waits on a crashed robot gives up.
    pub replan: bool,
}

/// What a robot acts on: its estimator's newest output, or the mean of its
/// last corrections (`planner.settle`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Settling {
    /// Settle with the paper's complementary filter under the row
    /// protocol or the lattice planner, whose estimate jumps at every fix;
    /// act on every fix otherwise (the EKF weighs fixes by its own
    /// covariance; `direct` makes no decision to stop near anyone).
    Auto,
    /// Always settle.
    Average,
    /// Never: act on every fix as it comes, as the paper's text reads.
    PaperLiteral,
}

impl PlannerConfig {
    /// GPS fixes to average over, for robots running `estimator`: 0 means
    /// none.
    pub fn settle_fixes_for(&self, estimator: EstimatorKind) -> usize {
        match self.settle {
            Settling::PaperLiteral => 0,
            Settling::Average => self.settle_fixes,
            Settling::Auto => {
                if self.kind != PlannerKind::Direct && estimator == EstimatorKind::Complementary {
                    self.settle_fixes
                } else {
                    0
                }
            }
        }
    }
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
    /// Whether the run is also written as a rosbag2 MCAP file, `run.mcap`.
    pub mcap: bool,
    /// Whether the trajectory rows are written compressed, as one zstd
    /// frame in `trajectories.csv.zst`, instead of `trajectories.csv`.
    pub compress: bool,
    /// Whether events.jsonl lists the receivers of every delivery
    /// (`delivered` events). Every `sent` event has its receiver count
    /// either way, and `dropped` events are always written.
    pub deliveries: bool,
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
    margin: Option<u32>,
    moves: Option<String>,
    paths: Option<String>,
    settle: Option<String>,
    settle_fixes: Option<usize>,
    replan: Option<bool>,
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
    hz: Option<f64>,
    mcap: Option<bool>,
    deliveries: Option<bool>,
    compress: Option<bool>,
}

/// Where the raw text came from, to put lines on errors.
struct Source<'a> {
    file: String,
    base: Option<std::path::PathBuf>,
    text: &'a str,
    doc: Option<toml_edit::ImDocument<&'a str>>,
    overridden: BTreeSet<String>,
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
