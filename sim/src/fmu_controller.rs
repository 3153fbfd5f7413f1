//! A controller FMU's signals (`[controller] fmu`, `[[events]] fmu`, `ballbot swap --fmu`):
//! what a controller of the protocol receives at step `k`, as FMU inputs named after the
//! exported plant FMU's variables, and what it answers, the virtual torques of the built-in
//! laws (Eq. 13: the plant applies `tau = Omega tau_v`).

/// The inputs a controller FMU may have (it needs only those it uses): the estimate `q_hat`,
/// `q_hat'` (`x` ... `dphi_z`, as the exported plant FMU's states), the ESO's total
/// disturbances (Eq. 38), the reference `q_r`, `q_r'`, `q_r''` and its feedforward virtual
/// torques (Eq. 92), the virtual torques the plant applied over `[t_{k-1}, t_k]`, and
/// `taking_over` (1 at the first step of an instance that replaces another, else 0).
#[rustfmt::skip]
pub const CONTROLLER_INPUTS: [&str; 36] = [
    "x", "y", "phi_x", "phi_y", "phi_z", "dx", "dy", "dphi_x", "dphi_y", "dphi_z",
    "f_x", "f_phi_y", "f_y", "f_phi_x",
    "x_ref", "y_ref", "phi_x_ref", "phi_y_ref", "phi_z_ref",
    "dx_ref", "dy_ref", "dphi_x_ref", "dphi_y_ref", "dphi_z_ref",
    "ddx_ref", "ddy_ref", "ddphi_x_ref", "ddphi_y_ref", "ddphi_z_ref",
    "tau_ff_x", "tau_ff_y", "tau_ff_z",
    "applied_tau_x", "applied_tau_y", "applied_tau_z",
    "taking_over",
];

/// The outputs a controller FMU must have: the commanded virtual torques `tau_v`
/// `[tau_x, tau_y, tau_z]` \[N m\], as the built-in laws command.
pub const CONTROLLER_OUTPUTS: [&str; 3] = ["tau_x", "tau_y", "tau_z"];

/// Checks a controller FMU's settings at the scenario's `field`.
pub fn validate(field: &str, fmu: &plant::FmuConfig) -> Result<(), String> {
    fmu.validate(field, &CONTROLLER_INPUTS, &CONTROLLER_OUTPUTS)
}
