//! `info`, `doctor` and `recover`: the upstream `mcap` CLI's verbs, on our tolerant scanner.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, SystemTime};

use mcap::records::{MessageHeader, Record};
use mcap::{Attachment, Compression, WriteOptions};

use super::scan::{CompressionStats, Issue, ScanStats, Section, Severity, scan};
use super::{Error, RecorderOptions, Result};

/// One channel as `info` reports it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelInfo {
    /// Channel id in the file.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`cdr`, `json`, `application/octet-stream`, …).
    pub message_encoding: String,
    /// Schema name and encoding, `None` for schema-less channels.
    pub schema: Option<(String, String)>,
    /// Messages read.
    pub messages: u64,
    /// First and last log time, ns.
    pub span_ns: Option<(u64, u64)>,
}

impl ChannelInfo {
    /// Mean message rate, Hz: (n − 1) intervals over the channel's span; `None` below 2 messages.
    pub fn rate_hz(&self) -> Option<f64> {
        let (a, b) = self.span_ns?;
        (self.messages >= 2 && b > a).then(|| (self.messages - 1) as f64 / ((b - a) as f64 * 1e-9))
    }
}

/// What `info` prints.
#[derive(Debug, Clone, Default)]
pub struct Info {
    /// Writer library from the Header record.
    pub library: String,
    /// Profile from the Header record.
    pub profile: String,
    /// Messages read.
    pub messages: u64,
    /// First and last log time over all messages, ns.
    pub span_ns: Option<(u64, u64)>,
    /// Channels by id.
    pub channels: Vec<ChannelInfo>,
    /// Attachments.
    pub attachments: u64,
    /// Metadata record names, in file order.
    pub metadata: Vec<String>,
    /// The scan (chunk totals, issues).
    pub scan: ScanStats,
}

impl Info {
    /// Duration between the first and last message, s.
    pub fn duration_s(&self) -> f64 {
        self.span_ns.map_or(0.0, |(a, b)| (b - a) as f64 * 1e-9)
    }
}

