//! Small dense linear algebra the compensation needs per target, where nalgebra's general
//! decompositions cost more than the kinematics: the LU factors of a 6×6 matrix for
//! repeated solves, the eigen-decomposition of a symmetric 3×3 matrix (cyclic Jacobi
//! rotations) and the weakest direction of a 6×6 matrix (power iteration on the inverse
//! of its normal matrix).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Jacobi sweeps before giving up (three rotations each; a 3×3 needs three or four).
const MAX_SWEEPS: usize = 30;
/// Power iterations before taking the current direction.
const MAX_POWER_ITERATIONS: usize = 100;

/// The LU factors of a 6×6 matrix with partial (row) pivoting.
#[derive(Clone, Copy, Debug)]
pub struct Lu6 {
    /// Row-major: `L` below the diagonal (unit diagonal implied), `U` on and above it.
    lu: [[f64; 6]; 6],
    /// `1 / U[k][k]`.
    inv_diag: [f64; 6],
    /// Row `k` of the factors is row `perm[k]` of the matrix.
    perm: [usize; 6],
}

impl Lu6 {
    /// Factors `a`; `None` if it is singular (a zero pivot) or not finite.
    pub fn new(a: &Matrix6<f64>) -> Option<Lu6> {
        let mut lu = Lu6 {
            lu: [[0.0; 6]; 6],
            inv_diag: [0.0; 6],
            perm: [0, 1, 2, 3, 4, 5],
        };
        for (r, row) in lu.lu.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = a[(r, c)];
            }
        }
        let ok = lu.eliminate::<0>()
            && lu.eliminate::<1>()
            && lu.eliminate::<2>()
            && lu.eliminate::<3>()
            && lu.eliminate::<4>()
            && lu.eliminate::<5>();
        // `v * 0` is 0 for a finite `v` and NaN otherwise: one sum checks all 36.
        let mut zero = 0.0;
        for row in &lu.lu {
            for v in row {
                zero += v * 0.0;
            }
        }
        if !(ok && zero == 0.0) {
            return None;
        }
        Some(lu)
    }

    /// Elimination step `K` in place: the largest pivot of column `K` at or below row `K`
    /// is exchanged into row `K`, and the rows below are eliminated right of the pivot
    /// column, which keeps `L`'s multipliers. `false` on a zero or non-finite pivot. A
    /// constant `K` lets the loops unroll.
    #[inline(always)]
    fn eliminate<const K: usize>(&mut self) -> bool {
        let m = &mut self.lu;
        let mut p = K;
        let mut best = m[K][K].abs();
        for (r, row) in m.iter().enumerate().skip(K + 1) {
            if row[K].abs() > best {
                best = row[K].abs();
                p = r;
            }
        }
        if p != K {
            m.swap(K, p);
            self.perm.swap(K, p);
        }
        let pivot = m[K][K];
        if pivot == 0.0 || !pivot.is_finite() {
            return false;
        }
        let inv = 1.0 / pivot;
        self.inv_diag[K] = inv;
        let top = m[K];
        for row in m.iter_mut().skip(K + 1) {
            let f = row[K] * inv;
            for c in K + 1..6 {
                row[c] -= f * top[c];
            }
            row[K] = f;
        }
        true
    }

    /// The solution `x` of `a x = b`.
    pub fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        // Fixed bounds with masks, so that both substitutions unroll completely.
        let mut y = [0.0; 6];
        for r in 0..6 {
            let mut v = b[self.perm[r] % 6];
            for c in 0..6 {
                if c < r {
                    v -= self.lu[r][c] * y[c];
                }
            }
            y[r] = v;
        }
        let mut x = [0.0; 6];
        for r in (0..6).rev() {
            let mut v = y[r];
            for c in 0..6 {
                if c > r {
                    v -= self.lu[r][c] * x[c];
                }
            }
            x[r] = v * self.inv_diag[r];
        }
        Vector6::from(x)
    }

    /// `a⁻¹`.
    pub fn inverse(&self) -> Matrix6<f64> {
        let mut inv = Matrix6::zeros();
        for c in 0..6 {
            let mut e = Vector6::zeros();
            e[c] = 1.0;
            inv.set_column(c, &self.solve(&e));
        }
        inv
    }
}

/// Eigenvalues (unsorted) and unit eigenvectors (the columns, in the same order) of the
/// symmetric matrix `a`; `None` if it is not finite or the rotations did not settle.
pub fn symmetric_eigen3(a: &Matrix3<f64>) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut a = *a;
    let mut v = Matrix3::identity();
    let scale = a.iter().map(|x| x * x).sum::<f64>();
    for _ in 0..MAX_SWEEPS {
        let off = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
        if off <= 1e-16 * scale {
            return Some((Vector3::new(a[(0, 0)], a[(1, 1)], a[(2, 2)]), v));
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            let apq = a[(p, q)];
            if apq == 0.0 {
                continue;
            }
            // The rotation in the (p, q) plane that zeroes a_pq: t = tan of its angle, the
            // smaller root of t² + 2θt − 1 = 0.
            let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            let r = 3 - p - q;
            let (arp, arq) = (a[(r, p)], a[(r, q)]);
            a[(p, p)] -= t * apq;
            a[(q, q)] += t * apq;
            a[(p, q)] = 0.0;
            a[(q, p)] = 0.0;
            a[(r, p)] = c * arp - s * arq;
            a[(p, r)] = a[(r, p)];
            a[(r, q)] = s * arp + c * arq;
            a[(q, r)] = a[(r, q)];
            for k in 0..3 {
                let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                v[(k, p)] = c * vkp - s * vkq;
                v[(k, q)] = s * vkp + c * vkq;
            }
        }
    }
    None
}

