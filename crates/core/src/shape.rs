//! Shapes on a square lattice: parsing ASCII grids and the built-in shapes.
//!
//! A shape is a set of occupied lattice cells `(col, row)`, with row 0 at the
//! bottom (smallest y), placed in the world by a cell size and the world
//! position of cell `(0, 0)`.

use crate::geom::Vec2;
use serde::{Deserialize, Serialize};

/// The most cells a shape may have: 4 million (a 2,000 x 2,000 block), far
/// beyond any swarm the simulator steps in real time, and a few hundred MB
/// of robots at most.
pub const MAX_CELLS: usize = 4_000_000;

/// What can go wrong when reading or building a shape.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// The grid has no `#` cell.
    #[error("the grid has no '#' cell")]
    Empty,
    /// A grid line is longer or shorter than the first one.
    #[error("grid line {line} has {got} columns but the first line has {want}: a grid must be rectangular")]
    NotRectangular {
        /// 1-based line within the grid text.
        line: usize,
        /// Columns on that line.
        got: usize,
        /// Columns on the first line.
        want: usize,
    },
    /// A character other than `#` or `.`.
    #[error("grid line {line} has {ch:?} at column {col}: only '#' (a cell) and '.' (empty) are allowed")]
    BadChar {
        /// 1-based line within the grid text.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The character found.
        ch: char,
    },
    /// No built-in shape of that name.
    #[error("unknown built-in shape {0:?}; known: {known}", known = BUILTINS.iter().map(|b| b.name).collect::<Vec<_>>().join(", "))]
    UnknownBuiltin(String),
    /// A built-in that needs a size was given none, or a bad one.
    #[error("{0}")]
    BadSize(String),
}

/// A set of lattice cells placed in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    /// Lattice cells `(col, row)`, row 0 at the bottom, sorted by (row, col).
    pub cells: Vec<(i32, i32)>,
    /// Cell size, m.
    pub cell: f64,
    /// World position of cell (0, 0), m.
    pub origin: Vec2,
}

/// A built-in shape: its name, what it is, and whether it takes a size.
pub struct Builtin {
    /// Name used in scenario files.
    pub name: &'static str,
    /// One line for `swarmform shapes`.
    pub about: &'static str,
    /// Whether `width` and `height` (cells) are required.
    pub sized: bool,
    grid: Option<&'static str>,
}

/// The 36-cell chevron of DESIGN.md, pointing +x.
const ARROWHEAD: &str = "\
####....
.####...
..####..
...####.
....####
...####.
..####..
.####...
####....";

/// A 36-cell L: a stem three cells wide, a foot three cells tall.
const L_SHAPE: &str = "\
###...
###...
###...
###...
###...
###...
######
######
######";

/// A 36-cell T: a bar 8 x 3 on a stem 2 x 6.
const T_SHAPE: &str = "\
########
########
########
...##...
...##...
...##...
...##...
...##...
...##...";

/// A 36-cell ring: the one-cell-thick border of a 10 x 10 square.
const RING: &str = "\
##########
#........#
#........#
#........#
#........#
#........#
#........#
#........#
#........#
##########";

/// The built-in shapes, in the order `swarmform shapes` lists them.
pub const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "rectangle",
        about: "width x height cells (needs width and height)",
        sized: true,
        grid: None,
    },
    Builtin {
        name: "chevron",
        about: "an arrowhead of any size: height rows of width cells, each row one cell \
                further out to the middle row and back (4 x 9 is the arrowhead)",
        sized: true,
        grid: None,
    },
    Builtin {
        name: "arrowhead",
        about: "the paper's 36-cell chevron pointing +x",
        sized: false,
        grid: Some(ARROWHEAD),
    },
    Builtin {
        name: "L",
        about: "36-cell L: a 3-wide stem on a 6 x 3 foot",
        sized: false,
        grid: Some(L_SHAPE),
    },
    Builtin {
        name: "T",
        about: "36-cell T: an 8 x 3 bar on a 2 x 6 stem",
        sized: false,
        grid: Some(T_SHAPE),
    },
    Builtin {
        name: "ring",
        about: "36-cell ring: the border of a 10 x 10 square, with an 8 x 8 hole",
        sized: false,
        grid: Some(RING),
    },
];

