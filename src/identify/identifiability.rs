//! Identifiability: which unknowns, and which combinations of them, a data set determines.
//!
//! The SVD of the scaled Jacobian `J·diag(s)` (via a QR first, so a tall matrix costs an
//! `n×n` SVD) gives the numerical rank, the condition number of the identifiable part and
//! the observability indices O1 = (σ₁⋯σᵣ)^{1/r}/√N (Borm and Menq; N poses) and
//! O4 = σᵣ²/σ₁ (Nahvi and Hollerbach's noise amplification index). The right singular
//! vectors beyond the rank span the directions the data cannot see.
//!
//! Those directions are named by grouping the unknowns they couple: two unknowns are in
//! one group when the projector onto the null space links them. Within a group the
//! identifiable combinations are the linear forms that vanish on the null directions; a
//! pair with equal columns, such as `a_{-1}` and `a_0` (the paper's equation 15), gives
//! `a_{-1}+a_0`: only the sum is determined.

use nalgebra::{DMatrix, DVector};

/// Default relative rank threshold: singular values below `σ₁·1e-7` count as zero.
pub const DEFAULT_RANK_TOLERANCE: f64 = 1e-7;
/// A coupling in the null-space projector above this links two unknowns in one group.
const GROUP_LINK: f64 = 1e-6;

/// Why an analysis could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The Jacobian is empty or holds a non-finite number.
    #[error("the identification Jacobian is empty or not finite")]
    NotFinite,
    /// The SVD did not converge.
    #[error("the singular value decomposition did not converge")]
    NoConvergence,
}

/// Unknowns the data cannot separate, and what it does determine about them.
#[derive(Clone, Debug, PartialEq)]
pub struct Redundancy {
    /// Indices of the unknowns in the group.
    pub members: Vec<usize>,
    /// The identifiable combinations, written out (`a_{-1}+a_0`); empty when the single
    /// member has no effect on the data at all.
    pub identifiable: Vec<String>,
    /// How many directions of the group the data cannot see.
    pub null_dims: usize,
}

