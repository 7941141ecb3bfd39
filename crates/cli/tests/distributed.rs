//! The distributed mode end to end: a real Zenoh router, the world and 36
//! robot processes on loopback. One launch at a time (they share 2 cores).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use swarmform_net::frame::Frame;
use swarmform_net::keys;
use swarmform_net::zenoh::Wait;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmform"))
}

fn paper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml")
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmform-dist-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Pids of live processes whose command line mentions `needle`.
fn processes_with(needle: &str) -> Vec<u32> {
    let me = std::process::id();
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if pid == me {
            continue;
        }
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        let zombie = std::fs::read_to_string(e.path().join("stat"))
            .map(|s| s.contains(") Z "))
            .unwrap_or(true);
        if cmd.contains(needle) && !zombie {
            found.push(pid);
        }
    }
    found
}

/// A launch that is killed (and with it, by `PR_SET_PDEATHSIG`, all its
/// children) if the test fails before it ends.
struct Launched(Child);

impl std::ops::Deref for Launched {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Launched {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

impl Drop for Launched {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn launch(out: &Path, run: &str, port: u16, extra: &[&str]) -> Launched {
    let child = bin()
        .arg("launch")
        .arg(paper())
        .arg("--out")
        .arg(out)
        .args(["--run", run, "--port", &port.to_string(), "--no-viz"])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    Launched(child)
}

/// Reads the launch's stderr until every robot is up; hands back the rest.
fn await_up(child: &mut Launched) -> std::thread::JoinHandle<String> {
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if line.contains("36 of 36 robot processes up") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    rx.recv_timeout(Duration::from_secs(120))
        .expect("every robot process came up");
    reader
}

fn no_orphans(run: &str, port: u16) {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let mut left = processes_with(&format!("--run {run}"));
        left.extend(processes_with(&format!("tcp/127.0.0.1:{port}")));
        if left.is_empty() {
            return;
        }
        assert!(Instant::now() < deadline, "processes left over: {left:?}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn metrics_less_wall(p: &Path) -> serde_json::Value {
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("metrics.json")).unwrap()).unwrap();
    m.as_object_mut().unwrap().remove("wall_s");
    m["avoidance"]["wall_s"] = serde_json::Value::Null;
    m
}

/// Sends forged, replayed and malformed frames on the run's keys while it
/// runs, as a process on the machine that has no secret would: unsealed
/// frames (among them the Stop that once ended every robot), frames sealed
/// with another secret, junk, and genuine frames copied off the wire and
/// sent again. Returns how many it sent.
fn rogue(port: u16, run: &str) -> std::thread::JoinHandle<u64> {
    use swarmform_net::seal::{Link, Secret};
    let run = run.to_string();
    std::thread::spawn(move || {
        let cfg = swarmform_net::session::client(&format!("tcp/127.0.0.1:{port}")).unwrap();
        // The router may not be listening yet.
        let s = swarmform_net::session::open_retrying(
            cfg,
            Duration::from_secs(60),
            Duration::from_millis(100),
        )
        .expect("the rogue connects");
        // Genuine frames to copy: the world's steps to robot 5, robot 3's
        // answers. (A subscriber that stops reading holds up the
        // publishers, which block rather than drop: these two are dropped
        // once copied.)
        let fifo = || swarmform_net::zenoh::handlers::FifoChannel::new(1 << 14);
        let wire_steps = s
            .declare_subscriber(keys::sensors(&run, 5))
            .with(fifo())
            .wait()
            .unwrap();
        let wire_replies = s
            .declare_subscriber(keys::cmd(&run, 3))
            .with(fifo())
            .wait()
            .unwrap();
        // Wait until the run is under way: telemetry from t >= 2 s.
        let tel = s
            .declare_subscriber(keys::telemetry_all(&run))
            .wait()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let Ok(Some(sample)) = tel.recv_timeout(Duration::from_secs(1)) else {
                assert!(Instant::now() < deadline, "no telemetry");
                continue;
            };
            let t: swarmform_net::frame::Telemetry =
                serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            if t.t >= 2.0 {
                break;
            }
        }
        type Wire = swarmform_net::zenoh::pubsub::Subscriber<
            swarmform_net::zenoh::handlers::FifoChannelHandler<
                swarmform_net::zenoh::sample::Sample,
            >,
        >;
        let copied = |sub: &Wire| -> Vec<Vec<u8>> {
            let mut v = Vec::new();
            while let Ok(Some(x)) = sub.try_recv() {
                v.push(x.payload().to_bytes().to_vec());
            }
            v
        };
        let (steps, replies) = (copied(&wire_steps), copied(&wire_replies));
        drop((wire_steps, wire_replies, tel));
        assert!(steps.len() >= 50 && replies.len() >= 50, "frames copied");
        let old_step = Frame::Step {
            step: 0,
            now: 0.0,
            dt: 0.02,
            sensors: Default::default(),
            inbox: Vec::new(),
            neighbours: Vec::new(),
        };
        let stop = Frame::Stop {
            reason: "forged".into(),
        };
        let mut stranger = Link::new(&run, Secret::from_bytes([9; 32]));
        let mut sent = 0;
        for i in 0..50u32 {
            let junk: Vec<u8> = (0..64).map(|k| (k * 7 + i) as u8).collect();
            let (step_key, cmd_key, control) = (
                keys::sensors(&run, 5),
                keys::cmd(&run, 3),
                keys::control(&run),
            );
            for (key, bytes) in [
                // The 60-byte Stop of issue 15, unsealed.
                (control.clone(), stop.encode(&run, u64::MAX)),
                // Sealed, but not with this run's secret.
                (control.clone(), stranger.seal(&control, &stop)),
                (step_key.clone(), stranger.seal(&step_key, &old_step)),
                (step_key.clone(), junk.clone()),
                // Genuine, sent again.
                (step_key.clone(), steps[i as usize].clone()),
                (cmd_key.clone(), replies[i as usize].clone()),
                (cmd_key.clone(), junk),
            ] {
                s.put(key, bytes).wait().unwrap();
                sent += 1;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        sent
    })
}

/// `swarmform run` of paper.toml with `extra`, into a fresh folder.
fn run_in_process(tag: &str, extra: &[&str]) -> PathBuf {
    let out = temp(tag);
    let o = bin()
        .arg("run")
        .arg(paper())
        .arg("--out")
        .arg(&out)
        .arg("--no-viz")
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The two output folders hold the same run: trajectories and events byte
/// for byte, metrics but for wall time.
fn assert_same_run(local: &Path, dist: &Path) {
    for f in ["trajectories.csv", "events.jsonl"] {
        let a = std::fs::read(local.join(f)).unwrap();
        let b = std::fs::read(dist.join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs between the in-process and the distributed run"
        );
    }
    assert_eq!(metrics_less_wall(local), metrics_less_wall(dist));
}

#[test]
fn launch_matches_the_in_process_run_byte_for_byte_despite_rogue_frames() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let local = run_in_process("local", &[]);
    let dist = temp("dist");
    let (run, port) = (format!("same{}", std::process::id()), free_port());
    // The run's secret made beforehand, so that the robot below may join.
    let secret = temp("secret");
    let o = bin().arg("secret").arg(&secret).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let secret_arg = secret.display().to_string();
    let mut child = launch(&dist, &run, port, &["--secret-file", &secret_arg]);
    let attack = rogue(port, &run);
    // A robot process with an id the run does not have: the world tells it
    // so, whenever it comes, and it takes no part.
    let mut stranger = bin();
    stranger
        .args(["robot", "--id", "36", "--run", &run])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", &secret_arg]);
    let stranger = std::thread::spawn(move || stranger.output());
    let stderr = await_up(&mut child);
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    assert!(attack.join().unwrap() > 0);
    let stranger = stranger.join().unwrap().unwrap();
    let says = String::from_utf8_lossy(&stranger.stderr);
    assert_eq!(stranger.status.code(), Some(2), "{says}");
    assert!(says.contains("--id 36: this run has 36 robots"), "{says}");
    no_orphans(&run, port);
    assert_same_run(&local, &dist);
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dist.join("distributed.json")).unwrap())
            .unwrap();
    assert_eq!(d["robots"], 36);
    assert_eq!(d["link"]["lost"].as_array().unwrap().len(), 0);
    // Robot 3's 50 answers sent again, and 50 pieces of junk.
    assert_eq!(d["link"]["replayed"], 50, "{d}");
    assert!(d["link"]["forged"].as_u64().unwrap() >= 50, "{d}");
    assert!(d["link"]["rejected"].as_u64().unwrap() >= 100, "{d}");
    // Robot 5 dropped 100 forged Stops, 50 foreign steps, 50 pieces of
    // junk and 50 of its own steps sent again.
    let log = std::fs::read_to_string(dist.join("logs/robot-5.log")).unwrap();
    let summary = log
        .lines()
        .find(|l| l.starts_with("robot 5: "))
        .unwrap_or_else(|| panic!("robot 5's summary: {log}"));
    assert!(
        summary.contains("(200 forged, 50 replayed)"),
        "robot 5 dropped the rogue frames: {summary}"
    );
    assert!(summary.ends_with("stopped: run over"), "{summary}");
    for d in [local, dist, secret] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The lattice planner with the EKF.
const LATTICE: [&str; 4] = [
    "--set",
    "planner.kind=lattice",
    "--set",
    "sensors.estimator=ekf",
];

/// `swarmform launch` of paper.toml with `set`, into a fresh folder
/// named by `tag`, checked to be the in-process run `local` byte for byte.
fn launch_same_as(local: &Path, tag: &str, set: &[&str]) {
    let dist = temp(tag);
    let (run, port) = (format!("{tag}{}", std::process::id()), free_port());
    let mut child = launch(&dist, &run, port, set);
    let stderr = await_up(&mut child);
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    no_orphans(&run, port);
    assert_same_run(local, &dist);
    let _ = std::fs::remove_dir_all(dist);
}

/// The lattice planner's robots, each a process built from its `Assign`
/// frame and holding cells by REACHED over Zenoh, make the same run as
/// in-process.
#[test]
fn the_lattice_planner_runs_distributed_byte_for_byte() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let local = run_in_process("lattice-local", &LATTICE);
    launch_same_as(&local, "lat", &LATTICE);
    let _ = std::fs::remove_dir_all(local);
}

/// A robot crashes mid-way: the lattice robots, each a process with its
/// own planner from its `Assign` frame, stop, agree and re-plan around it
/// over Zenoh, and make the same run as in-process, where they share one.
#[test]
fn lattice_robot_processes_re_plan_around_a_crash_as_in_process() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let crash = ["--set", "faults=[{kind=\"crash\",robot=14,at=6}]"];
    let set = [&LATTICE[..], &crash].concat();
    let local = run_in_process("replan-local", &set);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(local.join("metrics.json")).unwrap())
            .unwrap();
    // Re-planned: only the crashed robot's target stays unfilled (4 do
    // when the robots give up instead).
    assert_eq!(m["targets_filled"], 35, "{m}");
    launch_same_as(&local, "rep", &set);
    let _ = std::fs::remove_dir_all(local);
}

