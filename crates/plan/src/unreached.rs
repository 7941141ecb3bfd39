//! The right nodes one phase of [`crate::assignment::bottleneck_matching`]
//! has not reached yet, and how a left node is shown them.
//!
//! [`All`] shows every left node every unreached right node. [`Manhattan`]
//! and [`Euclidean`] keep the targets in a k-d tree with a count of the
//! unreached in every subtree, so that a robot is shown only the
//! unreached targets near its ball (for Manhattan distances the tree is
//! in rotated coordinates, `u = x + y`, `v = x - y`, where the ball is a
//! square). The targets that few robots reach stay unreached longest, and
//! in a flat list every robot of the forest scans them all again (4,096
//! robots: 3.9e9 distances over the phases of one matching).

use swarmform_core::Vec2;

/// What the scan does with the right node it was shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Visit {
    /// Out of reach: it stays unreached.
    Keep,
    /// Reached: no longer shown in this phase.
    Take,
    /// Reached, and the scan ends.
    Stop,
}

/// The unreached right nodes of a phase, for costs of type `C`.
pub trait Unreached<C> {
    /// Every right node unreached again.
    fn refill(&mut self);
    /// Shows `visit`, in a fixed order, unreached right nodes, among them
    /// every one within `t` of left node `i` (others may be shown too:
    /// `visit` decides).
    fn scan(&mut self, i: usize, t: C, visit: impl FnMut(usize) -> Visit);
    /// The cheapest `cost` from left node `i` to a right node still
    /// unreached; `None` when every one is reached.
    fn nearest(&self, i: usize, cost: &impl Fn(usize, usize) -> C) -> Option<C>;
    /// Where a raise of the threshold to `c` may go instead at `level`
    /// (0 first), past `c` so that a raise admits many edges; `None`
    /// (the default) for exact raises from this level on.
    fn coarsen(&self, c: C, level: usize) -> Option<C> {
        let _ = (c, level);
        None
    }
}

/// Every unreached right node, shown to every left node.
#[derive(Debug, Clone)]
pub struct All {
    m: usize,
    list: Vec<usize>,
}

impl All {
    /// `m` right nodes.
    pub fn new(m: usize) -> All {
        All {
            m,
            list: Vec::with_capacity(m),
        }
    }
}

impl<C: Ord> Unreached<C> for All {
    fn refill(&mut self) {
        self.list.clear();
        self.list.extend(0..self.m);
    }

    fn scan(&mut self, _: usize, _: C, mut visit: impl FnMut(usize) -> Visit) {
        let mut k = 0;
        while k < self.list.len() {
            match visit(self.list[k]) {
                Visit::Keep => k += 1,
                Visit::Take => {
                    self.list.swap_remove(k);
                }
                Visit::Stop => {
                    self.list.swap_remove(k);
                    return;
                }
            }
        }
    }

    fn nearest(&self, i: usize, cost: &impl Fn(usize, usize) -> C) -> Option<C> {
        self.list.iter().map(|&j| cost(i, j)).min()
    }
}

/// Robots on lattice cells and targets on others, at Manhattan distances.
#[derive(Debug, Clone)]
pub struct Manhattan {
    /// Rotated coordinates of the left nodes.
    left: Vec<(f64, f64)>,
    tree: Tree,
}

impl Manhattan {
    /// Left nodes at lattice cells `left`, right nodes at `right`.
    pub fn new(left: &[(i32, i32)], right: &[(i32, i32)]) -> Manhattan {
        let rotate = |&(x, y): &(i32, i32)| {
            let (x, y) = (f64::from(x), f64::from(y));
            (x + y, x - y)
        };
        Manhattan {
            left: left.iter().map(rotate).collect(),
            tree: Tree::new(right.iter().map(rotate).collect()),
        }
    }
}

impl Unreached<u32> for Manhattan {
    fn refill(&mut self) {
        self.tree.refill();
    }

    fn scan(&mut self, i: usize, t: u32, mut visit: impl FnMut(usize) -> Visit) {
        let (u, v) = self.left[i];
        let r = f64::from(t);
        self.tree.walk(0, (u - r, u + r, v - r, v + r), &mut visit);
    }

