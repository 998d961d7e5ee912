//! Printing compensated joint values: a fixed number of decimals (default 4: 1e-4° at
//! 0.6 m is about 1 µm), never more significant digits than a RAPID `num` keeps.

use super::number::POW10;

/// Significant decimal digits that a RAPID `num` (IEEE single precision) keeps.
pub const NUM_SIGNIFICANT_DIGITS: usize = 7;
/// Default number of decimals of a rewritten joint value.
pub const DEFAULT_DECIMALS: usize = 4;
/// Fewest decimals accepted: fewer would round away more than the compensation adds.
pub const MIN_DECIMALS: usize = 1;
/// Most decimals accepted (a value below 1° then still has at most 7 significant digits).
pub const MAX_DECIMALS: usize = NUM_SIGNIFICANT_DIGITS;

/// `10^NUM_SIGNIFICANT_DIGITS`: a scaled value below it has at most that many digits.
const SIGNIFICANT_LIMIT: u64 = 10_000_000;
/// Largest scaled value printed by integer arithmetic (exact in an `f64`).
const MAX_SCALED: f64 = 9_007_199_254_740_992.0;

/// A value as it will be printed: its magnitude scaled to an integer at the decimals that
/// will really be printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Printed {
    /// `round(|value| · 10^decimals)`.
    scaled: u64,
    /// Decimals printed.
    decimals: usize,
    /// Whether a `-` is printed (never for a value that prints as zero).
    negative: bool,
}

impl Printed {
    /// How `value_deg` prints at `decimals` decimals (fewer where the integer part leaves
    /// room for fewer within [`NUM_SIGNIFICANT_DIGITS`]); `None` for values that are not
    /// finite or too large to print that way.
    pub(crate) fn of(value_deg: f64, decimals: usize) -> Option<Printed> {
        let mag = value_deg.abs();
        let mut d = decimals.min(MAX_DECIMALS);
        loop {
            let scaled = (mag * POW10[d]).round();
            if scaled.is_nan() || scaled >= MAX_SCALED {
                return None;
            }
            let n = scaled as u64;
            if d == 0 || n < SIGNIFICANT_LIMIT {
                return Some(Printed {
                    scaled: n,
                    decimals: d,
                    negative: value_deg.is_sign_negative() && n > 0,
                });
            }
            d -= 1;
        }
    }

    /// Half a unit of the last printed decimal, degrees.
    pub(crate) fn half_unit_deg(&self) -> f64 {
        0.5 / POW10[self.decimals]
    }

    /// Appends the text to `out`: the sign, the integer part, and the decimals with their
    /// leading zeros (`0.0012`), each part by `itoa`.
    pub(crate) fn write_to(&self, out: &mut String) {
        let d = self.decimals.min(MAX_DECIMALS);
        let unit = POW10_U64[d];
        if self.negative {
            out.push('-');
        }
        let mut digits = itoa::Buffer::new();
        out.push_str(digits.format(self.scaled / unit));
        if d > 0 {
            out.push('.');
            let fraction = digits.format(self.scaled % unit);
            for _ in fraction.len()..d {
                out.push('0');
            }
            out.push_str(fraction);
        }
    }
}

