//! The measurement model: the vector of unknowns, the predicted measurement, the residual
//! and its Jacobian, and the column scales that make millimetres and radians comparable.
//!
//! Unknowns, in order: the 29 errors of spec/kinematics.md, the tool offset `tool_x..z`
//! (mm, in the flange frame {6}), and for distances the anchor `anchor_x..z` (mm, in {m})
//! and the length offset (mm). A point residual is `P(q) − P_measured` (3 rows, mm); a
//! distance residual is `|P(q) − anchor| + length_offset − L` (1 row, mm), whose Jacobian
//! row is `uᵀ J_P` with `u` the unit vector from the anchor, `−uᵀ` for the anchor and 1 for
//! the offset.

use nalgebra::{DMatrix, DVector, Vector3};

use super::measurements::{Kind, MeasurementSet, Observed};
use crate::kinematics::{
    deg_to_rad, errors, param_jacobian_of, ErrorParams, ErrorVector, JointsRad, Kinematics,
    RobotModel, N_ERRORS, PARAM_NAMES,
};

/// Index of `tool_x` in the unknowns.
pub const TOOL: usize = N_ERRORS;
/// Index of `anchor_x` (distances only).
pub const ANCHOR: usize = N_ERRORS + 3;
/// Index of the length offset (distances only).
pub const LENGTH_OFFSET: usize = N_ERRORS + 6;

/// Characteristic lever arm that turns an angle into a length, mm/rad: a 1 mrad error moves
/// a point half a metre away by 0.5 mm, about the IRB 120's reach.
pub const CHAR_LENGTH_MM: f64 = 500.0;

/// Names of the unknowns that follow the 29 errors.
const EXTRA_NAMES: [&str; 7] = [
    "tool_x",
    "tool_y",
    "tool_z",
    "anchor_x",
    "anchor_y",
    "anchor_z",
    "length_offset",
];

/// Number of unknowns for a kind: 32 for points, 36 for distances.
pub fn n_unknowns(kind: Kind) -> usize {
    match kind {
        Kind::Points => N_ERRORS + 3,
        Kind::Distances => N_ERRORS + 7,
    }
}

/// The unknowns' names (`a_{-1}` … `beta`, `tool_x` …), as reports print them.
pub fn unknown_names(kind: Kind) -> Vec<&'static str> {
    PARAM_NAMES
        .iter()
        .copied()
        .chain(EXTRA_NAMES.iter().copied())
        .take(n_unknowns(kind))
        .collect()
}

/// Whether unknown `i` is an angle (rad) rather than a length (mm).
pub fn is_angle(i: usize) -> bool {
    i < N_ERRORS && errors::is_angle(i)
}

/// Natural column scales: mm per scaled unit, 1 for lengths, [`CHAR_LENGTH_MM`]⁻¹ rad per
/// scaled unit for angles. A scaled Jacobian `J·diag(s)` is in mm per scaled unit throughout.
pub fn natural_scales(kind: Kind) -> DVector<f64> {
    DVector::from_fn(n_unknowns(kind), |i, _| {
        if is_angle(i) {
            1.0 / CHAR_LENGTH_MM
        } else {
            1.0
        }
    })
}

/// The 29 errors held in an unknowns vector.
pub fn errors_of(x: &DVector<f64>) -> ErrorParams {
    ErrorParams::from_vector(&ErrorVector::from_fn(|i, _| x[i]))
}

/// The tool offset held in an unknowns vector, mm.
pub fn tool_of(x: &DVector<f64>) -> [f64; 3] {
    [x[TOOL], x[TOOL + 1], x[TOOL + 2]]
}

/// The anchor (mm) and length offset (mm) of a distance unknowns vector.
pub fn anchor_of(x: &DVector<f64>) -> Option<(Vector3<f64>, f64)> {
    (x.len() > LENGTH_OFFSET).then(|| {
        (
            Vector3::new(x[ANCHOR], x[ANCHOR + 1], x[ANCHOR + 2]),
            x[LENGTH_OFFSET],
        )
    })
}

