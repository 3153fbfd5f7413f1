//! Generalised forces of the scenario's disturbances: pushes on the body and viscous friction.

use crate::PlantConfig;
use model::eom::{Dynamics, State};
use nalgebra::{Matrix3x5, Vector3, Vector5};

/// Generalised force of every disturbance at time `t`.
///
/// A push `F` (world axes) at height `h` above the ball centre on the body's axis acts at the
/// point `p = c + R [0, 0, h]` whose velocity is `(B + h Jr) q'` with `B` the ball-centre
/// Jacobian and `Jr = d(R' e_z)/dq'`: its generalised force is `(B + h Jr)^T F`. Ball friction
/// is `-c_ball [x', y', 0, 0, 0]`; body friction a torque `-c_body w_body`, i.e.
/// `-c_body Jw^T Jw q'`.
pub fn generalized_disturbance(
    dynamics: &Dynamics,
    config: &PlantConfig,
    state: &State,
    t: f64,
) -> Vector5<f64> {
    let mut force = Vector5::zeros();
    let friction = &config.friction;
    let push = config.pushes.iter().find(|p| p.is_active(t));
    if push.is_none() && friction.ball == 0.0 && friction.body == 0.0 {
        return force;
    }
    let jacobians = dynamics.body_jacobians(&state.q);
    if let Some(push) = push {
        let mut point = jacobians.axis_point * push.height;
        point[(0, 0)] += 1.0;
        point[(1, 1)] += 1.0;
        force += point.transpose() * Vector3::from(push.force);
    }
    force[0] -= friction.ball * state.dq[0];
    force[1] -= friction.ball * state.dq[1];
    if friction.body != 0.0 {
        let jw: Matrix3x5<f64> = jacobians.angular;
        force -= jw.transpose() * (jw * state.dq) * friction.body;
    }
    force
}
