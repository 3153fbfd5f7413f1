//! One FMU instance in safe Rust: the FMI 3.0 Co-Simulation state machine (instantiated,
//! initialisation, step mode, terminated) around the plant, with the variables of
//! [`crate::variables`]. The C functions of [`crate::exports`] only translate to and from it.

use crate::INTERNAL_STEP;
use crate::variables::{Kind, VARIABLES, Variable, start_value};
use model::Params;
use model::eom::{Dynamics, State};
use nalgebra::{Vector3, Vector5};
use plant::{Friction, Plant, PlantConfig};

/// Why a call was refused: the text the FMU logs with `fmi3Error`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

/// The FMI 3.0 Co-Simulation states this FMU passes through (it has no event mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After instantiation or reset: start values and parameters may be set.
    Instantiated,
    /// Between `fmi3EnterInitializationMode` and `fmi3ExitInitializationMode`.
    Initialization,
    /// Stepping with `fmi3DoStep`.
    Step,
    /// After `fmi3Terminate`.
    Terminated,
    /// After a step the plant refused (diverged): only getters, reset and free are left.
    Failed,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Self::Instantiated => "Instantiated",
            Self::Initialization => "Initialization Mode",
            Self::Step => "Step Mode",
            Self::Terminated => "Terminated",
            Self::Failed => "the failed state after an error",
        }
    }
}

/// Relative tolerance on a communication step being a whole number of internal steps, and on
/// the current communication point being the FMU's time (an importer that adds its step up
/// in floating point drifts by rounding only).
const TIME_TOLERANCE: f64 = 1e-9;

/// An instance of the plant FMU.
#[derive(Debug)]
pub struct Instance {
    /// The start values (the model description's), restored by [`Instance::reset`].
    defaults: [f64; VARIABLES.len()],
    /// The values of every settable variable (inputs, parameters, start state), by reference.
    values: [f64; VARIABLES.len()],
    mode: Mode,
    start_time: f64,
    /// The plant, from `fmi3ExitInitializationMode` on.
    plant: Option<Plant>,
    /// The push force and height the plant holds.
    held_push: ([f64; 3], f64),
}

