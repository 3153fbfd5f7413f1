//! LQR on the estimate, as a controller process of a ballbot run: copy this crate to start
//! your own controller in Rust.
//!
//! The gain is designed at the first step, for the run's robot (`input.limits.params`: Table 1
//! with the scenario's `[params]`), on the 3D model linearised at upright rest with the
//! paper's weights (Eq. 97-98): `tau = -K ([q_hat, q_hat'] - [q_r, q_r'])`, answered as
//! virtual torques `Omega^-1 tau`. It is the built-in `lqr-3d` law written against the
//! controller protocol alone, so a run with it repeats the built-in run.
//!
//! Run it from a scenario (`[controller] exec = ["target/release/lqr-example"]`), swap it into
//! a live run (`ballbot swap <run-id> --exec target/release/lqr-example`), or attach it by hand
//! (`target/release/lqr-example --run <run-id>`, then `ballbot swap <run-id> --to <instance>`).

use model::Params;
use model::linear::linearize_upright;
use model::omega::omega_inverse;
use model::riccati::lqr;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector};
use protocol::{Controller, Input, Join, Output, serve};
use std::process::ExitCode;

/// Diagonal of `Q` of Eq. 97 (paper: positions 5, tilts 9, yaw 3, rates alike).
const Q: [f64; 10] = [5.0, 5.0, 9.0, 9.0, 3.0, 5.0, 5.0, 9.0, 9.0, 3.0];
/// Diagonal of `R` of Eq. 97.
const R: [f64; 3] = [3.0; 3];

/// The law: the gain `K` (3 x 10) and `Omega^-1`.
struct Lqr {
    gain: SMatrix<f64, 3, 10>,
    omega_inv: Matrix3<f64>,
}

impl Lqr {
    /// Designs `K` for the robot `params`.
    fn design(params: &Params) -> Result<Self, model::riccati::RiccatiError> {
        let (a, b) = linearize_upright(params);
        let a = DMatrix::from_column_slice(10, 10, a.as_slice());
        let b = DMatrix::from_column_slice(10, 3, b.as_slice());
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&Q));
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(&R));
        let k = lqr(&a, &b, &q, &r)?;
        Ok(Self {
            gain: SMatrix::from_column_slice(k.as_slice()),
            omega_inv: omega_inverse(params),
        })
    }
}

/// The law, designed at its first step for the run's robot.
#[derive(Default)]
struct OnRunsRobot(Option<Lqr>);

impl Controller for OnRunsRobot {
    type Error = model::riccati::RiccatiError;

    fn step(&mut self, input: &Input) -> Result<Output, Self::Error> {
        let law = match &mut self.0 {
            Some(law) => law,
            None => self.0.insert(Lqr::design(&input.limits.params)?),
        };
        Ok(law.output(input))
    }
}

impl Lqr {
    /// The answer to `input`.
    fn output(&self, input: &Input) -> Output {
        let (est, r) = (&input.estimate, &input.reference);
        let mut e = SVector::<f64, 10>::zeros();
        for i in 0..5 {
            e[i] = est.q[i] - r.q[i];
            e[i + 5] = est.dq[i] - r.dq[i];
        }
        let tau_v = self.omega_inv * -(self.gain * e);
        Output::torques(tau_v.into())
    }
}

fn main() -> ExitCode {
    let run = || -> Result<(), Box<dyn std::error::Error>> {
        let join = Join::from_args_or_env(std::env::args().skip(1), "lqr-example (Rust)")?;
        let mut law = OnRunsRobot::default();
        eprintln!("lqr-example: controller {} joining run {}", join.instance, join.run);
        serve(&mut law, &join)?;
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lqr-example: {e}");
            ExitCode::FAILURE
        }
    }
}
