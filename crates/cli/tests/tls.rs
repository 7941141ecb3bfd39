//! The shipped Zenoh configs for runs across machines
//! (`docs/zenoh/router-quic.json5`, `docs/zenoh/member-quic.json5`), tested
//! as they are: a router with QUIC (TLS 1.3), client certificates and
//! access control,
//! the world and 36 robot processes as its members, and a visitor whose
//! certificate the same authority signed but whom the access control
//! keeps off the run's keys.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use swarmform_net::keys;
use swarmform_net::zenoh::Wait;

struct Kill(Child);

impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmform"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A free UDP port (QUIC runs over UDP).
fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A certificate authority, and certificates it signed for the router
/// (named localhost), a member and a visitor, as PEM files in `d`.
fn certificates(d: &Path) {
    use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, KeyPair};
    let ca_key = KeyPair::generate().unwrap();
    let mut ca = CertificateParams::new(Vec::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, "swarmform test authority");
    let ca_cert = ca.self_signed(&ca_key).unwrap();
    std::fs::write(d.join("ca.pem"), ca_cert.pem()).unwrap();
    for (name, common) in [
        ("router", "localhost"),
        ("member", "swarmform-member"),
        ("visitor", "visitor"),
    ] {
        let key = KeyPair::generate().unwrap();
        let mut p = CertificateParams::new(vec!["localhost".to_string()]).unwrap();
        p.distinguished_name.push(DnType::CommonName, common);
        let cert = p.signed_by(&key, &ca_cert, &ca_key).unwrap();
        std::fs::write(d.join(format!("{name}.pem")), cert.pem()).unwrap();
        std::fs::write(d.join(format!("{name}-key.pem")), key.serialize_pem()).unwrap();
    }
}

/// A shipped config, on this test's port.
fn config(name: &str, port: u16) -> String {
    let text = std::fs::read_to_string(root().join("docs/zenoh").join(name)).unwrap();
    assert!(text.contains("localhost:7448"), "{name} names its port");
    text.replace("localhost:7448", &format!("localhost:{port}"))
}

#[test]
fn a_run_over_quic_with_access_control_keeps_visitors_off_its_keys() {
    let d = std::env::temp_dir().join(format!("swarmform-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    certificates(&d);
    let port = free_port();
    std::fs::write(d.join("router.json5"), config("router-quic.json5", port)).unwrap();
    let member = config("member-quic.json5", port);
    std::fs::write(d.join("member.json5"), &member).unwrap();
    assert!(bin()
        .arg("secret")
        .arg(d.join("secret"))
        .status()
        .unwrap()
        .success());
    let mut children = vec![Kill(
        bin()
            .args(["router", "--zenoh-config", "router.json5"])
            .current_dir(&d)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )];
    // The visitor: a certificate of the same authority, another name.
    let abs = |f: &str| d.join(f).display().to_string();
    let visitor = member
        .replace("\"ca.pem\"", &format!("{:?}", abs("ca.pem")))
        .replace("\"member.pem\"", &format!("{:?}", abs("visitor.pem")))
        .replace(
            "\"member-key.pem\"",
            &format!("{:?}", abs("visitor-key.pem")),
        );
    std::fs::write(d.join("visitor.json5"), visitor).unwrap();
    let cfg = swarmform_net::session::from_file(&d.join("visitor.json5")).unwrap();
    let visitor = swarmform_net::session::open_retrying(
        cfg,
        Duration::from_secs(30),
        Duration::from_millis(100),
    )
    .expect("the visitor connects");
    let run = "tls1";
    // (Its own puts would come back to it through its own session: not
    // those.)
    let overheard = visitor
        .declare_subscriber(format!("swarm/{run}/**"))
        .allowed_origin(swarmform_net::zenoh::sample::Locality::Remote)
        .wait()
        .unwrap();
    // A client without a certificate is not let in at all.
    let bare = member
        .replace("connect_certificate", "// ")
        .replace("connect_private_key", "// ")
        .replace("\"ca.pem\"", &format!("{:?}", abs("ca.pem")));
    std::fs::write(d.join("bare.json5"), bare).unwrap();
    let bare = swarmform_net::session::from_file(&d.join("bare.json5")).unwrap();
    assert!(
        swarmform_net::session::open(bare).is_err(),
        "a client without a certificate connected"
    );
    let lattice = [
        "--set",
        "planner.kind=lattice",
        "--set",
        "sensors.estimator=ekf",
    ];
    let out = d.join("out");
    let mut world = bin();
    world
        .arg("world")
        .arg(root().join("scenarios/paper.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--run", run, "--secret-file", "secret", "--no-viz"])
        .args(["--zenoh-config", "member.json5"])
        .args(lattice)
        .current_dir(&d)
        .stderr(Stdio::piped());
    let mut world = world.spawn().unwrap();
    let world_err = world.stderr.take().unwrap();
    let world_err = std::thread::spawn(move || std::io::read_to_string(world_err).unwrap());
    for i in 0..36 {
        std::fs::create_dir_all(d.join("logs")).unwrap();
        let log = std::fs::File::create(d.join(format!("logs/robot-{i}.log"))).unwrap();
        children.push(Kill(
            bin()
                .args(["robot", "--id", &i.to_string(), "--run", run])
                .args(["--secret-file", "secret", "--zenoh-config", "member.json5"])
                .current_dir(&d)
                .stderr(log)
                .spawn()
                .unwrap(),
        ));
    }
    // While the run is on, the visitor tries the Stop that a stranger
    // could once send.
    let stop = swarmform_net::frame::Frame::Stop {
        reason: "visitor".into(),
    };
    for n in 1..=20 {
        let _ = visitor.put(keys::control(run), stop.encode(run, n)).wait();
        std::thread::sleep(Duration::from_millis(100));
    }
    let status = world.wait().unwrap();
    let said = world_err.join().unwrap();
    assert!(status.success(), "{said}");
    // The access control let nothing of the run out to the visitor, and
    // nothing of the visitor's in: no robot saw a single forged frame.
    if let Ok(Some(s)) = overheard.try_recv() {
        panic!("the visitor overheard {} of the run", s.key_expr());
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["outcome"], "completed", "{m}");
    assert_eq!(m["collisions"], 0, "{m}");
    let deadline = Instant::now() + Duration::from_secs(10);
    for c in children.iter_mut().skip(1) {
        while matches!(c.0.try_wait(), Ok(None)) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    for i in 0..36 {
        let log = std::fs::read_to_string(d.join(format!("logs/robot-{i}.log"))).unwrap();
        assert!(
            log.contains("frames rejected (0 forged, 0 replayed), stopped: run over"),
            "robot {i}: {log}"
        );
    }
    // The same run as in-process, byte for byte.
    let local = d.join("local");
    let o = bin()
        .arg("run")
        .arg(root().join("scenarios/paper.toml"))
        .arg("--out")
        .arg(&local)
        .arg("--no-viz")
        .args(lattice)
        .output()
        .unwrap();
    assert!(o.status.success());
    for f in ["trajectories.csv", "events.jsonl"] {
        assert!(
            std::fs::read(local.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
            "{f} differs"
        );
    }
    drop(children);
    let _ = std::fs::remove_dir_all(&d);
}
