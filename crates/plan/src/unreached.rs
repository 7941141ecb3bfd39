//! The right nodes one phase of [`crate::assignment::bottleneck_matching`]
//! has not reached yet, and how a left node is shown them.
//!
//! [`All`] shows every left node every unreached right node. [`Manhattan`]
//! keeps targets on a lattice in a k-d tree in rotated coordinates
//! (`u = x + y`, `v = x - y`, where a Manhattan ball is a square), with a
//! count of the unreached in every subtree, so that a robot is shown only
//! the unreached targets near its ball. The targets that few robots reach
//! are left unreached longest, and in a flat list every robot of the
//! forest scans them all again (4,096 robots: 3.9e9 distances over the
//! phases of one matching).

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

/// The unreached right nodes of a phase.
pub trait Unreached {
    /// Every right node unreached again.
    fn refill(&mut self);
    /// Shows `visit`, in a fixed order, unreached right nodes, among them
    /// every one within `t` of left node `i` (others may be shown too:
    /// `visit` decides).
    fn scan(&mut self, i: usize, t: u32, visit: impl FnMut(usize) -> Visit);
    /// The threshold to try after `t` when no tree found a free right
    /// node, given the cheapest cost above `t` that a scan was shown.
    fn raise(&self, t: u32, seen: u32) -> u32;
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

impl Unreached for All {
    fn refill(&mut self) {
        self.list.clear();
        self.list.extend(0..self.m);
    }

    fn scan(&mut self, _: usize, _: u32, mut visit: impl FnMut(usize) -> Visit) {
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

    fn raise(&self, _: u32, seen: u32) -> u32 {
        // Every unreached node was shown to every left node of the forest.
        seen
    }
}

/// Items per leaf of the tree.
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    /// The items' range in `Manhattan::items`.
    lo: u32,
    hi: u32,
    /// Bounds of the items' rotated coordinates.
    u: (i32, i32),
    v: (i32, i32),
    /// Children; `u32::MAX` for a leaf.
    kids: (u32, u32),
    unreached: u32,
}

/// Left and right nodes on a lattice, at Manhattan distances.
#[derive(Debug, Clone)]
pub struct Manhattan {
    /// Rotated coordinates of the left nodes.
    left: Vec<(i32, i32)>,
    /// Right nodes in tree order, with their rotated coordinates.
    items: Vec<(usize, i32, i32)>,
    unreached: Vec<bool>,
    nodes: Vec<Node>,
}

impl Manhattan {
    /// Left nodes at lattice cells `left`, right nodes at `right`.
    pub fn new(left: &[(i32, i32)], right: &[(i32, i32)]) -> Manhattan {
        let rotate = |&(x, y): &(i32, i32)| (x + y, x - y);
        let mut items: Vec<(usize, i32, i32)> = right
            .iter()
            .map(rotate)
            .enumerate()
            .map(|(j, (u, v))| (j, u, v))
            .collect();
        let mut nodes = Vec::new();
        if !items.is_empty() {
            build(&mut items, 0, &mut nodes);
        }
        Manhattan {
            left: left.iter().map(rotate).collect(),
            unreached: vec![false; items.len()],
            items,
            nodes,
        }
    }

    /// Scans the subtree `k` for items in the square `rect`; returns how
    /// many it took and whether `visit` stopped.
    fn walk(
        &mut self,
        k: usize,
        rect: (i32, i32, i32, i32),
        visit: &mut impl FnMut(usize) -> Visit,
    ) -> (u32, bool) {
        let node = &self.nodes[k];
        let (u0, u1, v0, v1) = rect;
        if node.unreached == 0 || node.u.1 < u0 || node.u.0 > u1 || node.v.1 < v0 || node.v.0 > v1 {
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
}

/// Builds the subtree over `items[..]` (at offset `lo` of the whole) into
/// `nodes`, splitting at the median of the wider coordinate; returns its
/// index.
fn build(items: &mut [(usize, i32, i32)], lo: usize, nodes: &mut Vec<Node>) -> u32 {
    let bounds = |f: fn(&(usize, i32, i32)) -> i32, items: &[(usize, i32, i32)]| {
        items
            .iter()
            .map(f)
            .fold((i32::MAX, i32::MIN), |(a, b), x| (a.min(x), b.max(x)))
    };
    let u = bounds(|p| p.1, items);
    let v = bounds(|p| p.2, items);
    let k = nodes.len() as u32;
    nodes.push(Node {
        lo: lo as u32,
        hi: (lo + items.len()) as u32,
        u,
        v,
        kids: (u32::MAX, u32::MAX),
        unreached: items.len() as u32,
    });
    if items.len() > LEAF {
        let mid = items.len() / 2;
        if u.1 - u.0 >= v.1 - v.0 {
            items.select_nth_unstable_by_key(mid, |p| (p.1, p.2, p.0));
        } else {
            items.select_nth_unstable_by_key(mid, |p| (p.2, p.1, p.0));
        }
        let (a, b) = items.split_at_mut(mid);
        let ka = build(a, lo, nodes);
        let kb = build(b, lo + mid, nodes);
        nodes[k as usize].kids = (ka, kb);
    }
    k
}

impl Unreached for Manhattan {
    fn refill(&mut self) {
        self.unreached.fill(true);
        for n in &mut self.nodes {
            n.unreached = n.hi - n.lo;
        }
    }

    fn scan(&mut self, i: usize, t: u32, mut visit: impl FnMut(usize) -> Visit) {
        if self.nodes.is_empty() {
            return;
        }
        let (u, v) = self.left[i];
        let r = t.min(i32::MAX as u32 / 4) as i32;
        self.walk(0, (u - r, u + r, v - r, v + r), &mut visit);
    }

    fn raise(&self, t: u32, _: u32) -> u32 {
        // Distances are whole moves: none lies strictly between t and t + 1.
        t + 1
    }
}
