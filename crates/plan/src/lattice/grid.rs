//! The bounded cell lattice the planner searches: free cells, their
//! 4-neighbours, and breadth-first distances.

use std::collections::VecDeque;

/// A cell's index in a [`Grid`].
pub type Cell = u32;

/// A cell one way out and a cell it may be left for, lattice
/// coordinates (a cell may have several).
pub type OneWay = ((i32, i32), (i32, i32));

/// Marks an unreached cell in a distance field.
pub const FAR: u32 = u32::MAX;

/// A `w x h` block of lattice cells with its lowest corner at lattice
/// coordinates `(c0, r0)`; some cells may be blocked.
///
/// A blocked cell may be one way out: a robot starting on it may leave it
/// for the cells named, and no robot enters it (re-planning, for a robot
/// standing too near a crashed one to turn: it backs straight out along
/// its line; or for one on a cell it may not turn on, which it leaves for
/// any free cell beside it). A free cell may be a dead end: a robot may enter it
/// and stay, but never leave it (re-planning, for a target near enough a
/// crashed robot to stand on but not to turn on: a robot passing through
/// would turn there, or might).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Columns.
    pub w: u32,
    /// Rows.
    pub h: u32,
    /// Lattice column of the grid's first column.
    pub c0: i32,
    /// Lattice row of the grid's first row.
    pub r0: i32,
    blocked: Vec<bool>,
    /// Blocked cells a robot may start on, and the cells it may leave
    /// them for, in order.
    exits: Vec<(Cell, Cell)>,
    /// Per cell, whether it is a dead end (empty: none is).
    ends: Vec<bool>,
}

impl Grid {
    /// The bounding box of `cells` grown by `margin` on every side, with
    /// `obstacles` blocked (those outside the box are ignored).
    pub fn around(cells: &[(i32, i32)], margin: u32, obstacles: &[(i32, i32)]) -> Grid {
        let m = margin as i32;
        let (mut cmin, mut rmin, mut cmax, mut rmax) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        for &(c, r) in cells {
            cmin = cmin.min(c);
            rmin = rmin.min(r);
            cmax = cmax.max(c);
            rmax = rmax.max(r);
        }
        if cells.is_empty() {
            (cmin, rmin, cmax, rmax) = (0, 0, 0, 0);
        }
        let mut g = Grid {
            w: (cmax - cmin + 1 + 2 * m) as u32,
            h: (rmax - rmin + 1 + 2 * m) as u32,
            c0: cmin - m,
            r0: rmin - m,
            blocked: Vec::new(),
            exits: Vec::new(),
            ends: Vec::new(),
        };
        g.blocked = vec![false; g.len()];
        for &o in obstacles {
            if let Some(i) = g.index(o) {
                g.blocked[i as usize] = true;
            }
        }
        g
    }

    /// `self` with each `(cell, exit)` of `exits` blocked but for a robot
    /// starting on `cell`, which may leave it for the exits named for it
    /// alone (a pair with either outside the grid, or not side by side,
    /// is ignored).
    pub fn with_exits(mut self, exits: &[OneWay]) -> Grid {
        for &(from, to) in exits {
            let (Some(a), Some(b)) = (self.index(from), self.index(to)) else {
                continue;
            };
            if self.manhattan(a, b) == 1 {
                self.blocked[a as usize] = true;
                self.exits.push((a, b));
            }
        }
        self.exits.sort_unstable();
        self.exits.dedup();
        self
    }

    /// `self` with the free cells of `ends` dead ends: entered, never left
    /// (those outside the grid are ignored).
    pub fn with_ends(mut self, ends: &[(i32, i32)]) -> Grid {
        for &e in ends {
            if let Some(i) = self.index(e).filter(|&i| !self.blocked(i)) {
                if self.ends.is_empty() {
                    self.ends = vec![false; self.len()];
                }
                self.ends[i as usize] = true;
            }
        }
        self
    }

