//! `swarmform launch | world | robot | router`: the distributed mode
//! (`swarmform-net`).

use crate::dist_world::{run_world, Progress, WorldError};
use crate::{finish, progress_bar, run_error, BadInput};
use anyhow::Context;
use std::path::PathBuf;
use std::time::Duration;
use swarmform_net::launch::{launch as start, stop_on_signals, LaunchOptions};
use swarmform_net::remote::{FleetOptions, Timing};
use swarmform_net::robot::{run_robot, RobotError, RosBridge};
use swarmform_net::ros::TwistKind;
use swarmform_net::seal::{Link, Secret};
use swarmform_net::{keys, session};
use swarmform_sim::Scenario;

/// Where a process finds the router.
#[derive(clap::Args)]
pub(crate) struct Connect {
    /// Router endpoint; only loopback unless --zenoh-config is given.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// A Zenoh JSON5 config file to use instead of the loopback defaults
    /// (to point at a real router: set `mode` and `connect/endpoints`).
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
}

impl Connect {
    fn open(&self) -> anyhow::Result<swarmform_net::zenoh::Session> {
        let cfg = match &self.zenoh_config {
            Some(f) => session::from_file(f).map_err(|e| BadInput(e.to_string()))?,
            None => {
                session::check_loopback(&self.connect).map_err(|e| BadInput(e.to_string()))?;
                session::client(&self.connect)?
            }
        };
        // A router busy accepting hundreds of robots turns some away for a
        // moment: try again for up to a minute.
        let s = session::open_retrying(cfg, Duration::from_secs(60), Duration::from_millis(250))?;
        Ok(s)
    }
}

fn run_id(run: &str) -> anyhow::Result<()> {
    if keys::valid_run(run) {
        Ok(())
    } else {
        Err(BadInput(format!(
            "--run {run:?}: up to 64 letters, digits, '-' or '_'"
        ))
        .into())
    }
}

/// How the world keeps time with its robots (`launch` passes them on).
#[derive(clap::Args)]
pub(crate) struct WorldFlags {
    /// Seconds a robot process may take to answer one step before the
    /// world takes it for crashed.
    #[arg(long, default_value_t = 10.0)]
    answer_timeout: f64,
    /// Seconds every robot process has to come up.
    #[arg(long, default_value_t = 120.0)]
    startup_timeout: f64,
    /// Real time instead of lockstep: the world steps on the wall clock
    /// and takes the answers that have come (not reproducible).
    #[arg(long)]
    realtime: bool,
    /// With --realtime: simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
}

impl WorldFlags {
    fn check(&self) -> anyhow::Result<()> {
        seconds("--answer-timeout", self.answer_timeout)?;
        seconds("--startup-timeout", self.startup_timeout)?;
        seconds("--speed", self.speed)
    }
}

fn seconds(flag: &str, v: f64) -> anyhow::Result<()> {
    if v > 0.0 && v.is_finite() && v < 1e6 {
        Ok(())
    } else {
        Err(BadInput(format!("{flag} {v}: give seconds > 0")).into())
    }
}

/// The run's secret: every frame is sealed with it (`net/src/seal.rs`).
#[derive(clap::Args)]
pub(crate) struct SecretFile {
    /// The run's secret, in a file only its owner may read (`launch` makes
    /// one per run; `swarmform secret FILE` writes one for processes
    /// started by hand). Frames not sealed with it are dropped.
    #[arg(long, value_name = "FILE")]
    secret_file: PathBuf,
}

impl SecretFile {
    fn link(&self, run: &str) -> anyhow::Result<Link> {
        let s = Secret::load(&self.secret_file).map_err(|e| BadInput(e.to_string()))?;
        Ok(Link::new(run, s))
    }
}

fn load(file: &std::path::Path, set: &[String]) -> anyhow::Result<Scenario> {
    Ok(Scenario::load(file, set).map_err(|e| BadInput(e.to_string()))?)
}