#[test]
fn ctrl_c_stops_every_process() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let out = temp("sigint");
    let (run, port) = (format!("int{}", std::process::id()), free_port());
    let mut child = launch(&out, &run, port, &[]);
    let stderr = await_up(&mut child);
    let mut children = processes_with(&format!("--run {run}"));
    children.retain(|&p| p != child.id());
    assert_eq!(children.len(), 37, "world and 36 robots: {children:?}");
    // SAFETY: signalling a child we spawned and have not reaped.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    no_orphans(&run, port);
    assert!(
        !out.join("metrics.json").exists(),
        "no result after an interrupt"
    );
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn kill_9_of_a_robot_process_is_handled_as_a_crash() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let out = temp("kill9");
    let (run, port) = (format!("kill{}", std::process::id()), free_port());
    // The lattice planner's robots: they take the silent robot for
    // crashed and re-plan round it over Zenoh (the row protocol's 210 s of
    // this run took 80 s of the test's time).
    let extra = [&LATTICE[..], &["--answer-timeout", "3"]].concat();
    let mut child = launch(&out, &run, port, &extra);
    let stderr = await_up(&mut child);
    std::thread::sleep(Duration::from_secs(2));
    let victim = processes_with(&format!("--id 7 --run {run}"));
    assert_eq!(victim.len(), 1, "{victim:?}");
    // SAFETY: signalling a process of this test's launch.
    unsafe {
        libc::kill(victim[0] as i32, libc::SIGKILL);
    }
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    no_orphans(&run, port);
    let m = metrics_less_wall(&out);
    assert_ne!(m["outcome"], "timeout", "{m}");
    assert_eq!(m["collisions"], 0, "{m}");
    assert_eq!(m["faults"]["crashed"], serde_json::json!([7]), "{m}");
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("distributed.json")).unwrap())
            .unwrap();
    assert_eq!(d["link"]["lost"][0][0], 7, "{d}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn real_time_forms_the_arrowhead_with_the_network_delay_in_the_loop() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let out = temp("realtime");
    let (run, port) = (format!("rt{}", std::process::id()), free_port());
    // The lattice planner with the EKF: its robots hold cells by messages,
    // which the network now delivers late. Twice real time: at 4 times, 36
    // robot processes on 2 cores got their commands applied late enough
    // to swing a reversing robot into a neighbour (3 of 15 launches,
    // docs/results.md), the scheduler's lag, not the network's.
    let extra = [&LATTICE[..], &["--realtime", "--speed", "2"]].concat();
    let mut child = launch(&out, &run, port, &extra);
    let stderr = await_up(&mut child);
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    no_orphans(&run, port);
    let m = metrics_less_wall(&out);
    assert_eq!(m["outcome"], "completed", "{m}");
    assert_eq!(m["collisions"], 0, "{m}");
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("distributed.json")).unwrap())
            .unwrap();
    assert_eq!(d["timing"]["real_time"]["speed"], 2.0, "{d}");
    assert_eq!(d["link"]["lost"].as_array().unwrap().len(), 0, "{d}");
    // Answers really came late: the network's delay is in the loop.
    assert!(d["link"]["late_answers"].as_u64().unwrap() > 0, "{d}");
    assert!(d["link"]["mean_lag_steps"].as_f64().unwrap() > 0.0, "{d}");
    // Paced to the wall clock: never faster than dt / 2 = 10 ms a step (a
    // loaded machine may make it slower; lockstep takes 4.5 ms here).
    let steps = d["link"]["steps"].as_f64().unwrap();
    let wall_per_step_ms = d["step_ms_mean"].as_f64().unwrap();
    assert!(steps > 900.0, "{d}");
    assert!(
        wall_per_step_ms >= 9.9,
        "{wall_per_step_ms} ms per step, faster than dt / 2"
    );
    let _ = std::fs::remove_dir_all(out);
}
