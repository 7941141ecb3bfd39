//! Writes `trajectories.csv` (or, compressed, `trajectories.csv.zst`) and
//! `events.jsonl` as the run goes, and `run.mcap` when asked
//! ([`crate::bag`]).

use crate::bag::Bag;
use crate::event::Event;
use crate::fixed;
use crate::scenario::Scenario;
use crate::state::State;
use std::io::{self, Write};
use swarmform_control::{Outputs, Status};

/// Header of `trajectories.csv`.
pub const TRAJECTORY_HEADER: &str = "t,robot,x,y,theta,est_x,est_y,est_theta,v,w,phase";

/// Decimals of the trajectory columns, in SI units. The true pose keeps
/// 0.1 mm and 0.1 mrad (contacts are decided on the state itself, not on
/// these rows, and the closest gap between robots is reported in
/// `metrics.json` at full precision); the estimate keeps 1 mm and 1 mrad
/// (a fiftieth of the GPS noise), the body's speeds 1 mm/s and 1 mrad/s
/// (one encoder tick in a 20 ms step is 2.5 mm/s). Measured on
/// 2.4 million rows of the row protocol's 400-robot run at level 1: 10.7
/// bytes a row with six decimals everywhere, 2.9 with these, 4.6 with four
/// everywhere; the digits below these were the noise zstd cannot pack.
const POSE_DECIMALS: usize = 4;
const ESTIMATE_DECIMALS: usize = 3;
const TWIST_DECIMALS: usize = 3;
/// Decimals of the time column, s.
const TIME_DECIMALS: usize = 3;

/// Level of the trajectories' zstd stream. Measured on 492 MB of the row
/// protocol's 1,024-robot rows: level 1 packs them into 56 MB in 1.2 s,
/// level 3 (zstd's default) into 67 MB in 1.4 s, level 9 into 46 MB in
/// 7 s; the stream runs on the simulation's own thread.
pub const ZSTD_LEVEL: i32 = 1;

/// Where the trajectory rows go: as they are, or through a zstd stream.
pub enum Sink {
    /// Rows as text.
    Plain(Box<dyn Write + Send>),
    /// Rows compressed as one zstd frame.
    Zstd(zstd::stream::write::Encoder<'static, Box<dyn Write + Send>>),
}

impl Sink {
    /// Rows into `w`, compressed if `compress`.
    pub fn new(w: Box<dyn Write + Send>, compress: bool) -> io::Result<Sink> {
        Ok(if compress {
            Sink::Zstd(zstd::stream::write::Encoder::new(w, ZSTD_LEVEL)?)
        } else {
            Sink::Plain(w)
        })
    }

    /// Ends the stream (the zstd frame's end) and flushes it.
    fn finish(self) -> io::Result<()> {
        match self {
            Sink::Plain(mut w) => w.flush(),
            Sink::Zstd(e) => e.finish()?.flush(),
        }
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Sink::Plain(w) => w.write(buf),
            Sink::Zstd(e) => e.write(buf),
        }
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        match self {
            Sink::Plain(w) => w.write_all(buf),
            Sink::Zstd(e) => e.write_all(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Sink::Plain(w) => w.flush(),
            Sink::Zstd(e) => e.flush(),
        }
    }
}

/// Streams records to two writers, and to a bag if it has one.
pub struct Recorder {
    traj: Sink,
    events: Box<dyn Write + Send>,
    bag: Option<Bag>,
    every: u64,
    error: Option<io::Error>,
    /// One sample's rows, formatted here and handed to the sink in one
    /// write: a write per field would reach zstd's stream a dozen times a
    /// row.
    rows: Vec<u8>,
}

impl Recorder {
    /// A recorder writing a trajectory row for every robot each `every`
    /// steps (and at the first step), and every event.
    pub fn new(mut traj: Sink, events: Box<dyn Write + Send>, every: u64) -> Self {
        let error = writeln!(traj, "{TRAJECTORY_HEADER}").err();
        Recorder {
            traj,
            events,
            bag: None,
            every: every.max(1),
            error,
            rows: Vec::new(),
        }
    }

    /// The recorder, writing the run to `bag` as well.
    pub fn with_bag(mut self, bag: Bag) -> Self {
        self.bag = Some(bag);
        self
    }

    pub(crate) fn step(
        &mut self,
        s: &Scenario,
        state: &State,
        statuses: &[Status],
        outputs: &[Outputs],
        events: &[Event],
    ) {
        if self.error.is_some() {
            return;
        }
        let (step, t, bodies) = (state.clock.step, state.now(), &state.bodies);
        let mut go = || -> io::Result<()> {
            for e in events {
                serde_json::to_writer(&mut self.events, e)?;
                self.events.write_all(b"\n")?;
            }
            let sample = step % self.every == 1 || self.every == 1;
            if let Some(bag) = &mut self.bag {
                bag.events(t, bodies, events)?;
                if sample {
                    bag.sample(t, s, state, statuses, outputs)?;
                }
            }
            if sample {
                let rows = &mut self.rows;
                rows.clear();
                let mut time = Vec::new();
                fixed::push(&mut time, t, TIME_DECIMALS);
                for (i, (b, st)) in bodies.iter().zip(statuses).enumerate() {
                    rows.extend_from_slice(&time);
                    rows.push(b',');
                    fixed::push_digits(rows, i as u64);
                    let cells = [
                        (b.pose.p.x, POSE_DECIMALS),
                        (b.pose.p.y, POSE_DECIMALS),
                        (b.pose.theta, POSE_DECIMALS),
                        (st.estimate.p.x, ESTIMATE_DECIMALS),
                        (st.estimate.p.y, ESTIMATE_DECIMALS),
                        (st.estimate.theta, ESTIMATE_DECIMALS),
                        (b.v, TWIST_DECIMALS),
                        (b.w, TWIST_DECIMALS),
                    ];
                    for (x, d) in cells {
                        rows.push(b',');
                        fixed::push(rows, x, d);
                    }
                    rows.push(b',');
                    rows.extend_from_slice(phase_name(st.phase).as_bytes());
                    rows.push(b'\n');
                }
                self.traj.write_all(rows)?;
            }
            Ok(())
        };
        self.error = go().err();
    }

    /// Flushes every file; reports the first write error of the run.
    pub fn finish(mut self) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.traj.finish()?;
        self.events.flush()?;
        match self.bag.take() {
            Some(bag) => bag.finish(),
            None => Ok(()),
        }
    }
}

/// The snake_case name of a phase.
pub fn phase_name(p: swarmform_control::Phase) -> &'static str {
    use swarmform_control::Phase::*;
    match p {
        Staging => "staging",
        Waiting => "waiting",
        ToStart => "to_start",
        AtStart => "at_start",
        ToTarget => "to_target",
        Done => "done",
        Blocked => "blocked",
        Evicted => "evicted",
        Crashed => "crashed",
    }
}
