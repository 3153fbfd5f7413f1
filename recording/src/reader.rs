//! Replay reader: streams the messages of a run's MCAP file, decoded with the schemas stored in
//! the file, one chunk in memory at a time.
//!
//! A file cut short by a crash (no footer, or a half-written last chunk) is read up to its last
//! complete chunk; the reader then stops and reports why in [`RecordReader::warning`].
//! Channels that are not ours (the Foxglove channels written beside them, see
//! [`crate::derived`]) are passed over.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::codec;
use super::sample::{Message, Topic};
use super::schema::{ENCODING, MessageLayout, SchemaError};

/// A file that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP file (no MCAP magic at the start)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
}

/// Metadata records by name, each a `key = value` map.
pub type MetadataRecords = BTreeMap<String, BTreeMap<String, String>>;

struct ChannelInfo {
    topic: String,
    /// The layout of its messages; `Ok(None)` for a channel that is not ours (the Foxglove
    /// channels written beside ours, see [`crate::derived`]), whose messages are passed over.
    layout: Result<Option<Arc<MessageLayout>>, String>,
}

/// Iterator over the decoded messages of a file, in file order (see [`read_records`]).
pub struct RecordReader {
    path: PathBuf,
    file: File,
    linear: LinearReader,
    decode_chunks: bool,
    schemas: HashMap<u16, Result<Arc<MessageLayout>, String>>,
    channels: HashMap<u16, ChannelInfo>,
    pending: VecDeque<Message>,
    metadata: MetadataRecords,
    warning: Option<String>,
    finished: bool,
    messages: u64,
}

/// Opens `path` for replay. Metadata records written before the first chunk (the recorder's
/// run metadata) are available from [`RecordReader::metadata`] as soon as this returns.
pub fn read_records(path: &Path) -> Result<RecordReader, ReadError> {
    RecordReader::open(path, true)
}

/// Reads every metadata record of `path` without decompressing any chunk; also returns the
/// reader's warning if the file is truncated.
pub fn read_metadata(path: &Path) -> Result<(MetadataRecords, Option<String>), ReadError> {
    let mut reader = RecordReader::open(path, false)?;
    while !reader.finished {
        reader.fill();
    }
    Ok((reader.metadata, reader.warning))
}

impl RecordReader {
    fn open(path: &Path, decode_chunks: bool) -> Result<Self, ReadError> {
        let io = |source| ReadError::Io { path: path.to_path_buf(), source };
        let mut file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let mut magic = [0u8; 8];
        if file.read_exact(&mut magic).is_err() || magic != mcap::MAGIC {
            return Err(ReadError::NotMcap { path: path.to_path_buf() });
        }
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(usize::try_from(len).unwrap_or(usize::MAX));
        let mut reader = Self {
            path: path.to_path_buf(),
            file,
            linear: LinearReader::new_with_options(options),
            decode_chunks,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            pending: VecDeque::new(),
            metadata: BTreeMap::new(),
            warning: None,
            finished: false,
            messages: 0,
        };
        reader.fill();
        Ok(reader)
    }

    /// Why reading stopped before the end of a complete file (truncation, damage), if it did.
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// The metadata records read so far.
    pub fn metadata(&self) -> &MetadataRecords {
        &self.metadata
    }

    /// The recorder's run metadata (`scenario`, `version`, ...), if read.
    pub fn run_metadata(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(super::RUN_METADATA)
    }

    /// Reads records until at least one message is pending or the file is done.
    fn fill(&mut self) {
        while self.pending.is_empty() && !self.finished {
            match self.next_record() {
                Ok(Some(record)) => {
                    if let Err(reason) = self.handle(record) {
                        self.stop(reason);
                    }
                }
                Ok(None) => self.finished = true,
                Err(reason) => self.stop(reason),
            }
        }
    }

    fn stop(&mut self, reason: String) {
        self.warning = Some(format!(
            "{}: stopped after {} complete messages: {reason}",
            self.path.display(),
            self.messages + self.pending.len() as u64
        ));
        self.finished = true;
    }

