//! The receiver → PC frames over USB CDC-ACM: `COBS(kind | fields | CRC-16/IBM-3740 BE) 0x00`.
//!
//! A decoded frame is what lies between two 0x00 delimiters after COBS decoding;
//! [`UsbFrame::parse`] validates one, [`UsbFrame::encode`] produces the bytes on the wire.

use crate::crc::{USB_CRC, USB_CRC_FAST};
use crate::error::{DecodeError, EncodeError};
use crate::radio::{MAX_LENGTH_BYTE, RadioFrame};

/// Kind byte of a frame carrying a received radio packet.
pub const KIND_RADIO: u8 = 0x01;
/// Kind byte of a receiver status frame.
pub const KIND_STATUS: u8 = 0x02;
/// Bytes of the USB CRC at the end of a decoded frame.
pub const USB_CRC_LEN: usize = 2;
/// Bytes of a radio USB frame before the radio frame: kind, timestamp, RSSI, LQI.
pub const USB_RADIO_HEADER_LEN: usize = 7;
/// Bytes of a decoded status frame, CRC included.
pub const USB_STATUS_FRAME_LEN: usize = 1 + 4 + 4 * 4 + USB_CRC_LEN;
/// Largest decoded USB frame, CRC included (a radio frame with length byte 61).
pub const MAX_USB_FRAME_LEN: usize =
    USB_RADIO_HEADER_LEN + 1 + MAX_LENGTH_BYTE as usize + USB_CRC_LEN;
/// Largest encoded USB frame on the wire: COBS of [`MAX_USB_FRAME_LEN`] plus the 0x00.
pub const MAX_USB_ENCODED_LEN: usize = cobs::max_encoding_length(MAX_USB_FRAME_LEN) + 1;

/// A radio packet as the receiver heard it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RadioReception<'a> {
    /// Receive time on the receiver's clock, µs (wraps at 2^32 µs ≈ 71.6 min).
    pub timestamp_us: u32,
    /// CC1101 RSSI status byte (see [`rssi_dbm`](Self::rssi_dbm)).
    pub rssi_raw: i8,
    /// CC1101 LQI/CRC status byte: bit 7 CRC_OK, bits 6..0 LQI.
    pub lqi_status: u8,
    /// The radio frame without its CRC.
    pub frame: RadioFrame<'a>,
}

impl RadioReception<'_> {
    /// Received signal strength, dBm (CC1101: raw/2 − 74).
    pub fn rssi_dbm(&self) -> f64 {
        crate::nominal::rssi_dbm(self.rssi_raw)
    }

    /// Link quality indicator, 0..=127 (lower is better).
    pub fn lqi(&self) -> u8 {
        self.lqi_status & 0x7F
    }

    /// The radio's CRC_OK bit. The receiver forwards only CRC_OK packets, so this is `true`
    /// for every frame a correct receiver sends; the decoder reports it, the caller decides.
    pub fn crc_ok(&self) -> bool {
        self.lqi_status & 0x80 != 0
    }
}

/// The receiver's once-per-second status, counters since receiver start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ReceiverStatus {
    /// Time on the receiver's clock, µs (wraps at 2^32 µs).
    pub timestamp_us: u32,
    /// Radio packets forwarded over USB.
    pub packets_forwarded: u32,
    /// Radio packets dropped for a failed radio CRC.
    pub radio_crc_failures: u32,
    /// Radio packets dropped for a bad length or format.
    pub radio_format_failures: u32,
    /// RX FIFO overflows.
    pub rx_fifo_overflows: u32,
}

/// One decoded USB frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UsbFrame<'a> {
    /// Kind 0x01: a received radio packet.
    Radio(RadioReception<'a>),
    /// Kind 0x02: receiver status.
    Status(ReceiverStatus),
}

fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

