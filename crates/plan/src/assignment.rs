//! Optimal assignment of robots to targets.
//!
//! [`min_sum_assignment`] is the Hungarian method with potentials
//! (Kuhn-Munkres, O(n^2 m)) on real costs; [`bottleneck_assignment`]
//! minimises the largest single cost by [`bottleneck_matching`]'s rising
//! threshold, its targets in a k-d tree; [`hopcroft_karp`] is maximum
//! matching.

use crate::bottleneck::bottleneck_matching_in;
pub use crate::bottleneck::{bottleneck_matching, bottleneck_matching_manhattan};
use crate::unreached::Euclidean;
use swarmform_core::Vec2;

/// `target[i]` is the target index given to robot `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Target index per robot.
    pub target: Vec<usize>,
    /// Sum of the costs, m.
    pub total: f64,
    /// Largest single cost, m.
    pub max: f64,
}

fn summarize(target: Vec<usize>, cost: impl Fn(usize, usize) -> f64) -> Assignment {
    let costs: Vec<f64> = target
        .iter()
        .enumerate()
        .map(|(i, &j)| cost(i, j))
        .collect();
    Assignment {
        total: costs.iter().sum(),
        max: costs.iter().cloned().fold(0.0, f64::max),
        target,
    }
}

/// Minimum total Euclidean distance assignment of `robots` to `targets`
/// (each robot gets a distinct target; needs `robots.len() <= targets.len()`).
pub fn min_sum_assignment(robots: &[Vec2], targets: &[Vec2]) -> Assignment {
    let cost = |i: usize, j: usize| robots[i].dist(targets[j]);
    summarize(hungarian(robots.len(), targets.len(), cost), cost)
}

/// The Hungarian method on an `n x m` cost function, `n <= m`. Returns the
/// column of each row. Deterministic: ties go to the lowest column index.
pub fn hungarian(n: usize, m: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    assert!(n <= m, "more rows than columns");
    // 1-based potentials formulation; column 0 is a virtual start.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut row_of = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        row_of[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if row_of[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut col = vec![0usize; n];
    for j in 1..=m {
        if row_of[j] != 0 {
            col[row_of[j] - 1] = j - 1;
        }
    }
    col
}

/// The assignment whose longest robot-to-target distance is smallest
/// (ties among such assignments broken by the matching order, deterministic):
/// [`bottleneck_matching`] on straight-line distances, the targets in a
/// k-d tree ([`Euclidean`]), so that 10,000 robots need neither the
/// 10^8 distances stored nor scanned in every phase.
pub fn bottleneck_assignment(robots: &[Vec2], targets: &[Vec2]) -> Assignment {
    let (n, m) = (robots.len(), targets.len());
    assert!(n <= m, "more robots than targets");
    let cost = |i: usize, j: usize| robots[i].dist(targets[j]);
    let mut pool = Euclidean::new(robots, targets);
    let bits = |i: usize, j: usize| cost(i, j).to_bits();
    // Finite distances and n <= m: there is always a matching (none only
    // for no robots).
    let target = bottleneck_matching_in(n, m, u64::MAX, bits, &mut pool)
        .map(|(_, t)| t)
        .unwrap_or_default();
    summarize(target, cost)
}

