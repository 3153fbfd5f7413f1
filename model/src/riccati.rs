//! Continuous-time algebraic Riccati equation and LQR, in pure Rust.
//!
//! `A^T P + P A - P B R^-1 B^T P + Q = 0` is solved by the matrix sign function of the
//! Hamiltonian `H = [[A, -G], [-Q, -A^T]]`, `G = B R^-1 B^T` (Roberts 1980, with Byers'
//! determinant scaling): `W = sign(H)` has eigenvalue -1 on the stable invariant subspace
//! `span [I; P]`, so `[W12; W22 + I] P = -[W11 + I; W21]`, solved in the least-squares sense.
//! The result is then polished by Newton-Kleinman steps (a Lyapunov solve each) until the
//! residual stops improving, which brings it to rounding level.

use nalgebra::{DMatrix, DVector};

/// Why the Riccati equation could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// The matrix dimensions do not agree.
    #[error("dimension mismatch: {0}")]
    Dimensions(String),
    /// `R` is not positive definite.
    #[error("R is not positive definite")]
    RNotPositiveDefinite,
    /// The Hamiltonian has eigenvalues on (or too near) the imaginary axis: `(A, B)` is not
    /// stabilisable or `(A, Q)` not detectable.
    #[error("no stabilising solution: (A, B) not stabilisable or (Q, A) not detectable")]
    NoStabilizingSolution,
}

/// Residual `A^T P + P A - P B R^-1 B^T P + Q`.
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let r_inv = r.clone().try_inverse().unwrap_or_else(|| DMatrix::zeros(r.nrows(), r.ncols()));
    a.transpose() * p + p * a - p * b * r_inv * b.transpose() * p + q
}

/// The stabilising solution `P` of the CARE.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    let square = |x: &DMatrix<f64>, k: usize| x.nrows() == k && x.ncols() == k;
    if !square(a, n) || b.nrows() != n || !square(q, n) || !square(r, m) {
        return Err(RiccatiError::Dimensions(format!(
            "A {}x{}, B {}x{}, Q {}x{}, R {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            q.nrows(),
            q.ncols(),
            r.nrows(),
            r.ncols()
        )));
    }
    let r_chol = r.clone().cholesky().ok_or(RiccatiError::RNotPositiveDefinite)?;
    let g = b * r_chol.solve(&b.transpose());
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let w = matrix_sign(h)?;
    let identity = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &identity));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + &identity)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    let p =
        lhs.svd(true, true).solve(&rhs, 1e-14).map_err(|_| RiccatiError::NoStabilizingSolution)?;
    let p = newton_polish(a, b, q, r, (&p + p.transpose()) * 0.5)?;
    // The sign function also converges when an unstable mode is unreachable; only a P that
    // makes A - G P Hurwitz is the stabilising solution.
    let closed_loop = a - &g * &p;
    if closed_loop.complex_eigenvalues().iter().any(|e| !(e.re < 0.0)) {
        return Err(RiccatiError::NoStabilizingSolution);
    }
    Ok(p)
}

/// LQR gain `K = R^-1 B^T P` for `u = -K x` minimising `int x^T Q x + u^T R u`.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let p = care(a, b, q, r)?;
    let r_chol = r.clone().cholesky().ok_or(RiccatiError::RNotPositiveDefinite)?;
    Ok(r_chol.solve(&(b.transpose() * p)))
}

/// Matrix sign function by the scaled Newton iteration `Z <- (c Z + (c Z)^-1) / 2`.
fn matrix_sign(mut z: DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = z.nrows() as f64;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let inv = lu.try_inverse().ok_or(RiccatiError::NoStabilizingSolution)?;
        if !det.is_finite() || det == 0.0 {
            return Err(RiccatiError::NoStabilizingSolution);
        }
        let c = det.abs().powf(-1.0 / n);
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-13 {
            return Ok(z);
        }
    }
    Err(RiccatiError::NoStabilizingSolution)
}

/// Newton-Kleinman refinement: `A_k = A - G P`, solve `A_k^T P' + P' A_k = -(Q + P G P)`.
fn newton_polish(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    mut p: DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let r_inv = r.clone().try_inverse().ok_or(RiccatiError::RNotPositiveDefinite)?;
    let g = b * &r_inv * b.transpose();
    let mut best = care_residual(a, b, q, r, &p).norm();
    for _ in 0..5 {
        let a_k = a - &g * &p;
        let c = q + &p * &g * &p;
        let Some(next) = lyapunov(&a_k, &c) else { break };
        let next = (&next + next.transpose()) * 0.5;
        let residual = care_residual(a, b, q, r, &next).norm();
        if residual >= best {
            break;
        }
        best = residual;
        p = next;
    }
    Ok(p)
}

/// Solves `A^T X + X A + C = 0` by the Kronecker form (fine for the small systems here).
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let identity = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    // vec(A^T X + X A) = (I kron A^T + A^T kron I) vec(X) (column-major vec).
    let kron = identity.kronecker(&at) + at.kronecker(&identity);
    let rhs = -DVector::from_column_slice(c.as_slice());
    let x = kron.lu().solve(&rhs)?;
    Some(DMatrix::from_column_slice(n, n, x.as_slice()))
}