    fn nearest(&self, i: usize, cost: &impl Fn(usize, usize) -> u32) -> Option<u32> {
        // A Manhattan distance is the largest rotated coordinate difference.
        let (u, v) = self.left[i];
        let chebyshev = |p: (f64, f64)| (p.0 - u).abs().max((p.1 - v).abs());
        self.tree
            .nearest((u, v), Gap::Chebyshev, chebyshev)
            .map(|j| cost(i, j))
    }
}

/// Robots and targets in the plane, at straight-line distances; a cost is
/// the bits of `a.dist(b)` (for distances, which are never negative, the
/// order of the bits is the order of the numbers).
#[derive(Debug, Clone)]
pub struct Euclidean {
    left: Vec<Vec2>,
    tree: Tree,
}

impl Euclidean {
    /// Left nodes at `left`, right nodes at `right`.
    pub fn new(left: &[Vec2], right: &[Vec2]) -> Euclidean {
        Euclidean {
            left: left.to_vec(),
            tree: Tree::new(right.iter().map(|p| (p.x, p.y)).collect()),
        }
    }
}

impl Unreached<u64> for Euclidean {
    fn refill(&mut self) {
        self.tree.refill();
    }

    fn scan(&mut self, i: usize, t: u64, mut visit: impl FnMut(usize) -> Visit) {
        let p = self.left[i];
        // A little over the radius: the exact test is `visit`'s.
        let r = f64::from_bits(t) * (1.0 + 1e-12) + 1e-12;
        self.tree
            .walk(0, (p.x - r, p.x + r, p.y - r, p.y + r), &mut visit);
    }

    /// Raises by 1/32 of the distance, then by 1/1024, then exact ones.
    fn coarsen(&self, c: u64, level: usize) -> Option<u64> {
        let by = [1.0 / 32.0, 1.0 / 1024.0].get(level)?;
        Some((f64::from_bits(c) * (1.0 + by)).to_bits())
    }

    fn nearest(&self, i: usize, cost: &impl Fn(usize, usize) -> u64) -> Option<u64> {
        let p = self.left[i];
        let straight = |q: (f64, f64)| p.dist(Vec2::new(q.0, q.1));
        self.tree
            .nearest((p.x, p.y), Gap::Straight, straight)
            .map(|j| cost(i, j))
    }
}

/// Items per leaf of the tree.
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    /// The items' range in `Tree::items`.
    lo: u32,
    hi: u32,
    /// Bounds of the items' coordinates.
    x: (f64, f64),
    y: (f64, f64),
    /// Children; `u32::MAX` for a leaf.
    kids: (u32, u32),
    unreached: u32,
}

/// A k-d tree of points that can be taken out, and all put back.
#[derive(Debug, Clone)]
struct Tree {
    /// The points in tree order, with their indices.
    items: Vec<(usize, f64, f64)>,
    unreached: Vec<bool>,
    nodes: Vec<Node>,
}

impl Tree {
    fn new(points: Vec<(f64, f64)>) -> Tree {
        let mut items: Vec<(usize, f64, f64)> = points
            .into_iter()
            .enumerate()
            .map(|(j, (x, y))| (j, x, y))
            .collect();
        let mut nodes = Vec::new();
        if !items.is_empty() {
            build(&mut items, 0, &mut nodes);
        }
        Tree {
            unreached: vec![false; items.len()],
            items,
            nodes,
        }
    }

    fn refill(&mut self) {
        self.unreached.fill(true);
        for n in &mut self.nodes {
            n.unreached = n.hi - n.lo;
        }
    }