/// Maximum bipartite matching (Hopcroft-Karp). `edge(i, j)` says whether
/// left node `i` may match right node `j`. Returns the match of each left node.
pub fn hopcroft_karp(
    n: usize,
    m: usize,
    edge: impl Fn(usize, usize) -> bool,
) -> Vec<Option<usize>> {
    let adj: Vec<Vec<usize>> = (0..n)
        .map(|i| (0..m).filter(|&j| edge(i, j)).collect())
        .collect();
    const FREE: usize = usize::MAX;
    let mut match_l = vec![FREE; n];
    let mut match_r = vec![FREE; m];
    let mut dist = vec![0usize; n];
    loop {
        // BFS layering from free left nodes.
        let mut queue = std::collections::VecDeque::new();
        for i in 0..n {
            if match_l[i] == FREE {
                dist[i] = 0;
                queue.push_back(i);
            } else {
                dist[i] = usize::MAX;
            }
        }
        let mut found = false;
        while let Some(i) = queue.pop_front() {
            for &j in &adj[i] {
                let k = match_r[j];
                if k == FREE {
                    found = true;
                } else if dist[k] == usize::MAX {
                    dist[k] = dist[i] + 1;
                    queue.push_back(k);
                }
            }
        }
        if !found {
            break;
        }
        // DFS augmentations along the layers (iterative, with edge cursors).
        let mut cursor = vec![0usize; n];
        for s in 0..n {
            if match_l[s] != FREE {
                continue;
            }
            let mut stack = vec![s];
            while let Some(&i) = stack.last() {
                if cursor[i] == adj[i].len() {
                    dist[i] = usize::MAX;
                    stack.pop();
                    continue;
                }
                let j = adj[i][cursor[i]];
                cursor[i] += 1;
                let k = match_r[j];
                if k == FREE {
                    augment(&mut stack, j, &mut match_l, &mut match_r);
                    break;
                } else if dist[k] == dist[i] + 1 {
                    stack.push(k);
                }
            }
        }
    }
    match_l
        .into_iter()
        .map(|j| (j != FREE).then_some(j))
        .collect()
}

/// Flips the alternating path on `stack` (left nodes, the last one
/// reaching the free right node `j`): every left node on it takes the
/// right node after it.
fn augment(stack: &mut Vec<usize>, j: usize, match_l: &mut [usize], match_r: &mut [usize]) {
    let mut jj = j;
    while let Some(ii) = stack.pop() {
        let prev = match_l[ii];
        match_l[ii] = jj;
        match_r[jj] = ii;
        jj = prev;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute(robots: &[Vec2], targets: &[Vec2]) -> (f64, f64) {
        fn perms(
            k: usize,
            used: &mut Vec<bool>,
            cur: &mut Vec<usize>,
            out: &mut Vec<Vec<usize>>,
            n: usize,
        ) {
            if cur.len() == n {
                out.push(cur.clone());
                return;
            }
            for j in 0..k {
                if !used[j] {
                    used[j] = true;
                    cur.push(j);
                    perms(k, used, cur, out, n);
                    cur.pop();
                    used[j] = false;
                }
            }
        }
        let mut all = Vec::new();
        perms(
            targets.len(),
            &mut vec![false; targets.len()],
            &mut Vec::new(),
            &mut all,
            robots.len(),
        );
        let mut best_sum = f64::INFINITY;
        let mut best_max = f64::INFINITY;
        for p in all {
            let c: Vec<f64> = p
                .iter()
                .enumerate()
                .map(|(i, &j)| robots[i].dist(targets[j]))
                .collect();
            best_sum = best_sum.min(c.iter().sum());
            best_max = best_max.min(c.iter().cloned().fold(0.0, f64::max));
        }
        (best_sum, best_max)
    }

    #[test]
    fn matches_brute_force_on_random_instances() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..200 {
            let n = rng.gen_range(1..=6);
            let m = rng.gen_range(n..=7);
            let pt = |rng: &mut rand_chacha::ChaCha8Rng| {
                Vec2::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0))
            };
            let robots: Vec<Vec2> = (0..n).map(|_| pt(&mut rng)).collect();
            let targets: Vec<Vec2> = (0..m).map(|_| pt(&mut rng)).collect();
            let (sum, max) = brute(&robots, &targets);
            let a = min_sum_assignment(&robots, &targets);
            let b = bottleneck_assignment(&robots, &targets);
            assert!(
                (a.total - sum).abs() < 1e-9,
                "trial {trial}: {} vs {sum}",
                a.total
            );
            assert!(
                (b.max - max).abs() < 1e-12,
                "trial {trial}: {} vs {max}",
                b.max
            );
            for asg in [&a, &b] {
                let mut t = asg.target.clone();
                t.sort();
                t.dedup();
                assert_eq!(t.len(), n, "targets not distinct");
            }
        }
    }
}
