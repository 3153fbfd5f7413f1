//! The background MCAP writer: a thread fed by a bounded queue of batches, so that logging
//! costs the lockstep only the copy of a sample into the open batch (and one queue operation
//! per [`BATCH`] samples); encoding, compression and I/O happen on the writer thread.
//!
//! A full queue is never a silent drop: [`Recorder::log`] then waits until the batch fits,
//! counts the wait in [`RecorderStats`], writes an [`EventKind::LogBackpressure`] event to the
//! file, and hands that event back so the caller can show and count it. Chunks are closed at
//! about [`RecorderConfig::chunk_size`] bytes and at least every
//! [`RecorderConfig::flush_interval`], so a crash loses at most the last open chunk.
//!
//! The chunks carry no CRC of their own (`uncompressed_crc` 0, "not computed" in the MCAP
//! specification): each message's small writes then skip the two CRC writers the `mcap` crate
//! puts around a chunk, a quarter of the writer thread's instructions. The data section's CRC
//! covers every chunk byte instead, computed over the finished file ([`crate::data_crc`]). The
//! trade: a reader finds a damaged chunk by reading the data section from the file's start, not
//! by reading that chunk alone, and a file cut short by a crash (no `DataEnd` record) has no CRC
//! at all.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{
    Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError, sync_channel,
};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use samples::topic::WALL_EVENT_CHANNEL;
use samples::{Event, EventKind, Header, InstanceId};

use super::codec::{self, TimeError};
use super::data_crc::write_data_section_crc;
use super::derived::{DerivedChannels, Emit};
use super::sample::{Sample, Topic};
use super::schema::{ENCODING, MessageLayout};

/// Smallest and largest buffer between the MCAP writer and the file \[bytes\]: a chunk's size,
/// within these bounds.
const FILE_BUFFER_MIN: usize = 1 << 13;
const FILE_BUFFER_MAX: usize = 1 << 22;

/// Settings of a [`Recorder`].
#[derive(Clone, Debug)]
pub struct RecorderConfig {
    /// Capacity of the queue between the caller and the writer thread \[samples\], batches
    /// included.
    pub queue_capacity: usize,
    /// Target uncompressed chunk size \[bytes\].
    pub chunk_size: u64,
    /// Longest time a written sample may stay in an open chunk before the chunk is closed.
    pub flush_interval: Duration,
    /// The scenario file's text, stored in the run metadata.
    pub scenario_text: String,
    /// Further `key = value` pairs for the run metadata (run id, seed, command line, ...).
    pub metadata: BTreeMap<String, String>,
    /// Instance id written as the sender of the recorder's own events.
    pub sender: InstanceId,
    /// How the chunks are compressed. Uncompressed by default: zstd halves the file, but its
    /// writer needs most of an in-process step per step, falls behind the lockstep on two
    /// cores and then holds it back (`cargo bench -p cli --bench recorder` and
    /// `--bench lockstep` measure both).
    pub compression: ChunkCompression,
}

/// The compression of a recording's chunks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChunkCompression {
    /// Uncompressed chunks.
    None,
    /// zstd at this level (1 to 22).
    Zstd(u32),
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            queue_capacity: 8192,
            // Smaller than zstd's level-1 window (512 KiB): the stream's input buffer never
            // wraps within a chunk, so zstd compresses on its fast path, not the slower one for
            // a split window (`cargo bench -p cli --bench recorder`).
            chunk_size: 1 << 18,
            flush_interval: Duration::from_secs(1),
            scenario_text: String::new(),
            metadata: BTreeMap::new(),
            sender: InstanceId::NONE,
            compression: ChunkCompression::None,
        }
    }
}

