//! Joint-target compensation with its safety checks: find `q'` such that the actual model
//! at `q'` reaches what the nominal model promised at `q`.
//!
//! Three modes:
//! - [`Mode::Pose`] (default): the actual flange pose equals the nominal one, by Newton
//!   steps on the 6×6 flange Jacobian. In a wrist singularity (q5 ≈ 0) it falls back to a
//!   prioritised step: the measured point's position is matched exactly, the orientation as
//!   well as the singular Jacobian allows, and the residual is reported.
//! - [`Mode::Position`]: the measured point only, by minimum-norm steps iterated to
//!   convergence.
//! - [`Mode::Paper`]: exactly one step of the paper's equations 12–14, for comparison.
//!
//! Every result is checked: converged, within the allowed correction per joint, inside the
//! joint limits. Anything else is a typed [`Refusal`].

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};
use std::fmt;

use crate::config::ParamFile;
use crate::kinematics::{
    deg_to_rad, flange_jacobian_of, point_jacobian_of, rad_to_deg, Frame, JointsRad, Kinematics,
    RobotModel,
};

/// Default largest allowed correction per joint, degrees.
pub const DEFAULT_MAX_CORRECTION_DEG: f64 = 0.5;
/// Default convergence tolerance on the measured point's position, mm.
pub const DEFAULT_TOLERANCE_MM: f64 = 1e-6;
/// Default iteration limit.
pub const DEFAULT_MAX_ITERATIONS: u32 = 50;
/// Lever arm that converts an orientation error (rad) into a comparable length (mm) for the
/// pose-mode convergence test: 1 µrad at 1 m is 1 µm.
const ORIENTATION_LEVER_MM: f64 = 1000.0;
/// The singular fallback drops the orientation directions whose singular value (rad/rad)
/// lies below a threshold: moving along them would swing q4 and q6 against each other. It
/// tries these thresholds in turn and keeps the first result within the allowed correction;
/// the last, infinite one matches the position alone.
/// A Newton step smaller than this (rad) leaves an error of the order of its square
/// (1e-14 rad, 1e-11 mm at 1 m): far below the tolerance, which `check` verifies anyway.
const NEWTON_STEP_DONE_RAD: f64 = 1e-7;
/// Share of the weakest joint-space direction's squared norm on joints 4–6 above which a
/// near-singularity counts as a wrist singularity.
const WRIST_SHARE: f64 = 0.9;
const WRIST_SINGULAR_THRESHOLDS: [f64; 8] = [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, f64::INFINITY];

/// How a target is compensated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Match the flange pose (position and orientation).
    #[default]
    Pose,
    /// Match the measured point's position, iterated to convergence.
    Position,
    /// One step of the paper's equations 12–14.
    Paper,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mode::Pose => "pose",
            Mode::Position => "position",
            Mode::Paper => "paper",
        })
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "pose" => Ok(Mode::Pose),
            "position" => Ok(Mode::Position),
            "paper" => Ok(Mode::Paper),
            other => Err(format!(
                "unknown mode `{other}`: expected pose, position or paper"
            )),
        }
    }
}

/// Tuning and safety limits of a [`Compensator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The compensation mode.
    pub mode: Mode,
    /// Largest allowed |q' − q| per joint, degrees.
    pub max_correction_deg: f64,
    /// Convergence tolerance on the measured point, mm.
    pub tolerance_mm: f64,
    /// Iteration limit for the iterative modes.
    pub max_iterations: u32,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            mode: Mode::Pose,
            max_correction_deg: DEFAULT_MAX_CORRECTION_DEG,
            tolerance_mm: DEFAULT_TOLERANCE_MM,
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

/// A compensated target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compensation {
    /// The target to send, degrees.
    pub q_deg: [f64; 6],
    /// Predicted distance of the measured point from its nominal position, mm.
    pub residual_mm: f64,
    /// Predicted angle between the actual and nominal flange orientation, rad.
    pub orientation_residual_rad: f64,
    /// Largest |q' − q| over the joints, degrees.
    pub max_correction_deg: f64,
    /// Iterations used.
    pub iterations: u32,
    /// Whether the wrist-singular fallback was used (orientation matched only in part).
    pub singular: bool,
}

