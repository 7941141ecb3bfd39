//! `swarmform plan`: the offline plan alone, without a run.

use crate::BadInput;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use swarmform_sim::plan::Plan;
use swarmform_sim::scenario::{Moves, Paths};
use swarmform_sim::Scenario;

/// Arguments of `swarmform plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// Scenario TOML file.
    file: PathBuf,
    /// Override any scenario key, e.g. --set planner.kind=lattice.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Also print this robot's path and, per cell, whom it waits for.
    #[arg(long)]
    robot: Option<u32>,
    /// Compute the makespan-optimal reference for a plan by target
    /// swapping too (`planner.paths=swap`; minutes at 4,096 robots).
    #[arg(long)]
    reference: bool,
}

/// What `swarmform plan` reports.
#[derive(Serialize)]
struct Summary {
    scenario: String,
    planner: String,
    robots: usize,
    /// The straight-line bound every planner is measured against, s.
    lower_bound_s: f64,
    /// Wall time of planning, s.
    compute_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    lattice: Option<LatticeSummary>,
}

#[derive(Serialize)]
struct LatticeSummary {
    /// Columns and rows of the lattice searched.
    grid: [u32; 2],
    /// The rigid shift onto the lattice, m.
    shift_m: [f64; 2],
    /// Longest route, moves (the shift not counted).
    makespan_moves: u32,
    /// The same at full speed, one cell per cell / v_max, plus the shift, s:
    /// what the plan would take without turns, stops or waits.
    makespan_at_v_max_s: f64,
    /// The bottleneck of lattice distances, moves.
    lattice_lower_bound_moves: u32,
    /// Which moves a step allows ("alternating" or "following").
    moves: String,
    /// How the paths were found ("flow" or "swap").
    paths: String,
    /// The makespan-optimal plan's makespan with following allowed
    /// (max-flow, Yu and LaValle), moves: the reference no plan beats.
    optimal_moves: Option<u32>,
    /// Why the reference has no number, if it has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    optimal_error: Option<String>,
    /// makespan over the lattice lower bound.
    ratio_to_lower_bound: f64,
    /// makespan over the optimal makespan.
    ratio_to_optimal: Option<f64>,
    /// Wall time of the reference, s.
    reference_compute_s: f64,
    /// Moves of all robots together.
    sum_of_costs: u64,
}

pub fn plan(args: PlanArgs) -> anyhow::Result<()> {
    let scenario = Scenario::load(&args.file, &args.set).map_err(|e| BadInput(e.to_string()))?;
    if let Some(id) = args.robot.filter(|&id| id as usize >= scenario.start.len()) {
        return Err(BadInput(format!(
            "--robot {id}: {} has {} robots",
            args.file.display(),
            scenario.start.len()
        ))
        .into());
    }
    let spinner = std::io::stderr().is_terminal().then(|| {
        let b = ProgressBar::new_spinner();
        b.set_style(
            ProgressStyle::with_template("{spinner} planning {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b.enable_steady_tick(Duration::from_millis(100));
        b
    });
    let t0 = Instant::now();
    let plan = Plan::of(&scenario);
    let compute_s = t0.elapsed().as_secs_f64();
    if let Some(b) = spinner {
        b.finish_and_clear();
    }
    let plan = plan.map_err(|e| BadInput(format!("{}: {e}", args.file.display())))?;
    let t1 = Instant::now();
    let reference = plan.lattice().map(|p| {
        if p.paths == Paths::Swap && !args.reference {
            return Err("skipped with paths by swap (--reference computes it)".to_string());
        }
        swarmform_sim::plan::lattice_plan(&scenario, Moves::Following, Paths::Flow)
            .map_err(|e| e.to_string())
    });
    let reference_compute_s = t1.elapsed().as_secs_f64();
    let lattice = plan.lattice().map(|p| LatticeSummary {
        grid: [p.grid.0, p.grid.1],
        shift_m: [p.shift.x, p.shift.y],
        makespan_moves: p.makespan,
        makespan_at_v_max_s: (p.makespan as f64 * scenario.target.cell + p.shift.norm())
            / scenario.robot.v_max,
        lattice_lower_bound_moves: p.lower_bound,
        moves: format!("{:?}", scenario.planner.moves).to_lowercase(),
        paths: format!("{:?}", p.paths).to_lowercase(),
        optimal_moves: reference
            .as_ref()
            .and_then(|r| r.as_ref().ok())
            .map(|r| r.makespan),
        optimal_error: reference.as_ref().and_then(|r| r.as_ref().err()).cloned(),
        ratio_to_lower_bound: p.makespan as f64 / p.lower_bound.max(1) as f64,
        ratio_to_optimal: reference
            .as_ref()
            .and_then(|r| r.as_ref().ok())
            .map(|r| p.makespan as f64 / r.makespan.max(1) as f64),
        reference_compute_s,
        sum_of_costs: p.sum_of_costs,
    });
    let summary = Summary {
        scenario: scenario.name.clone(),
        planner: scenario.planner.kind.name().to_string(),
        robots: scenario.start.len(),
        lower_bound_s: plan.lower_bound_s,
        compute_s,
        lattice,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}: {} robots, planner {}, planned in {:.3} s; lower bound {:.2} s",
            summary.scenario, summary.robots, summary.planner, compute_s, summary.lower_bound_s
        );
        if let Some(l) = &summary.lattice {
            println!(
                "lattice {} x {}, shift ({:.3}, {:.3}) m; {} steps, paths by {}: makespan {} moves \
                 ({:.1} s at v_max), sum of costs {}; lattice lower bound {} moves (ratio {:.2}); \
                 makespan-optimal with following {} (ratio {}), in {:.3} s",
                l.grid[0],
                l.grid[1],
                l.shift_m[0],
                l.shift_m[1],
                l.moves,
                l.paths,
                l.makespan_moves,
                l.makespan_at_v_max_s,
                l.sum_of_costs,
                l.lattice_lower_bound_moves,
                l.ratio_to_lower_bound,
                l.optimal_moves.map_or_else(
                    || l.optimal_error.clone().unwrap_or_default(),
                    |m| format!("{m} moves")
                ),
                l.ratio_to_optimal.map_or("-".into(), |r| format!("{r:.2}")),
                l.reference_compute_s
            );
        }
    }
    if let Some(id) = args.robot {
        let spec = plan.spec(&scenario, id);
        println!("{}", serde_json::to_string_pretty(&spec.behavior)?);
    }
    Ok(())
}