    /// Whether free cell `i` is a dead end: a robot on it stays.
    pub fn dead_end(&self, i: Cell) -> bool {
        self.ends.get(i as usize).copied().unwrap_or(false)
    }

    /// The cells a robot starting on blocked cell `i` may leave it for
    /// (none where it is not one way out), in order.
    fn exits_of(&self, i: Cell) -> &[(Cell, Cell)] {
        let from = self.exits.partition_point(|e| e.0 < i);
        let to = self.exits.partition_point(|e| e.0 <= i);
        &self.exits[from..to]
    }

    /// Whether blocked cell `i` is one way out: a robot may start on it.
    pub fn one_way_out(&self, i: Cell) -> bool {
        !self.exits_of(i).is_empty()
    }

    /// Whether a robot may start on cell `i`: free, or one way out.
    pub fn may_start(&self, i: Cell) -> bool {
        !self.blocked(i) || self.one_way_out(i)
    }

    /// Number of cells, blocked ones included.
    pub fn len(&self) -> usize {
        self.w as usize * self.h as usize
    }

    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index of lattice cell `(c, r)`, if it is in the grid.
    pub fn index(&self, (c, r): (i32, i32)) -> Option<Cell> {
        let (x, y) = (c - self.c0, r - self.r0);
        (x >= 0 && y >= 0 && (x as u32) < self.w && (y as u32) < self.h)
            .then(|| y as u32 * self.w + x as u32)
    }

    /// Lattice coordinates of cell `i`.
    pub fn coords(&self, i: Cell) -> (i32, i32) {
        (self.c0 + (i % self.w) as i32, self.r0 + (i / self.w) as i32)
    }

    /// Whether cell `i` is blocked.
    pub fn blocked(&self, i: Cell) -> bool {
        self.blocked[i as usize]
    }