/// `swarmform launch`.
#[derive(clap::Args)]
pub(crate) struct LaunchArgs {
    /// Scenario TOML file.
    file: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Override any scenario key, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Router port on 127.0.0.1 (default: a free one).
    #[arg(long)]
    port: Option<u16>,
    /// Run id: every key is under swarm/RUN/ (default: from the pid).
    #[arg(long)]
    run: Option<String>,
    #[command(flatten)]
    world: WorldFlags,
    /// Skip replay.html and the plots.
    #[arg(long)]
    no_viz: bool,
    /// Seal the run with this secret file instead of a fresh one (for
    /// more robot processes started by hand elsewhere).
    #[arg(long, value_name = "FILE")]
    secret_file: Option<PathBuf>,
}

pub(crate) fn launch(a: LaunchArgs) -> anyhow::Result<()> {
    let s = load(&a.file, &a.set)?;
    let run = a.run.unwrap_or_else(|| format!("r{}", std::process::id()));
    run_id(&run)?;
    a.world.check()?;
    let exe = std::env::current_exe().context("cannot find the swarmform binary")?;
    let o = LaunchOptions {
        exe,
        file: a.file,
        sets: a.set.clone(),
        out: a.out,
        port: a.port,
        run,
        robots: s.start.len(),
        no_viz: a.no_viz,
        answer_timeout: a.world.answer_timeout,
        startup_timeout: a.world.startup_timeout,
        realtime: a.world.realtime.then_some(a.world.speed),
        secret_file: a.secret_file,
    };
    // The old run goes before the robots' logs of this one are written;
    // once this run is whole its logs join its manifest.
    crate::staging::prepare(&o.out)?;
    crate::staging::clear(&o.out)
        .with_context(|| format!("cannot clear the old run in {}", o.out.display()))?;
    let stop = stop_on_signals();
    match start(&o, stop) {
        Ok(st) if st.success() => crate::staging::adopt_logs(&o.out)
            .with_context(|| format!("cannot list logs/ in {}", o.out.display())),
        Ok(st) => anyhow::bail!(
            "the world exited with {st}; robot logs are in {}",
            swarmform_net::launch::logs_dir(&o.out).display()
        ),
        Err(e) if e == "interrupted" => {
            eprintln!("launch: interrupted; every process stopped");
            std::process::exit(130)
        }
        Err(e) => anyhow::bail!(e),
    }
}

/// `swarmform world`.
#[derive(clap::Args)]
pub(crate) struct WorldArgs {
    /// Scenario TOML file.
    file: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Run id.
    #[arg(long)]
    run: String,
    #[command(flatten)]
    connect: Connect,
    #[command(flatten)]
    secret: SecretFile,
    /// Override any scenario key.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    #[command(flatten)]
    world: WorldFlags,
    /// Skip replay.html and the plots.
    #[arg(long)]
    no_viz: bool,
}

pub(crate) fn world(a: WorldArgs) -> anyhow::Result<()> {
    run_id(&a.run)?;
    let link = a.secret.link(&a.run)?;
    let s = load(&a.file, &a.set)?;
    a.world.check()?;
    // One run per folder, as `run` keeps it (`staging.rs`): the old run
    // goes, this one is moved in whole.
    crate::staging::prepare(&a.out)?;
    crate::staging::clear(&a.out)
        .with_context(|| format!("cannot clear the old run in {}", a.out.display()))?;
    let stage = crate::staging::Staging::new(&a.out)?;
    let session = a.connect.open()?;
    // The robot processes report as they come up (eprintln), so the bar
    // stays hidden until the first step.
    let bar = progress_bar(s.max_time, false);
    let mut progress = |p: &swarmform_sim::world::Progress| bar.show(p);
    let mut up = |k: usize, n: usize| {
        if k == n || k.is_multiple_of(10) {
            eprintln!("world: {k} of {n} robot processes up");
        }
    };
    let opts = FleetOptions {
        answer: Duration::from_secs_f64(a.world.answer_timeout),
        startup: Duration::from_secs_f64(a.world.startup_timeout),
        timing: if a.world.realtime {
            Timing::RealTime {
                speed: a.world.speed,
            }
        } else {
            Timing::Lockstep
        },
    };
    let name = a.file.display().to_string();
    let progress = Progress {
        up: &mut up,
        sim: &mut progress,
    };
    let (m, d) = run_world(s, (&name, stage.path()), (link, &session), opts, progress).map_err(
        |e| match e {
            WorldError::Run(e) => run_error(e),
            WorldError::Net(e) => anyhow::Error::new(e),
        },
    )?;
    bar.done();
    eprintln!(
        "world: {} robot processes, {:.2} ms per step (exchange median {:.2} ms, p95 {:.2} ms), {} frames rejected ({} forged, {} replayed), {} robots lost",
        d.robots,
        d.step_ms_mean,
        d.exchange_ms_median,
        d.exchange_ms_p95,
        d.link.rejected,
        d.link.forged,
        d.link.replayed,
        d.link.lost.len()
    );
    if !a.no_viz {
        crate::write_viz(stage.path())?;
    }
    stage.commit()?;
    finish(&m, &a.out, true)
}

