//! Property tests of the frame codec: every frame comes back bit for bit,
//! and a valid frame with any of its values swapped for a hostile one
//! (out of range, of another type, absurdly long) decodes to a frame or
//! to an error, never a panic. `PROPTEST_CASES=100000 cargo test --release
//! -p swarmform-net --test fuzz_frames` fuzzes longer.

use proptest::prelude::*;
use swarmform_control::Sensors;
use swarmform_core::{Channel, Envelope, Message, Vec2};
use swarmform_net::frame::Frame;

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        Just(-0.0),
        Just(5e-324)
    ]
}

fn step() -> impl Strategy<Value = Frame> {
    (
        any::<u64>(),
        float(),
        float(),
        proptest::array::uniform2(any::<i64>()),
        proptest::option::of((float(), float())),
        proptest::collection::vec((any::<u32>(), any::<u32>(), any::<u32>()), 0..6),
    )
        .prop_map(|(step, now, dt, ticks, gps, inbox)| Frame::Step {
            step,
            now,
            dt,
            sensors: Sensors {
                ticks,
                gps: gps.map(|(x, y)| Vec2::new(x, y)),
            },
            inbox: inbox
                .into_iter()
                .map(|(from, robot, target)| Envelope {
                    from,
                    channel: if from % 2 == 0 {
                        Channel::Global
                    } else {
                        Channel::Local
                    },
                    msg: Message::Claim { robot, target },
                })
                .collect(),
            neighbours: vec![],
        })
}

/// Values a hostile sender may put where a number or string belongs.
const HOSTILE: &[&str] = &[
    "1e400",
    "-1e400",
    "18446744073709551616",
    "-1",
    "-0",
    "0.5",
    "NaN",
    "null",
    "true",
    "\"\"",
    "\"\\ud800\"",
    "[]",
    "{}",
    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
];

/// The byte ranges of the JSON scalars (numbers, strings, literals) in `s`.
fn scalars(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'"' => {
                let start = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                // A key is followed by a colon; only values are swapped.
                if b.get(i) != Some(&b':') {
                    out.push((start, i.min(b.len())));
                }
            }
            b'-' | b'0'..=b'9' | b't' | b'f' | b'n' => {
                let start = i;
                while i < b.len() && !matches!(b[i], b',' | b'}' | b']') {
                    i += 1;
                }
                out.push((start, i));
            }
            _ => i += 1,
        }
    }
    out
}

/// `PROPTEST_CASES` if set, else `default` (what `cargo test` and CI run).
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(512), ..ProptestConfig::default() })]

    #[test]
    fn step_frames_come_back_bit_for_bit(f in step()) {
        let bytes = f.encode("r1", 1);
        prop_assert_eq!(Frame::decode(&bytes, "r1").map_err(|e| TestCaseError::fail(e.to_string()))?, (1, f));
    }

    #[test]
    fn a_value_swapped_for_a_hostile_one_never_panics(
        f in step(),
        which in any::<prop::sample::Index>(),
        with in 0..HOSTILE.len(),
    ) {
        let text = String::from_utf8(f.encode("r1", 1)).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let spots = scalars(&text);
        prop_assume!(!spots.is_empty());
        let (a, b) = spots[which.index(spots.len())];
        let bad = format!("{}{}{}", &text[..a], HOSTILE[with], &text[b..]);
        if let Ok((n, g)) = Frame::decode(bad.as_bytes(), "r1") {
            // What decodes is a frame: it re-encodes to itself.
            prop_assert_eq!(Frame::decode(&g.encode("r1", n), "r1").map_err(|e| TestCaseError::fail(e.to_string()))?, (n, g));
        }
    }

    #[test]
    fn arbitrary_bytes_never_open_a_link(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let mut link = swarmform_net::seal::Link::new("r1", swarmform_net::seal::Secret::from_bytes([5; 32]));
        prop_assert!(link.open("swarm/r1/control", &bytes).is_err());
        prop_assert_eq!(link.dropped.forged, 1);
    }

    #[test]
    fn stop_and_hello_carry_any_text_and_id(reason in "\\PC{0,64}", robot in any::<u32>()) {
        for f in [Frame::Stop { reason: reason.clone() }, Frame::Hello { robot }] {
            prop_assert_eq!(Frame::decode(&f.encode("r1", 2), "r1").map_err(|e| TestCaseError::fail(e.to_string()))?, (2, f));
        }
    }
}
