//! Streaming decoder for the USB byte stream, fed in whatever chunks the serial port delivers.
//!
//! Bytes up to each 0x00 are copied into a fixed buffer of [`STREAM_BUFFER_LEN`] bytes (the
//! longest valid encoded frame); a longer run is discarded up to the next 0x00. At each 0x00
//! the run is COBS-decoded in place, CRC-checked and parsed. A bad frame costs only itself:
//! the next 0x00 always starts afresh.
//!
//! The in-place COBS decoding is written out here rather than taken from the `cobs` crate
//! (which the encoders use). In a buffer shorter than 254 bytes no group can have code 0xFF,
//! so every code byte after the first stands exactly where its group's implied 0x00 belongs:
//! the decoded frame is the run without its first byte, with the code bytes zeroed. That
//! touches one byte per group instead of moving every byte; `cobs::decode_in_place_report`
//! took 38 % of the decode time in `benches/decode.rs`. The test
//! `cobs_decoding_matches_the_cobs_crate` holds this decoding to the crate's results.

use crate::error::DecodeError;
use crate::usb::{MAX_USB_ENCODED_LEN, UsbFrame};

/// Bytes the decoder buffers between delimiters: the longest valid encoded frame without its
/// 0x00. Longer runs cannot be valid and are discarded.
pub const STREAM_BUFFER_LEN: usize = MAX_USB_ENCODED_LEN - 1;

/// What the decoder has seen and dropped since it was created.
///
/// Byte accounting is total: `bytes_received == bytes_accepted + bytes_discarded +
/// pending` where `pending` is [`StreamDecoder::pending_len`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct DecoderStats {
    /// Bytes fed in.
    pub bytes_received: u64,
    /// Bytes of frames returned as `Ok`, delimiter included.
    pub bytes_accepted: u64,
    /// Bytes that ended in no frame: rejected frames with their delimiter, overlong runs,
    /// and delimiters with nothing before them.
    pub bytes_discarded: u64,
    /// Frames returned as `Ok`.
    pub frames_ok: u64,
    /// Runs longer than [`STREAM_BUFFER_LEN`] before a 0x00.
    pub frames_too_long: u64,
    /// Segments that were not valid COBS.
    pub bad_cobs: u64,
    /// Frames whose USB CRC did not verify.
    pub bad_usb_crc: u64,
    /// Frames with a length that does not fit their kind or packet type.
    pub bad_length: u64,
    /// Frames with an unknown kind byte.
    pub unknown_kind: u64,
    /// Radio frames with an unknown protocol version.
    pub unknown_version: u64,
    /// Radio frames with an unknown packet type.
    pub unknown_packet_type: u64,
    /// Radio frames with a broadcast address.
    pub bad_address: u64,
    /// Any other rejection (none is possible in protocol v1; kept so the counts are total).
    pub other_errors: u64,
}

impl DecoderStats {
    /// Frames rejected for any reason.
    pub fn frames_dropped(&self) -> u64 {
        self.frames_too_long
            + self.bad_cobs
            + self.bad_usb_crc
            + self.bad_length
            + self.unknown_kind
            + self.unknown_version
            + self.unknown_packet_type
            + self.bad_address
            + self.other_errors
    }

    fn count(&mut self, e: &DecodeError) {
        let c = match e {
            DecodeError::FrameTooLong => &mut self.frames_too_long,
            DecodeError::BadCobs => &mut self.bad_cobs,
            DecodeError::BadUsbCrc => &mut self.bad_usb_crc,
            DecodeError::BadLength { .. } => &mut self.bad_length,
            DecodeError::UnknownKind(_) => &mut self.unknown_kind,
            DecodeError::UnknownVersion(_) => &mut self.unknown_version,
            DecodeError::UnknownPacketType(_) => &mut self.unknown_packet_type,
            DecodeError::BadAddress(_) => &mut self.bad_address,
            DecodeError::BadRadioCrc => &mut self.other_errors,
        };
        *c += 1;
    }
}

/// Incremental decoder of the USB byte stream. Fixed size, no allocation, never panics.
///
/// ```
/// use firmware_proto::StreamDecoder;
/// # let serial_chunk: &[u8] = &[0x00, 0x05, 0x11];
/// let mut decoder = StreamDecoder::new();
/// let mut input = serial_chunk;
/// while let Some(result) = decoder.feed(&mut input) {
///     match result {
///         Ok(frame) => { /* use the frame before the next feed */ }
///         Err(e) => { /* already counted in decoder.stats() */ let _ = e; }
///     }
/// }
/// assert!(input.is_empty());
/// ```
#[derive(Debug, Clone)]
pub struct StreamDecoder {
    // Encoded bytes of the current frame, without delimiter.
    buf: [u8; STREAM_BUFFER_LEN],
    len: usize,
    // The current run overflowed the buffer: drop bytes until the next 0x00.
    discarding: bool,
    stats: DecoderStats,
}

