//! The joint angles of one evaluation with their sines and cosines, and how to get those of
//! a nearby evaluation without calling `sin_cos` again.
//!
//! The compensation evaluates the chain many times at joints within a fraction of a degree
//! of the commanded ones (and the nominal and actual models differ only by the small Δθ).
//! Angle addition with a short series for the small difference gives the same values to
//! rounding at a fraction of the cost.

/// Largest difference (rad) taken by the series; beyond it, `sin_cos` is called.
const SERIES_LIMIT_RAD: f64 = 0.05;

/// Full joint angles θ_i = q_i + offset_i (rad) with their sines and cosines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTrig {
    /// θ_i, rad.
    pub theta_rad: [f64; 6],
    /// sin θ_i.
    pub sin: [f64; 6],
    /// cos θ_i.
    pub cos: [f64; 6],
}

impl JointTrig {
    /// The sines and cosines of `theta_rad`, directly.
    pub fn of(theta_rad: [f64; 6]) -> JointTrig {
        let mut t = JointTrig {
            theta_rad,
            sin: [0.0; 6],
            cos: [0.0; 6],
        };
        for i in 0..6 {
            (t.sin[i], t.cos[i]) = theta_rad[i].sin_cos();
        }
        t
    }

    /// The sines and cosines of `theta_rad`, from those of `self` where the angles are
    /// close (angle addition), directly elsewhere.
    pub fn near(&self, theta_rad: [f64; 6]) -> JointTrig {
        let mut t = JointTrig {
            theta_rad,
            sin: [0.0; 6],
            cos: [0.0; 6],
        };
        for i in 0..6 {
            let d = theta_rad[i] - self.theta_rad[i];
            if d.abs() <= SERIES_LIMIT_RAD {
                let (sd, cd_minus_1) = small_sin_cos(d);
                let (s, c) = (self.sin[i], self.cos[i]);
                t.sin[i] = s + (s * cd_minus_1 + c * sd);
                t.cos[i] = c + (c * cd_minus_1 - s * sd);
            } else {
                (t.sin[i], t.cos[i]) = theta_rad[i].sin_cos();
            }
        }
        t
    }
}

/// `(sin d, cos d − 1)` for |d| ≤ 0.05 rad by their Taylor series, to rounding (the first
/// omitted terms are below 1e-21).
#[inline]
fn small_sin_cos(d: f64) -> (f64, f64) {
    let d2 = d * d;
    let s =
        d * (1.0 - d2 * INV[3] * (1.0 - d2 * INV[5] * (1.0 - d2 * INV[7] * (1.0 - d2 * INV[9]))));
    let cm1 = -d2
        * INV[2]
        * (1.0 - d2 * INV[4] * (1.0 - d2 * INV[6] * (1.0 - d2 * INV[8] * (1.0 - d2 * INV[10]))));
    (s, cm1)
}

/// `INV[k] = 1 / (k (k − 1))`: the ratio of successive Taylor coefficients of sin and cos.
const INV: [f64; 11] = [
    0.0,
    0.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 12.0,
    1.0 / 20.0,
    1.0 / 30.0,
    1.0 / 42.0,
    1.0 / 56.0,
    1.0 / 72.0,
    1.0 / 90.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_equals_direct_to_rounding() {
        let base = [0.3, -1.2, 2.9, -3.1, 0.0, 1.5];
        let from = JointTrig::of(base);
        for k in 0..200 {
            let f = k as f64 / 200.0;
            let delta = [-0.05, -0.01, 1e-9, 0.004, 0.049, 0.05].map(|d| d * (2.0 * f - 1.0));
            let theta: [f64; 6] = std::array::from_fn(|i| base[i] + delta[i]);
            let near = from.near(theta);
            let direct = JointTrig::of(theta);
            for i in 0..6 {
                assert!((near.sin[i] - direct.sin[i]).abs() < 4e-16, "{k} {i}");
                assert!((near.cos[i] - direct.cos[i]).abs() < 4e-16, "{k} {i}");
            }
        }
        // Beyond the series' range the values are computed directly.
        let far = from.near([1.0; 6]);
        assert_eq!(far, JointTrig::of([1.0; 6]));
    }
}
