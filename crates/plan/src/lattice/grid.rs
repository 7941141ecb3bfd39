//! The bounded cell lattice the planner searches: free cells, their
//! 4-neighbours, and breadth-first distances.

use std::collections::VecDeque;

/// A cell's index in a [`Grid`].
pub type Cell = u32;

/// Marks an unreached cell in a distance field.
pub const FAR: u32 = u32::MAX;

/// A `w x h` block of lattice cells with its lowest corner at lattice
/// coordinates `(c0, r0)`; some cells may be blocked.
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
        };
        g.blocked = vec![false; g.len()];
        for &o in obstacles {
            if let Some(i) = g.index(o) {
                g.blocked[i as usize] = true;
            }
        }
        g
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

    /// The free 4-neighbours of `i`, in a fixed order (+x, +y, -x, -y).
    pub fn neighbours(&self, i: Cell) -> impl Iterator<Item = Cell> + '_ {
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
        .filter(move |&n| !self.blocked[n as usize])
    }

    /// Breadth-first distance, in moves, from the nearest of `sources` to
    /// every cell ([`FAR`] where unreachable).
    pub fn distances(&self, sources: &[Cell]) -> Vec<u32> {
        let mut d = vec![FAR; self.len()];
        let mut q = VecDeque::new();
        for &s in sources {
            if d[s as usize] == FAR && !self.blocked(s) {
                d[s as usize] = 0;
                q.push_back(s);
            }
        }
        while let Some(v) = q.pop_front() {
            let next = d[v as usize] + 1;
            for n in self.neighbours(v) {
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
        !self.blocked.iter().any(|&b| b)
    }

    /// Manhattan distance between two cells, in moves.
    pub fn manhattan(&self, a: Cell, b: Cell) -> u32 {
        let (ax, ay) = self.coords(a);
        let (bx, by) = self.coords(b);
        ax.abs_diff(bx) + ay.abs_diff(by)
    }
}
