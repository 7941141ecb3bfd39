use super::flow;
use super::grid::{Cell, Grid};
use super::schedule::{check, order, routes, uncycle};
use super::*;
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;
use swarmform_core::{Footprint, Reached, Stage};

const UP: [f64; 2048] = [std::f64::consts::FRAC_PI_2; 2048];

fn burger() -> Footprint {
    Footprint {
        length: 0.138,
        width: 0.178,
    }
}

pub(super) fn input<'a>(starts: &'a [Vec2], targets: &'a [(i32, i32)]) -> LatticeInput<'a> {
    LatticeInput {
        starts,
        headings: &UP[..starts.len()],
        footprint: burger(),
        clearance: 0.01,
        turn_margin: 0.0,
        targets,
        cell: 0.25,
        origin: Vec2::ZERO,
        margin: 2,
        obstacles: &[],
        exits: &[],
        ends: &[],
        cells: None,
        arc_budget: ARC_BUDGET,
        moves: flow::Moves::Following,
        paths: Paths::Flow,
        follow: true,
        sight: None,
    }
}

#[test]
fn rings_become_waits_and_the_cells_stay_filled() {
    // Four robots on a 2 x 2 square, each moving to the next corner.
    let grid = Grid::around(&[(0, 0), (1, 1)], 0, &[]);
    let at = |c| grid.index(c).unwrap();
    let ring = [at((0, 0)), at((1, 0)), at((1, 1)), at((0, 1))];
    let mut steps = vec![ring.to_vec(), vec![ring[1], ring[2], ring[3], ring[0]]];
    assert!(check(&steps, &grid).is_err());
    uncycle(&mut steps, grid.len());
    check(&steps, &grid).unwrap();
    assert_eq!(steps[1], ring.to_vec());
}