/// Counters of a recording.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecorderStats {
    /// Messages written per channel.
    pub messages: BTreeMap<Topic, u64>,
    /// Times a sample found the queue full.
    pub backpressure_events: u64,
    /// Total time spent waiting for room in the queue.
    pub backpressure_wait: Duration,
    /// Chunks closed because of the flush interval (not the size).
    pub timed_flushes: u64,
    /// Size of the finished file \[bytes\].
    pub file_bytes: u64,
    /// CPU time the writer thread used (encoding, MCAP records, writing the file): on a
    /// machine with few cores, the work done beside the lockstep.
    pub writer_cpu: Duration,
    /// Messages written per derived channel (see [`crate::derived`]), by topic.
    pub derived_messages: BTreeMap<String, u64>,
}

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The file could not be created or written.
    #[error("MCAP file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP library refused a record.
    #[error("MCAP file {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP error.
        source: mcap::McapError,
    },
    /// A sample's simulated time is not a valid log time.
    #[error("MCAP file {path}: {source}")]
    Time {
        /// The file.
        path: PathBuf,
        /// The time error.
        source: TimeError,
    },
    /// The writer thread stopped (after an error reported by [`Recorder::finish`]).
    #[error("MCAP file {path}: the writer thread has stopped")]
    WriterStopped {
        /// The file.
        path: PathBuf,
    },
    /// The configuration is unusable.
    #[error("recorder configuration: {0}")]
    Config(String),
}

enum Command {
    Samples(Vec<Sample>),
    Metadata(Metadata),
}

/// Samples per batch handed to the writer thread (fewer when the queue is smaller).
pub const BATCH: usize = 256;

/// How long a sample may wait in the open batch before the batch is handed over even if not
/// full (a slow or paused run still reaches the file within about a flush interval).
const BATCH_AGE: Duration = Duration::from_millis(100);

/// Records samples to one MCAP file from a background thread. Dropping it finishes the file
/// too, but only [`Recorder::finish`] reports errors.
pub struct Recorder {
    path: PathBuf,
    sender: InstanceId,
    tx: Option<SyncSender<Command>>,
    /// Batches the writer thread has written and emptied, to be filled again: the lockstep then
    /// never allocates (nor faults in) a batch's memory after the first few.
    spare: Receiver<Vec<Sample>>,
    thread: Option<JoinHandle<Result<RecorderStats, RecorderError>>>,
    /// Samples not handed to the writer thread yet.
    batch: Vec<Sample>,
    /// The batch's capacity.
    batch_size: usize,
    /// When the open batch got its first sample.
    batch_opened: Instant,
    backpressure_events: u64,
    backpressure_wait: Duration,
    /// Removes the file an earlier run left at the path (see [`set_aside`]).
    remover: Option<JoinHandle<()>>,
}

/// Moves an earlier run's file at `path` out of the way (renamed to `<name>.old-<pid>`) and
/// removes it on a thread of its own, with any such file a killed run left, so that a new
/// recording does not wait for the file system to free the old one's blocks (truncating or
/// removing a 30 MB file takes 10 to 25 ms here, all of it start-up time).
fn set_aside(path: &Path) -> Option<JoinHandle<()>> {
    let name = path.file_name()?.to_string_lossy().into_owned();
    let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let prefix = format!("{name}.old-");
    let aside = dir.join(format!("{prefix}{}", std::process::id()));
    std::fs::rename(path, &aside).ok()?;
    Some(std::thread::spawn(move || {
        let _ = std::fs::remove_file(&aside);
        for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }))
}

/// Channel ids of [`Topic::ALL`], in that order, then of the wall-clock events.
type ChannelIds = [u16; Topic::ALL.len() + 1];

/// The index in [`ChannelIds`] of the channel `sample` is written to.
fn channel_index(sample: &Sample) -> usize {
    if sample.is_wall_clock() {
        return Topic::ALL.len();
    }
    Topic::ALL.iter().position(|t| *t == sample.topic()).unwrap_or(0)
}

impl Recorder {
    /// Creates `path`, writes the run metadata and the schema and channel of every [`Topic`],
    /// and starts the writer thread.
    pub fn create(path: &Path, config: RecorderConfig) -> Result<Self, RecorderError> {
        Self::create_with_derived(path, config, None)
    }

