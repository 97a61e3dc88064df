//! Typed errors of decoding and encoding.

use core::fmt;

/// Why a radio frame, USB frame or stream segment was rejected.
///
/// Every variant has a stable snake_case [`code`](DecodeError::code) that the test vectors use.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DecodeError {
    /// The byte count does not match what the length byte, the kind or the packet type
    /// requires (lengths in bytes).
    BadLength {
        /// Bytes the length field, kind or packet type calls for.
        expected: usize,
        /// Bytes present.
        actual: usize,
    },
    /// The radio frame's address is 0x00 or 0xFF (broadcast), never a device.
    BadAddress(u8),
    /// The header's protocol version (bits 7..4) is not 1.
    UnknownVersion(u8),
    /// The header's packet type (bits 3..0) is not IMU (1), AUX (2) or INFO (3).
    UnknownPacketType(u8),
    /// The USB frame's kind byte is neither radio packet (1) nor receiver status (2).
    UnknownKind(u8),
    /// CRC-16/CMS over the over-air radio frame did not verify.
    BadRadioCrc,
    /// CRC-16/IBM-3740 over the decoded USB frame did not verify.
    BadUsbCrc,
    /// The bytes between two 0x00 delimiters are not valid COBS.
    BadCobs,
    /// More bytes than any valid encoded frame arrived before the next 0x00; they were
    /// discarded up to it.
    FrameTooLong,
}

impl DecodeError {
    /// A stable identifier of the variant (no fields), e.g. `"bad_usb_crc"`.
    pub const fn code(&self) -> &'static str {
        match self {
            Self::BadLength { .. } => "bad_length",
            Self::BadAddress(_) => "bad_address",
            Self::UnknownVersion(_) => "unknown_version",
            Self::UnknownPacketType(_) => "unknown_packet_type",
            Self::UnknownKind(_) => "unknown_kind",
            Self::BadRadioCrc => "bad_radio_crc",
            Self::BadUsbCrc => "bad_usb_crc",
            Self::BadCobs => "bad_cobs",
            Self::FrameTooLong => "frame_too_long",
        }
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadLength { expected, actual } => {
                write!(f, "bad length: expected {expected} bytes, got {actual}")
            }
            Self::BadAddress(a) => write!(f, "device address 0x{a:02X} is a broadcast address"),
            Self::UnknownVersion(v) => write!(f, "unknown protocol version {v} (expected 1)"),
            Self::UnknownPacketType(t) => write!(f, "unknown packet type {t}"),
            Self::UnknownKind(k) => write!(f, "unknown USB frame kind 0x{k:02X}"),
            Self::BadRadioCrc => f.write_str("radio CRC-16/CMS mismatch"),
            Self::BadUsbCrc => f.write_str("USB CRC-16/IBM-3740 mismatch"),
            Self::BadCobs => f.write_str("invalid COBS encoding"),
            Self::FrameTooLong => f.write_str("frame longer than the decoder buffer, discarded"),
        }
    }
}

impl core::error::Error for DecodeError {}

/// Why a frame could not be encoded.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EncodeError {
    /// The caller's buffer is too small; `needed` bytes would do.
    BufferTooSmall {
        /// Bytes the encoded frame needs.
        needed: usize,
    },
    /// 0x00 and 0xFF are broadcast addresses and never name a device.
    BadAddress(u8),
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed } => {
                write!(f, "output buffer too small: {needed} bytes needed")
            }
            Self::BadAddress(a) => write!(f, "device address 0x{a:02X} is a broadcast address"),
        }
    }
}

impl core::error::Error for EncodeError {}
