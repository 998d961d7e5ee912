//! The 29 geometric error parameters, in the order of the paper's equation (10).
//!
//! Index 0 of each group is the measuring frame {m}; indices 1 to 6 are the links. Row `i`
//! of the paper's Table II gives `Δa_{i-1}, Δd_i, Δα_{i-1}, Δθ_i`; its row 0 is frame {m}.

use nalgebra::SVector;

/// Number of geometric error parameters.
pub const N_ERRORS: usize = 29;

/// The parameter vector: `[Δa (7, mm), Δd (7, mm), Δα (7, rad), Δθ (7, rad), Δβ (rad)]`.
pub type ErrorVector = SVector<f64, N_ERRORS>;

/// Geometric errors added to a nominal model.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ErrorParams {
    /// Δa_{-1} … Δa_5, mm.
    pub da_mm: [f64; 7],
    /// Δd_0 … Δd_6, mm.
    pub dd_mm: [f64; 7],
    /// Δα_{-1} … Δα_5, rad.
    pub dalpha_rad: [f64; 7],
    /// Δθ_0 … Δθ_6, rad.
    pub dtheta_rad: [f64; 7],
    /// Δβ of the Hayati term between links 2 and 3, rad.
    pub dbeta_rad: f64,
}

/// Offsets of each group in the 29-vector.
pub const DA: usize = 0;
/// Offset of the Δd group.
pub const DD: usize = 7;
/// Offset of the Δα group.
pub const DALPHA: usize = 14;
/// Offset of the Δθ group.
pub const DTHETA: usize = 21;
/// Index of Δβ.
pub const DBETA: usize = 28;

/// Names of the 29 parameters, as engineers write them (`a_{-1}` is frame {m}'s a_m).
pub const PARAM_NAMES: [&str; N_ERRORS] = [
    "a_{-1}",
    "a_0",
    "a_1",
    "a_2",
    "a_3",
    "a_4",
    "a_5", //
    "d_0",
    "d_1",
    "d_2",
    "d_3",
    "d_4",
    "d_5",
    "d_6", //
    "alpha_{-1}",
    "alpha_0",
    "alpha_1",
    "alpha_2",
    "alpha_3",
    "alpha_4",
    "alpha_5", //
    "theta_0",
    "theta_1",
    "theta_2",
    "theta_3",
    "theta_4",
    "theta_5",
    "theta_6", //
    "beta",
];

/// Whether parameter `i` of the 29-vector is an angle (rad) rather than a length (mm).
pub fn is_angle(i: usize) -> bool {
    i >= DALPHA
}

impl ErrorParams {
    /// All errors zero: the nominal model.
    pub fn zero() -> ErrorParams {
        ErrorParams::default()
    }

    /// The paper's Table II set (its first simulation).
    pub fn paper_table_ii() -> ErrorParams {
        ErrorParams {
            da_mm: [0.010, 0.010, 0.015, 0.022, 0.038, 0.052, 0.046],
            dd_mm: [0.010, 0.012, 0.023, 0.048, 0.062, 0.039, 0.040],
            dalpha_rad: [1e-4, 1e-4, 1e-4, 3e-4, 2e-4, 5e-4, 4e-4],
            dtheta_rad: [1e-4, 1e-4, 2e-4, 4e-4, 5e-4, 6e-4, 6e-4],
            dbeta_rad: 2e-4,
        }
    }

    /// The parameters as a 29-vector in equation-(10) order.
    pub fn to_vector(&self) -> ErrorVector {
        let mut v = ErrorVector::zeros();
        for k in 0..7 {
            v[DA + k] = self.da_mm[k];
            v[DD + k] = self.dd_mm[k];
            v[DALPHA + k] = self.dalpha_rad[k];
            v[DTHETA + k] = self.dtheta_rad[k];
        }
        v[DBETA] = self.dbeta_rad;
        v
    }

    /// Parameters from a 29-vector in equation-(10) order.
    pub fn from_vector(v: &ErrorVector) -> ErrorParams {
        let mut e = ErrorParams::zero();
        for k in 0..7 {
            e.da_mm[k] = v[DA + k];
            e.dd_mm[k] = v[DD + k];
            e.dalpha_rad[k] = v[DALPHA + k];
            e.dtheta_rad[k] = v[DTHETA + k];
        }
        e.dbeta_rad = v[DBETA];
        e
    }

    /// Whether every parameter is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.to_vector().iter().all(|x| *x == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_round_trip_keeps_every_group_in_place() {
        let e = ErrorParams::paper_table_ii();
        let v = e.to_vector();
        assert_eq!(v[DA + 6], 0.046);
        assert_eq!(v[DD + 4], 0.062);
        assert_eq!(v[DALPHA + 5], 5e-4);
        assert_eq!(v[DTHETA + 2], 2e-4);
        assert_eq!(v[DBETA], 2e-4);
        assert_eq!(ErrorParams::from_vector(&v), e);
        assert!(!e.is_zero());
        assert!(ErrorParams::zero().is_zero());
    }

    #[test]
    fn names_follow_the_groups() {
        assert_eq!(PARAM_NAMES[DA], "a_{-1}");
        assert_eq!(PARAM_NAMES[DD + 6], "d_6");
        assert_eq!(PARAM_NAMES[DTHETA + 1], "theta_1");
        assert!(is_angle(DBETA) && !is_angle(DD + 6));
    }
}