/// `10^d` for the decimals printed, as integers.
const POW10_U64: [u64; MAX_DECIMALS + 1] =
    [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

/// `value_deg` printed with `decimals` decimals, or fewer where the integer part leaves
/// room for fewer within [`NUM_SIGNIFICANT_DIGITS`]; no `+`, and never `-0.0000`.
pub fn format_deg(value_deg: f64, decimals: usize) -> String {
    let mut text = String::new();
    write_deg(value_deg, decimals, &mut text);
    text
}

/// [`format_deg`], appended to `out`.
pub(crate) fn write_deg(value_deg: f64, decimals: usize, out: &mut String) {
    match Printed::of(value_deg, decimals) {
        Some(p) => p.write_to(out),
        // Not a joint value; print it plainly rather than fail.
        None => out.push_str(&value_deg.to_string()),
    }
}

/// The decimals [`format_deg`] really prints for `value_deg`.
pub fn printed_decimals(value_deg: f64, decimals: usize) -> usize {
    Printed::of(value_deg, decimals)
        .map(|p| p.decimals)
        .unwrap_or(0)
}

/// Half a unit of the last printed decimal of `value_deg`, degrees: a number whose
/// compensated value moves by less keeps its original text, which is then as close to the
/// compensated value as any print would be.
pub fn keep_tolerance_deg(value_deg: f64, decimals: usize) -> f64 {
    match Printed::of(value_deg, decimals) {
        Some(p) => p.half_unit_deg(),
        None => 0.5,
    }
}

/// Digits of a plain decimal print (`123.4500` → 7), leading zeros not counted.
#[cfg(test)]
fn significant_digits(text: &str) -> usize {
    text.bytes()
        .filter(u8::is_ascii_digit)
        .skip_while(|&c| c == b'0')
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_significant_limit_is_ten_to_the_significant_digits() {
        assert_eq!(SIGNIFICANT_LIMIT, 10u64.pow(NUM_SIGNIFICANT_DIGITS as u32));
    }

    /// The printer as first written: digits least significant first into a buffer, the
    /// point after `decimals` of them, at least `decimals + 1` digits, then the sign.
    fn digit_by_digit(p: &Printed) -> String {
        let mut text = Vec::new();
        let mut m = p.scaled;
        let mut written = 0;
        while m > 0 || written <= p.decimals {
            if written == p.decimals && p.decimals > 0 {
                text.push(b'.');
            }
            text.push(b'0' + (m % 10) as u8);
            m /= 10;
            written += 1;
        }
        if p.negative {
            text.push(b'-');
        }
        text.reverse();
        String::from_utf8(text).unwrap()
    }

    #[test]
    fn the_parts_print_like_digit_by_digit() {
        let mut cases = vec![(0, 0), (0, 4), (5, 4), (12, 4), (10_000, 4), (9_999_999, 7)];
        cases.extend((0..=MAX_DECIMALS).map(|d| (10u64.pow(d as u32) - 1, d)));
        cases.extend((0..=MAX_DECIMALS).map(|d| (10u64.pow(d as u32), d)));
        cases.push((9_007_199_254_740_991, 0));
        for (scaled, decimals) in cases {
            for negative in [false, true] {
                let p = Printed {
                    scaled,
                    decimals,
                    negative,
                };
                let mut ours = String::from("x");
                p.write_to(&mut ours);
                assert_eq!(&ours[1..], digit_by_digit(&p), "{p:?}");
            }
        }
    }

    #[test]
    fn fixed_decimals_without_plus_or_negative_zero() {
        assert_eq!(format_deg(96.76512, 4), "96.7651");
        assert_eq!(format_deg(146.217, 4), "146.2170");
        assert_eq!(format_deg(-10.89951, 4), "-10.8995");
        assert_eq!(format_deg(-0.00001, 4), "0.0000");
        assert_eq!(format_deg(0.055272, 6), "0.055272");
    }

    #[test]
    fn never_more_than_seven_significant_digits() {
        assert_eq!(format_deg(174.68812345, 6), "174.6881");
        assert_eq!(format_deg(-12.3456789, 7), "-12.34568");
        assert_eq!(format_deg(399.99999, 5), "400.0000");
        assert_eq!(printed_decimals(174.6881, 6), 4);
        assert!((keep_tolerance_deg(174.6881, 6) - 0.5e-4).abs() < 1e-15);
    }

    proptest! {
        #[test]
        fn every_printed_value_prints_like_digit_by_digit(v in -400.0f64..400.0, d in 0..=MAX_DECIMALS) {
            if let Some(p) = Printed::of(v, d) {
                let mut ours = String::new();
                p.write_to(&mut ours);
                prop_assert_eq!(ours, digit_by_digit(&p));
            }
        }

        #[test]
        fn print_is_close_and_short(v in -400.0f64..400.0, d in MIN_DECIMALS..=MAX_DECIMALS) {
            let text = format_deg(v, d);
            let back: f64 = text.parse().unwrap();
            prop_assert!((back - v).abs() <= keep_tolerance_deg(v, d) * 1.000_001, "{v} {d} {text}");
            prop_assert!(significant_digits(&text) <= NUM_SIGNIFICANT_DIGITS, "{text}");
            prop_assert!(!text.starts_with('+'));
            // The same digits as the standard library's correctly rounded print, except
            // (rarely) in the last digit at an exact tie.
            let d_eff = printed_decimals(v, d);
            let std_text = format!("{:.*}", d_eff, v.abs());
            let ours = text.trim_start_matches('-');
            if ours != std_text {
                let a: f64 = ours.parse().unwrap();
                let b: f64 = std_text.parse().unwrap();
                prop_assert!((a - b).abs() <= 1.000_001 * 10f64.powi(-(d_eff as i32)), "{ours} {std_text}");
            }
            // What a single-precision num makes of it prints back the same.
            let f = back as f32;
            prop_assert!(((f as f64) - back).abs() <= keep_tolerance_deg(v, d), "{text}");
        }
    }
}