/// An unknowns vector from its parts; `anchor` only for distances.
pub fn unknowns(
    errors: &ErrorParams,
    tool_mm: [f64; 3],
    anchor: Option<([f64; 3], f64)>,
) -> DVector<f64> {
    let n = if anchor.is_some() {
        N_ERRORS + 7
    } else {
        N_ERRORS + 3
    };
    let mut x = DVector::zeros(n);
    x.rows_mut(0, N_ERRORS).copy_from(&errors.to_vector());
    for k in 0..3 {
        x[TOOL + k] = tool_mm[k];
    }
    if let Some((a, l0)) = anchor {
        for k in 0..3 {
            x[ANCHOR + k] = a[k];
        }
        x[LENGTH_OFFSET] = l0;
    }
    x
}

/// A measurement set prepared for evaluation: joints in radians, observations split out.
#[derive(Clone, Debug)]
pub struct MeasurementModel<'a> {
    /// The nominal robot the errors apply to.
    robot: &'a RobotModel,
    /// Points or distances.
    kind: Kind,
    /// Joints of each pose, rad.
    q_rad: Vec<JointsRad>,
    /// The measured values, flattened: 3 per point pose or 1 per distance pose, mm.
    observed: Vec<f64>,
}

impl<'a> MeasurementModel<'a> {
    /// Prepares `set` for evaluation against `robot`.
    pub fn new(robot: &'a RobotModel, set: &MeasurementSet) -> MeasurementModel<'a> {
        let mut observed = Vec::with_capacity(set.len() * set.kind.residuals_per_pose());
        for m in &set.rows {
            match m.observed {
                Observed::Point(p) => observed.extend_from_slice(&p),
                Observed::Length(l) => observed.push(l),
            }
        }
        MeasurementModel {
            robot,
            kind: set.kind,
            q_rad: set.rows.iter().map(|m| deg_to_rad(&m.q_deg)).collect(),
            observed,
        }
    }

    /// A model of `kind` at `poses_deg` with no measurements (all observed values 0): for
    /// studying a design, whose Jacobian does not depend on what is measured.
    pub fn design(
        robot: &'a RobotModel,
        kind: Kind,
        poses_deg: &[[f64; 6]],
    ) -> MeasurementModel<'a> {
        MeasurementModel {
            robot,
            kind,
            q_rad: poses_deg.iter().map(deg_to_rad).collect(),
            observed: vec![0.0; poses_deg.len() * kind.residuals_per_pose()],
        }
    }

    /// Points or distances.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The robot.
    pub fn robot(&self) -> &RobotModel {
        self.robot
    }

    /// Number of poses.
    pub fn n_poses(&self) -> usize {
        self.q_rad.len()
    }

    /// Number of residual rows.
    pub fn n_residuals(&self) -> usize {
        self.observed.len()
    }

    /// Number of unknowns.
    pub fn n_unknowns(&self) -> usize {
        n_unknowns(self.kind)
    }

    /// The kinematics that unknowns `x` describe.
    pub fn kinematics(&self, x: &DVector<f64>) -> Kinematics {
        Kinematics::new(self.robot, &errors_of(x), tool_of(x))
    }