    /// The next top-level record of the file; `Ok(None)` at the end of a complete file.
    fn next_record(&mut self) -> Result<Option<Record<'static>>, String> {
        loop {
            let Some(event) = self.linear.next_event() else {
                return Ok(None);
            };
            match event.map_err(|e| describe(&e))? {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.linear.insert(need);
                    let read = read_some(&mut self.file, buf).map_err(|e| e.to_string())?;
                    self.linear.notify_read(read);
                }
                LinearReadEvent::Record { opcode, data } => {
                    let record = mcap::parse_record(opcode, data).map_err(|e| describe(&e))?;
                    return Ok(Some(record.into_owned()));
                }
            }
        }
    }

    fn handle(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Chunk { header, data } if self.decode_chunks => {
                // Only a chunk that reads completely reaches the output (its CRC checked where it
                // has one; the recorder's chunks have none, see `crate::data_crc`).
                let mut decoded = Vec::new();
                for inner in
                    mcap::read::ChunkReader::new(header, &data).map_err(|e| describe(&e))?
                {
                    let inner = inner.map_err(|e| format!("damaged chunk: {}", describe(&e)))?;
                    if let Some(message) = self.handle_inner(inner)? {
                        decoded.push(message);
                    }
                }
                self.pending.extend(decoded);
            }
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            other => {
                if let Some(message) = self.handle_inner(other)? {
                    self.pending.push_back(message);
                }
            }
        }
        Ok(())
    }

    /// Schema, channel and message records (inside or outside chunks).
    fn handle_inner(&mut self, record: Record<'_>) -> Result<Option<Message>, String> {
        match record {
            Record::Schema { header, data } => {
                let layout = if header.encoding == ENCODING {
                    MessageLayout::from_schema(&header.name, &data)
                        .map(Arc::new)
                        .map_err(|e: SchemaError| e.to_string())
                } else {
                    Err(format!("schema {} has encoding `{}`", header.name, header.encoding))
                };
                self.schemas.insert(header.id, layout);
            }
            Record::Channel(channel) => {
                let layout = match self.schemas.get(&channel.schema_id) {
                    _ if Topic::from_log_channel(&channel.topic).is_none() => Ok(None),
                    Some(layout) if channel.message_encoding == ENCODING => {
                        layout.clone().map(Some)
                    }
                    Some(_) => Err(format!("message encoding `{}`", channel.message_encoding)),
                    None => Err(format!("unknown schema id {}", channel.schema_id)),
                };
                self.channels.insert(channel.id, ChannelInfo { topic: channel.topic, layout });
            }
            Record::Message { header, data } => {
                let channel = self
                    .channels
                    .get(&header.channel_id)
                    .ok_or_else(|| format!("message on unknown channel {}", header.channel_id))?;
                let Some(layout) = channel
                    .layout
                    .as_ref()
                    .map_err(|e| format!("channel {}: {e}", channel.topic))?
                else {
                    return Ok(None);
                };
                let fields = codec::decode(layout, &data)
                    .map_err(|e| format!("channel {}: {e}", channel.topic))?;
                return Ok(Some(Message {
                    topic: channel.topic.clone(),
                    log_time_ns: header.log_time,
                    fields,
                }));
            }
            _ => {}
        }
        Ok(None)
    }
}

impl Iterator for RecordReader {
    type Item = Message;

    fn next(&mut self) -> Option<Message> {
        self.fill();
        let message = self.pending.pop_front()?;
        self.messages += 1;
        Some(message)
    }
}

/// Reads at least one byte unless at the end of the file.
fn read_some(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match file.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            other => return other,
        }
    }
}

fn describe(error: &mcap::McapError) -> String {
    match error {
        mcap::McapError::UnexpectedEof => "the file ends early (truncated: no footer)".to_owned(),
        mcap::McapError::RecordTooLarge { .. } => {
            format!("a record runs past the end of the file (half-written chunk): {error}")
        }
        other => other.to_string(),
    }
}