    /// Shows `visit` the unreached items of subtree `k` whose box meets
    /// `rect` (x0, x1, y0, y1); returns how many it took and whether
    /// `visit` stopped.
    fn walk(
        &mut self,
        k: usize,
        rect: (f64, f64, f64, f64),
        visit: &mut impl FnMut(usize) -> Visit,
    ) -> (u32, bool) {
        let Some(node) = self.nodes.get(k) else {
            return (0, false);
        };
        let (x0, x1, y0, y1) = rect;
        if node.unreached == 0 || node.x.1 < x0 || node.x.0 > x1 || node.y.1 < y0 || node.y.0 > y1 {
            return (0, false);
        }
        let (taken, stop) = if node.kids.0 == u32::MAX {
            let (mut taken, mut stop) = (0, false);
            for p in node.lo as usize..node.hi as usize {
                if !self.unreached[p] {
                    continue;
                }
                match visit(self.items[p].0) {
                    Visit::Keep => continue,
                    Visit::Take => {}
                    Visit::Stop => stop = true,
                }
                self.unreached[p] = false;
                taken += 1;
                if stop {
                    break;
                }
            }
            (taken, stop)
        } else {
            let (a, b) = node.kids;
            let (ta, stop) = self.walk(a as usize, rect, visit);
            if stop {
                (ta, true)
            } else {
                let (tb, stop) = self.walk(b as usize, rect, visit);
                (ta + tb, stop)
            }
        };
        self.nodes[k].unreached -= taken;
        (taken, stop)
    }

    /// The unreached point nearest `p` by `distance`, whose least value
    /// over a box is never below `gap`'s.
    fn nearest(
        &self,
        p: (f64, f64),
        gap: Gap,
        distance: impl Fn((f64, f64)) -> f64,
    ) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        let mut stack = vec![0usize];
        while let Some(k) = stack.pop() {
            let Some(node) = self.nodes.get(k) else {
                continue;
            };
            let off = |lo: f64, hi: f64, z: f64| (lo - z).max(z - hi).max(0.0);
            let (gx, gy) = (off(node.x.0, node.x.1, p.0), off(node.y.0, node.y.1, p.1));
            let near = match gap {
                Gap::Chebyshev => gx.max(gy),
                Gap::Straight => gx.hypot(gy),
            };
            // A little slack for rounding: the box's gap must never hide a
            // nearer point.
            let beaten = best.is_some_and(|(d, _)| near > d * (1.0 + 1e-12) + 1e-12);
            if node.unreached == 0 || beaten {
                continue;
            }
            if node.kids.0 == u32::MAX {
                for q in node.lo as usize..node.hi as usize {
                    let (j, x, y) = self.items[q];
                    if self.unreached[q] {
                        let d = distance((x, y));
                        if best.is_none_or(|(b, bj)| d < b || (d == b && j < bj)) {
                            best = Some((d, j));
                        }
                    }
                }
            } else {
                stack.extend([node.kids.1 as usize, node.kids.0 as usize]);
            }
        }
        best.map(|(_, j)| j)
    }
}

/// How near a box can be to a point.
#[derive(Debug, Clone, Copy)]
enum Gap {
    /// The larger of the per-axis gaps.
    Chebyshev,
    /// The straight-line gap.
    Straight,
}

/// Builds the subtree over `items[..]` (at offset `lo` of the whole) into
/// `nodes`, splitting at the median of the wider coordinate; returns its
/// index.
fn build(items: &mut [(usize, f64, f64)], lo: usize, nodes: &mut Vec<Node>) -> u32 {
    let bounds = |f: fn(&(usize, f64, f64)) -> f64, items: &[(usize, f64, f64)]| {
        items
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                (a.min(z), b.max(z))
            })
    };
    let x = bounds(|p| p.1, items);
    let y = bounds(|p| p.2, items);
    let k = nodes.len() as u32;
    nodes.push(Node {
        lo: lo as u32,
        hi: (lo + items.len()) as u32,
        x,
        y,
        kids: (u32::MAX, u32::MAX),
        unreached: items.len() as u32,
    });
    if items.len() > LEAF {
        let mid = items.len() / 2;
        if x.1 - x.0 >= y.1 - y.0 {
            items.select_nth_unstable_by(mid, |a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        } else {
            items.select_nth_unstable_by(mid, |a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
        }
        let (a, b) = items.split_at_mut(mid);
        let ka = build(a, lo, nodes);
        let kb = build(b, lo + mid, nodes);
        nodes[k as usize].kids = (ka, kb);
    }
    k
}
