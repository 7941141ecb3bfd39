//! Exact contact between oriented rectangular footprints, with a uniform
//! grid as the broad phase.

use crate::spatial::CellHash;
use swarmform_core::{Footprint, Pose, Vec2};

/// Whether two footprints (rectangles centred on the poses, length along
/// the heading) overlap or touch. Separating-axis test on the four edge
/// normals, exact for rectangles.
pub fn footprints_touch(a: Pose, b: Pose, f: Footprint) -> bool {
    rectangles_touch(
        a.p,
        Vec2::from_angle(a.theta),
        b.p,
        Vec2::from_angle(b.theta),
        f,
    )
}

/// [`footprints_touch`] with the headings as unit vectors `ua`, `ub`
/// (worked out once per robot rather than once per pair).
pub fn rectangles_touch(pa: Vec2, ua: Vec2, pb: Vec2, ub: Vec2, f: Footprint) -> bool {
    let (hl, hw) = (0.5 * f.length, 0.5 * f.width);
    let d = pb - pa;
    for n in [ua, ua.perp(), ub, ub.perp()] {
        let ra = hl * ua.dot(n).abs() + hw * ua.perp().dot(n).abs();
        let rb = hl * ub.dot(n).abs() + hw * ub.perp().dot(n).abs();
        if d.dot(n).abs() > ra + rb {
            return false;
        }
    }
    true
}

/// Pairs of robots whose centres are within `reach` of each other, found
/// through a spatial hash of cell `reach`. Pairs are `(i, j)` with `i < j`,
/// sorted. `cells` is scratch space.
pub fn near_pairs(positions: &[Vec2], reach: f64, cells: &mut CellHash, out: &mut Vec<(u32, u32)>) {
    out.clear();
    cells.build(positions, reach);
    let reach_sq = reach * reach;
    for (i, &p) in positions.iter().enumerate() {
        cells.forward(i, |j, q| {
            if (q - p).norm_sq() <= reach_sq {
                out.push(((i as u32).min(j), (i as u32).max(j)));
            }
        });
    }
    out.sort_unstable();
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const F: Footprint = Footprint {
        length: 0.138,
        width: 0.178,
    };

    #[test]
    fn side_by_side_and_nose_to_tail() {
        let a = Pose::new(0.0, 0.0, 0.0);
        // Side by side (across the width): contact below 0.178 m.
        assert!(footprints_touch(a, Pose::new(0.0, 0.177, 0.0), F));
        assert!(!footprints_touch(a, Pose::new(0.0, 0.179, 0.0), F));
        // Nose to tail (along the length): contact below 0.138 m.
        assert!(footprints_touch(a, Pose::new(0.137, 0.0, 0.0), F));
        assert!(!footprints_touch(a, Pose::new(0.139, 0.0, 0.0), F));
        // One turned 90 degrees: 0.069 + 0.089 = 0.158 m along x.
        assert!(footprints_touch(a, Pose::new(0.157, 0.0, FRAC_PI_2), F));
        assert!(!footprints_touch(a, Pose::new(0.159, 0.0, FRAC_PI_2), F));
    }

    #[test]
    fn diagonal_corner_gap_is_found() {
        // Both turned 45 degrees, offset along x: the separating axis is a
        // rotated edge normal, which an axis-aligned test would miss.
        let a = Pose::new(0.0, 0.0, std::f64::consts::FRAC_PI_4);
        let b = Pose::new(0.2, 0.0, std::f64::consts::FRAC_PI_4);
        // Distance along the normals is 0.2 / sqrt 2 = 0.1414 > 0.138.
        assert!(!footprints_touch(a, b, F));
        let b = Pose::new(0.19, 0.0, std::f64::consts::FRAC_PI_4);
        assert!(footprints_touch(a, b, F));
    }

    #[test]
    fn grid_finds_every_near_pair() {
        let pts: Vec<Vec2> = (0..60)
            .map(|i| Vec2::new((i * 37 % 23) as f64 * 0.11, (i * 13 % 17) as f64 * 0.13))
            .collect();
        let (mut cells, mut out) = (CellHash::default(), Vec::new());
        near_pairs(&pts, 0.3, &mut cells, &mut out);
        let mut brute = Vec::new();
        for i in 0..pts.len() {
            for j in i + 1..pts.len() {
                if pts[i].dist(pts[j]) <= 0.3 {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(out, brute);
    }
}
