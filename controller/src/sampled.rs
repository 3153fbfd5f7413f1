//! Checks that a gain designed in continuous time still stabilises the loop when the command
//! is held over a control period (zero-order hold).

use nalgebra::DMatrix;

/// `(A_d, B_d)` of `x' = A x + B u` with `u` held over `period`: the blocks of
/// `exp([[A, B], [0, 0]] period)`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, period: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let e = (aug * period).exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

/// Largest eigenvalue modulus of a square matrix (below 1: the discrete loop is stable).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}
