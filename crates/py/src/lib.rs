//! `swarmform._native`: what the Python package (`python/swarmform`) calls.
//! A scenario comes in as TOML text or a path, with `key=value` overrides
//! in the CLI's `--set` form; a run comes back as the bytes the CLI writes
//! (`metrics.json`, `scene.json`, `trajectories.csv`, `events.jsonl`) and
//! the trajectories as columns. The GIL is released while anything is
//! planned or stepped, so Python threads run in parallel.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::Path;
use swarmform_sim::run::{metrics_json, run_recorded, RunError};
use swarmform_sim::scenario::ScenarioError as SimScenarioError;
use swarmform_sim::Scenario;

pyo3::create_exception!(
    swarmform,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be run: `file`, `key` and `line` say where."
);

/// Where the scenario comes from.
enum Source {
    Path(String),
    Text { name: String, text: String },
}

impl Source {
    fn of(source: &str, is_path: bool, name: Option<String>) -> Source {
        if is_path {
            Source::Path(source.to_string())
        } else {
            Source::Text {
                name: name.unwrap_or_else(|| "<string>".to_string()),
                text: source.to_string(),
            }
        }
    }

    fn name(&self) -> &str {
        match self {
            Source::Path(p) => p,
            Source::Text { name, .. } => name,
        }
    }

    fn load(&self, overrides: &[String], seed: Option<u64>) -> Result<Scenario, SimScenarioError> {
        let mut s = match self {
            Source::Path(p) => Scenario::load(Path::new(p), overrides)?,
            Source::Text { name, text } => Scenario::from_toml(name, text, overrides)?,
        };
        if let Some(seed) = seed {
            s.seed = seed;
        }
        Ok(s)
    }
}

/// Why a call failed, before it becomes a Python exception.
enum Failure {
    Scenario(SimScenarioError),
    Plan {
        file: String,
        key: String,
        message: String,
        text: String,
    },
    Io(String),
}

impl From<SimScenarioError> for Failure {
    fn from(e: SimScenarioError) -> Failure {
        Failure::Scenario(e)
    }
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Failure {
        let text = e.to_string();
        match e {
            RunError::Plan { file, err } => Failure::Plan {
                file,
                key: err.key.clone(),
                message: err.message.clone(),
                text,
            },
            RunError::Io { .. } => Failure::Io(text),
        }
    }
}

fn scenario_error(
    py: Python<'_>,
    text: String,
    file: String,
    key: Option<String>,
    line: Option<usize>,
    message: String,
) -> PyErr {
    let err = ScenarioError::new_err(text);
    let value = err.value(py);
    // An exception instance takes attributes; these cannot fail.
    let _ = value.setattr("file", file);
    let _ = value.setattr("key", key);
    let _ = value.setattr("line", line);
    let _ = value.setattr("message", message);
    err
}

impl Failure {
    fn into_py(self, py: Python<'_>) -> PyErr {
        match self {
            Failure::Scenario(e) => {
                let text = e.to_string();
                scenario_error(py, text, e.file, e.key, e.line, e.message)
            }
            Failure::Plan {
                file,
                key,
                message,
                text,
            } => scenario_error(py, text, file, Some(key), None, message),
            Failure::Io(text) => PyRuntimeError::new_err(text),
        }
    }
}

/// Loads and validates a scenario; returns `(name, robots, targets,
/// planner, seed, toml)` where `toml` is nothing (a summary only).
#[pyfunction]
#[pyo3(signature = (source, is_path, overrides, name=None))]
fn validate(
    py: Python<'_>,
    source: &str,
    is_path: bool,
    overrides: Vec<String>,
    name: Option<String>,
) -> PyResult<(String, usize, usize, String, u64)> {
    let src = Source::of(source, is_path, name);
    let r = py.detach(|| src.load(&overrides, None));
    match r {
        Ok(s) => Ok((
            s.name.clone(),
            s.start.len(),
            s.target.cells.len(),
            s.planner.kind.name().to_string(),
            s.seed,
        )),
        Err(e) => Err(Failure::from(e).into_py(py)),
    }
}

