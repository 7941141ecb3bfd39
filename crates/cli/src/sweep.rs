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
pub struct SweepArgs {
    /// Scenario TOML file.
    file: PathBuf,
    /// Seeds, `A..B` (both included) or one number.
    #[arg(long, default_value = "1..10")]
    seeds: String,
    /// Override a key; a comma-separated list makes a grid axis, e.g.
    /// `--set radio.loss=0,0.1,0.3`. A value in brackets is one array.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    set: Vec<String>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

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

/// Runs the sweep.
pub fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    let seeds = parse_seeds(&a.seeds)?;
    let points = grid(&a.set)?;
    let file = a.file.display().to_string();
    // Validate every grid point before running anything.
    let scenarios: Vec<Scenario> = points
        .iter()
        .map(|p| Scenario::load(&a.file, p).map_err(|e| BadInput(e.to_string())))
        .collect::<Result<_, _>>()?;
    for s in &scenarios {
        swarmform_sim::Plan::of(s)
            .map_err(|e| BadInput(format!("{file}: key `{}`: {}", e.key, e.message)))?;
    }
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|p| seeds.iter().map(move |&s| (p, s)))
        .collect();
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
    std::fs::create_dir_all(&a.out)?;
    let keys: Vec<String> = a
        .set
        .iter()
        .filter_map(|s| s.split_once('=').map(|(k, _)| k.trim().to_string()))
        .collect();
    let mut runs = String::from("point");
    for k in &keys {
        write!(runs, ",{k}")?;
    }
    runs.push_str(",seed,completed,outcome,makespan_s,end_time_s,collisions,min_separation_m,final_error_mean_m,final_error_max_m,targets_filled,sent,delivered,dropped,lower_bound_s,sim_steps,reason\n");
    let mut by_point: Vec<Vec<&Metrics>> = vec![Vec::new(); points.len()];
    for (&(p, seed), r) in jobs.iter().zip(&results) {
        let m = r
            .as_ref()
            .map_err(|e| anyhow::anyhow!("point {p} seed {seed}: {e}"))?;
        by_point[p].push(m);
        write!(runs, "{p}{}", override_columns(&points[p]))?;
        writeln!(
            runs,
            ",{seed},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
        )?;
    }
    let mut summary = String::from("point");
    for k in &keys {
        write!(summary, ",{k}")?;
    }
    summary.push_str(",runs,completion_rate,collision_rate,makespan_mean_s,makespan_p50_s,makespan_p95_s,final_error_mean_m,final_error_max_m\n");
    let mut plot_pts = Vec::new();
    for (p, ms) in by_point.iter().enumerate() {
        let n = ms.len() as f64;
        let mut mk: Vec<f64> = ms.iter().filter_map(|m| m.makespan_s).collect();
        mk.sort_by(f64::total_cmp);
        let mean = if mk.is_empty() {
            f64::NAN
        } else {
            mk.iter().sum::<f64>() / mk.len() as f64
        };
        let completion = ms.iter().filter(|m| m.completed).count() as f64 / n;
        let collision = ms.iter().filter(|m| m.collisions > 0).count() as f64 / n;
        let err_mean = ms.iter().map(|m| m.final_error_m.mean).sum::<f64>() / n;
        let err_max = ms.iter().map(|m| m.final_error_m.max).fold(0.0, f64::max);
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
    std::fs::write(a.out.join("runs.csv"), runs)?;
    std::fs::write(a.out.join("summary.csv"), &summary)?;
    write_sweep_plot(&plot_pts, &a.out)?;
    print!("{summary}");
    println!(
        "{} runs; wrote {}",
        jobs.len(),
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
