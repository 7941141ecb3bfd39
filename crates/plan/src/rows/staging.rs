//! Staging (ours): the paper's Phase 1 routes are axis-aligned and the
//! protocol has no avoidance, so they need the moving robots wholly below
//! or above the target area, a cell clear of it. Any other layout is first
//! "staged": (1) a robot standing within a cell of the target's columns
//! slides along its own line until it is two cells clear of them, toward
//! the side with no Phase 0 robot in the way; (2) once every robot has done
//! that, all step together straight down (or up, if shorter) out of the
//! target's lines.

use super::{bbox, RowsError, STAGING_SPREAD, STAGING_STAGGER_S};
use swarmform_core::Vec2;

/// Where every robot stands after staging, and each one's staging steps.
pub(crate) struct Staging {
    starts: Vec<Vec2>,
    phase0: Vec<bool>,
    /// Each robot's slide along its line, m.
    step1: Vec<f64>,
    /// The step out of the target's lines, m (0: none).
    pub shift: f64,
    /// Whether anyone stages.
    staged_any: bool,
    /// Lines of moving robots, in the order of the step's spread.
    step_lines: Vec<i64>,
    /// Lines of moving robots, front first.
    lines: Vec<i64>,
    /// y of the target's first cell and the cell, m: lines are counted from
    /// it.
    y0: f64,
    c: f64,
    /// Every robot's position once staged (its start if it does not
    /// stage), m.
    pub staged: Vec<Vec2>,
}

impl Staging {
    /// Plans staging for the `moving` robots (not `phase0`).
    pub fn plan(
        starts: &[Vec2],
        targets: &[Vec2],
        phase0: &[bool],
        moving: &[usize],
        c: f64,
    ) -> Result<Staging, RowsError> {
        let n = starts.len();
        let (tx0, tx1, ty0, ty1) = bbox(targets);
        let mut step1 = vec![0.0; n];
        let line_of = |p: Vec2| ((p.y - targets[0].y) / c).round() as i64;
        let (inner_l, inner_r) = (tx0 - 2.0 * c, tx1 + 2.0 * c);
        let mut groups: std::collections::BTreeMap<(i64, i8), Vec<usize>> = Default::default();
        let clear_of_lines = |pts: &[Vec2]| {
            let (_, _, my0, my1) = bbox(pts);
            pts.is_empty() || my1 + c <= ty0 + 1e-9 || my0 - c >= ty1 - 1e-9
        };
        let needs_staging = !clear_of_lines(&moving.iter().map(|&i| starts[i]).collect::<Vec<_>>());
        for &i in moving.iter().filter(|_| needs_staging) {
            let p = starts[i];
            // Already a cell clear of the target's columns: it can step down.
            if p.x <= tx0 - c + 1e-9 || p.x >= tx1 + c - 1e-9 {
                continue;
            }
            let blocked = |dir: f64| {
                (0..n).any(|j| {
                    phase0[j] && line_of(starts[j]) == line_of(p) && dir * (starts[j].x - p.x) > 0.0
                })
            };
            let prefer_left = p.x - inner_l <= inner_r - p.x;
            let dir = match (blocked(-1.0), blocked(1.0)) {
                (false, false) => {
                    if prefer_left {
                        -1
                    } else {
                        1
                    }
                }
                (false, true) => -1,
                (true, false) => 1,
                (true, true) => return Err(RowsError::NoExit { robot: i }),
            };
            groups.entry((line_of(p), dir)).or_default().push(i);
        }
        let exiting: Vec<usize> = groups.values().flatten().copied().collect();
        for ((line, dir), members) in &groups {
            let d = *dir as f64;
            // Slide the group rigidly until its innermost robot is two cells
            // out, pushing the moving robots beyond it along, so that the line
            // keeps its order and spacing.
            let innermost = members
                .iter()
                .map(|&i| starts[i].x)
                .min_by(|a, b| (d * a).total_cmp(&(d * b)))
                .unwrap_or(0.0);
            let dx = if d < 0.0 {
                inner_l - innermost
            } else {
                inner_r - innermost
            };
            for &i in moving {
                let p = starts[i];
                let beyond = line_of(p) == *line && d * (p.x - innermost) >= -1e-9;
                if beyond && (members.contains(&i) || !exiting.contains(&i)) {
                    step1[i] = dx;
                }
            }
        }
        // (ours) While sliding, spread each line's moving robots to
        // STAGING_SPREAD x their spacing, away from the target: staged robots
        // turn in place next to each other, and at 0.25 m two estimates 2 cm
        // off leave less than the 0.2015 m a turning Burger needs beside one
        // facing across.
        if needs_staging {
            let tcx = 0.5 * (tx0 + tx1);
            let mut lines_dirs: std::collections::BTreeMap<(i64, i8), Vec<usize>> =
                Default::default();
            for &i in moving {
                let x = starts[i].x + step1[i];
                let d: i8 = if x >= tcx { 1 } else { -1 };
                lines_dirs
                    .entry((line_of(starts[i]), d))
                    .or_default()
                    .push(i);
            }
            for ((_, d), members) in &lines_dirs {
                let d = *d as f64;
                let anchor = members
                    .iter()
                    .map(|&i| starts[i].x + step1[i])
                    .min_by(|a, b| (d * a).total_cmp(&(d * b)))
                    .unwrap_or(0.0);
                for &i in members {
                    let x = starts[i].x + step1[i];
                    step1[i] += (x - anchor) * (STAGING_SPREAD - 1.0);
                }
            }
        }
        let mut shift = 0.0;
        let after1: Vec<Vec2> = moving
            .iter()
            .map(|&i| starts[i] + Vec2::new(step1[i], 0.0))
            .collect();
        if !clear_of_lines(&after1) {
            let (_, _, my0, my1) = bbox(&after1);
            let down = ty0 - c - my1;
            let up = ty1 + c - my0;
            shift = if down.abs() <= up.abs() { down } else { up };
        }
        let staged_any = shift != 0.0 || step1.iter().any(|&d| d != 0.0);
        // The step out of the target's lines spreads the lines too: the line
        // nearest the target steps `shift`, each one farther steps a further
        // (STAGING_SPREAD - 1) cells, so 0.25 m between lines becomes 0.3 m.
        let mut step_lines: Vec<i64> = moving.iter().map(|&i| line_of(starts[i])).collect();
        step_lines.sort_unstable();
        step_lines.dedup();
        let mut st = Staging {
            starts: starts.to_vec(),
            phase0: phase0.to_vec(),
            step1,
            shift,
            staged_any,
            step_lines,
            lines: Vec::new(),
            y0: targets[0].y,
            c,
            staged: Vec::new(),
        };
        st.staged = (0..n)
            .map(|i| st.waypoints(i).last().copied().unwrap_or(starts[i]))
            .collect();
        // Lines step out of the target's lines front first, STAGING_STAGGER_S
        // apart: robots that slid must turn before they step, and a line that
        // needs no turn would otherwise run into the one ahead of it.
        let mut lines: Vec<i64> = moving.iter().map(|&i| line_of(starts[i])).collect();
        lines.sort_unstable();
        lines.dedup();
        if shift > 0.0 {
            lines.reverse();
        }
        st.lines = lines;
        Ok(st)
    }

