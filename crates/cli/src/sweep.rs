//! `swarmform sweep FILE --seeds A..B [--set key=v1,v2 ...] --out DIR`: every
//! seed at every point of the grid the list-valued `--set`s span, in
//! parallel; `runs.csv`, `summary.csv` and summary plots.

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use swarmform_sim::run::run_in_memory;
use swarmform_sim::{Metrics, Scenario};
use swarmform_viz::plots::{write_sweep_plot, SweepPoint};

use crate::BadInput;

/// Arguments of `swarmform sweep`.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `sweep merge`: join the shards of one sweep.
    #[command(subcommand)]
    cmd: Option<SweepCmd>,
    /// Scenario TOML file.
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// Seeds, `A..B` (both included) or one number.
    #[arg(long, default_value = "1..10")]
    seeds: String,
    /// Override a key; a comma-separated list makes a grid axis, e.g.
    /// `--set radio.loss=0,0.1,0.3`. A value in brackets is one array.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    set: Vec<String>,
    /// Output folder.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Run only part K of N of the job list (K from 1), for a cluster's
    /// array job; `sweep merge` joins the parts.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

/// The most runs one sweep (or one shard's whole job list) may have.
pub const MAX_JOBS: u64 = 1_000_000;

/// The most worker threads a sweep starts.
pub const MAX_THREADS: usize = 1024;

fn parse_seeds(s: &str) -> Result<Vec<u64>, BadInput> {
    let bad = || BadInput(format!("--seeds {s:?}: expected A..B or a number"));
    match s.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| bad())?,
                b.trim().parse().map_err(|_| bad())?,
            );
            if a > b {
                return Err(bad());
            }
            if b - a >= MAX_JOBS {
                return Err(BadInput(format!(
                    "--seeds {s:?}: {} seeds; a sweep runs at most {MAX_JOBS}",
                    u128::from(b - a) + 1
                )));
            }
            Ok((a..=b).collect())
        }
        None => Ok(vec![s.trim().parse().map_err(|_| bad())?]),
    }
}

/// The grid: each point is a list of `key=value` overrides.
pub fn grid(sets: &[String]) -> Result<Vec<Vec<String>>, BadInput> {
    let mut points: Vec<Vec<String>> = vec![Vec::new()];
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| BadInput(format!("--set {s}: expected key=value")))?;
        let values: Vec<&str> = if v.trim_start().starts_with('[') {
            vec![v]
        } else {
            v.split(',').collect()
        };
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |val| {
                    let mut q = p.clone();
                    q.push(format!("{}={}", k.trim(), val.trim()));
                    q
                })
            })
            .collect();
    }
    Ok(points)
}