impl<'a> UsbFrame<'a> {
    /// Parses a COBS-decoded frame including its trailing CRC.
    ///
    /// Checks, in this order: minimum length, CRC-16/IBM-3740, kind, length for the kind,
    /// then the radio frame as [`RadioFrame::parse`].
    pub fn parse(decoded: &'a [u8]) -> Result<Self, DecodeError> {
        let n = decoded.len();
        if n < 1 + USB_CRC_LEN {
            return Err(DecodeError::BadLength {
                expected: USB_STATUS_FRAME_LEN,
                actual: n,
            });
        }
        let (body, crc) = decoded.split_at(n - USB_CRC_LEN);
        if USB_CRC_FAST.checksum(body).to_be_bytes() != crc {
            return Err(DecodeError::BadUsbCrc);
        }
        match body[0] {
            KIND_RADIO => {
                if body.len() < USB_RADIO_HEADER_LEN + 1 {
                    return Err(DecodeError::BadLength {
                        expected: USB_RADIO_HEADER_LEN + 1 + USB_CRC_LEN,
                        actual: n,
                    });
                }
                Ok(Self::Radio(RadioReception {
                    timestamp_us: le32(body, 1),
                    rssi_raw: i8::from_le_bytes([body[5]]),
                    lqi_status: body[6],
                    frame: RadioFrame::parse(&body[USB_RADIO_HEADER_LEN..])?,
                }))
            }
            KIND_STATUS => {
                if n != USB_STATUS_FRAME_LEN {
                    return Err(DecodeError::BadLength {
                        expected: USB_STATUS_FRAME_LEN,
                        actual: n,
                    });
                }
                Ok(Self::Status(ReceiverStatus {
                    timestamp_us: le32(body, 1),
                    packets_forwarded: le32(body, 5),
                    radio_crc_failures: le32(body, 9),
                    radio_format_failures: le32(body, 13),
                    rx_fifo_overflows: le32(body, 17),
                }))
            }
            kind => Err(DecodeError::UnknownKind(kind)),
        }
    }

    /// Bytes of the decoded frame, CRC included (before COBS).
    pub fn decoded_len(&self) -> usize {
        match self {
            Self::Radio(r) => USB_RADIO_HEADER_LEN + r.frame.as_bytes().len() + USB_CRC_LEN,
            Self::Status(_) => USB_STATUS_FRAME_LEN,
        }
    }

    /// Writes the decoded frame with its CRC (no COBS, no delimiter) to the start of `out`;
    /// returns the bytes written.
    pub fn write_decoded(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let n = self.decoded_len();
        let Some(out) = out.get_mut(..n) else {
            return Err(EncodeError::BufferTooSmall { needed: n });
        };
        match self {
            Self::Radio(r) => {
                out[0] = KIND_RADIO;
                out[1..5].copy_from_slice(&r.timestamp_us.to_le_bytes());
                out[5] = r.rssi_raw.to_le_bytes()[0];
                out[6] = r.lqi_status;
                out[USB_RADIO_HEADER_LEN..n - USB_CRC_LEN].copy_from_slice(r.frame.as_bytes());
            }
            Self::Status(s) => {
                out[0] = KIND_STATUS;
                let words = [
                    s.timestamp_us,
                    s.packets_forwarded,
                    s.radio_crc_failures,
                    s.radio_format_failures,
                    s.rx_fifo_overflows,
                ];
                for (k, w) in words.iter().enumerate() {
                    out[1 + 4 * k..5 + 4 * k].copy_from_slice(&w.to_le_bytes());
                }
            }
        }
        let crc = USB_CRC.checksum(&out[..n - USB_CRC_LEN]);
        out[n - USB_CRC_LEN..].copy_from_slice(&crc.to_be_bytes());
        Ok(n)
    }

    /// Writes the frame as sent on the wire, COBS-encoded and terminated by one 0x00, to the
    /// start of `out`; returns the bytes written (≤ [`MAX_USB_ENCODED_LEN`]).
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let mut decoded = [0u8; MAX_USB_FRAME_LEN];
        let n = self.write_decoded(&mut decoded)?;
        let needed = cobs::max_encoding_length(n) + 1;
        let len = cobs::try_encode(&decoded[..n], out)
            .map_err(|_| EncodeError::BufferTooSmall { needed })?;
        let Some(delimiter) = out.get_mut(len) else {
            return Err(EncodeError::BufferTooSmall { needed: len + 1 });
        };
        *delimiter = 0;
        Ok(len + 1)
    }
}