impl Redundancy {
    /// A one-line name: the single identifiable combination (`d_0+d_1`), the lone
    /// parameter (`theta_6`), or the group with its count.
    pub fn label(&self, names: &[&str]) -> String {
        let member_names = || {
            self.members
                .iter()
                .map(|&i| names.get(i).copied().unwrap_or("?"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        match self.identifiable.len() {
            0 => member_names(),
            1 => self.identifiable[0].clone(),
            k => format!(
                "{{{}}}: only {k} combinations of {} are identifiable",
                member_names(),
                self.members.len()
            ),
        }
    }
}

/// The identifiability of one data set at one point.
#[derive(Clone, Debug)]
pub struct Identifiability {
    /// Numerical rank of the scaled Jacobian.
    pub rank: usize,
    /// Number of unknowns.
    pub n_unknowns: usize,
    /// All singular values of the scaled Jacobian, descending (mm per scaled unit).
    pub singular_values: Vec<f64>,
    /// σ₁/σᵣ of the identifiable part.
    pub condition_number: f64,
    /// O1 = (σ₁⋯σᵣ)^{1/r}/√N.
    pub o1: f64,
    /// O4 = σᵣ²/σ₁.
    pub o4: f64,
    /// Right singular vectors of the identifiable part, scaled units (n × rank).
    pub range_scaled: DMatrix<f64>,
    /// The unseen directions in physical units (n × (n − rank)); orthonormal once divided
    /// by the scales.
    pub null_physical: DMatrix<f64>,
    /// The unknowns the data cannot separate, grouped.
    pub redundancies: Vec<Redundancy>,
}

impl Identifiability {
    /// The labels of all redundancies (what the parameter file lists as unidentifiable).
    pub fn labels(&self, names: &[&str]) -> Vec<String> {
        self.redundancies.iter().map(|r| r.label(names)).collect()
    }

    /// Whether unknown `i` is identifiable on its own (in no redundancy group).
    pub fn is_identifiable(&self, i: usize) -> bool {
        !self.redundancies.iter().any(|r| r.members.contains(&i))
    }
}

/// The singular values (descending) and right singular vectors of `a` (any shape, finite).
pub fn svd_values_and_v(a: &DMatrix<f64>) -> Result<(Vec<f64>, DMatrix<f64>), AnalysisError> {
    let (m, n) = a.shape();
    if m == 0 || n == 0 || a.iter().any(|v| !v.is_finite()) {
        return Err(AnalysisError::NotFinite);
    }
    // A square n×n matrix with the same singular values and right vectors: R of a QR for a
    // tall matrix, the matrix padded with zero rows for a wide one.
    let square = if m >= n {
        a.clone().qr().r()
    } else {
        let mut p = DMatrix::zeros(n, n);
        p.rows_mut(0, m).copy_from(a);
        p
    };
    let svd = nalgebra::linalg::SVD::try_new(square, false, true, 1e-15, 10_000)
        .ok_or(AnalysisError::NoConvergence)?;
    let v_t = svd.v_t.ok_or(AnalysisError::NoConvergence)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let values = order.iter().map(|&i| svd.singular_values[i]).collect();
    let v = DMatrix::from_fn(n, n, |r, c| v_t[(order[c], r)]);
    Ok((values, v))
}

/// Analyses the physical Jacobian `j` (residuals × unknowns) of `n_poses` poses with the
/// column scales `scales`, counting singular values below `rel_tol·σ₁` as zero.
pub fn analyse(
    j: &DMatrix<f64>,
    scales: &DVector<f64>,
    names: &[&str],
    n_poses: usize,
    rel_tol: f64,
) -> Result<Identifiability, AnalysisError> {
    let n = j.ncols();
    let mut js = j.clone();
    for c in 0..n {
        let s = scales[c];
        js.column_mut(c).scale_mut(s);
    }
    let (sv, v) = svd_values_and_v(&js)?;
    let top = sv.first().copied().unwrap_or(0.0);
    let rank = sv
        .iter()
        .filter(|s| **s > rel_tol * top && **s > 0.0)
        .count();
    let (condition_number, o1, o4) = if rank > 0 {
        let log_sum: f64 = sv[..rank].iter().map(|s| s.ln()).sum();
        (
            top / sv[rank - 1],
            (log_sum / rank as f64).exp() / (n_poses.max(1) as f64).sqrt(),
            sv[rank - 1] * sv[rank - 1] / top,
        )
    } else {
        (f64::INFINITY, 0.0, 0.0)
    };
    let range_scaled = v.columns(0, rank).into_owned();
    let null_scaled = v.columns(rank, n - rank).into_owned();
    let mut null_physical = null_scaled.clone();
    for r in 0..n {
        let s = scales[r];
        null_physical.row_mut(r).scale_mut(s);
    }
    let redundancies = group_redundancies(&null_scaled, scales, names);
    Ok(Identifiability {
        rank,
        n_unknowns: n,
        singular_values: sv,
        condition_number,
        o1,
        o4,
        range_scaled,
        null_physical,
        redundancies,
    })
}

/// Groups the unknowns coupled by the null space and names what each group determines.
fn group_redundancies(
    null_scaled: &DMatrix<f64>,
    scales: &DVector<f64>,
    names: &[&str],
) -> Vec<Redundancy> {
    let n = null_scaled.nrows();
    if null_scaled.ncols() == 0 {
        return Vec::new();
    }
    let p = null_scaled * null_scaled.transpose();
    // Union-find over the links of the projector.
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for i in 0..n {
        for k in (i + 1)..n {
            if p[(i, k)].abs() > GROUP_LINK {
                let (a, b) = (root(&mut parent, i), root(&mut parent, k));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        if p[(i, i)] <= GROUP_LINK {
            continue;
        }
        let r = root(&mut parent, i);
        match groups.iter_mut().find(|g| root(&mut parent, g[0]) == r) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
        .into_iter()
        .map(|members| describe_group(&p, scales, names, members))
        .collect()
}

/// The identifiable combinations of one group: the linear forms (physical units) that
/// vanish on the group's null directions.
fn describe_group(
    p: &DMatrix<f64>,
    scales: &DVector<f64>,
    names: &[&str],
    members: Vec<usize>,
) -> Redundancy {
    let k = members.len();
    let pg = DMatrix::from_fn(k, k, |a, b| p[(members[a], members[b])]);
    let null_dims = pg.trace().round().max(0.0) as usize;
    // A form w on the physical unknowns vanishes on a null direction s∘v when (s∘w)·v = 0,
    // so s∘w lies in the complement of the group's null space: the range of I − P_G.
    let comp = DMatrix::<f64>::identity(k, k) - &pg;
    let n_forms = k.saturating_sub(null_dims);
    let mut identifiable = Vec::new();
    if n_forms > 0 {
        let eig = comp.symmetric_eigen();
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        for &e in order.iter().take(n_forms) {
            let w: Vec<f64> = (0..k)
                .map(|a| eig.eigenvectors[(a, e)] / scales[members[a]])
                .collect();
            identifiable.push(format_form(&w, &members, names));
        }
    }
    Redundancy {
        members,
        identifiable,
        null_dims,
    }
}

/// `a_{-1}+a_0` style text for the form `Σ w_a·x_a`, normalised so the largest |w| is 1
/// and positive.
fn format_form(w: &[f64], members: &[usize], names: &[&str]) -> String {
    let wmax = w
        .iter()
        .copied()
        .fold(0.0f64, |acc, v| if v.abs() > acc.abs() { v } else { acc });
    if wmax == 0.0 {
        return String::new();
    }
    let mut s = String::new();
    for (a, v) in w.iter().enumerate() {
        let c = v / wmax;
        if c.abs() < 1e-6 {
            continue;
        }
        let name = names.get(members[a]).copied().unwrap_or("?");
        let sign = if c < 0.0 {
            "-"
        } else if s.is_empty() {
            ""
        } else {
            "+"
        };
        if (c.abs() - 1.0).abs() < 1e-6 {
            s.push_str(&format!("{sign}{name}"));
        } else {
            s.push_str(&format!("{sign}{:.4}*{name}", c.abs()));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_columns_are_named_as_their_sum_and_a_zero_column_alone() {
        // Columns: x0 and x1 equal, x2 zero, x3 independent.
        let j = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 1.0, 0.0, 0.0, //
                2.0, 2.0, 0.0, 1.0, //
                0.0, 0.0, 0.0, 3.0, //
                1.0, 1.0, 0.0, -1.0,
            ],
        );
        let names = ["p", "q", "r", "s"];
        let a = analyse(&j, &DVector::from_element(4, 1.0), &names, 4, 1e-9).unwrap();
        assert_eq!(a.rank, 2);
        let labels = a.labels(&names);
        assert_eq!(labels, ["p+q", "r"]);
        assert!(a.is_identifiable(3) && !a.is_identifiable(0));
        assert!(a.condition_number >= 1.0 && a.o1 > 0.0 && a.o4 > 0.0);
    }

    #[test]
    fn opposite_scaled_columns_give_a_weighted_combination() {
        // Column 1 is −2 × column 0: the identifiable form is x0 − 2·x1.
        let j = DMatrix::from_row_slice(3, 2, &[1.0, -2.0, 0.5, -1.0, 2.0, -4.0]);
        let names = ["u", "v"];
        let a = analyse(&j, &DVector::from_element(2, 1.0), &names, 3, 1e-9).unwrap();
        assert_eq!(a.rank, 1);
        assert_eq!(a.labels(&names), ["-0.5000*u+v"]);
    }

    #[test]
    fn wide_and_non_finite_matrices() {
        let j = DMatrix::from_row_slice(1, 3, &[1.0, 2.0, 3.0]);
        let a = analyse(
            &j,
            &DVector::from_element(3, 1.0),
            &["a", "b", "c"],
            1,
            1e-9,
        )
        .unwrap();
        assert_eq!(a.rank, 1);
        assert_eq!(a.null_physical.ncols(), 2);
        let mut bad = j.clone();
        bad[(0, 1)] = f64::NAN;
        assert_eq!(
            analyse(
                &bad,
                &DVector::from_element(3, 1.0),
                &["a", "b", "c"],
                1,
                1e-9
            )
            .unwrap_err(),
            AnalysisError::NotFinite
        );
    }
}
