//! The self-contained browser replay: one HTML file, no network, the run's
//! data embedded as JSON with the poses packed into base64 Int16 arrays.

use crate::data::{RunData, VizError, PHASES};
use base64::Engine;
use serde_json::json;
use std::path::Path;

const TEMPLATE: &str = include_str!("../assets/replay.html");

/// Bytes of pose data the page embeds at most; frames are decimated evenly
/// to stay under it (36 robots keep every frame; 10,000 keep about 270).
pub const BUDGET_BYTES: usize = 30_000_000;

/// Writes `replay.html` for `run` to `path`.
pub fn write(run: &RunData, path: &Path) -> Result<(), VizError> {
    std::fs::write(path, html(run)).map_err(|e| VizError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The page for `run`.
pub fn html(run: &RunData) -> String {
    let n = run.scene.robots.len().max(1);
    // 5 Int16 (10 bytes) + 1 phase byte per robot and frame.
    let max_frames = (BUDGET_BYTES / (11 * n)).max(2);
    let stride = run.frames.len().div_ceil(max_frames).max(1);
    let keep: Vec<usize> = (0..run.frames.len())
        .step_by(stride)
        .chain(std::iter::once(run.frames.len() - 1))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut pose: Vec<u8> = Vec::with_capacity(keep.len() * n * 10);
    let mut phase: Vec<u8> = Vec::with_capacity(keep.len() * n);
    let q =
        |v: f64, scale: f64| ((v * scale).round().clamp(-32767.0, 32767.0) as i16).to_le_bytes();
    for &k in &keep {
        for s in &run.frames[k] {
            for b in [
                q(s.x, 100.0),
                q(s.y, 100.0),
                q(s.theta, 10_000.0),
                q(s.ex, 100.0),
                q(s.ey, 100.0),
            ] {
                pose.extend_from_slice(&b);
            }
            phase.push(s.phase);
        }
    }
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut sent = Vec::new();
    let mut collisions = Vec::new();
    let mut kinds: Vec<String> = Vec::new();
    for e in &run.events {
        match e["kind"].as_str() {
            Some("sent") => {
                let kind = e["msg"]["type"].as_str().unwrap_or("?").to_string();
                let ki = kinds.iter().position(|k| *k == kind).unwrap_or_else(|| {
                    kinds.push(kind);
                    kinds.len() - 1
                });
                sent.push(json!([e["t"], e["from"], ki]));
            }
            Some("collision") => collisions.push(json!([e["t"], e["a"], e["b"]])),
            _ => {}
        }
    }
    let data = json!({
        "scene": run.scene,
        "metrics": run.metrics,
        "n": n,
        "times": keep.iter().map(|&k| run.times[k]).collect::<Vec<_>>(),
        "pose": b64.encode(&pose),
        "phase": b64.encode(&phase),
        "phases": PHASES,
        "kinds": kinds,
        "sent": sent,
        "collisions": collisions,
    });
    // `</` cannot appear inside the script element.
    let data = data.to_string().replace("</", "<\\/");
    TEMPLATE.replace("/*__SWARMFORM_DATA__*/null", &data)
}