/// The unit right-singular vector of the smallest singular value of the matrix whose
/// inverse is `inv`: the dominant eigenvector of `(jᵀj)⁻¹ = j⁻¹ j⁻ᵀ`. `None` if it is not
/// finite; the caller then needs a full SVD.
pub fn weakest_direction_of_inverse6(inv: &Matrix6<f64>) -> Option<Vector6<f64>> {
    let a = inv * inv.transpose();
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    // Start from the column with the largest diagonal: it cannot miss the dominant direction
    // unless every eigenvector has a zero there, which a positive definite matrix rules out.
    let k = (0..6).max_by(|x, y| a[(*x, *x)].total_cmp(&a[(*y, *y)]))?;
    let mut x = a.column(k).normalize();
    for _ in 0..MAX_POWER_ITERATIONS {
        let y = (a * x).normalize();
        let moved = (y - x).amax();
        x = y;
        if moved < 1e-6 {
            break;
        }
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu6_solves_like_nalgebra() {
        let mut a = Matrix6::from_fn(|r, c| ((r * 5 + c * 7) % 13) as f64 / 13.0 - 0.4);
        a += Matrix6::identity() * 2.0;
        a[(0, 0)] = 0.0; // forces a row exchange
        let b = Vector6::new(1.0, -2.0, 0.5, 3.0, 1e-3, 7.0);
        let ours = Lu6::new(&a).unwrap();
        let theirs = a.lu().solve(&b).unwrap();
        assert!((ours.solve(&b) - theirs).amax() < 1e-12 * theirs.amax());
        assert!((a * ours.inverse() - Matrix6::identity()).amax() < 1e-12);
        assert!(Lu6::new(&Matrix6::zeros()).is_none());
        let mut zero_column = a;
        zero_column.set_column(3, &Vector6::zeros());
        assert!(Lu6::new(&zero_column).is_none());
        assert!(Lu6::new(&Matrix6::from_element(f64::NAN)).is_none());
        // Matrices that exchange rows at different steps, against nalgebra's LU.
        for seed in 1..40u64 {
            let mut s = seed;
            let a = Matrix6::from_fn(|_, _| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            });
            let ours = Lu6::new(&a).unwrap().solve(&b);
            let theirs = a.lu().solve(&b).unwrap();
            assert!((ours - theirs).amax() < 1e-9 * theirs.amax(), "seed {seed}");
            assert!((a * ours - b).amax() < 1e-9, "seed {seed}");
        }
    }

    #[test]
    fn jacobi_matches_the_definition() {
        let a = Matrix3::new(2.0, 0.3, -0.4, 0.3, 1.0, 0.05, -0.4, 0.05, 0.001);
        let (w, v) = symmetric_eigen3(&a).unwrap();
        for k in 0..3 {
            let col = v.column(k);
            assert!((a * col - col * w[k]).norm() < 1e-14, "{k}");
            assert!((col.norm() - 1.0).abs() < 1e-14);
        }
        assert!((v.transpose() * v - Matrix3::identity()).norm() < 1e-14);
        let mut ours: Vec<f64> = w.iter().copied().collect();
        let mut theirs: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
        ours.sort_by(f64::total_cmp);
        theirs.sort_by(f64::total_cmp);
        for (x, y) in ours.iter().zip(&theirs) {
            assert!((x - y).abs() < 1e-13, "{ours:?} {theirs:?}");
        }
    }

    #[test]
    fn jacobi_handles_diagonal_and_repeated() {
        let (w, v) = symmetric_eigen3(&Matrix3::from_diagonal_element(3.0)).unwrap();
        assert_eq!(w, Vector3::repeat(3.0));
        assert_eq!(v, Matrix3::identity());
        assert!(symmetric_eigen3(&Matrix3::from_element(f64::NAN)).is_none());
    }

    #[test]
    fn weakest_direction_matches_the_svd() {
        let mut j = Matrix6::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 / 11.0);
        j += Matrix6::identity();
        // Make one direction weak.
        let svd = j.svd(true, true);
        let mut s = svd.singular_values;
        s[5] = 1e-4;
        let j = svd.u.unwrap() * Matrix6::from_diagonal(&s) * svd.v_t.unwrap();
        let ours = weakest_direction_of_inverse6(&Lu6::new(&j).unwrap().inverse()).unwrap();
        let svd = j.svd(false, true);
        let (k, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let theirs = svd.v_t.unwrap().row(k).transpose();
        assert!(ours.dot(&theirs).abs() > 1.0 - 1e-12, "{ours} {theirs}");
        assert!(weakest_direction_of_inverse6(&Matrix6::from_element(f64::NAN)).is_none());
    }
}
