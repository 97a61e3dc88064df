//! A tolerant, streaming pass over an MCAP file: every readable record is handed to a callback,
//! every problem becomes an [`Issue`] with its byte offset, and nothing in the file can make it
//! panic or allocate more than [`RECORD_LIMIT`] at a time.
//!
//! Top-level records are framed here (opcode, length, body); each chunk is handed to the `mcap`
//! crate's sans-IO linear reader on its own, so a bad chunk costs only its own messages. An
//! unfinished last chunk (the writer died while it was open) is read as far as its bytes go. After
//! garbage the scan resynchronises at the next plausible chunk record.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{Record, Statistics, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::{Error, RECORD_LIMIT, Result};

/// How bad an [`Issue`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The file is readable but unusual (e.g. decreasing log times).
    Warning,
    /// Part of the file is missing or unreadable.
    Error,
}

/// One problem found in a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    /// How bad.
    pub severity: Severity,
    /// Byte offset of the record concerned, when there is one.
    pub offset: Option<u64>,
    /// What is wrong, in words.
    pub message: String,
}

impl std::fmt::Display for Issue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sev = match self.severity {
            Severity::Warning => "warning",
            Severity::Error => "error",
        };
        match self.offset {
            Some(o) => write!(f, "{sev}: at byte {o}: {}", self.message),
            None => write!(f, "{sev}: {}", self.message),
        }
    }
}

/// Which part of the file a record came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Section {
    /// The data section (before `DataEnd`).
    Data,
    /// The summary section (after `DataEnd`: repeated schemas and channels, indexes, statistics).
    Summary,
}

/// Where a record handed to the callback lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Place {
    /// Byte offset of the record, or of its chunk.
    pub offset: u64,
    /// Offset of the enclosing chunk, for records read out of one.
    pub chunk: Option<u64>,
    /// Data or summary section.
    pub section: Section,
}

/// Per-compression chunk totals.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CompressionStats {
    /// Chunks read.
    pub chunks: u64,
    /// Compressed bytes.
    pub compressed: u64,
    /// Uncompressed bytes.
    pub uncompressed: u64,
}

/// What a scan found, besides the records.
#[derive(Debug, Clone, Default)]
pub struct ScanStats {
    /// File size, bytes.
    pub file_len: u64,
    /// `Header` record: (profile, library).
    pub header: Option<(String, String)>,
    /// Chunks whose records were all read.
    pub chunks_ok: u64,
    /// Chunks dropped (bad CRC, undecodable) or cut short.
    pub chunks_bad: u64,
    /// Totals per compression name (`""` = none) over readable chunks.
    pub compression: BTreeMap<String, CompressionStats>,
    /// Messages read out of an unfinished trailing chunk.
    pub messages_from_unfinished_chunk: u64,
    /// Whether the file ended inside a record (a crash or a cut copy).
    pub truncated: bool,
    /// `DataEnd` seen.
    pub data_end: bool,
    /// `Footer` seen.
    pub footer: bool,
    /// The closing magic bytes seen after the footer.
    pub end_magic: bool,
    /// Bytes skipped as unreadable while resynchronising.
    pub bytes_skipped: u64,
    /// Whether data-section content (messages, schemas, channels, metadata) was unreadable, as
    /// opposed to only the summary or footer missing.
    pub data_lost: bool,
    /// The summary's `Statistics` record, if any.
    pub statistics: Option<Statistics>,
    /// Problems, in file order (at most [`MAX_ISSUES`]).
    pub issues: Vec<Issue>,
    /// Problems beyond [`MAX_ISSUES`], counted only.
    pub issues_dropped: u64,
}

/// Issues kept per scan; later ones are only counted, so a hostile file cannot fill memory.
pub const MAX_ISSUES: usize = 1000;

impl ScanStats {
    /// Records a problem.
    pub fn push_issue(&mut self, severity: Severity, offset: Option<u64>, message: String) {
        if self.issues.len() < MAX_ISSUES {
            self.issues.push(Issue {
                severity,
                offset,
                message,
            });
        } else {
            self.issues_dropped += 1;
        }
    }

