//! The MCAP byte layout at the daemon's rate: chunked, zstd, indexed, with a summary.
//!
//! The `mcap` crate's writer streams every record of a chunk through zstd's streaming API in
//! several small writes, keeps its message indexes in a `BTreeMap` per chunk and seeks back over
//! each chunk header. At a thousand devices (640 k messages/s) that cost about 1 µs per message,
//! most of the daemon's budget. Here a chunk is built in one buffer (a message is one
//! `extend_from_slice`), indexed in a vector per channel, compressed in one call with a reused
//! zstd context and written with one `write_all`; file offsets are counted, never asked for, so
//! the sink needs no `Seek`. The records are the `mcap` crate's own types, serialised with its
//! `binrw` layouts, and every test reads the files back with the `mcap` crate's reader.

use std::io::{self, Cursor, Write};

use binrw::BinWrite;
use mcap::records::{
    ChunkIndex, DataEnd, Footer, Header, MessageIndexEntry, MetadataIndex, SchemaHeader,
    Statistics, SummaryOffset, op,
};

/// `Channel`, `Metadata` and the other record bodies as the `mcap` crate lays them out.
use mcap::records::{Channel as ChannelRecord, Metadata};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Opcode (1) + record length (8) + channel id (2) + sequence (4) + log and publish time (8 + 8).
const MESSAGE_HEADER_LEN: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// Writes one MCAP file sequentially to `out`.
pub(crate) struct McapSink<W: Write> {
    out: W,
    /// File offset of the next byte of `pending`.
    pos: u64,
    /// Data-section bytes not yet handed to `out` (records outside chunks, closed chunks).
    pending: Vec<u8>,
    data_crc: crc32fast::Hasher,
    chunk: OpenChunk,
    chunk_target: usize,
    compressor: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    index_buf: Vec<u8>,
    /// Summary material: schema and channel records as written, per-channel message counts.
    schemas: Vec<u8>,
    channels: Vec<u8>,
    channel_counts: Vec<u64>,
    schema_count: u16,
    /// The summary's chunk index records, encoded as they are made (10 bytes per channel in
    /// each chunk, instead of a `ChunkIndex` with a `BTreeMap` each). They stay in memory until
    /// the summary is written, so their size is capped (`index_limit`): a thousand devices in
    /// 1 MiB chunks grew the daemon by ≈ 8 MB per second of recording. While they are under the
    /// cap every chunk is indexed; past it none is (see [`indexing`](Self::indexing)).
    chunk_index_records: Vec<u8>,
    chunk_count: u32,
    /// Size of `chunk_index_records` past which chunks are written without message indexes.
    index_limit: usize,
    /// Chunks written without message indexes.
    unindexed_chunks: u64,
    metadata_indexes: Vec<MetadataIndex>,
    message_count: u64,
    bounds: Option<(u64, u64)>,
}

/// The chunk being filled: uncompressed records and their message index per channel.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    bounds: Option<(u64, u64)>,
    /// Entries per channel id; `touched` lists the ids with entries in this chunk.
    index: Vec<Vec<MessageIndexEntry>>,
    touched: Vec<u16>,
}

/// Appends record `opcode` with the body written by `body`, patching its length.
fn record(
    buf: &mut Vec<u8>,
    opcode: u8,
    body: impl FnOnce(&mut Vec<u8>) -> io::Result<()>,
) -> io::Result<()> {
    buf.push(opcode);
    let len_at = buf.len();
    buf.extend_from_slice(&[0; 8]);
    body(buf)?;
    let len = (buf.len() - len_at - 8) as u64;
    buf[len_at..len_at + 8].copy_from_slice(&len.to_le_bytes());
    Ok(())
}

/// Appends `value` in the `mcap` crate's little-endian layout.
fn put<T>(buf: &mut Vec<u8>, value: &T) -> io::Result<()>
where
    T: for<'a> BinWrite<Args<'a> = ()>,
{
    let mut c = Cursor::new(buf);
    c.set_position(c.get_ref().len() as u64);
    value.write_le(&mut c).map_err(binrw_io)
}

fn binrw_io(e: binrw::Error) -> io::Error {
    match e {
        binrw::Error::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

fn put_bytes_u32(buf: &mut Vec<u8>, data: &[u8]) -> io::Result<()> {
    let len = u32::try_from(data.len())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "record field over 4 GiB"))?;
    buf.extend_from_slice(&len.to_le_bytes());
    buf.extend_from_slice(data);
    Ok(())
}

