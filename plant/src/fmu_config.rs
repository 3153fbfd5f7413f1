//! `[plant] fmu`: an FMI 3.0 Co-Simulation FMU that the plant process steps instead of the
//! built-in plant.
//!
//! ```toml
//! [plant]
//! fmu = "plant.fmu"                 # the FMU alone, every variable under its default name
//!
//! [plant.fmu]                       # or: the FMU with a map and parameters
//! path = "plant.fmu"
//! [plant.fmu.map]                   # FMU variable name = the plant's signal
//! "body.roll" = "phi_x"
//! [plant.fmu.parameters]            # FMU parameter = value, set before initialisation
//! m_a = 5.0
//! ```
//!
//! TOML cannot give `fmu` a string value and a `[plant.fmu.map]` sub-table at once, so the
//! path goes to `path` when there is a map or parameters.

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

/// The plant's signals, as the exported plant FMU names its variables: wheel torques `tau_i`
/// (inputs of Eq. 9), the push force (inputs), the state `[q, q']` (outputs) and the energy
/// (output). A map entry names one of these.
pub const PLANT_INPUTS: [&str; 6] = ["tau_1", "tau_2", "tau_3", "push_x", "push_y", "push_z"];

/// The plant's output signals: the state `[x, y, phi_x, phi_y, phi_z, dx, ..., dphi_z]` and
/// the energy.
pub const PLANT_OUTPUTS: [&str; 11] =
    ["x", "y", "phi_x", "phi_y", "phi_z", "dx", "dy", "dphi_x", "dphi_y", "dphi_z", "energy"];

/// An FMU plant: the file, the map from its variable names to the plant's signals, and values
/// for its parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuConfig {
    /// The `.fmu` file (relative to the working directory of `ballbot run`).
    pub path: PathBuf,
    /// FMU variable name -> plant signal ([`PLANT_INPUTS`], [`PLANT_OUTPUTS`]); a signal not
    /// named here is the FMU's variable of the signal's own name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub map: BTreeMap<String, String>,
    /// FMU parameter name -> value, set before `fmi3EnterInitializationMode`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, f64>,
}

impl FmuConfig {
    /// The FMU's variable for each plant signal: the map's entries, else the signal's name.
    pub fn variable_of(&self, signal: &str) -> String {
        self.map
            .iter()
            .find(|(_, s)| s.as_str() == signal)
            .map_or_else(|| signal.to_owned(), |(name, _)| name.clone())
    }

    /// Checks the FMU of the scenario's `field` (`plant.fmu`, `controller.fmu`, ...): that the
    /// map names signals of the component (`inputs`, `outputs`), each once, and that the
    /// parameters are finite.
    pub fn validate(&self, field: &str, inputs: &[&str], outputs: &[&str]) -> Result<(), String> {
        if self.path.as_os_str().is_empty() {
            return Err(format!("{field} needs the path of the .fmu file"));
        }
        let mut seen: Vec<&str> = Vec::new();
        for (name, signal) in &self.map {
            if !inputs.contains(&signal.as_str()) && !outputs.contains(&signal.as_str()) {
                return Err(format!(
                    "{field}.map.\"{name}\" = \"{signal}\" is not a signal of the component \
                     (inputs {}; outputs {})",
                    inputs.join(", "),
                    outputs.join(", ")
                ));
            }
            if seen.contains(&signal.as_str()) {
                return Err(format!("{field}.map names two FMU variables for `{signal}`"));
            }
            seen.push(signal);
        }
        if let Some((name, value)) = self.parameters.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("{field}.parameters.{name} = {value} must be finite"));
        }
        Ok(())
    }
}

/// `fmu = "path.fmu"` or a `[plant.fmu]` table (also `[controller] fmu`, `[[events]] fmu`).
pub fn deserialize_fmu<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<FmuConfig>, D::Error> {
    FmuField::deserialize(deserializer).map(|f| Some(f.0))
}

/// An `fmu` value read as [`deserialize_fmu`] reads it: a path or a table.
#[derive(Clone, Debug, PartialEq)]
pub struct FmuField(pub FmuConfig);

impl<'de> Deserialize<'de> for FmuField {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(FmuVisitor).map(FmuField)
    }
}

struct FmuVisitor;

impl<'de> Visitor<'de> for FmuVisitor {
    type Value = FmuConfig;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the path of an .fmu file, or a table with `path`, `map`, `parameters`")
    }

    fn visit_str<E: de::Error>(self, path: &str) -> Result<FmuConfig, E> {
        Ok(FmuConfig { path: PathBuf::from(path), ..FmuConfig::default() })
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<FmuConfig, A::Error> {
        FmuConfig::deserialize(de::value::MapAccessDeserializer::new(map))
    }
}

#[cfg(test)]
mod tests {
    use super::{PLANT_INPUTS, PLANT_OUTPUTS};
    use crate::PlantConfig;

    fn parse(text: &str) -> Result<PlantConfig, String> {
        #[derive(serde::Deserialize)]
        struct Doc {
            plant: PlantConfig,
        }
        toml::from_str::<Doc>(text).map(|d| d.plant).map_err(|e| e.to_string())
    }

    #[test]
    fn a_path_alone_or_a_table_with_map_and_parameters() {
        let short = parse("[plant]\nfmu = \"p.fmu\"\n").unwrap().fmu.unwrap();
        assert_eq!(short.path.to_str(), Some("p.fmu"));
        assert_eq!(short.variable_of("phi_x"), "phi_x");
        let table = parse(
            "[plant.fmu]\npath = \"q.fmu\"\n[plant.fmu.map]\n\"body.roll\" = \"phi_x\"\n\
             [plant.fmu.parameters]\nm_a = 5.0\n",
        )
        .unwrap()
        .fmu
        .unwrap();
        assert_eq!(table.variable_of("phi_x"), "body.roll");
        assert_eq!(table.variable_of("phi_y"), "phi_y");
        assert_eq!(table.parameters["m_a"], 5.0);
        table.validate("plant.fmu", &PLANT_INPUTS, &PLANT_OUTPUTS).unwrap();
    }

    #[test]
    fn unknown_keys_and_signals_are_refused() {
        let err = parse("[plant.fmu]\npath = \"q.fmu\"\nmapp = {}\n").unwrap_err();
        assert!(err.contains("unknown field `mapp`"), "{err}");
        let config = parse("[plant.fmu]\npath = \"q.fmu\"\nmap = { a = \"tilt\" }\n").unwrap();
        let err =
            config.fmu.unwrap().validate("plant.fmu", &PLANT_INPUTS, &PLANT_OUTPUTS).unwrap_err();
        assert!(err.contains("plant.fmu.map.\"a\" = \"tilt\" is not a signal"), "{err}");
    }
}