impl Shape {
    /// Parses an ASCII grid: `#` is a cell, `.` is empty, the first line is
    /// the top. Leading and trailing blank lines and surrounding whitespace on
    /// each line are ignored.
    pub fn parse_grid(text: &str, cell: f64, origin: Vec2) -> Result<Shape, ShapeError> {
        let lines: Vec<&str> = text
            .lines()
            .map(str::trim)
            .skip_while(|l| l.is_empty())
            .collect();
        let lines: Vec<&str> = {
            let end = lines
                .iter()
                .rposition(|l| !l.is_empty())
                .map_or(0, |i| i + 1);
            lines[..end].to_vec()
        };
        if lines.is_empty() {
            return Err(ShapeError::Empty);
        }
        let want = lines[0].chars().count();
        let height = lines.len() as i32;
        let mut cells = Vec::new();
        for (i, line) in lines.iter().enumerate() {
            let got = line.chars().count();
            if got != want {
                return Err(ShapeError::NotRectangular {
                    line: i + 1,
                    got,
                    want,
                });
            }
            for (j, ch) in line.chars().enumerate() {
                match ch {
                    '#' => cells.push((j as i32, height - 1 - i as i32)),
                    '.' => {}
                    _ => {
                        return Err(ShapeError::BadChar {
                            line: i + 1,
                            col: j + 1,
                            ch,
                        })
                    }
                }
            }
        }
        if cells.is_empty() {
            return Err(ShapeError::Empty);
        }
        Ok(Shape::from_cells(cells, cell, origin))
    }

    /// A shape from cells in any order (duplicates removed).
    pub fn from_cells(mut cells: Vec<(i32, i32)>, cell: f64, origin: Vec2) -> Shape {
        cells.sort_by_key(|&(c, r)| (r, c));
        cells.dedup();
        Shape {
            cells,
            cell,
            origin,
        }
    }

