//! Helpers shared by the integration tests.
#![allow(dead_code)]
// Table values that happen to be close to π/8 and friends are data, not constants.
#![allow(clippy::approx_constant)]

use std::path::PathBuf;

/// The read-only `shared/` folder: `ABSCOMP_SHARED`, else `../shared` beside the checkout.
/// `None` when it is not there: the test is skipped with a `SKIPPED` line written straight
/// to the process's stderr, past the test harness's capture, so a normal `cargo test` run
/// shows it. With `ABSCOMP_REQUIRE_SHARED` set (`.ci/run` sets it) a missing folder fails
/// the test instead.
pub fn shared_dir(test: &str) -> Option<PathBuf> {
    let dir = match std::env::var_os("ABSCOMP_SHARED") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("shared"),
    };
    if dir.join("spec").is_dir() {
        Some(dir)
    } else {
        assert!(
            std::env::var_os("ABSCOMP_REQUIRE_SHARED").is_none(),
            "{test}: shared/ not found at {} and ABSCOMP_REQUIRE_SHARED is set",
            dir.display()
        );
        // Not eprintln!: the harness captures that and shows it only for failures.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED {test}: shared/ not found at {} (set ABSCOMP_SHARED)",
            dir.display()
        );
        None
    }
}

/// The 15 joint configurations of the paper's Table VII (degrees), in its order: the same
/// table the demo's built-in program starts with.
#[allow(unused_imports)]
pub use abscomp::demo::program::PAPER_CONFIGS_DEG;

/// Paper Table III, right-hand columns: exact ΔP (mm) of the 15 configurations.
pub const TABLE_III_EXACT_MM: [[f64; 3]; 15] = [
    [-0.2315, 0.2549, -0.1103],
    [-0.1313, 0.3066, -0.0880],
    [-0.2876, -0.1632, -0.0201],
    [-0.1484, 0.3302, -0.1519],
    [0.0225, 0.2991, -0.1354],
    [0.2942, 0.1153, -0.1634],
    [0.3144, 0.2054, -0.1936],
    [0.1527, 0.3449, -0.2429],
    [0.0277, 0.3217, -0.1183],
    [-0.0355, 0.3208, -0.2677],
    [0.2882, -0.3495, -0.2166],
    [0.1110, 0.2954, -0.1089],
    [0.1038, 0.2822, -0.1665],
    [0.0099, 0.2899, -0.0698],
    [0.2927, -0.2604, -0.0346],
];

/// Paper Table III, left-hand columns: the linearised model `J_δ·Δδ` (mm).
pub const TABLE_III_LINEAR_MM: [[f64; 3]; 15] = [
    [-0.2313, 0.2549, -0.1106],
    [-0.1311, 0.3066, -0.0882],
    [-0.2876, -0.1631, -0.0202],
    [-0.1482, 0.3302, -0.1521],
    [0.0228, 0.2990, -0.1355],
    [0.2943, 0.1151, -0.1635],
    [0.3145, 0.2052, -0.1937],
    [0.1528, 0.3447, -0.2431],
    [0.0279, 0.3216, -0.1184],
    [-0.0353, 0.3207, -0.2680],
    [0.2879, -0.3497, -0.2166],
    [0.1113, 0.2953, -0.1090],
    [0.1041, 0.2821, -0.1666],
    [0.0101, 0.2899, -0.0699],
    [0.2926, -0.2606, -0.0346],
];

/// Paper Table VII, first set: |ΔP| before and after compensation (mm).
pub const TABLE_VII_FIRST_MM: [(f64, f64); 15] = [
    (0.3616, 0.0002),
    (0.3450, 0.0002),
    (0.3313, 0.0002),
    (0.3926, 0.0002),
    (0.3291, 0.0002),
    (0.3557, 0.0003),
    (0.4225, 0.0003),
    (0.4486, 0.0002),
    (0.3439, 0.0001),
    (0.4194, 0.0002),
    (0.5021, 0.0005),
    (0.3339, 0.0002),
    (0.3437, 0.0003),
    (0.2984, 0.0001),
    (0.3933, 0.0003),
];
