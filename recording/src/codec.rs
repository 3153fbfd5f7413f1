//! Protobuf wire format of the samples, written and read generically from the field list
//! (no generated code: the schema is the [`MessageLayout`]).

use prost::bytes::{Buf, BufMut};
use prost::encoding::{self, WireType};
use samples::{Header, Value};

use super::sample::{FieldValue, Sample};
use super::schema::{FieldKind, MessageLayout};

/// A sample's simulated time cannot be a log time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("step {step}: simulated time {sim_time} s is not a finite, non-negative time")]
pub struct TimeError {
    /// Step of the sample.
    pub step: u64,
    /// The offending simulated time \[s\].
    pub sim_time: f64,
}

/// The log time of a sample: its simulated time in nanoseconds (deterministic).
pub fn sim_time_ns(header: &Header) -> Result<u64, TimeError> {
    check_sim_time(header)?;
    Ok((header.sim_time * 1e9).round() as u64)
}

/// Whether a sample's simulated time is a log time ([`sim_time_ns`] succeeds), without
/// rounding it (the lockstep checks every sample it logs; rounding is a library call here).
pub fn check_sim_time(header: &Header) -> Result<(), TimeError> {
    let ns = header.sim_time * 1e9;
    // `ns` rounds to a u64 exactly when it lies in (-0.5, 2^64); NaN fails both comparisons.
    if ns > -0.5 && ns < u64::MAX as f64 {
        Ok(())
    } else {
        Err(TimeError { step: header.step, sim_time: header.sim_time })
    }
}

/// Appends the protobuf encoding of `sample` to `buf`: field `i` (1-based, declaration order)
/// with the type given by [`MessageLayout::of`]. Every field is written, zeros included.
///
/// The writer thread encodes every logged sample, so the common fields take a short path:
/// a key or a varint below 128 is one byte (every field number here is below 16, and so are
/// most integers), and a float array is its length and its bytes, copied in one piece.
pub fn encode(sample: &Sample, buf: &mut Vec<u8>) {
    let mut tag = 0u32;
    sample.visit(&mut |_, value| {
        tag += 1;
        match value {
            Value::U64(v) => {
                put_key(tag, WireType::Varint, buf);
                put_varint(v, buf);
            }
            Value::F64(v) => {
                put_key(tag, WireType::SixtyFourBit, buf);
                buf.extend_from_slice(&v.to_le_bytes());
            }
            Value::F64s(v) => {
                put_key(tag, WireType::LengthDelimited, buf);
                put_varint(8 * v.len() as u64, buf);
                if cfg!(target_endian = "little") {
                    // The array's bytes in memory are its little-endian encoding: one copy.
                    buf.extend_from_slice(bytemuck::cast_slice(v));
                } else {
                    v.iter().for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
                }
            }
            Value::U64s(v) => encoding::uint64::encode_packed(tag, v, buf),
            Value::Text(v) => {
                put_key(tag, WireType::LengthDelimited, buf);
                put_varint(v.len() as u64, buf);
                buf.put_slice(v.as_bytes());
            }
        }
    });
}

/// Appends the key of field `tag` with `wire_type` (as [`encoding::encode_key`] does).
#[inline]
fn put_key(tag: u32, wire_type: WireType, buf: &mut Vec<u8>) {
    put_varint(u64::from((tag << 3) | wire_type as u32), buf);
}

/// Appends `value` as a varint (as [`encoding::encode_varint`] does), one byte without a call
/// when it is below 128.
#[inline]
fn put_varint(value: u64, buf: &mut Vec<u8>) {
    if value < 0x80 {
        buf.push(value as u8);
    } else {
        encoding::encode_varint(value, buf);
    }
}

/// A message that does not match its schema.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// The protobuf bytes are malformed.
    #[error("{type_name}: malformed protobuf: {reason}")]
    Malformed {
        /// Message type.
        type_name: String,
        /// What is wrong.
        reason: String,
    },
    /// A field arrived with a wire type its schema type cannot have.
    #[error("{type_name}: field `{field}` has wire type {wire_type:?}, not valid for {kind:?}")]
    WireType {
        /// Message type.
        type_name: String,
        /// Field name.
        field: String,
        /// Wire type found.
        wire_type: WireType,
        /// Field type in the schema.
        kind: FieldKind,
    },
}

