//! The frame decoder under hostile input: seeded random mutations of valid
//! frames (bit flips, cuts, splices, random bytes) never panic, and what
//! decodes is a frame of this run and version.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmform_control::{Neighbour, Outputs, Phase, Sensors, Status, Twist};
use swarmform_core::{Channel, Envelope, Message, Vec2};
use swarmform_net::frame::{Frame, FrameError};

fn samples() -> Vec<Frame> {
    let status = Status {
        id: 4,
        phase: Phase::ToTarget,
        estimate: Default::default(),
        target: Some(Vec2::new(0.25, -0.5)),
        row: Some(2),
        avoid: Default::default(),
        terminated: false,
        known_failed: 1,
        guard_holds: 3,
        detours: 0,
        agreed_loss: Some(0.125),
        fail_timeout_s: Some(5.0),
    };
    vec![
        Frame::Hello { robot: 4 },
        Frame::Step {
            step: 17,
            now: 0.34,
            dt: 0.02,
            sensors: Sensors {
                ticks: [1234, -56],
                gps: Some(Vec2::new(0.1 + 0.2, -1.0 / 3.0)),
            },
            inbox: vec![Envelope {
                from: 2,
                channel: Channel::Global,
                msg: Message::RowMoving { row: 1 },
            }],
            neighbours: vec![Neighbour {
                rel_pos: Vec2::new(0.3, 0.0),
                vel: Vec2::new(0.0, 0.22),
            }],
        },
        Frame::Reply {
            robot: 4,
            step: 17,
            outputs: Outputs {
                cmd: Twist { v: 0.22, w: -0.1 },
                outbox: vec![(
                    Channel::Local,
                    Message::Claim {
                        robot: 4,
                        target: 9,
                    },
                )],
            },
            status,
        },
        Frame::Stop {
            reason: "run over".into(),
        },
        Frame::Assign {
            robot: 7,
            spec: Box::new(paper_spec(7)),
            replan: None,
        },
        lattice_assign(7),
    ]
}

/// Robot `id`'s share of the paper's experiment planned on the lattice,
/// with what it re-plans with, as the world sends it.
fn lattice_assign(id: u32) -> Frame {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/lattice.toml");
    let s = swarmform_sim::Scenario::load(std::path::Path::new(file), &[]).unwrap();
    let plan = swarmform_sim::Plan::of(&s).unwrap();
    let replan = plan.replan_setup(&s).map(Box::new);
    assert!(replan.is_some(), "lattice.toml re-plans");
    Frame::Assign {
        robot: id,
        spec: Box::new(plan.spec(&s, id)),
        replan,
    }
}

/// Robot `id`'s share of the paper's rows plan, as the world sends it.
fn paper_spec(id: u32) -> swarmform_control::spec::RobotSpec {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml");
    let s = swarmform_sim::Scenario::load(std::path::Path::new(file), &[]).unwrap();
    swarmform_sim::Plan::of(&s).unwrap().spec(&s, id)
}

#[test]
fn a_robot_built_from_its_assign_frame_is_the_planned_one() {
    let spec = paper_spec(7);
    let bytes = Frame::Assign {
        robot: 7,
        spec: Box::new(spec.clone()),
        replan: None,
    }
    .encode("r", 1);
    let Ok((1, Frame::Assign { spec: got, .. })) = Frame::decode(&bytes, "r") else {
        panic!("the assign frame decodes");
    };
    assert_eq!(*got, spec);
    assert_eq!(got.build().status(), spec.build().status());
}

#[test]
fn frames_round_trip_bit_for_bit() {
    for f in samples() {
        let (_, back) = Frame::decode(&f.encode("r1", 9), "r1").unwrap();
        assert_eq!(back, f);
        // f64s come back exactly, not to the nearest print.
        if let (Frame::Step { sensors: a, .. }, Frame::Step { sensors: b, .. }) = (&f, &back) {
            let (ga, gb) = (a.gps.unwrap(), b.gps.unwrap());
            assert_eq!(ga.x.to_bits(), gb.x.to_bits());
            assert_eq!(ga.y.to_bits(), gb.y.to_bits());
        }
    }
}

