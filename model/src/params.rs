//! Physical parameters of the ballbot (paper Table 1), loadable from TOML and validated.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The robot's physical parameters (paper Table 1). Units are SI; angles in degrees.
///
/// Every field has the paper's value as its default, so a TOML file only needs to name what differs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Mass of body and omniwheels `m_a` \[kg\].
    pub m_a: f64,
    /// Body inertia about its own x axis `J_ax` \[kg m^2\].
    pub j_ax: f64,
    /// Body inertia about its own y axis `J_ay` \[kg m^2\].
    pub j_ay: f64,
    /// Body inertia about its own z axis `J_az` \[kg m^2\].
    pub j_az: f64,
    /// Ball mass `m_b` \[kg\].
    pub m_b: f64,
    /// Ball inertia `J_b` \[kg m^2\].
    pub j_b: f64,
    /// Ball radius `r_b` \[m\].
    pub r_b: f64,
    /// Omniwheel inertia about its axle `J_w` \[kg m^2\].
    pub j_w: f64,
    /// Omniwheel radius `r_w` \[m\].
    pub r_w: f64,
    /// Distance from the ball centre to the body's centre of mass `l` \[m\].
    pub l: f64,
    /// Zenith angle of the omniwheels' contact points `alpha` \[deg\].
    pub alpha_deg: f64,
    /// Azimuth between consecutive motors `beta` \[deg\].
    pub beta_deg: f64,
    /// Gravitational acceleration `g` \[m/s^2\].
    pub g: f64,
}

impl Params {
    /// The fields in declaration order (`m_a`, `j_ax`, ..., `g`), as a sample carries them.
    pub fn to_array(&self) -> [f64; 13] {
        [
            self.m_a,
            self.j_ax,
            self.j_ay,
            self.j_az,
            self.m_b,
            self.j_b,
            self.r_b,
            self.j_w,
            self.r_w,
            self.l,
            self.alpha_deg,
            self.beta_deg,
            self.g,
        ]
    }

    /// The parameters of [`Params::to_array`]'s order (not validated).
    pub fn from_array(v: [f64; 13]) -> Self {
        let [m_a, j_ax, j_ay, j_az, m_b, j_b, r_b, j_w, r_w, l, alpha_deg, beta_deg, g] = v;
        Self { m_a, j_ax, j_ay, j_az, m_b, j_b, r_b, j_w, r_w, l, alpha_deg, beta_deg, g }
    }
}

impl Default for Params {
    fn default() -> Self {
        Self {
            m_a: 4.59,
            j_ax: 0.2,
            j_ay: 0.2,
            j_az: 0.06,
            m_b: 0.62,
            j_b: 0.006,
            r_b: 0.12,
            j_w: 0.0002,
            r_w: 0.05,
            l: 0.5,
            alpha_deg: 45.0,
            beta_deg: 120.0,
            g: 9.81,
        }
    }
}

/// Why a parameter set was rejected: the field, its value and the rule it breaks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// The TOML text could not be parsed into [`Params`] (syntax, unknown field, wrong type).
    #[error("{0}")]
    Parse(String),
    /// A field holds a physically impossible value.
    #[error("parameter `{field}` = {value} is invalid: {rule}")]
    Invalid {
        /// Name of the offending field, as spelled in the TOML file.
        field: &'static str,
        /// The value found.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
}