/// Decodes a message of `layout` into its fields, in layout order. Fields absent from the bytes
/// take their proto3 default (0, empty, ""), unknown fields are skipped, and repeated fields
/// are accepted packed or unpacked, as the protobuf specification requires of a parser.
pub fn decode(
    layout: &MessageLayout,
    mut bytes: &[u8],
) -> Result<Vec<(String, FieldValue)>, DecodeError> {
    let malformed =
        |reason: String| DecodeError::Malformed { type_name: layout.type_name.clone(), reason };
    let mut values: Vec<FieldValue> = layout
        .fields
        .iter()
        .map(|f| match f.kind {
            FieldKind::U64 => FieldValue::U64(0),
            FieldKind::F64 => FieldValue::F64(0.0),
            FieldKind::F64s => FieldValue::F64s(Vec::new()),
            FieldKind::U64s => FieldValue::U64s(Vec::new()),
            FieldKind::Text => FieldValue::Text(String::new()),
        })
        .collect();
    let buf = &mut bytes;
    while buf.has_remaining() {
        let (tag, wire_type) = encoding::decode_key(buf).map_err(|e| malformed(e.to_string()))?;
        let Some(index) = layout.fields.iter().position(|f| f.number == tag) else {
            skip(wire_type, buf).map_err(malformed)?;
            continue;
        };
        let spec = &layout.fields[index];
        let wrong = || DecodeError::WireType {
            type_name: layout.type_name.clone(),
            field: spec.name.clone(),
            wire_type,
            kind: spec.kind,
        };
        match (&mut values[index], wire_type) {
            (FieldValue::U64(v), WireType::Varint) => {
                *v = encoding::decode_varint(buf).map_err(|e| malformed(e.to_string()))?;
            }
            (FieldValue::F64(v), WireType::SixtyFourBit) => {
                *v = read_f64(buf).map_err(malformed)?
            }
            (FieldValue::F64s(v), WireType::SixtyFourBit) => {
                v.push(read_f64(buf).map_err(malformed)?)
            }
            (FieldValue::F64s(v), WireType::LengthDelimited) => {
                let mut body = length_delimited(buf).map_err(malformed)?;
                if body.len() % 8 != 0 {
                    return Err(malformed(format!("packed `{}` is not whole doubles", spec.name)));
                }
                while body.has_remaining() {
                    v.push(body.get_f64_le());
                }
            }
            (FieldValue::U64s(v), WireType::Varint) => {
                v.push(encoding::decode_varint(buf).map_err(|e| malformed(e.to_string()))?);
            }
            (FieldValue::U64s(v), WireType::LengthDelimited) => {
                let mut body = length_delimited(buf).map_err(malformed)?;
                while body.has_remaining() {
                    v.push(
                        encoding::decode_varint(&mut body).map_err(|e| malformed(e.to_string()))?,
                    );
                }
            }
            (FieldValue::Text(v), WireType::LengthDelimited) => {
                let body = length_delimited(buf).map_err(malformed)?;
                *v = String::from_utf8(body.to_vec())
                    .map_err(|_| malformed(format!("`{}` is not UTF-8", spec.name)))?;
            }
            _ => return Err(wrong()),
        }
    }
    Ok(layout.fields.iter().map(|f| f.name.clone()).zip(values).collect())
}

fn read_f64(buf: &mut &[u8]) -> Result<f64, String> {
    if buf.remaining() < 8 {
        return Err("truncated double".to_owned());
    }
    Ok(buf.get_f64_le())
}

fn length_delimited<'a>(buf: &mut &'a [u8]) -> Result<&'a [u8], String> {
    let len = encoding::decode_varint(buf).map_err(|e| e.to_string())?;
    let len = usize::try_from(len).map_err(|_| "length out of range".to_owned())?;
    if buf.len() < len {
        return Err(format!("length {len} exceeds the {} bytes left", buf.len()));
    }
    let (body, rest) = buf.split_at(len);
    *buf = rest;
    Ok(body)
}

fn skip(wire_type: WireType, buf: &mut &[u8]) -> Result<(), String> {
    let n = match wire_type {
        WireType::Varint => {
            return encoding::decode_varint(buf).map(drop).map_err(|e| e.to_string());
        }
        WireType::SixtyFourBit => 8,
        WireType::ThirtyTwoBit => 4,
        WireType::LengthDelimited => return length_delimited(buf).map(drop),
        WireType::StartGroup | WireType::EndGroup => return Err("groups are not supported".into()),
    };
    if buf.len() < n {
        return Err("truncated field".to_owned());
    }
    buf.advance(n);
    Ok(())
}