#[test]
fn foreign_versioned_and_unknown_frames_are_rejected() {
    let f = Frame::Hello { robot: 1 };
    assert!(matches!(
        Frame::decode(&f.encode("other", 1), "r1"),
        Err(FrameError::Foreign { .. })
    ));
    let old = br#"{"v":1,"run":"r1","frame":{"type":"hello","robot":1}}"#;
    assert!(matches!(
        Frame::decode(old, "r1"),
        Err(FrameError::Version { got: 1 })
    ));
    let v = swarmform_core::PROTOCOL_VERSION;
    let extra =
        format!(r#"{{"v":{v},"run":"r1","n":1,"frame":{{"type":"hello","robot":1,"x":2}}}}"#);
    assert!(Frame::decode(extra.as_bytes(), "r1").is_err());
    let unknown = format!(r#"{{"v":{v},"run":"r1","n":1,"frame":{{"type":"reboot"}}}}"#);
    assert!(Frame::decode(unknown.as_bytes(), "r1").is_err());
    let no_counter = format!(r#"{{"v":{v},"run":"r1","frame":{{"type":"hello","robot":1}}}}"#);
    assert!(Frame::decode(no_counter.as_bytes(), "r1").is_err());
    let ok = format!(r#"{{"v":{v},"run":"r1","n":3,"frame":{{"type":"hello","robot":1}}}}"#);
    assert_eq!(Frame::decode(ok.as_bytes(), "r1").unwrap(), (3, f));
}

#[test]
fn mutated_frames_never_panic_the_decoder() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let valid: Vec<Vec<u8>> = samples().iter().map(|f| f.encode("r1", 1)).collect();
    let (mut rejected, mut accepted) = (0u32, 0u32);
    for _ in 0..20_000 {
        let mut b = valid[rng.gen_range(0..valid.len())].clone();
        match rng.gen_range(0..4) {
            0 => {
                for _ in 0..rng.gen_range(1..8) {
                    let i = rng.gen_range(0..b.len());
                    b[i] ^= 1 << rng.gen_range(0..8);
                }
            }
            1 => b.truncate(rng.gen_range(0..b.len())),
            2 => {
                let other = &valid[rng.gen_range(0..valid.len())];
                let cut = rng.gen_range(0..b.len().min(other.len()));
                b.truncate(cut);
                b.extend_from_slice(&other[cut..]);
            }
            _ => b = (0..rng.gen_range(0..200)).map(|_| rng.gen()).collect(),
        }
        match Frame::decode(&b, "r1") {
            Ok((n, f)) => {
                accepted += 1;
                // Whatever decodes re-encodes to a frame that decodes alike.
                assert_eq!(Frame::decode(&f.encode("r1", n), "r1").unwrap(), (n, f));
            }
            Err(_) => rejected += 1,
        }
    }
    assert!(
        rejected > 15_000,
        "{rejected} rejected, {accepted} accepted"
    );
}

/// Sealed frames, mutated: the receiving link takes none of them, and
/// counts every one as forged; the genuine frame still opens afterwards.
#[test]
fn mutated_sealed_frames_are_all_forged() {
    use swarmform_net::seal::{Link, Secret};
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let secret = Secret::from_bytes([42; 32]);
    let (mut tx, mut rx) = (Link::new("r1", secret.clone()), Link::new("r1", secret));
    let key = "swarm/r1/robot/0/sensors";
    for f in samples() {
        let sealed = tx.seal(key, &f);
        for _ in 0..1_000 {
            let mut b = sealed.clone();
            match rng.gen_range(0..3) {
                0 => {
                    let i = rng.gen_range(0..b.len());
                    b[i] ^= 1 << rng.gen_range(0..8);
                }
                1 => b.truncate(rng.gen_range(0..b.len())),
                _ => b.push(rng.gen()),
            }
            assert_eq!(rx.open(key, &b), Err(FrameError::Forged));
        }
        assert_eq!(rx.open(key, &sealed), Ok(f));
    }
    assert_eq!(rx.dropped.forged, 1_000 * samples().len() as u64);
    assert_eq!(rx.dropped.replayed, 0);
}