    /// The cells a robot on `i` may move to, in a fixed order (+x, +y,
    /// -x, -y): its free 4-neighbours, or, on a cell one way out, its
    /// exits; none from a dead end.
    pub fn neighbours(&self, i: Cell) -> impl Iterator<Item = Cell> + '_ {
        let exits = self.exits_of(i);
        let end = self.dead_end(i);
        self.side_by_side(i)
            .filter(move |&n| {
                if exits.is_empty() {
                    !end
                } else {
                    exits.iter().any(|e| e.1 == n)
                }
            })
            .filter(move |&n| !self.blocked[n as usize])
    }

    /// The cells from which a robot may move to `i`: its free
    /// 4-neighbours but dead ends, and the cells one way out onto it.
    pub fn predecessors(&self, i: Cell) -> impl Iterator<Item = Cell> + '_ {
        let into = !self.blocked[i as usize];
        self.side_by_side(i).filter(move |&n| {
            into && if self.blocked[n as usize] {
                self.exits_of(n).iter().any(|e| e.1 == i)
            } else {
                !self.dead_end(n)
            }
        })
    }

    /// The cells beside `i` a robot may stand on (free, or one way out),
    /// for what robots on cells side by side may do at once.
    pub fn beside(&self, i: Cell) -> impl Iterator<Item = Cell> + '_ {
        self.side_by_side(i).filter(move |&n| self.may_start(n))
    }

    /// Every 4-neighbour of `i` in the grid, in a fixed order.
    fn side_by_side(&self, i: Cell) -> impl Iterator<Item = Cell> {
        let (x, y) = (i % self.w, i / self.w);
        let (w, h) = (self.w, self.h);
        [
            (x + 1 < w).then(|| i + 1),
            (y + 1 < h).then(|| i + w),
            (x > 0).then(|| i - 1),
            (y > 0).then(|| i - w),
        ]
        .into_iter()
        .flatten()
    }

    /// Breadth-first distance, in moves, from the nearest of `sources` to
    /// every cell ([`FAR`] where unreachable).
    pub fn distances(&self, sources: &[Cell]) -> Vec<u32> {
        self.search(sources, false)
    }

    /// Breadth-first distance, in moves, from every cell to the nearest of
    /// `sinks` ([`FAR`] where it cannot reach one). The same as
    /// [`Self::distances`] but where cells are one way out.
    pub fn distances_to(&self, sinks: &[Cell]) -> Vec<u32> {
        self.search(sinks, true)
    }

    fn search(&self, sources: &[Cell], backward: bool) -> Vec<u32> {
        let mut d = vec![FAR; self.len()];
        let mut q = VecDeque::new();
        for &s in sources {
            let usable = if backward {
                !self.blocked(s)
            } else {
                self.may_start(s)
            };
            if d[s as usize] == FAR && usable {
                d[s as usize] = 0;
                q.push_back(s);
            }
        }
        let mut around = Vec::with_capacity(4);
        while let Some(v) = q.pop_front() {
            let next = d[v as usize] + 1;
            around.clear();
            if backward {
                around.extend(self.predecessors(v));
            } else {
                around.extend(self.neighbours(v));
            }
            for &n in &around {
                if d[n as usize] == FAR {
                    d[n as usize] = next;
                    q.push_back(n);
                }
            }
        }
        d
    }

    /// Whether the grid has no blocked cell (then lattice distances are
    /// Manhattan distances).
    pub fn open(&self) -> bool {
        !self.blocked.iter().any(|&b| b) && !self.ends.iter().any(|&e| e)
    }

    /// Manhattan distance between two cells, in moves.
    pub fn manhattan(&self, a: Cell, b: Cell) -> u32 {
        let (ax, ay) = self.coords(a);
        let (bx, by) = self.coords(b);
        ax.abs_diff(bx) + ay.abs_diff(by)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_one_way_out_is_left_for_its_exit_alone_and_never_entered() {
        let g = Grid::around(&[(0, 0), (2, 2)], 0, &[]).with_exits(&[((1, 1), (1, 0))]);
        let (c, exit) = (g.index((1, 1)).unwrap(), g.index((1, 0)).unwrap());
        assert_eq!(g.neighbours(c).collect::<Vec<_>>(), vec![exit]);
        assert!(g.may_start(c) && g.blocked(c));
        for v in 0..g.len() as Cell {
            assert!(!g.neighbours(v).any(|n| n == c), "{v} enters it");
        }
        assert!(g.predecessors(exit).any(|n| n == c));
        // From it, every cell is reached through its exit; to it, none.
        let from = g.distances(&[c]);
        assert_eq!(from[g.index((1, 2)).unwrap() as usize], 5);
        assert_eq!(g.distances(&[g.index((1, 2)).unwrap()])[c as usize], FAR);
        // To a target, the way round from it is counted the same.
        let to = g.distances_to(&[g.index((1, 2)).unwrap()]);
        assert_eq!(to[c as usize], 5);
        assert!(!g.open());
    }

    #[test]
    fn a_dead_end_is_entered_and_never_left() {
        let g = Grid::around(&[(0, 0), (2, 0)], 0, &[]).with_ends(&[(1, 0)]);
        let [a, end, b] = [(0, 0), (1, 0), (2, 0)].map(|c| g.index(c).unwrap());
        assert!(g.dead_end(end) && !g.blocked(end) && g.may_start(end));
        assert_eq!(g.neighbours(end).count(), 0);
        assert!(g.neighbours(a).any(|n| n == end));
        assert!(!g.predecessors(b).any(|n| n == end));
        // A row cut in two by it: each side reaches it, not the other side.
        assert_eq!(g.distances(&[a])[end as usize], 1);
        assert_eq!(g.distances(&[a])[b as usize], FAR);
        assert_eq!(g.distances_to(&[b])[a as usize], FAR);
        assert_eq!(g.distances_to(&[end])[b as usize], 1);
        assert!(!g.open());
    }
}
