//! `ballbot fmu info X.fmu`: what an FMI 3.0 FMU declares in its `modelDescription.xml`
//! (version, model, interfaces, default experiment, variables) and the platforms it has
//! binaries for. Anything that is not an FMI 3.0 FMU is refused with the reason.

use anyhow::{Context, Result, bail};
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Arguments of `ballbot fmu info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// The FMU file.
    pub fmu: PathBuf,
}

/// An XML element's attributes, in document order.
type Attributes = Vec<(String, String)>;

/// What an FMU declares.
#[derive(Debug, Default)]
pub struct Declaration {
    /// Attributes of `fmiModelDescription`.
    pub model: Attributes,
    /// `ModelExchange`, `CoSimulation`, `ScheduledExecution`, each with its attributes.
    pub interfaces: Vec<(String, Attributes)>,
    /// Attributes of `DefaultExperiment`, if any.
    pub default_experiment: Option<Attributes>,
    /// Each variable: its type (the element's name) and attributes.
    pub variables: Vec<(String, Attributes)>,
    /// Platform tuples under `binaries/`.
    pub platforms: Vec<String>,
}

fn attribute<'a>(attributes: &'a Attributes, name: &str) -> Option<&'a str> {
    attributes.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
}

fn attributes_of(element: &BytesStart, fmu: &Path) -> Result<Attributes> {
    element
        .attributes()
        .map(|a| {
            let a =
                a.with_context(|| format!("{}: malformed modelDescription.xml", fmu.display()))?;
            let value = a
                .normalized_value(XmlVersion::Implicit1_0)
                .with_context(|| format!("{}: malformed modelDescription.xml", fmu.display()))?;
            Ok((a.key.as_ref().to_owned(), value.into_owned()))
        })
        .collect()
}

/// Parses a model description, refusing one that is not FMI 3.0.
fn parse_description(xml: &str, fmu: &Path) -> Result<Declaration> {
    let mut reader = Reader::from_str(xml);
    let mut declaration = Declaration::default();
    let mut path: Vec<String> = Vec::new();
    loop {
        let event = reader.read_event().with_context(|| {
            format!(
                "{}: modelDescription.xml is not well-formed XML (at byte {})",
                fmu.display(),
                reader.buffer_position()
            )
        })?;
        let (element, empty) = match &event {
            Event::Start(e) => (e, false),
            Event::Empty(e) => (e, true),
            Event::End(_) => {
                path.pop();
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = element.name().as_ref().to_owned();
        let parent = path.last().map(String::as_str);
        match (parent, name.as_str()) {
            (None, "fmiModelDescription") => declaration.model = attributes_of(element, fmu)?,
            (None, other) => bail!(
                "{}: modelDescription.xml's root is <{other}>, not <fmiModelDescription>",
                fmu.display()
            ),
            (
                Some("fmiModelDescription"),
                "ModelExchange" | "CoSimulation" | "ScheduledExecution",
            ) => {
                declaration.interfaces.push((name.clone(), attributes_of(element, fmu)?));
            }
            (Some("fmiModelDescription"), "DefaultExperiment") => {
                declaration.default_experiment = Some(attributes_of(element, fmu)?);
            }
            (Some("ModelVariables"), _) => {
                declaration.variables.push((name.clone(), attributes_of(element, fmu)?));
            }
            _ => {}
        }
        if !empty {
            path.push(name);
        }
    }
    let version = attribute(&declaration.model, "fmiVersion").unwrap_or("");
    if version.is_empty() {
        bail!("{}: modelDescription.xml has no fmiVersion", fmu.display());
    }
    if !version.starts_with("3.") {
        bail!(
            "{} is an FMI {version} FMU (fmiVersion=\"{version}\"); ballbot reads FMI 3.0 FMUs",
            fmu.display()
        );
    }
    Ok(declaration)
}

/// Reads what the FMU at `fmu` declares.
pub fn read(fmu: &Path) -> Result<Declaration> {
    let file =
        std::fs::File::open(fmu).with_context(|| format!("cannot open {}", fmu.display()))?;
    let mut archive = zip::ZipArchive::new(file)
        .with_context(|| format!("{} is not an FMU: not a zip archive", fmu.display()))?;
    let mut xml = String::new();
    archive
        .by_name("modelDescription.xml")
        .with_context(|| format!("{} is not an FMU: no modelDescription.xml in it", fmu.display()))?
        .read_to_string(&mut xml)
        .with_context(|| format!("{}: cannot read modelDescription.xml as UTF-8", fmu.display()))?;
    let mut declaration = parse_description(&xml, fmu)?;
    let mut platforms: Vec<String> = archive
        .file_names()
        .filter_map(|n| {
            let n = n.ok()?;
            n.strip_prefix("binaries/")?.split_once('/').map(|(p, _)| p.to_owned())
        })
        .filter(|p| !p.is_empty())
        .collect();
    platforms.sort_unstable();
    platforms.dedup();
    declaration.platforms = platforms;
    Ok(declaration)
}

/// `name=value` pairs, space-separated.
fn pairs(attributes: &Attributes, skip: &[&str]) -> String {
    let shown = attributes.iter().filter(|(n, _)| !skip.contains(&n.as_str()));
    shown.map(|(n, v)| format!("{n}={v}")).collect::<Vec<_>>().join(" ")
}

/// The text `ballbot fmu info` prints.
pub fn render(declaration: &Declaration, fmu: &Path) -> String {
    let model = &declaration.model;
    let get = |name| attribute(model, name).unwrap_or("-");
    let mut out =
        format!("{}: FMI {} model {:?}\n", fmu.display(), get("fmiVersion"), get("modelName"));
    for key in ["description", "generationTool", "instantiationToken", "version"] {
        if let Some(value) = attribute(model, key) {
            out += &format!("  {key}: {value}\n");
        }
    }
    for (interface, attributes) in &declaration.interfaces {
        out += &format!("  {interface}: {}\n", pairs(attributes, &[]));
    }
    let platforms = if declaration.platforms.is_empty() {
        "none".to_owned()
    } else {
        declaration.platforms.join(", ")
    };
    out += &format!("  binaries: {platforms}\n");
    if let Some(experiment) = &declaration.default_experiment {
        out += &format!("  default experiment: {}\n", pairs(experiment, &[]));
    }
    out += &format!("  variables ({}):\n", declaration.variables.len());
    let columns =
        ["name", "valueReference", "causality", "variability", "initial", "start", "unit"];
    let mut rows: Vec<Vec<String>> = vec![
        std::iter::once("type").chain(columns).chain(["description"]).map(str::to_owned).collect(),
    ];
    for (kind, attributes) in &declaration.variables {
        let mut row = vec![kind.clone()];
        row.extend(columns.iter().map(|c| attribute(attributes, c).unwrap_or("-").to_owned()));
        row.push(attribute(attributes, "description").unwrap_or("").to_owned());
        rows.push(row);
    }
    let widths: Vec<usize> = (0..rows[0].len())
        .map(|i| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0))
        .collect();
    for row in &rows {
        let cells: Vec<String> =
            row.iter().zip(&widths).map(|(cell, w)| format!("{cell:<w$}")).collect();
        out += &format!("    {}\n", cells.join("  ").trim_end());
    }
    out
}

/// Runs `ballbot fmu info`.
pub fn run(args: &InfoArgs) -> Result<()> {
    let declaration = read(&args.fmu)?;
    print!("{}", render(&declaration, &args.fmu));
    Ok(())
}