/// Executes a plan's order with robots starting and finishing their
/// turns and moves in random order, each move in three parts (it starts,
/// later it has left its cell, later it arrives); panics if the space two
/// robots may cover at once ever overlaps, or two robots hold one cell,
/// except for a robot driving into a cell behind one driving out of it the
/// same way (rule H5). Those two are kept apart by the speed law (the one
/// behind never gains on the one ahead), which the execution models by
/// letting the one behind arrive only after the one ahead has. Returns
/// whether every robot reached its last cell.
pub(super) fn execute(plan: &LatticePlan, seed: u64) -> bool {
    #[derive(Clone, Copy, PartialEq)]
    enum Doing {
        Standing,
        Turning,
        Moving,
        Leaving,
    }
    let doing_name = |d: Doing| match d {
        Doing::Standing => "standing",
        Doing::Turning => "turning",
        Doing::Moving => "moving",
        Doing::Leaving => "leaving",
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let body = region::Body::of(burger());
    let n = plan.robots.len();
    let mut at = vec![0u32; n];
    let mut doing = vec![Doing::Standing; n];
    let mut facing = vec![Vec2::new(0.0, 1.0); n];
    let key = |p: Vec2| ((p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64);
    let mut held: std::collections::HashMap<(i64, i64), usize> = Default::default();
    let dir = |i: usize, k: usize| {
        let a = &plan.robots[i];
        (k + 1 < a.path.len()).then(|| a.path[k + 1] - a.path[k])
    };
    // turned[j]: robot j will not turn again where it stands.
    let mut turned = vec![false; n];
    let stage = |j: usize, doing: &[Doing], turned: &[bool]| {
        if doing[j] == Doing::Leaving {
            Stage::Left
        } else if turned[j] {
            Stage::Turned
        } else {
            Stage::Reached
        }
    };
    let met = |conds: &[Reached], at: &[u32], doing: &[Doing], turned: &[bool]| {
        conds.iter().all(|w| {
            let j = w.robot as usize;
            (at[j], stage(j, doing, turned)) >= w.progress()
        })
    };
    // Robot j drives out of the cell robot i drives into (or, onto the
    // lattice, from a point at or ahead of where i's leg ends), the same
    // way, on the same line.
    let behind = |i: usize, j: usize, at: &[u32], doing: &[Doing]| {
        let moving = |r: usize| matches!(doing[r], Doing::Moving | Doing::Leaving);
        if !moving(i) || !moving(j) {
            return false;
        }
        let (ki, kj) = (at[i] as usize, at[j] as usize);
        let (pi, pj) = (&plan.robots[i].path, &plan.robots[j].path);
        let (u, v) = (pi[ki + 1] - pi[ki], pj[kj + 1] - pj[kj]);
        u.norm() > 1e-9
            && u.dist(v) < 1e-9
            && (pj[kj] - pi[ki]).cross(u).abs() < 1e-9
            && (pj[kj] - pi[ki + 1]).dot(u) >= -1e-9
    };
    loop {
        let can: Vec<usize> = (0..n)
            .filter(|&i| {
                let a = &plan.robots[i];
                let k = at[i] as usize;
                match doing[i] {
                    Doing::Turning | Doing::Moving => true,
                    // The speed law: it never gains on a robot ahead of it
                    // on its line, so it arrives only once that one has.
                    Doing::Leaving => !(0..n).any(|j| j != i && behind(i, j, &at, &doing)),
                    Doing::Standing => match dir(i, k) {
                        None => false,
                        Some(d) if d.norm() < 1e-9 => met(&a.after[k + 1], &at, &doing, &turned),
                        Some(d) if facing[i].dot(d.normalized()).abs() < 0.999 => {
                            met(&a.turn_after[k], &at, &doing, &turned)
                        }
                        Some(_) => met(&a.after[k + 1], &at, &doing, &turned),
                    },
                }
            })
            .collect();
        if can.is_empty() {
            return (0..n).all(|i| at[i] as usize + 1 == plan.robots[i].path.len());
        }
        let i = can[rng.gen_range(0..can.len())];
        let a = &plan.robots[i];
        let k = at[i] as usize;
        match doing[i] {
            Doing::Turning => {
                facing[i] = dir(i, k).unwrap_or(facing[i]).normalized();
                doing[i] = Doing::Standing;
                turned[i] = true;
            }
            Doing::Moving => doing[i] = Doing::Leaving,
            Doing::Leaving => {
                doing[i] = Doing::Standing;
                if k >= 2 && held.get(&key(a.path[k])) == Some(&i) {
                    held.remove(&key(a.path[k]));
                }
                at[i] += 1;
                turned[i] = false;
            }
            Doing::Standing => {
                let d = dir(i, k).unwrap_or_default();
                if d.norm() < 1e-9 {
                    at[i] += 1;
                    turned[i] = false;
                    continue;
                }
                if facing[i].dot(d.normalized()).abs() < 0.999 {
                    doing[i] = Doing::Turning;
                } else {
                    doing[i] = Doing::Moving;
                    turned[i] = true;
                    if k + 1 >= 2 {
                        if let Some(&j) = held.get(&key(a.path[k + 1])) {
                            assert!(
                                j == i || behind(i, j, &at, &doing),
                                "robot {i} enters the cell robot {j} holds"
                            );
                        }
                        held.insert(key(a.path[k + 1]), i);
                    }
                }
            }
        }
        // Rule S's implications hold: a robot standing where a sighting
        // is due knows the robot waited for has reached at least `implied`.
        for (j, r) in plan.robots.iter().enumerate() {
            let k = at[j];
            for s in r.seen.iter().filter(|_| doing[j] == Doing::Standing) {
                if (s.turn && s.at == k) || (!s.turn && s.at == k + 1) {
                    let b = s.wait.robot as usize;
                    assert!(
                        at[b] >= s.implied,
                        "robot {j} at {k} takes robot {b} (at {}) to have reached {}",
                        at[b],
                        s.implied
                    );
                }
            }
        }
        let space = |j: usize| {
            let p = &plan.robots[j].path;
            let k = at[j] as usize;
            match doing[j] {
                Doing::Standing => body.standing(p[k], facing[j]),
                Doing::Turning => body.turning(p[k]),
                Doing::Moving | Doing::Leaving => body.drive(p[k], p[k + 1]),
            }
        };
        let mine = space(i);
        for j in (0..n).filter(|&j| j != i) {
            assert!(
                region::apart(&mine, &space(j), 0.0)
                    || behind(i, j, &at, &doing)
                    || behind(j, i, &at, &doing),
                "robots {i} (at {}, {:?}, path {:?}) and {j} (at {}, {:?}, path {:?}) may touch",
                at[i],
                doing_name(doing[i]),
                &plan.robots[i].path[..5.min(plan.robots[i].path.len())],
                at[j],
                doing_name(doing[j]),
                &plan.robots[j].path[..5.min(plan.robots[j].path.len())],
            );
        }
    }
}

pub(super) fn paper() -> (Vec<Vec2>, Vec<(i32, i32)>, Vec2) {
    let start = swarmform_core::Shape::builtin("rectangle", Some((6, 6)), 0.25, Vec2::ZERO)
        .unwrap()
        .centred_at(Vec2::new(0.0, -2.0));
    let target = swarmform_core::Shape::builtin("arrowhead", None, 0.25, Vec2::ZERO)
        .unwrap()
        .centred_at(Vec2::ZERO);
    (
        start.positions_reading_order(),
        target.cells.clone(),
        target.origin,
    )
}

#[test]
fn the_paper_is_planned_at_its_lattice_lower_bound() {
    let (starts, targets, origin) = paper();
    let plan = plan_lattice(&LatticeInput {
        origin,
        margin: 4,
        ..input(&starts, &targets)
    })
    .unwrap();
    assert_eq!(plan.makespan, plan.lower_bound);
    assert!(plan.shift.norm() < 0.25 * 0.71, "{:?}", plan.shift);
    // The shift's x legs wait for nobody: they all run at once.
    assert!(plan
        .robots
        .iter()
        .all(|r| r.after[1].is_empty() && r.turn_after[0].is_empty()));
    for seed in 0..50 {
        assert!(execute(&plan, seed), "seed {seed} deadlocked");
    }
}

/// A random instance on a 7 x 6 grid: 2 to 11 robots, shifted off it, and their targets.
pub(super) fn random_instance(rng: &mut rand_chacha::ChaCha8Rng) -> (Vec<Vec2>, Vec<(i32, i32)>) {
    let mut pool: Vec<(i32, i32)> = (0..7).flat_map(|c| (0..6).map(move |r| (c, r))).collect();
    let n = rng.gen_range(2..12);
    let mut take = |rng: &mut rand_chacha::ChaCha8Rng| pool.remove(rng.gen_range(0..pool.len()));
    let starts = (0..n)
        .map(|_| {
            let (c, r) = take(rng);
            Vec2::new(c as f64 * 0.25 + 0.1, r as f64 * 0.25 - 0.05)
        })
        .collect();
    let targets = (0..n).map(|_| take(rng)).collect();
    (starts, targets)
}

#[test]
fn random_instances_execute_in_any_order_without_sharing_a_cell() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for trial in 0..30 {
        let (starts, targets) = random_instance(&mut rng);
        let plan = plan_lattice(&input(&starts, &targets)).unwrap();
        for seed in 0..5 {
            assert!(execute(&plan, seed), "trial {trial} seed {seed} deadlocked");
        }
        let _ = order(
            &routes(&vec![vec![0]]),
            &Grid::around(&[(0, 0)], 0, &[]),
            0,
            true,
        );
    }
}

#[test]
fn target_swapping_fills_every_target_and_executes_in_any_order() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let cells: Vec<(i32, i32)> = (0..7).flat_map(|c| (0..6).map(move |r| (c, r))).collect();
    for trial in 0..40 {
        // Obstacles in half the trials (breadth-first distances), kept
        // off the cells the robots use.
        let mut pool = cells.clone();
        let mut take =
            |rng: &mut rand_chacha::ChaCha8Rng| pool.remove(rng.gen_range(0..pool.len()));
        let n = rng.gen_range(2..14);
        let starts: Vec<Vec2> = (0..n)
            .map(|_| {
                let (c, r) = take(&mut rng);
                Vec2::new(c as f64 * 0.25, r as f64 * 0.25)
            })
            .collect();
        let targets: Vec<(i32, i32)> = (0..n).map(|_| take(&mut rng)).collect();
        let obstacles: Vec<(i32, i32)> = if trial % 2 == 0 {
            Vec::new()
        } else {
            (0..3).map(|_| take(&mut rng)).collect()
        };
        for moves in [flow::Moves::Following, flow::Moves::Alternating] {
            let swap = LatticeInput {
                paths: Paths::Swap,
                obstacles: &obstacles,
                exits: &[],
                ends: &[],
                cells: None,
                moves,
                ..input(&starts, &targets)
            };
            let plan = plan_lattice(&swap).unwrap();
            let flow = plan_lattice(&LatticeInput {
                paths: Paths::Flow,
                ..swap
            })
            .unwrap();
            assert_eq!(plan.paths, Paths::Swap);
            assert!(plan.makespan >= plan.lower_bound, "trial {trial}");
            // The flow is optimal within its steps; swapping cannot beat
            // the following flow.
            if moves == flow::Moves::Following {
                assert!(plan.makespan >= flow.makespan, "trial {trial}");
            }
            let end: BTreeSet<(i32, i32)> = plan
                .robots
                .iter()
                .map(|r| {
                    let p = r.path[r.path.len() - 1];
                    ((p.x / 0.25).round() as i32, (p.y / 0.25).round() as i32)
                })
                .collect();
            assert_eq!(end, targets.iter().copied().collect(), "trial {trial}");
            for seed in 0..5 {
                assert!(execute(&plan, seed), "trial {trial} seed {seed} deadlocked");
            }
        }
    }
}