    /// Whether any issue is an error.
    pub fn has_errors(&self) -> bool {
        self.issues.iter().any(|i| i.severity == Severity::Error) || self.issues_dropped > 0
    }
}

const MAGIC: &[u8] = mcap::MAGIC;
/// opcode + length.
const RECORD_HEAD: u64 = 9;
/// Chunk header fields before the compression string's bytes.
const CHUNK_FIXED: usize = 8 + 8 + 8 + 4 + 4;

fn opcode_name(op: u8) -> String {
    let name = match op {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        0x80..=0xff => "private record",
        _ => return format!("invalid opcode 0x{op:02x}"),
    };
    name.to_string()
}

/// Records whose loss loses recorded content (indexes, statistics and the footer can be rebuilt).
fn carries_data(opcode: u8) -> bool {
    matches!(
        opcode,
        op::SCHEMA | op::CHANNEL | op::MESSAGE | op::CHUNK | op::ATTACHMENT | op::METADATA | 0x80
            ..=0xff
    )
}

fn known_opcode(op: u8) -> bool {
    matches!(op, op::HEADER..=op::DATA_END | 0x80..=0xff)
}

fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)?.try_into().ok().map(u32::from_le_bytes)
}

fn le_u64(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at + 8)?.try_into().ok().map(u64::from_le_bytes)
}

/// `mcap::parse_record`, guarded: its attachment parser slices without checking lengths.
fn parse(opcode: u8, body: &[u8]) -> mcap::McapResult<Record<'_>> {
    if opcode == op::ATTACHMENT {
        let sane = (|| {
            let n1 = le_u32(body, 16)? as usize;
            let n2 = le_u32(body, 20usize.checked_add(n1)?)? as usize;
            let at = 24usize.checked_add(n1)?.checked_add(n2)?;
            let len = le_u64(body, at)?;
            let end = (at as u64)
                .checked_add(8)?
                .checked_add(len)?
                .checked_add(4)?;
            (end <= body.len() as u64).then_some(())
        })();
        if sane.is_none() {
            return Err(mcap::McapError::UnexpectedEof);
        }
    }
    mcap::parse_record(opcode, body)
}

/// The chunk header fields we need, read by hand so an unfinished chunk can be parsed too.
struct ChunkHead {
    start: u64,
    end: u64,
    uncompressed_size: u64,
    compression: String,
    compressed_size: u64,
    /// Header length in the body (before the compressed data).
    len: usize,
}

fn chunk_head(body: &[u8]) -> Option<ChunkHead> {
    let n = le_u32(body, 28)? as usize;
    let name = body.get(CHUNK_FIXED..CHUNK_FIXED.checked_add(n)?)?;
    let compression = std::str::from_utf8(name).ok()?.to_string();
    let len = CHUNK_FIXED + n + 8;
    Some(ChunkHead {
        start: le_u64(body, 0)?,
        end: le_u64(body, 8)?,
        uncompressed_size: le_u64(body, 16)?,
        compression,
        compressed_size: le_u64(body, CHUNK_FIXED + n)?,
        len,
    })
}

