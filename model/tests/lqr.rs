//! The LQR-3D gain computed from the model reproduces the paper's Eq. 98.

use model::Params;
use model::eq98::{PRINTED, agrees_to_printed_digits};
use model::linear::linearize_upright;
use model::riccati::{care, care_residual, lqr};
use nalgebra::{DMatrix, DVector};

fn paper_problem() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (a, b) = linearize_upright(&Params::default());
    let q = DMatrix::from_diagonal(&DVector::from_vec(vec![
        5.0, 5.0, 9.0, 9.0, 3.0, 5.0, 5.0, 9.0, 9.0, 3.0,
    ]));
    let r = DMatrix::from_diagonal(&DVector::from_vec(vec![3.0; 3]));
    (
        DMatrix::from_column_slice(10, 10, a.as_slice()),
        DMatrix::from_column_slice(10, 3, b.as_slice()),
        q,
        r,
    )
}

/// Entries where Eq. 98 as printed is not our gain to its digits, with why.
const KNOWN_DIFFERENCES: [(usize, usize, &str); 3] = [
    (0, 2, "paper 10.69, computed 10.683: 0.07% off, the only genuine difference"),
    (1, 7, "paper -1.37 but its mirror entry K[2][7] prints -1.39; computed -1.3945 for both"),
    (2, 2, "paper -5.3461 but its mirror entry K[1][2] prints -5.34; computed -5.3415 for both"),
];

#[test]
fn riccati_residual_is_tiny_and_closed_loop_is_stable() {
    let (a, b, q, r) = paper_problem();
    let p = care(&a, &b, &q, &r).unwrap();
    let residual = care_residual(&a, &b, &q, &r, &p).norm();
    assert!(residual < 1e-9, "residual {residual}");
    let k = lqr(&a, &b, &q, &r).unwrap();
    let eig = (&a - &b * &k).complex_eigenvalues();
    assert!(eig.iter().all(|e| e.re < 0.0), "closed loop not stable: {eig}");
    assert!(p.clone().cholesky().is_some(), "P must be positive definite");
}

#[test]
fn gain_matches_eq_98_to_the_printed_digits() {
    let (a, b, q, r) = paper_problem();
    let k = lqr(&a, &b, &q, &r).unwrap();
    let mut mismatches = Vec::new();
    for i in 0..3 {
        for j in 0..10 {
            let known = KNOWN_DIFFERENCES.iter().find(|(ki, kj, _)| (*ki, *kj) == (i, j));
            let agrees = agrees_to_printed_digits(k[(i, j)], PRINTED[i][j]);
            match known {
                None if !agrees => mismatches.push(format!(
                    "K[{i}][{j}] = {:.4}, paper {}",
                    k[(i, j)],
                    PRINTED[i][j]
                )),
                Some((_, _, why)) => {
                    assert!(!agrees, "K[{i}][{j}] now agrees; drop it from KNOWN_DIFFERENCES");
                    let rel = (k[(i, j)] - PRINTED[i][j]).abs() / PRINTED[i][j].abs();
                    assert!(rel < 0.02, "K[{i}][{j}] {:.4}: {why}", k[(i, j)]);
                }
                None => {}
            }
        }
    }
    assert!(mismatches.is_empty(), "computed K\n{k}\ndiffers: {mismatches:#?}");
    // The model is mirror symmetric (wheels 2 and 3 mirror about the x axis), so rows 2 and 3
    // agree up to the sign of the xz/yaw-odd columns: this is what exposes the two misprints.
    for j in 0..10 {
        let sign = if [0, 3, 5, 8].contains(&j) { -1.0 } else { 1.0 };
        assert!((k[(1, j)] - sign * k[(2, j)]).abs() < 1e-9, "rows 2 and 3 not mirrored at {j}");
    }
}

#[test]
fn unstabilisable_system_is_an_error() {
    // A has an unstable mode that B cannot reach.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    assert!(care(&a, &b, &q, &r).is_err());
}
