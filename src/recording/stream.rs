//! The messages of an MCAP recording in file order, read record by record so that damage costs
//! only what it touches. A chunk whose CRC does not match or that does not decompress is
//! skipped, and its messages are still accounted for: the message index records that follow it
//! give each one's channel and log time. A file cut inside a chunk yields the messages of that
//! chunk before the cut (the chunk is decompressed as far as it goes). Reading stops only where
//! the record framing itself ends or is broken, and says where and why.
//!
//! The `mcap` crate's `MessageStream` stops at the first bad chunk and loses a cut chunk whole;
//! the records and the channel bookkeeping are still its own (`parse_record`,
//! `ChannelAccumulator`).

use crate::recording::lengths;
use mcap::read::{parse_record, ChannelAccumulator};
use mcap::records::{op, ChunkHeader, Record};
use mcap::{Channel, Message, Summary};
use std::borrow::Cow;
use std::collections::VecDeque;
use std::io::Read;
use std::sync::Arc;

/// One message read, or one known to exist that could not be.
#[derive(Debug)]
pub enum Event {
    Message(Message<'static>),
    Lost { topic: String, log_time: u64, reason: String },
}

/// The records the stream reads; every other kind is stepped over unparsed.
const NEEDED: [u8; 7] = [op::SCHEMA, op::CHANNEL, op::MESSAGE, op::CHUNK, op::MESSAGE_INDEX, op::DATA_END, op::FOOTER];

/// Opcode (1 byte) and length (8 bytes) before every record's body.
const RECORD_PREFIX: usize = 9;

/// A chunk declaring more than this uncompressed is refused before anything is allocated for
/// it (the largest scans are a few hundred MB; a damaged size field can claim exabytes).
const MAX_CHUNK_BYTES: u64 = 8 << 30;

/// Compression ratio up to which a chunk's declared size is allocated before decompressing:
/// scans compress by 1-3 times, text and zeros by tens; past this the buffer grows as the
/// data comes.
const PLAUSIBLE_RATIO: u64 = 64;

/// Reader state over the whole file's bytes.
pub struct Stream<'a> {
    bytes: &'a [u8],
    /// File offset of `bytes[0]`.
    base: usize,
    pos: usize,
    /// The bytes end where the records end (no data end record to wait for).
    end_is_complete: bool,
    channels: ChannelAccumulator<'static>,
    pending: VecDeque<Event>,
    /// Why the chunk just skipped was skipped, while its message index records follow it.
    lost_chunk: Option<String>,
    read: u64,
    last_log_time: Option<u64>,
    done: bool,
    /// Why reading stopped before the end of the data section, once it has.
    pub stopped: Option<String>,
}

impl<'a> Stream<'a> {
    /// A stream over `bytes`, which must start with the MCAP magic (checked by the caller).
    /// Channels come from the summary section when the file has a readable one, so that
    /// messages after a damaged chunk still find the channel declared inside it.
    pub fn new(bytes: &'a [u8]) -> Self {
        let channels = match summary(bytes) {
            Some(summary) => ChannelAccumulator::from_summary(&summary),
            None => ChannelAccumulator::default(),
        };
        let start = mcap::MAGIC.len().min(bytes.len());
        Self::over(bytes, start, channels)
    }

    /// A stream over records only (no magic), such as one chunk record the chunk index points
    /// at, with the channels of the file's summary. Its end is the end of the records.
    pub fn records(bytes: &'a [u8], start: usize, end: usize, summary: &Summary) -> Option<Self> {
        let records = bytes.get(start..end)?;
        let mut s = Self { base: start, ..Self::over(records, 0, ChannelAccumulator::from_summary(summary)) };
        s.end_is_complete = true;
        Some(s)
    }

    /// Records from `bytes[start..]`, offsets counted in `bytes`.
    fn over(bytes: &'a [u8], start: usize, channels: ChannelAccumulator<'static>) -> Self {
        Self {
            bytes: &bytes[start..],
            base: start,
            pos: 0,
            end_is_complete: false,
            channels,
            pending: VecDeque::new(),
            lost_chunk: None,
            read: 0,
            last_log_time: None,
            done: false,
            stopped: None,
        }
    }

    /// A stream that yields nothing and reports `reason`.
    pub fn failed(reason: String) -> Self {
        let mut s = Self::over(&[], 0, ChannelAccumulator::default());
        s.done = true;
        s.stopped = Some(reason);
        s
    }

    /// File offset up to which the records have been read.
    pub fn consumed(&self) -> usize {
        self.base + self.pos
    }

    pub fn next_event(&mut self) -> Option<Event> {
        loop {
            if let Some(event) = self.pending.pop_front() {
                if let Event::Message(m) = &event {
                    self.read += 1;
                    self.last_log_time = Some(m.log_time);
                }
                return Some(event);
            }
            if self.done {
                return None;
            }
            self.step();
        }
    }

