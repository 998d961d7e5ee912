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

/// `value_deg` printed with `decimals` decimals, or fewer where the integer part leaves
/// room for fewer within [`NUM_SIGNIFICANT_DIGITS`]; no `+`, and never `-0.0000`.
pub fn format_deg(value_deg: f64, decimals: usize) -> String {
    let mut d = decimals.min(MAX_DECIMALS);
    let mag = value_deg.abs();
    let mut text = format!("{mag:.d$}");
    while d > 0 && significant_digits(&text) > NUM_SIGNIFICANT_DIGITS {
        d -= 1;
        text = format!("{mag:.d$}");
    }
    if value_deg.is_sign_negative() && text.bytes().any(|c| matches!(c, b'1'..=b'9')) {
        text.insert(0, '-');
    }
    text
}

/// The decimals [`format_deg`] really prints for `value_deg`.
pub fn printed_decimals(value_deg: f64, decimals: usize) -> usize {
    let text = format_deg(value_deg, decimals);
    text.find('.').map(|p| text.len() - p - 1).unwrap_or(0)
}

/// Half a unit of the last printed decimal of `value_deg`, degrees: a number whose
/// compensated value moves by less keeps its original text, which is then as close to the
/// compensated value as any print would be.
pub fn keep_tolerance_deg(value_deg: f64, decimals: usize) -> f64 {
    let d = printed_decimals(value_deg, decimals) as i32;
    0.5 * 10f64.powi(-d)
}

/// Digits of a plain decimal print (`123.4500` → 7), leading zeros not counted.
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
            // What a single-precision num makes of it prints back the same.
            let f = back as f32;
            prop_assert!(((f as f64) - back).abs() <= keep_tolerance_deg(v, d), "{text}");
        }
    }
}