/// `,v1,v2,...`: the values of a grid point's overrides, commas inside a
/// value (an array) written as `;` so the CSV stays rectangular.
fn override_columns(point: &[String]) -> String {
    point
        .iter()
        .map(|o| {
            format!(
                ",{}",
                o.split_once('=').map_or("", |(_, v)| v).replace(',', ";")
            )
        })
        .collect()
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((p * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)]
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// One run's line of `runs.csv`, and what the summary needs of it.
struct Row {
    point: usize,
    line: String,
    completed: bool,
    makespan: Option<f64>,
    collisions: u64,
    err_mean: f64,
    err_max: f64,
}

impl Row {
    fn of(point: usize, overrides: &[String], seed: u64, m: &Metrics) -> Row {
        let line = format!(
            "{point}{},{seed},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            override_columns(overrides),
            m.completed,
            m.outcome,
            m.makespan_s.map_or(String::new(), num),
            num(m.end_time_s),
            m.collisions,
            m.min_separation_m.map_or(String::new(), num),
            num(m.final_error_m.mean),
            num(m.final_error_m.max),
            m.targets_filled,
            m.messages.sent,
            m.messages.delivered,
            m.messages.dropped,
            num(m.lower_bound_s),
            m.sim_steps,
            m.reason
                .as_deref()
                .map_or(String::new(), |r| format!("\"{}\"", r.replace('"', "\"\"")))
        );
        Row {
            point,
            line,
            completed: m.completed,
            makespan: m.makespan_s,
            collisions: m.collisions,
            err_mean: m.final_error_m.mean,
            err_max: m.final_error_m.max,
        }
    }

    /// A line of a shard's `runs.csv` with `keys` override columns. Floats
    /// were written shortest-exact, so they read back bit for bit.
    fn parse(line: &str, keys: usize) -> Option<Row> {
        // point, overrides, seed, completed, outcome, makespan, end time,
        // collisions, min separation, error mean, error max, ...
        let f: Vec<&str> = line.splitn(keys + 12, ',').collect();
        let at = |k: usize| f.get(keys + k).copied();
        let float = |s: Option<&str>| -> Option<f64> { s?.parse().ok() };
        Some(Row {
            point: f.first()?.parse().ok()?,
            line: line.to_string(),
            completed: at(2)? == "true",
            makespan: match at(4)? {
                "" => None,
                v => Some(v.parse().ok()?),
            },
            collisions: at(6)?.parse().ok()?,
            err_mean: float(at(8))?,
            err_max: float(at(9))?,
        })
    }
}

/// The runs of a sweep in job order, written out: `runs.csv`,
/// `summary.csv` and the plot; returns the summary.
fn write_outputs(
    out: &std::path::Path,
    keys: &[String],
    points: &[Vec<String>],
    rows: &[Row],
) -> anyhow::Result<String> {
    std::fs::create_dir_all(out)?;
    let mut runs = String::from("point");
    for k in keys {
        write!(runs, ",{k}")?;
    }
    runs.push_str(RUNS_COLUMNS);
    let mut by_point: Vec<Vec<&Row>> = vec![Vec::new(); points.len()];
    for r in rows {
        writeln!(runs, "{}", r.line)?;
        by_point[r.point].push(r);
    }
    let mut summary = String::from("point");
    for k in keys {
        write!(summary, ",{k}")?;
    }
    summary.push_str(",runs,completion_rate,collision_rate,makespan_mean_s,makespan_p50_s,makespan_p95_s,final_error_mean_m,final_error_max_m\n");
    let mut plot_pts = Vec::new();
    for (p, ms) in by_point.iter().enumerate() {
        if ms.is_empty() {
            continue;
        }
        let n = ms.len() as f64;
        let mut mk: Vec<f64> = ms.iter().filter_map(|m| m.makespan).collect();
        mk.sort_by(f64::total_cmp);
        let mean = if mk.is_empty() {
            f64::NAN
        } else {
            mk.iter().sum::<f64>() / mk.len() as f64
        };
        let completion = ms.iter().filter(|m| m.completed).count() as f64 / n;
        let collision = ms.iter().filter(|m| m.collisions > 0).count() as f64 / n;
        let err_mean = ms.iter().map(|m| m.err_mean).sum::<f64>() / n;
        let err_max = ms.iter().map(|m| m.err_max).fold(0.0, f64::max);
        write!(summary, "{p}{}", override_columns(&points[p]))?;
        writeln!(
            summary,
            ",{},{},{},{},{},{},{},{}",
            ms.len(),
            num(completion),
            num(collision),
            num(mean),
            num(pct(&mk, 0.5)),
            num(pct(&mk, 0.95)),
            num(err_mean),
            num(err_max)
        )?;
        plot_pts.push(SweepPoint {
            label: if points[p].is_empty() {
                "all".into()
            } else {
                points[p]
                    .iter()
                    .map(|o| o.split_once('=').map_or(o.as_str(), |(_, v)| v))
                    .collect::<Vec<_>>()
                    .join(" ")
            },
            completion,
            makespan_mean: mean,
            makespan_p95: pct(&mk, 0.95),
        });
    }
    std::fs::write(out.join("runs.csv"), runs)?;
    std::fs::write(out.join("summary.csv"), &summary)?;
    write_sweep_plot(&plot_pts, out)?;
    Ok(summary)
}

/// The columns of `runs.csv` after the point and its overrides.
const RUNS_COLUMNS: &str = ",seed,completed,outcome,makespan_s,end_time_s,collisions,min_separation_m,final_error_mean_m,final_error_max_m,targets_filled,sent,delivered,dropped,lower_bound_s,sim_steps,reason\n";

/// What a shard's folder says about the sweep it is part of
/// (`shard.json`): `sweep merge` joins only parts of one sweep.
#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
#[serde(deny_unknown_fields)]
struct ShardManifest {
    /// The scenario file, as given.
    file: String,
    /// `--seeds`, as given.
    seeds: String,
    /// `--set`, as given.
    set: Vec<String>,
    /// This part, from 1.
    shard: usize,
    /// Parts in all.
    of: usize,
    /// Jobs of the whole sweep.
    jobs: usize,
}

/// `K/N` with 1 <= K <= N.
fn parse_shard(s: &str) -> Result<(usize, usize), BadInput> {
    let bad = || BadInput(format!("--shard {s:?}: expected K/N with 1 <= K <= N"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// `sweep merge`.
#[derive(clap::Subcommand)]
enum SweepCmd {
    /// Join the folders of every `--shard K/N` of one sweep into the
    /// `runs.csv` and `summary.csv` the unsharded sweep writes.
    Merge(MergeArgs),
}

/// Runs the sweep (or its `--shard`), or `sweep merge`.
pub fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    if let Some(SweepCmd::Merge(m)) = a.cmd {
        return merge(m);
    }
    let (Some(file_path), Some(out)) = (a.file.clone(), a.out.clone()) else {
        return Err(BadInput("sweep needs FILE and --out".into()).into());
    };
    run_sweep(a, &file_path, &out)
}

fn run_sweep(
    a: SweepArgs,
    file_path: &std::path::Path,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let seeds = parse_seeds(&a.seeds)?;
    let points = grid(&a.set)?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    if (points.len() as u64).saturating_mul(seeds.len() as u64) > MAX_JOBS {
        return Err(BadInput(format!(
            "{} grid points x {} seeds is more than {MAX_JOBS} runs",
            points.len(),
            seeds.len()
        ))
        .into());
    }
    if a.threads.is_some_and(|t| t == 0 || t > MAX_THREADS) {
        return Err(BadInput(format!("--threads: give 1 to {MAX_THREADS}")).into());
    }
    let file = file_path.display().to_string();
    // Validate every grid point before running anything.
    let scenarios: Vec<Scenario> = points
        .iter()
        .map(|p| Scenario::load(file_path, p).map_err(|e| BadInput(e.to_string())))
        .collect::<Result<_, _>>()?;
    for s in &scenarios {
        swarmform_sim::Plan::of(s)
            .map_err(|e| BadInput(format!("{file}: key `{}`: {}", e.key, e.message)))?;
    }
    let all: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|p| seeds.iter().map(move |&s| (p, s)))
        .collect();
    // Shard K of N takes every N-th job from the K-th: the parts are
    // disjoint, cover the list, and each has a share of every point.
    let jobs: Vec<(usize, u64)> = match shard {
        None => all.clone(),
        Some((k, n)) => all
            .iter()
            .enumerate()
            .filter(|(j, _)| j % n == k - 1)
            .map(|(_, &job)| job)
            .collect(),
    };
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(jobs.len() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "sweep {pos}/{len} runs [{bar:30}] {elapsed_precise} eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = a.threads {
        pool = pool.num_threads(t.max(1));
    }
    let pool = pool.build()?;
    let results: Vec<Result<Metrics, String>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(p, seed)| {
                let mut s = scenarios[p].clone();
                s.seed = seed;
                let r = run_in_memory(s).map(|(m, _)| m).map_err(|e| e.to_string());
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let keys = keys_of(&a.set);
    let mut rows = Vec::with_capacity(jobs.len());
    for (&(p, seed), r) in jobs.iter().zip(&results) {
        let m = r
            .as_ref()
            .map_err(|e| anyhow::anyhow!("point {p} seed {seed}: {e}"))?;
        rows.push(Row::of(p, &points[p], seed, m));
    }
    let summary = write_outputs(out, &keys, &points, &rows)?;
    let manifest = out.join("shard.json");
    match shard {
        Some((k, n)) => {
            let m = ShardManifest {
                file: file.clone(),
                seeds: a.seeds.clone(),
                set: a.set.clone(),
                shard: k,
                of: n,
                jobs: all.len(),
            };
            std::fs::write(&manifest, serde_json::to_string_pretty(&m)? + "\n")?;
        }
        // A whole sweep is no part of another.
        None => match std::fs::remove_file(&manifest) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e.into()),
            _ => {}
        },
    }
    print!("{summary}");
    println!(
        "{} runs; wrote {}",
        jobs.len(),
        out.join("summary.csv").display()
    );
    Ok(())
}

/// The override keys, in `--set` order.
fn keys_of(set: &[String]) -> Vec<String> {
    set.iter()
        .filter_map(|s| s.split_once('=').map(|(k, _)| k.trim().to_string()))
        .collect()
}

/// Arguments of `swarmform sweep merge`.
#[derive(Args)]
struct MergeArgs {
    /// The folders of every shard of one sweep.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder: `runs.csv` and `summary.csv` as the unsharded sweep
    /// writes them.
    #[arg(long)]
    out: PathBuf,
}

/// Joins the shards of one sweep into the outputs the unsharded sweep
/// would have written.
fn merge(a: MergeArgs) -> anyhow::Result<()> {
    let mut manifests = Vec::new();
    for d in &a.dirs {
        let path = d.join("shard.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            BadInput(format!(
                "{}: {e} (not the folder of a sweep --shard)",
                path.display()
            ))
        })?;
        let m: ShardManifest = serde_json::from_str(&text)
            .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
        manifests.push((d, m));
    }
    let first = &manifests[0].1;
    let same = |m: &ShardManifest| {
        m.file == first.file && m.seeds == first.seeds && m.set == first.set && m.of == first.of
    };
    for (d, m) in &manifests {
        if !same(m) {
            return Err(BadInput(format!(
                "{}: shard {}/{} of another sweep ({} --seeds {} {:?}) than {}/{} ({} --seeds {} {:?})",
                d.display(), m.shard, m.of, m.file, m.seeds, m.set, first.shard, first.of, first.file, first.seeds, first.set
            ))
            .into());
        }
    }
    let mut have: Vec<usize> = manifests.iter().map(|(_, m)| m.shard).collect();
    have.sort_unstable();
    let want: Vec<usize> = (1..=first.of).collect();
    if have != want {
        return Err(BadInput(format!(
            "shards {have:?} given; a sweep in {} parts needs each of {want:?} once",
            first.of
        ))
        .into());
    }
    let points = grid(&first.set)?;
    let seeds = parse_seeds(&first.seeds)?;
    let keys = keys_of(&first.set);
    // Each shard's rows are its jobs in order; job j of the sweep is row
    // j / N of shard j % N + 1.
    let mut parts: Vec<Vec<Row>> = Vec::new();
    for (d, m) in &manifests {
        let path = d.join("runs.csv");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
        let rows: Vec<Row> = text
            .lines()
            .skip(1)
            .enumerate()
            .map(|(i, l)| {
                Row::parse(l, keys.len()).ok_or_else(|| {
                    BadInput(format!(
                        "{}:{}: not a row of this sweep",
                        path.display(),
                        i + 2
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
        let expected = (0..m.jobs).filter(|j| j % m.of == m.shard - 1).count();
        if rows.len() != expected {
            return Err(BadInput(format!(
                "{}: {} runs, shard {}/{} has {expected}",
                path.display(),
                rows.len(),
                m.shard,
                m.of
            ))
            .into());
        }
        parts.push(rows);
    }
    // Order the parts by shard number.
    let mut order: Vec<usize> = (0..manifests.len()).collect();
    order.sort_by_key(|&i| manifests[i].1.shard);
    let mut iters: Vec<std::vec::IntoIter<Row>> = Vec::new();
    let mut taken: Vec<Option<Vec<Row>>> = parts.into_iter().map(Some).collect();
    for &i in &order {
        iters.push(taken[i].take().unwrap_or_default().into_iter());
    }
    let total = points.len() * seeds.len();
    let mut rows = Vec::with_capacity(total);
    for j in 0..total {
        let row = iters[j % first.of]
            .next()
            .ok_or_else(|| BadInput(format!("job {j} missing from the shards")))?;
        if row.point != j / seeds.len() {
            return Err(BadInput(format!(
                "job {j}: a run of point {} where point {} was due",
                row.point,
                j / seeds.len()
            ))
            .into());
        }
        rows.push(row);
    }
    let summary = write_outputs(&a.out, &keys, &points, &rows)?;
    print!("{summary}");
    println!(
        "{} runs from {} shards; wrote {}",
        rows.len(),
        first.of,
        a.out.join("summary.csv").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_the_cartesian_product() {
        let g = grid(&[
            "radio.loss=0,0.1".into(),
            "sensors.estimator=complementary,ekf".into(),
            "start.centroid=[1, 2]".into(),
        ])
        .unwrap();
        assert_eq!(g.len(), 4);
        assert_eq!(
            g[1],
            vec![
                "radio.loss=0",
                "sensors.estimator=ekf",
                "start.centroid=[1, 2]"
            ]
        );
        assert_eq!(parse_seeds("3..5").unwrap(), vec![3, 4, 5]);
        assert!(parse_seeds("5..3").is_err());
    }
}
