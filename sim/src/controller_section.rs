//! The scenario's `[controller]` table: the keys of [`ControllerConfig`], `exec`, `fmu` and
//! `remote`, in one table.
//!
//! `#[serde(flatten)]` would read the table into a buffer first, so that an unknown key passes
//! (`deny_unknown_fields` has no effect under `flatten`) and an error inside a sub-table points
//! at the table instead of at the mistake. Here the table is read key by key from the TOML
//! deserializer itself: `exec`, `fmu` and `remote` are taken aside, every other key goes to
//! [`ControllerConfig`]'s own deserializer, so a typo is refused at its line and column, naming the keys there are.

use crate::scenario::{ControllerSpec, ExecSpec};
use controller::ControllerConfig;
use plant::FmuConfig;
use plant::fmu_config::FmuField;
use serde::de::{self, DeserializeSeed, Deserializer, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The `[controller]` table: the settings of the built-in laws (also those of the supervisor's
/// fallback) and, with `exec`, an external controller process as the run's first controller.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ControllerSection {
    /// Settings of the built-in laws; `law` is the run's first controller unless `exec` is set.
    #[serde(flatten)]
    pub config: ControllerConfig,
    /// An external controller's command line (program and arguments), started with the
    /// working directory of `ballbot run`; it speaks the controller protocol (crate
    /// `protocol`, Python package `ballbot`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exec: Option<Vec<String>>,
    /// A controller FMU (`fmu = "path.fmu"` or a `[controller.fmu]` table, see
    /// [`crate::fmu_controller`]), stepped in its own controller process.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fmu: Option<FmuConfig>,
    /// `remote = true`: the run's first controller is the first remote one that joins
    /// `ballbot run --listen <locator>` (the run waits for it up to the start-up deadline).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub remote: bool,
}

impl ControllerSection {
    /// The run's first controller.
    pub fn first(&self) -> ControllerSpec {
        match (&self.exec, &self.fmu) {
            (Some(argv), _) => ControllerSpec::Exec(ExecSpec { argv: argv.clone(), cwd: None }),
            (None, Some(fmu)) => ControllerSpec::Fmu(fmu.clone()),
            (None, None) => ControllerSpec::Law(self.config.law),
        }
    }
}

/// The keys of the table that are not [`ControllerConfig`]'s.
const EXEC: &str = "exec";
const FMU: &str = "fmu";
const REMOTE: &str = "remote";

impl<'de> Deserialize<'de> for ControllerSection {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(SectionVisitor)
    }
}

/// Reads the table: [`ControllerConfig`] from every key but `exec`, `fmu` and `remote`.
struct SectionVisitor;

impl<'de> Visitor<'de> for SectionVisitor {
    type Value = ControllerSection;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the [controller] table")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ControllerSection, A::Error> {
        let mut own = Own::default();
        let config = ControllerConfig::deserialize(WithoutExec { map, own: &mut own })?;
        let fmu = own.fmu.map(|f| f.0);
        Ok(ControllerSection { config, exec: own.exec, fmu, remote: own.remote.unwrap_or(false) })
    }
}

/// The values of `exec`, `fmu` and `remote`.
#[derive(Default)]
struct Own {
    exec: Option<Vec<String>>,
    fmu: Option<FmuField>,
    remote: Option<bool>,
}

/// The table as [`ControllerConfig`] sees it: a map without `exec`, `fmu` and `remote`, which go to
/// [`Own`].
struct WithoutExec<'a, A> {
    map: A,
    own: &'a mut Own,
}

impl<'de, A: MapAccess<'de>> Deserializer<'de> for WithoutExec<'_, A> {
    type Error = A::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, A::Error> {
        visitor.visit_map(Filtered { map: self.map, own: self.own, fields: &[] })
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, A::Error> {
        visitor.visit_map(Filtered { map: self.map, own: self.own, fields })
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// The entries of the table, `exec`, `fmu` and `remote` taken aside.
struct Filtered<'a, A> {
    map: A,
    own: &'a mut Own,
    /// [`ControllerConfig`]'s keys, for the message on an unknown one.
    fields: &'static [&'static str],
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for Filtered<'_, A> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        let mut seed = seed;
        loop {
            match self.map.next_key_seed(KeySeed { seed, fields: self.fields })? {
                None => return Ok(None),
                Some(Key::Config(key)) => return Ok(Some(key)),
                Some(Key::Exec(unused)) => {
                    self.own.exec = Some(self.map.next_value()?);
                    seed = unused;
                }
                Some(Key::Fmu(unused)) => {
                    self.own.fmu = Some(self.map.next_value()?);
                    seed = unused;
                }
                Some(Key::Remote(unused)) => {
                    self.own.remote = Some(self.map.next_value()?);
                    seed = unused;
                }
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.map.next_value_seed(seed)
    }
}

/// A key of the table: one of [`ControllerConfig`]'s, or `exec`, `fmu` or `remote` (with the
/// seed it did not use).
enum Key<K, V> {
    Config(V),
    Exec(K),
    Fmu(K),
    Remote(K),
}

/// Reads a key inside the TOML deserializer's own key, so that an error about it carries the
/// key's line and column.
struct KeySeed<K> {
    seed: K,
    fields: &'static [&'static str],
}

impl<'de, K: DeserializeSeed<'de>> DeserializeSeed<'de> for KeySeed<K> {
    type Value = Key<K, K::Value>;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_str(self)
    }
}

