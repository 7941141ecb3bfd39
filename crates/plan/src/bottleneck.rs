//! The bottleneck matching: every left node matched to a distinct right
//! node so that the largest cost is least, by a rising threshold, without
//! storing the edges ([`bottleneck_matching`]).

use crate::unreached::{All, Manhattan, Unreached, Visit};

/// A perfect matching of the `n` left nodes into the `m >= n` right ones
/// whose largest cost `cost(i, j)` is smallest, and that cost; `None` if
/// no perfect matching exists below `unreachable`.
///
/// Built for large dense instances (10,000 robots by 10,000 targets): the
/// edges are never stored, only `cost` is asked, and the threshold only
/// grows. It starts at the largest of the nearest costs (no matching does
/// better) with a greedy matching. Each phase then grows a breadth-first
/// forest from the free left nodes over the edges under the threshold,
/// each left node scanning only the right nodes no tree has reached yet,
/// and augments along the first path each tree finds to a free right
/// node (the trees are disjoint, so their paths are too); a tree that has
/// its path stops growing. When no tree finds one, the threshold goes up
/// to the cheapest edge leaving the forest and the forest grows on from
/// there, keeping the matching. Memory is `O(n + m)`.
pub fn bottleneck_matching(
    n: usize,
    m: usize,
    unreachable: u32,
    cost: impl Fn(usize, usize) -> u32,
) -> Option<(u32, Vec<usize>)> {
    if n == 0 {
        return Some((0, Vec::new()));
    }
    bottleneck_matching_in(n, m, unreachable, cost, &mut All::new(m))
}

/// [`bottleneck_matching`] of robots on lattice cells `left` to targets on
/// `right` at Manhattan distances, the targets kept in a k-d tree so that
/// each robot scans only those near it ([`Manhattan`]).
pub fn bottleneck_matching_manhattan(
    left: &[(i32, i32)],
    right: &[(i32, i32)],
) -> Option<(u32, Vec<usize>)> {
    let cost = |i: usize, j: usize| {
        let (a, b) = (left[i], right[j]);
        a.0.abs_diff(b.0) + a.1.abs_diff(b.1)
    };
    if left.is_empty() {
        return Some((0, Vec::new()));
    }
    let mut pool = Manhattan::new(left, right);
    bottleneck_matching_in(left.len(), right.len(), u32::MAX, cost, &mut pool)
}

/// [`bottleneck_matching`] for costs of any order, showing each left node
/// the unreached right nodes that `pool` gives; `None` for no left node.
///
/// Where `pool` offers coarse raises ([`Unreached::coarsen`]), the
/// threshold first rises by those: each raise then admits many edges, and
/// far fewer phases regrow the forest (10,000 robots at straight-line
/// distances: 1,246 phases one edge at a time). The matching found is
/// perfect at a threshold above the bottleneck; the matching kept at the
/// last coarse raise is a maximum one below it, and the search goes on
/// from there with finer raises, down to exact ones, which end at the
/// bottleneck itself.
pub(crate) fn bottleneck_matching_in<C: Ord + Copy>(
    n: usize,
    m: usize,
    unreachable: C,
    cost: impl Fn(usize, usize) -> C,
    pool: &mut impl Unreached<C>,
) -> Option<(C, Vec<usize>)> {
    if n > m {
        return None;
    }
    let mut nearest = Vec::with_capacity(n);
    for i in 0..n {
        let near = (0..m).map(|j| cost(i, j)).min().unwrap_or(unreachable);
        if near >= unreachable {
            return None;
        }
        nearest.push(near);
    }
    let mut t = nearest.iter().copied().max()?;
    let mut matching = Matching {
        left: vec![FREE; n],
        right: vec![FREE; m],
    };
    // Greedy: the left nodes farthest from any right node first, each
    // taking its cheapest free right node under the threshold.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(nearest[i]), i));
    for &i in &order {
        let best = (0..m)
            .filter(|&j| matching.right[j] == FREE)
            .map(|j| (cost(i, j), j))
            .filter(|&(c, _)| c <= t)
            .min();
        if let Some((_, j)) = best {
            matching.left[i] = j;
            matching.right[j] = i;
        }
    }
    let mut level = 0;
    loop {
        match raise(&mut matching, t, unreachable, &cost, pool, level)? {
            Raised::Exact(t) => return Some((t, matching.left)),
            Raised::Past { below, kept } => {
                (t, matching) = (below, kept);
                level += 1;
            }
        }
    }
}

