//! Plots of one run, as SVG and PNG, drawn with plotters and a vendored
//! font (DejaVu Sans) so a fresh machine draws text without system fonts.

use crate::data::{RunData, VizError, PHASES};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Makes the vendored font the one plotters draws "sans-serif" with.
pub fn register_font() {
    REGISTER.call_once(|| {
        // The font is compiled in; it parses.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Size of every plot, px.
pub const SIZE: (u32, u32) = (900, 520);

/// A named, coloured line of (x, y) points.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The phase colours of the replay, in [`PHASES`] order.
pub const PHASE_RGB: [RGBColor; PHASES.len()] = [
    RGBColor(154, 160, 166),
    RGBColor(127, 127, 127),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(44, 160, 44),
    RGBColor(227, 119, 194),
    RGBColor(140, 86, 75),
    RGBColor(214, 39, 40),
];

fn line_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let x_max = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.0))
        .fold(1e-9, f64::max);
    let y_max = series
        .iter()
        .flat_map(|s| s.2.iter().map(|p| p.1))
        .fold(1e-9, f64::max)
        * 1.05;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()?;
    for (name, colour, pts) in series {
        let c = *colour;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    }
    root.present()
}

fn targets_filled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let filled = run.filled_per_frame();
    let pts = run
        .times
        .iter()
        .zip(&filled)
        .map(|(&t, &f)| (t, f as f64))
        .collect();
    line_chart(
        root,
        "Targets filled over time",
        "targets filled",
        &[("filled", RGBColor(44, 160, 44), pts)],
    )
}

fn estimation_error<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let mut mean = Vec::new();
    let mut max = Vec::new();
    for (t, fr) in run.times.iter().zip(&run.frames) {
        let e: Vec<f64> = fr
            .iter()
            .map(|s| (s.ex - s.x).hypot(s.ey - s.y) * 100.0)
            .collect();
        mean.push((*t, e.iter().sum::<f64>() / e.len().max(1) as f64));
        max.push((*t, e.iter().cloned().fold(0.0, f64::max)));
    }
    line_chart(
        root,
        "Estimation error (estimate against truth)",
        "error (cm)",
        &[
            ("mean", RGBColor(31, 119, 180), mean),
            ("max", RGBColor(214, 39, 40), max),
        ],
    )
}

fn messages_per_second<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let end = run.times.last().copied().unwrap_or(1.0).ceil().max(1.0) as usize;
    let mut bins = vec![0u32; end + 1];
    for e in &run.events {
        if e["kind"] == "sent" {
            let t = e["t"].as_f64().unwrap_or(0.0).max(0.0) as usize;
            bins[t.min(end)] += 1;
        }
    }
    root.fill(&WHITE)?;
    let y_max = bins.iter().copied().max().unwrap_or(0).max(1) + 1;
    let mut chart = ChartBuilder::on(root)
        .caption("Messages sent per second", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((0u32..end as u32 + 1).into_segmented(), 0u32..y_max)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("messages")
        .label_style(("sans-serif", 14))
        .draw()?;
    chart.draw_series(
        Histogram::vertical(&chart)
            .style(RGBColor(255, 127, 14).filled())
            .data(bins.iter().enumerate().map(|(i, &c)| (i as u32, c))),
    )?;
    root.present()
}

fn final_error_histogram<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &RunData,
) -> DrawResult<DB> {
    let last = run.frames.last().map(Vec::as_slice).unwrap_or(&[]);
    let errs: Vec<f64> = last
        .iter()
        .map(|s| {
            run.scene
                .targets
                .iter()
                .map(|t| (t.x - s.x).hypot(t.y - s.y))
                .fold(f64::INFINITY, f64::min)
                * 100.0
        })
        .collect();
    // 0.5 cm bins up to the worst error.
    let bins = ((errs.iter().cloned().fold(0.0, f64::max) / 0.5).ceil() as usize).max(1) + 1;
    let mut counts = vec![0u32; bins];
    for e in &errs {
        counts[((e / 0.5) as usize).min(bins - 1)] += 1;
    }
    root.fill(&WHITE)?;
    let y_max = counts.iter().copied().max().unwrap_or(0) + 1;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Final error (true position against nearest target)",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..bins as f64 * 0.5, 0u32..y_max)?;
    chart
        .configure_mesh()
        .x_desc("error (cm)")
        .y_desc("robots")
        .label_style(("sans-serif", 14))
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        Rectangle::new(
            [(i as f64 * 0.5, 0), (i as f64 * 0.5 + 0.5, c)],
            RGBColor(31, 119, 180).filled(),
        )
    }))?;
    root.present()
}

fn gantt<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &RunData) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let n = run.scene.robots.len();
    let t_end = run.times.last().copied().unwrap_or(1.0).max(1e-6);
    let mut chart = ChartBuilder::on(root)
        .caption("Phases per robot", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_end, 0.0..n as f64)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("robot")
        .disable_y_mesh()
        .label_style(("sans-serif", 14))
        .draw()?;
    let mut bars = Vec::new();
    for i in 0..n {
        let mut start = run.times[0];
        let mut cur = run.frames[0][i].phase;
        for (k, fr) in run.frames.iter().enumerate().skip(1) {
            if fr[i].phase != cur || k + 1 == run.frames.len() {
                bars.push((i, start, run.times[k], cur));
                start = run.times[k];
                cur = fr[i].phase;
            }
        }
    }
    chart.draw_series(bars.into_iter().map(|(i, a, b, p)| {
        Rectangle::new(
            [(a, i as f64 + 0.1), (b, i as f64 + 0.9)],
            PHASE_RGB[p as usize % PHASES.len()].filled(),
        )
    }))?;
    // A legend of the phases that occur.
    let seen: std::collections::BTreeSet<usize> = run
        .frames
        .iter()
        .flat_map(|fr| fr.iter().map(|s| s.phase as usize))
        .collect();
    for (p, name) in PHASES.iter().enumerate().filter(|(p, _)| seen.contains(p)) {
        let c = PHASE_RGB[p];
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()
}