/// Scans the MCAP file at `path`. Fails only when the file cannot be read or is not MCAP; any
/// damage after the magic is reported in [`ScanStats::issues`].
pub fn scan<F>(path: &Path, on_record: F) -> Result<ScanStats>
where
    F: FnMut(&Record<'_>, Place),
{
    let file = File::open(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    scan_reader(BufReader::with_capacity(256 * 1024, file), path, on_record)
}

/// [`scan`] over any seekable reader; `name` is used in errors.
pub fn scan_reader<R, F>(mut r: R, name: &Path, mut on_record: F) -> Result<ScanStats>
where
    R: Read + Seek,
    F: FnMut(&Record<'_>, Place),
{
    let io = |source| Error::Io {
        path: name.to_path_buf(),
        source,
    };
    let file_len = r.seek(SeekFrom::End(0)).map_err(io)?;
    r.seek(SeekFrom::Start(0)).map_err(io)?;
    let mut magic = [0u8; 8];
    let got = read_up_to(&mut r, &mut magic).map_err(io)?;
    if got < MAGIC.len() || magic != MAGIC {
        return Err(Error::NotMcap {
            path: name.to_path_buf(),
            what: if got == 0 {
                "the file is empty".into()
            } else {
                format!("it starts with {:02x?}, not the MCAP magic", &magic[..got])
            },
        });
    }
    let mut s = ScanStats {
        file_len,
        ..ScanStats::default()
    };
    let mut pos = MAGIC.len() as u64;
    let mut section = Section::Data;
    let mut body = Vec::new();
    let mut first = true;
    loop {
        let remaining = file_len - pos;
        if remaining == 0 {
            if !s.footer {
                s.truncated = true;
                s.push_issue(
                    Severity::Error,
                    Some(pos),
                    "file ends without a footer: the writer did not finish (killed, crashed or still running); `recover` rebuilds it".into(),
                );
            }
            break;
        }
        if remaining < RECORD_HEAD {
            s.truncated = true;
            // Unknown record: in the data section it may have been a chunk.
            s.data_lost |= section == Section::Data;
            s.push_issue(
                Severity::Error,
                Some(pos),
                format!("file ends {remaining} bytes into a record header"),
            );
            break;
        }
        let mut head = [0u8; 9];
        r.read_exact(&mut head).map_err(io)?;
        let opcode = head[0];
        let len = u64::from_le_bytes([
            head[1], head[2], head[3], head[4], head[5], head[6], head[7], head[8],
        ]);
        let avail = remaining - RECORD_HEAD;
        if first && opcode != op::HEADER {
            s.push_issue(
                Severity::Error,
                Some(pos),
                format!("first record is {} instead of Header", opcode_name(opcode)),
            );
        }
        first = false;
        if !known_opcode(opcode) {
            s.push_issue(
                Severity::Error,
                Some(pos),
                format!(
                    "{}: the data here is not an MCAP record",
                    opcode_name(opcode)
                ),
            );
            match resync(&mut r, pos + 1, file_len).map_err(io)? {
                Some(next) => {
                    skip_note(&mut s, pos, next);
                    pos = next;
                    r.seek(SeekFrom::Start(pos)).map_err(io)?;
                    continue;
                }
                None => {
                    s.bytes_skipped += file_len - pos;
                    s.data_lost |= section == Section::Data;
                    s.truncated = true;
                    break;
                }
            }
        }
        if len > avail {
            // Either the file was cut here, or the length field is damaged: a plausible chunk
            // further on means damage, and the scan goes on from there.
            if let Some(n) = resync(&mut r, pos + 1, file_len).map_err(io)? {
                s.push_issue(
                    Severity::Error,
                    Some(pos),
                    format!(
                        "{} record declares {len} bytes, more than the {avail} left in the file",
                        opcode_name(opcode)
                    ),
                );
                skip_note(&mut s, pos, n);
                pos = n;
                r.seek(SeekFrom::Start(pos)).map_err(io)?;
                continue;
            }
            r.seek(SeekFrom::Start(pos + RECORD_HEAD)).map_err(io)?;
            s.truncated = true;
            s.data_lost |= section == Section::Data && carries_data(opcode);
            if opcode == op::CHUNK {
                let n = avail.min(RECORD_LIMIT);
                read_body(&mut r, &mut body, n).map_err(io)?;
                unfinished_chunk(&body, pos, len, avail, &mut s, &mut on_record);
            } else {
                s.push_issue(
                    Severity::Error,
                    Some(pos),
                    format!(
                        "file ends inside a {} record: it declares {len} bytes, {avail} are left",
                        opcode_name(opcode)
                    ),
                );
            }
            break;
        }
        let next = pos + RECORD_HEAD + len;
        if len > RECORD_LIMIT {
            s.push_issue(
                Severity::Error,
                Some(pos),
                format!(
                    "{} record of {len} bytes exceeds this reader's {RECORD_LIMIT}-byte limit; skipped",
                    opcode_name(opcode)
                ),
            );
            s.chunks_bad += u64::from(opcode == op::CHUNK);
            s.data_lost |= section == Section::Data && carries_data(opcode);
            r.seek(SeekFrom::Start(next)).map_err(io)?;
            pos = next;
            continue;
        }
        read_body(&mut r, &mut body, len).map_err(io)?;
        if opcode == op::CHUNK {
            if section == Section::Summary {
                s.push_issue(
                    Severity::Error,
                    Some(pos),
                    "Chunk record in the summary section".into(),
                );
            }
            if !read_chunk(&head, &body, pos, &mut s, &mut on_record) {
                // A chunk whose framing is wrong: its length cannot be trusted either.
                match resync(&mut r, pos + 1, file_len).map_err(io)? {
                    Some(n) => {
                        skip_note(&mut s, pos, n);
                        pos = n;
                        r.seek(SeekFrom::Start(pos)).map_err(io)?;
                        continue;
                    }
                    None => {
                        // Nothing else to find: keep going after the declared length.
                    }
                }
            }
            pos = next;
            continue;
        }
        let place = Place {
            offset: pos,
            chunk: None,
            section,
        };
        match parse(opcode, &body) {
            Ok(rec) => match &rec {
                Record::Header(h) => {
                    if s.header.is_some() {
                        s.push_issue(Severity::Error, Some(pos), "second Header record".into());
                    } else {
                        s.header = Some((h.profile.clone(), h.library.clone()));
                    }
                }
                Record::DataEnd(_) => {
                    if section == Section::Summary {
                        s.push_issue(Severity::Error, Some(pos), "second DataEnd record".into());
                    }
                    s.data_end = true;
                    section = Section::Summary;
                }
                Record::Footer(f) => {
                    s.footer = true;
                    if f.summary_start != 0 && f.summary_start > pos {
                        s.push_issue(
                            Severity::Error,
                            Some(pos),
                            format!(
                                "footer's summary start {} lies after the footer",
                                f.summary_start
                            ),
                        );
                    }
                    end_magic(&mut r, next, file_len, &mut s).map_err(io)?;
                    break;
                }
                Record::Statistics(st) => {
                    s.statistics = Some(st.clone());
                    on_record(&rec, place);
                }
                _ => on_record(&rec, place),
            },
            Err(e) => {
                s.data_lost |= section == Section::Data && carries_data(opcode);
                s.push_issue(
                    Severity::Error,
                    Some(pos),
                    format!("{} record does not parse: {e}", opcode_name(opcode)),
                );
            }
        }
        pos = next;
    }
    if !s.data_end && s.footer {
        s.push_issue(Severity::Warning, None, "no DataEnd record".into());
    }
    if s.header.is_none() {
        s.push_issue(Severity::Error, None, "no Header record".into());
    }
    Ok(s)
}

fn skip_note(s: &mut ScanStats, from: u64, to: u64) {
    s.bytes_skipped += to - from;
    s.data_lost = true;
    s.push_issue(
        Severity::Error,
        Some(from),
        format!(
            "skipped {} unreadable bytes up to the next chunk at byte {to}",
            to - from
        ),
    );
}

fn read_up_to<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Reads `n` (≤ [`RECORD_LIMIT`]) bytes into `body`, reusing its allocation.
fn read_body<R: Read>(r: &mut R, body: &mut Vec<u8>, n: u64) -> std::io::Result<()> {
    body.clear();
    // n ≤ RECORD_LIMIT and ≤ the bytes left in the file, so this allocation is bounded.
    body.resize(n as usize, 0);
    r.read_exact(body)
}

fn end_magic<R: Read>(r: &mut R, at: u64, file_len: u64, s: &mut ScanStats) -> std::io::Result<()> {
    let mut m = [0u8; 8];
    let got = read_up_to(r, &mut m)?;
    if got == MAGIC.len() && m == MAGIC {
        s.end_magic = true;
        let extra = file_len - at - MAGIC.len() as u64;
        if extra > 0 {
            s.push_issue(
                Severity::Warning,
                Some(at + 8),
                format!("{extra} bytes after the closing magic"),
            );
        }
    } else {
        s.truncated = got < MAGIC.len();
        s.push_issue(
            Severity::Error,
            Some(at),
            "footer is not followed by the closing MCAP magic".into(),
        );
    }
    Ok(())
}

/// Looks for the next offset that holds a plausible chunk record: opcode 0x06, a length that
/// fits the file, a known compression name and a compressed size that fits the length.
fn resync<R: Read + Seek>(r: &mut R, from: u64, file_len: u64) -> std::io::Result<Option<u64>> {
    const WINDOW: usize = 64 * 1024;
    const NEED: usize = 9 + CHUNK_FIXED + 4 + 8;
    let mut buf = vec![0u8; WINDOW + NEED];
    let mut base = from;
    while base < file_len {
        r.seek(SeekFrom::Start(base))?;
        let got = read_up_to(r, &mut buf)?;
        for i in 0..got.min(WINDOW) {
            if buf[i] != op::CHUNK {
                continue;
            }
            let at = base + i as u64;
            let Some(w) = buf.get(i..got) else { continue };
            if plausible_chunk(w, file_len - at) {
                return Ok(Some(at));
            }
        }
        if got <= WINDOW {
            break;
        }
        base += WINDOW as u64;
    }
    Ok(None)
}

fn plausible_chunk(w: &[u8], left: u64) -> bool {
    let Some(len) = le_u64(w, 1) else {
        return false;
    };
    if len > left.saturating_sub(RECORD_HEAD) || len > RECORD_LIMIT {
        return false;
    }
    let Some(body) = w.get(9..) else { return false };
    let Some(n) = le_u32(body, 28) else {
        return false;
    };
    if !matches!(n, 0 | 3 | 4) {
        return false;
    }
    let Some(name) = body.get(CHUNK_FIXED..CHUNK_FIXED + n as usize) else {
        return false;
    };
    if !matches!(name, b"" | b"lz4" | b"zstd") {
        return false;
    }
    let Some(csize) = le_u64(body, CHUNK_FIXED + n as usize) else {
        return false;
    };
    let head = (CHUNK_FIXED + n as usize + 8) as u64;
    let (Some(start), Some(end)) = (le_u64(body, 0), le_u64(body, 8)) else {
        return false;
    };
    start <= end && csize.checked_add(head).is_some_and(|t| t <= len)
}

/// Reads a complete chunk record; returns `false` when its framing is broken (the scan then
/// resynchronises), `true` otherwise (even if its content was dropped).
fn read_chunk<F>(head: &[u8; 9], body: &[u8], offset: u64, s: &mut ScanStats, f: &mut F) -> bool
where
    F: FnMut(&Record<'_>, Place),
{
    let Some(h) = chunk_head(body) else {
        s.chunks_bad += 1;
        s.data_lost = true;
        s.push_issue(
            Severity::Error,
            Some(offset),
            "chunk header does not parse".into(),
        );
        return false;
    };
    if (h.len as u64).saturating_add(h.compressed_size) > body.len() as u64 {
        s.chunks_bad += 1;
        s.data_lost = true;
        s.push_issue(
            Severity::Error,
            Some(offset),
            format!(
                "chunk declares {} compressed bytes but its record holds {}",
                h.compressed_size,
                body.len().saturating_sub(h.len)
            ),
        );
        return false;
    }
    let opts = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(RECORD_LIMIT as usize);
    let mut msgs = 0u64;
    let mut bounds_bad = 0u64;
    let res = feed_chunk(opts, &[head.as_slice(), body], |rec| {
        if let Record::Message { header, .. } = rec {
            msgs += 1;
            if header.log_time < h.start || header.log_time > h.end {
                bounds_bad += 1;
            }
        }
        f(
            rec,
            Place {
                offset,
                chunk: Some(offset),
                section: Section::Data,
            },
        );
    });
    match res {
        Ok(()) => {
            s.chunks_ok += 1;
            let c = s.compression.entry(h.compression.clone()).or_default();
            c.chunks += 1;
            c.compressed += h.compressed_size;
            c.uncompressed += h.uncompressed_size;
            if bounds_bad > 0 {
                s.push_issue(
                    Severity::Error,
                    Some(offset),
                    format!(
                        "{bounds_bad} messages lie outside the chunk's time range [{}, {}]",
                        h.start, h.end
                    ),
                );
            }
        }
        Err(e) => {
            s.chunks_bad += 1;
            s.data_lost = true;
            let lost = if msgs == 0 {
                "its messages are dropped".to_string()
            } else {
                format!("{msgs} messages read before the error")
            };
            s.push_issue(
                Severity::Error,
                Some(offset),
                format!(
                    "chunk ({} compression) unreadable: {e}; {lost}",
                    h.compression
                ),
            );
        }
    }
    true
}

/// Reads what is there of a chunk the file ends inside (the open chunk of a killed writer).
fn unfinished_chunk<F>(
    body: &[u8],
    offset: u64,
    declared: u64,
    avail: u64,
    s: &mut ScanStats,
    f: &mut F,
) where
    F: FnMut(&Record<'_>, Place),
{
    s.chunks_bad += 1;
    s.data_lost = true;
    let what = if declared == u64::MAX {
        "the writer had not closed it".to_string()
    } else {
        format!("it declares {declared} bytes")
    };
    let Some(h) = chunk_head(body) else {
        s.push_issue(
            Severity::Error,
            Some(offset),
            format!("file ends inside a chunk header ({what}, {avail} bytes left); its messages are lost"),
        );
        return;
    };
    let data = body.get(h.len..).unwrap_or(&[]);
    let usize_ok = h.uncompressed_size != u64::MAX && h.uncompressed_size <= RECORD_LIMIT;
    // Rebuild the header for the bytes that exist; no CRC check since the data is incomplete.
    let mut rebuilt = Vec::with_capacity(9 + h.len);
    rebuilt.push(op::CHUNK);
    rebuilt.extend_from_slice(&((h.len + data.len()) as u64).to_le_bytes());
    rebuilt.extend_from_slice(&h.start.to_le_bytes());
    rebuilt.extend_from_slice(&h.end.to_le_bytes());
    let usize_decl = if usize_ok {
        h.uncompressed_size
    } else {
        RECORD_LIMIT
    };
    rebuilt.extend_from_slice(&usize_decl.to_le_bytes());
    rebuilt.extend_from_slice(&0u32.to_le_bytes());
    rebuilt.extend_from_slice(&(h.compression.len() as u32).to_le_bytes());
    rebuilt.extend_from_slice(h.compression.as_bytes());
    rebuilt.extend_from_slice(&(data.len() as u64).to_le_bytes());
    let opts = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_record_length_limit(RECORD_LIMIT as usize);
    let mut msgs = 0u64;
    let _ = feed_chunk(opts, &[&rebuilt, data], |rec| {
        if matches!(rec, Record::Message { .. }) {
            msgs += 1;
        }
        f(
            rec,
            Place {
                offset,
                chunk: Some(offset),
                section: Section::Data,
            },
        );
    });
    s.messages_from_unfinished_chunk += msgs;
    s.push_issue(
        Severity::Error,
        Some(offset),
        format!(
            "file ends inside a chunk ({what}; {} of its compressed bytes are on disk): {msgs} messages read from it, the rest is lost",
            data.len()
        ),
    );
}

/// Runs the `mcap` sans-IO reader over one chunk record given as byte pieces.
fn feed_chunk<G>(opts: LinearReaderOptions, pieces: &[&[u8]], mut g: G) -> mcap::McapResult<()>
where
    G: FnMut(&Record<'_>),
{
    let mut reader = LinearReader::new_with_options(opts);
    let mut piece = 0usize;
    let mut at = 0usize;
    while let Some(ev) = reader.next_event() {
        match ev? {
            LinearReadEvent::ReadRequest(need) => {
                while piece < pieces.len() && at >= pieces[piece].len() {
                    piece += 1;
                    at = 0;
                }
                let Some(src) = pieces.get(piece) else {
                    reader.notify_read(0);
                    continue;
                };
                let n = need.min(src.len() - at);
                reader.insert(n).copy_from_slice(&src[at..at + n]);
                reader.notify_read(n);
                at += n;
            }
            LinearReadEvent::Record { opcode, data } => {
                if opcode == op::CHUNK {
                    continue;
                }
                let rec = parse(opcode, data)?;
                g(&rec);
            }
        }
    }
    Ok(())
}
