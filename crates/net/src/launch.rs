//! `swarmform launch`: a Zenoh router, the world and one process per robot,
//! all on loopback, and a clean end: on completion, on error and on Ctrl-C
//! every child is stopped and waited for. Children also die with the
//! launcher (`PR_SET_PDEATHSIG`), so even `kill -9` of it orphans nothing.
//!
//! Each launch makes a fresh secret for its run ([`crate::seal`]) in a
//! folder of its own that only this user may enter, hands the world and
//! the robots its path (never the secret: command lines and environments
//! are visible to every user), and removes it when the run ends.

use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Sets a flag on SIGINT and SIGTERM instead of dying; returns it.
pub fn stop_on_signals() -> &'static AtomicBool {
    // SAFETY: the handler only stores to an atomic, which is
    // async-signal-safe; `signal` is given a valid function pointer.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    &STOP
}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The `swarmform` binary to start the children from.
    pub exe: PathBuf,
    /// Scenario file.
    pub file: PathBuf,
    /// `--set KEY=VALUE` overrides, passed to every process.
    pub sets: Vec<String>,
    /// Output directory.
    pub out: PathBuf,
    /// Router port on 127.0.0.1 (a free one if none).
    pub port: Option<u16>,
    /// Run id (`swarm/<run>/...`).
    pub run: String,
    /// Robot processes to start.
    pub robots: usize,
    /// Tell the world to skip the viewer and plots.
    pub no_viz: bool,
    /// Seconds a robot may take to answer a step (the world's option).
    pub answer_timeout: f64,
    /// Seconds the robots have to come up (the world's option).
    pub startup_timeout: f64,
    /// Real time at this speed instead of lockstep (the world's option).
    pub realtime: Option<f64>,
    /// The run's secret file; none: a fresh one, removed afterwards.
    pub secret_file: Option<PathBuf>,
}

/// A fresh secret in a new folder that only this user may enter, under
/// `$XDG_RUNTIME_DIR` (a per-user tmpfs) if there is one, else the
/// temporary folder. Removed on drop.
struct FreshSecret {
    dir: PathBuf,
    file: PathBuf,
}

impl FreshSecret {
    fn new(run: &str) -> Result<FreshSecret, String> {
        use std::os::unix::fs::DirBuilderExt;
        let base = std::env::var_os("XDG_RUNTIME_DIR")
            .map(PathBuf::from)
            .filter(|p| p.is_dir())
            .unwrap_or_else(std::env::temp_dir);
        let mut tag = [0u8; 8];
        getrandom::getrandom(&mut tag).map_err(|e| format!("no random source: {e}"))?;
        let tag: String = tag.iter().map(|b| format!("{b:02x}")).collect();
        let dir = base.join(format!("swarmform-{run}-{tag}"));
        // Fails if it exists: nobody can have prepared it for us.
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let file = dir.join("secret");
        let made = FreshSecret { dir, file };
        crate::seal::Secret::create(&made.file).map_err(|e| e.to_string())?;
        Ok(made)
    }
}