#[test]
fn a_scattered_start_is_refused_with_the_robot_named() {
    let starts = [Vec2::new(0.0, 0.0), Vec2::new(0.31, 0.0)];
    let targets = [(4, 4), (5, 4)];
    assert_eq!(
        plan_lattice(&input(&starts, &targets)),
        Err(LatticeError::OffLattice { robot: 1 })
    );
}

/// A square of `side x side` robots below a `w x h` chevron (the
/// generator of `scripts/swarm.py`, in Rust for the planner's own tests).
pub(crate) fn square_below_chevron(
    side: u32,
    w: u32,
    h: u32,
) -> (Vec<Vec2>, Vec<(i32, i32)>, Vec2) {
    let cell = 0.25;
    let target = swarmform_core::Shape::builtin("chevron", Some((w, h)), cell, Vec2::ZERO)
        .unwrap()
        .centred_at(Vec2::ZERO);
    let gap = (h as f64 / 2.0 + side as f64 / 2.0 + 1.0) * cell;
    let start = swarmform_core::Shape::builtin("rectangle", Some((side, side)), cell, Vec2::ZERO)
        .unwrap()
        .centred_at(Vec2::new(0.0, -gap));
    (
        start.positions_reading_order(),
        target.cells.clone(),
        target.origin,
    )
}