    /// [`Recorder::create`], and also writes the channels of `derived`, which the writer
    /// thread computes from the samples (see [`crate::derived`]).
    pub fn create_with_derived(
        path: &Path,
        config: RecorderConfig,
        derived: Option<Box<dyn DerivedChannels>>,
    ) -> Result<Self, RecorderError> {
        if config.queue_capacity == 0 || config.chunk_size == 0 {
            return Err(RecorderError::Config(
                "queue_capacity and chunk_size must be positive".to_owned(),
            ));
        }
        let (compression, level) = match config.compression {
            ChunkCompression::None => (None, 0),
            ChunkCompression::Zstd(level) if (1..=22).contains(&level) => {
                (Some(mcap::Compression::Zstd), level)
            }
            ChunkCompression::Zstd(level) => {
                return Err(RecorderError::Config(format!(
                    "zstd level {level} is not a zstd level (1 to 22)"
                )));
            }
        };
        let path = path.to_path_buf();
        let io = |source| RecorderError::Io { path: path.clone(), source };
        let mc = |source| RecorderError::Mcap { path: path.clone(), source };
        let remover = set_aside(&path);
        // Read back once finished, for the data section's CRC.
        let file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(io)?;
        let options = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(config.chunk_size))
            .compression_threads(0)
            .compression_level(level)
            // The data section's CRC, not a CRC per chunk, covers the chunks' bytes (see
            // `crate::data_crc`): each message's writes then skip two CRC writers.
            .calculate_chunk_crcs(false)
            .library(format!("ballbot {}", env!("CARGO_PKG_VERSION")));
        // The file is written a chunk at a time (the default 8 KiB buffer made a write call,
        // and the file system's work around it, every 8 KiB of an uncompressed chunk).
        let buffer = (config.chunk_size as usize).clamp(FILE_BUFFER_MIN, FILE_BUFFER_MAX);
        let file = BufWriter::with_capacity(buffer, file);
        let mut writer = mcap::Writer::with_options(file, options).map_err(mc)?;
        writer.write_metadata(&run_metadata(&config)).map_err(mc)?;
        let mut ids: ChannelIds = [0; Topic::ALL.len() + 1];
        let channels = Topic::ALL
            .iter()
            .map(|t| (*t, t.log_channel()))
            .chain([(Topic::Event, WALL_EVENT_CHANNEL)]);
        for (id, (topic, channel)) in ids.iter_mut().zip(channels) {
            // The writer keeps one schema record per distinct schema (both event channels share
            // one).
            let layout = MessageLayout::of(topic);
            let schema = writer
                .add_schema(&layout.type_name, ENCODING, &layout.schema_data())
                .map_err(mc)?;
            *id = writer.add_channel(schema, channel, ENCODING, &BTreeMap::new()).map_err(mc)?;
        }
        let derived =
            derived.map(|d| DerivedWriter::declare(d, &mut writer)).transpose().map_err(mc)?;
        let batch_size = BATCH.min(config.queue_capacity);
        let queued_batches = (config.queue_capacity / batch_size).max(1);
        let (tx, rx) = sync_channel(queued_batches);
        let (spare_tx, spare) = sync_channel(queued_batches + 1);
        let thread_path = path.clone();
        let (capacity, flush_interval) = (config.queue_capacity, config.flush_interval);
        let thread = std::thread::Builder::new()
            .name("mcap-writer".to_owned())
            .spawn(move || {
                let queues = Queues { commands: rx, spare: spare_tx, capacity };
                write_loop(writer, ids, derived, queues, flush_interval, thread_path)
            })
            .map_err(io)?;
        Ok(Self {
            path,
            sender: config.sender,
            tx: Some(tx),
            spare,
            thread: Some(thread),
            batch: Vec::with_capacity(batch_size),
            batch_size,
            batch_opened: Instant::now(),
            backpressure_events: 0,
            backpressure_wait: Duration::ZERO,
            remover,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues one sample. If it completes a batch and the queue was full, waits for room,
    /// logs a [`EventKind::LogBackpressure`] event and returns it (`Ok(None)` otherwise).
    #[inline(always)]
    pub fn log(&mut self, sample: impl Into<Sample>) -> Result<Option<Event>, RecorderError> {
        if self.batch.is_empty() {
            self.batch_opened = Instant::now();
        }
        // Converted straight into the batch where the caller builds it (a sample is a few
        // hundred bytes: no copy on the way), and taken out again if its time cannot be logged.
        self.batch.push(sample.into());
        self.queued()
    }

    /// What [`Recorder::log`] does once the sample is in the batch (out of line: only the
    /// push is built into the caller).
    #[inline(never)]
    fn queued(&mut self) -> Result<Option<Event>, RecorderError> {
        let queued = self.batch.last().expect("just queued");
        if let Err(source) = codec::check_sim_time(queued.header()) {
            self.batch.pop();
            return Err(RecorderError::Time { path: self.path.clone(), source });
        }
        let full = self.batch.len() >= self.batch_size;
        // The clock is read every 16 samples only: a batch is never much older than BATCH_AGE.
        let old = self.batch.len() % 16 == 0 && self.batch_opened.elapsed() >= BATCH_AGE;
        if !(full || old) {
            return Ok(None);
        }
        let (header, channel) = (*queued.header(), queued.log_channel());
        let Some(waited) = self.hand_over()? else {
            return Ok(None);
        };
        self.backpressure_events += 1;
        self.backpressure_wait += waited;
        let text = format!(
            "log queue full: {} step {} waited {:.3} ms",
            channel,
            header.step,
            waited.as_secs_f64() * 1e3
        );
        let event = Event::new(
            Header { sender: self.sender, ..header },
            EventKind::LogBackpressure,
            header.sender,
            &text,
        );
        // Opens the next batch: not counted again if that one waits too.
        self.batch.push(event.into());
        Ok(Some(event))
    }

    /// Hands the open batch to the writer thread; returns how long it waited if the queue was
    /// full.
    fn hand_over(&mut self) -> Result<Option<Duration>, RecorderError> {
        if self.batch.is_empty() {
            return Ok(None);
        }
        let empty = self.spare.try_recv().unwrap_or_else(|_| Vec::with_capacity(self.batch_size));
        let batch = std::mem::replace(&mut self.batch, empty);
        self.send(Command::Samples(batch))
    }

    /// Writes a further metadata record `name` (e.g. the planned scene, known after start-up).
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), RecorderError> {
        self.hand_over()?;
        self.send(Command::Metadata(Metadata { name: name.to_owned(), metadata }))?;
        Ok(())
    }

    /// Number of times a sample has found the queue full so far.
    pub fn backpressure_events(&self) -> u64 {
        self.backpressure_events
    }

    /// Sends a command; returns how long it waited if the queue was full.
    fn send(&mut self, command: Command) -> Result<Option<Duration>, RecorderError> {
        let stopped = || RecorderError::WriterStopped { path: self.path.clone() };
        let tx = self.tx.as_ref().ok_or_else(stopped)?;
        match tx.try_send(command) {
            Ok(()) => Ok(None),
            Err(TrySendError::Full(command)) => {
                let start = Instant::now();
                tx.send(command).map_err(|_| stopped())?;
                Ok(Some(start.elapsed()))
            }
            Err(TrySendError::Disconnected(_)) => Err(stopped()),
        }
    }

    /// Drains the queue, closes the last chunk, writes the summary and footer, and returns the
    /// counters (or the first error the writer thread met).
    pub fn finish(mut self) -> Result<RecorderStats, RecorderError> {
        self.close()
    }

    fn close(&mut self) -> Result<RecorderStats, RecorderError> {
        let handed = self.hand_over();
        drop(self.tx.take());
        if let Some(remover) = self.remover.take() {
            let _ = remover.join();
        }
        let thread = self
            .thread
            .take()
            .ok_or_else(|| RecorderError::WriterStopped { path: self.path.clone() })?;
        let mut stats = thread
            .join()
            .map_err(|_| RecorderError::WriterStopped { path: self.path.clone() })??;
        handed?;
        stats.backpressure_events = self.backpressure_events;
        stats.backpressure_wait = self.backpressure_wait;
        Ok(stats)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.thread.is_some() {
            // Errors can only be reported by `finish`; dropping still completes the file.
            let _ = self.close();
        }
    }
}

/// The `ballbot` metadata record: scenario text, software version and the caller's extras.
fn run_metadata(config: &RecorderConfig) -> Metadata {
    let mut metadata = config.metadata.clone();
    metadata.insert("scenario".to_owned(), config.scenario_text.clone());
    metadata.insert("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    if let Some(hash) = option_env!("BALLBOT_GIT_HASH") {
        metadata.insert("git".to_owned(), hash.to_owned());
    }
    Metadata { name: super::RUN_METADATA.to_owned(), metadata }
}

/// CPU time the calling thread has used (zero if the system does not tell).
fn thread_cpu_time() -> Duration {
    let mut time = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: the call writes one timespec, which `time` is.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut time) } != 0 {
        return Duration::ZERO;
    }
    Duration::new(time.tv_sec as u64, time.tv_nsec as u32)
}