/// Appends one record of `opcode` per item.
fn records<T>(buf: &mut Vec<u8>, opcode: u8, items: &[T]) -> io::Result<()>
where
    T: for<'a> BinWrite<Args<'a> = ()>,
{
    for it in items {
        record(buf, opcode, |b| put(b, it))?;
    }
    Ok(())
}

/// The summary section being built, with the offset of each group of records in it.
#[derive(Default)]
struct SummaryBuf {
    /// File offset of the summary's first byte.
    start: u64,
    bytes: Vec<u8>,
    offsets: Vec<SummaryOffset>,
}

impl SummaryBuf {
    /// Appends the group of `opcode` records written by `f` (no offset for an empty group).
    fn group(
        &mut self,
        opcode: u8,
        f: impl FnOnce(&mut Vec<u8>) -> io::Result<()>,
    ) -> io::Result<()> {
        let at = self.bytes.len();
        f(&mut self.bytes)?;
        if self.bytes.len() > at {
            self.offsets.push(SummaryOffset {
                group_opcode: opcode,
                group_start: self.start + at as u64,
                group_length: (self.bytes.len() - at) as u64,
            });
        }
        Ok(())
    }
}

fn widen(bounds: &mut Option<(u64, u64)>, t: u64) {
    *bounds = Some(match *bounds {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    });
}

impl<W: Write> McapSink<W> {
    /// Writes the magic and the header record.
    pub(crate) fn new(
        out: W,
        library: &str,
        chunk_target: usize,
        zstd_level: i32,
        index_limit: usize,
    ) -> io::Result<Self> {
        let mut sink = Self {
            out,
            pos: 0,
            pending: Vec::with_capacity(chunk_target + 4096),
            data_crc: crc32fast::Hasher::new(),
            chunk: OpenChunk {
                records: Vec::with_capacity(chunk_target + 4096),
                ..OpenChunk::default()
            },
            chunk_target,
            compressor: zstd::bulk::Compressor::new(zstd_level)?,
            compressed: Vec::new(),
            index_buf: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            channel_counts: Vec::new(),
            schema_count: 0,
            chunk_index_records: Vec::new(),
            chunk_count: 0,
            index_limit,
            unindexed_chunks: 0,
            metadata_indexes: Vec::new(),
            message_count: 0,
            bounds: None,
        };
        sink.pending.extend_from_slice(MAGIC);
        let header = Header {
            profile: String::new(),
            library: library.to_string(),
        };
        record(&mut sink.pending, op::HEADER, |b| put(b, &header))?;
        Ok(sink)
    }

    /// Adds a schema (ids from 1); its record goes to the data section now and to the summary.
    pub(crate) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> io::Result<u16> {
        let id = self
            .schema_count
            .checked_add(1)
            .ok_or_else(|| io::Error::other("more than 65535 schemas"))?;
        let header = SchemaHeader {
            id,
            name: name.to_string(),
            encoding: encoding.to_string(),
        };
        let start = self.schemas.len();
        record(&mut self.schemas, op::SCHEMA, |b| {
            put(b, &header)?;
            put_bytes_u32(b, data)
        })?;
        self.pending.extend_from_slice(&self.schemas[start..]);
        self.schema_count = id;
        Ok(id)
    }

    /// Adds a channel (ids from 0) on `schema_id` (0 = schema-less).
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> io::Result<u16> {
        // u16::MAX stays free: the recorder's channel tables use it for "none".
        let id = u16::try_from(self.channel_counts.len())
            .ok()
            .filter(|&id| id != u16::MAX)
            .ok_or_else(|| io::Error::other("more than 65535 channels"))?;
        let channel = ChannelRecord {
            id,
            schema_id,
            topic: topic.to_string(),
            message_encoding: message_encoding.to_string(),
            metadata: metadata.clone(),
        };
        let start = self.channels.len();
        record(&mut self.channels, op::CHANNEL, |b| put(b, &channel))?;
        self.pending.extend_from_slice(&self.channels[start..]);
        self.channel_counts.push(0);
        self.chunk.index.push(Vec::new());
        Ok(id)
    }

