//! Channels computed from the logged samples on the writer thread, beside the samples' own
//! channels: e.g. the robot's frames and scene in Foxglove's well-known schemas (the `viz`
//! crate's `FoxgloveView`), so that viewers which know only those schemas show the run.
//!
//! A [`DerivedChannels`] sees every sample in the order the recorder writes them and answers
//! with encoded messages and their log times (simulated times, chosen by the derived channels:
//! the order in which samples of different channels reach the file may vary between runs, so
//! what is derived must depend on the samples' times, not on that order). Encoding happens on
//! the writer thread, never in the lockstep.

/// One derived channel: its topic and the schema of its messages.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DerivedChannel {
    /// MCAP topic, e.g. `/tf`.
    pub topic: String,
    /// Schema name, e.g. `foxglove.FrameTransforms`.
    pub schema_name: String,
    /// Schema encoding, e.g. `protobuf`.
    pub schema_encoding: String,
    /// Schema data (for protobuf a serialized `google.protobuf.FileDescriptorSet`).
    pub schema_data: Vec<u8>,
    /// Message encoding, e.g. `protobuf`.
    pub message_encoding: String,
}

/// Where a [`DerivedChannels`] puts its messages: `emit(channel, log_time_ns, bytes)` writes
/// `bytes` on the `channel`-th entry of [`DerivedChannels::channels`] at that log time.
pub type Emit<'a> = dyn FnMut(usize, u64, &[u8]) + 'a;

/// Messages computed from the samples (see the module doc).
pub trait DerivedChannels: Send {
    /// The channels, declared when the file is created; [`Emit`] numbers them in this order.
    fn channels(&self) -> Vec<DerivedChannel>;

    /// Called after `sample` is written, with its log time \[ns\]: emits the messages due.
    fn derive(&mut self, sample: &crate::Sample, log_time_ns: u64, emit: &mut Emit<'_>);

    /// Called once after the last sample: emits what is still due (e.g. the newest point of a
    /// path).
    fn finish(&mut self, emit: &mut Emit<'_>);
}
