//! Upright rest is an equilibrium, and the linearisation matches finite differences.

use model::Params;
use model::eom::{Dynamics, State};
use model::linear::linearize_upright_at;
use nalgebra::{Vector3, Vector5};

#[test]
fn upright_rest_is_an_equilibrium_anywhere_and_any_heading() {
    let dynamics = Dynamics::new(&Params::default());
    for (x, y, phi_z) in [(0.0, 0.0, 0.0), (3.0, -2.0, 1.3), (-7.5, 0.4, -3.0)] {
        let state = State { q: Vector5::new(x, y, 0.0, 0.0, phi_z), dq: Vector5::zeros() };
        let qdd = dynamics.acceleration(&state, &Vector3::zeros(), &Vector5::zeros());
        assert!(qdd.norm() < 1e-14, "q'' = {qdd} at {x},{y},{phi_z}");
    }
    // And a tilted body at rest is not.
    let tilted = State { q: Vector5::new(0.0, 0.0, 0.05, 0.0, 0.0), dq: Vector5::zeros() };
    let qdd = dynamics.acceleration(&tilted, &Vector3::zeros(), &Vector5::zeros());
    assert!(qdd[2] > 1.0, "a tilted body must fall further: {qdd}");
}

#[test]
fn linearisation_agrees_with_central_differences() {
    let p = Params::default();
    let dynamics = Dynamics::new(&p);
    for phi_z in [0.0, 0.9] {
        let (a, b) = linearize_upright_at(&p, phi_z);
        let rest = [0.0, 0.0, 0.0, 0.0, phi_z, 0.0, 0.0, 0.0, 0.0, 0.0];
        let f = |x: &[f64; 10], tau: &Vector3<f64>| {
            let state = State {
                q: Vector5::from_column_slice(&x[..5]),
                dq: Vector5::from_column_slice(&x[5..]),
            };
            let qdd = dynamics.acceleration(&state, tau, &Vector5::zeros());
            let mut out = [0.0; 10];
            out[..5].copy_from_slice(&x[5..]);
            out[5..].copy_from_slice(qdd.as_slice());
            out
        };
        let h = 1e-6;
        for k in 0..10 {
            let (mut plus, mut minus) = (rest, rest);
            plus[k] += h;
            minus[k] -= h;
            let (fp, fm) = (f(&plus, &Vector3::zeros()), f(&minus, &Vector3::zeros()));
            for i in 0..10 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((fd - a[(i, k)]).abs() < 1e-6, "A[{i},{k}] {fd} vs {}", a[(i, k)]);
            }
        }
        for k in 0..3 {
            let mut tp = Vector3::zeros();
            tp[k] = h;
            let (fp, fm) = (f(&rest, &tp), f(&rest, &-tp));
            for i in 0..10 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((fd - b[(i, k)]).abs() < 1e-6, "B[{i},{k}] {fd} vs {}", b[(i, k)]);
            }
        }
    }
}