impl<'de, K: DeserializeSeed<'de>> Visitor<'de> for KeySeed<K> {
    type Value = Key<K, K::Value>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a key of [controller]")
    }

    fn visit_str<E: de::Error>(self, key: &str) -> Result<Self::Value, E> {
        if key == EXEC {
            return Ok(Key::Exec(self.seed));
        }
        if key == FMU {
            return Ok(Key::Fmu(self.seed));
        }
        if key == REMOTE {
            return Ok(Key::Remote(self.seed));
        }
        if !self.fields.is_empty() && !self.fields.contains(&key) {
            let expected: Vec<String> = self
                .fields
                .iter()
                .chain([&EXEC, &FMU, &REMOTE])
                .map(|f| format!("`{f}`"))
                .collect();
            return Err(E::custom(format!(
                "unknown field `{key}`, expected one of {}",
                expected.join(", ")
            )));
        }
        self.seed.deserialize(key.into_deserializer()).map(Key::Config)
    }
}

#[cfg(test)]
mod tests {
    use super::ControllerSection;
    use controller::Law;

    fn parse(text: &str) -> Result<ControllerSection, toml::de::Error> {
        #[derive(serde::Deserialize)]
        struct Doc {
            controller: ControllerSection,
        }
        toml::from_str::<Doc>(text).map(|d| d.controller)
    }

    #[test]
    fn exec_and_the_config_keys_are_read_in_any_order() {
        let section = parse(
            "[controller]\nexec = [\"python3\", \"c.py\"]\nlaw = \"pd-eso\"\ntheta_max = 0.2\n\
             [controller.pd]\nkp1 = 2.0\n",
        )
        .unwrap();
        assert_eq!(section.exec, Some(vec!["python3".to_owned(), "c.py".to_owned()]));
        assert_eq!(section.config.law, Law::PdEso);
        assert_eq!(section.config.theta_max, 0.2);
        assert_eq!(section.config.pd.kp1, 2.0);
        let plain = parse("[controller]\nlaw = \"lqr-3d\"\n").unwrap();
        assert_eq!((plain.exec, plain.config.law, plain.remote), (None, Law::Lqr3d, false));
    }

    #[test]
    fn remote_is_read_beside_the_config_keys() {
        let section = parse("[controller]\nremote = true\nlaw = \"pd-eso\"\n").unwrap();
        assert!(section.remote);
        assert_eq!(section.config.law, Law::PdEso);
        let err = parse("[controller]\nremote = 1\n").unwrap_err();
        assert!(err.message().contains("expected a boolean"), "{}", err.message());
    }

    #[test]
    fn an_unknown_key_is_refused_at_its_span_naming_every_key() {
        let text = "[controller]\nlaw = \"pd-eso\"\nthta_max = 0.1\n";
        let err = parse(text).unwrap_err();
        assert_eq!(&text[err.span().unwrap()], "thta_max");
        assert!(err.message().starts_with("unknown field `thta_max`, expected one of `law`"));
        assert!(err.message().ends_with("`yaw`, `exec`, `fmu`, `remote`"), "{}", err.message());
    }

    #[test]
    fn fmu_is_a_path_or_a_table_beside_the_config_keys() {
        let short = parse("[controller]\nfmu = \"c.fmu\"\nlaw = \"pd-eso\"\n").unwrap();
        assert_eq!(short.fmu.unwrap().path.to_str(), Some("c.fmu"));
        assert_eq!(short.config.law, Law::PdEso);
        let table = parse(
            "[controller]\ntheta_max = 0.2\n[controller.fmu]\npath = \"d.fmu\"\n\
             [controller.fmu.map]\n\"u.roll\" = \"phi_x\"\n[controller.fmu.parameters]\nk = 2.0\n",
        )
        .unwrap();
        let fmu = table.fmu.unwrap();
        assert_eq!((fmu.variable_of("phi_x").as_str(), fmu.parameters["k"]), ("u.roll", 2.0));
        assert_eq!(table.config.theta_max, 0.2);
    }
}
