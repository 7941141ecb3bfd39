//! `swarmform render DIR --gif FILE [--png FILE --at T]`.

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use swarmform_viz::gif_render::{write_gif, write_png, GifOptions};
use swarmform_viz::RunData;

/// Arguments of `swarmform render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Output folder of a `swarmform run`.
    dir: PathBuf,
    /// Write an animated GIF here.
    #[arg(long)]
    gif: Option<PathBuf>,
    /// Write a PNG snapshot here.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Write the browser replay here (`run` writes DIR/replay.html itself).
    #[arg(long)]
    html: Option<PathBuf>,
    /// Simulated time of the PNG snapshot, s (default: the end).
    #[arg(long)]
    at: Option<f64>,
    /// Image size, px (square).
    #[arg(long, default_value_t = 480)]
    size: u32,
    /// GIF frames per second.
    #[arg(long, default_value_t = 10)]
    fps: u32,
    /// Simulated seconds per GIF second.
    #[arg(long, default_value_t = 10.0)]
    speed: f64,
    /// At most this many GIF frames.
    #[arg(long, default_value_t = 300)]
    max_frames: usize,
}

/// Smallest picture side, px.
pub const MIN_PX: u32 = 16;
/// Largest PNG side, px.
pub const MAX_PNG_PX: u32 = 8192;
/// Largest GIF side, px.
pub const MAX_GIF_PX: u32 = 2048;
/// Most GIF frames.
pub const MAX_FRAMES: usize = 10_000;

/// Runs `swarmform render`.
pub fn render(a: RenderArgs) -> anyhow::Result<()> {
    if a.gif.is_none() && a.png.is_none() && a.html.is_none() {
        return Err(
            crate::BadInput("give --gif FILE, --png FILE and/or --html FILE".into()).into(),
        );
    }
    if !a.speed.is_finite() || a.speed <= 0.0 || a.fps == 0 {
        return Err(crate::BadInput("--speed and --fps must be > 0".into()).into());
    }
    if a.at.is_some_and(|t| !t.is_finite()) {
        return Err(crate::BadInput("--at: give a time in seconds".into()).into());
    }
    // Bounds checked before any pixel is allocated: a PNG of MAX_PNG_PX
    // squared is 256 MB of RGBA; a GIF holds one frame of MAX_GIF_PX
    // squared at a time.
    let most = if a.gif.is_some() {
        MAX_GIF_PX
    } else {
        MAX_PNG_PX
    };
    if !(MIN_PX..=most).contains(&a.size) {
        return Err(crate::BadInput(format!(
            "--size {}: give {MIN_PX} to {most} px{}",
            a.size,
            if a.gif.is_some() { " for a GIF" } else { "" }
        ))
        .into());
    }
    if !(1..=MAX_FRAMES).contains(&a.max_frames) {
        return Err(crate::BadInput(format!("--max-frames: give 1 to {MAX_FRAMES}")).into());
    }
    let run = RunData::load(&a.dir).map_err(|e| crate::BadInput(e.to_string()))?;
    if let Some(gif) = &a.gif {
        let o = GifOptions {
            size: a.size,
            fps: a.fps,
            speed: a.speed,
            max_frames: a.max_frames,
        };
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(0);
            b.set_style(
                ProgressStyle::with_template("rendering {pos}/{len} frames [{bar:30}] {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        let frames = write_gif(&run, gif, &o, &mut |done, total| {
            if let Some(b) = &bar {
                b.set_length(total as u64);
                b.set_position(done as u64);
            }
        })?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        println!(
            "wrote {} ({frames} frames, {s}x{s} px)",
            gif.display(),
            s = a.size
        );
    }
    if let Some(html) = &a.html {
        swarmform_viz::replay::write(&run, html)?;
        println!("wrote {}", html.display());
    }
    if let Some(png) = &a.png {
        let t = a.at.unwrap_or(f64::INFINITY);
        let k = run.times.iter().rposition(|&x| x <= t + 1e-9).unwrap_or(0);
        write_png(&run, k, a.size, png)?;
        println!("wrote {} (t = {:.2} s)", png.display(), run.times[k]);
    }
    Ok(())
}