/// Why a target was not compensated. Every variant carries the numbers a user needs.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// A joint value is NaN or infinite.
    #[error("joint {joint} is not a finite number")]
    NotFinite {
        /// 1-based joint number.
        joint: usize,
    },
    /// The commanded target itself is outside the joint limits.
    #[error(
        "commanded joint {joint} = {value_deg}° is outside its limits [{min_deg}°, {max_deg}°]"
    )]
    InputOutsideLimits {
        /// 1-based joint number.
        joint: usize,
        /// The commanded value, degrees.
        value_deg: f64,
        /// Lower limit, degrees.
        min_deg: f64,
        /// Upper limit, degrees.
        max_deg: f64,
    },
    /// The iteration did not reach the tolerance.
    #[error("position did not converge: residual {residual_mm:.3e} mm after {iterations} iterations (tolerance {tolerance_mm:e} mm)")]
    NotConverged {
        /// Remaining distance, mm.
        residual_mm: f64,
        /// Iterations used.
        iterations: u32,
        /// The tolerance, mm.
        tolerance_mm: f64,
    },
    /// The correction of one joint exceeds the allowed maximum (typically a shoulder or
    /// elbow singularity).
    #[error(
        "correction of joint {joint} is {correction_deg:.4}°, more than the allowed {max_deg}°"
    )]
    CorrectionTooLarge {
        /// 1-based joint number.
        joint: usize,
        /// The needed correction, degrees.
        correction_deg: f64,
        /// The allowed maximum, degrees.
        max_deg: f64,
    },
    /// The compensated target leaves the joint limits.
    #[error(
        "compensated joint {joint} = {value_deg:.6}° leaves its limits [{min_deg}°, {max_deg}°]"
    )]
    LeavesLimits {
        /// 1-based joint number.
        joint: usize,
        /// The compensated value, degrees.
        value_deg: f64,
        /// Lower limit, degrees.
        min_deg: f64,
        /// Upper limit, degrees.
        max_deg: f64,
    },
}

impl Refusal {
    /// A short machine-readable code: `not_finite`, `outside_limits`, `not_converged`,
    /// `correction_too_large`, `leaves_limits`.
    pub fn code(&self) -> &'static str {
        match self {
            Refusal::NotFinite { .. } => "not_finite",
            Refusal::InputOutsideLimits { .. } => "outside_limits",
            Refusal::NotConverged { .. } => "not_converged",
            Refusal::CorrectionTooLarge { .. } => "correction_too_large",
            Refusal::LeavesLimits { .. } => "leaves_limits",
        }
    }
}

/// Compensates joint targets for one robot and one parameter set.
#[derive(Clone, Debug)]
pub struct Compensator {
    /// Nominal model: what the OLP system and the controller believe.
    nominal: Kinematics,
    /// Actual model: the nominal one with the identified errors.
    actual: Kinematics,
    /// Joint limits, degrees.
    limits_deg: [(f64, f64); 6],
    /// Mode and limits.
    settings: Settings,
}

/// The result of one inner solve, before the safety checks.
struct Solved {
    q: JointsRad,
    iterations: u32,
    singular: bool,
}

