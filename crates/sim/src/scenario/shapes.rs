//! `[start]` and `[target]` tables, checked and made into shapes within
//! the world's bounds.

use super::validate::*;
use super::*;

/// The width in cells of `shape` when it is a full rectangle.
pub(super) fn full_rectangle_width(shape: &Shape) -> Option<usize> {
    let xs = shape.cells.iter().map(|c| c.0);
    let ys = shape.cells.iter().map(|c| c.1);
    let (x0, x1) = (xs.clone().min()?, xs.max()?);
    let (y0, y1) = (ys.clone().min()?, ys.max()?);
    let (w, h) = (
        i64::from(x1) - i64::from(x0) + 1,
        i64::from(y1) - i64::from(y0) + 1,
    );
    (w.checked_mul(h)? == shape.cells.len() as i64).then_some(w as usize)
}

pub(super) fn shape_of(
    src: &Source<'_>,
    table: &str,
    r: &RawShape,
) -> Result<Shape, ScenarioError> {
    let key = |k: &str| format!("{table}.{k}");
    let cell = r.cell.unwrap_or(paper::CELL);
    let cell = check(
        src,
        &key("cell"),
        cell,
        cell > 0.0 && cell <= MAX_CELL_M,
        &format!("in (0, {MAX_CELL_M}] m"),
    )?;
    let origin = r.origin.map(|[x, y]| Vec2::new(x, y)).unwrap_or(Vec2::ZERO);
    if r.origin
        .is_some_and(|o| !o.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD_M))
    {
        return Err(src.err(
            &key("origin"),
            format!("must be two finite numbers [x, y] within {MAX_COORD_M} m"),
        ));
    }
    let given = [r.grid.is_some(), r.shape.is_some(), r.image.is_some()]
        .iter()
        .filter(|&&b| b)
        .count();
    if given > 1 {
        return Err(src.err(&key("grid"), "give one of `grid`, `shape` or `image`"));
    }
    if r.threshold.is_some() && r.image.is_none() {
        return Err(src.err(&key("threshold"), "`threshold` is for `image`"));
    }
    if (r.width.is_some() || r.height.is_some()) && r.shape.is_none() {
        return Err(src.err(&key("width"), "width and height are for built-in shapes"));
    }
    let shape = if let Some(g) = &r.grid {
        Shape::parse_grid(g, cell, origin).map_err(|e| src.err(&key("grid"), e.to_string()))?
    } else if let Some(name) = &r.shape {
        let size = match (r.width, r.height) {
            (None, None) => None,
            (Some(w), Some(h)) => Some((w, h)),
            _ => return Err(src.err(&key("width"), "give both width and height")),
        };
        Shape::builtin(name, size, cell, origin)
            .map_err(|e| src.err(&key("shape"), e.to_string()))?
    } else if let Some(img) = &r.image {
        let threshold = unit(src, &key("threshold"), r.threshold.unwrap_or(0.5))?;
        let path = match &src.base {
            Some(b) if Path::new(img).is_relative() => b.join(img),
            _ => Path::new(img).to_path_buf(),
        };
        swarmform_core::shape::from_image(&path, threshold, cell, origin)
            .map_err(|m| src.err(&key("image"), m))?
    } else {
        return Err(src.err(
            table,
            "needs `grid` (an ASCII grid), `shape` (a built-in name) or `image` (a PNG)",
        ));
    };
    let (shape, placed_by) = match r.centroid {
        None => (shape, key("origin")),
        Some(_) if r.origin.is_some() => {
            return Err(src.err(
                &key("centroid"),
                "give either `origin` or `centroid`, not both",
            ))
        }
        Some([x, y]) if x.is_finite() && y.is_finite() && x.abs().max(y.abs()) <= MAX_COORD_M => {
            (shape.centred_at(Vec2::new(x, y)), key("centroid"))
        }
        Some(_) => {
            return Err(src.err(
                &key("centroid"),
                format!("must be two finite numbers [x, y] within {MAX_COORD_M} m"),
            ))
        }
    };
    // Every cell within the world's bounds, so that distances between any
    // two stay finite and exact enough to plan with.
    let far = shape
        .cells
        .iter()
        .map(|&c| {
            let p = shape.cell_pos(c);
            p.x.abs().max(p.y.abs())
        })
        .fold(0.0, f64::max);
    if far > MAX_COORD_M {
        return Err(src.err(
            &placed_by,
            format!("the shape reaches {far:.3e} m from (0, 0); every cell must lie within {MAX_COORD_M} m"),
        ));
    }
    Ok(shape)
}