/// How long the writer thread sleeps once it has emptied the queue. It sleeps rather than
/// blocks on the queue so that queuing a sample never has to wake it (a wake-up per sample, on
/// another core, cost the lockstep more than all the encoding); the queue holds many poll
/// intervals' worth of samples.
const POLL_INTERVAL: Duration = Duration::from_millis(1);

/// The writer thread's ends of the queues between it and the [`Recorder`].
struct Queues {
    /// What to write.
    commands: Receiver<Command>,
    /// Where written batches go back, emptied.
    spare: SyncSender<Vec<Sample>>,
    /// The queue's capacity in samples.
    capacity: usize,
}

/// The writer thread: takes samples off the queue, encodes and writes them, hands the emptied
/// batches back, closes chunks at the flush interval, and finishes the file when the queue is
/// closed.
fn write_loop(
    mut writer: mcap::Writer<BufWriter<File>>,
    ids: ChannelIds,
    mut derived: Option<DerivedWriter>,
    queues: Queues,
    flush_interval: Duration,
    path: PathBuf,
) -> Result<RecorderStats, RecorderError> {
    let mc = |source| RecorderError::Mcap { path: path.clone(), source };
    let mut stats = RecorderStats::default();
    let mut sequence = [0u32; Topic::ALL.len() + 1];
    let mut counts = [0u64; Topic::ALL.len() + 1];
    let mut buf = Vec::with_capacity(512);
    let mut dirty_since: Option<Instant> = None;
    // Commands taken since the thread last slept: a queue's worth means the caller may be
    // waiting on a full queue, and then the next sample is waited for, not slept over.
    let mut taken = 0;
    let Queues { commands: rx, spare, capacity } = queues;
    loop {
        let wait =
            dirty_since.map_or(flush_interval, |t| flush_interval.saturating_sub(t.elapsed()));
        let command = match rx.try_recv() {
            Ok(command) => Some(command),
            Err(TryRecvError::Disconnected) => break,
            Err(TryRecvError::Empty) if taken >= capacity => {
                taken = 0;
                match rx.recv_timeout(wait) {
                    Ok(command) => Some(command),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            }
            Err(TryRecvError::Empty) => {
                taken = 0;
                std::thread::sleep(POLL_INTERVAL.min(wait));
                None
            }
        };
        match command {
            Some(Command::Samples(mut batch)) => {
                for sample in &batch {
                    let index = channel_index(sample);
                    let time = codec::sim_time_ns(sample.header())
                        .map_err(|source| RecorderError::Time { path: path.clone(), source })?;
                    buf.clear();
                    codec::encode(sample, &mut buf);
                    let channels = (&ids[..], &mut sequence[..], &mut counts[..]);
                    write_message(&mut writer, channels, index, time, &buf).map_err(mc)?;
                    if let Some(derived) = &mut derived {
                        derived
                            .write(&mut writer, |d, emit| d.derive(sample, time, emit))
                            .map_err(mc)?;
                    }
                }
                dirty_since.get_or_insert_with(Instant::now);
                taken += batch.len();
                batch.clear();
                // The recorder takes spares only when it has some; a full return queue (or a
                // recorder that is finishing) drops the batch instead.
                let _ = spare.try_send(batch);
            }
            Some(Command::Metadata(metadata)) => {
                writer.write_metadata(&metadata).map_err(mc)?;
                taken += 1;
            }
            None => {}
        }
        if dirty_since.is_some_and(|t| t.elapsed() >= flush_interval) {
            writer.flush().map_err(mc)?;
            stats.timed_flushes += 1;
            dirty_since = None;
        }
    }
    if let Some(derived) = &mut derived {
        derived.write(&mut writer, |d, emit| d.finish(emit)).map_err(mc)?;
        stats.derived_messages = derived.counts();
    }
    writer.finish().map_err(mc)?;
    for (topic, count) in Topic::ALL.iter().chain([&Topic::Event]).zip(counts) {
        if count > 0 {
            *stats.messages.entry(*topic).or_default() += count;
        }
    }
    let mut file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| RecorderError::Io { path: path.clone(), source: e.into_error() })?;
    write_data_section_crc(&mut file)
        .map_err(|source| RecorderError::Io { path: path.clone(), source })?;
    file.sync_all().map_err(|source| RecorderError::Io { path: path.clone(), source })?;
    stats.writer_cpu = thread_cpu_time();
    stats.file_bytes =
        file.metadata().map_err(|source| RecorderError::Io { path: path.clone(), source })?.len();
    Ok(stats)
}