    fn line_of(&self, p: Vec2) -> i64 {
        ((p.y - self.y0) / self.c).round() as i64
    }

    /// How much further than `shift` robot `i`'s line steps out: the line
    /// nearest the target steps `shift`, each one farther a further
    /// (STAGING_SPREAD - 1) cells, so 0.25 m between lines becomes 0.3 m.
    fn extra(&self, i: usize) -> f64 {
        let l = self.line_of(self.starts[i]);
        let rank = if self.shift < 0.0 {
            self.step_lines.iter().rev().position(|&x| x == l)
        } else {
            self.step_lines.iter().position(|&x| x == l)
        };
        self.shift.signum() * rank.unwrap_or(0) as f64 * self.c * (STAGING_SPREAD - 1.0)
    }

    /// Robot `i`'s staging waypoints (none if nobody stages or it is in
    /// Phase 0).
    pub fn waypoints(&self, i: usize) -> Vec<Vec2> {
        if !self.staged_any || self.phase0[i] {
            return Vec::new();
        }
        let p = self.starts[i];
        vec![
            Vec2::new(p.x + self.step1[i], p.y),
            Vec2::new(
                p.x + self.step1[i],
                p.y + self.shift
                    + if self.shift != 0.0 {
                        self.extra(i)
                    } else {
                        0.0
                    },
            ),
        ]
    }

    /// When robot `i` may start each staging step, s after the one before.
    pub fn delays(&self, i: usize) -> Vec<f64> {
        if !self.staged_any || self.phase0[i] {
            return Vec::new();
        }
        let rank = self
            .lines
            .iter()
            .position(|&l| l == self.line_of(self.starts[i]))
            .unwrap_or(0);
        vec![0.0, rank as f64 * STAGING_STAGGER_S]
    }
}
