//! Drawing runs: reads a `swarmform run` output folder (scene.json,
//! trajectories.csv, events.jsonl, metrics.json) and makes a self-contained
//! browser replay, plots (SVG and PNG) and GIF animations.
//!
//! It depends on `swarmform-core` for the scene's types and on nothing of
//! the simulator: anything that writes the same files can be drawn.
#![deny(missing_docs)]

pub mod data;
pub mod gif_render;
pub mod plots;
pub mod replay;

pub use data::{RunData, VizError};
