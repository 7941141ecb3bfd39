//! The neighbour search of RVO2, reproduced so that [`Mode::Rvo2`] picks
//! the same neighbours in the same order as RVO2 even when distances tie:
//! a k-d tree over single-precision positions, split at the middle of the
//! longer side of each node's box until at most [`LEAF`] agents remain, and
//! queried nearest box first with a range that shrinks once the neighbour
//! list is full.
//!
//! RVO2 keeps the tree's agent order from step to step (each build permutes
//! the previous order in place), and which of two equally distant agents
//! comes first depends on it; so does [`Tree`]. A tree built fresh starts
//! from the agents in id order, as a fresh RVO2 simulator does.
//!
//! [`Mode::Rvo2`]: swarmform_control::avoid::orca::Mode::Rvo2

use swarmform_control::avoid::real::V2;

/// Leaves hold at most this many agents (RVO2's `RVO_MAX_LEAF_SIZE`).
pub const LEAF: usize = 10;

#[derive(Debug, Clone, Copy, Default)]
struct Node {
    begin: usize,
    end: usize,
    left: usize,
    right: usize,
    min_x: f32,
    max_x: f32,
    min_y: f32,
    max_y: f32,
}

/// RVO2's agent k-d tree.
#[derive(Debug, Clone, Default)]
pub struct Tree {
    /// Agent ids in tree order; kept between builds.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

impl Tree {
    /// Rebuilds the tree over `pos` (indexed by agent id).
    pub fn build(&mut self, pos: &[V2<f32>]) {
        if self.order.len() != pos.len() {
            self.order = (0..pos.len() as u32).collect();
        }
        self.nodes.clear();
        if pos.is_empty() {
            return;
        }
        self.nodes.resize(2 * pos.len() - 1, Node::default());
        self.build_node(pos, 0, pos.len(), 0);
    }

    fn build_node(&mut self, pos: &[V2<f32>], begin: usize, end: usize, node: usize) {
        let first = pos[self.order[begin] as usize];
        let mut b = Node {
            begin,
            end,
            min_x: first.x,
            max_x: first.x,
            min_y: first.y,
            max_y: first.y,
            ..Node::default()
        };
        for &id in &self.order[begin + 1..end] {
            let p = pos[id as usize];
            b.max_x = cpp_max(b.max_x, p.x);
            b.min_x = cpp_min(b.min_x, p.x);
            b.max_y = cpp_max(b.max_y, p.y);
            b.min_y = cpp_min(b.min_y, p.y);
        }
        if end - begin > LEAF {
            let vertical = b.max_x - b.min_x > b.max_y - b.min_y;
            let coord = |id: u32| {
                let p = pos[id as usize];
                if vertical {
                    p.x
                } else {
                    p.y
                }
            };
            let split = 0.5f32
                * if vertical {
                    b.max_x + b.min_x
                } else {
                    b.max_y + b.min_y
                };
            // Partition in place: below the split to the left.
            let (mut left, mut right) = (begin, end);
            while left < right {
                while left < right && coord(self.order[left]) < split {
                    left += 1;
                }
                while right > left && coord(self.order[right - 1]) >= split {
                    right -= 1;
                }
                if left < right {
                    self.order.swap(left, right - 1);
                    left += 1;
                    right -= 1;
                }
            }
            if left == begin {
                left += 1;
            }
            b.left = node + 1;
            b.right = node + 2 * (left - begin);
            self.nodes[node] = b;
            self.build_node(pos, begin, left, b.left);
            self.build_node(pos, left, end, b.right);
        } else {
            self.nodes[node] = b;
        }
    }

    /// The at most `max` nearest agents to agent `me` closer than
    /// `sqrt(range_sq)`, nearest first, as (squared distance, id), in the
    /// order RVO2 finds them.
    pub fn neighbours(
        &self,
        pos: &[V2<f32>],
        me: usize,
        range_sq: f32,
        max: usize,
        found: &mut Vec<(f32, u32)>,
    ) {
        found.clear();
        if max == 0 || self.nodes.is_empty() {
            return;
        }
        let mut range_sq = range_sq;
        self.query(pos, me, &mut range_sq, max, 0, found);
    }

