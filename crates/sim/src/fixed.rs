//! Numbers with a fixed number of decimals, written as `format!("{x:.d$}")`
//! writes them, byte for byte, in a fraction of its time: the trajectory
//! rows are millions of such numbers, and the standard formatter's exact
//! path (a big-number division whenever its fast path gives up) was a
//! seventh of a 1,024-robot row run.
//!
//! The fast path scales `|x|` by `10^d` and rounds to the nearest integer.
//! The product is within half an ulp of the exact one, under 7.5e-9 for
//! the magnitudes it takes (scaled, below 1e8), so it rounds as the
//! exact value does unless that is within a millionth of a tie; those
//! values, and every one out of range or not finite, go to the standard
//! formatter.

use std::io::Write;

/// Scaled magnitudes from which the standard formatter is used: below it
/// an ulp is under 1.5e-8.
const FAST_BELOW: f64 = 1e8;

/// How close to a tie (a half) the scaled value may come on the fast path.
const TIE_MARGIN: f64 = 1e-6;

/// Powers of ten a fast path takes.
const POW10: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// Appends `x` with `decimals` decimals, exactly as `{x:.decimals$}`
/// formats it.
pub fn push(out: &mut Vec<u8>, x: f64, decimals: usize) {
    let Some(&scale) = POW10.get(decimals) else {
        return standard(out, x, decimals);
    };
    let y = x.abs() * scale as f64;
    if y.is_nan() || y >= FAST_BELOW {
        return standard(out, x, decimals);
    }
    let fraction = y - y.floor();
    if (fraction - 0.5).abs() < TIE_MARGIN {
        return standard(out, x, decimals);
    }
    // Below 1e8 and away from a tie: the nearest integer is the exact
    // value's.
    let r = y.round() as u64;
    if x.is_sign_negative() {
        out.push(b'-');
    }
    push_digits(out, r / scale);
    if decimals > 0 {
        out.push(b'.');
        let frac = r % scale;
        let mut digits = [b'0'; 8];
        let mut rest = frac;
        for d in digits[..decimals].iter_mut().rev() {
            *d = b'0' + (rest % 10) as u8;
            rest /= 10;
        }
        out.extend_from_slice(&digits[..decimals]);
    }
}

/// Appends an unsigned integer's decimal digits.
pub fn push_digits(out: &mut Vec<u8>, mut n: u64) {
    let mut buf = [0u8; 20];
    let mut at = buf.len();
    loop {
        at -= 1;
        buf[at] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[at..]);
}

fn standard(out: &mut Vec<u8>, x: f64, decimals: usize) {
    // Writing to a Vec cannot fail.
    let _ = write!(out, "{x:.decimals$}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn both(x: f64, d: usize) {
        let mut fast = Vec::new();
        push(&mut fast, x, d);
        let fast = String::from_utf8(fast).expect("ASCII");
        assert_eq!(fast, format!("{x:.d$}"), "{x:e} with {d} decimals");
    }

    #[test]
    fn it_writes_what_the_standard_formatter_writes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            0.125,
            0.0625,
            -0.00001,
            0.00005,
            0.99995,
            9.99995,
            -9.99995,
            1e-300,
            f64::MIN_POSITIVE,
            1234.56785,
            9999.99995,
            99_999.999_95,
            1e4,
            1e7,
            1e8,
            1e15,
            1e300,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI,
            -std::f64::consts::FRAC_PI_2,
        ];
        for d in 0..=9 {
            for &x in &special {
                both(x, d);
            }
        }
        for _ in 0..200_000 {
            let d = rng.gen_range(0..=9);
            let x = match rng.gen_range(0..5) {
                0 => rng.gen_range(-1.0..1.0),
                1 => rng.gen_range(-2e4..2e4),
                2 => rng.gen_range(-1e-3..1e-3),
                // Near a tie of its decimals: k + 1/2 units of the last.
                3 => {
                    let unit = 10f64.powi(-(d as i32));
                    (rng.gen_range(-1e5..1e5_f64).round() + 0.5) * unit
                        + rng.gen_range(-1e-12..1e-12)
                }
                // Binary fractions, which can be exact ties.
                _ => f64::from(rng.gen_range(-1_000_000..1_000_000)) / 1024.0,
            };
            both(x, d);
        }
    }

    #[test]
    fn integers_are_written_whole() {
        for n in [0u64, 7, 10, 99, 100, 12_345, u64::MAX] {
            let mut out = Vec::new();
            push_digits(&mut out, n);
            assert_eq!(out, n.to_string().as_bytes());
        }
    }
}