impl Default for StreamDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl StreamDecoder {
    /// A decoder in the state "between frames".
    pub const fn new() -> Self {
        Self {
            buf: [0; STREAM_BUFFER_LEN],
            len: 0,
            discarding: false,
            stats: DecoderStats {
                bytes_received: 0,
                bytes_accepted: 0,
                bytes_discarded: 0,
                frames_ok: 0,
                frames_too_long: 0,
                bad_cobs: 0,
                bad_usb_crc: 0,
                bad_length: 0,
                unknown_kind: 0,
                unknown_version: 0,
                unknown_packet_type: 0,
                bad_address: 0,
                other_errors: 0,
            },
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Bytes of an incomplete frame received and not yet accounted for (the frame ends at
    /// its 0x00).
    pub fn pending_len(&self) -> usize {
        self.len
    }

    /// Drops any incomplete frame (counted as discarded), e.g. after the port was reopened.
    pub fn reset(&mut self) {
        self.stats.bytes_discarded += self.pending_len() as u64;
        self.start_frame();
    }

    fn start_frame(&mut self) {
        self.len = 0;
        self.discarding = false;
    }

    /// Consumes bytes from the front of `input` until one frame or error completes.
    ///
    /// Returns `None` once `input` is empty with no frame completed (the tail is kept for
    /// the next call). Call it in a loop until `None`; every call that returns `Some`
    /// consumed at least the delimiter that ended the frame, so the loop always ends.
    /// Errors are already counted in [`stats`](Self::stats).
    pub fn feed<'d>(&'d mut self, input: &mut &[u8]) -> Option<Result<UsbFrame<'d>, DecodeError>> {
        let encoded_len = loop {
            let data: &[u8] = input;
            let Some(end) = memchr::memchr(0, data) else {
                self.stats.bytes_received += data.len() as u64;
                self.absorb(data);
                *input = &[];
                return None;
            };
            let (segment, rest) = data.split_at(end);
            *input = rest.get(1..).unwrap_or_default();
            self.stats.bytes_received += end as u64 + 1;
            self.absorb(segment);
            let run_len = self.len;
            let too_long = self.discarding;
            self.start_frame();
            if too_long {
                self.stats.bytes_discarded += 1;
                self.stats.count(&DecodeError::FrameTooLong);
                return Some(Err(DecodeError::FrameTooLong));
            }
            if run_len == 0 {
                // A delimiter right after a delimiter: nothing was sent.
                self.stats.bytes_discarded += 1;
                continue;
            }
            let encoded_len = run_len + 1;
            let run = self.buf.get_mut(..run_len).unwrap_or_default();
            if !cobs_decode_in_place(run) {
                self.stats.bytes_discarded += encoded_len as u64;
                self.stats.count(&DecodeError::BadCobs);
                return Some(Err(DecodeError::BadCobs));
            }
            break encoded_len;
        };
        // The decoded frame is the run without its first (code) byte.
        let decoded = self.buf.get(1..encoded_len - 1).unwrap_or_default();
        let result = UsbFrame::parse(decoded);
        match &result {
            Ok(_) => {
                self.stats.frames_ok += 1;
                self.stats.bytes_accepted += encoded_len as u64;
            }
            Err(e) => {
                self.stats.count(e);
                self.stats.bytes_discarded += encoded_len as u64;
            }
        }
        Some(result)
    }

    /// Feeds all of `input`, calling `on_frame` for each completed frame or error.
    pub fn feed_all(
        &mut self,
        mut input: &[u8],
        mut on_frame: impl FnMut(Result<UsbFrame<'_>, DecodeError>),
    ) {
        while let Some(result) = self.feed(&mut input) {
            on_frame(result);
        }
    }

    fn absorb(&mut self, segment: &[u8]) {
        if self.discarding {
            self.stats.bytes_discarded += segment.len() as u64;
            return;
        }
        let end = self.len + segment.len();
        match self.buf.get_mut(self.len..end) {
            Some(dst) => {
                dst.copy_from_slice(segment);
                self.len = end;
            }
            None => {
                self.stats.bytes_discarded += end as u64;
                self.len = 0;
                self.discarding = true;
            }
        }
    }
}

// The in-place decoding below relies on no group having code 0xFF.
const _: () = assert!(STREAM_BUFFER_LEN < 254);

/// COBS-decodes a run (no 0x00 in it, shorter than 254 bytes) in place: afterwards
/// `run[1..]` is the decoded frame. Returns whether the run was valid COBS.
///
/// Every group's code byte after the first sits where the previous group's implied 0x00
/// goes, so decoding zeroes those bytes. A group that runs past the end is invalid; code
/// 0xFF (no implied 0x00) would need 255 bytes, so in a shorter run it is always invalid.
fn cobs_decode_in_place(run: &mut [u8]) -> bool {
    let len = run.len();
    let mut at = 0usize;
    while let Some(code) = run.get_mut(at) {
        let next = at + usize::from(*code);
        if *code == 0 || next > len {
            return false;
        }
        if at > 0 {
            *code = 0;
        }
        if next == len {
            return true;
        }
        at = next;
    }
    false
}