    /// Ends the stream; the count and last log time include messages still to be handed out.
    fn stop(&mut self, why: String) {
        let queued =
            || self.pending.iter().filter_map(|e| if let Event::Message(m) = e { Some(m.log_time) } else { None });
        let read = self.read + queued().count() as u64;
        let last =
            queued().next_back().or(self.last_log_time).map(|t| format!(", last log time {t}")).unwrap_or_default();
        self.stopped = Some(format!("stopped after {read} messages{last}: {why}"));
        self.done = true;
    }

    /// Reads one top-level record.
    fn step(&mut self) {
        let rest = &self.bytes[self.pos..];
        // Offsets in messages are the file's.
        let (pos, len) = (self.base + self.pos, self.base + self.bytes.len());
        if rest.is_empty() && self.end_is_complete {
            self.done = true;
            return;
        }
        if rest.is_empty() {
            return self.stop(format!("the file ends at byte {len} before the data end record (cut short)"));
        }
        if rest.len() < RECORD_PREFIX {
            return self.stop(format!("the file ends at byte {len}, inside a record header (cut short)"));
        }
        let opcode = rest[0];
        let mut length = [0u8; 8];
        length.copy_from_slice(&rest[1..RECORD_PREFIX]);
        let length = u64::from_le_bytes(length);
        let body = &rest[RECORD_PREFIX..];
        if length > body.len() as u64 {
            if opcode == op::CHUNK {
                self.partial_chunk(pos, body);
            }
            return self.stop(format!(
                "the file ends at byte {len}, inside a {} record at byte {pos} ({} of its {length} bytes present: cut short)",
                record_name(opcode),
                body.len()
            ));
        }
        let body = &body[..length as usize];
        self.pos += RECORD_PREFIX + length as usize;
        if !NEEDED.contains(&opcode) {
            // Attachments, metadata, summary records: not parsed at all, so damage there costs
            // nothing (and cannot reach a parser we do not need).
            return;
        }
        let parsed = lengths::check(opcode, body).and_then(|()| parse_record(opcode, body).map_err(|e| e.to_string()));
        match parsed {
            Ok(Record::Chunk { header, data }) => self.chunk(pos, header, &data),
            Ok(Record::MessageIndex(index)) => {
                if let Some(reason) = &self.lost_chunk {
                    let topic = self.topic(index.channel_id);
                    for entry in index.records {
                        let (topic, reason) = (topic.clone(), reason.clone());
                        self.pending.push_back(Event::Lost { topic, log_time: entry.log_time, reason });
                    }
                }
            }
            Ok(Record::DataEnd(_)) | Ok(Record::Footer(_)) => self.done = true,
            Ok(record) => {
                self.lost_chunk = None;
                self.take(record, pos);
            }
            Err(e) if opcode == op::CHUNK => self.skip_chunk(format!("chunk at byte {pos} is malformed: {e}")),
            Err(e) => tracing::warn!("MCAP {} record at byte {pos} skipped: {e}", record_name(opcode)),
        }
    }

    /// The topic of a channel, or a description when it was never declared.
    fn topic(&self, channel_id: u16) -> String {
        self.channels.get(channel_id).map(|c| c.topic.clone()).unwrap_or_else(|| format!("<channel {channel_id}>"))
    }

    /// Handles a schema, channel or message record (top level or inside a chunk).
    fn take(&mut self, record: Record<'_>, pos: usize) {
        match record {
            Record::Schema { header, data } => {
                if let Err(e) = self.channels.add_schema(header, Cow::Owned(data.into_owned())) {
                    tracing::warn!("MCAP schema record at byte {pos} skipped: {e}");
                }
            }
            Record::Channel(channel) => {
                if let Err(e) = self.channels.add_channel(channel) {
                    tracing::warn!("MCAP channel record at byte {pos} skipped: {e}");
                }
            }
            Record::Message { header, data } => match self.channels.get(header.channel_id) {
                Some(channel) => self.pending.push_back(Event::Message(message(channel, &header, data))),
                None => self.pending.push_back(Event::Lost {
                    topic: format!("<channel {}>", header.channel_id),
                    log_time: header.log_time,
                    reason: format!(
                        "its channel {} was never declared (the channel record is missing or damaged)",
                        header.channel_id
                    ),
                }),
            },
            _ => {}
        }
    }

    fn skip_chunk(&mut self, reason: String) {
        tracing::warn!("{reason}");
        self.lost_chunk = Some(reason);
    }