/// Names of the per-run plots, without extension.
pub const RUN_PLOTS: [&str; 5] = [
    "targets_filled",
    "phases_gantt",
    "final_error_hist",
    "estimation_error",
    "messages_per_second",
];

/// Writes every per-run plot into `dir` as `NAME.svg` and `NAME.png`.
pub fn write_run_plots(run: &RunData, dir: &Path) -> Result<Vec<PathBuf>, VizError> {
    register_font();
    let mut written = Vec::new();
    macro_rules! both {
        ($name:expr, $f:ident) => {{
            let svg = dir.join(format!("{}.svg", $name));
            let png = dir.join(format!("{}.png", $name));
            let err = |p: &Path, e: String| VizError::Write {
                path: p.to_path_buf(),
                message: e,
            };
            $f(&SVGBackend::new(&svg, SIZE).into_drawing_area(), run)
                .map_err(|e| err(&svg, e.to_string()))?;
            $f(&BitMapBackend::new(&png, SIZE).into_drawing_area(), run)
                .map_err(|e| err(&png, e.to_string()))?;
            written.push(svg);
            written.push(png);
        }};
    }
    both!(RUN_PLOTS[0], targets_filled);
    both!(RUN_PLOTS[1], gantt);
    both!(RUN_PLOTS[2], final_error_histogram);
    both!(RUN_PLOTS[3], estimation_error);
    both!(RUN_PLOTS[4], messages_per_second);
    Ok(written)
}

/// One point of a sweep summary, for [`write_sweep_plot`].
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// Label of the grid point (its overrides).
    pub label: String,
    /// Fraction of runs completed.
    pub completion: f64,
    /// Mean makespan of completed runs, s.
    pub makespan_mean: f64,
    /// 95th percentile makespan, s.
    pub makespan_p95: f64,
}

fn sweep_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: &[SweepPoint],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(SIZE.1 / 2);
    let n = pts.len().max(1);
    let y_max = pts
        .iter()
        .map(|p| p.makespan_p95)
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max)
        * 1.1;
    let mut c1 = ChartBuilder::on(&top)
        .caption("Makespan per grid point (mean, p95)", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(10)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..y_max)?;
    c1.configure_mesh()
        .y_desc("s")
        .disable_x_mesh()
        .x_labels(0)
        .label_style(("sans-serif", 12))
        .draw()?;
    c1.draw_series(
        pts.iter()
            .enumerate()
            .filter(|(_, p)| p.makespan_mean.is_finite())
            .map(|(i, p)| {
                Rectangle::new(
                    [(i as f64 - 0.3, 0.0), (i as f64 + 0.3, p.makespan_mean)],
                    RGBColor(31, 119, 180).filled(),
                )
            }),
    )?;
    c1.draw_series(
        pts.iter()
            .enumerate()
            .filter(|(_, p)| p.makespan_p95.is_finite())
            .map(|(i, p)| {
                Circle::new(
                    (i as f64, p.makespan_p95),
                    4,
                    RGBColor(214, 39, 40).filled(),
                )
            }),
    )?;
    let mut c2 = ChartBuilder::on(&bottom)
        .caption("Completion rate", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(60)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..1.05)?;
    let labels: Vec<String> = pts.iter().map(|p| p.label.clone()).collect();
    c2.configure_mesh()
        .disable_x_mesh()
        .x_labels(n.min(20))
        .x_label_formatter(&|x| {
            labels
                .get(x.round().max(0.0) as usize)
                .cloned()
                .unwrap_or_default()
        })
        .label_style(("sans-serif", 11))
        .draw()?;
    c2.draw_series(pts.iter().enumerate().map(|(i, p)| {
        Rectangle::new(
            [(i as f64 - 0.3, 0.0), (i as f64 + 0.3, p.completion)],
            RGBColor(44, 160, 44).filled(),
        )
    }))?;
    root.present()
}

/// Writes `summary.svg` and `summary.png` into `dir`.
pub fn write_sweep_plot(pts: &[SweepPoint], dir: &Path) -> Result<Vec<PathBuf>, VizError> {
    register_font();
    let svg = dir.join("summary.svg");
    let png = dir.join("summary.png");
    let err = |p: &Path, e: String| VizError::Write {
        path: p.to_path_buf(),
        message: e,
    };
    sweep_chart(&SVGBackend::new(&svg, SIZE).into_drawing_area(), pts)
        .map_err(|e| err(&svg, e.to_string()))?;
    sweep_chart(&BitMapBackend::new(&png, SIZE).into_drawing_area(), pts)
        .map_err(|e| err(&png, e.to_string()))?;
    Ok(vec![svg, png])
}