    /// Appends a message whose data `encode` appends straight to the chunk (about `len_hint`
    /// bytes, reserved with the record header: no copy of the message), closing the chunk first
    /// when it is full. `channel_id` must come from [`add_channel`](Self::add_channel).
    pub(crate) fn write_message_with(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        len_hint: usize,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> io::Result<()> {
        let ch = usize::from(channel_id);
        if ch >= self.channel_counts.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("message on unknown channel {channel_id}"),
            ));
        }
        if self.chunk.records.len() >= self.chunk_target {
            self.close_chunk()?;
        }
        let indexing = self.indexing();
        let c = &mut self.chunk;
        if indexing {
            let entries = &mut c.index[ch];
            if entries.is_empty() {
                c.touched.push(channel_id);
            }
            entries.push(MessageIndexEntry {
                log_time,
                offset: c.records.len() as u64,
            });
        }
        widen(&mut c.bounds, log_time);
        let r = &mut c.records;
        r.reserve(MESSAGE_HEADER_LEN + len_hint);
        let start = r.len();
        r.push(op::MESSAGE);
        // The record length is patched in once the data is there.
        r.extend_from_slice(&0u64.to_le_bytes());
        r.extend_from_slice(&channel_id.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(&publish_time.to_le_bytes());
        encode(r);
        let len = (r.len() - start - 9) as u64;
        r[start + 1..start + 9].copy_from_slice(&len.to_le_bytes());
        self.channel_counts[ch] += 1;
        self.message_count += 1;
        widen(&mut self.bounds, log_time);
        Ok(())
    }

    /// Whether the open chunk gets message indexes: its channels' entries are only collected
    /// while the summary's chunk index is under the cap. That index grows only when a chunk
    /// closes, so the answer holds for a whole chunk.
    fn indexing(&self) -> bool {
        self.chunk_index_records.len() < self.index_limit
    }

    /// Writes a metadata record to the data section (after the open chunk, which it closes)
    /// and hands it to `out` at once.
    pub(crate) fn write_metadata(&mut self, metadata: &Metadata) -> io::Result<()> {
        self.close_chunk()?;
        let offset = self.pos + self.pending.len() as u64;
        record(&mut self.pending, op::METADATA, |b| put(b, metadata))?;
        self.metadata_indexes.push(MetadataIndex {
            offset,
            length: self.pos + self.pending.len() as u64 - offset,
            name: metadata.name.clone(),
        });
        self.write_pending()
    }

    /// Closes the open chunk (if it holds anything) and hands everything to `out`, flushed.
    pub(crate) fn flush(&mut self) -> io::Result<()> {
        self.close_chunk()?;
        self.write_pending()?;
        self.out.flush()
    }

    fn write_pending(&mut self) -> io::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        self.out.write_all(&self.pending)?;
        self.data_crc.update(&self.pending);
        self.pos += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }

    fn close_chunk(&mut self) -> io::Result<()> {
        let Some((start, end)) = self.chunk.bounds else {
            return Ok(());
        };
        let raw = &self.chunk.records;
        self.compressed.clear();
        self.compressed.reserve(zstd::compress_bound(raw.len()));
        self.compressor
            .compress_to_buffer(raw, &mut self.compressed)?;
        let chunk_start = self.pos + self.pending.len() as u64;
        let header = mcap::records::ChunkHeader {
            message_start_time: start,
            message_end_time: end,
            uncompressed_size: raw.len() as u64,
            uncompressed_crc: crc32fast::hash(raw),
            compression: "zstd".to_string(),
            compressed_size: self.compressed.len() as u64,
        };
        let compressed = &self.compressed;
        record(&mut self.pending, op::CHUNK, |b| {
            put(b, &header)?;
            b.extend_from_slice(compressed);
            Ok(())
        })?;
        let chunk_length = self.pos + self.pending.len() as u64 - chunk_start;
        // Message indexes in channel order, as the `mcap` crate writes them.
        self.chunk.touched.sort_unstable();
        // A chunk past the cap has no entries and no touched channels: no message indexes.
        if !self.indexing() {
            self.unindexed_chunks += 1;
        }
        let mut offsets = Vec::with_capacity(self.chunk.touched.len());
        let index_start = self.pos + self.pending.len() as u64;
        for &ch in &self.chunk.touched {
            let entries = &mut self.chunk.index[usize::from(ch)];
            offsets.push((ch, self.pos + self.pending.len() as u64));
            let buf = &mut self.index_buf;
            buf.clear();
            buf.extend_from_slice(&ch.to_le_bytes());
            buf.extend_from_slice(&((entries.len() * 16) as u32).to_le_bytes());
            for e in entries.iter() {
                buf.extend_from_slice(&e.log_time.to_le_bytes());
                buf.extend_from_slice(&e.offset.to_le_bytes());
            }
            entries.clear();
            let body = &self.index_buf;
            record(&mut self.pending, op::MESSAGE_INDEX, |b| {
                b.extend_from_slice(body);
                Ok(())
            })?;
        }
        let message_index_length = self.pos + self.pending.len() as u64 - index_start;
        // Sorted already: collecting builds the map in bulk instead of one insert per channel.
        let index = ChunkIndex {
            message_start_time: start,
            message_end_time: end,
            chunk_start_offset: chunk_start,
            chunk_length,
            message_index_offsets: offsets.into_iter().collect(),
            message_index_length,
            compression: "zstd".to_string(),
            compressed_size: self.compressed.len() as u64,
            uncompressed_size: self.chunk.records.len() as u64,
        };
        record(&mut self.chunk_index_records, op::CHUNK_INDEX, |b| {
            put(b, &index)
        })?;
        self.chunk_count += 1;
        self.chunk.touched.clear();
        self.chunk.records.clear();
        self.chunk.bounds = None;
        // A closed chunk goes out at once: what the kernel holds survives a `kill -9`.
        self.write_pending()
    }

    /// Closes the data section and writes the summary (schemas, channels, statistics, chunk
    /// and metadata indexes, their offsets) and the footer. Returns the output, flushed, and
    /// the number of chunks written without message indexes.
    pub(crate) fn finish(mut self) -> io::Result<(W, u64)> {
        self.close_chunk()?;
        self.write_pending()?;
        // The data section's CRC covers every byte before the DataEnd record, magic included.
        let crc = std::mem::take(&mut self.data_crc).finalize();
        record(&mut self.pending, op::DATA_END, |b| {
            put(
                b,
                &DataEnd {
                    data_section_crc: crc,
                },
            )
        })?;
        let mut summary = SummaryBuf {
            start: self.pos + self.pending.len() as u64,
            ..SummaryBuf::default()
        };
        summary.group(op::SCHEMA, |b| {
            b.extend_from_slice(&self.schemas);
            Ok(())
        })?;
        summary.group(op::CHANNEL, |b| {
            b.extend_from_slice(&self.channels);
            Ok(())
        })?;
        let (start, end) = self.bounds.unwrap_or((0, 0));
        let stats = Statistics {
            message_count: self.message_count,
            schema_count: self.schema_count,
            channel_count: self.channel_counts.len() as u32,
            attachment_count: 0,
            metadata_count: self.metadata_indexes.len() as u32,
            chunk_count: self.chunk_count,
            message_start_time: start,
            message_end_time: end,
            channel_message_counts: self
                .channel_counts
                .iter()
                .enumerate()
                .filter(|(_, n)| **n > 0)
                .map(|(id, n)| (id as u16, *n))
                .collect(),
        };
        summary.group(op::STATISTICS, |b| records(b, op::STATISTICS, &[stats]))?;
        summary.group(op::CHUNK_INDEX, |b| {
            b.extend_from_slice(&self.chunk_index_records);
            Ok(())
        })?;
        summary.group(op::METADATA_INDEX, |b| {
            records(b, op::METADATA_INDEX, &self.metadata_indexes)
        })?;
        let summary_offset_start = summary.start + summary.bytes.len() as u64;
        records(&mut summary.bytes, op::SUMMARY_OFFSET, &summary.offsets)?;
        // The footer's CRC covers the summary through the footer's own offset fields: the
        // footer is laid out with a zero CRC, which is then patched in.
        let mut footer = Vec::with_capacity(29);
        let fields = Footer {
            summary_start: summary.start,
            summary_offset_start,
            summary_crc: 0,
        };
        record(&mut footer, op::FOOTER, |b| put(b, &fields))?;
        let crc_at = footer.len() - 4;
        let mut h = crc32fast::Hasher::new();
        h.update(&summary.bytes);
        h.update(&footer[..crc_at]);
        footer[crc_at..].copy_from_slice(&h.finalize().to_le_bytes());
        self.pending.extend_from_slice(&summary.bytes);
        self.pending.extend_from_slice(&footer);
        self.pending.extend_from_slice(MAGIC);
        self.out.write_all(&self.pending)?;
        self.pending.clear();
        self.out.flush()?;
        Ok((self.out, self.unindexed_chunks))
    }
}
