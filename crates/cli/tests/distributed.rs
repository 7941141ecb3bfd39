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

fn launch(out: &Path, run: &str, port: u16, extra: &[&str]) -> Child {
    bin()
        .arg("launch")
        .arg(paper())
        .arg("--out")
        .arg(out)
        .args(["--run", run, "--port", &port.to_string(), "--no-viz"])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Reads the launch's stderr until every robot is up; hands back the rest.
fn await_up(child: &mut Child) -> std::thread::JoinHandle<String> {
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
    m
}

/// Sends replayed, foreign and malformed frames on the run's keys while it
/// runs, as a process nobody trusts would.
fn rogue(port: u16, run: &str) -> std::thread::JoinHandle<u64> {
    let run = run.to_string();
    std::thread::spawn(move || {
        let cfg = swarmform_net::session::client(&format!("tcp/127.0.0.1:{port}")).unwrap();
        let s = swarmform_net::session::open(cfg).unwrap();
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
        let old_step = Frame::Step {
            step: 0,
            now: 0.0,
            dt: 0.02,
            sensors: Default::default(),
            inbox: Vec::new(),
            neighbours: Vec::new(),
        };
        let old_reply = Frame::Reply {
            robot: 3,
            step: 0,
            outputs: Default::default(),
            status: swarmform_control::Status {
                id: 3,
                phase: swarmform_control::Phase::Done,
                estimate: Default::default(),
                target: None,
                row: None,
                avoid: Default::default(),
                terminated: true,
                known_failed: 0,
                guard_holds: 0,
                detours: 0,
                agreed_loss: None,
                fail_timeout_s: None,
            },
        };
        let mut sent = 0;
        for i in 0..50u32 {
            let junk: Vec<u8> = (0..64).map(|k| (k * 7 + i) as u8).collect();
            for (key, bytes) in [
                (keys::sensors(&run, 5), old_step.encode(&run)),
                (keys::sensors(&run, 5), old_step.encode("another-run")),
                (keys::sensors(&run, 5), junk.clone()),
                (keys::cmd(&run, 3), old_reply.encode(&run)),
                (keys::cmd(&run, 3), old_reply.encode("another-run")),
                (keys::cmd(&run, 3), junk.clone()),
                (keys::control(&run), junk),
            ] {
                s.put(key, bytes).wait().unwrap();
                sent += 1;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        sent
    })
}

#[test]
fn launch_matches_the_in_process_run_byte_for_byte_despite_rogue_frames() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let local = temp("local");
    let o = bin()
        .arg("run")
        .arg(paper())
        .arg("--out")
        .arg(&local)
        .arg("--no-viz")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dist = temp("dist");
    let (run, port) = (format!("same{}", std::process::id()), free_port());
    let mut child = launch(&dist, &run, port, &[]);
    let attack = rogue(port, &run);
    let stderr = await_up(&mut child);
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    assert!(attack.join().unwrap() > 0);
    no_orphans(&run, port);
    for f in ["trajectories.csv", "events.jsonl"] {
        let a = std::fs::read(local.join(f)).unwrap();
        let b = std::fs::read(dist.join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs between the in-process and the distributed run"
        );
    }
    assert_eq!(metrics_less_wall(&local), metrics_less_wall(&dist));
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dist.join("distributed.json")).unwrap())
            .unwrap();
    assert_eq!(d["robots"], 36);
    assert_eq!(d["link"]["lost"].as_array().unwrap().len(), 0);
    assert!(
        d["link"]["rejected"].as_u64().unwrap() >= 100,
        "the world dropped the rogue answers: {d}"
    );
    let log = std::fs::read_to_string(dist.join("logs/robot-5.log")).unwrap();
    let rejected: u64 = log
        .split(" frames rejected")
        .next()
        .and_then(|s| s.rsplit(", ").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("robot 5's summary: {log}"));
    assert!(rejected >= 100, "robot 5 dropped the rogue steps: {log}");
    for d in [local, dist] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn ctrl_c_stops_every_process() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let out = temp("sigint");
    let (run, port) = (format!("int{}", std::process::id()), free_port());
    let mut child = launch(&out, &run, port, &[]);
    let stderr = await_up(&mut child);
    assert_eq!(
        processes_with(&format!("--run {run}")).len(),
        37,
        "world and 36 robots"
    );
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
    let mut child = launch(&out, &run, port, &["--answer-timeout", "3"]);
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
