//! The FMU's variables: one table, read by the model description writer and by the fmi3
//! getters and setters, so that the two cannot disagree. A variable's value reference is its
//! index in [`VARIABLES`].

use model::Params;

/// What a variable is, which fixes its causality, variability and initial value kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Simulation time (the independent variable).
    Time,
    /// Wheel torque `tau_i` of Eq. 9, held over a communication step (`i = 0, 1, 2`).
    WheelTorque(usize),
    /// Component `i` (world axes) of the push force on the body, held over a communication step.
    Push(usize),
    /// Component `i` of the state `[q, q']` (`q = [x, y, phi_x, phi_y, phi_z]`); an output
    /// whose start value is the initial state.
    State(usize),
    /// Total mechanical energy `T + V` (Eq. 5-7).
    Energy,
    /// Field `i` of [`Params::to_array`] (paper Table 1).
    Robot(usize),
    /// Height above the ball centre, along the body's axis, where the push acts.
    PushHeight,
    /// Viscous friction of the ball's translation.
    FrictionBall,
    /// Viscous friction of the body's rotation.
    FrictionBody,
}

/// FMI causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// The independent variable (time).
    Independent,
    /// Set by the importer between steps.
    Input,
    /// Computed by the FMU.
    Output,
    /// Fixed before the simulation starts.
    Parameter,
}

impl Causality {
    /// The name the model description uses.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Independent => "independent",
            Self::Input => "input",
            Self::Output => "output",
            Self::Parameter => "parameter",
        }
    }
}

/// One Float64 variable of the FMU.
#[derive(Clone, Copy, Debug)]
pub struct Variable {
    /// Name, as the issue and the model's coordinates spell it.
    pub name: &'static str,
    /// What it is.
    pub kind: Kind,
    /// Unit, one of [`UNITS`].
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
}

impl Variable {
    /// FMI causality.
    pub fn causality(&self) -> Causality {
        match self.kind {
            Kind::Time => Causality::Independent,
            Kind::WheelTorque(_) | Kind::Push(_) => Causality::Input,
            Kind::State(_) | Kind::Energy => Causality::Output,
            Kind::Robot(_) | Kind::PushHeight | Kind::FrictionBall | Kind::FrictionBody => {
                Causality::Parameter
            }
        }
    }

    /// FMI variability: parameters are fixed, everything else continuous.
    pub fn variability(&self) -> &'static str {
        if self.causality() == Causality::Parameter { "fixed" } else { "continuous" }
    }

    /// FMI `initial`: the states' start values are exact (settable before initialisation), the
    /// energy is calculated from them; time and inputs have none.
    pub fn initial(&self) -> Option<&'static str> {
        match self.kind {
            Kind::State(_) => Some("exact"),
            Kind::Energy => Some("calculated"),
            Kind::Robot(_) | Kind::PushHeight | Kind::FrictionBall | Kind::FrictionBody => {
                Some("exact")
            }
            Kind::Time | Kind::WheelTorque(_) | Kind::Push(_) => None,
        }
    }

    /// Whether an importer may set it before `fmi3ExitInitializationMode`.
    pub fn settable_before_start(&self) -> bool {
        !matches!(self.kind, Kind::Time | Kind::Energy)
    }

    /// Whether an importer may set it between steps.
    pub fn settable_while_stepping(&self) -> bool {
        self.causality() == Causality::Input
    }
}

/// The values a variable starts from: the robot's parameters, no push at `0.5 m` (the height
/// of `scenarios/push_disturbance.toml`), no friction (as in the paper), zero state and inputs.
pub fn start_value(variable: &Variable, params: &Params) -> Option<f64> {
    match variable.kind {
        Kind::Time | Kind::Energy => None,
        Kind::WheelTorque(_) | Kind::Push(_) | Kind::State(_) => Some(0.0),
        Kind::Robot(i) => Some(params.to_array()[i]),
        Kind::PushHeight => Some(DEFAULT_PUSH_HEIGHT),
        Kind::FrictionBall | Kind::FrictionBody => Some(0.0),
    }
}

/// Default push height \[m\].
pub const DEFAULT_PUSH_HEIGHT: f64 = 0.5;

const fn var(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    description: &'static str,
) -> Variable {
    Variable { name, kind, unit, description }
}

