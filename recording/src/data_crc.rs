//! The data section's CRC of a finished recording, computed over the whole data section.
//!
//! The recorder writes its chunks without chunk CRCs (`uncompressed_crc` 0, "not computed" in
//! the MCAP specification): each message's seven small writes then no longer pass through two
//! CRC writers, a quarter of the writer thread's work. The `mcap` crate (0.26) leaves a chunk's
//! bytes out of the data section's CRC when it does not compute chunk CRCs, so the CRC it
//! writes into the `DataEnd` record would not match the file. [`write_data_section_crc`]
//! computes that CRC after the file is finished, over every byte from the file's start to the
//! `DataEnd` record (chunks included), and writes it there: a reader that validates CRCs (e.g.
//! PyPI `mcap`'s `StreamReader(validate_crcs=True)`) detects a damaged byte in any chunk by it.

use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom, Write};

use mcap::records::{Record, op};

/// Bytes of the `Footer` record (opcode, length, summary start, summary offset start, summary
/// CRC) and of the `DataEnd` record (opcode, length, data section CRC).
const FOOTER_RECORD: u64 = 1 + 8 + 8 + 8 + 4;
const DATA_END_RECORD: u64 = 1 + 8 + 4;

/// Bytes read at a time while computing the CRC.
const READ_BLOCK: usize = 1 << 20;

/// Computes the CRC-32 of `file`'s data section (from the file's start to its `DataEnd`
/// record) and writes it into that record. `file` is a finished MCAP file, open for reading
/// and writing.
pub fn write_data_section_crc(file: &mut File) -> io::Result<()> {
    let invalid = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    let len = file.seek(SeekFrom::End(0))?;
    let magic = mcap::MAGIC.len() as u64;
    let footer_at = len
        .checked_sub(magic + FOOTER_RECORD)
        .ok_or_else(|| invalid(format!("{len} bytes are too few for an MCAP file")))?;
    let footer = record_at(file, footer_at, FOOTER_RECORD, op::FOOTER)?;
    let Record::Footer(footer) = footer else {
        return Err(invalid(format!("no footer record at byte {footer_at}")));
    };
    // The DataEnd record ends where the summary starts, or where the footer does when the file
    // has no summary.
    let data_end_at = if footer.summary_start == 0 { footer_at } else { footer.summary_start }
        .checked_sub(DATA_END_RECORD)
        .ok_or_else(|| invalid("the file has no room for a DataEnd record".to_owned()))?;
    record_at(file, data_end_at, DATA_END_RECORD, op::DATA_END)?;
    file.seek(SeekFrom::Start(0))?;
    let mut hasher = crc32fast::Hasher::new();
    let mut block = vec![0; READ_BLOCK];
    let mut data = file.take(data_end_at);
    loop {
        let read = data.read(&mut block)?;
        if read == 0 {
            break;
        }
        hasher.update(&block[..read]);
    }
    file.seek(SeekFrom::Start(data_end_at + DATA_END_RECORD - 4))?;
    file.write_all(&hasher.finalize().to_le_bytes())
}

/// Reads and parses the record of `size` bytes at `offset`, which must have opcode `opcode`.
fn record_at(file: &mut File, offset: u64, size: u64, opcode: u8) -> io::Result<Record<'static>> {
    let invalid = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    let mut bytes = vec![0; size as usize];
    file.seek(SeekFrom::Start(offset))?;
    file.read_exact(&mut bytes)?;
    if bytes[0] != opcode || bytes[1..9] != (size - 9).to_le_bytes() {
        return Err(invalid(format!("no record of opcode {opcode:#04x} at byte {offset}")));
    }
    mcap::parse_record(opcode, &bytes[9..])
        .map(Record::into_owned)
        .map_err(|e| invalid(format!("record at byte {offset}: {e}")))
}