#[test]
#[ignore = "a measurement: cargo test --release -p swarmform-plan -- --ignored --nocapture"]
fn measure_plans_at_scale() {
    for (side, w, h, moves) in [(12, 8, 18), (20, 16, 25), (32, 16, 64)]
        .into_iter()
        .flat_map(|(a, b, c)| {
            [flow::Moves::Following, flow::Moves::Alternating].map(|m| (a, b, c, m))
        })
    {
        let (starts, targets, origin) = square_below_chevron(side, w, h);
        let t0 = std::time::Instant::now();
        let plan = plan_lattice(&LatticeInput {
            origin,
            margin: 4,
            moves,
            follow: true,
            sight: None,
            ..input(&starts, &targets)
        })
        .unwrap();
        println!(
            "{moves:?} {} robots: makespan {} lower bound {} sum {} grid {:?} in {:.2} s",
            starts.len(),
            plan.makespan,
            plan.lower_bound,
            plan.sum_of_costs,
            plan.grid,
            t0.elapsed().as_secs_f64()
        );
    }
}

#[test]
fn target_swapping_starts_from_the_fewest_moves_within_the_bound() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    for case in 0..100 {
        let n = rng.gen_range(1..7);
        let mut cells: Vec<(i32, i32)> = (0..6).flat_map(|c| (0..6).map(move |r| (c, r))).collect();
        for k in (1..cells.len()).rev() {
            cells.swap(k, rng.gen_range(0..=k));
        }
        let obstacles: Vec<(i32, i32)> = cells[n..n + 3].to_vec();
        let grid = Grid::around(&cells, 1, &obstacles);
        let at = |c: (i32, i32)| grid.index(c).unwrap_or(0);
        let starts: Vec<Cell> = cells[..n].iter().map(|&c| at(c)).collect();
        let targets: Vec<Cell> = cells[n + 3..n + 3 + n + 1].iter().map(|&c| at(c)).collect();
        let (bound, matched) = bottleneck(&grid, &starts, &targets).expect("reachable");
        let goal = fewest_moves_within(&grid, &starts, &targets, bound).expect("small");
        let trips = |g: &[usize]| -> Vec<u32> {
            g.iter()
                .enumerate()
                .map(|(i, &j)| grid.distances(&[targets[j]])[starts[i] as usize])
                .collect()
        };
        let (fewest, first) = (trips(&goal), trips(&matched));
        assert!(fewest.iter().all(|&d| d <= bound), "case {case}");
        let sum = |t: &[u32]| t.iter().sum::<u32>();
        assert!(sum(&fewest) <= sum(&first), "case {case}");
        // Every assignment of n robots to the n + 1 targets, by brute force.
        let d: Vec<Vec<u32>> = targets.iter().map(|&g| grid.distances(&[g])).collect();
        let mut best = u32::MAX;
        let mut stack = vec![(0usize, 0u64, 0u32)];
        while let Some((i, used, total)) = stack.pop() {
            if i == n {
                best = best.min(total);
                continue;
            }
            for (j, dj) in d.iter().enumerate() {
                let c = dj[starts[i] as usize];
                if used & (1 << j) == 0 && c <= bound {
                    stack.push((i + 1, used | (1 << j), total + c));
                }
            }
        }
        assert_eq!(sum(&fewest), best, "case {case}");
        let distinct: BTreeSet<usize> = goal.iter().copied().collect();
        assert_eq!(distinct.len(), n, "case {case}");
    }
}

