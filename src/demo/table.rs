//! Before/after error statistics in the form of the paper's Table VIII.

use crate::identify::ErrorStats;

/// The improvement from `before` to `after`, percent of `before`.
pub fn improvement_pct(before: f64, after: f64) -> f64 {
    if before > 0.0 {
        100.0 * (before - after) / before
    } else {
        0.0
    }
}

/// The paper's Table VIII (measured on a real IRB 120): (mean before, mean after, mean
/// rate %, max before, max after, max rate %) for its two validation sets. The paper prints
/// a "max" below the "mean"; the figures are quoted as printed.
pub const PAPER_TABLE_VIII: [(&str, [f64; 6]); 2] = [
    (
        "paper, first set",
        [0.9509, 0.1912, 79.89, 0.8080, 0.1300, 83.91],
    ),
    (
        "paper, second set",
        [0.8996, 0.2345, 73.94, 0.7669, 0.1655, 78.42],
    ),
];

/// A text table in the form of Table VIII: one column pair per row of `rows`
/// (label, before, after), then the paper's own figures.
pub fn table_viii(rows: &[(&str, ErrorStats, ErrorStats)]) -> String {
    let mut s = String::new();
    s += &format!(
        "{:<22} {:>10} {:>10} {:>9}   {:>10} {:>10} {:>9}   {:>10} {:>10}\n",
        "",
        "mean bef.",
        "mean aft.",
        "rate %",
        "max bef.",
        "max aft.",
        "rate %",
        "rms bef.",
        "rms aft."
    );
    for (label, b, a) in rows {
        s += &format!(
            "{:<22} {:>10.4} {:>10.4} {:>9.2}   {:>10.4} {:>10.4} {:>9.2}   {:>10.4} {:>10.4}\n",
            label,
            b.mean_mm,
            a.mean_mm,
            improvement_pct(b.mean_mm, a.mean_mm),
            b.max_mm,
            a.max_mm,
            improvement_pct(b.max_mm, a.max_mm),
            b.rms_mm,
            a.rms_mm
        );
    }
    for (label, v) in PAPER_TABLE_VIII {
        s += &format!(
            "{:<22} {:>10.4} {:>10.4} {:>9.2}   {:>10.4} {:>10.4} {:>9.2}   {:>10} {:>10}\n",
            label, v[0], v[1], v[2], v[3], v[4], v[5], "-", "-"
        );
    }
    s += "(errors in mm; the paper's figures are laser-tracker measurements on a real IRB 120)\n";
    s += "(the paper's own table prints a max below the mean, e.g. mean 0.9509, max 0.8080: \
          quoted as printed)\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improvement_is_relative_to_before() {
        assert!((improvement_pct(0.9509, 0.1912) - 79.89).abs() < 0.01);
        assert_eq!(improvement_pct(0.0, 0.0), 0.0);
    }

    #[test]
    fn the_table_shows_ours_and_the_papers_figures() {
        let b = ErrorStats::of(&[0.4, 0.3]);
        let a = ErrorStats::of(&[0.002, 0.001]);
        let t = table_viii(&[("abscomp demo", b, a)]);
        assert!(t.contains("abscomp demo") && t.contains("79.89") && t.contains("73.94"));
        assert!(
            t.contains("0.3500") && t.contains("0.0015") && t.contains("99.57"),
            "{t}"
        );
    }
}