impl Instance {
    /// A new instance whose robot parameters start at `params` (the FMU's resources).
    pub fn new(params: &Params) -> Self {
        let defaults = std::array::from_fn(|r| start_value(&VARIABLES[r], params).unwrap_or(0.0));
        Self {
            defaults,
            values: defaults,
            mode: Mode::Instantiated,
            start_time: 0.0,
            plant: None,
            held_push: ([0.0; 3], 0.0),
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    fn variable(reference: u32) -> Result<&'static Variable, Refused> {
        VARIABLES.get(reference as usize).ok_or_else(|| {
            Refused(format!(
                "value reference {reference} is not a variable of this FMU (0..={})",
                VARIABLES.len() - 1
            ))
        })
    }

    /// Simulation time \[s\].
    pub fn time(&self) -> f64 {
        self.start_time + self.plant.as_ref().map_or(0.0, Plant::time)
    }

    /// The value of variable `reference`.
    pub fn get(&self, reference: u32) -> Result<f64, Refused> {
        let variable = Self::variable(reference)?;
        let state = || match &self.plant {
            Some(plant) => *plant.state(),
            None => self.start_state(),
        };
        Ok(match variable.kind {
            Kind::Time => self.time(),
            Kind::State(i) => {
                let s = state();
                if i < 5 { s.q[i] } else { s.dq[i - 5] }
            }
            Kind::Energy => match &self.plant {
                Some(plant) => plant.energy(),
                None => Dynamics::new(&self.params()).energy(&state()),
            },
            _ => self.values[reference as usize],
        })
    }

    /// Sets variable `reference` to `value`, if this mode allows it.
    pub fn set(&mut self, reference: u32, value: f64) -> Result<(), Refused> {
        let variable = Self::variable(reference)?;
        let allowed = match self.mode {
            Mode::Instantiated | Mode::Initialization => variable.settable_before_start(),
            Mode::Step => variable.settable_while_stepping(),
            Mode::Terminated | Mode::Failed => false,
        };
        if !allowed {
            return Err(Refused(format!(
                "{} ({}) cannot be set in {}",
                variable.name,
                variable.causality().as_str(),
                self.mode.name()
            )));
        }
        if !value.is_finite() {
            return Err(Refused(format!("{} = {value} is not a finite number", variable.name)));
        }
        self.values[reference as usize] = value;
        Ok(())
    }

    fn of_kind(&self, kind: Kind) -> f64 {
        let reference = VARIABLES.iter().position(|v| v.kind == kind);
        // Every kind the instance reads has an entry in the table (a unit test checks it).
        reference.map_or(0.0, |r| self.values[r])
    }

    fn params(&self) -> Params {
        Params::from_array(std::array::from_fn(|i| self.of_kind(Kind::Robot(i))))
    }

    fn start_state(&self) -> State {
        State {
            q: Vector5::from_fn(|i, _| self.of_kind(Kind::State(i))),
            dq: Vector5::from_fn(|i, _| self.of_kind(Kind::State(i + 5))),
        }
    }

    fn expect_mode(&self, expected: Mode, call: &str) -> Result<(), Refused> {
        if self.mode == expected {
            Ok(())
        } else {
            Err(Refused(format!(
                "{call} is allowed in {} only, not in {}",
                expected.name(),
                self.mode.name()
            )))
        }
    }

    /// `fmi3EnterInitializationMode` at `start_time`.
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), Refused> {
        self.expect_mode(Mode::Instantiated, "fmi3EnterInitializationMode")?;
        if !start_time.is_finite() {
            return Err(Refused(format!("start time {start_time} is not finite")));
        }
        self.start_time = start_time;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// `fmi3ExitInitializationMode`: validates the parameters and start state and builds the
    /// plant; then the instance is in step mode.
    pub fn exit_initialization(&mut self) -> Result<(), Refused> {
        self.expect_mode(Mode::Initialization, "fmi3ExitInitializationMode")?;
        let params = self.params();
        params.validate().map_err(|e| Refused(e.to_string()))?;
        let start = self.start_state();
        let config = PlantConfig {
            initial_q: start.q.into(),
            initial_dq: start.dq.into(),
            friction: Friction {
                ball: self.of_kind(Kind::FrictionBall),
                body: self.of_kind(Kind::FrictionBody),
            },
            ..PlantConfig::default()
        };
        let plant =
            Plant::new(&params, config, INTERNAL_STEP).map_err(|e| Refused(e.to_string()))?;
        self.plant = Some(plant);
        self.held_push = ([0.0; 3], 0.0);
        self.mode = Mode::Step;
        Ok(())
    }

    /// `fmi3DoStep` from `current` over `step` seconds, a whole number of internal steps with the
    /// inputs held; returns the time reached.
    pub fn do_step(&mut self, current: f64, step: f64) -> Result<f64, Refused> {
        self.expect_mode(Mode::Step, "fmi3DoStep")?;
        let count = (step / INTERNAL_STEP).round();
        if !(step > 0.0
            && count >= 1.0
            && (count * INTERNAL_STEP - step).abs() <= TIME_TOLERANCE * step)
        {
            return Err(Refused(format!(
                "communication step {step} s is not a whole number of the fixed internal step \
                 {INTERNAL_STEP} s"
            )));
        }
        let now = self.time();
        if (current - now).abs() > TIME_TOLERANCE * now.abs().max(1.0) {
            return Err(Refused(format!(
                "fmi3DoStep from t = {current} s, but the FMU is at t = {now} s"
            )));
        }
        let tau = Vector3::from_fn(|i, _| self.of_kind(Kind::WheelTorque(i)));
        let push =
            (std::array::from_fn(|i| self.of_kind(Kind::Push(i))), self.of_kind(Kind::PushHeight));
        let Some(plant) = self.plant.as_mut() else {
            return Err(Refused("step mode without a plant".into()));
        };
        if push != self.held_push {
            plant.hold_push(push.0, push.1);
            self.held_push = push;
        }
        for _ in 0..count as u64 {
            if let Err(e) = plant.step_wheel_torques(&tau) {
                self.mode = Mode::Failed;
                return Err(Refused(e.to_string()));
            }
        }
        Ok(self.time())
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> Result<(), Refused> {
        self.expect_mode(Mode::Step, "fmi3Terminate")?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// `fmi3Reset`: back to the start values, instantiated.
    pub fn reset(&mut self) {
        self.values = self.defaults;
        self.mode = Mode::Instantiated;
        self.start_time = 0.0;
        self.plant = None;
        self.held_push = ([0.0; 3], 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(name: &str) -> u32 {
        VARIABLES.iter().position(|v| v.name == name).unwrap() as u32
    }

    #[test]
    fn parameters_are_fixed_once_stepping_and_reset_restores_the_start() {
        let mut fmu = Instance::new(&Params::default());
        fmu.set(reference("m_a"), 6.0).unwrap();
        fmu.set(reference("phi_x"), 0.1).unwrap();
        assert!(fmu.set(reference("energy"), 1.0).is_err(), "a calculated output");
        fmu.enter_initialization(0.0).unwrap();
        fmu.exit_initialization().unwrap();
        assert_eq!(fmu.get(reference("m_a")).unwrap(), 6.0);
        let err = fmu.set(reference("m_a"), 5.0).unwrap_err().0;
        assert!(err.contains("m_a (parameter) cannot be set in Step Mode"), "{err}");
        fmu.set(reference("tau_1"), 0.3).unwrap();
        assert!(fmu.set(reference("tau_1"), f64::NAN).unwrap_err().0.contains("not a finite"));
        assert_eq!(fmu.do_step(0.0, 5e-3).unwrap(), 5e-3);
        assert!(fmu.get(reference("phi_x")).unwrap() != 0.1, "the body moved");
        fmu.reset();
        assert_eq!(fmu.mode(), Mode::Instantiated);
        assert_eq!(fmu.get(reference("m_a")).unwrap(), 4.59);
        assert_eq!(fmu.get(reference("phi_x")).unwrap(), 0.0);
        assert_eq!(fmu.get(reference("time")).unwrap(), 0.0);
    }

    #[test]
    fn invalid_parameters_and_off_grid_steps_are_refused_with_the_reason() {
        let mut fmu = Instance::new(&Params::default());
        fmu.set(reference("l"), -0.5).unwrap();
        fmu.enter_initialization(0.0).unwrap();
        let err = fmu.exit_initialization().unwrap_err().0;
        assert!(err.contains("`l` = -0.5"), "{err}");
        let mut fmu = Instance::new(&Params::default());
        fmu.enter_initialization(2.0).unwrap();
        fmu.exit_initialization().unwrap();
        assert!(fmu.do_step(2.0, 2.5e-3).unwrap_err().0.contains("whole number"));
        assert!(fmu.do_step(1.0, 1e-3).unwrap_err().0.contains("the FMU is at t = 2 s"));
        assert!(fmu.get(99).unwrap_err().0.contains("value reference 99"));
        assert_eq!(fmu.do_step(2.0, 1e-3).unwrap(), 2.001);
    }

    #[test]
    fn a_held_push_moves_the_robot() {
        let run = |push: f64| {
            let mut fmu = Instance::new(&Params::default());
            fmu.enter_initialization(0.0).unwrap();
            fmu.exit_initialization().unwrap();
            fmu.set(reference("push_x"), push).unwrap();
            fmu.do_step(0.0, 0.1).unwrap();
            fmu.get(reference("phi_y")).unwrap()
        };
        assert_eq!(run(0.0), 0.0, "upright at rest stays");
        assert!(run(20.0) > 1e-3, "a push towards +x at 0.5 m tilts the top towards +x");
    }
}
