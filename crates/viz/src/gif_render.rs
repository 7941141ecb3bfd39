//! `swarmform render DIR --gif FILE`: an animated GIF of a run, drawn with
//! tiny-skia and encoded with the gif crate.

use crate::data::{RunData, VizError};
use std::fs::File;
use std::path::Path;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Transform};

/// GIF options.
#[derive(Debug, Clone, Copy)]
pub struct GifOptions {
    /// Width and height, px.
    pub size: u32,
    /// Frames per second of the animation.
    pub fps: u32,
    /// Simulated seconds per animation second.
    pub speed: f64,
    /// At most this many frames.
    pub max_frames: usize,
}

impl Default for GifOptions {
    fn default() -> Self {
        GifOptions {
            size: 480,
            fps: 10,
            speed: 10.0,
            max_frames: 300,
        }
    }
}

const ROW_RGB: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// Which recorded frames the GIF shows.
pub fn frame_indices(run: &RunData, o: &GifOptions) -> Vec<usize> {
    let t0 = run.times[0];
    let t1 = *run.times.last().unwrap_or(&t0);
    let step = o.speed / o.fps.max(1) as f64;
    let mut want = ((t1 - t0) / step).floor() as usize + 1;
    want = want.clamp(1, o.max_frames.max(1));
    let step = if want > 1 {
        (t1 - t0) / (want - 1) as f64
    } else {
        0.0
    };
    let mut out = Vec::with_capacity(want);
    let mut k = 0;
    for f in 0..want {
        let t = t0 + f as f64 * step;
        while k + 1 < run.times.len() && run.times[k + 1] <= t + 1e-9 {
            k += 1;
        }
        out.push(k);
    }
    out
}

/// Renders frame `k` into an RGBA pixmap.
pub fn render_frame(run: &RunData, k: usize, size: u32, bounds: (f64, f64, f64, f64)) -> Pixmap {
    let mut pm = Pixmap::new(size, size).unwrap_or_else(|| Pixmap::new(1, 1).expect("1x1 pixmap"));
    pm.fill(Color::from_rgba8(251, 251, 250, 255));
    let (x0, x1, y0, y1) = bounds;
    let scale = (size as f64 / (x1 - x0)).min(size as f64 / (y1 - y0));
    let to_px = |x: f64, y: f64| {
        (
            ((x - x0) * scale) as f32,
            (size as f64 - (y - y0) * scale) as f32,
        )
    };
    let mut paint = Paint {
        anti_alias: true,
        ..Default::default()
    };
    let cs = (run.scene.cell * scale) as f32;
    paint.set_color_rgba8(220, 220, 220, 255);
    for t in &run.scene.targets {
        let (px, py) = to_px(t.x, t.y);
        if let Some(r) =
            Rect::from_xywh(px - cs / 2.0 + 1.0, py - cs / 2.0 + 1.0, cs - 2.0, cs - 2.0)
        {
            pm.fill_rect(r, &paint, Transform::identity(), None);
        }
    }
    let (l, w) = (
        (run.scene.footprint.length * scale) as f32,
        (run.scene.footprint.width * scale) as f32,
    );
    for (i, s) in run.frames[k].iter().enumerate() {
        let row = run
            .scene
            .robots
            .get(i)
            .and_then(|r| r.row)
            .unwrap_or(i as u32 + 1);
        let (r, g, b) = ROW_RGB[(row as usize + 9) % 10];
        paint.set_color_rgba8(r, g, b, 255);
        let (px, py) = to_px(s.x, s.y);
        let mut pb = PathBuilder::new();
        if let Some(rect) = Rect::from_xywh(-l / 2.0, -w / 2.0, l, w) {
            pb.push_rect(rect);
        }
        if let Some(path) = pb.finish() {
            let tr = Transform::from_translate(px, py).pre_rotate(-(s.theta.to_degrees() as f32));
            pm.fill_path(&path, &paint, FillRule::Winding, tr, None);
        }
    }
    pm
}

/// The world rectangle every frame fits in, with a margin, m.
pub fn bounds(run: &RunData) -> (f64, f64, f64, f64) {
    let mut b = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut grow = |x: f64, y: f64| {
        b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
    };
    for fr in &run.frames {
        for s in fr {
            grow(s.x, s.y);
        }
    }
    for t in &run.scene.targets {
        grow(t.x, t.y);
    }
    let pad = 0.3;
    // Square, so the picture keeps its aspect ratio.
    let (cx, cy) = ((b.0 + b.1) / 2.0, (b.2 + b.3) / 2.0);
    let half = ((b.1 - b.0).max(b.3 - b.2)) / 2.0 + pad;
    (cx - half, cx + half, cy - half, cy + half)
}

/// Writes a GIF of `run` to `path`; calls `progress(done, total)` per frame.
pub fn write_gif(
    run: &RunData,
    path: &Path,
    o: &GifOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<usize, VizError> {
    let err = |m: String| VizError::Write {
        path: path.to_path_buf(),
        message: m,
    };
    let file = File::create(path).map_err(|e| err(e.to_string()))?;
    let size = o.size.clamp(16, 4096) as u16;
    let mut enc = gif::Encoder::new(file, size, size, &[]).map_err(|e| err(e.to_string()))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| err(e.to_string()))?;
    let idx = frame_indices(run, o);
    let b = bounds(run);
    for (f, &k) in idx.iter().enumerate() {
        let pm = render_frame(run, k, size as u32, b);
        let mut rgba = pm.data().to_vec();
        let mut frame = gif::Frame::from_rgba_speed(size, size, &mut rgba, 30);
        frame.delay = (100 / o.fps.max(1)) as u16;
        enc.write_frame(&frame).map_err(|e| err(e.to_string()))?;
        progress(f + 1, idx.len());
    }
    Ok(idx.len())
}

/// Writes frame `k` as a PNG (for README pictures).
pub fn write_png(run: &RunData, k: usize, size: u32, path: &Path) -> Result<(), VizError> {
    let pm = render_frame(run, k.min(run.frames.len() - 1), size, bounds(run));
    pm.save_png(path).map_err(|e| VizError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