/// One run, in memory: `(metrics_json, scene_json, trajectories_csv,
/// events_jsonl)`, the bytes the CLI writes for the same scenario and seed.
#[pyfunction]
#[pyo3(signature = (source, is_path, overrides, seed=None, name=None))]
fn run<'py>(
    py: Python<'py>,
    source: &str,
    is_path: bool,
    overrides: Vec<String>,
    seed: Option<u64>,
    name: Option<String>,
) -> PyResult<(String, String, Bound<'py, PyBytes>, Bound<'py, PyBytes>)> {
    let src = Source::of(source, is_path, name);
    let r = py.detach(|| -> Result<_, Failure> {
        let s = src.load(&overrides, seed)?;
        Ok(run_recorded(s, src.name(), &mut |_| {})?)
    });
    match r {
        Ok(rec) => Ok((
            metrics_json(&rec.metrics),
            rec.scene,
            PyBytes::new(py, &rec.trajectories),
            PyBytes::new(py, &rec.events),
        )),
        Err(f) => Err(f.into_py(py)),
    }
}

/// Many runs of one scenario in parallel on `threads` threads (0: one per
/// core): each job is `(overrides, seed)`. Returns each job's
/// `metrics.json` text, in job order; the first job that cannot be set up
/// fails the call before any runs.
#[pyfunction]
#[pyo3(signature = (source, is_path, jobs, threads=0, name=None))]
fn sweep(
    py: Python<'_>,
    source: &str,
    is_path: bool,
    jobs: Vec<(Vec<String>, u64)>,
    threads: usize,
    name: Option<String>,
) -> PyResult<Vec<String>> {
    use rayon::prelude::*;
    let src = Source::of(source, is_path, name);
    let r = py.detach(|| -> Result<Vec<String>, Failure> {
        let scenarios = jobs
            .iter()
            .map(|(o, seed)| src.load(o, Some(*seed)))
            .collect::<Result<Vec<_>, _>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Failure::Io(format!("cannot start the sweep's threads: {e}")))?;
        pool.install(|| {
            scenarios
                .into_par_iter()
                .map(|s| {
                    swarmform_sim::run::run_in_memory(s)
                        .map(|(m, _)| metrics_json(&m))
                        .map_err(|err| {
                            Failure::from(RunError::Plan {
                                file: src.name().to_string(),
                                err,
                            })
                        })
                })
                .collect()
        })
    });
    r.map_err(|f| f.into_py(py))
}

/// The columns of a `trajectories.csv`: every numeric column as
/// little-endian f64 bytes (`robot` too), and `phase` as one byte per row
/// indexing the returned phase names.
#[pyfunction]
fn columns<'py>(
    py: Python<'py>,
    csv: &[u8],
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyBytes>, Vec<String>)> {
    const NUMERIC: usize = 10;
    let text = std::str::from_utf8(csv)
        .map_err(|_| PyValueError::new_err("trajectories are not UTF-8"))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| PyValueError::new_err("trajectories without a header"))?
        .split(',')
        .collect();
    if header.len() != NUMERIC + 1 {
        return Err(PyValueError::new_err(format!(
            "trajectories header {header:?}"
        )));
    }
    let mut cols: Vec<Vec<u8>> = vec![Vec::new(); NUMERIC];
    let mut phase = Vec::new();
    let mut names: Vec<String> = Vec::new();
    for (n, line) in lines.enumerate() {
        let mut fields = line.split(',');
        for col in cols.iter_mut() {
            let v: f64 = fields.next().and_then(|f| f.parse().ok()).ok_or_else(|| {
                PyValueError::new_err(format!("trajectories row {}: {line:?}", n + 2))
            })?;
            col.extend_from_slice(&v.to_le_bytes());
        }
        let p = fields.next().unwrap_or("");
        let code = match names.iter().position(|x| x == p) {
            Some(i) => i,
            None => {
                names.push(p.to_string());
                names.len() - 1
            }
        };
        phase.push(u8::try_from(code).unwrap_or(u8::MAX));
    }
    let dict = PyDict::new(py);
    for (name, col) in header.iter().zip(&cols) {
        dict.set_item(*name, PyBytes::new(py, col))?;
    }
    Ok((dict, PyBytes::new(py, &phase), names))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    Ok(())
}