    /// A whole chunk: decompressed, checked against its CRC, then its records taken in order.
    fn chunk(&mut self, pos: usize, header: ChunkHeader, data: &[u8]) {
        self.lost_chunk = None;
        let records = match decompress(&header, data) {
            Ok(r) if r.len() as u64 != header.uncompressed_size => {
                let (got, want) = (r.len(), header.uncompressed_size);
                return self.skip_chunk(format!("chunk at byte {pos} decompresses to {got} bytes, not {want}"));
            }
            Ok(r) => r,
            Err(e) => return self.skip_chunk(format!("chunk at byte {pos} does not decompress: {e}")),
        };
        let crc = crc32fast::hash(&records);
        if header.uncompressed_crc != 0 && crc != header.uncompressed_crc {
            let saved = header.uncompressed_crc;
            return self
                .skip_chunk(format!("chunk at byte {pos} has a bad CRC (saved {saved:#010x}, computed {crc:#010x})"));
        }
        // A scan usually fills its chunk, as the chunk's last record: it takes the chunk's
        // buffer instead of a copy of its data (tens of MB, and as many fresh pages).
        let last = last_large_message(&records);
        if let Err(e) = self.chunk_records(pos, &records[..last.unwrap_or(records.len())]) {
            // The records before the damage are taken; the rest of the chunk is lost.
            tracing::warn!("chunk at byte {pos}: {e}");
            return;
        }
        if let Some(at) = last {
            self.take_last_message(pos, records, at);
        }
    }

    /// The message record at `at`, the last of the chunk's `records`, taking their buffer.
    fn take_last_message(&mut self, pos: usize, records: Vec<u8>, at: usize) {
        let body = &records[at + RECORD_PREFIX..];
        let parsed =
            lengths::check(op::MESSAGE, body).and_then(|()| parse_record(op::MESSAGE, body).map_err(|e| e.to_string()));
        let (header, len) = match parsed {
            Ok(Record::Message { header, data }) => (header, data.len()),
            Ok(_) => return,
            Err(e) => return tracing::warn!("chunk at byte {pos}: {e}"),
        };
        let mut data = records;
        // The message's data ends the record, which ends the chunk.
        data.drain(..data.len() - len);
        self.take(Record::Message { header, data: Cow::Owned(data) }, pos);
    }

    /// The records inside a chunk's uncompressed data, up to the first that does not parse or
    /// is incomplete (the error says which).
    fn chunk_records(&mut self, pos: usize, mut records: &[u8]) -> Result<(), String> {
        while !records.is_empty() {
            if records.len() < RECORD_PREFIX {
                return Err(format!("{} bytes left, less than a record header", records.len()));
            }
            let opcode = records[0];
            let mut length = [0u8; 8];
            length.copy_from_slice(&records[1..RECORD_PREFIX]);
            let length = u64::from_le_bytes(length);
            let body = &records[RECORD_PREFIX..];
            if length > body.len() as u64 {
                return Err(format!("a {} record of {length} bytes with {} left", record_name(opcode), body.len()));
            }
            if matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
                let body = &body[..length as usize];
                lengths::check(opcode, body)?;
                let record = parse_record(opcode, body).map_err(|e| e.to_string())?;
                self.take(record, pos);
            }
            records = &body[length as usize..];
        }
        Ok(())
    }

    /// A chunk cut by the end of the file: its header, then as much of its records as the
    /// bytes present decompress to.
    fn partial_chunk(&mut self, pos: usize, body: &[u8]) {
        let Some((header, data)) = chunk_header(body) else {
            return;
        };
        let mut out = Vec::new();
        let limit = header.uncompressed_size.min(MAX_CHUNK_BYTES);
        let result = match header.compression.as_str() {
            "" => {
                out.extend_from_slice(&data[..data.len().min(limit as usize)]);
                Ok(0)
            }
            "zstd" => zstd::stream::read::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out)),
            "lz4" => lz4::Decoder::new(data).and_then(|d| d.take(limit).read_to_end(&mut out)),
            _ => return,
        };
        // A cut stream ends in an error; what came out before it is good data.
        let _ = result;
        let before = self.pending.len();
        let _ = self.chunk_records(pos, &out);
        let recovered = self.pending.len() - before;
        if recovered > 0 {
            tracing::info!("recovered {recovered} message(s) from the chunk cut at the end of the file");
        }
    }
}

/// The file's summary section, when it has one that reads (its length prefixes checked first).
pub fn summary(bytes: &[u8]) -> Option<Summary> {
    lengths::check_summary(bytes).ok()?;
    Summary::read(bytes).ok().flatten()
}

/// The message of a record, owning its data (the chunk's buffer is dropped after it).
fn message(
    channel: Arc<Channel<'static>>,
    header: &mcap::records::MessageHeader,
    data: Cow<'_, [u8]>,
) -> Message<'static> {
    Message {
        channel,
        sequence: header.sequence,
        log_time: header.log_time,
        publish_time: header.publish_time,
        data: Cow::Owned(data.into_owned()),
    }
}

