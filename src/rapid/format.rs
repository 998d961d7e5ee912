//! Printing compensated joint values: a fixed number of decimals (default 4: 1e-4° at
//! 0.6 m is about 1 µm), never more significant digits than a RAPID `num` keeps.

/// Significant decimal digits that a RAPID `num` (IEEE single precision) keeps.
pub const NUM_SIGNIFICANT_DIGITS: usize = 7;
/// Default number of decimals of a rewritten joint value.
pub const DEFAULT_DECIMALS: usize = 4;
/// Fewest decimals accepted: fewer would round away more than the compensation adds.
pub const MIN_DECIMALS: usize = 1;
/// Most decimals accepted (a value below 1° then still has at most 7 significant digits).
pub const MAX_DECIMALS: usize = NUM_SIGNIFICANT_DIGITS;

/// Largest scaled value printed by integer arithmetic (exact in an `f64`).
const MAX_SCALED: f64 = 9_007_199_254_740_992.0;

/// `|value_deg|` scaled to an integer at the printed decimals, and those decimals; `None`
/// for values that are not finite or too large to print that way.
fn fixed(value_deg: f64, decimals: usize) -> Option<(u64, usize)> {
    let mag = value_deg.abs();
    let mut d = decimals.min(MAX_DECIMALS);
    loop {
        let scaled = (mag * 10f64.powi(d as i32)).round();
        if scaled.is_nan() || scaled >= MAX_SCALED {
            return None;
        }
        let n = scaled as u64;
        if d == 0 || digits(n) <= NUM_SIGNIFICANT_DIGITS {
            return Some((n, d));
        }
        d -= 1;
    }
}

/// Decimal digits of `n` (0 for 0: leading zeros are not significant).
fn digits(mut n: u64) -> usize {
    let mut k = 0;
    while n > 0 {
        n /= 10;
        k += 1;
    }
    k
}

/// `value_deg` printed with `decimals` decimals, or fewer where the integer part leaves
/// room for fewer within [`NUM_SIGNIFICANT_DIGITS`]; no `+`, and never `-0.0000`.
pub fn format_deg(value_deg: f64, decimals: usize) -> String {
    let Some((n, d)) = fixed(value_deg, decimals) else {
        // Not a joint value; print it plainly rather than fail.
        return format!("{value_deg}");
    };
    let pow = 10u64.pow(d as u32);
    let mut text = String::with_capacity(12);
    if value_deg.is_sign_negative() && n > 0 {
        text.push('-');
    }
    text.push_str(&(n / pow).to_string());
    if d > 0 {
        let frac = (n % pow).to_string();
        text.push('.');
        for _ in frac.len()..d {
            text.push('0');
        }
        text.push_str(&frac);
    }
    text
}

/// The decimals [`format_deg`] really prints for `value_deg`.
pub fn printed_decimals(value_deg: f64, decimals: usize) -> usize {
    fixed(value_deg, decimals).map(|(_, d)| d).unwrap_or(0)
}

/// Half a unit of the last printed decimal of `value_deg`, degrees: a number whose
/// compensated value moves by less keeps its original text, which is then as close to the
/// compensated value as any print would be.
pub fn keep_tolerance_deg(value_deg: f64, decimals: usize) -> f64 {
    let d = printed_decimals(value_deg, decimals) as i32;
    0.5 * 10f64.powi(-d)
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
