//! The 3D model restricted to each plane reproduces the planar models of paper Section 2.3
//! (Eq. 17-20).

use model::Params;
use model::eom::{Dynamics, State};
use model::omega::omega;
use model::planar::{PlanarModel, Plane, YawModel};
use nalgebra::{Matrix3x5, Vector5};

const TOL: f64 = 1e-12;

/// Generalised forces per unit virtual torque: `J(q)^T Omega` (5 x 3).
fn virtual_input_map(dynamics: &Dynamics, state: &State) -> nalgebra::Matrix5x3<f64> {
    let j: Matrix3x5<f64> = dynamics.terms(state).j;
    j.transpose() * omega(dynamics.params())
}

fn check_plane(plane: Plane, phi: f64, dphi: f64, pos_rate: f64) {
    let p = Params::default();
    let dynamics = Dynamics::new(&p);
    // (position index, tilt index, virtual torque index) of the plane in q and tau_v.
    let (ip, it, iu) = match plane {
        Plane::Xz => (0, 3, 1),
        Plane::Yz => (1, 2, 0),
    };
    let mut state = State::default();
    state.q[it] = phi;
    state.dq[it] = dphi;
    state.dq[ip] = pos_rate;
    let terms = dynamics.terms(&state);
    let planar = PlanarModel::at(&p, plane, phi, dphi);
    let idx = [ip, it];
    for (a, &i) in idx.iter().enumerate() {
        for (b, &k) in idx.iter().enumerate() {
            assert!((terms.m[(i, k)] - planar.m[(a, b)]).abs() < TOL, "{plane:?} M[{a}{b}]");
        }
        assert!((terms.n[i] - planar.n[a]).abs() < TOL, "{plane:?} N[{a}]");
        let input = virtual_input_map(&dynamics, &state);
        assert!((input[(i, iu)] - planar.j[a]).abs() < TOL, "{plane:?} J[{a}]");
    }
}

#[test]
fn xz_plane_matches_eq_17_upright_and_tilted() {
    check_plane(Plane::Xz, 0.0, 0.0, 0.0);
    check_plane(Plane::Xz, 0.3, -1.2, 0.7);
}

#[test]
fn yz_plane_matches_eq_19_upright_and_tilted() {
    check_plane(Plane::Yz, 0.0, 0.0, 0.0);
    check_plane(Plane::Yz, -0.25, 0.8, -0.4);
}

#[test]
fn yaw_matches_eq_20_and_decouples_at_upright() {
    let p = Params::default();
    let dynamics = Dynamics::new(&p);
    for phi_z in [0.0, 0.7, -2.0] {
        let state = State { q: Vector5::new(0.3, -0.2, 0.0, 0.0, phi_z), dq: Vector5::zeros() };
        let terms = dynamics.terms(&state);
        let yaw = YawModel::new(&p);
        assert!((terms.m[(4, 4)] - yaw.inertia).abs() < TOL);
        let input = virtual_input_map(&dynamics, &state);
        assert!((input[(4, 2)] - yaw.gain).abs() < TOL);
        for k in 0..4 {
            assert!(terms.m[(4, k)].abs() < TOL, "yaw couples to q{k} in M");
            assert!(input[(k, 2)].abs() < TOL, "tau_z drives q{k}");
            assert!(input[(4, k.min(1))].abs() < TOL, "tau_x/tau_y drive yaw");
        }
    }
}

#[test]
fn planes_are_mirror_images() {
    // With equal body inertias the yz plane in (y, -phi_x) with input -tau_x is the xz plane.
    let p = Params::default();
    for (phi, dphi) in [(0.0, 0.0), (0.2, 0.5), (-0.4, 1.1)] {
        let xz = PlanarModel::at(&p, Plane::Xz, phi, dphi);
        let yz = PlanarModel::at(&p, Plane::Yz, -phi, -dphi);
        assert!((xz.m[(0, 0)] - yz.m[(0, 0)]).abs() < TOL);
        assert!((xz.m[(0, 1)] + yz.m[(0, 1)]).abs() < TOL);
        assert!((xz.m[(1, 1)] - yz.m[(1, 1)]).abs() < TOL);
        assert!((xz.n[0] - yz.n[0]).abs() < TOL);
        assert!((xz.n[1] + yz.n[1]).abs() < TOL);
        assert!((xz.j[0] + yz.j[0]).abs() < TOL);
        assert!((xz.j[1] - yz.j[1]).abs() < TOL);
    }
    // And in 3D: mirroring y -> -y maps phi_x -> -phi_x; the dynamics must commute with it.
    let dynamics = Dynamics::new(&p);
    let state = State {
        q: Vector5::new(0.1, 0.4, 0.2, -0.1, 0.0),
        dq: Vector5::new(0.3, -0.2, 0.5, 0.1, 0.0),
    };
    let mirror = Vector5::new(1.0, -1.0, -1.0, 1.0, -1.0);
    let mirrored = State { q: state.q.component_mul(&mirror), dq: state.dq.component_mul(&mirror) };
    let a = dynamics.acceleration(&state, &Default::default(), &Vector5::zeros());
    let b = dynamics.acceleration(&mirrored, &Default::default(), &Vector5::zeros());
    assert!((a.component_mul(&mirror) - b).norm() < 1e-12, "{a} vs {b}");
}

#[test]
fn omega_is_the_printed_matrix() {
    let o = omega(&Params::default());
    let (s2, s6) = (2f64.sqrt(), 6f64.sqrt());
    let printed = nalgebra::Matrix3::new(
        2.0 * s2 / 3.0,
        0.0,
        s2 / 3.0,
        -s2 / 3.0,
        s6 / 3.0,
        s2 / 3.0,
        -s2 / 3.0,
        -s6 / 3.0,
        s2 / 3.0,
    );
    assert!((o - printed).norm() < 1e-14, "{o}");
    let inv = model::omega::omega_inverse(&Params::default());
    assert!((inv * o - nalgebra::Matrix3::identity()).norm() < 1e-14);
}
