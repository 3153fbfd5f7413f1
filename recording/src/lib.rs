//! The run log: every sample of every service and every event in one MCAP file per run, and the
//! reader that replays it.
//!
//! # Format
//!
//! One channel per service (topic = service name, see [`Topic`]): `/tick`, `/measurement`,
//! `/truth`, `/estimate`, `/reference`, `/command`, `/event`; the channels whose content depends
//! on the wall clock end in `/wall`: the timings (`/timing/wall`, and the planner's replanning
//! cycles' `/timing/planner/wall`), the events of that kind
//! (`/event/wall`, see `samples::EventKind::is_wall_clock`), and the controller handshake
//! (`/join/wall`, `/admission/wall`). Each channel has a
//! self-describing schema: encoding `protobuf`, schema data a serialized
//! `google.protobuf.FileDescriptorSet` built from the sample's [`samples::Record`] field
//! list (U64 -> `uint64`, F64 -> `double`, F64s -> packed `repeated double`, U64s -> packed
//! `repeated uint64`, Text -> `string`; field numbers 1, 2, ... in declaration order), so any
//! protobuf-aware MCAP reader decodes it without this project's code. Log time and publish time
//! are the simulated time in nanoseconds, so the samples are bit-identical between runs. The file
//! is chunked (about 256 KiB per chunk), uncompressed unless zstd is asked for
//! ([`writer::ChunkCompression`]), without chunk CRCs but with the data section's CRC over
//! every chunk byte ([`data_crc`]), and its first record is a metadata record `ballbot` with the
//! scenario text and the software version. Channels derived from the samples on the writer
//! thread may sit beside ours ([`derived`]: a run writes Foxglove's `/tf`, `/scene`, `/pose`,
//! `/log`); the reader passes over channels that are not ours.
//!
//! # What Rerun makes of it (checked in the source of `re_mcap` 0.36.3, the loader behind
//! `rerun run.mcap`)
//!
//! - Protobuf channels are decoded by reflection: `McapProtobufDecoder` builds a
//!   `prost_reflect::DescriptorPool` from the channel's FileDescriptorSet and turns every
//!   message into one Arrow struct component `<schema name>:message` (e.g.
//!   `ballbot.PlantTruth:message`) on the entity named after the topic, with one Arrow column
//!   per protobuf field (`double` -> Float64, `uint64` -> UInt64, repeated -> List). The log
//!   and publish times become the timelines `message_log_time` / `message_publish_time` (shown
//!   as timestamps from 1970, i.e. simulated seconds). The decoder's own doc calls this a
//!   direct Arrow representation for querying, not semantic types: the viewer does not plot it
//!   by default, but Rerun's "plot any scalar" feature (component mappings in a time series
//!   view) plots numeric fields nested in Arrow structs. That covers the scalar fields
//!   (`energy`, `barrier`, ...) directly; the array fields (`q`, `tau`, ...) are Arrow lists
//!   inside the struct (not tried in the GUI).
//! - ROS 2 (`ros2msg` + CDR) is no better for our own message types: only a fixed list of
//!   standard messages (`sensor_msgs/*`, `std_msgs/Float64MultiArray`, `tf2_msgs/TFMessage`, ...)
//!   becomes semantic `Scalars`; any other ROS 2 type goes through `McapRos2ReflectionDecoder`,
//!   which produces the same kind of Arrow struct as the protobuf path. Semantic lenses exist
//!   only for well-known `foxglove.*` and ROS 2 schemas.
//! - Protobuf is therefore kept: it keeps the field names, is decoded by Rerun, Foxglove and the
//!   PyPI `mcap-protobuf-support` package alike, and needs no hand-written schema text.
//!   `rerun run.mcap` shows the raw channels, and the robot's frames from the Foxglove `/tf`
//!   (mapped to Transform3D); `ballbot replay run.mcap` gives the full view.
//!
//! # Modules
//!
//! [`sample`] names the channels and holds the owned [`Message`] form of a sample, [`schema`]
//! builds and parses the protobuf descriptors, [`codec`] encodes and decodes the wire format,
//! [`writer`] is the background [`Recorder`], [`data_crc`] the finished file's data section
//! CRC, and [`reader`] replays a file, also a truncated one.

pub mod codec;
pub mod data_crc;
pub mod derived;
pub mod reader;
pub mod sample;
pub mod schema;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod writer;

pub use derived::{DerivedChannel, DerivedChannels, Emit};
pub use reader::{ReadError, RecordReader, read_metadata, read_records};
pub use sample::{FieldError, FieldValue, Message, Sample, Topic};
pub use writer::{ChunkCompression, Recorder, RecorderConfig, RecorderError, RecorderStats};

/// Name of the metadata record that holds the scenario and the software version.
pub const RUN_METADATA: &str = "ballbot";

#[cfg(test)]
mod tests;
