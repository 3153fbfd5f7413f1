//! The FMU's variables a component uses: each found by name, of type Float64 and of the
//! causality its use needs, or refused with the FMU's name and what it declares instead.

use anyhow::{Result, bail};
use fmi_rs::fmi3::types::fmi3ValueReference;
use fmi_rs::model_description::fmi3::{Causality, ModelDescription, ModelVariable, VariableType};
use std::path::Path;

/// How a component uses a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Use {
    /// Set before each step.
    Input,
    /// Read after each step.
    Output,
    /// Set once, before initialisation.
    Parameter,
}

impl Use {
    fn accepts(self, causality: Causality) -> bool {
        match self {
            Use::Input => causality == Causality::Input,
            Use::Output => causality == Causality::Output,
            Use::Parameter => matches!(causality, Causality::Parameter | Causality::Input),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Use::Input => "an input",
            Use::Output => "an output",
            Use::Parameter => "a parameter",
        }
    }
}

/// The variable `name` of the FMU `fmu`, if it exists.
pub fn find<'m>(model: &'m ModelDescription, name: &str) -> Option<&'m ModelVariable> {
    model.modelVariables.iter().find(|v| v.name == name)
}

/// The value reference of the Float64 variable `name`, which `signal` of a component uses as
/// `usage`; refused with the reason when it is missing, not Float64 or of another causality.
pub fn resolve(
    fmu: &Path,
    model: &ModelDescription,
    name: &str,
    signal: &str,
    usage: Use,
) -> Result<fmi3ValueReference> {
    let fmu = fmu.display();
    let Some(variable) = find(model, name) else {
        bail!(
            "the FMU {fmu} has no variable `{name}` for `{signal}` (map another of its variables \
             to `{signal}` in the scenario's `map`)"
        );
    };
    if !matches!(variable.variableType, VariableType::Float64 { .. }) {
        bail!("the FMU {fmu}'s variable `{name}` (for `{signal}`) is not a Float64");
    }
    if !usage.accepts(variable.causality) {
        bail!(
            "the FMU {fmu}'s variable `{name}` (for `{signal}`) is {:?}, not {}",
            variable.causality,
            usage.name()
        );
    }
    Ok(variable.valueReference)
}