    /// A built-in shape by name; `size` is `(width, height)` in cells where
    /// the built-in takes one.
    /// `width x height` is checked against [`MAX_CELLS`] before any cell
    /// is made, so a huge size is an error, not an allocation that aborts
    /// (and no size wraps to a negative coordinate).
    pub fn builtin(
        name: &str,
        size: Option<(u32, u32)>,
        cell: f64,
        origin: Vec2,
    ) -> Result<Shape, ShapeError> {
        let b = BUILTINS
            .iter()
            .find(|b| b.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| ShapeError::UnknownBuiltin(name.to_string()))?;
        match (b.grid, size) {
            (Some(g), None) => Shape::parse_grid(g, cell, origin),
            (Some(_), Some(_)) => Err(ShapeError::BadSize(format!(
                "built-in {:?} has a fixed size: remove width and height",
                b.name
            ))),
            (None, Some((w, h))) if u64::from(w) * u64::from(h) > MAX_CELLS as u64 => {
                Err(ShapeError::BadSize(format!(
                    "built-in {:?} of {w} x {h} cells: at most {MAX_CELLS} cells",
                    b.name
                )))
            }
            (None, Some((w, h))) if w > 0 && h > 0 => {
                let chevron = b.name == "chevron";
                let cells = (0..h as i32)
                    .flat_map(|r| {
                        // A chevron's rows step out by one cell to its
                        // middle row and back.
                        let off = if chevron { r.min(h as i32 - 1 - r) } else { 0 };
                        (0..w as i32).map(move |c| (c + off, r))
                    })
                    .collect();
                Ok(Shape::from_cells(cells, cell, origin))
            }
            (None, Some(_)) => Err(ShapeError::BadSize(format!(
                "built-in {:?} needs width >= 1 and height >= 1",
                b.name
            ))),
            (None, None) => Err(ShapeError::BadSize(format!(
                "built-in {:?} needs width and height (in cells)",
                b.name
            ))),
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether the shape has no cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// World position of a lattice cell's centre, m.
    pub fn cell_pos(&self, (c, r): (i32, i32)) -> Vec2 {
        self.origin + Vec2::new(c as f64 * self.cell, r as f64 * self.cell)
    }

    /// World positions of every cell in reading order: top line first, left
    /// to right. This is the order robots are numbered in (DESIGN.md).
    pub fn positions_reading_order(&self) -> Vec<Vec2> {
        let mut cells = self.cells.clone();
        cells.sort_by_key(|&(c, r)| (-r, c));
        cells.into_iter().map(|c| self.cell_pos(c)).collect()
    }

    /// Mean of the cell centres, m.
    pub fn centroid(&self) -> Vec2 {
        let n = self.cells.len().max(1) as f64;
        let s = self
            .cells
            .iter()
            .fold(Vec2::ZERO, |acc, &c| acc + self.cell_pos(c));
        s * (1.0 / n)
    }

    /// The same cells moved so that their centroid lies at `c`.
    pub fn centred_at(&self, c: Vec2) -> Shape {
        let shift = c - self.centroid();
        Shape {
            origin: self.origin + shift,
            ..self.clone()
        }
    }

    /// The shape as an ASCII grid, top line first.
    pub fn to_ascii(&self) -> String {
        let (c0, c1) = min_max(self.cells.iter().map(|c| c.0));
        let (r0, r1) = min_max(self.cells.iter().map(|c| c.1));
        let mut out = String::new();
        for r in (r0..=r1).rev() {
            for c in c0..=c1 {
                out.push(
                    if self
                        .cells
                        .binary_search_by_key(&(r, c), |&(c, r)| (r, c))
                        .is_ok()
                    {
                        '#'
                    } else {
                        '.'
                    },
                );
            }
            out.push('\n');
        }
        out
    }

    /// Whether some empty cell is enclosed by the shape, i.e. cannot reach the
    /// outside of the bounding box through 4-connected empty cells.
    pub fn has_hole(&self) -> bool {
        let (c0, c1) = min_max(self.cells.iter().map(|c| c.0));
        let (r0, r1) = min_max(self.cells.iter().map(|c| c.1));
        let (w, h) = ((c1 - c0 + 3) as usize, (r1 - r0 + 3) as usize);
        let mut filled = vec![false; w * h];
        for &(c, r) in &self.cells {
            filled[(r - r0 + 1) as usize * w + (c - c0 + 1) as usize] = true;
        }
        let mut seen = vec![false; w * h];
        let mut stack = vec![0usize];
        seen[0] = true;
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let mut push = |j: usize| {
                if !filled[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                push(i - 1);
            }
            if x + 1 < w {
                push(i + 1);
            }
            if y > 0 {
                push(i - w);
            }
            if y + 1 < h {
                push(i + w);
            }
        }
        (0..w * h).any(|i| !filled[i] && !seen[i])
    }
}

fn min_max(it: impl Iterator<Item = i32>) -> (i32, i32) {
    it.fold((i32::MAX, i32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Reads a shape from an image: one cell per pixel, a pixel is a cell when
/// it is opaque (alpha >= 0.5) and darker than `threshold` (luma in [0, 1]).
/// The image's top row is the shape's top line.
pub fn from_image(
    path: &std::path::Path,
    threshold: f64,
    cell: f64,
    origin: Vec2,
) -> Result<Shape, String> {
    let img = image::open(path)
        .map_err(|e| format!("cannot read image {}: {e}", path.display()))?
        .to_rgba8();
    let (w, h) = img.dimensions();
    let mut cells = Vec::new();
    for (x, y, p) in img.enumerate_pixels() {
        let [r, g, b, a] = p.0;
        // Rec. 709 luma in integer weights summing to 10,000 exactly, so
        // that pure white is 1.0 and never darker than a threshold of 1.
        let luma = (2126 * u32::from(r) + 7152 * u32::from(g) + 722 * u32::from(b)) as f64
            / (10_000.0 * 255.0);
        if a >= 128 && luma < threshold {
            cells.push((x as i32, (h - 1 - y) as i32));
        }
    }
    if cells.is_empty() {
        return Err(format!(
            "image {} ({w} x {h} px) has no pixel darker than threshold {threshold}",
            path.display()
        ));
    }
    Ok(Shape::from_cells(cells, cell, origin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrowhead_has_36_cells_and_no_hole() {
        let s = Shape::builtin("arrowhead", None, 0.25, Vec2::ZERO).unwrap();
        assert_eq!(s.len(), 36);
        assert!(!s.has_hole());
        assert_eq!(s.to_ascii().trim(), ARROWHEAD);
    }

    #[test]
    fn a_chevron_of_4_by_9_is_the_arrowhead() {
        let c = Shape::builtin("chevron", Some((4, 9)), 0.25, Vec2::ZERO).unwrap();
        let a = Shape::builtin("arrowhead", None, 0.25, Vec2::ZERO).unwrap();
        assert_eq!(c.cells, a.cells);
        let big = Shape::builtin("chevron", Some((16, 64)), 0.25, Vec2::ZERO).unwrap();
        assert_eq!(big.len(), 1024);
        assert!(!big.has_hole());
    }

    #[test]
    fn every_fixed_builtin_has_36_cells() {
        for b in BUILTINS.iter().filter(|b| !b.sized) {
            let s = Shape::builtin(b.name, None, 0.25, Vec2::ZERO).unwrap();
            assert_eq!(s.len(), 36, "{}", b.name);
        }
        let ring = Shape::builtin("ring", None, 0.25, Vec2::ZERO).unwrap();
        assert!(ring.has_hole());
    }

    #[test]
    fn first_line_is_top() {
        let s = Shape::parse_grid("#.\n.#\n", 1.0, Vec2::ZERO).unwrap();
        // '#' at top-left is (0, 1); at bottom-right is (1, 0).
        assert_eq!(s.cells, vec![(1, 0), (0, 1)]);
        let order = s.positions_reading_order();
        assert_eq!(order, vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0)]);
    }

    #[test]
    fn grid_errors() {
        assert_eq!(
            Shape::parse_grid("\n..\n", 1.0, Vec2::ZERO),
            Err(ShapeError::Empty)
        );
        assert_eq!(
            Shape::parse_grid("   ", 1.0, Vec2::ZERO),
            Err(ShapeError::Empty)
        );
        assert!(matches!(
            Shape::parse_grid("##\n#\n", 1.0, Vec2::ZERO),
            Err(ShapeError::NotRectangular {
                line: 2,
                got: 1,
                want: 2
            })
        ));
        assert!(matches!(
            Shape::parse_grid("#x\n", 1.0, Vec2::ZERO),
            Err(ShapeError::BadChar {
                line: 1,
                col: 2,
                ch: 'x'
            })
        ));
        assert!(matches!(
            Shape::builtin("blob", None, 1.0, Vec2::ZERO),
            Err(ShapeError::UnknownBuiltin(_))
        ));
        assert!(Shape::builtin("rectangle", None, 1.0, Vec2::ZERO).is_err());
        assert_eq!(
            Shape::builtin("rectangle", Some((3, 2)), 1.0, Vec2::ZERO)
                .unwrap()
                .len(),
            6
        );
    }

    #[test]
    fn centred_at_moves_centroid() {
        let s = Shape::builtin("arrowhead", None, 0.25, Vec2::ZERO).unwrap();
        let c = s.centred_at(Vec2::new(5.0, -2.0)).centroid();
        assert!((c.x - 5.0).abs() < 1e-12 && (c.y + 2.0).abs() < 1e-12);
    }
}