/// Gathers [`Info`] about the file at `path` (damaged files included: see `scan.issues`).
pub fn info(path: &Path) -> Result<Info> {
    let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut out = Info::default();
    let scan = scan(path, |rec, place| match rec {
        Record::Schema { header, .. } => {
            schemas.insert(header.id, (header.name.clone(), header.encoding.clone()));
        }
        Record::Channel(c) => {
            let e = channels.entry(c.id).or_default();
            e.id = c.id;
            e.topic.clone_from(&c.topic);
            e.message_encoding.clone_from(&c.message_encoding);
            e.schema = schemas.get(&c.schema_id).cloned();
        }
        Record::Message { header, .. } => {
            out.messages += 1;
            let t = header.log_time;
            out.span_ns = Some(out.span_ns.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
            let e = channels
                .entry(header.channel_id)
                .or_insert_with(|| ChannelInfo {
                    id: header.channel_id,
                    topic: "<unknown channel>".into(),
                    ..ChannelInfo::default()
                });
            e.messages += 1;
            e.span_ns = Some(e.span_ns.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        Record::Attachment { .. } if place.section == Section::Data => out.attachments += 1,
        Record::Metadata(m) if place.section == Section::Data => out.metadata.push(m.name.clone()),
        _ => {}
    })?;
    if let Some((profile, library)) = &scan.header {
        out.profile.clone_from(profile);
        out.library.clone_from(library);
    }
    out.channels = channels.into_values().collect();
    out.scan = scan;
    Ok(out)
}

fn bytes_h(n: f64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{v:.2} {}", UNITS[u])
}

fn time_h(ns: u64) -> String {
    let t = SystemTime::UNIX_EPOCH + Duration::from_nanos(ns);
    format!(
        "{} ({}.{:09})",
        humantime::format_rfc3339_nanos(t),
        ns / 1_000_000_000,
        ns % 1_000_000_000
    )
}

impl fmt::Display for Info {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "library:   {}", self.library)?;
        writeln!(f, "profile:   {}", self.profile)?;
        writeln!(f, "messages:  {}", self.messages)?;
        let dur_ns = self.span_ns.map_or(0, |(a, b)| b - a);
        writeln!(
            f,
            "duration:  {}.{:09}s",
            dur_ns / 1_000_000_000,
            dur_ns % 1_000_000_000
        )?;
        if let Some((a, b)) = self.span_ns {
            writeln!(f, "start:     {}", time_h(a))?;
            writeln!(f, "end:       {}", time_h(b))?;
        }
        writeln!(f, "compression:")?;
        let total_chunks = self.scan.chunks_ok + self.scan.chunks_bad;
        for (name, c) in &self.scan.compression {
            let CompressionStats {
                chunks,
                compressed,
                uncompressed,
            } = *c;
            let name = if name.is_empty() { "none" } else { name };
            let saved = if uncompressed > 0 {
                100.0 * (1.0 - compressed as f64 / uncompressed as f64)
            } else {
                0.0
            };
            let secs = self.duration_s();
            let rate = if secs > 0.0 {
                format!(" [{}/sec]", bytes_h(compressed as f64 / secs))
            } else {
                String::new()
            };
            writeln!(
                f,
                "\t{name}: [{chunks}/{total_chunks} chunks] [{}/{} ({saved:.2}%)]{rate}",
                bytes_h(uncompressed as f64),
                bytes_h(compressed as f64)
            )?;
        }
        writeln!(f, "channels:")?;
        let w = self
            .channels
            .iter()
            .map(|c| c.topic.len())
            .max()
            .unwrap_or(0);
        for c in &self.channels {
            let rate = c
                .rate_hz()
                .map_or(String::new(), |r| format!(" ({r:.2} Hz)"));
            let schema = match &c.schema {
                Some((n, e)) => format!("{n} [{e}]"),
                None => format!("<no schema> [{}]", c.message_encoding),
            };
            writeln!(
                f,
                "\t({}) {:w$}  {:>9} msgs{rate:<12} : {schema}",
                c.id, c.topic, c.messages
            )?;
        }
        writeln!(f, "attachments: {}", self.attachments)?;
        writeln!(f, "metadata: {}", self.metadata.len())?;
        for m in &self.metadata {
            writeln!(f, "\t{m}")?;
        }
        if !self.scan.footer {
            writeln!(
                f,
                "warning: file has no footer (unfinished or cut short); figures are from a linear read"
            )?;
        }
        for i in &self.scan.issues {
            if i.severity == Severity::Error {
                writeln!(f, "{i}")?;
            }
        }
        Ok(())
    }
}

/// Settings of [`doctor`].
#[derive(Debug, Clone, Copy, Default)]
pub struct DoctorOptions {
    /// Report decreasing log times as errors instead of warnings (upstream
    /// `--strict-message-order`).
    pub strict_message_order: bool,
}

/// What [`doctor`] found.
#[derive(Debug, Clone, Default)]
pub struct DoctorReport {
    /// Every problem, in file order.
    pub issues: Vec<Issue>,
    /// Messages read.
    pub messages: u64,
    /// The scan.
    pub scan: ScanStats,
}

impl DoctorReport {
    /// Whether the file has errors (the CLI exits non-zero).
    pub fn has_errors(&self) -> bool {
        self.issues.iter().any(|i| i.severity == Severity::Error) || self.scan.issues_dropped > 0
    }
}

/// Checks the structure of the file at `path`: framing, magic, header/footer, chunk CRCs and time
/// ranges, schema/channel references and redefinitions, statistics against what was read, and
/// message order.
pub fn doctor(path: &Path, opts: &DoctorOptions) -> Result<DoctorReport> {
    let mut issues: Vec<Issue> = Vec::new();
    let mut note = |sev, offset, message: String| {
        if issues.len() < super::scan::MAX_ISSUES {
            issues.push(Issue {
                severity: sev,
                offset: Some(offset),
                message,
            });
        }
    };
    let mut schemas: BTreeMap<u16, (String, String, Vec<u8>)> = BTreeMap::new();
    let mut channels: BTreeMap<u16, mcap::records::Channel> = BTreeMap::new();
    let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
    let mut messages = 0u64;
    let mut unknown_channel = 0u64;
    let mut last_time: Option<u64> = None;
    let mut decreasing = 0u64;
    let order_sev = if opts.strict_message_order {
        Severity::Error
    } else {
        Severity::Warning
    };
    let mut statistics = None;
    let scan = scan(path, |rec, place| match rec {
        Record::Schema { header, data } => {
            if header.id == 0 {
                note(
                    Severity::Error,
                    place.offset,
                    "schema with id 0 (reserved for none)".into(),
                );
                return;
            }
            let v = (header.name.clone(), header.encoding.clone(), data.to_vec());
            match schemas.get(&header.id) {
                Some(old) if *old != v => note(
                    Severity::Error,
                    place.offset,
                    format!("schema {} redefined with different content", header.id),
                ),
                Some(_) => {}
                None => {
                    schemas.insert(header.id, v);
                }
            }
        }
        Record::Channel(c) => {
            if c.schema_id != 0 && !schemas.contains_key(&c.schema_id) {
                note(
                    Severity::Error,
                    place.offset,
                    format!(
                        "channel {} ({}) refers to schema {}, not defined before it",
                        c.id, c.topic, c.schema_id
                    ),
                );
            }
            match channels.get(&c.id) {
                Some(old) if old != c => note(
                    Severity::Error,
                    place.offset,
                    format!("channel {} redefined with different content", c.id),
                ),
                Some(_) => {}
                None => {
                    channels.insert(c.id, c.clone());
                }
            }
        }
        Record::Message { header, .. } => {
            messages += 1;
            *counts.entry(header.channel_id).or_default() += 1;
            if !channels.contains_key(&header.channel_id) {
                unknown_channel += 1;
                if unknown_channel == 1 {
                    note(
                        Severity::Error,
                        place.offset,
                        format!(
                            "message on channel {} that was never defined",
                            header.channel_id
                        ),
                    );
                }
            }
            if let Some(prev) = last_time
                && header.log_time < prev
            {
                decreasing += 1;
                if decreasing == 1 {
                    note(
                        order_sev,
                        place.offset,
                        format!(
                            "log time decreases: {} ns after {} ns (first occurrence)",
                            header.log_time, prev
                        ),
                    );
                }
            }
            last_time = Some(header.log_time);
        }
        Record::Statistics(s) => statistics = Some((place.offset, s.clone())),
        _ => {}
    })?;
    if unknown_channel > 1 {
        note(
            Severity::Error,
            0,
            format!("{unknown_channel} messages in all on undefined channels"),
        );
    }
    if decreasing > 1 {
        note(
            order_sev,
            0,
            format!("log time decreases {decreasing} times in all"),
        );
    }
    if let Some((offset, st)) = statistics {
        // Statistics describe the whole file, so they can only match a complete read.
        if !scan.data_lost {
            if st.message_count != messages {
                note(
                    Severity::Error,
                    offset,
                    format!(
                        "statistics say {} messages, {messages} were read",
                        st.message_count
                    ),
                );
            }
            for (id, n) in &st.channel_message_counts {
                let got = counts.get(id).copied().unwrap_or(0);
                if *n != got {
                    note(
                        Severity::Error,
                        offset,
                        format!("statistics say {n} messages on channel {id}, {got} were read"),
                    );
                }
            }
            let chunks = scan.chunks_ok + scan.chunks_bad;
            if u64::from(st.chunk_count) != chunks {
                note(
                    Severity::Error,
                    offset,
                    format!(
                        "statistics say {} chunks, {chunks} were read",
                        st.chunk_count
                    ),
                );
            }
        }
    }
    let mut all = scan.issues.clone();
    all.extend(issues.into_iter().map(|mut i| {
        if i.offset == Some(0) {
            i.offset = None;
        }
        i
    }));
    all.sort_by_key(|i| i.offset.unwrap_or(u64::MAX));
    Ok(DoctorReport {
        issues: all,
        messages,
        scan,
    })
}

/// What [`recover`] did.
#[derive(Debug, Clone, Default)]
pub struct RecoverReport {
    /// Messages written to the output.
    pub messages: u64,
    /// Messages dropped because their channel (or its schema) was never readable.
    pub messages_dropped: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Attachments copied.
    pub attachments: u64,
    /// Chunks that were unreadable or cut short.
    pub chunks_lost: u64,
    /// The input scan.
    pub scan: ScanStats,
}

impl RecoverReport {
    /// Whether anything readable in principle was lost (the CLI then exits 3).
    pub fn lossy(&self) -> bool {
        self.scan.data_lost || self.messages_dropped > 0 || self.chunks_lost > 0
    }

    /// Whether nothing at all was recovered (the CLI then exits 1).
    pub fn nothing(&self) -> bool {
        self.messages == 0 && self.metadata == 0 && self.attachments == 0
    }
}

/// Rebuilds a valid, indexed MCAP file at `output` from whatever `input` still holds: every
/// readable message, schema, channel, metadata record and attachment, in file order.
pub fn recover(input: &Path, output: &Path, opts: &RecorderOptions) -> Result<RecoverReport> {
    let file = File::create(output).map_err(|source| Error::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let werr = |error| Error::Write {
        path: output.to_path_buf(),
        error,
    };
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        // The `mcap` crate's writer takes standard levels only.
        .compression_level(u32::try_from(opts.compression_level).unwrap_or(1))
        .compression_threads(0)
        .chunk_size(Some(opts.chunk_size))
        .library(format!(
            "microimu-recording/{} recover ({})",
            env!("CARGO_PKG_VERSION"),
            mcap::LIBRARY_IDENTIFIER
        ))
        .create(BufWriter::new(file))
        .map_err(werr)?;
    let mut rep = RecoverReport::default();
    let mut schema_map: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channel_map: BTreeMap<u16, u16> = BTreeMap::new();
    let mut write_error: Option<mcap::McapError> = None;
    let scan = scan(input, |rec, place| {
        if write_error.is_some() || place.section == Section::Summary {
            return;
        }
        let res: mcap::McapResult<()> = (|| {
            match rec {
                Record::Schema { header, data } if header.id != 0 => {
                    if let std::collections::btree_map::Entry::Vacant(e) =
                        schema_map.entry(header.id)
                    {
                        e.insert(w.add_schema(&header.name, &header.encoding, data)?);
                    }
                }
                Record::Channel(c) => {
                    if channel_map.contains_key(&c.id) {
                        return Ok(());
                    }
                    let schema = if c.schema_id == 0 {
                        Some(0)
                    } else {
                        schema_map.get(&c.schema_id).copied()
                    };
                    if let Some(sid) = schema {
                        let id = w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata)?;
                        channel_map.insert(c.id, id);
                    }
                }
                Record::Message { header, data } => match channel_map.get(&header.channel_id) {
                    Some(&id) => {
                        let h = MessageHeader {
                            channel_id: id,
                            ..*header
                        };
                        w.write_to_known_channel(&h, data)?;
                        rep.messages += 1;
                    }
                    None => rep.messages_dropped += 1,
                },
                Record::Metadata(m) => {
                    w.write_metadata(m)?;
                    rep.metadata += 1;
                }
                Record::Attachment { header, data, .. } => {
                    w.attach(&Attachment {
                        log_time: header.log_time,
                        create_time: header.create_time,
                        name: header.name.clone(),
                        media_type: header.media_type.clone(),
                        data: std::borrow::Cow::Borrowed(data),
                    })?;
                    rep.attachments += 1;
                }
                _ => {}
            }
            Ok(())
        })();
        if let Err(e) = res {
            write_error = Some(e);
        }
    })?;
    if let Some(e) = write_error {
        return Err(werr(e));
    }
    w.finish().map_err(werr)?;
    let mut sink = w.into_inner();
    std::io::Write::flush(&mut sink).map_err(|source| Error::Io {
        path: output.to_path_buf(),
        source,
    })?;
    rep.chunks_lost = scan.chunks_bad;
    rep.scan = scan;
    Ok(rep)
}