/// `swarmform robot`.
#[derive(clap::Args)]
pub(crate) struct RobotArgs {
    /// This robot's id (its share of the plan comes from the world).
    #[arg(long)]
    id: u32,
    /// Run id.
    #[arg(long)]
    run: String,
    #[command(flatten)]
    connect: Connect,
    #[command(flatten)]
    secret: SecretFile,
    /// Also publish the command to a ROS 2 base under this namespace
    /// (NAMESPACE/cmd_vel), and read NAMESPACE/odom, as
    /// zenoh-bridge-ros2dds maps them.
    #[arg(long, value_name = "NAMESPACE")]
    ros_namespace: Option<String>,
    /// The command's message: twist (TurtleBot3 up to Humble) or
    /// twist-stamped (from Jazzy).
    #[arg(long, default_value = "twist", value_parser = ["twist", "twist-stamped"])]
    ros_twist: String,
}

pub(crate) fn robot(a: RobotArgs) -> anyhow::Result<()> {
    run_id(&a.run)?;
    let mut link = a.secret.link(&a.run)?;
    let session = a.connect.open()?;
    let bridge = a.ros_namespace.map(|namespace| RosBridge {
        namespace,
        kind: if a.ros_twist == "twist-stamped" {
            TwistKind::Stamped
        } else {
            TwistKind::Plain
        },
    });
    let summary = run_robot(a.id, &mut link, &session, bridge).map_err(|e| match e {
        RobotError::Refused(why) => anyhow::Error::new(BadInput(why)),
        other => anyhow::Error::new(other),
    })?;
    eprintln!(
        "robot {}: {} steps, {} frames rejected ({} forged, {} replayed), stopped: {}",
        a.id,
        summary.steps,
        summary.rejected,
        summary.dropped.forged,
        summary.dropped.replayed,
        summary.reason
    );
    Ok(())
}

/// `swarmform router`.
#[derive(clap::Args)]
pub(crate) struct RouterArgs {
    /// Endpoint to listen on; only loopback unless --zenoh-config is given.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    listen: String,
    /// A Zenoh JSON5 router config to use instead.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
}

pub(crate) fn router(a: RouterArgs) -> anyhow::Result<()> {
    let cfg = match &a.zenoh_config {
        Some(f) => session::from_file(f).map_err(|e| BadInput(e.to_string()))?,
        None => {
            session::check_loopback(&a.listen).map_err(|e| BadInput(e.to_string()))?;
            session::router(&a.listen)?
        }
    };
    let listen = match &a.zenoh_config {
        Some(f) => cfg
            .get_json("listen/endpoints")
            .unwrap_or_else(|_| format!("what {} says", f.display())),
        None => a.listen.clone(),
    };
    let stop = stop_on_signals();
    let _session = session::open(cfg)?;
    eprintln!("router: listening on {listen}");
    while !stop.load(std::sync::atomic::Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(())
}

/// `swarmform secret`.
#[derive(clap::Args)]
pub(crate) struct SecretArgs {
    /// Where to write it (must not exist yet); copy it, owner-only, to
    /// every machine of the run.
    file: PathBuf,
}

pub(crate) fn secret(a: SecretArgs) -> anyhow::Result<()> {
    Secret::create(&a.file).map_err(|e| BadInput(e.to_string()))?;
    eprintln!(
        "secret: wrote {} (mode 600); give it to world and robot with --secret-file",
        a.file.display()
    );
    Ok(())
}