impl Compensator {
    /// A compensator for `robot` with the errors and tool of `params`.
    pub fn new(robot: &RobotModel, params: &ParamFile, settings: Settings) -> Compensator {
        Compensator {
            nominal: Kinematics::nominal(robot, params.tool_mm),
            actual: Kinematics::new(robot, &params.errors, params.tool_mm),
            limits_deg: robot.limits_deg,
            settings,
        }
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The nominal model.
    pub fn nominal(&self) -> &Kinematics {
        &self.nominal
    }

    /// The actual (erroneous) model.
    pub fn actual(&self) -> &Kinematics {
        &self.actual
    }

    /// Compensates one commanded target `q_deg` (degrees), or says why it must not be sent.
    pub fn compensate(&self, q_deg: &[f64; 6]) -> Result<Compensation, Refusal> {
        for (i, v) in q_deg.iter().enumerate() {
            if !v.is_finite() {
                return Err(Refusal::NotFinite { joint: i + 1 });
            }
            let (lo, hi) = self.limits_deg[i];
            if *v < lo || *v > hi {
                return Err(Refusal::InputOutsideLimits {
                    joint: i + 1,
                    value_deg: *v,
                    min_deg: lo,
                    max_deg: hi,
                });
            }
        }
        let q = deg_to_rad(q_deg);
        let target = self.nominal.flange_frame(&q);
        let target_point = target.transform_point(&self.nominal.tool_mm());
        let solved = match self.settings.mode {
            Mode::Paper => self.paper_step(&q, &target_point),
            Mode::Position => self.position_solve(&q, &target_point),
            Mode::Pose => match self.pose_solve(&q, &target) {
                Some(s) if self.within_correction(&q, &s.q) => s,
                // Only a wrist singularity may trade orientation for position. At a shoulder
                // or elbow singularity the Newton result (too large) or its failure is kept,
                // and the checks refuse it.
                _ if self.wrist_singular(&q) => self.singular_fallback(&q, &target, &target_point),
                newton => newton.unwrap_or(Solved {
                    q,
                    iterations: self.settings.max_iterations,
                    singular: false,
                }),
            },
        };
        self.check(q_deg, &q, solved, &target, &target_point)
    }

    /// Whether the weakest direction of the flange Jacobian at `q` moves mainly the wrist
    /// joints 4–6 (a wrist singularity) rather than the arm (shoulder or elbow).
    fn wrist_singular(&self, q: &JointsRad) -> bool {
        let mut j = self.actual.flange_jacobian(q);
        // Make the rows comparable: translations (mm/rad) over a lever arm, rotations as is.
        for r in 0..3 {
            for c in 0..6 {
                j[(r, c)] /= ORIENTATION_LEVER_MM;
            }
        }
        let svd = j.svd(false, true);
        let Some(v_t) = svd.v_t else { return false };
        let Some((k, _)) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
        else {
            return false;
        };
        let v = v_t.row(k);
        let wrist: f64 = (3..6).map(|c| v[c] * v[c]).sum();
        wrist > WRIST_SHARE
    }

    fn within_correction(&self, q: &JointsRad, x: &JointsRad) -> bool {
        let max = self.settings.max_correction_deg.to_radians();
        (0..6).all(|i| (x[i] - q[i]).abs() <= max)
    }

    /// Newton on the 6×6 flange Jacobian; `None` if it is singular or does not converge.
    /// It stops once a step is so small that the error after it is below rounding (Newton
    /// converges quadratically); [`Compensator::check`] then verifies the residual.
    fn pose_solve(&self, q: &JointsRad, target: &Frame) -> Option<Solved> {
        let mut x = *q;
        for it in 1..=self.settings.max_iterations {
            let (f, j) = self.actual.flange_and_jacobian(&x);
            let e_p = target.pos - f.pos;
            let e_o = rotation_error(&target.rot, &f.rot);
            let e = Vector6::new(e_p.x, e_p.y, e_p.z, e_o.x, e_o.y, e_o.z);
            let dx = j.lu().solve(&e)?;
            if !dx.iter().all(|v| v.is_finite()) || dx.amax() > 0.5 {
                return None;
            }
            for i in 0..6 {
                x[i] += dx[i];
            }
            if dx.amax() < NEWTON_STEP_DONE_RAD {
                return Some(Solved {
                    q: x,
                    iterations: it,
                    singular: false,
                });
            }
        }
        None
    }

    /// The fallback when the exact pose is singular or needs more than the allowed
    /// correction: the first threshold whose result fits, else the position-only result
    /// (which the checks will then refuse).
    fn singular_fallback(
        &self,
        q: &JointsRad,
        target: &Frame,
        target_point: &Vector3<f64>,
    ) -> Solved {
        let mut last = None;
        for threshold in WRIST_SINGULAR_THRESHOLDS {
            let s = self.singular_solve(q, target, target_point, threshold);
            if self.within_correction(q, &s.q) {
                return s;
            }
            last = Some(s);
        }
        last.unwrap_or(Solved {
            q: *q,
            iterations: 0,
            singular: true,
        })
    }

    /// Prioritised step: the measured point exactly, the orientation in the remaining
    /// freedom, without the directions whose singular value is below `threshold` (rad/rad).
    fn singular_solve(
        &self,
        q: &JointsRad,
        target: &Frame,
        target_point: &Vector3<f64>,
        threshold: f64,
    ) -> Solved {
        let tol = self.settings.tolerance_mm;
        let mut x = *q;
        let mut iterations = self.settings.max_iterations;
        for it in 0..self.settings.max_iterations {
            let fr = self.actual.frames(&x);
            let e_p = target_point - fr.point_mm;
            let e_o = rotation_error(&target.rot, &fr.after[6].rot);
            let jp = point_jacobian_of(&fr);
            let jf = flange_jacobian_of(&fr);
            let jo: SMatrix<f64, 3, 6> = jf.fixed_view::<3, 6>(3, 0).into_owned();
            let Some(jp_pinv) = min_norm_pinv(&jp) else {
                iterations = it;
                break;
            };
            let dp = jp_pinv * e_p;
            let n = Matrix6::identity() - jp_pinv * jp;
            let m = jo * n;
            let b: Matrix3<f64> = m * m.transpose();
            let eig = b.symmetric_eigen();
            let mut b_pinv = Matrix3::zeros();
            for k in 0..3 {
                let lambda = eig.eigenvalues[k];
                if lambda > threshold * threshold {
                    let v = eig.eigenvectors.column(k);
                    b_pinv += v * v.transpose() / lambda;
                }
            }
            let d_o = m.transpose() * (b_pinv * (e_o - jo * dp));
            let dx = dp + d_o;
            for i in 0..6 {
                x[i] += dx[i];
            }
            if e_p.norm() < tol * 1e-3 && dx.amax() < 1e-13 {
                iterations = it + 1;
                break;
            }
        }
        Solved {
            q: x,
            iterations,
            singular: true,
        }
    }

    /// Minimum-norm steps on the 3×6 point Jacobian, iterated.
    fn position_solve(&self, q: &JointsRad, target_point: &Vector3<f64>) -> Solved {
        let tol = self.settings.tolerance_mm;
        let mut x = *q;
        let mut iterations = self.settings.max_iterations;
        for it in 0..self.settings.max_iterations {
            let fr = self.actual.frames(&x);
            let e_p = target_point - fr.point_mm;
            if e_p.norm() < tol * 1e-3 {
                iterations = it;
                break;
            }
            let Some(pinv) = min_norm_pinv(&point_jacobian_of(&fr)) else {
                iterations = it;
                break;
            };
            let dx = pinv * e_p;
            for i in 0..6 {
                x[i] += dx[i];
            }
        }
        Solved {
            q: x,
            iterations,
            singular: false,
        }
    }

    /// The paper's single step: `Δθ = J_θ⁺ (P_actual − P_nominal)`, `θ' = θ − Δθ`, with
    /// `J_θ` of the actual model at the commanded joints.
    fn paper_step(&self, q: &JointsRad, target_point: &Vector3<f64>) -> Solved {
        let fr = self.actual.frames(q);
        let dp = fr.point_mm - target_point;
        let mut x = *q;
        if let Some(pinv) = min_norm_pinv(&point_jacobian_of(&fr)) {
            let dth = pinv * dp;
            for i in 0..6 {
                x[i] -= dth[i];
            }
        }
        Solved {
            q: x,
            iterations: 1,
            singular: false,
        }
    }

    fn check(
        &self,
        q_deg: &[f64; 6],
        q: &JointsRad,
        solved: Solved,
        target: &Frame,
        target_point: &Vector3<f64>,
    ) -> Result<Compensation, Refusal> {
        let flange = self.actual.flange_frame(&solved.q);
        let residual_mm = (flange.transform_point(&self.actual.tool_mm()) - target_point).norm();
        let orientation_residual_rad = rotation_error(&target.rot, &flange.rot).norm();
        let out_deg = rad_to_deg(&solved.q);
        if !residual_mm.is_finite()
            || (self.settings.mode != Mode::Paper && residual_mm > self.settings.tolerance_mm)
        {
            return Err(Refusal::NotConverged {
                residual_mm,
                iterations: solved.iterations,
                tolerance_mm: self.settings.tolerance_mm,
            });
        }
        let mut max_correction_deg: f64 = 0.0;
        for i in 0..6 {
            let c = (solved.q[i] - q[i]).abs().to_degrees();
            if c.is_nan() || c > self.settings.max_correction_deg {
                return Err(Refusal::CorrectionTooLarge {
                    joint: i + 1,
                    correction_deg: out_deg[i] - q_deg[i],
                    max_deg: self.settings.max_correction_deg,
                });
            }
            max_correction_deg = max_correction_deg.max(c);
        }
        for i in 0..6 {
            let (lo, hi) = self.limits_deg[i];
            if !(out_deg[i] >= lo && out_deg[i] <= hi) {
                return Err(Refusal::LeavesLimits {
                    joint: i + 1,
                    value_deg: out_deg[i],
                    min_deg: lo,
                    max_deg: hi,
                });
            }
        }
        Ok(Compensation {
            q_deg: out_deg,
            residual_mm,
            orientation_residual_rad,
            max_correction_deg,
            iterations: solved.iterations,
            singular: solved.singular,
        })
    }
}

/// The rotation vector (axis × angle, rad, in the base frame) that turns `current` into
/// `target`: `log(target · currentᵀ)`.
pub fn rotation_error(target: &Matrix3<f64>, current: &Matrix3<f64>) -> Vector3<f64> {
    let r = target * current.transpose();
    // sin(angle)·axis from the skew part, cos(angle) from the trace: well-conditioned at
    // small angles, where acos of the trace alone loses everything.
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = (r.trace() - 1.0) * 0.5;
    if s < 1e-300 {
        if c > 0.0 {
            return Vector3::zeros();
        }
        // A half turn: the axis is the column of R + I with the largest norm.
        let rp = r + Matrix3::identity();
        let k = (0..3)
            .max_by(|a, b| rp.column(*a).norm().total_cmp(&rp.column(*b).norm()))
            .unwrap_or(0);
        return rp.column(k).normalize() * std::f64::consts::PI;
    }
    v * (s.atan2(c) / s)
}

/// `Jᵀ (J Jᵀ)⁻¹` of a full-row-rank 3×6 matrix; `None` when `J Jᵀ` is singular.
fn min_norm_pinv(j: &SMatrix<f64, 3, 6>) -> Option<SMatrix<f64, 6, 3>> {
    let jjt: Matrix3<f64> = j * j.transpose();
    let inv = jjt.cholesky()?.inverse();
    Some(j.transpose() * inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ErrorParams;

    fn comp(mode: Mode) -> Compensator {
        let params = ParamFile::from_parts(ErrorParams::paper_table_ii(), [0.0, 0.0, 17.8109]);
        Compensator::new(
            &RobotModel::irb120(),
            &params,
            Settings {
                mode,
                ..Settings::default()
            },
        )
    }

    #[test]
    fn pose_mode_matches_position_and_orientation() {
        let c = comp(Mode::Pose);
        let r = c.compensate(&[42.0, 11.0, 45.0, 0.0, 26.0, 12.0]).unwrap();
        assert!(r.residual_mm < 1e-6, "{r:?}");
        assert!(r.orientation_residual_rad < 1e-9, "{r:?}");
        assert!(!r.singular);
    }

    #[test]
    fn wrist_singular_home_pose_is_compensated_not_refused() {
        let c = comp(Mode::Pose);
        for q in [[0.0; 6], [10.0, 20.0, -10.0, 30.0, 0.0, 15.0]] {
            let r = c.compensate(&q).unwrap();
            assert!(r.residual_mm < 1e-6, "{q:?}: {r:?}");
            assert!(r.max_correction_deg < 0.2, "{q:?}: {r:?}");
            assert!(r.singular, "{q:?}: {r:?}");
            assert!(r.orientation_residual_rad.is_finite());
        }
    }

    #[test]
    fn non_finite_input_is_refused() {
        let c = comp(Mode::Pose);
        let e = c
            .compensate(&[0.0, f64::NAN, 0.0, 0.0, 30.0, 0.0])
            .unwrap_err();
        assert_eq!(e, Refusal::NotFinite { joint: 2 });
    }
}
