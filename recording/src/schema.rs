//! Protobuf schemas of the logged channels: built from a sample type's field list (writer) and
//! parsed back from a file's `google.protobuf.FileDescriptorSet` (reader).

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, FieldDescriptorProto, FieldOptions, FileDescriptorProto, FileDescriptorSet,
};
use samples::Value;

use super::sample::Topic;

/// MCAP schema and message encoding of every channel.
pub const ENCODING: &str = "protobuf";

/// The protobuf type of one field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// `uint64`.
    U64,
    /// `double`.
    F64,
    /// packed `repeated double`.
    F64s,
    /// packed `repeated uint64`.
    U64s,
    /// `string`.
    Text,
}

impl FieldKind {
    fn of(value: &Value<'_>) -> Self {
        match value {
            Value::U64(_) => FieldKind::U64,
            Value::F64(_) => FieldKind::F64,
            Value::F64s(_) => FieldKind::F64s,
            Value::U64s(_) => FieldKind::U64s,
            Value::Text(_) => FieldKind::Text,
        }
    }
}

/// One field of a message layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldSpec {
    /// Field name (as in the sample type).
    pub name: String,
    /// Protobuf field number.
    pub number: u32,
    /// Protobuf type.
    pub kind: FieldKind,
}

/// The fields of one message type, in field-number order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MessageLayout {
    /// Fully qualified protobuf name, e.g. `ballbot.Measurement` (also the MCAP schema name).
    pub type_name: String,
    /// Fields, numbered 1, 2, ... in the sample type's declaration order.
    pub fields: Vec<FieldSpec>,
}

/// A schema in a file that this reader cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SchemaError {
    /// The schema data is not a serialized FileDescriptorSet.
    #[error("schema {schema}: not a protobuf FileDescriptorSet: {reason}")]
    NotADescriptorSet {
        /// MCAP schema name.
        schema: String,
        /// Decoder message.
        reason: String,
    },
    /// The descriptor set does not define the schema's message.
    #[error("schema {schema}: the descriptor set does not define message {schema}")]
    MessageNotFound {
        /// MCAP schema name.
        schema: String,
    },
    /// A field has a type outside the subset this project writes.
    #[error("schema {schema}: field `{field}` has unsupported type {kind} (label {label})")]
    UnsupportedField {
        /// MCAP schema name.
        schema: String,
        /// Field name.
        field: String,
        /// Protobuf type number.
        kind: i32,
        /// Protobuf label number.
        label: i32,
    },
}

impl MessageLayout {
    /// The layout of a channel's sample type, from its [`samples::Record`] field list.
    pub fn of(topic: Topic) -> Self {
        let mut fields = Vec::new();
        samples::AnySample::default_of(topic).visit(&mut |name, value| {
            let number = fields.len() as u32 + 1;
            fields.push(FieldSpec { name: name.to_owned(), number, kind: FieldKind::of(&value) });
        });
        Self { type_name: topic.type_name().to_owned(), fields }
    }

    /// `(package, message name)` of the fully qualified type name.
    fn split_name(&self) -> (&str, &str) {
        self.type_name.rsplit_once('.').unwrap_or(("", &self.type_name))
    }

    /// The self-contained `FileDescriptorSet` (one proto3 file) that describes this message.
    pub fn descriptor_set(&self) -> FileDescriptorSet {
        let (package, name) = self.split_name();
        let field = self
            .fields
            .iter()
            .map(|f| {
                let (label, kind) = match f.kind {
                    FieldKind::U64 => (Label::Optional, Type::Uint64),
                    FieldKind::F64 => (Label::Optional, Type::Double),
                    FieldKind::F64s => (Label::Repeated, Type::Double),
                    FieldKind::U64s => (Label::Repeated, Type::Uint64),
                    FieldKind::Text => (Label::Optional, Type::String),
                };
                let packed = (label == Label::Repeated)
                    .then(|| FieldOptions { packed: Some(true), ..Default::default() });
                FieldDescriptorProto {
                    name: Some(f.name.clone()),
                    number: Some(f.number as i32),
                    label: Some(label as i32),
                    r#type: Some(kind as i32),
                    json_name: Some(f.name.clone()),
                    options: packed,
                    ..Default::default()
                }
            })
            .collect();
        let file = FileDescriptorProto {
            name: Some(format!("{}.proto", self.type_name.replace('.', "/"))),
            package: (!package.is_empty()).then(|| package.to_owned()),
            message_type: vec![DescriptorProto {
                name: Some(name.to_owned()),
                field,
                ..Default::default()
            }],
            syntax: Some("proto3".to_owned()),
            ..Default::default()
        };
        FileDescriptorSet { file: vec![file] }
    }

    /// The serialized descriptor set: the MCAP schema data of the channel.
    pub fn schema_data(&self) -> Vec<u8> {
        self.descriptor_set().encode_to_vec()
    }

    /// Parses the layout of message `schema_name` from MCAP schema data (a serialized
    /// `FileDescriptorSet`), accepting the field types this project writes.
    pub fn from_schema(schema_name: &str, data: &[u8]) -> Result<Self, SchemaError> {
        let set = FileDescriptorSet::decode(data).map_err(|e| SchemaError::NotADescriptorSet {
            schema: schema_name.to_owned(),
            reason: e.to_string(),
        })?;
        let message = set
            .file
            .iter()
            .flat_map(|file| {
                let package = file.package().to_owned();
                file.message_type.iter().map(move |m| (package.clone(), m))
            })
            .find(|(package, m)| {
                let full = if package.is_empty() {
                    m.name().to_owned()
                } else {
                    format!("{package}.{}", m.name())
                };
                full == schema_name
            })
            .map(|(_, m)| m)
            .ok_or_else(|| SchemaError::MessageNotFound { schema: schema_name.to_owned() })?;
        let fields = message
            .field
            .iter()
            .map(|f| {
                let kind = match (f.label(), f.r#type()) {
                    (Label::Optional, Type::Uint64) => FieldKind::U64,
                    (Label::Optional, Type::Double) => FieldKind::F64,
                    (Label::Repeated, Type::Double) => FieldKind::F64s,
                    (Label::Repeated, Type::Uint64) => FieldKind::U64s,
                    (Label::Optional, Type::String) => FieldKind::Text,
                    _ => {
                        return Err(SchemaError::UnsupportedField {
                            schema: schema_name.to_owned(),
                            field: f.name().to_owned(),
                            kind: f.r#type.unwrap_or_default(),
                            label: f.label.unwrap_or_default(),
                        });
                    }
                };
                Ok(FieldSpec { name: f.name().to_owned(), number: f.number() as u32, kind })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { type_name: schema_name.to_owned(), fields })
    }
}
