//! The legend name of every plotted series, by entity path (`plots/<group>/<source>`, one
//! name per scalar in the order logged): the sink names the series with them, and the
//! blueprint sizes each plot's legend by them.

/// Every plotted entity and its series' names.
pub const SERIES: &[(&str, &[&str])] = &[
    ("plots/position/truth", &["x true", "y true"]),
    ("plots/position/reference", &["x ref", "y ref"]),
    ("plots/position/estimate", &["x est", "y est"]),
    ("plots/position/measured", &["x meas", "y meas"]),
    ("plots/tilt/truth", &["phi_x true", "phi_y true"]),
    ("plots/tilt/reference", &["phi_x ref", "phi_y ref"]),
    ("plots/tilt/estimate", &["phi_x est", "phi_y est"]),
    ("plots/tilt/measured", &["phi_x meas", "phi_y meas"]),
    ("plots/tilt/bound", &["+theta_max", "-theta_max"]),
    ("plots/yaw/truth", &["phi_z true"]),
    ("plots/yaw/reference", &["phi_z ref"]),
    ("plots/yaw/estimate", &["phi_z est"]),
    ("plots/yaw/measured", &["phi_z meas"]),
    ("plots/velocity/truth", &["dx true", "dy true"]),
    ("plots/velocity/reference", &["dx ref", "dy ref"]),
    ("plots/velocity/estimate", &["dx est", "dy est"]),
    ("plots/disturbance/truth", &["f_x true", "f_phi_y true", "f_y true", "f_phi_x true"]),
    ("plots/disturbance/estimate", &["f_x est", "f_phi_y est", "f_y est", "f_phi_x est"]),
    ("plots/energy/total", &["energy [J]"]),
    ("plots/torque/push", &["push x [N]", "push y [N]", "push z [N]"]),
    ("plots/torque/feedforward", &["tau_x ff", "tau_y ff", "tau_z ff"]),
    ("plots/torque/wheels", &["wheel 1 [N m]", "wheel 2 [N m]", "wheel 3 [N m]"]),
    ("plots/torque/command", &["tau_x cmd", "tau_y cmd", "tau_z cmd"]),
    ("plots/torque/nominal", &["tau_x nominal", "tau_y nominal", "tau_z nominal"]),
    ("plots/torque/applied", &["tau_x applied", "tau_y applied", "tau_z applied"]),
    ("plots/safety/barrier", &["barrier h"]),
    (
        "plots/safety/flags",
        &["QP active", "QP fallback", "saturated", "safety filtered", "obstacle relaxed"],
    ),
    ("plots/safety/obstacle_margin", &["h nearest [m]", "h 2nd [m]", "h 3rd [m]", "h 4th [m]"]),
    ("plots/safety/obstacle_multiplier", &["z nearest", "z 2nd", "z 3rd", "z 4th"]),
    ("plots/safety/active_rows", &["active tilt rows", "active obstacle rows"]),
    (
        "plots/timing/wall",
        &["measurement [ms]", "estimate [ms]", "reference [ms]", "command [ms]", "step [ms]"],
    ),
    ("plots/timing/planner", &["replanning solve [ms]"]),
    ("plots/deadline_misses/count", &["deadline misses"]),
];

/// The series' names of the entity `path`, if it is plotted.
pub fn names(path: &str) -> Option<&'static [&'static str]> {
    SERIES.iter().find(|(p, _)| *p == path).map(|(_, names)| *names)
}
