//! The radio frame as the CC1101 packet handler sends and receives it.
//!
//! `length | address | header (version << 4 | type) | sequence | payload | CRC-16/CMS (BE)`.
//! The length byte counts the bytes after it without the CRC. [`RadioFrame`] is a validated
//! zero-copy view; [`RadioPacket`] is the owned form that encodes.

use crate::crc::RADIO_CRC;
use crate::error::{DecodeError, EncodeError};
use crate::payload::{
    AUX_PAYLOAD_LEN, AuxPayload, IMU_PAYLOAD_LEN, INFO_PAYLOAD_LEN, ImuPayload, InfoPayload,
    PacketType, Payload,
};

/// Protocol version carried in header bits 7..4.
pub const PROTOCOL_VERSION: u8 = 1;
/// Bytes before the payload: length, address, header, sequence.
pub const RADIO_HEADER_LEN: usize = 4;
/// Bytes of the radio CRC appended after the frame.
pub const RADIO_CRC_LEN: usize = 2;
/// Largest length byte the CC1101 FIFO allows (64 − length byte − 2 status bytes).
pub const MAX_LENGTH_BYTE: u8 = 61;
/// Largest radio frame with CRC, bytes.
pub const MAX_RADIO_FRAME_LEN: usize = 1 + MAX_LENGTH_BYTE as usize + RADIO_CRC_LEN;

/// Bytes of a radio frame of this type without its CRC (length byte included).
pub const fn radio_frame_len(packet_type: PacketType) -> usize {
    RADIO_HEADER_LEN + packet_type.payload_len()
}

/// Whether `address` can name a device (0x00 and 0xFF are broadcast).
pub const fn is_device_address(address: u8) -> bool {
    address != 0x00 && address != 0xFF
}

/// A validated radio frame without its CRC, borrowed from the bytes it was parsed from.
///
/// After [`parse`](Self::parse) or [`parse_with_crc`](Self::parse_with_crc) succeeded, no
/// accessor can panic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RadioFrame<'a> {
    bytes: &'a [u8],
    packet_type: PacketType,
}

impl<'a> RadioFrame<'a> {
    /// Parses a frame without CRC (bytes 0..end, as the receiver forwards it over USB).
    ///
    /// Checks, in this order: length byte against the slice, address, version, packet type,
    /// payload length for the type.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, DecodeError> {
        let Some(&length_byte) = bytes.first() else {
            return Err(DecodeError::BadLength {
                expected: RADIO_HEADER_LEN,
                actual: 0,
            });
        };
        let declared = 1 + usize::from(length_byte);
        if bytes.len() != declared {
            return Err(DecodeError::BadLength {
                expected: declared,
                actual: bytes.len(),
            });
        }
        let [_, address, header, _sequence, ..] = *bytes else {
            return Err(DecodeError::BadLength {
                expected: RADIO_HEADER_LEN,
                actual: bytes.len(),
            });
        };
        if !is_device_address(address) {
            return Err(DecodeError::BadAddress(address));
        }
        let version = header >> 4;
        if version != PROTOCOL_VERSION {
            return Err(DecodeError::UnknownVersion(version));
        }
        let packet_type = PacketType::from_nibble(header & 0x0F)
            .ok_or(DecodeError::UnknownPacketType(header & 0x0F))?;
        let expected = radio_frame_len(packet_type);
        if bytes.len() != expected {
            return Err(DecodeError::BadLength {
                expected,
                actual: bytes.len(),
            });
        }
        Ok(Self { bytes, packet_type })
    }

    /// Parses an over-air frame with its CRC-16/CMS (big-endian) at the end.
    ///
    /// Checks the length byte against the slice, then the CRC, then as [`parse`](Self::parse).
    /// The returned view excludes the CRC.
    pub fn parse_with_crc(bytes: &'a [u8]) -> Result<Self, DecodeError> {
        let Some(&length_byte) = bytes.first() else {
            return Err(DecodeError::BadLength {
                expected: RADIO_HEADER_LEN + RADIO_CRC_LEN,
                actual: 0,
            });
        };
        let declared = 1 + usize::from(length_byte) + RADIO_CRC_LEN;
        if bytes.len() != declared {
            return Err(DecodeError::BadLength {
                expected: declared,
                actual: bytes.len(),
            });
        }
        let (frame, crc) = bytes.split_at(declared - RADIO_CRC_LEN);
        if RADIO_CRC.checksum(frame).to_be_bytes() != crc {
            return Err(DecodeError::BadRadioCrc);
        }
        Self::parse(frame)
    }

    /// The frame bytes without CRC, length byte first.
    pub fn as_bytes(&self) -> &'a [u8] {
        self.bytes
    }

    /// Device address (0x01..=0xFE).
    pub fn address(&self) -> u8 {
        self.bytes[1]
    }

    /// Packet type.
    pub fn packet_type(&self) -> PacketType {
        self.packet_type
    }

    /// Packet sequence number: per device, +1 per packet of any type, wraps 255 → 0.
    pub fn sequence(&self) -> u8 {
        self.bytes[3]
    }

    /// Payload bytes (length fixed by [`packet_type`](Self::packet_type)).
    pub fn payload_bytes(&self) -> &'a [u8] {
        &self.bytes[RADIO_HEADER_LEN..]
    }

    /// The decoded payload.
    pub fn payload(&self) -> Payload {
        let p = self.payload_bytes();
        // `parse` checked the length for the type, so these conversions always succeed;
        // the fallbacks only keep this function free of panics.
        match self.packet_type {
            PacketType::Imu => Payload::Imu(
                <&[u8; IMU_PAYLOAD_LEN]>::try_from(p)
                    .map(ImuPayload::from_bytes)
                    .unwrap_or_default(),
            ),
            PacketType::Aux => Payload::Aux(
                <&[u8; AUX_PAYLOAD_LEN]>::try_from(p)
                    .map(AuxPayload::from_bytes)
                    .unwrap_or_default(),
            ),
            PacketType::Info => Payload::Info(
                <&[u8; INFO_PAYLOAD_LEN]>::try_from(p)
                    .map(InfoPayload::from_bytes)
                    .unwrap_or_default(),
            ),
        }
    }

    /// The owned packet.
    pub fn to_packet(&self) -> RadioPacket {
        RadioPacket {
            address: self.address(),
            sequence: self.sequence(),
            payload: self.payload(),
        }
    }
}