/// The writer thread's side of a [`DerivedChannels`]: its MCAP channel ids, sequence numbers
/// and message counts.
struct DerivedWriter {
    channels: Box<dyn DerivedChannels>,
    topics: Vec<String>,
    ids: Vec<u16>,
    sequence: Vec<u32>,
    counts: Vec<u64>,
}

impl DerivedWriter {
    /// Writes the schema and channel records of `channels`.
    fn declare<W: std::io::Write + std::io::Seek>(
        channels: Box<dyn DerivedChannels>,
        writer: &mut mcap::Writer<W>,
    ) -> Result<Self, mcap::McapError> {
        let declared = channels.channels();
        let mut ids = Vec::with_capacity(declared.len());
        for c in &declared {
            let schema = writer.add_schema(&c.schema_name, &c.schema_encoding, &c.schema_data)?;
            ids.push(writer.add_channel(
                schema,
                &c.topic,
                &c.message_encoding,
                &BTreeMap::new(),
            )?);
        }
        Ok(Self {
            channels,
            topics: declared.into_iter().map(|c| c.topic).collect(),
            sequence: vec![0; ids.len()],
            counts: vec![0; ids.len()],
            ids,
        })
    }

    /// Runs `step` of the derived channels (their `derive` of a sample, or their `finish`) and
    /// writes what it emits.
    fn write<W: std::io::Write + std::io::Seek>(
        &mut self,
        writer: &mut mcap::Writer<W>,
        step: impl FnOnce(&mut dyn DerivedChannels, &mut Emit<'_>),
    ) -> Result<(), mcap::McapError> {
        let Self { channels, ids, sequence, counts, .. } = self;
        let mut result = Ok(());
        step(channels.as_mut(), &mut |channel, time, bytes| {
            if result.is_ok() {
                result = write_message(writer, (ids, sequence, counts), channel, time, bytes);
            }
        });
        result
    }

    /// Messages written per topic.
    fn counts(&self) -> BTreeMap<String, u64> {
        self.topics.iter().cloned().zip(self.counts.iter().copied()).collect()
    }
}

/// Writes one message on the `channel`-th of the channels `ids` (counting it and advancing
/// that channel's sequence number).
fn write_message<W: std::io::Write + std::io::Seek>(
    writer: &mut mcap::Writer<W>,
    (ids, sequence, counts): (&[u16], &mut [u32], &mut [u64]),
    channel: usize,
    time: u64,
    bytes: &[u8],
) -> Result<(), mcap::McapError> {
    let header = MessageHeader {
        channel_id: ids[channel],
        sequence: sequence[channel],
        log_time: time,
        publish_time: time,
    };
    sequence[channel] = sequence[channel].wrapping_add(1);
    counts[channel] += 1;
    writer.write_to_known_channel(&header, bytes)
}
