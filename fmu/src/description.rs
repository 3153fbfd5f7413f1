//! The FMU's `modelDescription.xml` (FMI 3.0, Co-Simulation only): units, log categories, the
//! default experiment, one Float64 per entry of [`VARIABLES`] and the model structure.

use crate::variables::{Causality, VARIABLES, start_value};
use crate::{INSTANTIATION_TOKEN, INTERNAL_STEP, MODEL_IDENTIFIER};
use model::Params;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};

/// The units the variables use and their SI base units (`kg`, `m`, `s`, `rad` exponents) and
/// factor to them.
pub const UNITS: [(&str, [i8; 4], f64); 14] = [
    ("s", [0, 0, 1, 0], 1.0),
    ("m", [0, 1, 0, 0], 1.0),
    ("rad", [0, 0, 0, 1], 1.0),
    ("deg", [0, 0, 0, 1], std::f64::consts::PI / 180.0),
    ("m/s", [0, 1, -1, 0], 1.0),
    ("rad/s", [0, 0, -1, 1], 1.0),
    ("m/s2", [0, 1, -2, 0], 1.0),
    ("kg", [1, 0, 0, 0], 1.0),
    ("kg.m2", [1, 2, 0, 0], 1.0),
    ("N", [1, 1, -2, 0], 1.0),
    ("N.m", [1, 2, -2, 0], 1.0),
    ("J", [1, 2, -2, 0], 1.0),
    ("N.s/m", [1, 0, -1, 0], 1.0),
    ("N.m.s/rad", [1, 2, -1, -1], 1.0),
];

/// The log categories the FMU reports under (FMI 3.0's suggested names).
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logStatusError", "Calls that return fmi3Error: what was wrong"),
    ("logStatusWarning", "Calls that return fmi3Warning"),
    ("logEvents", "Mode changes (instantiation, initialisation, termination, reset)"),
];

/// Default experiment: 5 s in steps of the internal step.
const STOP_TIME: f64 = 5.0;

/// The model description of the plant with `params` as the robot parameters' start values.
pub fn model_description(params: &Params) -> String {
    let mut writer = Writer::new_with_indent(Vec::new(), ' ', 2);
    let result = write_description(&mut writer, params);
    // Writing into a Vec cannot fail: quick-xml's errors here are the sink's I/O errors.
    result.unwrap_or_else(|e| unreachable!("writing XML into memory failed: {e}"));
    String::from_utf8(writer.into_inner()).unwrap_or_else(|e| unreachable!("XML is UTF-8: {e}"))
}

fn write_description(w: &mut Writer<Vec<u8>>, params: &Params) -> std::io::Result<()> {
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let generation_tool = format!("ballbot {}", env!("CARGO_PKG_VERSION"));
    w.create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "3.0"),
            ("modelName", "ballbot plant"),
            (
                "description",
                "Ballbot plant: the 3D Euler-Lagrange model (Eq. 9) integrated with RK4 at a \
                 fixed step, pushes and viscous friction",
            ),
            ("instantiationToken", INSTANTIATION_TOKEN),
            ("generationTool", &generation_tool),
            ("version", env!("CARGO_PKG_VERSION")),
            ("variableNamingConvention", "flat"),
        ])
        .write_inner_content(|w| {
            write_co_simulation(w)?;
            write_units(w)?;
            write_log_categories(w)?;
            w.create_element("DefaultExperiment")
                .with_attributes([
                    ("startTime", "0"),
                    ("stopTime", &STOP_TIME.to_string()),
                    ("stepSize", &INTERNAL_STEP.to_string()),
                ])
                .write_empty()?;
            write_variables(w, params)?;
            write_structure(w)
        })?;
    Ok(())
}

fn write_co_simulation(w: &mut Writer<Vec<u8>>) -> std::io::Result<()> {
    w.create_element("CoSimulation")
        .with_attributes([
            ("modelIdentifier", MODEL_IDENTIFIER),
            ("canHandleVariableCommunicationStepSize", "true"),
            ("fixedInternalStepSize", &INTERNAL_STEP.to_string()),
            ("hasEventMode", "false"),
            ("canGetAndSetFMUState", "false"),
            ("canSerializeFMUState", "false"),
            ("providesDirectionalDerivatives", "false"),
            ("providesAdjointDerivatives", "false"),
            ("maxOutputDerivativeOrder", "0"),
            ("providesIntermediateUpdate", "false"),
            ("mightReturnEarlyFromDoStep", "false"),
            ("canReturnEarlyAfterIntermediateUpdate", "false"),
        ])
        .write_empty()?;
    Ok(())
}

fn write_units(w: &mut Writer<Vec<u8>>) -> std::io::Result<()> {
    w.create_element("UnitDefinitions").write_inner_content(|w| {
        for (name, exponents, factor) in UNITS {
            w.create_element("Unit").with_attribute(("name", name)).write_inner_content(|w| {
                let mut base = w.create_element("BaseUnit");
                let exponent_text = exponents.map(|e| e.to_string());
                for (unit, e) in ["kg", "m", "s", "rad"].iter().zip(&exponent_text) {
                    if e != "0" {
                        base = base.with_attribute((*unit, e.as_str()));
                    }
                }
                if factor != 1.0 {
                    base = base.with_attribute(("factor", factor.to_string().as_str()));
                }
                base.write_empty()?;
                Ok(())
            })?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_log_categories(w: &mut Writer<Vec<u8>>) -> std::io::Result<()> {
    w.create_element("LogCategories").write_inner_content(|w| {
        for (name, description) in LOG_CATEGORIES {
            w.create_element("Category")
                .with_attributes([("name", name), ("description", description)])
                .write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_variables(w: &mut Writer<Vec<u8>>, params: &Params) -> std::io::Result<()> {
    w.create_element("ModelVariables").write_inner_content(|w| {
        for (reference, variable) in VARIABLES.iter().enumerate() {
            let reference = reference.to_string();
            let mut element = w.create_element("Float64").with_attributes([
                ("name", variable.name),
                ("valueReference", &reference),
                ("description", variable.description),
                ("causality", variable.causality().as_str()),
                ("variability", variable.variability()),
            ]);
            if let Some(initial) = variable.initial() {
                element = element.with_attribute(("initial", initial));
            }
            element = element.with_attribute(("unit", variable.unit));
            if let Some(start) = start_value(variable, params) {
                element = element.with_attribute(("start", start.to_string().as_str()));
            }
            element.write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}

fn write_structure(w: &mut Writer<Vec<u8>>) -> std::io::Result<()> {
    w.create_element("ModelStructure").write_inner_content(|w| {
        let outputs =
            VARIABLES.iter().enumerate().filter(|(_, v)| v.causality() == Causality::Output);
        for (reference, _) in outputs.clone() {
            let reference = reference.to_string();
            w.create_element("Output")
                .with_attribute(("valueReference", reference.as_str()))
                .write_empty()?;
        }
        for (reference, _) in outputs.filter(|(_, v)| v.initial() == Some("calculated")) {
            let reference = reference.to_string();
            w.create_element("InitialUnknown")
                .with_attribute(("valueReference", reference.as_str()))
                .write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}