/// A radio packet in owned form, for encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RadioPacket {
    /// Device address (0x01..=0xFE).
    pub address: u8,
    /// Packet sequence number (see [`RadioFrame::sequence`]).
    pub sequence: u8,
    /// The payload; its variant sets the packet type.
    pub payload: Payload,
}

impl RadioPacket {
    /// Bytes of the frame without CRC.
    pub fn frame_len(&self) -> usize {
        radio_frame_len(self.payload.packet_type())
    }

    /// Writes the frame without CRC (as forwarded over USB) to the start of `out`; returns
    /// the bytes written.
    pub fn encode_without_crc(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        if !is_device_address(self.address) {
            return Err(EncodeError::BadAddress(self.address));
        }
        let n = self.frame_len();
        let Some(out) = out.get_mut(..n) else {
            return Err(EncodeError::BufferTooSmall { needed: n });
        };
        let packet_type = self.payload.packet_type();
        // n ≤ 24, so the length byte is exact.
        out[0] = (n - 1) as u8;
        out[1] = self.address;
        out[2] = (PROTOCOL_VERSION << 4) | packet_type as u8;
        out[3] = self.sequence;
        let body = &mut out[RADIO_HEADER_LEN..];
        // `n` was computed from the payload type, so every conversion below succeeds.
        match &self.payload {
            Payload::Imu(p) => {
                if let Ok(b) = <&mut [u8; IMU_PAYLOAD_LEN]>::try_from(body) {
                    p.write_bytes(b);
                }
            }
            Payload::Aux(p) => {
                if let Ok(b) = <&mut [u8; AUX_PAYLOAD_LEN]>::try_from(body) {
                    p.write_bytes(b);
                }
            }
            Payload::Info(p) => {
                if let Ok(b) = <&mut [u8; INFO_PAYLOAD_LEN]>::try_from(body) {
                    p.write_bytes(b);
                }
            }
        }
        Ok(n)
    }

    /// Writes the over-air frame: the frame followed by its CRC-16/CMS, big-endian, as the
    /// CC1101 appends it. Returns the bytes written (frame length + 2).
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let needed = self.frame_len() + RADIO_CRC_LEN;
        if out.len() < needed {
            return Err(EncodeError::BufferTooSmall { needed });
        }
        let n = self.encode_without_crc(out)?;
        let crc = RADIO_CRC.checksum(&out[..n]);
        out[n..n + RADIO_CRC_LEN].copy_from_slice(&crc.to_be_bytes());
        Ok(n + RADIO_CRC_LEN)
    }
}
