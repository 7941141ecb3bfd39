//! Property tests of the CDR decoders: no input makes them panic, and what
//! the encoders write comes back exactly. `PROPTEST_CASES=100000 cargo test
//! --release -p swarmform-ros --test fuzz_cdr` fuzzes longer.

use proptest::prelude::*;
use swarmform_control::Twist;
use swarmform_ros::{
    decode_odometry, decode_twist, encode_odometry, encode_twist, Odometry, TwistKind,
};

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(1e300)
    ]
}

fn odometry() -> impl Strategy<Value = Odometry> {
    (
        (any::<i32>(), 0u32..1_000_000_000),
        "\\PC{0,24}",
        "\\PC{0,24}",
        proptest::array::uniform3(finite()),
        proptest::array::uniform4(finite()),
        proptest::collection::vec(finite(), 36),
        proptest::array::uniform3(finite()),
        proptest::array::uniform3(finite()),
        proptest::collection::vec(finite(), 36),
    )
        .prop_map(
            |(stamp, frame_id, child_frame_id, position, orientation, pc, linear, angular, tc)| {
                Odometry {
                    stamp,
                    frame_id,
                    child_frame_id,
                    position,
                    orientation,
                    pose_covariance: pc.try_into().unwrap_or([0.0; 36]),
                    linear,
                    angular,
                    twist_covariance: tc.try_into().unwrap_or([0.0; 36]),
                }
            },
        )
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
    fn any_bytes_decode_to_a_value_or_an_error(bytes in proptest::collection::vec(any::<u8>(), 0..800)) {
        let _ = decode_twist(TwistKind::Plain, &bytes);
        let _ = decode_twist(TwistKind::Stamped, &bytes);
        let _ = decode_odometry(&bytes);
    }

    #[test]
    fn odometry_comes_back_exactly_and_cut_short_is_an_error(o in odometry(), cut in any::<prop::sample::Index>()) {
        let b = encode_odometry(&o);
        prop_assert_eq!(decode_odometry(&b), Ok(o));
        let short = &b[..cut.index(b.len())];
        prop_assert!(decode_odometry(short).is_err());
    }

    #[test]
    fn a_valid_message_with_a_byte_changed_never_panics(o in odometry(), at in any::<prop::sample::Index>(), byte in any::<u8>()) {
        let mut b = encode_odometry(&o);
        let i = at.index(b.len());
        b[i] = byte;
        let _ = decode_odometry(&b);
    }

    #[test]
    fn commands_come_back_exactly(v in finite(), w in finite(), t in 0.0..1e6f64) {
        let cmd = Twist { v, w };
        for kind in [TwistKind::Plain, TwistKind::Stamped] {
            let (back, stamp) = decode_twist(kind, &encode_twist(kind, cmd, t)).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert_eq!(back, cmd);
            prop_assert_eq!(stamp.is_some(), kind == TwistKind::Stamped);
        }
    }
}
