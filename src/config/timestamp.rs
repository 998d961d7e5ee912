//! RFC 3339 UTC timestamps as abscomp's files write them: the parameter file's
//! `created_utc` (whole seconds) and the audit log's `time` (milliseconds). One helper for
//! both, so that neither the daemon nor identification carries a calendar of its own; the
//! calendar is `humantime`'s.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The last second `humantime` formats (9999-12-31T23:59:59Z), seconds since 1970.
const LATEST_S: u64 = 253_402_300_799;

/// `t` within what RFC 3339 can write: a time before 1970 is 1970-01-01T00:00:00Z (a clock
/// set wrong), one after 9999 the last second of 9999.
fn clamped(t: SystemTime) -> SystemTime {
    match t.duration_since(UNIX_EPOCH) {
        Err(_) => UNIX_EPOCH,
        Ok(d) if d.as_secs() > LATEST_S => UNIX_EPOCH + Duration::from_secs(LATEST_S),
        Ok(_) => t,
    }
}

/// `t` as RFC 3339 UTC with whole seconds, e.g. `2024-05-01T12:00:00Z`.
pub fn rfc3339_utc_seconds(t: SystemTime) -> String {
    humantime::format_rfc3339_seconds(clamped(t)).to_string()
}

/// `t` as RFC 3339 UTC with milliseconds, e.g. `2026-12-13T09:42:06.123Z`.
pub fn rfc3339_utc_millis(t: SystemTime) -> String {
    humantime::format_rfc3339_millis(clamped(t)).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(s: u64, ms: u64) -> SystemTime {
        UNIX_EPOCH + Duration::from_millis(s * 1000 + ms)
    }

    #[test]
    fn known_dates_in_both_precisions() {
        assert_eq!(rfc3339_utc_seconds(at(0, 0)), "1970-01-01T00:00:00Z");
        assert_eq!(
            rfc3339_utc_seconds(at(951_782_400, 0)),
            "2000-02-29T00:00:00Z"
        );
        assert_eq!(
            rfc3339_utc_seconds(at(1_709_251_199, 999)),
            "2024-02-29T23:59:59Z"
        );
        assert_eq!(
            rfc3339_utc_seconds(at(4_102_444_800, 0)),
            "2100-01-01T00:00:00Z"
        );
        assert_eq!(rfc3339_utc_millis(at(0, 0)), "1970-01-01T00:00:00.000Z");
        assert_eq!(
            rfc3339_utc_millis(at(951_782_400, 5)),
            "2000-02-29T00:00:00.005Z"
        );
        assert_eq!(
            rfc3339_utc_millis(at(1_781_343_726, 999)),
            "2026-06-13T09:42:06.999Z"
        );
        assert_eq!(
            rfc3339_utc_millis(at(4_107_542_399, 0)),
            "2100-02-28T23:59:59.000Z"
        );
    }

    #[test]
    fn times_outside_rfc3339_are_clamped_not_a_panic() {
        let before = UNIX_EPOCH - Duration::from_secs(5);
        assert_eq!(rfc3339_utc_seconds(before), "1970-01-01T00:00:00Z");
        let far = UNIX_EPOCH + Duration::from_secs(LATEST_S + 86_400 * 400);
        assert_eq!(rfc3339_utc_millis(far), "9999-12-31T23:59:59.000Z");
    }
}
