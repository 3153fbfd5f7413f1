//! A plane law's closed loop at upright, linearised: the planar model's `A`, `B` at rest
//! (paper Eq. 17-19, the drift's slope by central differences), the gain row of a law that is
//! linear there, and the closed loop's poles. This is how the PD-ESO's printed sign (Eq. 95-96)
//! is shown unstable and the HSMC's sliding poles (Eq. 39-50) are found.

use crate::plane::PlaneErrors;
use model::Params;
use model::planar::{PlanarModel, Plane};
use nalgebra::{Matrix4, RowVector4, Vector2, Vector4};

/// The plane linearised at upright, `[pos, phi, pos', phi']' = A x + B u`, and the drift's
/// slope `d[pos'', phi''] / d phi` at rest.
pub fn linearised(params: &Params, plane: Plane) -> (Matrix4<f64>, Vector4<f64>, Vector2<f64>) {
    let h = 1e-6;
    let drift = |phi| PlanarModel::at(params, plane, phi, 0.0).drift();
    let slope = (drift(h) - drift(-h)) / (2.0 * h);
    let g = PlanarModel::at(params, plane, 0.0, 0.0).input_gain();
    let mut a = Matrix4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 1)] = slope[0];
    a[(3, 1)] = slope[1];
    (a, Vector4::new(0.0, 0.0, g[0], g[1]), slope)
}

/// The gain row `u = K x` of a law that is linear in the state (perfect estimation, `f` the
/// linear drift, zero reference), found by evaluating it on the unit states.
pub fn gain_row(
    params: &Params,
    plane: Plane,
    law: impl Fn(&PlaneErrors) -> f64,
) -> RowVector4<f64> {
    let (_, b, slope) = linearised(params, plane);
    let g = Vector2::new(b[2], b[3]);
    RowVector4::from_fn(|_, j| {
        let mut x = [0.0; 4];
        x[j] = 1.0;
        law(&PlaneErrors {
            e_pos: x[0],
            e_tilt: x[1],
            de_pos: x[2],
            de_tilt: x[3],
            acc_r: 0.0,
            ddtilt_r: 0.0,
            f: slope * x[1],
            g,
        })
    })
}

/// The poles `(re, im)` of `A + B K`, sorted by real part, then imaginary part.
pub fn poles(params: &Params, plane: Plane, k: &RowVector4<f64>) -> Vec<(f64, f64)> {
    let (a, b, _) = linearised(params, plane);
    let mut p: Vec<_> = (a + b * k).complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect();
    p.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    p
}
