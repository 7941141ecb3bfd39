//! Loading an output folder.

use serde_json::Value;
use std::path::{Path, PathBuf};
use swarmform_core::scene::Scene;

/// Why an output folder could not be read.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// A file could not be read.
    #[error("cannot read {path}: {err}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The error.
        err: std::io::Error,
    },
    /// A file is not what `swarmform run` writes.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// An output could not be written or drawn.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Phase names in the order of their codes.
pub const PHASES: [&str; 9] = [
    "staging",
    "waiting",
    "to_start",
    "at_start",
    "to_target",
    "done",
    "blocked",
    "evicted",
    "crashed",
];

/// One robot at one recorded time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// True x, m.
    pub x: f64,
    /// True y, m.
    pub y: f64,
    /// True heading, rad.
    pub theta: f64,
    /// Estimated x, m.
    pub ex: f64,
    /// Estimated y, m.
    pub ey: f64,
    /// Index into [`PHASES`].
    pub phase: u8,
}

/// A whole run, in memory.
#[derive(Debug, Clone)]
pub struct RunData {
    /// scene.json.
    pub scene: Scene,
    /// metrics.json, if the run finished.
    pub metrics: Option<Value>,
    /// Recorded times, s.
    pub times: Vec<f64>,
    /// `frames[k][i]`: robot i at `times[k]`.
    pub frames: Vec<Vec<Sample>>,
    /// events.jsonl, one value per line.
    pub events: Vec<Value>,
}

fn read(path: &Path) -> Result<String, VizError> {
    std::fs::read_to_string(path).map_err(|err| VizError::Read {
        path: path.to_path_buf(),
        err,
    })
}

/// The trajectory rows of the folder `dir`: `trajectories.csv`, or, where
/// the run wrote them compressed, `trajectories.csv.zst` unpacked. Returns
/// the file read and its text.
fn read_trajectories(dir: &Path) -> Result<(PathBuf, String), VizError> {
    let plain = dir.join("trajectories.csv");
    let packed = dir.join("trajectories.csv.zst");
    if plain.exists() || !packed.exists() {
        let text = read(&plain)?;
        return Ok((plain, text));
    }
    let bad = |err| VizError::Read {
        path: packed.clone(),
        err,
    };
    let file = std::fs::File::open(&packed).map_err(bad)?;
    let bytes = zstd::stream::decode_all(std::io::BufReader::new(file)).map_err(bad)?;
    let text = String::from_utf8(bytes).map_err(|e| VizError::Parse {
        path: packed.clone(),
        line: 0,
        message: format!("not UTF-8 text: {e}"),
    })?;
    Ok((packed, text))
}

impl RunData {
    /// Reads the output folder `dir`.
    pub fn load(dir: &Path) -> Result<RunData, VizError> {
        let scene_path = dir.join("scene.json");
        let scene: Scene =
            serde_json::from_str(&read(&scene_path)?).map_err(|e| VizError::Parse {
                path: scene_path.clone(),
                line: e.line(),
                message: e.to_string(),
            })?;
        let metrics = std::fs::read_to_string(dir.join("metrics.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let (traj_path, text) = read_trajectories(dir)?;
        let n = scene.robots.len();
        let mut times = Vec::new();
        let mut frames: Vec<Vec<Sample>> = Vec::new();
        for (ln, line) in text.lines().enumerate().skip(1) {
            let bad = |m: &str| VizError::Parse {
                path: traj_path.clone(),
                line: ln + 1,
                message: m.to_string(),
            };
            let f: Vec<&str> = line.split(',').collect();
            if f.len() < 11 {
                return Err(bad("expected 11 columns"));
            }
            let num = |k: usize| {
                f[k].parse::<f64>()
                    .map_err(|_| bad(&format!("column {} is not a number", k + 1)))
            };
            let t = num(0)?;
            let i: usize = f[1].parse().map_err(|_| bad("robot is not an id"))?;
            if i >= n {
                return Err(bad("robot id beyond scene.json's robots"));
            }
            if times.last() != Some(&t) {
                times.push(t);
                frames.push(vec![Sample::default(); n]);
            }
            let phase = PHASES
                .iter()
                .position(|p| *p == f[10])
                .ok_or_else(|| bad("unknown phase"))? as u8;
            if let Some(fr) = frames.last_mut() {
                fr[i] = Sample {
                    x: num(2)?,
                    y: num(3)?,
                    theta: num(4)?,
                    ex: num(5)?,
                    ey: num(6)?,
                    phase,
                };
            }
        }
        if frames.is_empty() {
            return Err(VizError::Parse {
                path: traj_path,
                line: 1,
                message: "no trajectory rows".into(),
            });
        }
        let events_path = dir.join("events.jsonl");
        let mut events = Vec::new();
        for (ln, line) in read(&events_path)?.lines().enumerate() {
            events.push(serde_json::from_str(line).map_err(|e| VizError::Parse {
                path: events_path.clone(),
                line: ln + 1,
                message: e.to_string(),
            })?);
        }
        Ok(RunData {
            scene,
            metrics,
            times,
            frames,
            events,
        })
    }

    /// How many targets hold a robot within half a cell, per frame.
    pub fn filled_per_frame(&self) -> Vec<usize> {
        let cell = self.scene.cell;
        let origin = self.scene.targets.first().copied().unwrap_or_default();
        let key = |x: f64, y: f64| {
            (
                ((x - origin.x) / cell).round() as i64,
                ((y - origin.y) / cell).round() as i64,
            )
        };
        let targets: std::collections::BTreeSet<(i64, i64)> =
            self.scene.targets.iter().map(|t| key(t.x, t.y)).collect();
        self.frames
            .iter()
            .map(|fr| {
                let mut held = std::collections::BTreeSet::new();
                for s in fr {
                    let k = key(s.x, s.y);
                    let cx = origin.x + k.0 as f64 * cell;
                    let cy = origin.y + k.1 as f64 * cell;
                    if targets.contains(&k) && (s.x - cx).hypot(s.y - cy) <= 0.5 * cell {
                        held.insert(k);
                    }
                }
                held.len()
            })
            .collect()
    }
}