impl Drop for FreshSecret {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Starts `cmd` so that it dies with this process.
fn spawn(cmd: &mut Command, what: &str) -> Result<Child, String> {
    // SAFETY: prctl is async-signal-safe and touches only this child.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.spawn().map_err(|e| format!("cannot start {what}: {e}"))
}

fn free_port() -> Result<u16, String> {
    let l = TcpListener::bind("127.0.0.1:0").map_err(|e| format!("no free port: {e}"))?;
    l.local_addr()
        .map(|a| a.port())
        .map_err(|e| format!("no free port: {e}"))
}

fn wait_listening(port: u16, router: &mut Child) -> Result<(), String> {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        if TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return Ok(());
        }
        if let Ok(Some(st)) = router.try_wait() {
            return Err(format!("the router exited ({st}) before listening"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(format!(
        "the router did not listen on 127.0.0.1:{port} within 20 s"
    ))
}

/// Kills and reaps every child still running.
fn reap(children: &mut [(String, Child)]) {
    for (_, c) in children.iter_mut() {
        if matches!(c.try_wait(), Ok(None)) {
            let _ = c.kill();
        }
    }
    for (_, c) in children.iter_mut() {
        let _ = c.wait();
    }
}

/// Launches the run; returns the world's exit status. Robots' output goes
/// to `<out>/logs/robot-<id>.log`.
pub fn launch(o: &LaunchOptions, stop: &AtomicBool) -> Result<ExitStatus, String> {
    let port = match o.port {
        Some(p) => p,
        None => free_port()?,
    };
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let logs = o.out.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| format!("cannot create {}: {e}", logs.display()))?;
    let log = |name: &str| -> Result<Stdio, String> {
        let p = logs.join(name);
        std::fs::File::create(&p)
            .map(Stdio::from)
            .map_err(|e| format!("cannot create {}: {e}", p.display()))
    };
    let with_sets = |cmd: &mut Command| {
        for s in &o.sets {
            cmd.arg("--set").arg(s);
        }
    };
    let fresh;
    let secret = match &o.secret_file {
        Some(f) => {
            crate::seal::Secret::load(f).map_err(|e| e.to_string())?;
            f.clone()
        }
        None => {
            fresh = FreshSecret::new(&o.run)?;
            fresh.file.clone()
        }
    };
    let mut children: Vec<(String, Child)> = Vec::new();
    let result = (|| {
        eprintln!("launch: router on {endpoint}, run {}", o.run);
        let mut router = spawn(
            Command::new(&o.exe)
                .args(["router", "--listen", &endpoint])
                .stdout(log("router.log")?)
                .stderr(log("router.log")?),
            "the router",
        )?;
        let ready = wait_listening(port, &mut router);
        children.push(("router".into(), router));
        ready?;
        let mut world = Command::new(&o.exe);
        world
            .arg("world")
            .arg(&o.file)
            .arg("--out")
            .arg(&o.out)
            .args(["--run", &o.run, "--connect", &endpoint])
            .arg("--secret-file")
            .arg(&secret);
        if o.no_viz {
            world.arg("--no-viz");
        }
        world.args(["--answer-timeout", &o.answer_timeout.to_string()]);
        world.args(["--startup-timeout", &o.startup_timeout.to_string()]);
        if let Some(speed) = o.realtime {
            world.args(["--realtime", "--speed", &speed.to_string()]);
        }
        with_sets(&mut world);
        children.push(("world".into(), spawn(&mut world, "the world")?));
        eprintln!("launch: starting {} robot processes", o.robots);
        for i in 0..o.robots {
            let mut r = Command::new(&o.exe);
            r.arg("robot")
                .args([
                    "--id",
                    &i.to_string(),
                    "--run",
                    &o.run,
                    "--connect",
                    &endpoint,
                ])
                .arg("--secret-file")
                .arg(&secret)
                .stdout(log(&format!("robot-{i}.log"))?)
                .stderr(log(&format!("robot-{i}.log"))?);
            children.push((format!("robot {i}"), spawn(&mut r, &format!("robot {i}"))?));
        }
        loop {
            if stop.load(Ordering::SeqCst) {
                return Err("interrupted".to_string());
            }
            let world = &mut children[1].1;
            if let Ok(Some(status)) = world.try_wait() {
                return Ok(status);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    })();
    // The world told the robots to stop; give them a moment to go quietly.
    let deadline = Instant::now() + Duration::from_secs(5);
    while result.is_ok()
        && Instant::now() < deadline
        && children
            .iter_mut()
            .skip(2)
            .any(|(_, c)| matches!(c.try_wait(), Ok(None)))
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    reap(&mut children);
    result
}

/// The out directory's robot logs, for error messages.
pub fn logs_dir(out: &Path) -> PathBuf {
    out.join("logs")
}
