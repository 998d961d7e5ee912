//! The value of a RAPID number literal (`10`, `-` apart, `.5`, `5.`, `12.345`, `9E9`,
//! `-245E-2`), correctly rounded like `str::parse::<f64>`, with a fast path for the short
//! literals joint targets are made of.

/// Powers of ten that an `f64` holds exactly, `POW10[k] = 10^k`.
pub(crate) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];
/// Most digits the fast path reads: nineteen decimal digits always fit a `u64`.
const FAST_DIGITS: usize = 19;
/// Largest mantissa an `f64` holds exactly.
const EXACT_MANTISSA: u64 = 1 << 53;

/// The value of the unsigned literal `text`, or `None` if it is not a number.
pub(crate) fn parse_number(text: &[u8]) -> Option<f64> {
    match fast_prefix(text) {
        Some((n, v)) if n == text.len() => Some(v),
        _ => std::str::from_utf8(text).ok()?.parse().ok(),
    }
}

/// The number literal at the start of `bytes` by Clinger's fast path: `digits[.digits]`
/// or `.digits`, then an optional `(E|e)[±]digits`, with at most [`FAST_DIGITS`] digits
/// whose value is at most 2^53, and a power of ten within ±22 of them. The mantissa and
/// the power are exact, so one multiplication or division rounds correctly. Returns the
/// length read and the value; `None` (for the standard parser) when the literal is longer,
/// or its exponent is cut short (`9E`, `9E+`).
pub(crate) fn fast_prefix(bytes: &[u8]) -> Option<(usize, f64)> {
    let (mut i, mut mantissa) = digits(bytes, 0, 0);
    let int_digits = i;
    let mut frac = 0usize;
    if bytes.get(i) == Some(&b'.') {
        (i, mantissa) = digits(bytes, i + 1, mantissa);
        frac = i - int_digits - 1;
    }
    let digits = int_digits + frac;
    if digits == 0 || digits > FAST_DIGITS || mantissa > EXACT_MANTISSA {
        return None;
    }
    let mut exp = 0i32;
    if matches!(bytes.get(i), Some(b'e' | b'E')) {
        i += 1;
        let negative = match bytes.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        while let Some(&c) = bytes.get(i).filter(|c| c.is_ascii_digit()) {
            if exp > 1000 {
                return None;
            }
            exp = exp * 10 + i32::from(c - b'0');
            i += 1;
        }
        if i == start {
            return None;
        }
        if negative {
            exp = -exp;
        }
    }
    let m = mantissa as f64;
    let k = exp - frac as i32;
    let p = *POW10.get(usize::try_from(k.unsigned_abs()).ok()?)?;
    Some((i, if k >= 0 { m * p } else { m / p }))
}

/// The decimal digits of `bytes` from `i` appended to `mantissa` (wrapping: the caller
/// bounds the count): where they end and the new mantissa.
#[inline]
fn digits(bytes: &[u8], mut i: usize, mut mantissa: u64) -> (usize, u64) {
    while let Some(d) = bytes
        .get(i)
        .map(|c| c.wrapping_sub(b'0'))
        .filter(|d| *d < 10)
    {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    (i, mantissa)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn literals_of_real_programs() {
        for t in [
            "0",
            "10",
            "9E9",
            "9E+09",
            "9e9",
            "9E+9",
            "-0",
            "0.5",
            ".5",
            "5.",
            "12.345",
            "245E-2",
            "1.5E-3",
            "146.217",
            "0.0000001",
            "123456789012345",
            "1234567890123456",
            "1E22",
            "1E23",
            "1E-22",
            "1E-23",
            "3.14159265358979323846",
            "00012.5000",
            "9007199254740992",
            "9007199254740993",
            "12345678901234567890",
            "0.1234567890123456789",
            "1.7976931348623157E308",
        ] {
            let want: Option<f64> = t.parse().ok();
            assert_eq!(parse_number(t.as_bytes()), want, "{t}");
        }
        for t in ["", ".", "E5", "5E", "5E+", "1.2.3", "1x", "--1", "9E9999"] {
            let want: Option<f64> = t.parse().ok().filter(|v: &f64| v.is_finite());
            assert_eq!(
                parse_number(t.as_bytes()).filter(|v| v.is_finite()),
                want,
                "{t}"
            );
        }
    }

    proptest! {
        #[test]
        fn equals_the_standard_parser(int in 0u64..1_000_000, frac in proptest::option::of(0u64..100_000_000), exp in proptest::option::of(-30i32..30)) {
            let mut t = int.to_string();
            if let Some(f) = frac {
                t.push('.');
                t.push_str(&f.to_string());
            }
            if let Some(e) = exp {
                t.push_str(&format!("E{e}"));
            }
            let want: f64 = t.parse().unwrap();
            prop_assert_eq!(parse_number(t.as_bytes()), Some(want), "{}", t);
        }

        #[test]
        fn random_printed_values_read_back(v in -400.0f64..400.0, d in 0usize..9) {
            let t = format!("{:.*}", d, v.abs());
            prop_assert_eq!(parse_number(t.as_bytes()), Some(t.parse::<f64>().unwrap()));
        }
    }
}