const FREE: usize = usize::MAX;

/// Per left node its right node, and per right node its left node
/// ([`FREE`] for none).
#[derive(Clone)]
struct Matching {
    left: Vec<usize>,
    right: Vec<usize>,
}

/// How [`raise`] ended.
enum Raised<C> {
    /// Every left node matched at the bottleneck, this threshold.
    Exact(C),
    /// Every left node matched, but a coarse raise may have gone past the
    /// bottleneck: `kept` is a maximum matching at threshold `below`,
    /// which is under it.
    Past { below: C, kept: Matching },
}

/// Augments `matching` until every left node is matched, raising the
/// threshold from `t` whenever the alternating forest of the free left
/// nodes reaches no free right node: to the cheapest edge leaving it, or
/// past it by `pool`'s coarse raise of this `level`. `None` if some left
/// node can reach no right node.
fn raise<C: Ord + Copy>(
    matching: &mut Matching,
    mut t: C,
    unreachable: C,
    cost: &impl Fn(usize, usize) -> C,
    pool: &mut impl Unreached<C>,
    level: usize,
) -> Option<Raised<C>> {
    let (n, m) = (matching.left.len(), matching.right.len());
    // Per left node the root of its tree, per right node the left node
    // that reached it, per root whether its tree has augmented.
    let mut root = vec![FREE; n];
    let mut parent = vec![FREE; m];
    let mut done = vec![false; n];
    let mut queue = std::collections::VecDeque::new();
    let mut round = Vec::new();
    let mut heap = std::collections::BinaryHeap::new();
    // The last coarse raise: the exact threshold it rose from, the
    // cheapest edge leaving the forest then, and the matching.
    let mut coarse: Option<(C, C, Matching)> = None;
    loop {
        queue.clear();
        for i in (0..n).filter(|&i| matching.left[i] == FREE) {
            root[i] = i;
            done[i] = false;
            queue.push_back(i);
        }
        if queue.is_empty() {
            // The bottleneck is at least the cheapest edge that left the
            // forest at the last raise: when the matching's longest edge
            // is that one, the coarse raise did not overshoot.
            let longest = (0..n).map(|i| cost(i, matching.left[i])).max();
            return Some(match coarse {
                Some((below, least, kept)) if longest != Some(least) => {
                    Raised::Past { below, kept }
                }
                _ => Raised::Exact(longest.unwrap_or(t)),
            });
        }
        pool.refill();
        round.clear();
        heap.clear();
        let mut augmented = false;
        loop {
            while let Some(i) = queue.pop_front() {
                if done[root[i]] {
                    continue;
                }
                round.push(i);
                let mut free = None;
                pool.scan(i, t, |j| {
                    if cost(i, j) > t {
                        return Visit::Keep;
                    }
                    parent[j] = i;
                    let l = matching.right[j];
                    if l == FREE {
                        free = Some(j);
                        return Visit::Stop;
                    }
                    root[l] = root[i];
                    queue.push_back(l);
                    Visit::Take
                });
                // Flip the tree path ending at the free right node.
                let Some(mut j) = free else { continue };
                loop {
                    let i = parent[j];
                    let prev = matching.left[i];
                    matching.left[i] = j;
                    matching.right[j] = i;
                    if prev == FREE {
                        break;
                    }
                    j = prev;
                }
                done[root[i]] = true;
                augmented = true;
            }
            if augmented {
                break;
            }
            // No tree reached a free right node: the matching is a
            // maximum one at `t`, and the threshold rises to the cheapest
            // edge leaving the forest, and the forest grows on from the
            // left nodes that edge and its equals leave. The heap holds
            // every forest node's cheapest edge out, as it was when last
            // asked: it can only have grown since (the unreached only
            // shrink), so a popped entry still true is the least.
            for &i in &round {
                if let Some(c) = pool.nearest(i, cost) {
                    heap.push(std::cmp::Reverse((c, i)));
                }
            }
            round.clear();
            let (c, i) = loop {
                let std::cmp::Reverse((c, i)) = heap.pop()?;
                match pool.nearest(i, cost) {
                    Some(now) if now > c => heap.push(std::cmp::Reverse((now, i))),
                    Some(now) => break (now, i),
                    None => {}
                }
            };
            if c >= unreachable {
                return None;
            }
            match pool.coarsen(c, level) {
                Some(past) if past > c => {
                    coarse = Some((t, c, matching.clone()));
                    t = t.max(past);
                }
                _ => {
                    coarse = None;
                    t = t.max(c);
                }
            }
            queue.push_back(i);
            while let Some(&std::cmp::Reverse((c, i))) = heap.peek() {
                if c > t {
                    break;
                }
                heap.pop();
                queue.push_back(i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assignment::{bottleneck_assignment, hopcroft_karp};
    use rand::{Rng, SeedableRng};
    use swarmform_core::Vec2;

    /// That `matched` gives every left node a distinct one of `m` right
    /// nodes, each edge `within`.
    fn assert_within(
        matched: &[usize],
        m: usize,
        within: impl Fn(usize, usize) -> bool,
        case: usize,
    ) {
        let mut used = vec![false; m];
        for (i, &j) in matched.iter().enumerate() {
            assert!(within(i, j) && !used[j], "case {case}");
            used[j] = true;
        }
    }

    #[test]
    fn bottleneck_matching_agrees_with_the_threshold_search() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for case in 0..300 {
            let n = rng.gen_range(0..8);
            let m = n + rng.gen_range(0..3);
            const FAR: u32 = 1000;
            let cost: Vec<u32> = (0..n * m)
                .map(|_| {
                    if rng.gen_bool(0.15) {
                        FAR
                    } else {
                        rng.gen_range(0..20)
                    }
                })
                .collect();
            let c = |i: usize, j: usize| cost[i * m + j];
            // The smallest threshold with a perfect matching, by trying each.
            let want = (0..FAR).find(|&t| {
                hopcroft_karp(n, m, |i, j| c(i, j) <= t)
                    .iter()
                    .all(Option::is_some)
            });
            let got = bottleneck_matching(n, m, FAR, c);
            assert_eq!(got.as_ref().map(|g| g.0), want, "case {case}");
            if let Some((t, matched)) = got {
                assert_within(&matched, m, |i, j| c(i, j) <= t, case);
            }
        }
    }

    #[test]
    fn the_manhattan_tree_finds_the_same_bottleneck_as_the_flat_scan() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..300 {
            let n = rng.gen_range(0..40);
            let m = n + rng.gen_range(0..6);
            let side = rng.gen_range(1..12);
            let mut cell = || (rng.gen_range(-side..=side), rng.gen_range(-side..=side));
            let left: Vec<(i32, i32)> = (0..n).map(|_| cell()).collect();
            let right: Vec<(i32, i32)> = (0..m).map(|_| cell()).collect();
            let d = |i: usize, j: usize| {
                left[i].0.abs_diff(right[j].0) + left[i].1.abs_diff(right[j].1)
            };
            let flat = bottleneck_matching(n, m, u32::MAX, d);
            let tree = bottleneck_matching_manhattan(&left, &right);
            assert_eq!(
                flat.as_ref().map(|f| f.0),
                tree.as_ref().map(|t| t.0),
                "case {case}"
            );
            let (t, matched) = tree.expect("n <= m on an open lattice");
            assert_within(&matched, m, |i, j| d(i, j) <= t, case);
        }
    }

    /// The flat scan with coarse raises that double the threshold (twice,
    /// then exact ones): far past the bottleneck, so the search must go
    /// back to the matching kept below it.
    struct Doubling(All);

    impl Unreached<u64> for Doubling {
        fn refill(&mut self) {
            Unreached::<u64>::refill(&mut self.0);
        }
        fn scan(&mut self, i: usize, t: u64, visit: impl FnMut(usize) -> Visit) {
            self.0.scan(i, t, visit);
        }
        fn nearest(&self, i: usize, cost: &impl Fn(usize, usize) -> u64) -> Option<u64> {
            self.0.nearest(i, cost)
        }
        fn coarsen(&self, c: u64, level: usize) -> Option<u64> {
            (level < 2).then(|| (f64::from_bits(c) * 2.0).to_bits())
        }
    }

    #[test]
    fn coarse_raises_past_the_bottleneck_still_end_at_it() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        let mut overshot = 0;
        for case in 0..300 {
            let n = rng.gen_range(1..30);
            let m = n + rng.gen_range(0..4);
            let mut pt = || Vec2::new(rng.gen_range(-4.0..4.0), rng.gen_range(-4.0..4.0));
            let robots: Vec<Vec2> = (0..n).map(|_| pt()).collect();
            let targets: Vec<Vec2> = (0..m).map(|_| pt()).collect();
            let bits = |i: usize, j: usize| robots[i].dist(targets[j]).to_bits();
            let exact = bottleneck_matching_in(n, m, u64::MAX, bits, &mut All::new(m));
            let coarse = bottleneck_matching_in(n, m, u64::MAX, bits, &mut Doubling(All::new(m)));
            let (Some((t, _)), Some((tc, matched))) = (exact, coarse) else {
                panic!("case {case}: no matching");
            };
            assert_eq!(tc, t, "case {case}");
            let max = f64::from_bits(t);
            assert_within(&matched, m, |i, j| robots[i].dist(targets[j]) <= max, case);
            // How often a first raise alone would have been too far.
            let nearest = (0..n)
                .map(|i| (0..m).map(|j| bits(i, j)).min().unwrap_or(0))
                .max()
                .unwrap_or(0);
            overshot += usize::from(f64::from_bits(nearest) * 2.0 > max && nearest < t);
        }
        assert!(
            overshot > 50,
            "only {overshot} cases raised past the bottleneck"
        );
    }

    #[test]
    fn the_euclidean_tree_finds_the_same_bottleneck_as_the_flat_scan() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(13);
        for case in 0..300 {
            let n = rng.gen_range(1..40);
            let m = n + rng.gen_range(0..6);
            // Some on a coarse grid, so that distances tie.
            let coarse = rng.gen_bool(0.5);
            let mut pt = || {
                let (x, y) = (rng.gen_range(-4.0..4.0), rng.gen_range(-4.0..4.0));
                if coarse {
                    Vec2::new(f64::round(x), f64::round(y))
                } else {
                    Vec2::new(x, y)
                }
            };
            let robots: Vec<Vec2> = (0..n).map(|_| pt()).collect();
            let targets: Vec<Vec2> = (0..m).map(|_| pt()).collect();
            let bits = |i: usize, j: usize| robots[i].dist(targets[j]).to_bits();
            let flat = bottleneck_matching_in(n, m, u64::MAX, bits, &mut All::new(m))
                .map(|(t, _)| f64::from_bits(t));
            let tree = bottleneck_assignment(&robots, &targets);
            assert_eq!(flat, Some(tree.max), "case {case}");
            let max = tree.max;
            assert_within(
                &tree.target,
                m,
                |i, j| robots[i].dist(targets[j]) <= max,
                case,
            );
        }
    }
}