impl Params {
    /// The names of the geometry and environment parameters: what is fixed by how the robot is
    /// built and where it runs. Every other parameter is a mass property
    /// ([`Self::mass_properties_mut`]); a test checks that each field is one or the other.
    pub const GEOMETRY: [&'static str; 6] = ["r_b", "r_w", "l", "alpha_deg", "beta_deg", "g"];

    /// The masses and inertias of Table 1 by name, in declaration order: what a robustness
    /// sweep varies.
    pub fn mass_properties_mut(&mut self) -> [(&'static str, &mut f64); 7] {
        [
            ("m_a", &mut self.m_a),
            ("j_ax", &mut self.j_ax),
            ("j_ay", &mut self.j_ay),
            ("j_az", &mut self.j_az),
            ("m_b", &mut self.m_b),
            ("j_b", &mut self.j_b),
            ("j_w", &mut self.j_w),
        ]
    }

    /// Parses and validates parameters from TOML text (missing fields take Table 1's values).
    pub fn from_toml_str(text: &str) -> Result<Self, ParamsError> {
        let params: Params = toml::from_str(text).map_err(|e| ParamsError::Parse(e.to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// Checks that every value is finite and physically possible.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let positive = [
            ("m_a", self.m_a),
            ("j_ax", self.j_ax),
            ("j_ay", self.j_ay),
            ("j_az", self.j_az),
            ("m_b", self.m_b),
            ("j_b", self.j_b),
            ("r_b", self.r_b),
            ("j_w", self.j_w),
            ("r_w", self.r_w),
            ("l", self.l),
            ("g", self.g),
        ];
        for (field, value) in positive {
            if !value.is_finite() || value <= 0.0 {
                return Err(ParamsError::Invalid { field, value, rule: "must be finite and > 0" });
            }
        }
        if !(self.alpha_deg > 0.0 && self.alpha_deg < 90.0) {
            return Err(ParamsError::Invalid {
                field: "alpha_deg",
                value: self.alpha_deg,
                rule: "zenith angle must lie in (0, 90) degrees",
            });
        }
        if !(self.beta_deg > 0.0 && self.beta_deg < 180.0) {
            return Err(ParamsError::Invalid {
                field: "beta_deg",
                value: self.beta_deg,
                rule: "azimuth between motors must lie in (0, 180) degrees",
            });
        }
        // A solid ball of radius r_b and mass m_b has J = 2/5 m r^2; a thin shell 2/3 m r^2.
        // Nothing real exceeds the thin shell: all mass at the radius.
        if self.j_b > self.m_b * self.r_b * self.r_b {
            return Err(ParamsError::Invalid {
                field: "j_b",
                value: self.j_b,
                rule: "ball inertia exceeds m_b * r_b^2 (more than all mass on the surface)",
            });
        }
        if self.r_w >= self.r_b * 2.0 {
            return Err(ParamsError::Invalid {
                field: "r_w",
                value: self.r_w,
                rule: "omniwheel radius must be smaller than the ball's diameter",
            });
        }
        Ok(())
    }

    /// Zenith angle in radians.
    pub fn alpha(&self) -> f64 {
        self.alpha_deg.to_radians()
    }

    /// Motor azimuth spacing in radians.
    pub fn beta(&self) -> f64 {
        self.beta_deg.to_radians()
    }
}

impl fmt::Display for Params {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", toml::to_string(self).map_err(|_| fmt::Error)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_a_mass_property_or_geometry() {
        let table = toml::Table::try_from(Params::default()).expect("params as a table");
        let mut fields: Vec<&str> = table.keys().map(String::as_str).collect();
        let mut classified: Vec<&str> =
            Params::default().mass_properties_mut().iter().map(|(n, _)| *n).collect();
        classified.extend(Params::GEOMETRY);
        fields.sort_unstable();
        classified.sort_unstable();
        assert_eq!(fields, classified, "a new parameter must be classified");
    }

    #[test]
    fn defaults_are_table_1_and_valid() {
        let p = Params::default();
        assert_eq!(p.m_a, 4.59);
        assert_eq!(p.l, 0.5);
        p.validate().unwrap();
    }

    #[test]
    fn the_array_form_round_trips_every_field() {
        let p = Params { m_a: 5.0, beta_deg: 119.0, g: 9.8, ..Params::default() };
        assert_eq!(Params::from_array(p.to_array()), p);
        assert_eq!(p.to_array()[0], 5.0);
        assert_eq!(p.to_array()[12], 9.8);
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let p = Params::from_toml_str("m_a = 5.0\n").unwrap();
        assert_eq!(p.m_a, 5.0);
        assert_eq!(p.r_b, 0.12);
    }

    fn rejected_field(text: &str) -> String {
        match Params::from_toml_str(text) {
            Err(e) => e.to_string(),
            Ok(p) => panic!("accepted {p:?}"),
        }
    }

    #[test]
    fn bad_values_are_rejected_with_the_field_named() {
        for (text, field) in [
            ("m_a = -1.0", "m_a"),
            ("j_ax = 0.0", "j_ax"),
            ("r_b = 0.0", "r_b"),
            ("l = -0.5", "l"),
            ("alpha_deg = 90.0", "alpha_deg"),
            ("alpha_deg = 0.0", "alpha_deg"),
            ("beta_deg = 200.0", "beta_deg"),
            ("g = nan", "g"),
            ("j_b = 1.0", "j_b"),
        ] {
            let msg = rejected_field(text);
            assert!(msg.contains(&format!("`{field}`")), "{text}: {msg}");
        }
    }

    #[test]
    fn syntax_errors_and_unknown_fields_are_reported() {
        let msg = rejected_field("m_a = ");
        assert!(msg.contains("line 1"), "{msg}");
        let msg = rejected_field("mass = 3.0");
        assert!(msg.contains("mass"), "{msg}");
    }
}