#[test]
fn two_robots_turning_beside_each_other_to_leave_in_one_step_turn_in_turn() {
    // A column of two robots facing up, each to go up two cells and turn
    // left onto its target (the cells left of the start are blocked);
    // with following, the one behind moves up as the one ahead does, and
    // both leave their cells in one step. Turning at once on neighbouring
    // cells, they leave each other 2.5 cm, less the error of two stops and
    // two estimates (paper-l with target swapping's paths, seed 65,
    // touched): one turns after the other.
    let starts = [Vec2::new(0.25, 0.0), Vec2::new(0.25, 0.25)];
    let targets = [(0, 2), (0, 3)];
    for paths in [Paths::Swap, Paths::Flow] {
        let plan = plan_lattice(&LatticeInput {
            paths,
            obstacles: &[(0, 0), (0, 1)],
            ..input(&starts, &targets)
        })
        .unwrap();
        // Where each robot turns on the lattice (it arrives facing up).
        let turn = |i: usize| {
            let p = &plan.robots[i].path;
            let k0 = onto::ON_LATTICE as usize;
            (k0..p.len() - 1)
                .find(|&k| {
                    let came = if k == k0 {
                        Vec2::new(0.0, 1.0)
                    } else {
                        p[k] - p[k - 1]
                    };
                    let out = p[k + 1] - p[k];
                    out.norm() > 1e-9 && came.cross(out).abs() > 1e-9
                })
                .unwrap()
        };
        let p = |i: usize| &plan.robots[i].path;
        assert_eq!(p(0)[turn(0)], Vec2::new(0.25, 0.5), "{paths:?}: {:?}", p(0));
        assert_eq!(
            p(1)[turn(1)],
            Vec2::new(0.25, 0.75),
            "{paths:?}: {:?}",
            p(1)
        );
        let waits_for = |i: usize, j: usize| {
            plan.robots[i].turn_after[turn(i)]
                .iter()
                .any(|w| w.robot == j as u32 && w.turned && w.index == turn(j) as u32)
        };
        assert!(
            waits_for(0, 1) != waits_for(1, 0),
            "{paths:?}: {:?} {:?}",
            plan.robots[0].turn_after,
            plan.robots[1].turn_after
        );
    }
}
