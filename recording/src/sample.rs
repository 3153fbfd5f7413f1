//! The logged channels, the sample of any channel ([`Sample`]) and its owned, decoded form
//! ([`Message`]) that the replay reader yields and the viewer consumes.

use samples::Value;

/// A sample of any logged channel: every bus topic is logged, each on its own channel
/// ([`Topic::log_channel`]).
pub use samples::{AnySample as Sample, Topic};

/// One field value of a [`Message`] (the owned form of [`Value`]).
#[derive(Clone, Debug, PartialEq)]
pub enum FieldValue {
    /// An unsigned integer.
    U64(u64),
    /// A float.
    F64(f64),
    /// A float array.
    F64s(Vec<f64>),
    /// An integer array.
    U64s(Vec<u64>),
    /// Text.
    Text(String),
}

impl From<Value<'_>> for FieldValue {
    fn from(value: Value<'_>) -> Self {
        match value {
            Value::U64(v) => FieldValue::U64(v),
            Value::F64(v) => FieldValue::F64(v),
            Value::F64s(v) => FieldValue::F64s(v.to_vec()),
            Value::U64s(v) => FieldValue::U64s(v.to_vec()),
            Value::Text(v) => FieldValue::Text(v.to_owned()),
        }
    }
}

/// A field that a consumer needs is missing from a message or has another type.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// The message has no field of that name.
    #[error("message on {topic} has no field `{field}`")]
    Missing {
        /// Topic of the message.
        topic: String,
        /// Field looked for.
        field: String,
    },
    /// The field exists with another type or length.
    #[error("field `{field}` of the message on {topic} is not {expected}")]
    WrongType {
        /// Topic of the message.
        topic: String,
        /// Field looked at.
        field: String,
        /// What was expected, e.g. `a double` or `5 doubles`.
        expected: String,
    },
}

/// A sample as a named field list: what the replay reader decodes from a file and what the
/// viewer consumes, live or in replay.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// MCAP topic, e.g. `/truth`.
    pub topic: String,
    /// Log time \[ns\] (the simulated time).
    pub log_time_ns: u64,
    /// Fields in declaration order (header first: `step`, `sim_time`, `sender`).
    pub fields: Vec<(String, FieldValue)>,
}

impl Message {
    /// The message form of a live sample (log time = its simulated time).
    pub fn from_sample(sample: &Sample) -> Result<Self, crate::codec::TimeError> {
        let mut fields = Vec::new();
        sample.visit(&mut |name, value| fields.push((name.to_owned(), value.into())));
        Ok(Self {
            topic: sample.log_channel().to_owned(),
            log_time_ns: crate::codec::sim_time_ns(sample.header())?,
            fields,
        })
    }

    /// The channel of this message, if it is one of ours.
    pub fn channel(&self) -> Option<Topic> {
        Topic::from_log_channel(&self.topic)
    }

    /// The field called `name`.
    pub fn get(&self, name: &str) -> Result<&FieldValue, FieldError> {
        self.fields.iter().find(|(n, _)| n == name).map(|(_, v)| v).ok_or_else(|| {
            FieldError::Missing { topic: self.topic.clone(), field: name.to_owned() }
        })
    }

    fn wrong_type(&self, name: &str, expected: impl Into<String>) -> FieldError {
        FieldError::WrongType {
            topic: self.topic.clone(),
            field: name.to_owned(),
            expected: expected.into(),
        }
    }

    /// The `f64` field called `name`.
    pub fn f64(&self, name: &str) -> Result<f64, FieldError> {
        match self.get(name)? {
            FieldValue::F64(v) => Ok(*v),
            _ => Err(self.wrong_type(name, "a double")),
        }
    }

    /// The `u64` field called `name`.
    pub fn u64(&self, name: &str) -> Result<u64, FieldError> {
        match self.get(name)? {
            FieldValue::U64(v) => Ok(*v),
            _ => Err(self.wrong_type(name, "an unsigned integer")),
        }
    }

    /// The text field called `name`.
    pub fn text(&self, name: &str) -> Result<&str, FieldError> {
        match self.get(name)? {
            FieldValue::Text(v) => Ok(v),
            _ => Err(self.wrong_type(name, "text")),
        }
    }

    /// The float-array field called `name`, which must have exactly `N` elements.
    pub fn f64s<const N: usize>(&self, name: &str) -> Result<[f64; N], FieldError> {
        match self.get(name)? {
            FieldValue::F64s(v) => {
                v.as_slice().try_into().map_err(|_| self.wrong_type(name, format!("{N} doubles")))
            }
            _ => Err(self.wrong_type(name, format!("{N} doubles"))),
        }
    }

    /// The integer-array field called `name`, which must have exactly `N` elements.
    pub fn u64s<const N: usize>(&self, name: &str) -> Result<[u64; N], FieldError> {
        match self.get(name)? {
            FieldValue::U64s(v) => v
                .as_slice()
                .try_into()
                .map_err(|_| self.wrong_type(name, format!("{N} unsigned integers"))),
            _ => Err(self.wrong_type(name, format!("{N} unsigned integers"))),
        }
    }

    /// The lockstep step (header field `step`).
    pub fn step(&self) -> Result<u64, FieldError> {
        self.u64("step")
    }

    /// The simulated time \[s\] (header field `sim_time`).
    pub fn sim_time(&self) -> Result<f64, FieldError> {
        self.f64("sim_time")
    }
}