    fn query(
        &self,
        pos: &[V2<f32>],
        me: usize,
        range_sq: &mut f32,
        max: usize,
        node: usize,
        found: &mut Vec<(f32, u32)>,
    ) {
        let n = self.nodes[node];
        let p = pos[me];
        if n.end - n.begin <= LEAF {
            for &id in &self.order[n.begin..n.end] {
                insert(pos, me, id, range_sq, max, found);
            }
            return;
        }
        let box_dist_sq = |c: &Node| {
            let a = cpp_max(0.0, c.min_x - p.x);
            let b = cpp_max(0.0, p.x - c.max_x);
            let d = cpp_max(0.0, c.min_y - p.y);
            let e = cpp_max(0.0, p.y - c.max_y);
            a * a + b * b + d * d + e * e
        };
        let d_left = box_dist_sq(&self.nodes[n.left]);
        let d_right = box_dist_sq(&self.nodes[n.right]);
        let (near, d_near, far, d_far) = if d_left < d_right {
            (n.left, d_left, n.right, d_right)
        } else {
            (n.right, d_right, n.left, d_left)
        };
        if d_near < *range_sq {
            self.query(pos, me, range_sq, max, near, found);
            // The range may have shrunk meanwhile.
            if d_far < *range_sq {
                self.query(pos, me, range_sq, max, far, found);
            }
        }
    }
}

/// RVO2's insertion into the sorted, bounded neighbour list: a newcomer
/// goes after the ones it ties with, and a full list narrows the range.
fn insert(
    pos: &[V2<f32>],
    me: usize,
    id: u32,
    range_sq: &mut f32,
    max: usize,
    found: &mut Vec<(f32, u32)>,
) {
    if id as usize == me {
        return;
    }
    let d = (pos[me] - pos[id as usize]).norm_sq();
    if d >= *range_sq {
        return;
    }
    if found.len() < max {
        found.push((d, id));
    }
    let mut i = found.len() - 1;
    while i != 0 && d < found[i - 1].0 {
        found[i] = found[i - 1];
        i -= 1;
    }
    found[i] = (d, id);
    if found.len() == max {
        *range_sq = found[found.len() - 1].0;
    }
}

fn cpp_max(a: f32, b: f32) -> f32 {
    if a < b {
        b
    } else {
        a
    }
}

fn cpp_min(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The same search by brute force: every agent in range, sorted by
    /// squared distance; ties in id order.
    fn brute(pos: &[V2<f32>], me: usize, range_sq: f32, max: usize) -> Vec<(f32, u32)> {
        let mut all: Vec<(f32, u32)> = (0..pos.len())
            .filter(|&j| j != me)
            .map(|j| ((pos[me] - pos[j]).norm_sq(), j as u32))
            .filter(|&(d, _)| d < range_sq)
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(max);
        all
    }

    #[test]
    fn finds_the_nearest_agents_within_range() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut tree = Tree::default();
        let mut found = Vec::new();
        for round in 0..20 {
            let n = 5 + 40 * round;
            let pos: Vec<V2<f32>> = (0..n)
                .map(|_| V2::new(rng.gen_range(0.0..10.0f32), rng.gen_range(0.0..10.0f32)))
                .collect();
            tree.build(&pos);
            for me in 0..n {
                tree.neighbours(&pos, me, 2.25, 10, &mut found);
                let want = brute(&pos, me, 2.25, 10);
                // Random positions do not tie: the distances must agree.
                let got: Vec<f32> = found.iter().map(|f| f.0).collect();
                let exp: Vec<f32> = want.iter().map(|f| f.0).collect();
                assert_eq!(got, exp, "agent {me} of {n}");
            }
        }
    }

    #[test]
    fn ties_follow_the_tree_order_and_the_order_persists() {
        // Four agents at the same distance from agent 0, on a lattice.
        let mut pos = vec![V2::new(5.0f32, 5.0)];
        for (x, y) in [(6.0, 5.0), (4.0, 5.0), (5.0, 6.0), (5.0, 4.0)] {
            pos.push(V2::new(x, y));
        }
        for k in 0..20 {
            pos.push(V2::new(20.0 + k as f32, 20.0));
        }
        let mut tree = Tree::default();
        let mut found = Vec::new();
        tree.build(&pos);
        tree.neighbours(&pos, 0, 4.0, 3, &mut found);
        assert_eq!(found.len(), 3);
        assert!(found.iter().all(|f| f.0 == 1.0));
        let first = found.clone();
        // Rebuilding over the same positions permutes an already
        // partitioned order no further: the same answer.
        tree.build(&pos);
        tree.neighbours(&pos, 0, 4.0, 3, &mut found);
        assert_eq!(found, first);
    }
}