/// Where the last record of a chunk's `records` starts, when it is a message holding more than
/// half of them (a scan). Only the framing is read; the record is parsed when taken.
fn last_large_message(records: &[u8]) -> Option<usize> {
    let mut at = 0usize;
    loop {
        let prefix = records.get(at..at.checked_add(RECORD_PREFIX)?)?;
        let length = usize::try_from(u64::from_le_bytes(prefix[1..].try_into().ok()?)).ok()?;
        let end = at.checked_add(RECORD_PREFIX)?.checked_add(length)?;
        if end == records.len() {
            return (prefix[0] == op::MESSAGE && 2 * length > records.len()).then_some(at);
        }
        if end > records.len() {
            return None;
        }
        at = end;
    }
}

/// A chunk's records, decompressed, with nothing allocated beyond what the data plausibly
/// yields (see [`PLAUSIBLE_RATIO`]).
fn decompress(header: &ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    let want = header.uncompressed_size;
    if want > MAX_CHUNK_BYTES {
        return Err(format!("it declares {want} bytes uncompressed, more than the {MAX_CHUNK_BYTES} accepted"));
    }
    // One byte more than declared, to notice a chunk that inflates beyond its size.
    let limit = want + 1;
    // Room for the declared size up front (growing by doubling copies and faults in the
    // whole buffer again and again), but only where it is a size the data could plausibly
    // inflate to: a damaged size field gets what the data yields.
    let mut out = Vec::new();
    if want <= data.len() as u64 * PLAUSIBLE_RATIO {
        let _ = out.try_reserve_exact(limit as usize);
    }
    match header.compression.as_str() {
        "" => out.extend_from_slice(data),
        "zstd" => {
            let decoder = zstd::stream::read::Decoder::new(data).map_err(|e| format!("zstd: {e}"))?;
            decoder.take(limit).read_to_end(&mut out).map_err(|e| format!("zstd: {e}"))?;
        }
        "lz4" => {
            let decoder = lz4::Decoder::new(data).map_err(|e| format!("lz4: {e}"))?;
            decoder.take(limit).read_to_end(&mut out).map_err(|e| format!("lz4: {e}"))?;
        }
        other => return Err(format!("unknown compression {other:?}")),
    }
    Ok(out)
}

/// The fixed part of a chunk record's body and the compressed bytes after it (as many as are
/// present).
fn chunk_header(body: &[u8]) -> Option<(ChunkHeader, &[u8])> {
    let u64_at = |at: usize| Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?));
    let u32_at = |at: usize| Some(u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?));
    let (start, end, uncompressed_size) = (u64_at(0)?, u64_at(8)?, u64_at(16)?);
    let crc = u32_at(24)?;
    let name_len = u32_at(28)? as usize;
    let name = body.get(32..32usize.checked_add(name_len)?)?;
    let compression = String::from_utf8(name.to_vec()).ok()?;
    let size_at = 32 + name_len;
    let compressed_size = u64_at(size_at)?;
    let data = &body[size_at + 8..];
    let data = &data[..data.len().min(usize::try_from(compressed_size).unwrap_or(usize::MAX))];
    let header = ChunkHeader {
        message_start_time: start,
        message_end_time: end,
        uncompressed_size,
        uncompressed_crc: crc,
        compression,
        compressed_size,
    };
    Some((header, data))
}

/// A record's kind by its opcode, for messages.
fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::STATISTICS => "statistics",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body_len: usize) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&(body_len as u64).to_le_bytes());
        r.resize(RECORD_PREFIX + body_len, 7);
        r
    }

    #[test]
    fn only_a_final_message_filling_most_of_its_chunk_takes_the_buffer() {
        let small = record(op::MESSAGE, 10);
        let big = record(op::MESSAGE, 100);
        let chunk = |records: &[&Vec<u8>]| records.iter().flat_map(|r| r.iter().copied()).collect::<Vec<u8>>();
        assert_eq!(last_large_message(&chunk(&[&small, &small, &big])), Some(2 * small.len()));
        assert_eq!(last_large_message(&chunk(&[&big])), Some(0));
        // Not last, not most of the chunk, not a message, or framing that does not end at the
        // chunk's end: the records are taken one by one, copied.
        assert_eq!(last_large_message(&chunk(&[&big, &small])), None);
        let many_small = [&small; 9];
        assert_eq!(last_large_message(&chunk(&[&many_small[..], &[&big]].concat())), None);
        assert_eq!(last_large_message(&chunk(&[&small, &record(op::SCHEMA, 100)])), None);
        let mut cut = chunk(&[&small, &big]);
        cut.pop();
        assert_eq!(last_large_message(&cut), None);
        assert_eq!(last_large_message(&[]), None);
    }
}