/// Every variable; a variable's value reference is its index here.
pub const VARIABLES: [Variable; 34] = [
    var("time", Kind::Time, "s", "Simulation time"),
    var("tau_1", Kind::WheelTorque(0), "N.m", "Torque of omniwheel 1 (Eq. 9)"),
    var("tau_2", Kind::WheelTorque(1), "N.m", "Torque of omniwheel 2 (Eq. 9)"),
    var("tau_3", Kind::WheelTorque(2), "N.m", "Torque of omniwheel 3 (Eq. 9)"),
    var("push_x", Kind::Push(0), "N", "Push force on the body, world x"),
    var("push_y", Kind::Push(1), "N", "Push force on the body, world y"),
    var("push_z", Kind::Push(2), "N", "Push force on the body, world z"),
    var("x", Kind::State(0), "m", "Ball centre position, world x"),
    var("y", Kind::State(1), "m", "Ball centre position, world y"),
    var("phi_x", Kind::State(2), "rad", "Body roll (Eq. 2)"),
    var("phi_y", Kind::State(3), "rad", "Body pitch (Eq. 2)"),
    var("phi_z", Kind::State(4), "rad", "Body yaw (Eq. 2)"),
    var("dx", Kind::State(5), "m/s", "Ball centre velocity, world x"),
    var("dy", Kind::State(6), "m/s", "Ball centre velocity, world y"),
    var("dphi_x", Kind::State(7), "rad/s", "Roll rate"),
    var("dphi_y", Kind::State(8), "rad/s", "Pitch rate"),
    var("dphi_z", Kind::State(9), "rad/s", "Yaw rate"),
    var("energy", Kind::Energy, "J", "Total mechanical energy T + V (Eq. 5-7)"),
    var("m_a", Kind::Robot(0), "kg", "Mass of body and omniwheels (Table 1)"),
    var("j_ax", Kind::Robot(1), "kg.m2", "Body inertia about its x axis (Table 1)"),
    var("j_ay", Kind::Robot(2), "kg.m2", "Body inertia about its y axis (Table 1)"),
    var("j_az", Kind::Robot(3), "kg.m2", "Body inertia about its z axis (Table 1)"),
    var("m_b", Kind::Robot(4), "kg", "Ball mass (Table 1)"),
    var("j_b", Kind::Robot(5), "kg.m2", "Ball inertia (Table 1)"),
    var("r_b", Kind::Robot(6), "m", "Ball radius (Table 1)"),
    var("j_w", Kind::Robot(7), "kg.m2", "Omniwheel inertia about its axle (Table 1)"),
    var("r_w", Kind::Robot(8), "m", "Omniwheel radius (Table 1)"),
    var("l", Kind::Robot(9), "m", "Ball centre to the body's centre of mass (Table 1)"),
    var("alpha_deg", Kind::Robot(10), "deg", "Zenith angle of the wheel contacts (Table 1)"),
    var("beta_deg", Kind::Robot(11), "deg", "Azimuth between consecutive motors (Table 1)"),
    var("g", Kind::Robot(12), "m/s2", "Gravitational acceleration (Table 1)"),
    var("push_height", Kind::PushHeight, "m", "Height of the push above the ball centre"),
    var("friction_ball", Kind::FrictionBall, "N.s/m", "Viscous friction of the ball"),
    var("friction_body", Kind::FrictionBody, "N.m.s/rad", "Viscous friction of the body"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_robot_parameter_is_named_after_its_params_field() {
        // Field i holds i + 1: the TOML key that holds it must be the variable's name.
        let numbered = Params::from_array(std::array::from_fn(|i| (i + 1) as f64));
        let table = toml::Table::try_from(numbered).expect("params as a table");
        let robot: Vec<_> = VARIABLES
            .iter()
            .filter_map(|v| match v.kind {
                Kind::Robot(i) => Some((v.name, i)),
                _ => None,
            })
            .collect();
        assert_eq!(robot.len(), table.len(), "one variable per parameter");
        for (name, i) in robot {
            assert_eq!(table[name].as_float(), Some((i + 1) as f64), "{name}");
        }
    }

    #[test]
    fn names_are_unique_and_units_declared() {
        let mut names: Vec<_> = VARIABLES.iter().map(|v| v.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), VARIABLES.len());
        let units: Vec<_> = crate::description::UNITS.iter().map(|u| u.0).collect();
        for v in &VARIABLES {
            assert!(units.contains(&v.unit), "{} has undeclared unit {}", v.name, v.unit);
        }
    }
}
