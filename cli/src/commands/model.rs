//! `ballbot model`: the 3D model, planar models, flat constants, the LQR-3D gain and the LQG
//! yaw design (the paper's weights) at one state, as JSON.

use anyhow::{Context, Result, bail};
use model::Params;
use model::eom::{Dynamics, State};
use model::flat::FlatMaps;
use model::linear::linearize_upright;
use model::planar::{PlanarModel, Plane, YawModel};
use model::riccati::lqr;
use nalgebra::{DMatrix, DVector, Vector3, Vector5};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `ballbot model`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// Robot parameters (TOML, Table 1 field names); the paper's values when absent.
    #[arg(long)]
    pub params: Option<PathBuf>,
    // The state's lists may start with a minus (`--q -0.1,0,0,0,0`): `allow_negative_numbers`
    // would only admit a token that is one number, not a list.
    /// Configuration `x,y,phi_x,phi_y,phi_z` [m, rad].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, default_value = "0,0,0,0,0")]
    pub q: Vec<f64>,
    /// Velocities `x',y',phi_x',phi_y',phi_z'`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, default_value = "0,0,0,0,0")]
    pub dq: Vec<f64>,
    /// Wheel torques `t1,t2,t3` [N m].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, default_value = "0,0,0")]
    pub tau: Vec<f64>,
    /// Diagonal of the LQR state weight (10 values); the paper's Eq. 97 when absent.
    #[arg(long, value_delimiter = ',', default_value = "5,5,9,9,3,5,5,9,9,3")]
    pub lqr_q: Vec<f64>,
    /// Diagonal of the LQR input weight (3 values).
    #[arg(long, value_delimiter = ',', default_value = "3,3,3")]
    pub lqr_r: Vec<f64>,
}

/// Loads parameters from a TOML file, naming the file in any error.
pub fn load_params(path: Option<&PathBuf>) -> Result<Params> {
    let Some(path) = path else { return Ok(Params::default()) };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read parameter file {}", path.display()))?;
    Params::from_toml_str(&text).with_context(|| format!("in parameter file {}", path.display()))
}

fn exactly<const N: usize>(name: &str, values: &[f64]) -> Result<[f64; N]> {
    if values.iter().any(|v| !v.is_finite()) {
        bail!("--{name} must hold finite numbers, got {values:?}");
    }
    values.try_into().map_err(|_| {
        anyhow::anyhow!("--{name} takes {N} comma-separated values, got {}", values.len())
    })
}

fn rows<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Value {
    json!(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    )
}

fn planar_json(model: &PlanarModel) -> Value {
    json!({ "M": rows(&model.m), "N": model.n.as_slice(), "J": model.j.as_slice() })
}

/// Evaluates everything at the requested state and returns the JSON object.
pub fn evaluate(args: &ModelArgs) -> Result<Value> {
    let params = load_params(args.params.as_ref())?;
    let q = Vector5::from(exactly::<5>("q", &args.q)?);
    let dq = Vector5::from(exactly::<5>("dq", &args.dq)?);
    let tau = Vector3::from(exactly::<3>("tau", &args.tau)?);
    let lqr_q = exactly::<10>("lqr-q", &args.lqr_q)?;
    let lqr_r = exactly::<3>("lqr-r", &args.lqr_r)?;
    let dynamics = Dynamics::new(&params);
    let state = State { q, dq };
    let terms = dynamics.terms(&state);
    let qdd = dynamics.acceleration(&state, &tau, &Vector5::zeros());
    let (a, b) = linearize_upright(&params);
    let k = lqr(
        &DMatrix::from_column_slice(10, 10, a.as_slice()),
        &DMatrix::from_column_slice(10, 3, b.as_slice()),
        &DMatrix::from_diagonal(&DVector::from_row_slice(&lqr_q)),
        &DMatrix::from_diagonal(&DVector::from_row_slice(&lqr_r)),
    )
    .context("LQR for the given weights")?;
    let xz = PlanarModel::at(&params, Plane::Xz, q[3], dq[3]);
    let yz = PlanarModel::at(&params, Plane::Yz, q[2], dq[2]);
    let yaw = YawModel::new(&params);
    let flat = FlatMaps::new(&params, Plane::Xz);
    let yaw_gains = controller::config::YawGains::default();
    let yaw_lqg = controller::yaw::LqgYaw::new(&params, &yaw_gains, 1e-3)
        .context("LQG yaw design for the paper's weights")?;
    Ok(json!({
        "params": params,
        "q": q.as_slice(),
        "dq": dq.as_slice(),
        "tau": tau.as_slice(),
        "M": rows(&terms.m),
        "N": terms.n.as_slice(),
        "J": rows(&terms.j),
        "qdd": qdd.as_slice(),
        "energy": dynamics.energy(&state),
        "Omega": rows(&model::omega::omega(&params)),
        "planar": { "xz": planar_json(&xz), "yz": planar_json(&yz),
                    "yaw": { "inertia": yaw.inertia, "gain": yaw.gain } },
        "S1": flat.s1,
        "S2": flat.s2,
        "K_lqr": rows(&k),
        "yaw_lqg": { "K": yaw_lqg.gain(), "b": yaw_lqg.input_gain(), "k_i": yaw_gains.k_i },
    }))
}

/// Runs `ballbot model`: prints the JSON object on stdout.
pub fn run(args: &ModelArgs) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(&evaluate(args)?)?);
    Ok(())
}