    /// Residuals `predicted − measured` (mm) at unknowns `x`.
    pub fn residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        let kin = self.kinematics(x);
        let mut r = DVector::zeros(self.n_residuals());
        match self.kind {
            Kind::Points => {
                for (i, q) in self.q_rad.iter().enumerate() {
                    let p = kin.point(q);
                    for k in 0..3 {
                        r[3 * i + k] = p[k] - self.observed[3 * i + k];
                    }
                }
            }
            Kind::Distances => {
                let (a, l0) = anchor_of(x).unwrap_or((Vector3::zeros(), 0.0));
                for (i, q) in self.q_rad.iter().enumerate() {
                    r[i] = (kin.point(q) - a).norm() + l0 - self.observed[i];
                }
            }
        }
        r
    }

    /// Residuals and their Jacobian (`n_residuals × n_unknowns`, mm per unit) at `x`.
    pub fn residuals_and_jacobian(&self, x: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
        let kin = self.kinematics(x);
        let n = self.n_unknowns();
        let mut r = DVector::zeros(self.n_residuals());
        let mut j = DMatrix::zeros(self.n_residuals(), n);
        let anchor = anchor_of(x);
        for (i, q) in self.q_rad.iter().enumerate() {
            let fr = kin.frames(q);
            let jp = param_jacobian_of(&fr);
            match (self.kind, anchor) {
                (Kind::Distances, Some((a, l0))) => {
                    let d = fr.point_mm - a;
                    let len = d.norm();
                    let u = if len > 0.0 { d / len } else { Vector3::zeros() };
                    r[i] = len + l0 - self.observed[i];
                    let row = u.transpose() * jp;
                    for c in 0..row.ncols() {
                        j[(i, c)] = row[c];
                    }
                    for k in 0..3 {
                        j[(i, ANCHOR + k)] = -u[k];
                    }
                    j[(i, LENGTH_OFFSET)] = 1.0;
                }
                _ => {
                    for k in 0..3 {
                        r[3 * i + k] = fr.point_mm[k] - self.observed[3 * i + k];
                        for c in 0..jp.ncols() {
                            j[(3 * i + k, c)] = jp[(k, c)];
                        }
                    }
                }
            }
        }
        (r, j)
    }

    /// The points `kin` predicts at every pose (mm, in {m}) and the measured lengths (empty
    /// for point data).
    pub fn points_and_lengths(&self, kin: &Kinematics) -> (Vec<Vector3<f64>>, Vec<f64>) {
        let points = self.q_rad.iter().map(|q| kin.point(q)).collect();
        let lengths = match self.kind {
            Kind::Points => Vec::new(),
            Kind::Distances => self.observed.clone(),
        };
        (points, lengths)
    }

    /// The error size of each pose from its residual rows: the 3D distance for points,
    /// `|ΔL|` for distances, mm.
    pub fn per_pose_errors(&self, residuals: &DVector<f64>) -> Vec<f64> {
        let k = self.kind.residuals_per_pose();
        (0..self.n_poses())
            .map(|i| residuals.rows(k * i, k).norm())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::measurements::Measurement;

    fn set(kind: Kind) -> MeasurementSet {
        let rows = [
            [10.0, 20.0, -30.0, 40.0, 50.0, 60.0],
            [-5.0, 35.0, 10.0, -60.0, -40.0, 100.0],
        ]
        .iter()
        .map(|q| Measurement {
            line: 0,
            q_deg: *q,
            observed: match kind {
                Kind::Points => Observed::Point([300.0, 10.0, 500.0]),
                Kind::Distances => Observed::Length(700.0),
            },
        })
        .collect();
        MeasurementSet::new(kind, rows)
    }

    #[test]
    fn jacobian_matches_central_differences_for_both_kinds() {
        let robot = RobotModel::irb120();
        for kind in [Kind::Points, Kind::Distances] {
            let s = set(kind);
            let m = MeasurementModel::new(&robot, &s);
            let anchor = (kind == Kind::Distances).then_some(([800.0, -300.0, 100.0], 5.0));
            let x = unknowns(&ErrorParams::paper_table_ii(), [3.0, -2.0, 40.0], anchor);
            let (r, j) = m.residuals_and_jacobian(&x);
            assert!((r - m.residuals(&x)).amax() < 1e-12);
            for c in 0..x.len() {
                let h = if is_angle(c) { 1e-7 } else { 1e-5 };
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[c] += h;
                xm[c] -= h;
                let fd = (m.residuals(&xp) - m.residuals(&xm)) / (2.0 * h);
                let diff = (fd - j.column(c)).amax();
                assert!(diff < 1e-5, "{kind} column {c}: {diff}");
            }
        }
    }

    #[test]
    fn names_and_scales_follow_the_layout() {
        let names = unknown_names(Kind::Distances);
        assert_eq!(names.len(), 36);
        assert_eq!(names[TOOL + 2], "tool_z");
        assert_eq!(names[LENGTH_OFFSET], "length_offset");
        assert_eq!(unknown_names(Kind::Points).len(), 32);
        let s = natural_scales(Kind::Points);
        assert_eq!(s[13], 1.0); // d_6
        assert_eq!(s[27], 1.0 / CHAR_LENGTH_MM); // theta_6
        assert_eq!(s[TOOL], 1.0);
    }
}
