//! The lattice planner and the bottleneck bounds on square-to-chevron
//! instances (the layout of `scripts/swarm.py`: a side x side square two
//! rows below a chevron of as many cells, on one lattice), with divan:
//! `cargo bench -p swarmform-plan --bench lattice`.

use swarmform_core::{Footprint, Vec2};
use swarmform_plan::assignment::{bottleneck_assignment, bottleneck_matching_manhattan};
use swarmform_plan::lattice::{flow::Moves, plan_lattice, LatticeInput, Paths, ARC_BUDGET};

const CELL: f64 = 0.25;

/// Lattice cells.
type Cells = Vec<(i32, i32)>;

fn main() {
    divan::main();
}

/// Start and target cells of `n` robots (`n` a square).
fn instance(n: usize) -> (Cells, Cells) {
    let side = (n as f64).sqrt().round() as i32;
    // The chevron's factorisation nearest the paper's 4 x 9 arrowhead.
    let (w, h) = (1..=n)
        .filter(|&w| n.is_multiple_of(w))
        .map(|w| (w as i32, (n / w) as i32))
        .min_by(|a, b| {
            let score = |(w, h): (i32, i32)| (f64::from(w) / f64::from(h) / (4.0 / 9.0)).ln().abs();
            score(*a).total_cmp(&score(*b))
        })
        .unwrap_or((1, n as i32));
    let targets = (0..h)
        .flat_map(|r| (0..w).map(move |c| (c + r.min(h - 1 - r), r)))
        .collect();
    let left = (w + h / 2 - side) / 2;
    let starts = (0..side)
        .flat_map(|r| (0..side).map(move |c| (left + c, -2 - side + r)))
        .collect();
    (starts, targets)
}

fn at((c, r): (i32, i32)) -> Vec2 {
    Vec2::new(f64::from(c) * CELL, f64::from(r) * CELL)
}

#[divan::bench(args = [144, 400, 1_024], sample_count = 3)]
fn plan(bencher: divan::Bencher, n: usize) {
    let (starts, targets) = instance(n);
    let starts: Vec<Vec2> = starts.into_iter().map(at).collect();
    let headings = vec![std::f64::consts::FRAC_PI_2; n];
    let input = LatticeInput {
        starts: &starts,
        headings: &headings,
        footprint: Footprint {
            length: 0.138,
            width: 0.178,
        },
        clearance: 0.01,
        turn_margin: 0.0,
        targets: &targets,
        cell: CELL,
        origin: Vec2::ZERO,
        margin: 4,
        obstacles: &[],
        exits: &[],
        ends: &[],
        cells: None,
        arc_budget: ARC_BUDGET,
        moves: Moves::Alternating,
        paths: Paths::Flow,
        follow: true,
        sight: None,
    };
    bencher.bench_local(|| plan_lattice(&input).map(|p| p.makespan));
}

#[divan::bench(args = [1_024, 4_096, 10_000], sample_count = 3)]
fn lattice_bound(bencher: divan::Bencher, n: usize) {
    let (starts, targets) = instance(n);
    bencher.bench_local(|| bottleneck_matching_manhattan(&starts, &targets).map(|b| b.0));
}

#[divan::bench(args = [1_024, 4_096, 10_000], sample_count = 3)]
fn straight_line_bound(bencher: divan::Bencher, n: usize) {
    let (starts, targets) = instance(n);
    let (starts, targets): (Vec<Vec2>, Vec<Vec2>) = (
        starts.into_iter().map(at).collect(),
        targets.into_iter().map(at).collect(),
    );
    bencher.bench_local(|| bottleneck_assignment(&starts, &targets).max);
}
